"""The configuration of systems.S5fhMotorServo and S5fhLinearMotorServo: the
servo law's gains and limits, plain data loadable from YAML.

    config = yaml_load_typed(schema=S5fhServoConfig, data="kp: [0.5]\\n")

Each per-motor field is a list: empty for the default, one value for every
motor, or one value per motor (the hand's motor order). A plain (not
frozen) dataclass, as S5fhClikConfig: pydrake's yaml_load_typed (1.51)
assigns a schema's fields one by one. No ``from __future__ import
annotations``: yaml_load_typed reads the field types as types. The servos
keep a copy of the config they are given.
"""

import dataclasses


@dataclasses.dataclass
class S5fhServoConfig:
    """The S5FH motor servos' parameters (Ficuciello et al., §II, §IV-C)."""

    # Proportional gains kp (N m/rad, motor units, >= 0); empty:
    # motor_model.default_servo_gains (a 5 N m/rad joint stiffness reflected
    # into each motor).
    kp: list[float] = dataclasses.field(default_factory=list)
    # Derivative gains kd (N m s/rad, >= 0); empty: default_servo_gains
    # (critically damped motors).
    kd: list[float] = dataclasses.field(default_factory=list)
    # Integral gains ki (N m/(rad s), >= 0); 0 disables the integral term
    # (S5fhLinearMotorServo has none).
    ki: list[float] = dataclasses.field(default_factory=lambda: [0.0])
    # Current limits c_max (A, > 0); empty: the real hand's
    # (motor_model.S5FH_CURRENT_LIMITS).
    current_limits: list[float] = dataclasses.field(default_factory=list)
    # Torque constants k_t (N m/A, > 0); empty:
    # motor_model.torque_constants(hand, current_limits).
    torque_constants: list[float] = dataclasses.field(default_factory=list)
    # Update period of the integral state (s, > 0; used when some ki > 0).
    integral_period: float = 1e-3
