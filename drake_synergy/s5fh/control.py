"""Low level and synergy CLIK of the SCHUNK S5FH.

The math of F. Ficuciello et al., "Synergy-based Control of Underactuated
Anthropomorphic Hands" (IEEE Trans. Industrial Informatics), §II and §IV:
the motor model of the mechanical synergies q = S_m m of eq. (1), the
closed-loop inverse kinematics (CLIK) in the synergy subspace
m = S_s sigma + m̄ with the centroid correction of eq. (3) and the
force-closure quality correction of eqs. (5)-(8), the gain bound of the
stability remark (§IV-D), and the grasp quality model behind the gradient
of V (SynGrasp conventions, see ``drake_synergy.grasp``).

Conventions:

* Motors are in the paper's column order of S_m (m1 thumb opposition, m2
  thumb flexion, m3 index proximal, m4 index distal, m5 middle proximal,
  m6 middle distal, m7 ring, m8 little, m9 spread), joints in its row order.
* Each motor k drives one actuated leader joint l_k; the model's other
  joints of that motor follow by ``<mimic>``, so q = S_m m holds with
  m_k = q_lk / S_m[l_k, k].
* Fingertip positions x (15,) are stacked finger by finger (thumb, index,
  middle, ring, little), in the palm frame; SI units throughout (m, rad,
  N, N m, A).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import NamedTuple

import numpy as np
import scipy.stats.qmc
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from drake_synergy import small_linalg
from drake_synergy.grasp import force_closure, grasp_matrix, quality_index
from drake_synergy.hands import models

# Per-channel current limits of the real hand (A), motor order m1..m9.
S5FH_CURRENT_LIMITS = np.array(
    [0.605, 0.605, 0.688, 0.360, 0.350, 0.360, 0.360, 0.360, 0.500]
)
S5FH_CURRENT_LIMITS.flags.writeable = False
# Standard gravity (m/s^2), for the default object weight.
GRAVITY = 9.81
# Below this norm (m) a direction of eq. (3) or eq. (8) is undefined and
# the correction is zero.
_DIRECTION_EPSILON = 1e-12
# Default multiplier of the sampled maximum of |J_hms| (see
# synergy_jacobian_norm_bound): the samples only bound the supremum from
# below, and |J_hms| varies by a few percent between neighbouring samples.
DEFAULT_SAFETY_FACTOR = 1.1
# Newton steps of the perturbed evaluations of quality_gradient (see there).
PERTURBED_NEWTON_STEPS = 0
# Newton steps of the CLIK's warm-started centre solve in a gradient
# refresh (S5fhSynergyClik): started at the previous refresh's optimum, one
# step tracks V* to ~1e-8 relative for a synergy move of 0.01 rad between
# refreshes (1e-6 for 0.03 rad; the moves of one 20 ms refresh are smaller)
# and bounds the tick's cost; Table II's V* change by < 1 %.
CENTRE_NEWTON_STEPS = 1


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
    models.add_hand(plant, spec.name)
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


# --- CLIK corrections and law (eqs. (3), (5)-(8)) ----------------------------


def centroid_correction(tips, employed, alpha_c, out=None) -> np.ndarray:
    """Correction closing the hand on the fingertips' centroid, eq. (3).

    dx_c,f = alpha_c (obj_c - x_f) / |obj_c - x_f| for each employed finger
    f, with obj_c the mean of the employed fingertips (the centre of a
    virtual object built on them); zero for the other fingers and where
    x_f = obj_c (a single employed finger).

    Args:
        tips: Fingertip positions x_f, shape (n_f, 3), m.
        employed: Which fingers take part in the grasp, bool (n_f,).
        alpha_c: Gain, >= 0 (m: the length of each correction).
        out: Optional (3 n_f,) array to write into.

    Returns:
        dx_c, stacked (3 n_f,), m.
    """
    tips = np.asarray(tips, dtype=float)
    employed = np.asarray(employed, dtype=bool)
    if tips.ndim != 2 or tips.shape[1] != 3 or employed.shape != tips.shape[:1]:
        raise ValueError(
            "tips must have shape (n_f, 3) and employed shape (n_f,), got "
            f"{tips.shape} and {employed.shape}"
        )
    if not alpha_c >= 0:
        raise ValueError(f"alpha_c must be >= 0, got {alpha_c}")
    n_employed = int(np.count_nonzero(employed))
    dx = np.zeros(tips.shape) if out is None else out.reshape(tips.shape)
    if n_employed == 0:
        dx[:] = 0.0
        return dx.reshape(-1)
    mask = employed.astype(float)
    centroid = (mask / n_employed) @ tips
    np.subtract(centroid, tips, out=dx)
    dx *= mask[:, None]
    lengths = np.sqrt(np.einsum("ij,ij->i", dx, dx))
    # alpha_c / |obj_c - x_f|, and 0 where the direction is undefined (or
    # the finger is not employed: its row is already zero).
    scale = np.divide(
        alpha_c, lengths, out=np.zeros_like(lengths), where=lengths > _DIRECTION_EPSILON
    )
    dx *= scale[:, None]
    return dx.reshape(-1)


def quality_correction(J_hms, grad_sigma_V, alpha_q) -> np.ndarray:
    """Fingertip correction decreasing the force-closure cost, eqs. (7)-(8).

    dx = J_hms ∇_sigma V (eq. (7) without the positive factor dt, which the
    normalisation removes) and dx_q = -beta dx / |dx| with beta = |alpha_q|.
    The paper writes dx_q = alpha_q dx / |dx| with alpha_q < 0, i.e. a step
    of length |alpha_q| against the fingertip image of the gradient of V;
    here the sign is fixed, so that either sign of alpha_q gives this
    descent direction (J_hms^T dx_q = -beta J_hms^T J_hms ∇V / |dx| makes
    sigma move downhill on V). Zero where |dx| vanishes (a stationary V,
    or a gradient in the null space of J_hms).

    Args:
        J_hms: Synergy Jacobian J_h S_m S_s, shape (n_x, n_s), m/rad.
        grad_sigma_V: ∇_sigma V, shape (n_s,).
        alpha_q: Gain; |alpha_q| is the correction's length (m).

    Returns:
        dx_q (n_x,), m.
    """
    J_hms = np.asarray(J_hms, dtype=float)
    grad_sigma_V = np.asarray(grad_sigma_V, dtype=float)
    if J_hms.ndim != 2 or grad_sigma_V.shape != (J_hms.shape[1],):
        raise ValueError(
            "J_hms must have shape (n_x, n_s) and grad_sigma_V shape (n_s,), "
            f"got {J_hms.shape} and {grad_sigma_V.shape}"
        )
    dx = J_hms @ grad_sigma_V
    norm = math.sqrt(float(dx @ dx))
    if not (np.isfinite(norm) and norm > _DIRECTION_EPSILON):
        return np.zeros(J_hms.shape[0])
    return dx * (-abs(alpha_q) / norm)


def clik_sigma_rate(J_hms, K_gain, x_r, x) -> np.ndarray:
    """Synergy velocity of the CLIK, sigma_dot = J_hms^T K (x_r - x).

    The transpose-Jacobian law of §IV-B with K = k I (k = K_gain, 1/s per
    (m/rad)^2: k J_hms^T J_hms is a rate).

    Args:
        J_hms: Synergy Jacobian, shape (n_x, n_s), m/rad.
        K_gain: Scalar gain k > 0.
        x_r: Reference fingertip positions (n_x,), m.
        x: Measured fingertip positions (n_x,), m.

    Returns:
        sigma_dot (n_s,), rad/s.
    """
    return K_gain * (np.asarray(x_r, dtype=float) - x) @ J_hms


def stability_bound(jacobian_norm_max, T) -> float:
    """Upper bound on the CLIK gain of the stability remark, 1 / (T delta^2).

    With delta >= |J_hms(m)|_2 for every m of the motor box and sample time
    T, the discrete CLIK sigma <- sigma + T k J_hms^T (x_r - x) is stable
    for 0 < k < 1 / (T delta^2).

    Args:
        jacobian_norm_max: delta > 0 (m/rad), e.g. from
            synergy_jacobian_norm_bound.
        T: CLIK sample time, > 0 (s).

    Returns:
        k_max (1/s per (m/rad)^2).
    """
    if not (math.isfinite(jacobian_norm_max) and jacobian_norm_max > 0):
        raise ValueError(f"jacobian_norm_max must be > 0, got {jacobian_norm_max}")
    if not (math.isfinite(T) and T > 0):
        raise ValueError(f"T must be a sample time > 0 s, got {T}")
    return 1.0 / (T * jacobian_norm_max**2)


def check_clik_gain(k, T, jacobian_norm_max) -> float:
    """Raises ValueError unless 0 < k < 1 / (T delta^2); returns the bound."""
    k_max = stability_bound(jacobian_norm_max, T)
    if not (math.isfinite(k) and 0.0 < k < k_max):
        raise ValueError(
            f"k must satisfy 0 < k < 1 / (T delta^2) = {k_max:.6g} for "
            f"T = {T:g} s and delta = {jacobian_norm_max:.6g} m/rad, got k = {k:g}"
        )
    return k_max


def motor_box_samples(lower, upper, n_interior=256) -> np.ndarray:
    """Deterministic samples of a box: all 2^n corners, its centre and the
    first ``n_interior`` points of the unscrambled Sobol sequence.

    Args:
        lower: Lower corner (n,).
        upper: Upper corner (n,), >= lower.
        n_interior: Number of Sobol points, a power of 2 (or 0).

    Returns:
        Samples, shape (2^n + 1 + n_interior, n).
    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    if lower.ndim != 1 or upper.shape != lower.shape or np.any(upper < lower):
        raise ValueError(
            "lower and upper must have the same shape (n,) with upper >= lower"
        )
    if n_interior < 0 or (n_interior and n_interior & (n_interior - 1)):
        raise ValueError(f"n_interior must be 0 or a power of 2, got {n_interior}")
    n = lower.shape[0]
    bits = (np.arange(2**n)[:, None] >> np.arange(n)) & 1
    unit = [bits.astype(float), np.full((1, n), 0.5)]
    if n_interior:
        sobol = scipy.stats.qmc.Sobol(d=n, scramble=False)
        unit.append(sobol.random_base2(int(math.log2(n_interior))))
    return lower + np.vstack(unit) * (upper - lower)


