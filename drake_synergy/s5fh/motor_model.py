"""The S5FH motor model of Ficuciello et al. eq. (1): q = S_m m, leaders, currents.

Motors are in the paper's column order of S_m (m1 thumb opposition, m2 thumb
flexion, m3 index proximal, m4 index distal, m5 middle proximal, m6 middle
distal, m7 ring, m8 little, m9 spread), joints in its row order. Each motor k
drives one actuated leader joint l_k; the model's other joints of that motor
follow by ``<mimic>``, so q = S_m m holds with m_k = q_lk / S_m[l_k, k]. Motor
torques are tau_m = S_m^T tau (kineto-static duality), currents c = tau_m / k_t.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from pydrake.multibody.plant import MultibodyPlant

from drake_synergy.hands import models

# Per-channel current limits of the real hand (A), motor order m1..m9.
S5FH_CURRENT_LIMITS = np.array(
    [0.605, 0.605, 0.688, 0.360, 0.350, 0.360, 0.360, 0.360, 0.500]
)
S5FH_CURRENT_LIMITS.flags.writeable = False
# Standard gravity (m/s^2), for the default object weight.
GRAVITY = 9.81


# --- motor model (eq. (1) and the kineto-static duality) --------------------


@functools.cache
def _leader_data(name: str):
    """(leader joint indices, S_m[leader, k], joint lower, joint upper,
    effort) of each motor, read once from the hand's model."""
    spec = models.hand_spec(name)
    if spec.S_m is None or len(spec.motor_joint_names) != spec.S_m.shape[1]:
        raise ValueError(f"spec must be a hand with motors (the S5FH), got {name!r}")
    plant = MultibodyPlant(time_step=0.0)
    models.add_hand(plant, name)
    plant.Finalize()
    leaders = np.array([spec.joint_names.index(n) for n in spec.motor_joint_names])
    ratios = spec.S_m[leaders, np.arange(len(leaders))]
    joints = [plant.GetJointByName(n) for n in spec.motor_joint_names]
    lower = np.array([j.position_lower_limits()[0] for j in joints])
    upper = np.array([j.position_upper_limits()[0] for j in joints])
    effort = np.zeros(len(joints))
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        name_k = actuator.joint().name()
        if name_k in spec.motor_joint_names:
            effort[spec.motor_joint_names.index(name_k)] = actuator.effort_limit()
    for array in (leaders, ratios, lower, upper, effort):
        array.flags.writeable = False
    return leaders, ratios, lower, upper, effort


def leader_indices(spec: models.HandSpec) -> np.ndarray:
    """Index in ``spec.joint_names`` of each motor's leader joint (9,)."""
    return _leader_data(spec.name)[0]


def leader_ratios(spec: models.HandSpec) -> np.ndarray:
    """S_m[l_k, k]: leader joint angle per motor angle, motor order (9,)."""
    return _leader_data(spec.name)[1]


def leader_effort_limits(spec: models.HandSpec) -> np.ndarray:
    """Effort limit (N m) of each motor's leader joint actuator (9,)."""
    return _leader_data(spec.name)[4]


def motor_range(spec: models.HandSpec) -> tuple[np.ndarray, np.ndarray]:
    """The motor box M = [lower, upper] (rad, motor units, (9,) each): the
    leader joint limits divided by S_m[l_k, k] (the followers' limits are
    the leaders' scaled by the same coupling, see the model README)."""
    _, ratios, lower, upper, _ = _leader_data(spec.name)
    return lower / ratios, upper / ratios


def _check_array(value, name, shape):
    value = np.asarray(value, dtype=float)
    if value.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {value.shape}")
    return value


def motor_positions_from_joints(q, spec: models.HandSpec) -> np.ndarray:
    """Motor positions m_k = q_lk / S_m[l_k, k] from the joint positions.

    Exact for every q that satisfies the coupling q = S_m m (the followers
    add no information). The same map takes joint velocities to motor
    velocities.

    Args:
        q: Joint positions (20,) in ``spec.joint_names`` order, rad.
        spec: The S5FH HandSpec.

    Returns:
        m (9,), rad (motor units).
    """
    q = _check_array(q, "q", (len(spec.joint_names),))
    leaders, ratios, *_ = _leader_data(spec.name)
    return q[leaders] / ratios


def motor_torques(u_leaders, spec: models.HandSpec) -> np.ndarray:
    """Motor torques of leader joint torques, tau_m,k = S_m[l_k, k] u_k.

    Kineto-static duality of q = S_m m: a joint torque vector tau does the
    power tau^T q̇ = (S_m^T tau)^T ṁ, so tau_m = S_m^T tau. The model applies
    each motor's torque at its leader joint only (tau is zero elsewhere;
    the mimic constraints transmit it to the followers), and column k of
    S_m is non-zero at a single leader, hence tau_m,k = S_m[l_k, k] u_k.

    Args:
        u_leaders: Leader joint torques (9,), motor order, N m.
        spec: The S5FH HandSpec.

    Returns:
        tau_m (9,), N m per motor radian.
    """
    u_leaders = _check_array(u_leaders, "u_leaders", (len(spec.motor_names),))
    return leader_ratios(spec) * u_leaders


