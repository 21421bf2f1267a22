"""The grasp quality index V* = min_y V(-G^+ w + E y) (Ficuciello et al., eq. (4)).

V is convex in the internal-force coordinates y; V* is found by a damped
Newton method with the analytic Hessian and an Armijo line search (about 10
iterations), instead of SynGrasp's derivative-free fminsearch (100-300).
"""

import math
from typing import NamedTuple

import numpy as np

from drake_synergy import checks
from drake_synergy.grasp.force_closure import (
    _check_cost_parameters,
    _check_normals,
    cost_derivatives_kernel,
    cost_value_kernel,
)
from drake_synergy.grasp.grasp_matrix import _GRASP_RANK_RTOL
from drake_synergy.jit import kernel
from drake_synergy.linalg_kernels import back_substitute, jacobi_svd

# Relative tolerance of G E = 0.
_INTERNAL_TOLERANCE = 1e-6
# Relative wrench residual |G lambda + w| / |w| above which no contact forces
# balance the load (feasible = False).
EQUILIBRIUM_RTOL = 1e-8
# Armijo sufficient-decrease constant and smallest step of the line search.
ARMIJO = 1e-4
MIN_STEP = 1e-12
# Relative rounding slack of V values (a few ulps of a sum of 3 n_c terms).
ROUNDING = 1e-14
# Step expansion: tried when a full Newton step decreases V by more than this
# multiple of the decrease its quadratic model predicts; at most this many
# doublings.
EXPANSION_RATIO = 1.2
MAX_EXPANSIONS = 10
# ... and only while the predicted decrease exceeds this fraction of V, far
# above rounding.
EXPANSION_MIN_DECREMENT = 1e-6
# Levenberg damping, relative to the mean Hessian diagonal: keeps the Newton
# system solvable when E is rank deficient (e.g. a synergy-mapped E S).
HESSIAN_DAMPING = 1e-12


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


@kernel
def _lu_solve_kernel(A, b, x):
    """x with A x = b by LU with partial pivoting (LAPACK's dgesv); False on
    an exactly singular A (A is overwritten)."""
    n = A.shape[0]
    for i in range(n):
        x[i] = b[i]
    for j in range(n):
        pivot = j
        for i in range(j + 1, n):
            if abs(A[i, j]) > abs(A[pivot, j]):
                pivot = i
        if A[pivot, j] == 0.0 or not math.isfinite(A[pivot, j]):
            return False
        if pivot != j:
            for q in range(n):
                A[j, q], A[pivot, q] = A[pivot, q], A[j, q]
            x[j], x[pivot] = x[pivot], x[j]
        for i in range(j + 1, n):
            factor = A[i, j] / A[j, j]
            for q in range(j + 1, n):
                A[i, q] -= factor * A[j, q]
            x[i] -= factor * x[j]
    back_substitute(A, x)
    return True


