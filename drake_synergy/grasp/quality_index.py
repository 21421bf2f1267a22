"""The grasp quality index V* = min_y V(-G^+ w + E y) (Ficuciello et al., eq. (4)).

V is convex in the internal-force coordinates y; V* is found by a damped
Newton method with the analytic Hessian and an Armijo line search (about 10
iterations), instead of SynGrasp's derivative-free fminsearch (100-300).
"""

import math
from typing import NamedTuple

import numpy as np

from drake_synergy import checks, small_linalg
from drake_synergy.grasp.force_closure import (
    _check_cost_parameters,
    _check_normals,
    _CostModel,
)
from drake_synergy.grasp.grasp_matrix import _GRASP_RANK_RTOL

# Relative tolerance of G E = 0.
_INTERNAL_TOLERANCE = 1e-6
# Relative wrench residual |G lambda + w| / |w| above which no contact forces
# balance the load (feasible = False).
_EQUILIBRIUM_RTOL = 1e-8
# Armijo sufficient-decrease constant and smallest step of the line search.
_ARMIJO = 1e-4
_MIN_STEP = 1e-12
# Relative rounding slack of V values (a few ulps of a sum of 3 n_c terms).
_ROUNDING = 1e-14
# Step expansion: tried when a full Newton step decreases V by more than this
# multiple of the decrease its quadratic model predicts; at most this many
# doublings.
_EXPANSION_RATIO = 1.2
_MAX_EXPANSIONS = 10
# ... and only while the predicted decrease exceeds this fraction of V, far
# above rounding.
_EXPANSION_MIN_DECREMENT = 1e-6
# Levenberg damping, relative to the mean Hessian diagonal: keeps the Newton
# system solvable when E is rank deficient (e.g. a synergy-mapped E S).
_HESSIAN_DAMPING = 1e-12


class ForceClosureQuality(NamedTuple):
    """Result of force_closure_quality.

    Attributes:
        v_star: The minimum V* of the force-closure cost (the quality index).
        y: Internal-force coordinates at the minimum, shape (h,).
        feasible: True when every constraint is strictly satisfied at the
            minimum (all sigma < 0) and the contact forces balance the load.
        iterations: Number of Newton steps taken.
    """

    v_star: float
    y: np.ndarray
    feasible: bool
    iterations: int


def _default_start(model, target_force):
    """y pushing every contact along its normal, or zeros if E cannot push.

    Along y = s E^T n (n: stacked normals) the mean normal force is set to
    target_force; the better of that point and y = 0 is returned.
    """
    h = model.E.shape[1]
    zeros = np.zeros(h)
    push = model.normal_rows.sum(axis=0)
    push_squared = float(push @ push)
    # |E^T n|^2 <= n_c |E|_F^2: below a tiny fraction of it E cannot push.
    if push_squared <= 1e-12 * model.n_contacts * float(np.sum(model.E**2)):
        return zeros
    current = float(np.einsum("ij,ij->", model.lambda_0, model.normals))
    y = ((model.n_contacts * target_force - current) / push_squared) * push
    return y if model.value(y) < model.value(zeros) else zeros


def _newton(model, y, tol, max_iter):
    """Damped Newton with Armijo backtracking; returns (y, V, iterations)."""
    h = y.shape[0]
    value = model.value(y) if max_iter == 0 else math.nan
    iterations = 0
    eye = np.eye(h)
    while iterations < max_iter:
        value, gradient, hessian = model.derivatives(y)
        damping = _HESSIAN_DAMPING * max(np.trace(hessian) / h, 1e-300)
        try:
            step = small_linalg.solve(hessian + damping * eye, -gradient)
        except small_linalg.LinAlgError:
            step = -gradient
        decrement = -float(gradient @ step)
        if not (math.isfinite(decrement) and decrement > 0.0):
            # The step is no descent direction (rounding): fall back on the
            # gradient; a zero gradient means the minimum is reached.
            step = -gradient
            decrement = float(gradient @ gradient)
        # decrement / 2 estimates V - V*: stop at relative suboptimality tol,
        # after one last full step (free in the region of quadratic
        # convergence; it refines y far below the tolerance on V). The step
        # comes from the analytic gradient, which resolves y better than V
        # values do: it is kept unless V rises beyond rounding.
        if 0.5 * decrement <= tol * value:
            candidate = y + step
            candidate_value = model.value(candidate)
            if candidate_value <= value * (1.0 + _ROUNDING):
                y, value = candidate, candidate_value
                iterations += 1
            break
        accepted = _line_search(model, y, value, step, decrement)
        if accepted is None:
            break
        y, value = accepted
        iterations += 1
    return y, value, iterations


def _line_search(model, y, value, step, decrement):
    """Armijo backtracking along step, with expansion; None if no decrease.

    A full step whose decrease beats the quadratic model's (decrement / 2)
    by a wide margin means that V is flatter than its model along the step:
    on the 1 / (2 sigma^2) branch a Newton step only scales sigma by 4/3.
    Then the step is doubled while V keeps falling.
    """
    t = 1.0
    while True:
        candidate = y + t * step
        candidate_value = model.value(candidate)
        if candidate_value <= value - _ARMIJO * t * decrement and (
            candidate_value < value
        ):
            break
        t *= 0.5
        if t < _MIN_STEP:
            return None
    predicted = 0.5 * decrement
    underestimated = value - candidate_value > _EXPANSION_RATIO * predicted
    if t == 1.0 and underestimated and predicted > _EXPANSION_MIN_DECREMENT * value:
        for _ in range(_MAX_EXPANSIONS):
            t *= 2.0
            longer = y + t * step
            longer_value = model.value(longer)
            if longer_value >= candidate_value:
                break
            candidate, candidate_value = longer, longer_value
    return candidate, candidate_value


