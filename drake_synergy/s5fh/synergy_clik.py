"""The synergy CLIK of Ficuciello et al. §IV: m = S_s sigma + m̄, the centroid
correction of eq. (3), the quality correction of eq. (8), the law
sigma_dot = J_hms^T K (x_r - x) and its gain bound (§IV-D).

Fingertip positions x (15,) are stacked finger by finger (thumb, index,
middle, ring, little), in the palm frame; SI units throughout.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.stats.qmc
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from drake_synergy.hands import models
from drake_synergy.s5fh.motor_model import motor_range

# Below this norm (m) a direction of eq. (3) or eq. (8) is undefined and
# the correction is zero.
_DIRECTION_EPSILON = 1e-12
# Default multiplier of the sampled maximum of |J_hms| (see
# synergy_jacobian_norm_bound): the samples only bound the supremum from
# below, and |J_hms| varies by a few percent between neighbouring samples.
DEFAULT_SAFETY_FACTOR = 1.1
# Newton steps of the perturbed evaluations of quality_gradient (see there).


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
    mask = employed.astype(float)
    return centroid_correction_unchecked(
        tips, mask, alpha_c, np.zeros(tips.size) if out is None else out
    )


def centroid_correction_unchecked(tips, mask, alpha_c, out) -> np.ndarray:
    """centroid_correction on checked arguments (the CLIK's update calls it at
    every tick): ``mask`` is 1.0 for an employed finger, else 0.0; writes
    dx_c into ``out`` (3 n_f,) and returns it."""
    dx = out.reshape(tips.shape)
    n_employed = mask.sum()
    if n_employed == 0:
        dx[:] = 0.0
        return out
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
    return out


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
    return quality_correction_unchecked(J_hms, grad_sigma_V, alpha_q)


def quality_correction_unchecked(J_hms, grad_sigma_V, alpha_q) -> np.ndarray:
    """quality_correction on checked arguments (the CLIK's update)."""
    dx = J_hms @ grad_sigma_V
    norm = math.sqrt(float(dx @ dx))
    if not (math.isfinite(norm) and norm > _DIRECTION_EPSILON):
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
