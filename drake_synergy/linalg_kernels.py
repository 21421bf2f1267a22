"""Small dense linear algebra as compiled kernels, for the per-tick maths.

Plain loops on contiguous float64 arrays: on the 3-20 sized systems of a
control step they are as fast as BLAS/LAPACK and compile in a fraction of
the time numba needs for its numpy.linalg bindings (``np.linalg.solve``
alone takes ~4 s). Failures follow numpy: numpy.linalg.LinAlgError.
"""

from __future__ import annotations

import math

import numpy as np

from drake_synergy.jit import kernel


@kernel
def all_finite(x):
    """True when no entry of the 1-D x is NaN or Inf."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@kernel
def cross(a, b):
    """a x b for two 3-vectors."""
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@kernel
def difference(a, b):
    """a - b for two 3-vectors (a new array)."""
    out = np.empty(3)
    out[0] = a[0] - b[0]
    out[1] = a[1] - b[1]
    out[2] = a[2] - b[2]
    return out


@kernel
def scaled(a, k):
    """k a for a 3-vector a (a new array)."""
    out = np.empty(3)
    out[0] = a[0] * k
    out[1] = a[1] * k
    out[2] = a[2] * k
    return out


@kernel
def matmul(A, B):
    """A B for 2-D arrays."""
    m, k = A.shape
    n = B.shape[1]
    out = np.zeros((m, n))
    for i in range(m):
        for p in range(k):
            a = A[i, p]
            if a != 0.0:
                for j in range(n):
                    out[i, j] += a * B[p, j]
    return out


@kernel
def matmul_transposed(A, B):
    """A^T B for 2-D arrays (without forming A^T)."""
    k, m = A.shape
    n = B.shape[1]
    out = np.zeros((m, n))
    for p in range(k):
        for i in range(m):
            a = A[p, i]
            if a != 0.0:
                for j in range(n):
                    out[i, j] += a * B[p, j]
    return out


@kernel
def matvec(A, x):
    """A x for a 2-D A and a 1-D x."""
    m, n = A.shape
    out = np.zeros(m)
    for i in range(m):
        total = 0.0
        for j in range(n):
            total += A[i, j] * x[j]
        out[i] = total
    return out


@kernel
def lower_inverse(L):
    """L^-1 of a lower triangular L with a non-zero diagonal."""
    n = L.shape[0]
    inverse = np.zeros((n, n))
    for j in range(n):
        inverse[j, j] = 1.0 / L[j, j]
        for i in range(j + 1, n):
            total = 0.0
            for k in range(j, i):
                total -= L[i, k] * inverse[k, j]
            inverse[i, j] = total / L[i, i]
    return inverse


@kernel
def symmetrize(A):
    """(A + A^T) / 2 in place; returns A."""
    n = A.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            mean = 0.5 * (A[i, j] + A[j, i])
            A[i, j] = mean
            A[j, i] = mean
    return A


@kernel
def cholesky_into(A, L):
    """The lower Cholesky factor of A into L (its upper triangle zeroed);
    False (L partly written) unless A is symmetric positive definite."""
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            L[i, j] = 0.0
    for j in range(n):
        pivot = A[j, j]
        for k in range(j):
            pivot -= L[j, k] * L[j, k]
        if not pivot > 0.0:
            return False
        L[j, j] = math.sqrt(pivot)
        for i in range(j + 1, n):
            total = A[i, j]
            for k in range(j):
                total -= L[i, k] * L[j, k]
            L[i, j] = total / L[j, j]
    return True


@kernel
def back_substitute(U, x):
    """U^-1 x into x, for an upper triangular U with a non-zero diagonal
    and a 1-D x (back substitution, last row first)."""
    n = U.shape[0]
    for i in range(n - 1, -1, -1):
        total = x[i]
        for k in range(i + 1, n):
            total -= U[i, k] * x[k]
        x[i] = total / U[i, i]


@kernel
def cholesky_solve(L, b):
    """x with L L^T x = b for a lower Cholesky factor L and a 1-D b."""
    n = L.shape[0]
    y = np.empty(n)
    for i in range(n):
        total = b[i]
        for k in range(i):
            total -= L[i, k] * y[k]
        y[i] = total / L[i, i]
    back_substitute(L.T, y)
    return y


@kernel
def cholesky(A):
    """Lower Cholesky factor L of a symmetric positive definite A (L L^T);
    its lower triangle is read. Raises LinAlgError unless A is SPD."""
    L = np.empty(A.shape)
    if not cholesky_into(A, L):
        raise np.linalg.LinAlgError("Matrix is not positive definite.")
    return L


@kernel
def jacobi_svd(A, U, s, V):
    """Thin SVD A = U diag(s) V^T of an m x n A (m >= n) by one-sided
    (Hestenes) Jacobi rotations, s descending: U (m, n) with orthonormal
    columns where s > 0 (zero columns where s = 0), V (n, n) orthogonal.
    Accurate to the rounding of A's entries (relative, per singular value);
    for the small systems of a quality evaluation."""
    m, n = A.shape
    W = A.copy()
    for i in range(n):
        for j in range(n):
            V[i, j] = 1.0 if i == j else 0.0
    for _ in range(60):
        rotated = False
        for p in range(n - 1):
            for q in range(p + 1, n):
                alpha, beta, gamma = 0.0, 0.0, 0.0
                for i in range(m):
                    alpha += W[i, p] * W[i, p]
                    beta += W[i, q] * W[i, q]
                    gamma += W[i, p] * W[i, q]
                if abs(gamma) <= 1e-15 * math.sqrt(alpha * beta) or gamma == 0.0:
                    continue
                rotated = True
                zeta = (beta - alpha) / (2.0 * gamma)
                t = math.copysign(1.0, zeta) / (
                    abs(zeta) + math.sqrt(1.0 + zeta * zeta)
                )
                c = 1.0 / math.sqrt(1.0 + t * t)
                sn = c * t
                for i in range(m):
                    wp, wq = W[i, p], W[i, q]
                    W[i, p] = c * wp - sn * wq
                    W[i, q] = sn * wp + c * wq
                for i in range(n):
                    vp, vq = V[i, p], V[i, q]
                    V[i, p] = c * vp - sn * vq
                    V[i, q] = sn * vp + c * vq
        if not rotated:
            break
    norms = np.empty(n)
    for j in range(n):
        total = 0.0
        for i in range(m):
            total += W[i, j] * W[i, j]
        norms[j] = math.sqrt(total)
    # Descending order by selection (n <= a dozen; numba's argsort alone
    # would add a second to the compile time).
    order = np.empty(n, dtype=np.int64)
    taken = np.zeros(n, dtype=np.bool_)
    for jj in range(n):
        best = -1
        for j in range(n):
            if not taken[j] and (best < 0 or norms[j] > norms[best]):
                best = j
        taken[best] = True
        order[jj] = best
    V_copy = V.copy()
    for jj in range(n):
        j = order[jj]
        s[jj] = norms[j]
        scale = 1.0 / norms[j] if norms[j] > 0.0 else 0.0
        for i in range(m):
            U[i, jj] = W[i, j] * scale
        for i in range(n):
            V[i, jj] = V_copy[i, j]
