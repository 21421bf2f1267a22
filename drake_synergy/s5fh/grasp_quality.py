"""The grasp quality model behind the CLIK's gradient (Ficuciello et al. eqs. (4)-(8)).

V is the force-closure cost of eq. (4) at a synergy posture, with the
synergy-limited internal forces E_s, in SynGrasp conventions (see
``drake_synergy.grasp``); its sigma-gradient drives dx_q of eq. (8).
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from drake_synergy.grasp import grasp_matrix, quality_index, synergy_quality_kernel
from drake_synergy.jit import readonly
from drake_synergy.s5fh.motor_model import GRAVITY
from drake_synergy.s5fh.synergy_clik import S5fhKinematics

PERTURBED_NEWTON_STEPS = 0
# Newton steps of the CLIK's warm-started centre solve in a gradient
# refresh (S5fhSynergyClik): started at the previous refresh's optimum, one
# step tracks V* to ~1e-8 relative for a synergy move of 0.01 rad between
# refreshes (1e-6 for 0.03 rad; the moves of one 20 ms refresh are smaller)
# and bounds the tick's cost; Table II's V* change by < 1 %.
CENTRE_NEWTON_STEPS = 1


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
    G = np.asarray(G, dtype=float)
    E, *_ = synergy_quality_kernel.internal_force_basis_kernel(
        np.ascontiguousarray(G.T),
        np.ascontiguousarray(J, dtype=float),
        np.ascontiguousarray(S, dtype=float),
        float(contact_stiffness),
        float(joint_stiffness),
        grasp_matrix._GRASP_RANK_RTOL,
        grasp_matrix._BASIS_RANK_RTOL,
    )
    return E


def evaluate_quality(points, center, normals, J, S, model, wrench, warm, max_iter):
    """One V* evaluation (grasp.synergy_quality_kernel) on float arrays of
    checked shapes: returns (V*, internal forces E y*, feasible, contact
    forces (n_c, 3), sigma_ij (n_c, 3)). ``warm``: internal forces of a
    nearby posture (3 n_c,) or None; with max_iter = 0 and a warm start, V
    at those forces without a solve."""
    n = points.shape[0]
    forces, sigma = np.empty(3 * n), np.empty((n, 3))
    has_warm = warm is not None and np.shape(warm) == (3 * n,)
    v, internal, feasible = synergy_quality_kernel.synergy_quality_kernel(
        np.ascontiguousarray(points, dtype=float),
        np.ascontiguousarray(center, dtype=float),
        np.ascontiguousarray(normals, dtype=float),
        np.ascontiguousarray(J, dtype=float),
        S,
        model.contact_stiffness,
        model.joint_stiffness,
        wrench,
        grasp_matrix._GRASP_RANK_RTOL,
        grasp_matrix._BASIS_RANK_RTOL,
        quality_index.EQUILIBRIUM_RTOL,
        readonly(np.ascontiguousarray(warm, dtype=float) if has_warm else forces),
        has_warm,
        int(max_iter) if has_warm else max(int(max_iter), 0),
        model.tol,
        1.0 / math.sqrt(1.0 + model.mu * model.mu),
        model.f_min,
        model.f_max,
        model.margin,
        math.sqrt(max(model.f_min, 1e-3 * model.f_max) * model.f_max),
        forces,
        sigma,
    )
    return v, internal, bool(feasible), forces.reshape(n, 3), sigma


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
    evaluate = _quality_evaluator(kinematics, S_s, motor_mean, employed, model)
    return evaluate(sigma, internal_forces0, max_iter)


def _quality_evaluator(kinematics, S_s, motor_mean, employed, model):
    """The _QualityEvaluator of synergy_quality's constant arguments, checked."""
    model = model if model is not None else GraspQualityModel()
    employed = np.asarray(employed, dtype=bool)
    if employed.shape != (kinematics.n_fingers,) or employed.sum() < 2:
        raise ValueError(
            f"employed must be a bool array of shape ({kinematics.n_fingers},) "
            "with at least two fingers employed (the contacts of the grasp)"
        )
    S_s = np.asarray(S_s, dtype=float)
    return _QualityEvaluator(kinematics, S_s, motor_mean, employed, model)


class _QualityEvaluator:
    """synergy_quality with its constant arguments validated and its
    constants precomputed once (S_m S_s, the employed rows, w), for a
    controller's per-tick use: one compiled evaluation (evaluate_quality;
    the posture's G, E and normals are valid by construction for a finite
    sigma, the caller checks what it computes from the result)."""

    def __init__(self, kinematics, S_s, motor_mean, employed, model):
        self.kinematics = kinematics
        self.S_s = S_s
        self.motor_mean = np.asarray(motor_mean, dtype=float)
        self.fingers = np.flatnonzero(employed)
        self.rows = np.flatnonzero(np.repeat(employed, 3))
        self.S = np.ascontiguousarray(kinematics.S_m @ S_s)
        self.model = model
        self.wrench = model.wrench()
        self.n_forces = 3 * len(self.fingers)

    def __call__(self, sigma, internal_forces0=None, max_iter=50):
        kinematics = self.kinematics
        kinematics.set_motors(self.S_s @ sigma + self.motor_mean)
        points = kinematics.tips()[self.fingers]
        J = kinematics.joint_jacobian()[self.rows]
        center = points.sum(axis=0) * (1.0 / len(points))
        inward = center - points
        normals = inward / np.sqrt((inward * inward).sum(axis=1))[:, None]
        v, internal, feasible, _, _ = evaluate_quality(
            points, center, normals, J, self.S, self.model, self.wrench,
            internal_forces0, max_iter,
        )  # fmt: skip
        return SynergyQuality(v, internal, feasible)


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
    (2 n_s evaluations by synergy_quality's one evaluator, each
    warm-started from the optimal internal forces at sigma).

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
    evaluate = _quality_evaluator(kinematics, S_s, motor_mean, employed, model)
    center = evaluate(sigma, internal_forces0)
    warm = center.internal_forces
    steps = 50 if newton_steps is None else newton_steps
    gradient = np.empty(sigma.shape[0])
    step = np.zeros(sigma.shape[0])
    for i in range(sigma.shape[0]):
        step[i] = h
        plus = evaluate(sigma + step, warm, steps).v_star
        minus = evaluate(sigma - step, warm, steps).v_star
        gradient[i] = (plus - minus) / (2.0 * h)
        step[i] = 0.0
    return gradient, center