# --- kinematics calculator ---------------------------------------------------


class S5fhKinematics:
    """Fingertips and Jacobians of the S5FH as functions of the motors.

    A private plant of the hand (palm at the origin, so everything is in
    the palm frame), used only as a calculator: set_motors(m) poses it at
    q = S_m m; tips() and the Jacobians then read that pose. Frames and
    buffers are looked up and allocated once, for per-step use.

    Args:
        spec: The S5FH HandSpec.
    """

    def __init__(self, spec: models.HandSpec | None = None):
        spec = spec if spec is not None else models.hand_spec("schunk_s5fh")
        self.spec = spec
        self.S_m = spec.S_m
        self.plant = MultibodyPlant(time_step=0.0)
        self.instance = models.add_hand(self.plant, spec.name)
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.lower, self.upper = motor_range(spec)
        plant = self.plant
        self._frames = [plant.GetFrameByName(n, self.instance) for n in spec.tip_frames]
        self._world = plant.world_frame()
        self._origin = np.zeros(3)
        # Plant velocity index of each joint of spec.joint_names.
        self._columns = np.array(
            [plant.GetJointByName(n).velocity_start() for n in spec.joint_names]
        )
        # q = S_q m in the plant's position order (revolute joints only).
        self._S_q = np.zeros((plant.num_positions(), self.S_m.shape[1]))
        for j, name in enumerate(spec.joint_names):
            self._S_q[plant.GetJointByName(name).position_start()] = self.S_m[j]
        self._identity_columns = np.array_equal(
            self._columns, np.arange(plant.num_velocities())
        )
        self._q = np.zeros(plant.num_positions())
        self._tips = np.empty((len(self._frames), 3))
        self._J_h = np.empty((3 * len(self._frames), len(spec.joint_names)))

    @property
    def n_fingers(self) -> int:
        return len(self._frames)

    def set_motors(self, m) -> None:
        """Poses the calculator at q = S_m m (m (9,), rad)."""
        np.matmul(self._S_q, m, out=self._q)
        self.plant.SetPositions(self.context, self._q)

    def tips(self) -> np.ndarray:
        """Fingertip positions (n_f, 3) in the palm frame (a view of an
        internal buffer, valid until the next call)."""
        for i, frame in enumerate(self._frames):
            self._tips[i] = self.plant.CalcPointsPositions(
                self.context, frame, self._origin, self._world
            )[:, 0]
        return self._tips

    def joint_jacobian(self) -> np.ndarray:
        """J_h (3 n_f, 20): stacked tip Jacobian w.r.t. q̇ (joint order of the
        spec), palm frame (an internal buffer, valid until the next call)."""
        for i, frame in enumerate(self._frames):
            J = self.plant.CalcJacobianTranslationalVelocity(
                self.context,
                JacobianWrtVariable.kV,
                frame,
                self._origin,
                self._world,
                self._world,
            )
            self._J_h[3 * i : 3 * i + 3] = (
                J if self._identity_columns else J[:, self._columns]
            )
        return self._J_h

    def motor_jacobian(self) -> np.ndarray:
        """J_hm = J_h S_m (3 n_f, 9), eq. (2) (a new array)."""
        return self.joint_jacobian() @ self.S_m


