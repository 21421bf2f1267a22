"""The quality model's linear algebra kernels against numpy: the Jacobi SVD,
the LU solve of the Newton step, the pseudo-inverse load balance."""

import numpy as np
import pytest

from drake_synergy.grasp import grasp_matrix, quality_index
from drake_synergy.linalg_kernels import jacobi_svd


@pytest.mark.parametrize("shape", [(15, 6), (6, 6), (12, 3), (6, 9)])
def test_jacobi_svd_reconstructs_and_matches_numpy(shape):
    rng = np.random.default_rng(shape[0] * 10 + shape[1])
    A = rng.normal(size=shape)
    m, n = shape
    U, s, V = np.empty((m, n)), np.empty(n), np.empty((n, n))
    jacobi_svd(A, U, s, V)
    np.testing.assert_allclose(U @ np.diag(s) @ V.T, A, atol=1e-13)
    np.testing.assert_allclose(V.T @ V, np.eye(n), atol=1e-13)
    reference = np.linalg.svd(A, compute_uv=False)
    np.testing.assert_allclose(s[: len(reference)], reference, rtol=1e-12)
    rank = min(m, n)
    np.testing.assert_allclose(U[:, :rank].T @ U[:, :rank], np.eye(rank), atol=1e-13)


def test_jacobi_svd_rank_deficient_grasp_matrix():
    # Two contacts: G has rank 5 (no moment about their line).
    points = np.array([[0.02, 0.0, 0.0], [-0.02, 0.0, 0.0]])
    G = grasp_matrix.grasp_matrix(points, np.zeros(3))
    U, s, V = np.empty((6, 6)), np.empty(6), np.empty((6, 6))
    jacobi_svd(np.ascontiguousarray(G.T), U, s, V)
    reference = np.linalg.svd(G, compute_uv=False)
    np.testing.assert_allclose(s, reference, atol=1e-14)
    assert s[5] <= 1e-14 * s[0]
    # The row space spanned by the kept columns is numpy's.
    _, _, Vt = np.linalg.svd(G)
    np.testing.assert_allclose(U[:, :5] @ U[:, :5].T, Vt[:5].T @ Vt[:5], atol=1e-12)


def test_lu_solve_as_numpy_and_singular():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(7, 7))
    b = rng.normal(size=7)
    x = np.empty(7)
    assert quality_index._lu_solve_kernel(A.copy(), b, x)
    np.testing.assert_allclose(x, np.linalg.solve(A, b), rtol=1e-11)
    assert not quality_index._lu_solve_kernel(np.zeros((2, 2)), np.ones(2), x[:2])


def test_balancing_forces_are_lstsq():
    rng = np.random.default_rng(4)
    for points in (
        rng.normal(size=(4, 3)) * 0.03,
        np.array([[0.02, 0, 0], [-0.02, 0, 0.0]]),
    ):
        G = grasp_matrix.grasp_matrix(points, np.zeros(3))
        w = rng.normal(size=6)
        lambda_0, balanced = quality_index._balancing_forces(G, w)
        reference = -np.linalg.lstsq(G, w, rcond=1e-12)[0]
        np.testing.assert_allclose(lambda_0, reference, atol=1e-10)
        residual = np.linalg.norm(G @ reference + w)
        assert balanced == (residual <= 1e-8 * np.linalg.norm(w))
