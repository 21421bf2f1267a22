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

# Regularisation of the contact-force norm in the derivatives of the cost:
# |lambda_i| is replaced by sqrt(|lambda_i|^2 + eps^2) (N) where its gradient
# lambda_i / |lambda_i| and Hessian are evaluated, so that both stay finite
# at lambda_i = 0 (the apex of the friction cone). Cost values use the exact
# norm; the derivative error is O(eps^2 / |lambda_i|^2) elsewhere.
_NORM_EPSILON = 1e-9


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