def synergy_jacobian_norm_bound(
    kinematics: S5fhKinematics,
    S_s,
    *,
    n_interior: int = 256,
    safety_factor: float = DEFAULT_SAFETY_FACTOR,
) -> float:
    """delta >= max over the motor box of |J_hms(m)|_2, J_hms = J_h S_m S_s.

    The spectral norm is evaluated on motor_box_samples of the box (its 512
    corners, centre and ``n_interior`` Sobol points) and the largest value
    is multiplied by ``safety_factor``: sampling bounds the supremum from
    below only, the factor covers what falls between the samples. The
    motor Jacobians of the samples are computed once per hand and reused
    for every S_s.

    Args:
        kinematics: Calculator of the hand.
        S_s: Synergy matrix (9, n_s).
        n_interior: Sobol points (a power of 2).
        safety_factor: Multiplier >= 1.

    Returns:
        delta (m/rad).
    """
    S_s = np.asarray(S_s, dtype=float)
    n_m = kinematics.S_m.shape[1]
    if S_s.ndim != 2 or S_s.shape[0] != n_m or S_s.shape[1] < 1:
        raise ValueError(f"S_s must have shape ({n_m}, n_s), got {S_s.shape}")
    if not (math.isfinite(safety_factor) and safety_factor >= 1.0):
        raise ValueError(f"safety_factor must be >= 1, got {safety_factor}")
    J_hm = _sampled_motor_jacobians(kinematics, n_interior)
    norms = np.linalg.norm(J_hm @ S_s, ord=2, axis=(1, 2))
    return float(safety_factor * norms.max())


