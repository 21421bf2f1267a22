"""s-IPC damping by double diagonalisation on the task coordinates of eqs. (9)-(10).

x_bar = [x_O; orientation; ||x_i - x_O||]: Lambda_x = (J_tot M^-1 J_tot^T)^-1,
K_x = blkdiag(K_t, K_r, K_hc); K_x v = lambda Lambda_x v gives
D_x = 2 Q^T diag(xi_i sqrt(lambda_i)) Q and D = J_tot^T D_x J_tot.
"""

import numpy as np
import scipy.linalg

from drake_synergy import small_linalg
from drake_synergy.object_mapping.sipc_frame import _IDENTITY3, _as_tips
from drake_synergy.object_mapping.sipc_potentials import _as_matrix3

# Relative Tikhonov term added to J_tot M^-1 J_tot^T before inverting it, in
# units of its mean diagonal entry: keeps the task inertia SPD (and finite)
# when J_tot loses rank, and is negligible otherwise.
TASK_INERTIA_REGULARIZATION = 1e-9


def task_jacobian_from_tips(frame, tips):
    """B with x_bar_dot = B p_dot on the task coordinates of eqs. (9)-(10).

    x_bar = [x_O (3); orientation (3), as the world angular velocity;
    ||x_i - x_O||, i = 1..n], p = [x_1; ...; x_n]. Rows: I/n per tip;
    W_omega; u_i^T (delta_ij - 1/n) with u_i = unit(x_i - x_O) (zero when
    x_i = x_O). Then J_tot = B J_tips with J_tips the (3n, n_theta) stacked
    translational fingertip Jacobians. At a singular frame the orientation
    rows are zero (W_omega = 0); task_inertia's regularisation covers the
    rank loss.

    Args:
        frame: ObjectFrame of `tips`.
        tips: Fingertip positions, (n, 3), m.

    Returns:
        B of shape (6 + n, 3n).
    """
    tips = _as_tips(tips)
    n = tips.shape[0]
    if frame.W_omega.shape != (3, 3 * n):
        raise ValueError(
            f"frame must belong to {n} tips, its W_omega has shape "
            f"{frame.W_omega.shape}"
        )
    offsets = tips - frame.x
    distances = np.linalg.norm(offsets, axis=1)
    units = offsets / np.where(distances > 0.0, distances, 1.0)[:, None]
    units[distances == 0.0] = 0.0
    B = np.empty((6 + n, 3 * n))
    B[0:3] = np.tile(_IDENTITY3 / n, (1, n))
    B[3:6] = frame.W_omega
    radial = np.zeros((n, n, 3))
    radial[np.arange(n), np.arange(n)] = units
    radial -= units[:, None, :] / n
    B[6:] = radial.reshape(n, 3 * n)
    return B


def stiffness_block(K_t, K_r, K_hc, R_des=None):
    """Task stiffness K_x = blkdiag(K_t, K_r, diag(K_hc)) on x_bar.

    K_r is the stiffness per radian of small rotations: 2 eps^T K_r eps
    = 1/2 phi^T K_r phi + O(phi^4). Since B (task_jacobian_from_tips) uses
    world coordinates, pass R_des to rotate the stiffnesses given in the
    desired frame into world (R_des K R_des^T); without it they are used as
    given (exact for isotropic K_t and K_r).

    Args:
        K_t: (3, 3) SPD, N/m.
        K_r: (3, 3) SPD, N·m/rad.
        K_hc: (n,) positive, N/m.
        R_des: Optional desired rotation (3, 3).

    Returns:
        K_x of shape (6 + n, 6 + n).
    """
    K_t = _as_matrix3(K_t, "K_t")
    K_r = _as_matrix3(K_r, "K_r")
    K_hc = np.asarray(K_hc, dtype=float)
    if K_hc.ndim != 1:
        raise ValueError(f"K_hc must have shape (n,), got {K_hc.shape}")
    if R_des is not None:
        R_des = _as_matrix3(R_des, "R_des")
        K_t = R_des @ K_t @ R_des.T
        K_r = R_des @ K_r @ R_des.T
    return scipy.linalg.block_diag(K_t, K_r, np.diag(K_hc))


