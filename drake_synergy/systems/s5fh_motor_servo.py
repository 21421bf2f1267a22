"""The SCHUNK S5FH's low level: per-motor position servos with current limits
(the motor model of "Synergy-based Control of Underactuated Anthropomorphic
Hands", Ficuciello et al., §II and §IV-C)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem, ValueProducer
from pydrake.systems.primitives import MatrixGain, Multiplexer, Saturation

from drake_synergy.hands import models
from drake_synergy.s5fh import motor_model
from drake_synergy.systems.finite_guard import check_finite
from drake_synergy.systems.s5fh_servo_config import S5fhServoConfig
from drake_synergy.systems.system_config import validated_copy

# Rows of the servo's cached evaluation.
_POSITIONS, _VELOCITIES, _TORQUES, _CURRENTS, _ACTUATION = range(5)


def _per_motor(value, name, size, positive=False):
    """The config field ``name`` as (size,): one value for every motor, or
    one per motor."""
    value = np.asarray(value, dtype=float)
    if value.shape in ((), (1,)):
        value = np.full(size, float(value.reshape(-1)[0]))
    valid = value > 0 if positive else value >= 0
    if value.shape != (size,) or not np.all(np.isfinite(value) & valid):
        raise ValueError(
            f"{name} must be a scalar or shape ({size},) with every entry "
            f"{'> 0' if positive else '>= 0'}, got "
            f"{np.array2string(np.asarray(value), precision=4)}"
        )
    return value


def actuation_joint_order(
    plant: MultibodyPlant, instance: ModelInstanceIndex
) -> tuple[str, ...]:
    """The joint of each entry of the plant's actuation input for
    ``instance``, in that port's order."""
    return tuple(
        plant.get_joint_actuator(index).joint().name()
        for index in plant.GetJointActuatorIndices(instance)
    )


def state_joint_order(
    plant: MultibodyPlant, instance: ModelInstanceIndex, spec: models.HandSpec
) -> tuple[str, ...]:
    """The joints of ``spec`` in the order of the instance's positions in
    the plant's state output (one position per revolute joint)."""
    return tuple(
        sorted(
            spec.joint_names,
            key=lambda n: plant.GetJointByName(n, instance).position_start(),
        )
    )


def _given(value) -> bool:
    """A per-motor config field holds a value (an empty list: the default)."""
    return np.size(value) > 0


class ServoLaw:
    """The validated parameters and index maps of the S5FH servo law (see
    S5fhMotorServo for the arguments), shared by its two implementations."""

    def __init__(
        self,
        config: S5fhServoConfig | None = None,
        *,
        hand=None,
        state_joint_names=None,
        actuation_joint_names=None,
    ):
        config = S5fhServoConfig() if config is None else config
        self.config = config = validated_copy(config, S5fhServoConfig)
        hand = hand if hand is not None else models.hand_spec("schunk_s5fh")
        n_m = len(hand.motor_names)
        default_kp, default_kd = motor_model.default_servo_gains(hand)
        kp, kd = config.kp, config.kd
        self.kp = _per_motor(kp if _given(kp) else default_kp, "kp", n_m)
        self.kd = _per_motor(kd if _given(kd) else default_kd, "kd", n_m)
        self.ki = _per_motor(config.ki if _given(config.ki) else 0.0, "ki", n_m)
        if np.any(self.ki > 0) and not config.integral_period > 0:
            raise ValueError(
                f"integral_period must be > 0 s, got {config.integral_period}"
            )
        limits = config.current_limits
        if not _given(limits):
            limits = motor_model.S5FH_CURRENT_LIMITS
        current_limits = _per_motor(limits, "current_limits", n_m, positive=True)
        torque_constants = config.torque_constants
        if not _given(torque_constants):
            torque_constants = motor_model.torque_constants(hand, current_limits)
        self.k_t = _per_motor(torque_constants, "torque_constants", n_m, positive=True)
        self.torque_limits = self.k_t * current_limits
        self.ratios = motor_model.leader_ratios(hand)
        n_q = len(hand.joint_names)
        state_names = tuple(state_joint_names or hand.joint_names)
        actuation_names = tuple(actuation_joint_names or hand.actuated_joint_names)
        if sorted(state_names) != sorted(hand.joint_names):
            raise ValueError(
                f"state_joint_names must be a permutation of {list(hand.joint_names)}"
                f", got {list(state_names)}"
            )
        if sorted(actuation_names) != sorted(hand.motor_joint_names):
            raise ValueError(
                "actuation_joint_names must be a permutation of the leader "
                f"joints {list(hand.motor_joint_names)}, got {list(actuation_names)}"
            )
        # Index in hand_state of each motor's leader position / velocity, and
        # of each motor in the actuation vector (mapped by joint name).
        self.q_index = np.array([state_names.index(n) for n in hand.motor_joint_names])
        self.v_index = n_q + self.q_index
        self.actuation_index = np.array(
            [actuation_names.index(n) for n in hand.motor_joint_names]
        )
        self.hand = hand
        self.n_q, self.n_m = n_q, n_m

    def motor_maps(self):
        """(P_q, P_v), each (n_m, 2 n_q): m = P_q x and ṁ = P_v x for the
        hand state x (m_k = q_lk / S_m[l_k, k])."""
        P_q = np.zeros((self.n_m, 2 * self.n_q))
        P_v = np.zeros((self.n_m, 2 * self.n_q))
        motors = np.arange(self.n_m)
        P_q[motors, self.q_index] = 1.0 / self.ratios
        P_v[motors, self.v_index] = 1.0 / self.ratios
        return P_q, P_v

    def actuation_map(self):
        """(n_m, n_m): actuation = A tau_m (u_k = tau_m,k / S_m[l_k, k] at
        the actuator of motor k's leader joint)."""
        A = np.zeros((self.n_m, self.n_m))
        A[self.actuation_index, np.arange(self.n_m)] = 1.0 / self.ratios
        return A