def _sampled_motor_jacobians(kinematics, n_interior):
    key = (kinematics.spec.name, n_interior)
    if key not in _MOTOR_JACOBIAN_SAMPLES:
        samples = motor_box_samples(kinematics.lower, kinematics.upper, n_interior)
        stack = np.empty((len(samples), 3 * kinematics.n_fingers, len(samples[0])))
        for i, m in enumerate(samples):
            kinematics.set_motors(m)
            stack[i] = kinematics.motor_jacobian()
        _MOTOR_JACOBIAN_SAMPLES[key] = stack
    return _MOTOR_JACOBIAN_SAMPLES[key]


_MOTOR_JACOBIAN_SAMPLES: dict = {}


def default_sigma0(S_s, motor_mean) -> np.ndarray:
    """Least-squares synergy coordinates of the home posture m = 0:
    sigma_0 = S_s^+ (0 - m̄) (the hand starts at m = 0, §IV-A)."""
    S_s = np.asarray(S_s, dtype=float)
    return np.linalg.lstsq(S_s, -np.asarray(motor_mean, dtype=float), rcond=None)[0]


# --- grasp quality model (eq. (4) on the synergy posture) --------------------


@dataclasses.dataclass(frozen=True)
class GraspQualityModel:
    """Parameters of the force-closure quality V* of a synergy posture.

    The controller knows no object: the employed fingertips are the
    contacts, their centroid the object centre. Stiffnesses are those of the
    soft-synergy model (Prattichizzo et al.) in SI units. Its synergy
    stiffness K_z scales the internal forces P = P_q X S Y (through the
    invertible Y = (Z + K_z)^-1 K_z) but not their range, hence not V*: the
    model needs none.

    Attributes:
        contact_stiffness: K_s = k_s I, N/m (fingertip pad and object).
        joint_stiffness: K_q = k_q I, N m/rad.
        object_weight: External force on the object in the palm frame, N:
            the weight m g of the object (default 0.1 kg under gravity along
            -z of a palm welded with the identity pose).
        mu: Friction coefficient.
        f_min: Minimum normal force, N.
        f_max: Maximum contact force, N.
        margin: Constraint margin k of eq. (4), N.
        tol: Relative suboptimality of the V* solver.
    """

    contact_stiffness: float = 3e3
    joint_stiffness: float = 3.0
    object_weight: tuple[float, float, float] = (0.0, 0.0, -0.1 * GRAVITY)
    mu: float = 0.8
    f_min: float = 1.0
    f_max: float = 30.0
    margin: float = 0.01
    tol: float = 1e-10

    def __post_init__(self):
        for name in ("contact_stiffness", "joint_stiffness"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value}")
        shape = np.shape(self.object_weight)
        if shape != (3,):
            raise ValueError(f"object_weight must have shape (3,), got {shape}")

    def wrench(self) -> np.ndarray:
        """w = [m g; 0] (the weight acts at the centroid)."""
        return np.concatenate([np.asarray(self.object_weight, dtype=float), [0, 0, 0]])


