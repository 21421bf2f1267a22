"""small_linalg: LAPACK directly, the same results and failures as numpy."""

import numpy as np
import pytest

from drake_synergy import small_linalg

RNG = np.random.default_rng(7)


def _spd(n):
    A = RNG.normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


@pytest.mark.parametrize("n", [1, 3, 10])
def test_matches_numpy(n):
    A, b, B = _spd(n), RNG.normal(size=n), RNG.normal(size=(n, 2))
    L = np.linalg.cholesky(A)
    np.testing.assert_allclose(small_linalg.cholesky_solve(L, b), np.linalg.solve(A, b))
    np.testing.assert_allclose(small_linalg.spd_solve(A, B), np.linalg.solve(A, B))
    M = RNG.normal(size=(n, n)) + n * np.eye(n)
    np.testing.assert_allclose(small_linalg.solve(M, b), np.linalg.solve(M, b))


@pytest.mark.parametrize("shape", [(6, 15), (15, 6), (7, 7)])
def test_svd_and_lstsq_match_numpy(shape):
    A = RNG.normal(size=shape)
    U, s, Vt = small_linalg.svd(A)
    np.testing.assert_allclose(s, np.linalg.svd(A, compute_uv=False))
    np.testing.assert_allclose((U * s) @ Vt, A, atol=1e-12)
    b = RNG.normal(size=shape[0])
    np.testing.assert_allclose(
        small_linalg.lstsq(A, b, 1e-12),
        np.linalg.lstsq(A, b, rcond=1e-12)[0],
        atol=1e-12,
    )


def test_rank_deficient_lstsq_is_minimum_norm():
    A = np.array([[1.0, 1.0, 0.0], [2.0, 2.0, 0.0]])  # rank 1
    x = small_linalg.lstsq(A, np.array([1.0, 2.0]), 1e-12)
    np.testing.assert_allclose(x, [0.5, 0.5, 0.0], atol=1e-12)


def test_failures_raise_linalg_error():
    with pytest.raises(np.linalg.LinAlgError, match="dpotrf"):
        small_linalg.spd_solve(np.diag([1.0, -1.0]), np.ones(2))
    with pytest.raises(np.linalg.LinAlgError, match="dgesv"):
        small_linalg.solve(np.zeros((2, 2)), np.ones(2))