def task_inertia(J_tot, M=None, *, M_inv=None, regularization=None):
    """Task-space inertia Lambda_x = (J_tot M^-1 J_tot^T + mu I)^-1.

    mu = regularization * tr(J_tot M^-1 J_tot^T) / m: a relative
    Tikhonov term that keeps Lambda_x SPD and finite when J_tot loses rank
    (directions the joints cannot move then get a large, finite inertia).

    Args:
        J_tot: Task Jacobian (m, n_theta).
        M: Joint inertia (n_theta, n_theta) SPD; or give M_inv instead.
        M_inv: Inverse joint inertia (n_theta, n_theta).
        regularization: Relative mu; TASK_INERTIA_REGULARIZATION if None.

    Returns:
        Lambda_x of shape (m, m), symmetric positive definite.
    """
    J_tot = np.asarray(J_tot, dtype=float)
    if J_tot.ndim != 2:
        raise ValueError(f"J_tot must have shape (m, n_theta), got {J_tot.shape}")
    if (M is None) == (M_inv is None):
        raise ValueError("give exactly one of M and M_inv")
    n_theta = J_tot.shape[1]
    matrix = np.asarray(M if M is not None else M_inv, dtype=float)
    if matrix.shape != (n_theta, n_theta):
        name = "M" if M is not None else "M_inv"
        raise ValueError(
            f"{name} must have shape ({n_theta}, {n_theta}), got {matrix.shape}"
        )
    # LAPACK directly (small_linalg): the wrappers of numpy and scipy cost
    # more than the 10 x 12 algebra (the controller refreshes D at every
    # damping period).
    if M is not None:
        M_inv_Jt = small_linalg.spd_solve(matrix, J_tot.T)
    else:
        M_inv_Jt = matrix @ J_tot.T
    mobility = J_tot @ M_inv_Jt
    mobility = 0.5 * (mobility + mobility.T)
    if regularization is None:
        regularization = TASK_INERTIA_REGULARIZATION
    if regularization < 0.0:
        raise ValueError(f"regularization must be >= 0, got {regularization}")
    m = mobility.shape[0]
    mu = regularization * np.trace(mobility) / m
    # Guards an all-zero J_tot, where the relative term would vanish too.
    mobility[np.diag_indices(m)] += max(mu, np.finfo(float).tiny)
    Lambda_x = small_linalg.spd_solve(mobility, np.eye(m))
    return 0.5 * (Lambda_x + Lambda_x.T)


def double_diagonalization_damping(K_x, Lambda_x, xi=0.7):
    """Task damping D_x by double diagonalisation of K_x and Lambda_x.

    Solves K_x v = lambda Lambda_x v; with V the Lambda_x-orthonormal
    eigenvectors, Q = V^T Lambda_x = V^-1 gives Lambda_x = Q^T Q and
    K_x = Q^T diag(lambda) Q, and D_x = 2 Q^T diag(xi_i sqrt(lambda_i)) Q:
    each decoupled mode of the linearised system gets damping ratio xi_i.

    Args:
        K_x: Task stiffness (m, m), symmetric positive semi-definite.
        Lambda_x: Task inertia (m, m), symmetric positive definite.
        xi: Damping ratio, a positive scalar or (m,) positive values applied
            to the modes in ascending order of lambda.

    Returns:
        D_x of shape (m, m), symmetric positive semi-definite.
    """
    K_x = np.asarray(K_x, dtype=float)
    Lambda_x = np.asarray(Lambda_x, dtype=float)
    if K_x.ndim != 2 or K_x.shape[0] != K_x.shape[1]:
        raise ValueError(f"K_x must be square, got shape {K_x.shape}")
    if Lambda_x.shape != K_x.shape:
        raise ValueError(
            f"Lambda_x must have the shape of K_x {K_x.shape}, got {Lambda_x.shape}"
        )
    xi = np.broadcast_to(np.asarray(xi, dtype=float), (K_x.shape[0],))
    if not np.all(xi > 0.0):
        raise ValueError(f"xi must be > 0 (scalar or ({K_x.shape[0]},)), got {xi}")
    # The generalised problem through the Cholesky factor Lambda_x = L L^T:
    # L^-1 K_x L^-T u = lambda u, V = L^-T U (Lambda_x-orthonormal) and
    # Q = V^T Lambda_x = U^T L^T.
    L = small_linalg.cholesky(Lambda_x)
    L_inv = small_linalg.solve(L, np.eye(L.shape[0]))
    C = L_inv @ K_x @ L_inv.T
    eigenvalues, U = small_linalg.eigh(0.5 * (C + C.T))
    Q = U.T @ L.T
    # Rounding can leave tiny negative eigenvalues for a PSD K_x.
    gains = 2.0 * xi * np.sqrt(np.clip(eigenvalues, 0.0, None))
    D_x = Q.T @ (gains[:, None] * Q)
    return 0.5 * (D_x + D_x.T)


def joint_damping_matrix(J_tot, M, K_x, xi=0.7, joint_damping=0.0):
    """Joint damping D = J_tot^T D_x J_tot + joint_damping I of eq. (8).

    Args:
        J_tot: Task Jacobian (6 + n, n_theta), J_tot = B J_tips.
        M: Joint inertia (n_theta, n_theta) SPD, kg·m².
        K_x: Task stiffness (6 + n, 6 + n), see stiffness_block.
        xi: Damping ratio (scalar or per mode).
        joint_damping: Extra diagonal joint damping >= 0, N·m·s/rad.

    Returns:
        D of shape (n_theta, n_theta): symmetric PSD, PD if joint_damping > 0.
    """
    if not joint_damping >= 0.0:
        raise ValueError(f"joint_damping must be >= 0, got {joint_damping}")
    J_tot = np.asarray(J_tot, dtype=float)
    Lambda_x = task_inertia(J_tot, M)
    D_x = double_diagonalization_damping(K_x, Lambda_x, xi)
    D = J_tot.T @ D_x @ J_tot
    D = 0.5 * (D + D.T)
    D[np.diag_indices(D.shape[0])] += joint_damping
    return D