def _law_array(name: str, doc: str) -> property:
    """A read-only copy of the ServoLaw's array ``name``."""
    return property(lambda self: getattr(self.law, name).copy(), doc=doc)


class _ServoAccessors:
    """The gains and limits of a servo that keeps its ServoLaw as ``law``,
    and its wiring into a diagram (shared by both implementations)."""

    law: ServoLaw

    kp = _law_array("kp", "Proportional gains (9,), N m/rad (motor units).")
    kd = _law_array("kd", "Derivative gains (9,), N m s/rad.")
    torque_constants = _law_array("k_t", "k_t (9,), N m/A.")
    torque_limits = _law_array("torque_limits", "k_t c_max (N m per motor radian).")

    @property
    def config(self) -> S5fhServoConfig:
        """A copy of the servo's configuration."""
        return dataclasses.replace(self.law.config)

    @classmethod
    def AddToBuilder(
        cls,
        config: S5fhServoConfig | None = None,
        *,
        builder,
        plant: MultibodyPlant,
        instance: ModelInstanceIndex,
        hand: models.HandSpec | None = None,
        name: str = "s5fh_motor_servo",
    ):
        """Adds a servo of ``config`` (default S5fhServoConfig()) for the
        hand ``instance`` of ``plant`` and wires it: plant state of the
        instance -> hand_state, actuation -> the instance's actuation input.
        The state and actuation orders are read from the plant by joint
        name."""
        hand = hand if hand is not None else models.hand_spec("schunk_s5fh")
        servo = builder.AddNamedSystem(
            name,
            cls(
                config,
                hand=hand,
                state_joint_names=state_joint_order(plant, instance, hand),
                actuation_joint_names=actuation_joint_order(plant, instance),
            ),
        )
        builder.Connect(
            plant.get_state_output_port(instance), servo.GetInputPort("hand_state")
        )
        builder.Connect(
            servo.GetOutputPort("actuation"),
            plant.get_actuation_input_port(instance),
        )
        return servo


