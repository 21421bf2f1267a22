"""Grasp analysis: grasp matrix, soft-synergy internal forces, force closure.

SynGrasp conventions throughout (hard-finger contacts, contact forces stacked
contact by contact, forces first then moments in a wrench):

* The grasp matrix G (6 x 3 n_c) maps the stacked contact forces lambda that
  the fingers apply to the object to the object wrench, G lambda.
* Internal forces are the contact forces in the null space of G. Their
  subspace controllable through soft synergies follows D. Prattichizzo,
  M. Malvezzi, M. Gabiccini and A. Bicchi, "On Motion and Force
  Controllability of Precision Grasps with Hands Actuated by Soft Synergies",
  IEEE Trans. Robotics 29(6), 2013.
* The force-closure cost is A. Bicchi's, as used by M. Gabiccini, A. Bicchi,
  D. Prattichizzo and M. Malvezzi, "On the role of hand synergies in the
  optimal choice of grasping forces", Autonomous Robots 31, 2011 (SynGrasp's
  SGVcost), and adopted as grasp quality index by "Synergy-based Control of
  Underactuated Anthropomorphic Hands" (SCHUNK S5FH), eq. (4). Its minimum
  over the internal forces, V* = min_y V(-G^+ w + E y), is the quality index
  (lower is better); here it is found by a damped Newton method with the
  analytic Hessian instead of SynGrasp's derivative-free fminsearch.

Contact normals point into the object (from the contact towards the object
centre by default), so a finger pushing on the object has lambda_i . n_i > 0.
Units are SI: m, N, N m, N/m, N m/rad.
"""

import math
from typing import NamedTuple

import numpy as np
import scipy.linalg

from drake_synergy import checks, small_linalg

# Regularisation of the contact-force norm in the derivatives of the cost:
# |lambda_i| is replaced by sqrt(|lambda_i|^2 + eps^2) (N) where its gradient
# lambda_i / |lambda_i| and Hessian are evaluated, so that both stay finite
# at lambda_i = 0 (the apex of the friction cone). Cost values use the exact
# norm; the derivative error is O(eps^2 / |lambda_i|^2) elsewhere.
_NORM_EPSILON = 1e-9
# Singular values of M = G K_s G^T below this fraction of the largest are
# treated as zero (a grasp matrix without full row rank, e.g. two contacts).
_GRASP_RANK_RTOL = 1e-12
# Default relative rank tolerance of internal_force_basis: sqrt(machine
# epsilon), well above the rounding that the solves leave in P, well below
# any physically controllable direction.
_BASIS_RANK_RTOL = math.sqrt(np.finfo(float).eps)
# Relative tolerance of the symmetry check of stiffness matrices.
_SYMMETRY_RTOL = 1e-9
# Relative tolerance of |normal| = 1 and of G E = 0.
_UNIT_TOLERANCE = 1e-6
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


