"""The force-closure cost V of Ficuciello et al. eq. (4) (SynGrasp's SGVcost).

The cost is A. Bicchi's, as used by M. Gabiccini, A. Bicchi, D. Prattichizzo
and M. Malvezzi, "On the role of hand synergies in the optimal choice of
grasping forces", Autonomous Robots 31, 2011: per contact sigma_i1 = f_min -
lambda_i . n_i, sigma_i2 = |lambda_i| - f_max, sigma_i3 = |lambda_i| /
sqrt(1 + mu^2) - lambda_i . n_i (feasible: sigma < 0), each penalised by
1/(2 sigma^2) below -k and by a C^2 quadratic above. Contact normals point
into the object, so a finger pushing on the object has lambda_i . n_i > 0.
"""

import math

import numpy as np

from drake_synergy import checks
from drake_synergy.jit import kernel

# Regularisation of the contact-force norm in the derivatives of the cost:
# |lambda_i| is replaced by sqrt(|lambda_i|^2 + eps^2) (N) where its gradient
# lambda_i / |lambda_i| and Hessian are evaluated, so that both stay finite
# at lambda_i = 0 (the apex of the friction cone). Cost values use the exact
# norm; the derivative error is O(eps^2 / |lambda_i|^2) elsewhere.
NORM_EPSILON = 1e-9


# Relative tolerance of |normal| = 1.
_UNIT_TOLERANCE = 1e-6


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


@kernel
def penalty_kernel(sigma, k, a, b, c):
    """V_ij of eq. (4) for one constraint value: 1 / (2 sigma^2) below -k,
    a sigma^2 + b sigma + c above."""
    if sigma < -k:
        return 0.5 / (sigma * sigma)
    return (a * sigma + b) * sigma + c


@kernel
def penalty_derivatives_kernel(sigma, k, a, b, c):
    """(V_ij, dV_ij/dsigma, d2V_ij/dsigma2) of eq. (4) at one value."""
    if sigma < -k:
        inv = 1.0 / sigma
        inv2 = inv * inv
        return 0.5 * inv2, -inv2 * inv, 3.0 * inv2 * inv2
    return (a * sigma + b) * sigma + c, 2.0 * a * sigma + b, 2.0 * a


@kernel
def _penalties_kernel(sigma, k, a, b, c, value, first, second):
    for i in range(sigma.shape[0]):
        value[i], first[i], second[i] = penalty_derivatives_kernel(sigma[i], k, a, b, c)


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
    return force_closure_penalty_derivatives(sigma, k)[0]


def force_closure_penalty_derivatives(sigma, k=0.01):
    """V_ij of eq. (4) and its first and second derivatives w.r.t. sigma.

    Args:
        sigma: Constraint values (any shape), N.
        k: Margin, > 0 (N).

    Returns:
        Tuple (V, dV/dsigma, d2V/dsigma2), each shaped like sigma.
    """
    a, b, c = penalty_coefficients(k)
    sigma = np.asarray(sigma, dtype=float)
    flat = np.ascontiguousarray(sigma.reshape(-1))
    value, first, second = (np.empty(flat.shape) for _ in range(3))
    _penalties_kernel(flat, k, a, b, c, value, first, second)
    return tuple(x.reshape(sigma.shape) for x in (value, first, second))


@kernel
def cost_terms_kernel(forces, normals, c, f_min, f_max, out):
    """sigma_ij (n_c, 3) of eq. (4) for forces and normals (n_c, 3), c =
    1 / sqrt(1 + mu^2): f_min - lambda_i . n_i, |lambda_i| - f_max and
    c |lambda_i| - lambda_i . n_i."""
    for i in range(forces.shape[0]):
        f0, f1, f2 = forces[i, 0], forces[i, 1], forces[i, 2]
        norm = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
        normal_force = f0 * normals[i, 0] + f1 * normals[i, 1] + f2 * normals[i, 2]
        out[i, 0] = f_min - normal_force
        out[i, 1] = norm - f_max
        out[i, 2] = norm * c - normal_force