class S5fhMotorServo(_ServoAccessors, LeafSystem):
    """Position servos of the S5FH's 9 motors, torques limited by the
    motors' current limits.

    .. pydrake_system::

        name: S5fhMotorServo
        input_ports:
        - hand_state
        - motor_references
        output_ports:
        - actuation
        - motor_positions
        - motor_velocities
        - motor_currents

    ``hand_state`` is the hand instance's [q; v] (20 + 20, the model's joint
    order). Motor positions and velocities follow from the leader joints,
    m_k = q_lk / S_m[l_k, k] (exact under the coupling q = S_m m). Each motor
    runs the PID law, in motor units,

        tau_m = kp (m_d - m) - kd ṁ + ki ∫ (m_d - m) dt,

    saturated at |tau_m| <= k_t c_max (the current limit). ``actuation`` is
    the leader joint torque u_k = tau_m,k / S_m[l_k, k] of each motor (the
    kineto-static dual of q = S_m m), placed at the actuator of its leader
    joint in the plant's actuation order for the instance.
    ``motor_currents`` c = tau_m / k_t (A) of the commanded, saturated
    torque. The integral term (when ki > 0) is discrete state updated every
    ``integral_period``, with conditional integration (frozen while the
    motor saturates) against wind-up.

    Args:
        config: The gains and limits (S5fhServoConfig: kp, kd, ki,
            current_limits, torque_constants, integral_period); default
            S5fhServoConfig(), the real hand's limits and critically damped
            5 N m/rad joints.
        hand: The S5FH HandSpec.
        state_joint_names: Joint of each position of ``hand_state`` (default
            ``hand.joint_names``, the model's order).
        actuation_joint_names: Joint of each entry of ``actuation`` (default
            ``hand.actuated_joint_names``; actuation_joint_order(plant,
            instance) gives the plant's).
    """

    def __init__(
        self,
        config: S5fhServoConfig | None = None,
        *,
        hand: models.HandSpec | None = None,
        state_joint_names: Sequence[str] | None = None,
        actuation_joint_names: Sequence[str] | None = None,
    ):
        super().__init__()
        law = ServoLaw(
            config,
            hand=hand,
            state_joint_names=state_joint_names,
            actuation_joint_names=actuation_joint_names,
        )
        integral_period = law.config.integral_period
        self.law = law
        self._kp, self._kd, self._ki = law.kp, law.kd, law.ki
        self._k_t, self._torque_limits = law.k_t, law.torque_limits
        self._ratios = law.ratios
        self._q_index, self._v_index = law.q_index, law.v_index
        self._actuation_index = law.actuation_index
        n_q, n_m = law.n_q, law.n_m

        self._state_port = self.DeclareVectorInputPort("hand_state", 2 * n_q)
        self._reference_port = self.DeclareVectorInputPort("motor_references", n_m)
        prerequisites = {self._state_port.ticket(), self._reference_port.ticket()}
        self._integral_index = None
        if np.any(self._ki > 0):
            self._integral_index = self.DeclareDiscreteState(n_m)
            self.DeclarePeriodicDiscreteUpdateEvent(
                integral_period, 0.0, self._integrate
            )
            self._integral_period = integral_period
            prerequisites.add(self.discrete_state_ticket(self._integral_index))
        self._cache = self.DeclareCacheEntry(
            "servo",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(np.zeros((5, n_m))),
                calc=self._calc_servo,
            ),
            prerequisites,
        )
        cached = {self._cache.ticket()}
        self.DeclareVectorOutputPort("actuation", n_m, self._row(_ACTUATION), cached)
        self.DeclareVectorOutputPort(
            "motor_positions",
            n_m,
            self._row(_POSITIONS),
            {self._state_port.ticket()},
        )
        self.DeclareVectorOutputPort(
            "motor_velocities",
            n_m,
            self._row(_VELOCITIES),
            {self._state_port.ticket()},
        )
        self.DeclareVectorOutputPort(
            "motor_currents", n_m, self._row(_CURRENTS), cached
        )

    # --- the servo law -------------------------------------------------------

    def _motor_state(self, context, out):
        x = self._state_port.Eval(context)
        np.divide(x[self._q_index], self._ratios, out=out[_POSITIONS])
        np.divide(x[self._v_index], self._ratios, out=out[_VELOCITIES])

    def _raw_torques(self, context, rows):
        """Unsaturated PID torque (9,) from rows holding m and ṁ."""
        error = self._reference_port.Eval(context) - rows[_POSITIONS]
        torque = self._kp * error - self._kd * rows[_VELOCITIES]
        if self._integral_index is not None:
            torque += (
                self._ki * context.get_discrete_state(self._integral_index).get_value()
            )
        return torque, error

    def _calc_servo(self, context, value):
        rows = value.get_mutable_value()
        self._motor_state(context, rows)
        torque, _ = self._raw_torques(context, rows)
        # torque . torque is finite iff every entry is (NaN and Inf
        # propagate; an overflow of huge finite entries only costs the full
        # check, which then passes): the cheap test gates the full one.
        if not math.isfinite(torque @ torque):
            check_finite(torque, system=self, port="actuation", context=context)
        np.clip(torque, -self._torque_limits, self._torque_limits, out=rows[_TORQUES])
        np.divide(rows[_TORQUES], self._k_t, out=rows[_CURRENTS])
        rows[_ACTUATION, self._actuation_index] = rows[_TORQUES] / self._ratios

    def _integrate(self, context, discrete_state):
        rows = self._cache.Eval(context)
        torque, error = self._raw_torques(context, rows)
        # Conditional integration: no wind-up while the torque saturates in
        # the direction the error would push it further.
        saturated = (np.abs(torque) >= self._torque_limits) & (
            np.sign(error) == np.sign(torque)
        )
        integral = context.get_discrete_state(self._integral_index).get_value()
        discrete_state.set_value(
            self._integral_index,
            np.where(saturated, integral, integral + self._integral_period * error),
        )

    def _row(self, row):
        if row in (_POSITIONS, _VELOCITIES):
            scratch = np.zeros((5, len(self._ratios)))

            def calc_motor_state(context, output):
                self._motor_state(context, scratch)
                output.SetFromVector(scratch[row])

            return calc_motor_state

        def calc(context, output):
            output.SetFromVector(self._cache.Eval(context)[row])

        return calc