def leader_torques(tau_m, spec: models.HandSpec) -> np.ndarray:
    """Inverse of motor_torques: u_k = tau_m,k / S_m[l_k, k] (N m, (9,))."""
    tau_m = _check_array(tau_m, "tau_m", (len(spec.motor_names),))
    return tau_m / leader_ratios(spec)


def torque_constants(
    spec: models.HandSpec, current_limits=S5FH_CURRENT_LIMITS
) -> np.ndarray:
    """Torque constants k_t,k (N m/A) of the motor current model c = tau_m / k_t.

    Modelling choice: the real hand's per-channel current limit c_max,k is
    made to coincide with the effort limit of the model's leader joint,
    i.e. k_t,k c_max,k = S_m[l_k, k] effort_k, so that
    k_t,k = effort_k S_m[l_k, k] / c_max,k. The currents then carry the
    real hand's scale (the paper's thresholds are fractions of them) while
    the torques stay within the model's actuator limits.

    Args:
        spec: The S5FH HandSpec.
        current_limits: c_max (9,), A, > 0; default the real hand's.

    Returns:
        k_t (9,), N m/A.
    """
    current_limits = _check_positive(current_limits, "current_limits", 9)
    return leader_effort_limits(spec) * leader_ratios(spec) / current_limits


def motor_currents(tau_m, k_t) -> np.ndarray:
    """Motor currents c = tau_m / k_t (A), elementwise."""
    return np.asarray(tau_m, dtype=float) / k_t


def default_servo_gains(
    spec: models.HandSpec, stiffness: float = 5.0, damping_ratio: float = 1.0
) -> tuple[np.ndarray, np.ndarray]:
    """Per-motor PD gains of the motor servo, from the hand model.

    kp_k = stiffness * sum_j S_m[j, k]^2: a joint stiffness ``stiffness`` at
    every joint, reflected into motor space (the diagonal of
    S_m^T (stiffness I) S_m), so every finger feels alike. kd_k tops the
    joints' own viscous damping b_k (the diagonal of S_m^T B S_m) up to the
    damping ratio ``damping_ratio`` of the motor inertia I_k (the diagonal
    of S_m^T M S_m at the home posture m = 0, where the extended fingers
    have the largest inertia): kd_k = max(0, 2 zeta sqrt(kp_k I_k) - b_k).

    Args:
        spec: The S5FH HandSpec.
        stiffness: Joint-space stiffness, > 0 (N m/rad).
        damping_ratio: zeta, > 0.

    Returns:
        (kp, kd), (9,) each, N m/rad and N m s/rad (motor units).
    """
    if not (math.isfinite(stiffness) and stiffness > 0):
        raise ValueError(f"stiffness must be > 0 N m/rad, got {stiffness}")
    if not (math.isfinite(damping_ratio) and damping_ratio > 0):
        raise ValueError(f"damping_ratio must be > 0, got {damping_ratio}")
    inertia, reflected_damping = _motor_inertia_and_damping(spec.name)
    kp = stiffness * np.sum(spec.S_m**2, axis=0)
    kd = np.maximum(
        0.0, 2.0 * damping_ratio * np.sqrt(kp * inertia) - reflected_damping
    )
    return kp, kd


@functools.cache
def _motor_inertia_and_damping(name):
    """Diagonals of S_m^T M(m = 0) S_m and S_m^T B S_m of the hand model."""
    spec = models.hand_spec(name)
    plant = MultibodyPlant(time_step=0.0)
    models.add_hand(plant, spec)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    S_q = np.zeros((plant.num_velocities(), spec.S_m.shape[1]))
    damping = np.zeros(plant.num_velocities())
    for j, joint_name in enumerate(spec.joint_names):
        joint = plant.GetJointByName(joint_name)
        S_q[joint.velocity_start()] = spec.S_m[j]
        damping[joint.velocity_start()] = joint.default_damping()
    inertia = np.einsum("ik,ij,jk->k", S_q, plant.CalcMassMatrix(context), S_q)
    reflected_damping = np.einsum("ik,i,ik->k", S_q, damping, S_q)
    inertia.flags.writeable = False
    reflected_damping.flags.writeable = False
    return inertia, reflected_damping


def _check_positive(value, name, size):
    value = np.asarray(value, dtype=float)
    if value.shape == ():
        value = np.full(size, float(value))
    if value.shape != (size,) or not np.all(np.isfinite(value) & (value > 0)):
        raise ValueError(
            f"{name} must be a positive scalar or shape ({size},) with every "
            f"entry > 0, got {np.array2string(np.asarray(value), precision=4)}"
        )
    return value
