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

from drake_synergy.hands import models
from drake_synergy.hands.fingertip_chains import (
    ClosedFormFingertips,
    motor_fingertip_kernel,
)
from drake_synergy.jit import readonly
from drake_synergy.s5fh import clik_kernels
from drake_synergy.s5fh.motor_model import motor_range

# Default multiplier of the sampled maximum of |J_hms| (see
# synergy_jacobian_norm_bound): the samples only bound the supremum from
# below, and |J_hms| varies by a few percent between neighbouring samples.
DEFAULT_SAFETY_FACTOR = 1.1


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
    out = np.zeros(tips.size) if out is None else out
    if out.shape != (tips.size,) or out.dtype != float:
        raise ValueError(f"out must be a float64 array of shape ({tips.size},)")
    clik_kernels.centroid_correction_kernel(
        np.ascontiguousarray(tips).reshape(-1),
        employed.astype(float),
        float(alpha_c),
        out,
    )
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
    # Read-only: the specialisation clik_tick_kernel's call compiles.
    grad_sigma_V = readonly(np.ascontiguousarray(grad_sigma_V, dtype=float))
    if J_hms.ndim != 2 or grad_sigma_V.shape != (J_hms.shape[1],):
        raise ValueError(
            "J_hms must have shape (n_x, n_s) and grad_sigma_V shape (n_s,), "
            f"got {J_hms.shape} and {grad_sigma_V.shape}"
        )
    out = np.empty(J_hms.shape[0])
    clik_kernels.quality_correction_kernel(
        np.ascontiguousarray(J_hms),
        np.ascontiguousarray(grad_sigma_V),
        float(alpha_q),
        out,
    )
    return out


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
    J_hms = np.ascontiguousarray(J_hms, dtype=float)
    x_r = np.ascontiguousarray(x_r, dtype=float)
    x = np.ascontiguousarray(x, dtype=float)
    if J_hms.ndim != 2 or x_r.shape != (J_hms.shape[0],) or x.shape != x_r.shape:
        raise ValueError(
            "J_hms must have shape (n_x, n_s), x_r and x shape (n_x,), got "
            f"{J_hms.shape}, {x_r.shape} and {x.shape}"
        )
    out = np.empty(J_hms.shape[1])
    clik_kernels.sigma_rate_kernel(J_hms, float(K_gain), x_r, x, out)
    return out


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

    The closed-form fingertip chains of the hand's definition
    (hands.fingertip_chains, equal to the MultibodyPlant's to 1e-12) with
    the palm at the origin, so everything is in the palm frame:
    set_motors(m) poses them at q = S_m m and computes, in one compiled
    call, the tips x, J_h = dx/dq and the motor Jacobian J_hm = J_h S_m of
    eq. (2); tips() and the Jacobians then read that pose.

    Args:
        spec: The S5FH HandSpec.
    """

    def __init__(self, spec: models.HandSpec | None = None):
        spec = spec if spec is not None else models.hand_spec("schunk_s5fh")
        self.spec = spec
        self.S_m = np.ascontiguousarray(spec.S_m, dtype=float)
        self.lower, self.upper = motor_range(spec)
        self._fingertips = ClosedFormFingertips(spec, C=self.S_m)
        self._q = np.zeros(len(spec.joint_names))
        self._m = np.zeros(self.S_m.shape[1])
        c, f = self._fingertips.chains, self._fingertips
        self._chain_arguments = (c.X_PJ, c.axes, c.joints, c.finger_start, c.X_LT)
        self._outputs = (self._q, f.tips, f.J_q, f.J_theta)
        self._X_WP = np.eye(4)
        self.set_motors(self._m)

    @property
    def n_fingers(self) -> int:
        return self._fingertips.tips.shape[0]

    def set_motors(self, m) -> None:
        """Poses the calculator at q = S_m m (m (9,), rad)."""
        self._m[:] = m
        motor_fingertip_kernel(
            self._m, self.S_m, self._X_WP, *self._chain_arguments, *self._outputs
        )

    def tips(self) -> np.ndarray:
        """Fingertip positions (n_f, 3) in the palm frame (a view of an
        internal buffer, valid until the next set_motors)."""
        return self._fingertips.tips

    def joint_jacobian(self) -> np.ndarray:
        """J_h (3 n_f, 20): stacked tip Jacobian w.r.t. q̇ (joint order of the
        spec), palm frame (an internal buffer, valid until the next
        set_motors)."""
        return self._fingertips.J_q

    def motor_jacobian(self) -> np.ndarray:
        """J_hm = J_h S_m (3 n_f, 9), eq. (2) (a new array)."""
        return self._fingertips.J_theta.copy()

    def motor_jacobian_buffer(self) -> np.ndarray:
        """J_hm as motor_jacobian, the internal buffer (valid until the next
        set_motors)."""
        return self._fingertips.J_theta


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