class S5fhLinearMotorServo(_ServoAccessors, Diagram):
    """S5fhMotorServo's PD law (ki = 0) built from Drake's C++ primitives.

    .. pydrake_system::

        name: S5fhLinearMotorServo
        input_ports:
        - hand_state
        - motor_references
        output_ports:
        - actuation
        - motor_positions
        - motor_velocities
        - motor_currents

    The same ports, arguments (its config's ki must be 0) and law as
    S5fhMotorServo: tau_m = kp (m_d - m) - kd ṁ saturated at k_t c_max, the
    leader torques tau_m / S_m[l_k, k] as actuation, c = tau_m / k_t. Without
    an integral term the law is a linear map of [hand_state;
    motor_references] followed by a saturation, so MatrixGain and Saturation
    compute it with no Python call at the plant step (the Python servo's
    evaluation at every step costs more than the rest of its diagram). Its
    outputs are finite whenever its inputs are (a linear map and a clip);
    the references come from systems that refuse non-finite commands.
    """

    def __init__(self, config: S5fhServoConfig | None = None, **wiring):
        super().__init__()
        law = ServoLaw(config, **wiring)
        if np.any(law.ki > 0):
            raise ValueError(
                "S5fhLinearMotorServo has no integral term (ki must be 0); use "
                "S5fhMotorServo"
            )
        self.law = law
        P_q, P_v = law.motor_maps()
        n_x, n_m = 2 * law.n_q, law.n_m
        builder = DiagramBuilder()
        mux = builder.AddNamedSystem("state_and_references", Multiplexer([n_x, n_m]))
        # tau = kp (m_d - P_q x) - kd P_v x = [-(kp P_q + kd P_v), kp] [x; m_d].
        torque_map = np.hstack(
            [-(law.kp[:, None] * P_q + law.kd[:, None] * P_v), np.diag(law.kp)]
        )
        torque = builder.AddNamedSystem("pd_torque", MatrixGain(torque_map))
        limit = builder.AddNamedSystem(
            "current_limit", Saturation(-law.torque_limits, law.torque_limits)
        )
        actuation = builder.AddNamedSystem(
            "leader_torques", MatrixGain(law.actuation_map())
        )
        currents = builder.AddNamedSystem("currents", MatrixGain(np.diag(1 / law.k_t)))
        positions = builder.AddNamedSystem("motor_positions", MatrixGain(P_q))
        velocities = builder.AddNamedSystem("motor_velocities", MatrixGain(P_v))
        builder.Connect(mux.get_output_port(), torque.get_input_port())
        builder.Connect(torque.get_output_port(), limit.get_input_port())
        builder.Connect(limit.get_output_port(), actuation.get_input_port())
        builder.Connect(limit.get_output_port(), currents.get_input_port())
        builder.ExportInput(mux.get_input_port(0), "hand_state")
        builder.ConnectInput("hand_state", positions.get_input_port())
        builder.ConnectInput("hand_state", velocities.get_input_port())
        builder.ExportInput(mux.get_input_port(1), "motor_references")
        builder.ExportOutput(actuation.get_output_port(), "actuation")
        builder.ExportOutput(positions.get_output_port(), "motor_positions")
        builder.ExportOutput(velocities.get_output_port(), "motor_velocities")
        builder.ExportOutput(currents.get_output_port(), "motor_currents")
        builder.BuildInto(self)