@kernel
def cost_value_kernel(lambda_0, E, y, normals, c, f_min, f_max, k, sigma):
    """V = sum_ij V_ij(sigma_ij) at lambda = lambda_0 + E y (lambda_0 (3 n_c,),
    E (3 n_c, h)); leaves sigma_ij in ``sigma`` (n_c, 3)."""
    a, b, cc = 1.5 / k**4, 4.0 / k**3, 3.0 / k**2
    n = normals.shape[0]
    forces = np.empty((n, 3))
    for r in range(3 * n):
        total = lambda_0[r]
        for j in range(E.shape[1]):
            total += E[r, j] * y[j]
        forces[r // 3, r % 3] = total
    cost_terms_kernel(forces, normals, c, f_min, f_max, sigma)
    value = 0.0
    for i in range(n):
        for j in range(3):
            value += penalty_kernel(sigma[i, j], k, a, b, cc)
    return value


@kernel
def cost_derivatives_kernel(
    lambda_0, E, y, normals, c, f_min, f_max, k, gradient, hessian
):
    """V, its gradient (h,) and Hessian (h, h) in y at lambda = lambda_0 + E y.

    With u_i = lambda_i / |lambda_i|_eps (|.|_eps = sqrt(|.|^2 + eps^2)), the
    rows d sigma_ij / d y are -n_i^T E_i, u_i^T E_i and c u_i^T E_i - n_i^T
    E_i; the norm's curvature adds (dV_i2 + c dV_i3) / |lambda_i|_eps
    (E_i^T E_i - (u_i^T E_i)^T u_i^T E_i).
    """
    a, b, cc = 1.5 / k**4, 4.0 / k**3, 3.0 / k**2
    n, h = normals.shape[0], E.shape[1]
    for p in range(h):
        gradient[p] = 0.0
        for q in range(h):
            hessian[p, q] = 0.0
    normal_row, unit_row = np.empty(h), np.empty(h)
    rows = np.empty((3, h))
    value = 0.0
    for i in range(n):
        f = np.empty(3)
        for d in range(3):
            total = lambda_0[3 * i + d]
            for j in range(h):
                total += E[3 * i + d, j] * y[j]
            f[d] = total
        squared = f[0] * f[0] + f[1] * f[1] + f[2] * f[2]
        norm = math.sqrt(squared)
        norm_eps = math.sqrt(squared + NORM_EPSILON * NORM_EPSILON)
        normal_force = (
            f[0] * normals[i, 0] + f[1] * normals[i, 1] + f[2] * normals[i, 2]
        )
        v0, d0, s0 = penalty_derivatives_kernel(f_min - normal_force, k, a, b, cc)
        v1, d1, s1 = penalty_derivatives_kernel(norm - f_max, k, a, b, cc)
        v2, d2, s2 = penalty_derivatives_kernel(norm * c - normal_force, k, a, b, cc)
        value += v0 + v1 + v2
        for j in range(h):
            nr, ur = 0.0, 0.0
            for d in range(3):
                nr += normals[i, d] * E[3 * i + d, j]
                ur += f[d] * E[3 * i + d, j]
            normal_row[j] = nr
            unit_row[j] = ur / norm_eps
            rows[0, j] = -nr
            rows[1, j] = unit_row[j]
            rows[2, j] = c * unit_row[j] - nr
        curvature = (d1 + c * d2) / norm_eps
        for p in range(h):
            gradient[p] += d0 * rows[0, p] + d1 * rows[1, p] + d2 * rows[2, p]
            for q in range(p, h):
                gram = 0.0
                for d in range(3):
                    gram += E[3 * i + d, p] * E[3 * i + d, q]
                hessian[p, q] += (
                    s0 * rows[0, p] * rows[0, q]
                    + s1 * rows[1, p] * rows[1, q]
                    + s2 * rows[2, p] * rows[2, q]
                    + curvature * (gram - unit_row[p] * unit_row[q])
                )
    for p in range(h):
        for q in range(p):
            hessian[p, q] = hessian[q, p]
    return value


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
    cost_terms_kernel(
        np.ascontiguousarray(forces),
        normals,
        1.0 / math.sqrt(1.0 + mu * mu),
        f_min,
        f_max,
        sigma,
    )
    return sigma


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


def force_closure_cost_derivatives(
    forces, normals, mu=0.8, f_min=1.0, f_max=30.0, k=0.01
):
    """Force-closure cost with its analytic gradient and Hessian w.r.t. lambda.

    Derivatives use the regularised norm sqrt(|lambda_i|^2 + 1e-18 N^2), finite
    at lambda_i = 0. The Hessian is block diagonal (one 3 x 3 block a contact).

    Args:
        forces, normals, mu, f_min, f_max, k: see force_closure_cost.

    Returns:
        Tuple (V, gradient of shape (3 n_c,), Hessian of shape (3 n_c, 3 n_c)),
        in the stacked order of lambda.
    """
    _check_cost_parameters(mu, f_min, f_max, k)
    normals = _check_normals(normals)
    n_contacts = normals.shape[0]
    forces = _check_forces(forces, n_contacts)
    n = 3 * n_contacts
    gradient, hessian = np.empty(n), np.empty((n, n))
    value = cost_derivatives_kernel(
        np.ascontiguousarray(forces.reshape(-1)), np.eye(n), np.zeros(n),
        normals, 1.0 / math.sqrt(1.0 + mu * mu), f_min, f_max, k,
        gradient, hessian,
    )  # fmt: skip
    return value, gradient, hessian