def force_closure_quality(
    G,
    E,
    normals,
    w=None,
    mu=0.8,
    f_min=1.0,
    f_max=30.0,
    k=0.01,
    y0=None,
    tol=1e-10,
    max_iter=50,
):
    """Force-closure quality index V* = min_y V(lambda = -G^+ w + E y).

    G^+ is the Moore-Penrose pseudo-inverse: -G^+ w balances w when any
    contact forces can (else it is the least-squares force and the grasp is
    reported infeasible).

    V is convex in y (each V_ij is convex and increasing, each sigma_ij convex
    in lambda) and grows without bound as |E y| does, so the minimum exists;
    it is found by Newton's method with the analytic Hessian (a tiny
    Levenberg damping), Armijo backtracking, and the relative stopping test
    (Newton decrement)^2 / 2 <= tol V. An infeasible grasp is no error: its
    finite minimum is returned with feasible = False.

    Args:
        G: Grasp matrix, shape (6, 3 n_c).
        E: Internal-force basis, shape (3 n_c, h), G E = 0 (e.g.
            internal_force_basis(P), or a synergy-mapped basis); h may be 0.
        normals: Inward unit contact normals, shape (n_c, 3).
        w: External wrench on the object [force; moment about the centre of
            G], shape (6,), N and N m; default zero.
        mu: Friction coefficient, > 0.
        f_min: Minimum normal force, >= 0 (N).
        f_max: Maximum force magnitude, > f_min (N).
        k: Constraint margin, > 0 (N).
        y0: Warm start, shape (h,) (e.g. the previous control tick's y);
            default: the internal force along E^T n (n: stacked normals)
            giving a mean normal force sqrt(max(f_min, f_max / 1000) f_max)
            if it beats y = 0, else y = 0.
        tol: Relative suboptimality at which the iteration stops, > 0.
        max_iter: Maximum number of Newton steps, >= 0.

    Returns:
        ForceClosureQuality(v_star, y, feasible, iterations).
    """
    _check_cost_parameters(mu, f_min, f_max, k)
    G = checks.matrix(G, "G", rows=6)
    n_forces = G.shape[1]
    if n_forces == 0 or n_forces % 3:
        raise ValueError(f"G must have shape (6, 3 n_c) with n_c >= 1, got {G.shape}")
    normals = _check_normals(normals, n_forces // 3)
    E = checks.matrix(E, "E", rows=n_forces)
    h = E.shape[1]
    w = np.zeros(6) if w is None else checks.vector(w, "w", 6)
    if not (math.isfinite(tol) and tol > 0.0):
        raise ValueError(f"tol must be > 0, got {tol}")
    if int(max_iter) != max_iter or max_iter < 0:
        raise ValueError(f"max_iter must be an integer >= 0, got {max_iter}")
    scale = np.abs(G).max() * max(np.abs(E).max(initial=0.0), 1e-300)
    if h and np.abs(G @ E).max() > _INTERNAL_TOLERANCE * scale:
        raise ValueError("E must hold internal forces: G E = 0")
    if y0 is not None:
        y0 = checks.vector(y0, "y0", h)
    return _force_closure_quality(
        G, E, normals, w, mu, f_min, f_max, k, y0, tol, max_iter
    )


def _balancing_forces(G, w):
    """lambda_0 = -G^+ w, the least-squares contact forces that balance the
    load w, and whether they do (|G lambda_0 + w| within _EQUILIBRIUM_RTOL)."""
    lambda_0 = -small_linalg.lstsq(G, w, _GRASP_RANK_RTOL)
    residual = G @ lambda_0 + w
    balanced = math.sqrt(residual @ residual) <= _EQUILIBRIUM_RTOL * math.sqrt(w @ w)
    return lambda_0, balanced


def _force_closure_quality(G, E, normals, w, mu, f_min, f_max, k, y0, tol, max_iter):
    """force_closure_quality without its argument checks: the arrays must
    already be float arrays of the checked shapes, finite, with unit normals
    and G E = 0, the parameters in range (callers that validated them once,
    such as a controller's quality refresh, use it on their hot path)."""
    h = E.shape[1]
    lambda_0, balanced = _balancing_forces(G, w)
    model = _CostModel(lambda_0, E, normals, mu, f_min, f_max, k)
    if y0 is None:
        target = math.sqrt(max(f_min, 1e-3 * f_max) * f_max)
        y = _default_start(model, target) if h else np.zeros(0)
    else:
        y = np.array(y0, dtype=float)
    iterations = 0
    if h:
        y, _, iterations = _newton(model, y, tol, int(max_iter))
    value = model.value(y)  # also leaves model.sigma at the returned y
    feasible = bool(balanced and np.all(model.sigma < 0.0))
    return ForceClosureQuality(value, y, feasible, iterations)
