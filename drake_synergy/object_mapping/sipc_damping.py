"""s-IPC damping by double diagonalisation on the task coordinates of eqs. (9)-(10).

x_bar = [x_O; orientation; ||x_i - x_O||]: Lambda_x = (J_tot M^-1 J_tot^T)^-1,
K_x = blkdiag(K_t, K_r, K_hc); K_x v = lambda Lambda_x v gives
D_x = 2 Q^T diag(xi_i sqrt(lambda_i)) Q and D = J_tot^T D_x J_tot.
"""

import math

import numpy as np

from drake_synergy.jit import kernel
from drake_synergy.linalg_kernels import (
    cholesky,
    difference,
    lower_inverse,
    matmul,
    matmul_transposed,
    symmetrize,
)
from drake_synergy.object_mapping.sipc_frame import _as_tips
from drake_synergy.object_mapping.sipc_potentials import _as_matrix3

# Relative Tikhonov term added to J_tot M^-1 J_tot^T before inverting it, in
# units of its mean diagonal entry: keeps the task inertia SPD (and finite)
# when J_tot loses rank, and is negligible otherwise.
TASK_INERTIA_REGULARIZATION = 1e-9
# The smallest normal float64: guards an all-zero J_tot, where the relative
# regularisation would vanish too.
_TINY = float(np.finfo(float).tiny)


@kernel
def _task_jacobian_kernel(tips, x, W_omega, B):
    """B of `task_jacobian_from_tips` into B (6 + n, 3n)."""
    n = tips.shape[0]
    for r in range(6 + n):
        for j in range(3 * n):
            B[r, j] = 0.0
    for i in range(n):
        for c in range(3):
            B[c, 3 * i + c] = 1.0 / n
    for r in range(3):
        for j in range(3 * n):
            B[3 + r, j] = W_omega[r, j]
    for i in range(n):
        offset = difference(tips[i], x)
        distance = math.sqrt(offset[0] ** 2 + offset[1] ** 2 + offset[2] ** 2)
        if distance > 0.0:
            for j in range(n):
                weight = ((1.0 if i == j else 0.0) - 1.0 / n) / distance
                for c in range(3):
                    B[6 + i, 3 * j + c] = offset[c] * weight


@kernel
def _task_inertia_kernel(J_tot, matrix, is_inverse, regularization):
    """Lambda_x of `task_inertia` (matrix is M, or M^-1 when is_inverse)."""
    J_tot_T = np.ascontiguousarray(J_tot.T)
    if is_inverse:
        mobility = matmul(J_tot, matmul(matrix, J_tot_T))
    else:
        # M = L L^T (raises LinAlgError unless SPD): J M^-1 J^T = Y^T Y with
        # Y = L^-1 J^T.
        Y = matmul(lower_inverse(cholesky(matrix)), J_tot_T)
        mobility = matmul_transposed(Y, Y)
    symmetrize(mobility)
    m = mobility.shape[0]
    trace = 0.0  # np.trace's sum, without compiling numba's np.trace
    for k in range(m):
        trace += mobility[k, k]
    mu = regularization * trace / m
    mu = max(mu, _TINY)
    for k in range(m):
        mobility[k, k] += mu
    # SPD: the inverse through its Cholesky factor (raises LinAlgError
    # otherwise, as numpy).
    L_inv = lower_inverse(cholesky(mobility))
    return matmul_transposed(L_inv, L_inv)


@kernel
def _double_diagonalization_kernel(K_x, Lambda_x, xi):
    """D_x of `double_diagonalization_damping` (xi: (m,) per mode)."""
    # The generalised problem through the Cholesky factor Lambda_x = L L^T:
    # L^-1 K_x L^-T u = lambda u, V = L^-T U (Lambda_x-orthonormal) and
    # Q = V^T Lambda_x = U^T L^T.
    L = cholesky(Lambda_x)
    L_inv = lower_inverse(L)
    C = symmetrize(matmul(matmul(L_inv, K_x), np.ascontiguousarray(L_inv.T)))
    eigenvalues, U = np.linalg.eigh(C)
    Q = matmul_transposed(np.ascontiguousarray(U), np.ascontiguousarray(L.T))
    m = K_x.shape[0]
    gainQ = np.empty((m, m))
    for k in range(m):
        # Rounding can leave tiny negative eigenvalues for a PSD K_x.
        gain = 2.0 * xi[k] * math.sqrt(max(eigenvalues[k], 0.0))
        for j in range(m):
            gainQ[k, j] = gain * Q[k, j]
    return symmetrize(matmul_transposed(Q, gainQ))


@kernel
def _joint_damping_kernel(J_tot, M, K_x, xi, joint_damping):
    """D of `joint_damping_matrix`: D = J_tot^T D_x J_tot + joint_damping I."""
    Lambda_x = _task_inertia_kernel(J_tot, M, False, TASK_INERTIA_REGULARIZATION)
    symmetrize(Lambda_x)
    D_x = _double_diagonalization_kernel(K_x, Lambda_x, xi)
    D = symmetrize(matmul_transposed(J_tot, matmul(D_x, J_tot)))
    for k in range(D.shape[0]):
        D[k, k] += joint_damping
    return D


@kernel
def sipc_damping_kernel(tips, x, W_omega, J_ind, M_ind, K_x, xi, joint_damping):
    """The s-IPC's damping design in one call (eqs. (8)-(10)).

    J_tot = B(tips) J_ind with B of `task_jacobian_from_tips`, then D of
    `joint_damping_matrix` on the independent joints (M_ind = C^T M C).
    """
    n = tips.shape[0]
    B = np.empty((6 + n, 3 * n))
    _task_jacobian_kernel(tips, x, W_omega, B)
    return _joint_damping_kernel(matmul(B, J_ind), M_ind, K_x, xi, joint_damping)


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
    B = np.empty((6 + n, 3 * n))
    _task_jacobian_kernel(tips, frame.x, frame.W_omega, B)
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
    n = K_hc.shape[0]
    K_x = np.zeros((6 + n, 6 + n))
    K_x[0:3, 0:3] = K_t
    K_x[3:6, 3:6] = K_r
    K_x[np.arange(6, 6 + n), np.arange(6, 6 + n)] = K_hc
    return K_x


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
    if regularization is None:
        regularization = TASK_INERTIA_REGULARIZATION
    if regularization < 0.0:
        raise ValueError(f"regularization must be >= 0, got {regularization}")
    Lambda_x = _task_inertia_kernel(
        np.ascontiguousarray(J_tot),
        np.ascontiguousarray(matrix),
        M is None,
        float(regularization),
    )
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
    return _double_diagonalization_kernel(
        np.ascontiguousarray(K_x),
        np.ascontiguousarray(Lambda_x),
        np.ascontiguousarray(xi),
    )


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
    J_tot = np.ascontiguousarray(J_tot, dtype=float)
    M = np.ascontiguousarray(M, dtype=float)
    K_x = np.ascontiguousarray(K_x, dtype=float)
    n_task, n_theta = J_tot.shape
    if M.shape != (n_theta, n_theta) or K_x.shape != (n_task, n_task):
        raise ValueError(
            f"M must have shape ({n_theta}, {n_theta}) and K_x ({n_task}, "
            f"{n_task}), got {M.shape} and {K_x.shape}"
        )
    xi = np.ascontiguousarray(np.broadcast_to(np.asarray(xi, dtype=float), (n_task,)))
    if not np.all(xi > 0.0):
        raise ValueError(f"xi must be > 0 (scalar or ({n_task},)), got {xi}")
    return _joint_damping_kernel(J_tot, M, K_x, xi, float(joint_damping))
