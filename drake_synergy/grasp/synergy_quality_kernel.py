"""One evaluation of the soft-synergy force-closure quality V* as a
compiled kernel (Ficuciello et al. eq. (4) with the internal forces of
Prattichizzo et al.): the grasp matrix, its pseudo-inverse load balance,
the internal-force basis E of range(P) and the Newton V*.

With isotropic stiffnesses K_s = k_s I, K_q = k_q I (see
s5fh.grasp_quality.synergy_internal_force_basis): N = I - Π (Π the
orthogonal projector onto range(G^T)), range(P) = range(N J (k_s (N J)^T
N J + k_q I)^-1 S); lambda_0 = -G^+ w; V* = min_y V(lambda_0 + E y).
"""

from __future__ import annotations

import numpy as np

from drake_synergy.grasp.force_closure import cost_value_kernel
from drake_synergy.grasp.quality_index import (
    _default_start_kernel,
    balancing_forces_kernel,
    newton_kernel,
)
from drake_synergy.jit import kernel
from drake_synergy.linalg_kernels import (
    cholesky_into,
    cholesky_solve,
    jacobi_svd,
    matvec,
)


@kernel
def grasp_transpose_kernel(points, center, GT):
    """G^T (3 n_c, 6) of the hard-finger grasp matrix about ``center``: the
    block of contact i is [I3, -S(r_i)] with r_i = p_i - center (the moment
    r_i x f)."""
    n = points.shape[0]
    for i in range(3 * n):
        for j in range(6):
            GT[i, j] = 0.0
    for i in range(n):
        r0 = points[i, 0] - center[0]
        r1 = points[i, 1] - center[1]
        r2 = points[i, 2] - center[2]
        b = 3 * i
        GT[b, 0] = GT[b + 1, 1] = GT[b + 2, 2] = 1.0
        GT[b + 1, 3], GT[b + 2, 3] = -r2, r1
        GT[b, 4], GT[b + 2, 4] = r2, -r0
        GT[b, 5], GT[b + 1, 5] = -r1, r0


@kernel
def internal_force_basis_kernel(GT, J, S, k_s, k_q, grasp_rtol, basis_rtol):
    """E (3 n_c, h), orthonormal, of range(N J (k_s (N J)^T N J + k_q I)^-1 S)
    for G^T (3 n_c, 6); also the SVD G^T = U_G diag(s_G) V_G^T and the rank
    of G (singular values above grasp_rtol s_max). E keeps the singular
    directions of that matrix above basis_rtol times its largest."""
    m = GT.shape[0]
    U_G, s_G, V_G = np.empty((m, 6)), np.empty(6), np.empty((6, 6))
    jacobi_svd(GT, U_G, s_G, V_G)
    rank = 0
    for j in range(6):
        if s_G[j] > grasp_rtol * s_G[0]:
            rank += 1
    # N J = J - U_r U_r^T J, the joint motions' internal part.
    n_q, n_z = S.shape
    NJ = J.copy()
    for j in range(rank):
        for q in range(n_q):
            projection = 0.0
            for i in range(m):
                projection += U_G[i, j] * J[i, q]
            for i in range(m):
                NJ[i, q] -= U_G[i, j] * projection
    stiffness = np.empty((n_q, n_q))
    for a in range(n_q):
        for b in range(a, n_q):
            total = 0.0
            for i in range(m):
                total += NJ[i, a] * NJ[i, b]
            stiffness[a, b] = stiffness[b, a] = k_s * total
        stiffness[a, a] += k_q
    L = np.empty((n_q, n_q))
    cholesky_into(stiffness, L)  # SPD: k_q > 0
    P = np.zeros((m, n_z))
    column = np.empty(n_q)
    for z in range(n_z):
        for q in range(n_q):
            column[q] = S[q, z]
        x = cholesky_solve(L, column)
        for i in range(m):
            total = 0.0
            for q in range(n_q):
                total += NJ[i, q] * x[q]
            P[i, z] = total
    U_P, s_P, V_P = np.empty((m, n_z)), np.empty(n_z), np.empty((n_z, n_z))
    jacobi_svd(P, U_P, s_P, V_P)
    h = 0
    if n_z > 0 and s_P[0] > 0.0:
        for j in range(n_z):
            if s_P[j] > basis_rtol * s_P[0]:
                h += 1
    E = np.empty((m, h))
    for i in range(m):
        for j in range(h):
            E[i, j] = U_P[i, j]
    return E, U_G, s_G, V_G, rank


@kernel
def synergy_quality_kernel(
    points, center, normals, J, S, k_s, k_q, w, grasp_rtol, basis_rtol,
    equilibrium_rtol, warm, has_warm, max_iter, tol, c, f_min, f_max, k,
    target, forces, sigma,
):  # fmt: skip
    """V* of the contacts (points, inward unit normals (n_c, 3)) about
    ``center`` with Jacobian J (3 n_c, n_q) and synergies S (n_q, n_z).

    Warm start (``has_warm``): y0 = E^T warm (internal forces of a nearby
    posture), and with max_iter = 0 V at those forces without a solve;
    else the default start of quality_index. Writes the optimal contact
    forces lambda_0 + E y* into ``forces`` (3 n_c,) and sigma_ij into
    ``sigma`` (n_c, 3); returns (V*, E y* (3 n_c,), feasible).
    """
    n = points.shape[0]
    m = 3 * n
    GT = np.empty((m, 6))
    grasp_transpose_kernel(points, center, GT)
    E, U_G, s_G, V_G, rank = internal_force_basis_kernel(
        GT, J, S, k_s, k_q, grasp_rtol, basis_rtol
    )
    lambda_0 = np.empty(m)
    balanced = balancing_forces_kernel(
        GT, U_G, s_G, V_G, rank, w, equilibrium_rtol, lambda_0
    )
    h = E.shape[1]
    y = np.zeros(h)
    iterations = max_iter
    if has_warm:
        for j in range(h):
            total = 0.0
            for i in range(m):
                total += E[i, j] * warm[i]
            y[j] = total
    elif h > 0:
        _default_start_kernel(
            lambda_0, E, normals, c, f_min, f_max, k, target, y, sigma
        )
    if h == 0:
        iterations = 0
    if iterations > 0:
        value, _ = newton_kernel(
            lambda_0, E, normals, c, f_min, f_max, k, y, tol, iterations, sigma
        )
    else:
        value = cost_value_kernel(lambda_0, E, y, normals, c, f_min, f_max, k, sigma)
    internal = matvec(E, y)
    for i in range(m):
        forces[i] = lambda_0[i] + internal[i]
    feasible = balanced
    for i in range(n):
        for j in range(3):
            if not sigma[i, j] < 0.0:
                feasible = False
    return value, internal, feasible
