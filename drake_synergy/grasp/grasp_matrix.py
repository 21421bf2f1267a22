"""Grasp matrix and soft-synergy internal forces (SynGrasp conventions).

* The grasp matrix G (6 x 3 n_c) maps the stacked contact forces lambda that
  the fingers apply to the object to the object wrench, G lambda (hard-finger
  contacts, forces first then moments).
* Internal forces are the contact forces in the null space of G. Their
  subspace controllable through soft synergies follows D. Prattichizzo,
  M. Malvezzi, M. Gabiccini and A. Bicchi, "On Motion and Force
  Controllability of Precision Grasps with Hands Actuated by Soft Synergies",
  IEEE Trans. Robotics 29(6), 2013.

Contact normals point into the object (from the contact towards the object
centre by default). Units are SI: m, N, N m, N/m, N m/rad.
"""

import math

import numpy as np
import scipy.linalg

from drake_synergy import checks

# Singular values of M = G K_s G^T below this fraction of the largest are
# treated as zero (a grasp matrix without full row rank, e.g. two contacts).
_GRASP_RANK_RTOL = 1e-12
# Default relative rank tolerance of internal_force_basis: sqrt(machine
# epsilon), well above the rounding that the solves leave in P, well below
# any physically controllable direction.
_BASIS_RANK_RTOL = math.sqrt(np.finfo(float).eps)
# Relative tolerance of the symmetry check of stiffness matrices.
_SYMMETRY_RTOL = 1e-9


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
    return grasp_matrix_unchecked(points, center)


def grasp_matrix_unchecked(points, center):
    """grasp_matrix on checked float arrays (a controller's per-tick use)."""
    n_contacts = points.shape[0]
    r = points - center
    G = np.zeros((6, n_contacts, 3))
    G[0, :, 0] = G[1, :, 1] = G[2, :, 2] = 1.0
    G[3, :, 1], G[3, :, 2] = -r[:, 2], r[:, 1]
    G[4, :, 0], G[4, :, 2] = r[:, 2], -r[:, 0]
    G[5, :, 0], G[5, :, 1] = -r[:, 1], r[:, 0]
    return G.reshape(6, 3 * n_contacts)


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