def synergy_internal_force_basis(
    G, J, S, contact_stiffness, joint_stiffness
) -> np.ndarray:
    """Orthonormal basis E of the soft-synergy internal forces range(P).

    For isotropic stiffnesses K_s = k_s I and K_q = k_q I the model of
    ``grasp_matrix.synergy_internal_forces`` reads G_K^+ G = Π (the orthogonal
    projector onto range(G^T)), P_q = k_s N J with N = I - Π,
    X = k_q (k_s (N J)^T N J + k_q I)^-1 and P = P_q X S Y with Y
    invertible, so range(P) = range(N J (k_s (N J)^T N J + k_q I)^-1 S):
    the same subspace as internal_force_basis(synergy_internal_forces(...)),
    without the general model's solves (this runs every quality tick).

    Args:
        G: Grasp matrix (6, 3 n_c).
        J: Contact Jacobian (3 n_c, n_q), m/rad.
        S: Synergy matrix (n_q, n_z), here S_m S_s.
        contact_stiffness: k_s > 0, N/m.
        joint_stiffness: k_q > 0, N m/rad.

    Returns:
        E (3 n_c, r), E^T E = I, with the rank tolerance of
        grasp_matrix.internal_force_basis.
    """
    _, s, Vt = small_linalg.svd(G)
    rows = Vt[: int(np.count_nonzero(s > grasp_matrix._GRASP_RANK_RTOL * s[0]))]
    NJ = J - rows.T @ (rows @ J)
    stiffness = contact_stiffness * (NJ.T @ NJ)
    stiffness.flat[:: stiffness.shape[0] + 1] += joint_stiffness
    P = NJ @ small_linalg.spd_solve(stiffness, S)
    U, s, _ = small_linalg.svd(P)
    if s.size == 0 or s[0] == 0.0:
        return np.zeros((P.shape[0], 0))
    return U[:, : int(np.count_nonzero(s > grasp_matrix._BASIS_RANK_RTOL * s[0]))]


def _grasp_matrix(points, center):
    """grasp_matrix.grasp_matrix, vectorised (6, 3 n_c): blocks [I3; S(c_i - o)]."""
    n_c = points.shape[0]
    r = points - center
    G = np.zeros((6, n_c, 3))
    G[0, :, 0] = G[1, :, 1] = G[2, :, 2] = 1.0
    G[3, :, 1], G[3, :, 2] = -r[:, 2], r[:, 1]
    G[4, :, 0], G[4, :, 2] = r[:, 2], -r[:, 0]
    G[5, :, 0], G[5, :, 1] = -r[:, 1], r[:, 0]
    return G.reshape(6, 3 * n_c)


class SynergyQuality(NamedTuple):
    """V* of a synergy posture and the internal contact forces E y* at the
    optimum (stacked (3 n_c,), N: a warm start valid for any basis E)."""

    v_star: float
    internal_forces: np.ndarray
    feasible: bool


