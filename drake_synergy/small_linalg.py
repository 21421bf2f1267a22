"""LAPACK directly, for the small dense systems of a control step.

numpy.linalg and scipy.linalg spend more on argument handling (type
promotion, error-state contexts, finiteness checks) than LAPACK spends on a
10 x 10 factorisation; the controllers call these functions hundreds of
times per simulated second. What is left here serves the S5FH quality
model (grasp/quality_index.py, s5fh/grasp_quality.py); the per-tick maths
of the mapper and the s-IPC are compiled kernels (linalg_kernels.py). Same
algorithms (LAPACK's) and the same failure
contract as numpy: numpy.linalg.LinAlgError. Inputs must be finite float64
arrays; callers check them where they enter.
"""

from __future__ import annotations

import functools

import numpy as np
from scipy.linalg import lapack

LinAlgError = np.linalg.LinAlgError


def _fail(routine, info):
    raise LinAlgError(f"LAPACK {routine} failed (info = {info})")


def cholesky_solve(L, b):
    """x with L L^T x = b, L a lower Cholesky factor (its upper triangle is
    not read)."""
    x, info = lapack.dpotrs(L, b, lower=True)
    if info != 0:
        _fail("dpotrs", info)
    return x


def spd_solve(A, b):
    """x with A x = b for a symmetric positive definite A (Cholesky)."""
    L, info = lapack.dpotrf(A, lower=True, clean=False)
    if info != 0:
        _fail("dpotrf", info)
    return cholesky_solve(L, b)


def solve(A, b):
    """x with A x = b for a square A (LU with partial pivoting, as numpy)."""
    _, _, x, info = lapack.dgesv(A, b)
    if info != 0:
        _fail("dgesv", info)
    return x


def svd(A):
    """Thin SVD U, s (descending), Vt of A (as numpy's full_matrices=False)."""
    U, s, Vt, info = lapack.dgesdd(A, compute_uv=1, full_matrices=0)
    if info != 0:
        _fail("dgesdd", info)
    return U, s, Vt


@functools.lru_cache(maxsize=64)
def _gelsd_workspace(m, n, nrhs):
    work, iwork, info = lapack.dgelsd_lwork(m, n, nrhs)
    if info != 0:
        _fail("dgelsd_lwork", info)
    return int(work), int(iwork)


def lstsq(A, b, rcond):
    """Minimum-norm least-squares x of A x ≈ b (b of shape (m,)), singular
    values below rcond * s_max treated as zero (numpy.linalg.lstsq's rule)."""
    m, n = A.shape
    rhs = np.zeros((max(m, n), 1))
    rhs[:m, 0] = b
    lwork, iwork = _gelsd_workspace(m, n, 1)
    x, _, _, info = lapack.dgelsd(A, rhs, lwork, iwork, cond=rcond)
    if info != 0:
        _fail("dgelsd", info)
    return x[:n, 0]