def _check_stiffness(value, name, size):
    """Returns `value` as an SPD (size x size) matrix; a scalar c means c I."""
    value = np.asarray(value, dtype=float)
    if value.ndim == 0:
        if not (np.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be a positive scalar, got {value}")
        return float(value) * np.eye(size)
    value = checks.matrix(value, name, size, size)
    scale = np.abs(value).max(initial=0.0)
    if np.abs(value - value.T).max(initial=0.0) > _SYMMETRY_RTOL * scale:
        raise ValueError(f"{name} must be symmetric")
    try:
        np.linalg.cholesky(value)
    except np.linalg.LinAlgError:
        raise ValueError(f"{name} must be positive definite") from None
    return value


def _check_cost_parameters(mu, f_min, f_max, k=None):
    if not (math.isfinite(mu) and mu > 0.0):
        raise ValueError(f"mu must be a positive friction coefficient, got {mu}")
    if not (math.isfinite(f_min) and f_min >= 0.0):
        raise ValueError(f"f_min must be >= 0 N, got {f_min}")
    if not (math.isfinite(f_max) and f_max > f_min):
        raise ValueError(f"f_max must be > f_min = {f_min} N, got {f_max}")
    if k is not None and not (math.isfinite(k) and k > 0.0):
        raise ValueError(f"k must be > 0, got {k}")


def _check_normals(normals, n_contacts=None):
    normals = checks.points(normals, "normals")
    if n_contacts is not None and normals.shape[0] != n_contacts:
        raise ValueError(
            f"normals must have shape ({n_contacts}, 3), got {normals.shape}"
        )
    if np.abs(np.linalg.norm(normals, axis=1) - 1.0).max() > _UNIT_TOLERANCE:
        raise ValueError("normals must be unit vectors (one per row)")
    return normals


def _check_forces(forces, n_contacts):
    """Accepts (n_c, 3) or stacked (3 n_c,) contact forces; returns (n_c, 3)."""
    forces = np.asarray(forces, dtype=float)
    if forces.shape == (3 * n_contacts,):
        forces = forces.reshape(n_contacts, 3)
    if forces.shape != (n_contacts, 3):
        raise ValueError(
            f"forces must have shape ({n_contacts}, 3) or ({3 * n_contacts},), "
            f"got {forces.shape}"
        )
    if not np.all(np.isfinite(forces)):
        raise ValueError("forces must be finite")
    return forces


def grasp_matrix(points, center):
    """Grasp matrix of hard-finger contacts, G = [G_1 ... G_nc].

    Each block is G_i = [I3; S(c_i - o)], so that G lambda stacks the total
    force and the total moment about the object centre o.

    Args:
        points: Contact points c_i, shape (n_c, 3), m.
        center: Object reference point o, shape (3,), m.

    Returns:
        G, shape (6, 3 n_c).
    """
    points = checks.points(points, "points")
    center = checks.vector(center, "center", 3)
    n_contacts = points.shape[0]
    r = points - center
    G = np.zeros((6, 3 * n_contacts))
    for i, (x, y, z) in enumerate(r):
        G[0:3, 3 * i : 3 * i + 3] = np.eye(3)
        G[3:6, 3 * i : 3 * i + 3] = [[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]]
    return G


def default_normals(points, center):
    """Unit contact normals pointing from each contact towards the centre.

    Args:
        points: Contact points, shape (n_c, 3), m.
        center: Object centre, shape (3,), m.

    Returns:
        Normals, shape (n_c, 3).

    Raises:
        ValueError: if a contact point coincides with the centre.
    """
    points = checks.points(points, "points")
    center = checks.vector(center, "center", 3)
    inward = center - points
    lengths = np.linalg.norm(inward, axis=1)
    if np.any(lengths <= 1e-12 * max(1.0, np.abs(points).max())):
        raise ValueError("points must differ from center to define a normal")
    return inward / lengths[:, None]


def _solve_psd(M, B):
    """Returns M^+ B for a symmetric PSD M: the solution, or the min-norm
    least-squares one when M is singular (a rank-deficient grasp matrix)."""
    solution, *_ = scipy.linalg.lstsq(M, B, cond=_GRASP_RANK_RTOL)
    return solution


def synergy_internal_forces(G, J, S, Ks, Kq, Kz):
    """Internal contact forces produced by soft-synergy reference changes.

    The quasi-static soft-synergy model of Prattichizzo et al. (TRO 2013):
    G_K^+ = K_s G^T (G K_s G^T)^-1, P_q = (I - G_K^+ G) K_s J, U_q = J^T P_q,
    X = (U_q + K_q)^-1 K_q, Z = S^T U_q X S, Y = (Z + K_z)^-1 K_z and
    P = P_q X S Y, so that a synergy reference displacement dz_r produces the
    internal contact forces P dz_r (G P = 0). When G lacks full row rank (two
    contacts), (G K_s G^T)^-1 is the pseudo-inverse; G P = 0 still holds.

    Args:
        G: Grasp matrix, shape (6, 3 n_c).
        J: Contact (hand) Jacobian, shape (3 n_c, n_q), m/rad.
        S: Synergy matrix, shape (n_q, n_z).
        Ks: Contact stiffness, SPD (3 n_c, 3 n_c) or a positive scalar, N/m.
        Kq: Joint stiffness, SPD (n_q, n_q) or a positive scalar, N m/rad.
        Kz: Synergy stiffness, SPD (n_z, n_z) or a positive scalar.

    Returns:
        P, shape (3 n_c, n_z), N per unit synergy displacement.
    """
    G = checks.matrix(G, "G", rows=6)
    n_forces = G.shape[1]
    if n_forces == 0 or n_forces % 3:
        raise ValueError(f"G must have shape (6, 3 n_c) with n_c >= 1, got {G.shape}")
    J = checks.matrix(J, "J", rows=n_forces)
    n_q = J.shape[1]
    S = checks.matrix(S, "S", rows=n_q)
    n_z = S.shape[1]
    Ks = _check_stiffness(Ks, "Ks", n_forces)
    Kq = _check_stiffness(Kq, "Kq", n_q)
    Kz = _check_stiffness(Kz, "Kz", n_z)

    KsGt = Ks @ G.T
    # G_K^+ G = K_s G^T (G K_s G^T)^-1 G, by a solve with G K_s G^T.
    GK_plus_G = KsGt @ _solve_psd(G @ KsGt, G)
    P_q = (np.eye(n_forces) - GK_plus_G) @ Ks @ J
    U_q = J.T @ P_q
    # U_q is symmetric PSD in exact arithmetic; symmetrising removes the
    # rounding so that the SPD solves below apply.
    U_q = 0.5 * (U_q + U_q.T)
    X = scipy.linalg.solve(U_q + Kq, Kq, assume_a="pos")
    Z = S.T @ U_q @ X @ S
    Z = 0.5 * (Z + Z.T)
    Y = scipy.linalg.solve(Z + Kz, Kz, assume_a="pos")
    return P_q @ X @ S @ Y


def internal_force_basis(P, tol=None):
    """Orthonormal basis E of range(P), the controllable internal forces.

    The rank is the number of singular values of P above tol times the
    largest one.

    Args:
        P: Internal-force map, shape (3 n_c, n_z).
        tol: Relative rank tolerance; default sqrt(machine epsilon) (about
            1.5e-8), above the rounding that the solves of
            synergy_internal_forces leave in P.

    Returns:
        E, shape (3 n_c, r) with E^T E = I; r may be 0 (P = 0 or empty).
    """
    P = checks.matrix(P, "P")
    tol = _BASIS_RANK_RTOL if tol is None else float(tol)
    if not (math.isfinite(tol) and 0.0 <= tol < 1.0):
        raise ValueError(f"tol must be in [0, 1), got {tol}")
    if P.size == 0:
        return np.zeros((P.shape[0], 0))
    U, s, _ = np.linalg.svd(P, full_matrices=False)
    if s[0] == 0.0:
        return np.zeros((P.shape[0], 0))
    rank = int(np.count_nonzero(s > tol * s[0]))
    return U[:, :rank].copy()


def penalty_coefficients(k=0.01):
    """Coefficients (a, b, c) of the quadratic branch of eq. (4).

    a = 3 / (2 k^4), b = 4 / k^3, c = 3 / k^2 make a sigma^2 + b sigma + c
    meet 1 / (2 sigma^2) at sigma = -k with equal value, first and second
    derivative (C^2).

    Args:
        k: Constraint margin, > 0 (N).

    Returns:
        Tuple (a, b, c).
    """
    if not (math.isfinite(k) and k > 0.0):
        raise ValueError(f"k must be > 0, got {k}")
    return 1.5 / k**4, 4.0 / k**3, 3.0 / k**2


def _penalty(sigma, k, a, b, c):
    inner = sigma < -k
    # The barrier branch is only used where sigma < -k; clamping keeps the
    # discarded entries of np.where away from the pole at sigma = 0.
    inv = 1.0 / np.minimum(sigma, -k)
    return np.where(inner, 0.5 * inv * inv, (a * sigma + b) * sigma + c)


def _penalty_derivatives(sigma, k, a, b, c):
    inner = sigma < -k
    inv = 1.0 / np.minimum(sigma, -k)
    inv2 = inv * inv
    value = np.where(inner, 0.5 * inv2, (a * sigma + b) * sigma + c)
    first = np.where(inner, -inv2 * inv, 2.0 * a * sigma + b)
    second = np.where(inner, 3.0 * inv2 * inv2, 2.0 * a)
    return value, first, second


def force_closure_penalty(sigma, k=0.01):
    """Penalty V_ij of one constraint value, eq. (4).

    V_ij = 1 / (2 sigma^2) for sigma < -k (barrier inside the constraint with
    margin k), else a sigma^2 + b sigma + c (see penalty_coefficients).
    Positive, increasing, convex and C^2.

    Args:
        sigma: Constraint values (any shape), N.
        k: Margin, > 0 (N).

    Returns:
        Array of V_ij, same shape as sigma.
    """
    a, b, c = penalty_coefficients(k)
    return _penalty(np.asarray(sigma, dtype=float), k, a, b, c)


def force_closure_penalty_derivatives(sigma, k=0.01):
    """V_ij of eq. (4) and its first and second derivatives w.r.t. sigma.

    Args:
        sigma: Constraint values (any shape), N.
        k: Margin, > 0 (N).

    Returns:
        Tuple (V, dV/dsigma, d2V/dsigma2), each shaped like sigma.
    """
    a, b, c = penalty_coefficients(k)
    return _penalty_derivatives(np.asarray(sigma, dtype=float), k, a, b, c)


def _cost_terms(forces, normals, inv_sqrt, f_min, f_max, out):
    # (a * b).sum(axis=1): cheaper than einsum on a few contacts.
    norms = np.sqrt((forces * forces).sum(axis=1))
    normal_forces = (forces * normals).sum(axis=1)
    out[:, 0] = f_min - normal_forces
    out[:, 1] = norms - f_max
    out[:, 2] = norms * inv_sqrt - normal_forces
    return out


def force_closure_cost_terms(forces, normals, mu=0.8, f_min=1.0, f_max=30.0):
    """Constraint values sigma_ij of the force-closure cost (feasible: < 0).

    Per contact i: sigma_i1 = f_min - lambda_i . n_i (minimum normal force),
    sigma_i2 = |lambda_i| - f_max (maximum force magnitude), sigma_i3 =
    |lambda_i| / sqrt(1 + mu^2) - lambda_i . n_i (Coulomb friction cone).

    Args:
        forces: Contact forces lambda_i on the object, shape (n_c, 3) or
            stacked (3 n_c,), N.
        normals: Inward unit normals n_i, shape (n_c, 3).
        mu: Friction coefficient, > 0.
        f_min: Minimum normal force, >= 0 (N).
        f_max: Maximum force magnitude, > f_min (N).

    Returns:
        sigma, shape (n_c, 3), N.
    """
    _check_cost_parameters(mu, f_min, f_max)
    normals = _check_normals(normals)
    forces = _check_forces(forces, normals.shape[0])
    sigma = np.empty((normals.shape[0], 3))
    return _cost_terms(
        forces, normals, 1.0 / math.sqrt(1.0 + mu * mu), f_min, f_max, sigma
    )


def force_closure_cost(forces, normals, mu=0.8, f_min=1.0, f_max=30.0, k=0.01):
    """Force-closure cost V = sum_ij V_ij(sigma_ij), eq. (4).

    Args:
        forces: Contact forces, shape (n_c, 3) or stacked (3 n_c,), N.
        normals: Inward unit normals, shape (n_c, 3).
        mu: Friction coefficient, > 0.
        f_min: Minimum normal force, >= 0 (N).
        f_max: Maximum force magnitude, > f_min (N).
        k: Constraint margin, > 0 (N).

    Returns:
        V (1/N^2), > 0.
    """
    sigma = force_closure_cost_terms(forces, normals, mu, f_min, f_max)
    return float(force_closure_penalty(sigma, k).sum())


class _CostModel:
    """V(y) for lambda = lambda_0 + E y, with its gradient and Hessian in y.

    Precomputes what is constant over a minimisation; every method is
    vectorised over the contacts. With n_i the normal, u_i = lambda_i /
    |lambda_i| and c = 1 / sqrt(1 + mu^2), the constraint gradients w.r.t.
    lambda_i are -n_i, u_i and c u_i - n_i; the norm adds the curvature
    (I - u_i u_i^T) / |lambda_i| weighted by dV_i2 + c dV_i3.
    """

    def __init__(self, lambda_0, E, normals, mu, f_min, f_max, k):
        n_contacts = normals.shape[0]
        h = E.shape[1]
        self.n_contacts = n_contacts
        self.lambda_0 = lambda_0.reshape(n_contacts, 3)
        self.E = E
        self.E3 = E.reshape(n_contacts, 3, h)
        self.normals = normals
        self.c = 1.0 / math.sqrt(1.0 + mu * mu)
        self.f_min = f_min
        self.f_max = f_max
        self.k = k
        self.abc = penalty_coefficients(k)
        # n_i^T E_i and E_i^T E_i do not depend on y.
        self.normal_rows = np.einsum("ci,cih->ch", normals, self.E3)
        # As (n_c, h * h), for one matmul with the curvatures.
        self.block_grams = np.einsum("cih,cik->chk", self.E3, self.E3).reshape(
            n_contacts, h * h
        )
        self.h = h
        self.sigma = np.empty((n_contacts, 3))
        self.gradient_rows = np.empty((n_contacts, 3, h))

    def forces(self, y):
        return self.lambda_0 + (self.E @ y).reshape(self.n_contacts, 3)

    def value(self, y):
        sigma = _cost_terms(
            self.forces(y), self.normals, self.c, self.f_min, self.f_max, self.sigma
        )
        return float(_penalty(sigma, self.k, *self.abc).sum())

    def derivatives(self, y):
        """Returns (V, gradient (h,), Hessian (h, h)) at y."""
        forces = self.forces(y)
        squared = (forces * forces).sum(axis=1)
        norms = np.sqrt(squared)
        norms_eps = np.sqrt(squared + _NORM_EPSILON**2)
        normal_forces = (forces * self.normals).sum(axis=1)
        sigma = self.sigma
        sigma[:, 0] = self.f_min - normal_forces
        sigma[:, 1] = norms - self.f_max
        sigma[:, 2] = norms * self.c - normal_forces
        value, first, second = _penalty_derivatives(sigma, self.k, *self.abc)

        # Rows of d sigma_ij / d y: -n_i^T E_i, u_i^T E_i, c u_i^T E_i - n_i^T E_i.
        unit_rows = ((forces / norms_eps[:, None])[:, None, :] @ self.E3)[:, 0, :]
        rows = self.gradient_rows
        np.negative(self.normal_rows, out=rows[:, 0])
        rows[:, 1] = unit_rows
        np.subtract(self.c * unit_rows, self.normal_rows, out=rows[:, 2])

        flat = rows.reshape(-1, rows.shape[2])
        gradient = first.reshape(-1) @ flat
        hessian = (flat.T * second.reshape(-1)) @ flat
        curvature = (first[:, 1] + self.c * first[:, 2]) / norms_eps
        hessian += (curvature @ self.block_grams).reshape(self.h, self.h)
        hessian -= (unit_rows.T * curvature) @ unit_rows
        return float(value.sum()), gradient, hessian


def force_closure_cost_derivatives(
    forces, normals, mu=0.8, f_min=1.0, f_max=30.0, k=0.01
):
    """Force-closure cost with its analytic gradient and Hessian w.r.t. lambda.

    Derivatives use the regularised norm sqrt(|lambda_i|^2 + 1e-18 N^2), finite
    at lambda_i = 0. The Hessian is block diagonal (one 3 x 3 block a contact).

    Args:
        forces: Contact forces, shape (n_c, 3) or stacked (3 n_c,), N.
        normals: Inward unit normals, shape (n_c, 3).
        mu: Friction coefficient, > 0.
        f_min: Minimum normal force, >= 0 (N).
        f_max: Maximum force magnitude, > f_min (N).
        k: Constraint margin, > 0 (N).

    Returns:
        Tuple (V, gradient of shape (3 n_c,), Hessian of shape (3 n_c, 3 n_c)),
        in the stacked order of lambda.
    """
    _check_cost_parameters(mu, f_min, f_max, k)
    normals = _check_normals(normals)
    n_contacts = normals.shape[0]
    forces = _check_forces(forces, n_contacts)
    model = _CostModel(
        forces.reshape(-1), np.eye(3 * n_contacts), normals, mu, f_min, f_max, k
    )
    return model.derivatives(np.zeros(3 * n_contacts))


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


def _convex_hull_2d(points):
    """Counter-clockwise hull vertices of 2-D points (Andrew's monotone chain)."""
    order = np.lexsort((points[:, 1], points[:, 0]))
    sorted_points = [tuple(p) for p in points[order]]

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def chain(sequence):
        hull = []
        for p in sequence:
            while len(hull) >= 2 and cross(hull[-2], hull[-1], p) <= 0.0:
                hull.pop()
            hull.append(p)
        return hull

    lower = chain(sorted_points)
    upper = chain(reversed(sorted_points))
    return np.array(lower[:-1] + upper[:-1])


def contact_polygon_area(points):
    """Area of the contact polygon (grasp quality measure of Table II).

    The contacts are projected onto their best-fit (least-squares) plane and
    the area of their convex hull is returned; for three contacts it is the
    triangle area.

    Args:
        points: Contact points, shape (n_c, 3), m.

    Returns:
        Area (m^2); 0 for fewer than three or collinear contacts.
    """
    points = checks.points(points, "points")
    if points.shape[0] < 3:
        return 0.0
    centered = points - points.mean(axis=0)
    _, _, Vt = np.linalg.svd(centered, full_matrices=False)
    planar = centered @ Vt[:2].T
    hull = _convex_hull_2d(planar)
    if hull.shape[0] < 3:
        return 0.0
    x, y = hull[:, 0], hull[:, 1]
    return float(0.5 * abs(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


def distance_point_to_line(p, a, b):
    """Distance from p to the (infinite) line through a and b.

    Used for the bipodal grasp of Table II: distance from the object centroid
    to the line through the thumb and index contacts.

    Args:
        p: Point, shape (3,), m.
        a: First point on the line, shape (3,), m.
        b: Second point on the line, shape (3,), m; must differ from a.

    Returns:
        Distance |(p - a) x (b - a)| / |b - a| (m).
    """
    p = checks.vector(p, "p", 3)
    a = checks.vector(a, "a", 3)
    b = checks.vector(b, "b", 3)
    direction = b - a
    length = np.linalg.norm(direction)
    if length == 0.0:
        raise ValueError("a and b must be distinct points to define a line")
    return float(np.linalg.norm(np.cross(p - a, direction)) / length)