def synergy_quality(
    sigma,
    *,
    kinematics: S5fhKinematics,
    S_s,
    motor_mean,
    employed,
    model: GraspQualityModel | None = None,
    internal_forces0=None,
    max_iter: int = 50,
) -> SynergyQuality:
    """Force-closure quality V* of the grasp at synergy coordinates sigma.

    The employed fingertips at q = S_m (S_s sigma + m̄) are hard-finger
    contacts on an object centred at their centroid, with inward normals;
    G = the grasp matrix, J = their Jacobian w.r.t. the 20 joints, E = the
    basis of the soft-synergy internal forces with S = S_m S_s
    (synergy_internal_force_basis, the range of
    grasp_matrix.synergy_internal_forces), and V* = min_y V(-G^+ w + E y) of
    eq. (4) (quality_index.force_closure_quality) with w the object's weight.

    Args:
        sigma: Synergy coordinates (n_s,), rad.
        kinematics: Calculator of the hand.
        S_s: Synergy matrix (9, n_s).
        motor_mean: m̄ (9,), rad.
        employed: Employed fingers, bool (5,); at least two.
        model: Quality parameters (default GraspQualityModel()).
        internal_forces0: Warm start: internal forces (3 n_c,) of a nearby
            posture (projected onto this posture's E).
        max_iter: Maximum number of Newton steps of the V* solver.

    Returns:
        SynergyQuality(v_star, internal_forces, feasible).
    """
    model = model if model is not None else GraspQualityModel()
    employed = np.asarray(employed, dtype=bool)
    if employed.shape != (kinematics.n_fingers,) or employed.sum() < 2:
        raise ValueError(
            f"employed must be a bool array of shape ({kinematics.n_fingers},) "
            "with at least two fingers employed (the contacts of the grasp)"
        )
    S_s = np.asarray(S_s, dtype=float)
    evaluate = _QualityEvaluator(kinematics, S_s, motor_mean, employed, model)
    return evaluate(sigma, internal_forces0, max_iter, checked=True)


class _QualityEvaluator:
    """synergy_quality with its constant arguments validated and its
    constants precomputed once (S_m S_s, the employed rows, w), for a
    controller's per-tick use; the same arithmetic. With checked=False the
    V* solve skips quality_index.force_closure_quality's argument checks (the
    posture's G, E and normals are valid by construction for a finite
    sigma; the caller checks what it computes from the result)."""

    def __init__(self, kinematics, S_s, motor_mean, employed, model):
        self.kinematics = kinematics
        self.S_s = S_s
        self.motor_mean = np.asarray(motor_mean, dtype=float)
        self.fingers = np.flatnonzero(employed)
        self.rows = np.flatnonzero(np.repeat(employed, 3))
        self.S = kinematics.S_m @ S_s
        self.model = model
        self.wrench = model.wrench()
        self.n_forces = 3 * len(self.fingers)

    def __call__(
        self, sigma, internal_forces0=None, max_iter=50, checked=False
    ) -> SynergyQuality:
        model = self.model
        kinematics = self.kinematics
        kinematics.set_motors(self.S_s @ sigma + self.motor_mean)
        points = kinematics.tips()[self.fingers]
        J = kinematics.joint_jacobian()[self.rows]
        center = points.sum(axis=0) * (1.0 / len(points))
        G = _grasp_matrix(points, center)
        inward = center - points
        normals = inward / np.sqrt((inward * inward).sum(axis=1))[:, None]
        E = synergy_internal_force_basis(
            G, J, self.S, model.contact_stiffness, model.joint_stiffness
        )
        y0 = None
        if internal_forces0 is not None and np.shape(internal_forces0) == (E.shape[0],):
            y0 = E.T @ internal_forces0
            if max_iter == 0:
                return _quality_at(G, E @ y0, normals, model, self.wrench, checked)
        if checked:
            result = quality_index.force_closure_quality(
                G,
                E,
                normals,
                self.wrench,
                mu=model.mu,
                f_min=model.f_min,
                f_max=model.f_max,
                k=model.margin,
                y0=y0,
                tol=model.tol,
                max_iter=max_iter,
            )
            return SynergyQuality(result.v_star, E @ result.y, result.feasible)
        result = quality_index._force_closure_quality(
            G,
            E,
            normals,
            self.wrench,
            model.mu,
            model.f_min,
            model.f_max,
            model.margin,
            y0,
            model.tol,
            max_iter,
        )
        return SynergyQuality(result.v_star, E @ result.y, result.feasible)