@kernel
def _default_start_kernel(lambda_0, E, normals, c, f_min, f_max, k, target, y, sigma):
    """y pushing every contact along its normal, or zeros if E cannot push:
    along y = s E^T n (n the stacked normals) the mean normal force is
    ``target``; the better of that point and y = 0 (written into y)."""
    n, h = normals.shape[0], E.shape[1]
    push = np.zeros(h)
    energy, current = 0.0, 0.0
    for r in range(3 * n):
        current += lambda_0[r] * normals[r // 3, r % 3]
        for j in range(h):
            push[j] += normals[r // 3, r % 3] * E[r, j]
            energy += E[r, j] * E[r, j]
    push_squared = 0.0
    for j in range(h):
        push_squared += push[j] * push[j]
        y[j] = 0.0
    # |E^T n|^2 <= n_c |E|_F^2: below a tiny fraction of it E cannot push.
    if push_squared <= 1e-12 * n * energy:
        return
    zero_value = cost_value_kernel(lambda_0, E, y, normals, c, f_min, f_max, k, sigma)
    scale = (n * target - current) / push_squared
    for j in range(h):
        push[j] *= scale
    if cost_value_kernel(lambda_0, E, push, normals, c, f_min, f_max, k, sigma) < (
        zero_value
    ):
        for j in range(h):
            y[j] = push[j]


@kernel
def _line_search_kernel(
    lambda_0, E, normals, c, f_min, f_max, k, y, value, step, decrement, sigma
):
    """Armijo backtracking along step, with expansion: writes the accepted
    point into y and returns its V, or returns NaN (y untouched).

    A full step whose decrease beats the quadratic model's (decrement / 2)
    by a wide margin means that V is flatter than its model along the step:
    on the 1 / (2 sigma^2) branch a Newton step only scales sigma by 4/3.
    Then the step is doubled while V keeps falling.
    """
    h = y.shape[0]
    candidate, longer = np.empty(h), np.empty(h)
    t = 1.0
    while True:
        for j in range(h):
            candidate[j] = y[j] + t * step[j]
        candidate_value = cost_value_kernel(
            lambda_0, E, candidate, normals, c, f_min, f_max, k, sigma
        )
        if candidate_value <= value - ARMIJO * t * decrement and (
            candidate_value < value
        ):
            break
        t *= 0.5
        if t < MIN_STEP:
            return math.nan
    predicted = 0.5 * decrement
    underestimated = value - candidate_value > EXPANSION_RATIO * predicted
    if t == 1.0 and underestimated and predicted > EXPANSION_MIN_DECREMENT * value:
        for _ in range(MAX_EXPANSIONS):
            t *= 2.0
            for j in range(h):
                longer[j] = y[j] + t * step[j]
            longer_value = cost_value_kernel(
                lambda_0, E, longer, normals, c, f_min, f_max, k, sigma
            )
            if longer_value >= candidate_value:
                break
            # Copies as loops, here and in newton_kernel: a slice assignment
            # from an array (candidate[:] = longer) has numba compile its
            # shape-mismatch message, str formatting, ~3 s of a first run.
            for j in range(h):
                candidate[j] = longer[j]
            candidate_value = longer_value
    for j in range(h):
        y[j] = candidate[j]
    return candidate_value


@kernel
def newton_kernel(lambda_0, E, normals, c, f_min, f_max, k, y, tol, max_iter, sigma):
    """V* = min_y V(lambda_0 + E y) by damped Newton with Armijo backtracking
    from y (overwritten with the minimiser); returns (V*, iterations) and
    leaves sigma_ij at the minimiser in ``sigma``.

    Stops when (Newton decrement)^2 / 2 <= tol V, after one last full step
    (kept unless V rises beyond rounding: the analytic gradient resolves y
    better than V values do). A step that is no descent direction falls
    back on the gradient.
    """
    h = y.shape[0]
    gradient, hessian = np.empty(h), np.empty((h, h))
    step, negative, candidate = np.empty(h), np.empty(h), np.empty(h)
    iterations = 0
    while iterations < max_iter:
        value = cost_derivatives_kernel(
            lambda_0, E, y, normals, c, f_min, f_max, k, gradient, hessian
        )
        trace = 0.0
        for j in range(h):
            trace += hessian[j, j]
            negative[j] = -gradient[j]
        damping = HESSIAN_DAMPING * max(trace / h, 1e-300)
        for j in range(h):
            hessian[j, j] += damping
        if not _lu_solve_kernel(hessian, negative, step):
            for j in range(h):
                step[j] = negative[j]
        decrement = 0.0
        for j in range(h):
            decrement -= gradient[j] * step[j]
        if not (math.isfinite(decrement) and decrement > 0.0):
            for j in range(h):
                step[j] = negative[j]
            decrement = 0.0
            for j in range(h):
                decrement += gradient[j] * gradient[j]
        if 0.5 * decrement <= tol * value:
            for j in range(h):
                candidate[j] = y[j] + step[j]
            candidate_value = cost_value_kernel(
                lambda_0, E, candidate, normals, c, f_min, f_max, k, sigma
            )
            if candidate_value <= value * (1.0 + ROUNDING):
                for j in range(h):
                    y[j] = candidate[j]
                iterations += 1
            break
        accepted = _line_search_kernel(
            lambda_0, E, normals, c, f_min, f_max, k, y, value, step, decrement, sigma
        )
        if math.isnan(accepted):
            break
        iterations += 1
    value = cost_value_kernel(lambda_0, E, y, normals, c, f_min, f_max, k, sigma)
    return value, iterations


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


@kernel
def balancing_forces_kernel(GT, U_G, s_G, V_G, rank, w, equilibrium_rtol, lambda_0):
    """lambda_0 = -G^+ w (into lambda_0), the least-squares contact forces
    that balance the load w, from the SVD G^T = U_G diag(s_G) V_G^T (its
    first ``rank`` singular values kept); True when they do balance it
    (|G lambda_0 + w| <= equilibrium_rtol |w|)."""
    m = GT.shape[0]
    for i in range(m):
        lambda_0[i] = 0.0
    for j in range(rank):
        coefficient = 0.0
        for i in range(6):
            coefficient += V_G[i, j] * w[i]
        coefficient /= s_G[j]
        for i in range(m):
            lambda_0[i] -= U_G[i, j] * coefficient
    residual, load = 0.0, 0.0
    for r in range(6):
        total = w[r]
        for i in range(m):
            total += GT[i, r] * lambda_0[i]
        residual += total * total
        load += w[r] * w[r]
    return math.sqrt(residual) <= equilibrium_rtol * math.sqrt(load)


@kernel
def _balancing_forces_kernel(GT, w, grasp_rtol, equilibrium_rtol, lambda_0):
    m = GT.shape[0]
    U_G, s_G, V_G = np.empty((m, 6)), np.empty(6), np.empty((6, 6))
    jacobi_svd(GT, U_G, s_G, V_G)
    # An int64 from the start: a literal 0 would have numba type the call
    # below twice (rank as Literal[int](0), then as int64).
    rank = np.int64(0)
    for j in range(6):
        if s_G[j] > grasp_rtol * s_G[0]:
            rank += 1
    return balancing_forces_kernel(
        GT, U_G, s_G, V_G, rank, w, equilibrium_rtol, lambda_0
    )


def _balancing_forces(G, w):
    """lambda_0 = -G^+ w and whether it balances w (balancing_forces_kernel;
    singular values of G below _GRASP_RANK_RTOL s_max treated as zero, the
    rule of numpy.linalg.lstsq)."""
    lambda_0 = np.empty(G.shape[1])
    balanced = _balancing_forces_kernel(
        np.ascontiguousarray(G.T), np.ascontiguousarray(w, dtype=float),
        _GRASP_RANK_RTOL, EQUILIBRIUM_RTOL, lambda_0,
    )  # fmt: skip
    return lambda_0, bool(balanced)


def _force_closure_quality(G, E, normals, w, mu, f_min, f_max, k, y0, tol, max_iter):
    """force_closure_quality without its argument checks: the arrays must
    already be float arrays of the checked shapes, finite, with unit normals
    and G E = 0, the parameters in range (callers that validated them once,
    such as a controller's quality refresh, use it on their hot path)."""
    h = E.shape[1]
    lambda_0, balanced = _balancing_forces(G, w)
    E = np.ascontiguousarray(E)
    normals = np.ascontiguousarray(normals)
    c = 1.0 / math.sqrt(1.0 + mu * mu)
    sigma = np.empty((normals.shape[0], 3))
    if y0 is None:
        y = np.zeros(h)
        if h:
            target = math.sqrt(max(f_min, 1e-3 * f_max) * f_max)
            _default_start_kernel(
                lambda_0, E, normals, c, f_min, f_max, k, target, y, sigma
            )
    else:
        y = np.array(y0, dtype=float)
    value, iterations = newton_kernel(
        lambda_0, E, normals, c, f_min, f_max, k, y, tol, int(max_iter) if h else 0,
        sigma,
    )  # fmt: skip
    feasible = bool(balanced and np.all(sigma < 0.0))
    return ForceClosureQuality(value, y, feasible, iterations)