def _quality_at(G, internal_forces, normals, model, w, checked=True):
    """V(-G^+ w + internal forces) without a solve: what
    quality_index.force_closure_quality returns with max_iter = 0 (same pseudo-inverse
    and feasibility tests), for the perturbed evaluations of a gradient
    (checked=False: grasp's cost terms without their argument checks)."""
    lambda_0, balanced = quality_index._balancing_forces(G, w)
    forces = (lambda_0 + internal_forces).reshape(-1, 3)
    if checked:
        force_closure.force_closure_cost_terms(
            forces, normals, model.mu, model.f_min, model.f_max
        )
    terms = force_closure._cost_terms(
        forces,
        normals,
        1.0 / math.sqrt(1.0 + model.mu * model.mu),
        model.f_min,
        model.f_max,
        np.empty((normals.shape[0], 3)),
    )
    a, b, c = force_closure.penalty_coefficients(model.margin)
    v = float(force_closure._penalty(terms, model.margin, a, b, c).sum())
    return SynergyQuality(v, internal_forces, bool(balanced and np.all(terms < 0.0)))


def quality_gradient(
    sigma,
    h,
    *,
    kinematics: S5fhKinematics,
    S_s,
    motor_mean,
    employed,
    model: GraspQualityModel | None = None,
    internal_forces0=None,
    newton_steps: int | None = PERTURBED_NEWTON_STEPS,
) -> tuple[np.ndarray, SynergyQuality]:
    """∇_sigma V* by central differences: V* at sigma, then at sigma ± h e_i
    (2 n_s evaluations of synergy_quality, each warm-started from the
    optimal internal forces at sigma).

    Warm-started there, a perturbed evaluation need not be solved again: by
    the envelope theorem the derivative of V* = min_y V(sigma, y) is the
    partial derivative at the optimal internal forces held fixed, so
    V(sigma ± h e_i) at those forces (projected onto the perturbed E;
    ``newton_steps`` = 0) differs from V*(sigma ± h e_i) by O(h^2) with
    equal leading terms on both sides, which cancel in the quotient: the
    gradient keeps the O(h^2) accuracy of central differences (measured:
    agreement with fully solved evaluations to ~1e-5 relative at
    h = 1e-3 rad, as close as two steps h agree). Each further Newton step
    squares the remaining error in y.

    Args:
        sigma: Synergy coordinates (n_s,), rad.
        h: Difference step, > 0 (rad).
        kinematics, S_s, motor_mean, employed, model: see synergy_quality.
        internal_forces0: Warm start for the evaluation at sigma.
        newton_steps: Newton steps of each perturbed evaluation (>= 0), or
            None to solve each to convergence.

    Returns:
        (gradient (n_s,), the SynergyQuality at sigma).
    """
    if not (math.isfinite(h) and h > 0):
        raise ValueError(f"h must be a difference step > 0 rad, got {h}")
    if newton_steps is not None and not (int(newton_steps) == newton_steps >= 0):
        raise ValueError(f"newton_steps must be >= 0 or None, got {newton_steps}")
    sigma = np.asarray(sigma, dtype=float)
    arguments = dict(
        kinematics=kinematics,
        S_s=S_s,
        motor_mean=motor_mean,
        employed=employed,
        model=model,
    )
    center = synergy_quality(sigma, internal_forces0=internal_forces0, **arguments)
    perturbed = dict(
        arguments,
        internal_forces0=center.internal_forces,
        max_iter=50 if newton_steps is None else newton_steps,
    )
    gradient = np.empty(sigma.shape[0])
    step = np.zeros(sigma.shape[0])
    for i in range(sigma.shape[0]):
        step[i] = h
        plus = synergy_quality(sigma + step, **perturbed).v_star
        minus = synergy_quality(sigma - step, **perturbed).v_star
        gradient[i] = (plus - minus) / (2.0 * h)
        step[i] = 0.0
    return gradient, center
