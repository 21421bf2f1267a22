"""Tests of drake_synergy.grasp against hand computations, closed forms,
brute force and central finite differences."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from scipy.spatial.transform import Rotation

from drake_synergy.grasp.force_closure import (
    force_closure_cost,
    force_closure_cost_derivatives,
    force_closure_cost_terms,
    force_closure_penalty,
    force_closure_penalty_derivatives,
    penalty_coefficients,
)
from drake_synergy.grasp.grasp_matrix import (
    default_normals,
    grasp_matrix,
    internal_force_basis,
    synergy_internal_forces,
)
from drake_synergy.grasp.quality_index import ForceClosureQuality, force_closure_quality
from drake_synergy.grasp.shape_measures import (
    contact_polygon_area,
    distance_point_to_line,
    pinch_offset,
)

MU, F_MIN, F_MAX, K = 0.8, 1.0, 30.0, 0.01


def _random_spd(rng, n, scale):
    """SPD matrix with eigenvalues in [0.5, 2] * scale."""
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    return scale * (Q * rng.uniform(0.5, 2.0, n)) @ Q.T


def _sphere_grasp(rng, n_contacts, radius=0.04):
    """Contacts spread on a sphere (centre, points, G, inward normals)."""
    center = np.array([0.01, 0.05, 0.1])
    directions = rng.normal(size=(n_contacts, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    points = center + radius * directions
    return center, points, grasp_matrix(points, center), -directions


def _antipodal(radius=0.03):
    """Two contacts on the x axis squeezing along it; E = the squeeze."""
    points = np.array([[radius, 0.0, 0.0], [-radius, 0.0, 0.0]])
    normals = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    squeeze = np.array([[-1.0, 0.0, 0.0, 1.0, 0.0, 0.0]]).T / math.sqrt(2.0)
    return points, normals, grasp_matrix(points, np.zeros(3)), squeeze


def _full_internal_basis(G):
    """Orthonormal basis of the null space of G (all internal forces)."""
    _, s, Vt = np.linalg.svd(G)
    rank = int(np.count_nonzero(s > 1e-12 * s[0]))
    return Vt[rank:].T


# ---------------------------------------------------------------- grasp matrix


def test_grasp_matrix_two_contacts_by_hand():
    center = np.array([0.01, 0.0, 0.0])
    points = np.array([[0.03, 0.0, 0.0], [0.0, 0.02, 0.01]])
    # r_1 = (0.02, 0, 0), r_2 = (-0.01, 0.02, 0.01); S(r) x = r x x.
    expected = np.array(
        [
            [1, 0, 0, 1, 0, 0],
            [0, 1, 0, 0, 1, 0],
            [0, 0, 1, 0, 0, 1],
            [0, 0, 0, 0, -0.01, 0.02],
            [0, 0, -0.02, 0.01, 0, 0.01],
            [0, 0.02, 0, -0.02, -0.01, 0],
        ]
    )
    dut = grasp_matrix(points, center)
    np.testing.assert_allclose(dut, expected, atol=1e-15)
    forces = np.array([[1.0, -2.0, 3.0], [0.5, 4.0, -1.0]])
    wrench = dut @ forces.reshape(-1)
    np.testing.assert_allclose(wrench[:3], forces.sum(axis=0))
    moment = sum(np.cross(p - center, f) for p, f in zip(points, forces, strict=True))
    np.testing.assert_allclose(wrench[3:], moment, atol=1e-15)


def test_default_normals_point_to_center():
    center = np.array([0.1, -0.2, 0.3])
    directions = np.array([[1.0, 0, 0], [0, 0.6, 0.8], [-0.6, 0, -0.8]])
    normals = default_normals(center + 0.05 * directions, center)
    np.testing.assert_allclose(normals, -directions, atol=1e-12)
    # A finger pushing into the object has lambda . n > 0.
    pushing = -3.0 * directions
    assert np.all(np.einsum("ij,ij->i", pushing, normals) > 0)
    with pytest.raises(ValueError, match="center"):
        default_normals(np.vstack([center, center + 0.01]), center)


def test_grasp_matrix_rejects_bad_shapes():
    with pytest.raises(ValueError, match=r"points must have shape \(n, 3\)"):
        grasp_matrix(np.zeros((4, 2)), np.zeros(3))
    with pytest.raises(ValueError, match=r"center must have shape \(3,\)"):
        grasp_matrix(np.zeros((4, 3)), np.zeros(2))


# ------------------------------------------------------- soft-synergy forces


@pytest.mark.parametrize("n_contacts, n_q, n_z", [(2, 8, 3), (3, 12, 2), (5, 20, 4)])
def test_synergy_internal_forces_are_internal(n_contacts, n_q, n_z):
    rng = np.random.default_rng(n_contacts)
    _, _, G, _ = _sphere_grasp(rng, n_contacts)
    J = 0.05 * rng.normal(size=(3 * n_contacts, n_q))
    S = rng.normal(size=(n_q, n_z))
    Ks = _random_spd(rng, 3 * n_contacts, 3e3)
    Kq = _random_spd(rng, n_q, 5.0)
    Kz = _random_spd(rng, n_z, 5.0)
    P = synergy_internal_forces(G, J, S, Ks, Kq, Kz)
    assert P.shape == (3 * n_contacts, n_z)
    scale = np.linalg.norm(Ks, 2) * np.linalg.norm(J, 2) * np.linalg.norm(S, 2)
    assert np.abs(G @ P).max() <= 1e-12 * scale
    # Not trivially zero: rank min(n_z, dim null(G)), where two hard fingers
    # have one internal force (the squeeze) and more have 3 n_c - 6.
    internal_dimension = 1 if n_contacts == 2 else 3 * n_contacts - 6
    assert internal_force_basis(P).shape[1] == min(n_z, internal_dimension)


def test_synergy_internal_forces_solve_the_quasi_static_equations():
    # lambda = K_s (J dq - G^T du), G lambda = 0, J^T lambda = K_q (S dz - dq),
    # S^T J^T lambda = K_z (dz_r - dz): one linear system in (lambda, du, dq,
    # dz) whose lambda must equal P dz_r.
    rng = np.random.default_rng(7)
    n_contacts, n_q, n_z = 4, 12, 3
    _, _, G, _ = _sphere_grasp(rng, n_contacts)
    n_f = 3 * n_contacts
    J = 0.05 * rng.normal(size=(n_f, n_q))
    S = rng.normal(size=(n_q, n_z))
    Ks, Kq, Kz = _random_spd(rng, n_f, 2e3), _random_spd(rng, n_q, 3.0), 4.0
    P = synergy_internal_forces(G, J, S, Ks, Kq, Kz)

    Kz_matrix = Kz * np.eye(n_z)
    n = n_f + 6 + n_q + n_z
    A = np.zeros((n, n))
    lam, du = slice(0, n_f), slice(n_f, n_f + 6)
    dq, dz = slice(n_f + 6, n_f + 6 + n_q), slice(n_f + 6 + n_q, n)
    A[lam, lam], A[lam, dq], A[lam, du] = np.eye(n_f), -Ks @ J, Ks @ G.T
    A[du, lam] = G
    A[dq, lam], A[dq, dq], A[dq, dz] = J.T, Kq, -Kq @ S
    A[dz, lam], A[dz, dz] = S.T @ J.T, Kz_matrix
    for column in range(n_z):
        rhs = np.zeros(n)
        rhs[dz] = Kz_matrix[:, column]
        solution = np.linalg.solve(A, rhs)
        np.testing.assert_allclose(
            P[:, column], solution[lam], rtol=1e-8, atol=1e-10 * np.abs(P).max()
        )


def test_synergy_internal_forces_scalar_stiffness_is_identity_multiple():
    rng = np.random.default_rng(3)
    _, _, G, _ = _sphere_grasp(rng, 3)
    J, S = 0.05 * rng.normal(size=(9, 9)), rng.normal(size=(9, 2))
    np.testing.assert_allclose(
        synergy_internal_forces(G, J, S, 1e3, 2.0, 3.0),
        synergy_internal_forces(
            G, J, S, 1e3 * np.eye(9), 2.0 * np.eye(9), 3 * np.eye(2)
        ),
        rtol=1e-12,
        atol=1e-12,
    )


def test_synergy_internal_forces_rejects_bad_stiffness_and_shapes():
    rng = np.random.default_rng(4)
    _, _, G, _ = _sphere_grasp(rng, 3)
    J, S = rng.normal(size=(9, 6)), rng.normal(size=(6, 2))
    not_symmetric = np.eye(6) + np.triu(np.ones((6, 6)), 1)
    indefinite = np.diag([1.0, 1, 1, 1, 1, -1])
    with pytest.raises(ValueError, match="Kq must be symmetric"):
        synergy_internal_forces(G, J, S, 1e3, not_symmetric, 1.0)
    with pytest.raises(ValueError, match="Kq must be positive definite"):
        synergy_internal_forces(G, J, S, 1e3, indefinite, 1.0)
    with pytest.raises(ValueError, match="Ks must be a positive scalar"):
        synergy_internal_forces(G, J, S, -1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"Kz must have shape \(2, 2\)"):
        synergy_internal_forces(G, J, S, 1e3, 1.0, np.eye(3))
    with pytest.raises(ValueError, match=r"J must have shape \(9, n\)"):
        synergy_internal_forces(G, J[:6], S, 1e3, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"S must have shape \(6, n\)"):
        synergy_internal_forces(G, J, S[:5], 1e3, 1.0, 1.0)


def test_internal_force_basis_is_orthonormal_and_spans_range():
    rng = np.random.default_rng(5)
    _, _, G, _ = _sphere_grasp(rng, 3)
    # 8 synergies but only 3 n_c - 6 = 3 internal directions: rank 3.
    J, S = 0.05 * rng.normal(size=(9, 15)), rng.normal(size=(15, 8))
    P = synergy_internal_forces(G, J, S, 2e3, 3.0, 3.0)
    E = internal_force_basis(P)
    assert E.shape == (9, 3)
    np.testing.assert_allclose(E.T @ E, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(E @ (E.T @ P), P, atol=1e-9 * np.abs(P).max())
    assert np.abs(G @ E).max() < 1e-9
    # Fewer synergies than internal directions: full column rank.
    P2 = synergy_internal_forces(G, J, S[:, :2], 2e3, 3.0, 3.0)
    E2 = internal_force_basis(P2)
    assert E2.shape == (9, 2)
    np.testing.assert_allclose(E2 @ (E2.T @ P2), P2, atol=1e-9 * np.abs(P2).max())


def test_internal_force_basis_of_zero_map_is_empty():
    assert internal_force_basis(np.zeros((9, 3))).shape == (9, 0)
    assert internal_force_basis(np.zeros((9, 0))).shape == (9, 0)


def test_two_contact_synergy_basis_is_the_squeeze():
    points, _, G, squeeze = _antipodal()
    rng = np.random.default_rng(6)
    J, S = 0.05 * rng.normal(size=(6, 8)), rng.normal(size=(8, 2))
    E = internal_force_basis(synergy_internal_forces(G, J, S, 1e3, 2.0, 2.0))
    assert E.shape == (6, 1)
    assert abs(abs(float(E[:, 0] @ squeeze[:, 0])) - 1.0) < 1e-9


# ---------------------------------------------------------- force-closure cost


def _v_by_hand(sigma):
    a, b, c = 3 / (2 * K**4), 4 / K**3, 3 / K**2
    return 1 / (2 * sigma**2) if sigma < -K else a * sigma**2 + b * sigma + c


@pytest.mark.parametrize("tangential", [1.0, 4.0, 6.0])  # inside, boundary, outside
def test_force_closure_cost_by_hand(tangential):
    # Normal force 5 N along n = z; the cone boundary is at |t| = mu 5 = 4 N.
    forces = np.array([[tangential, 0.0, 5.0]])
    normals = np.array([[0.0, 0.0, 1.0]])
    norm = math.sqrt(tangential**2 + 25.0)
    sigma = [1.0 - 5.0, norm - 30.0, norm / math.sqrt(1.0 + 0.64) - 5.0]
    dut = force_closure_cost_terms(forces, normals)
    np.testing.assert_allclose(dut, [sigma], rtol=1e-14, atol=1e-14)
    if tangential == 4.0:
        assert abs(dut[0, 2]) < 1e-14  # sqrt(41) / sqrt(1.64) = 5
    else:
        assert (dut[0, 2] < 0) == (tangential < 4.0)
    expected = sum(_v_by_hand(s) for s in sigma)
    assert math.isclose(force_closure_cost(forces, normals), expected, rel_tol=1e-12)
    # Stacked input gives the same cost.
    assert force_closure_cost(forces.reshape(-1), normals) == force_closure_cost(
        forces, normals
    )


def test_force_closure_cost_on_boundary_is_c():
    forces = np.array([[4.0, 0.0, 5.0]])  # sigma_3 = 0 exactly
    V = force_closure_penalty(force_closure_cost_terms(forces, [[0.0, 0.0, 1.0]]))
    assert math.isclose(V[0, 2], 3.0 / K**2, rel_tol=1e-9)


def test_penalty_coefficients_match_design():
    assert penalty_coefficients(K) == pytest.approx((1.5 / K**4, 4 / K**3, 3 / K**2))


@pytest.mark.parametrize("k", [0.01, 0.5])
def test_penalty_is_c2_at_minus_k(k):
    # Value, slope and curvature of 1 / (2 sigma^2) at sigma = -k.
    barrier = (1 / (2 * k**2), 1 / k**3, 3 / k**4)
    # Left and right limits of the analytic derivatives.
    delta = 1e-9 * k
    for side in (-delta, delta):
        derivatives = force_closure_penalty_derivatives(-k + side, k)
        for value, expected in zip(derivatives, barrier, strict=True):
            assert math.isclose(float(value), expected, rel_tol=1e-7)
    # One-sided finite differences of the implemented values, each stencil
    # (offsets 1, 2, 3 h from -k) inside one branch; the Lagrange weights
    # give value, slope and curvature at -k (exact on the quadratic branch).
    h = 1e-3 * k
    for direction, rtol in ((1.0, (1e-9, 1e-7, 1e-6)), (-1.0, (1e-6, 1e-4, 2e-2))):
        f = force_closure_penalty(-k + direction * h * np.array([1.0, 2.0, 3.0]), k)
        value = 3 * f[0] - 3 * f[1] + f[2]
        slope = direction * (-2.5 * f[0] + 4 * f[1] - 1.5 * f[2]) / h
        curvature = (f[0] - 2 * f[1] + f[2]) / h**2
        for estimate, expected, tolerance in zip(
            (value, slope, curvature), barrier, rtol, strict=True
        ):
            assert math.isclose(estimate, expected, rel_tol=tolerance)


def test_penalty_derivatives_match_finite_differences():
    sigma = np.array([-3.0, -0.5, -0.02, -0.005, 0.0, 0.7])
    h = 1e-6
    V, dV, d2V = force_closure_penalty_derivatives(sigma, K)
    np.testing.assert_allclose(V, force_closure_penalty(sigma, K))
    plus = force_closure_penalty_derivatives(sigma + h, K)
    minus = force_closure_penalty_derivatives(sigma - h, K)
    np.testing.assert_allclose(dV, (plus[0] - minus[0]) / (2 * h), rtol=1e-6)
    np.testing.assert_allclose(d2V, (plus[1] - minus[1]) / (2 * h), rtol=1e-6)
    assert np.all(dV > 0) and np.all(d2V > 0) and np.all(V > 0)


def _derivative_test_forces():
    # Contact 0 comfortably inside; 1 slightly outside the cone (quadratic
    # branch of sigma_3); 2 below f_min (quadratic branch of sigma_1).
    normals = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, -1.0, 0.0]])
    forces = np.array([[1.0, -2.0, 8.0], [-1.5, 3.2, 3.0], [0.3, -0.5, 0.2]])
    return forces, normals


def test_cost_derivatives_match_central_differences():
    forces, normals = _derivative_test_forces()
    sigma = force_closure_cost_terms(forces, normals)
    assert (sigma > -K).sum() >= 2 and (sigma < -K).sum() >= 2  # both branches
    V, gradient, hessian = force_closure_cost_derivatives(forces, normals)
    assert math.isclose(V, force_closure_cost(forces, normals), rel_tol=1e-12)
    x = forces.reshape(-1)
    h = 1e-5
    fd_gradient = np.empty(9)
    fd_hessian = np.empty((9, 9))
    for i in range(9):
        step = np.zeros(9)
        step[i] = h
        fd_gradient[i] = (
            force_closure_cost(x + step, normals)
            - force_closure_cost(x - step, normals)
        ) / (2 * h)
        g_plus = force_closure_cost_derivatives(x + step, normals)[1]
        g_minus = force_closure_cost_derivatives(x - step, normals)[1]
        fd_hessian[:, i] = (g_plus - g_minus) / (2 * h)
    np.testing.assert_allclose(gradient, fd_gradient, rtol=1e-6, atol=1e-6 * V)
    np.testing.assert_allclose(hessian, fd_hessian, rtol=1e-5, atol=1e-6 * V)
    np.testing.assert_allclose(hessian, hessian.T, atol=1e-9 * np.abs(hessian).max())
    # Block diagonal: contacts do not interact.
    assert np.all(hessian[:3, 3:] == 0)


def test_cost_derivatives_are_finite_at_zero_force():
    forces = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 3.0]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    V, gradient, hessian = force_closure_cost_derivatives(forces, normals)
    assert np.all(np.isfinite(gradient)) and np.all(np.isfinite(hessian))
    assert math.isclose(V, force_closure_cost(forces, normals), rel_tol=1e-12)


def test_cost_rejects_bad_input():
    normals = np.array([[0.0, 0.0, 1.0]])
    with pytest.raises(ValueError, match="normals must be unit"):
        force_closure_cost([[0, 0, 1.0]], [[0, 0, 2.0]])
    with pytest.raises(ValueError, match=r"forces must have shape \(1, 3\) or \(3,\)"):
        force_closure_cost(np.zeros(4), normals)
    with pytest.raises(ValueError, match="f_max must be > f_min"):
        force_closure_cost(np.zeros(3), normals, f_min=5.0, f_max=2.0)
    with pytest.raises(ValueError, match="mu must be"):
        force_closure_cost(np.zeros(3), normals, mu=0.0)
    with pytest.raises(ValueError, match="k must be > 0"):
        force_closure_cost(np.zeros(3), normals, k=-1.0)


# ------------------------------------------------------ force-closure quality


def _five_contact_problem():
    rng = np.random.default_rng(11)
    center, points, G, normals = _sphere_grasp(rng, 5)
    w = np.array([0.0, 0.0, -9.81 * 0.2, 0.0, 0.0, 0.0])  # 0.2 kg object
    return G, _full_internal_basis(G), normals, w


def test_quality_is_a_minimum_and_stationary():
    G, E, normals, w = _five_contact_problem()
    result = force_closure_quality(G, E, normals, w)
    assert isinstance(result, ForceClosureQuality)
    v_star, y = result[:2]
    lambda_0 = -np.linalg.pinv(G) @ w
    assert math.isclose(
        v_star, force_closure_cost(lambda_0 + E @ y, normals), rel_tol=1e-12
    )
    assert result.feasible
    assert np.all(force_closure_cost_terms(lambda_0 + E @ y, normals) < 0)
    rng = np.random.default_rng(12)
    for scale in (0.01, 0.3, 3.0):
        for _ in range(10):
            trial = y + scale * rng.normal(size=y.shape)
            assert v_star <= force_closure_cost(lambda_0 + E @ trial, normals)
    # Central differences of V(y) vanish at the minimum.
    h = 1e-5
    for i in range(y.shape[0]):
        step = h * np.eye(y.shape[0])[i]
        plus = force_closure_cost(lambda_0 + E @ (y + step), normals)
        minus = force_closure_cost(lambda_0 + E @ (y - step), normals)
        assert abs(plus - minus) / (2 * h) < 1e-6 * v_star


def test_quality_of_antipodal_grasp_matches_brute_force():
    points, normals, G, E = _antipodal()
    w = np.array([0.0, 0.0, -2.0, 0.0, 0.0, 0.0])  # 2 N weight, 1 N per contact
    result = force_closure_quality(G, E, normals, w)
    lambda_0 = -np.linalg.pinv(G) @ w
    np.testing.assert_allclose(lambda_0, [0, 0, 1.0, 0, 0, 1.0], atol=1e-12)

    def V(s):
        return force_closure_cost(lambda_0 + E[:, 0] * s, normals)

    brute = minimize_scalar(
        V, bounds=(0.0, 60.0), method="bounded", options={"xatol": 1e-10}
    )
    assert result.feasible
    assert math.isclose(result.y[0], brute.x, rel_tol=1e-6)
    assert math.isclose(result.v_star, brute.fun, rel_tol=1e-9)
    assert result.v_star <= brute.fun * (1 + 1e-12)
    assert result.iterations <= 20


def test_quality_converges_from_any_start():
    # Random grasps, loads and starts (some far outside the feasible set,
    # where full Newton steps overshoot and the line search must backtrack).
    rng = np.random.default_rng(0)
    for _ in range(300):
        n_contacts = int(rng.integers(2, 6))
        directions = rng.normal(size=(n_contacts, 3))
        directions /= np.linalg.norm(directions, axis=1)[:, None]
        G = grasp_matrix(0.03 * directions, np.zeros(3))
        E = _full_internal_basis(G)
        if E.shape[1] == 0:
            continue
        w = rng.normal(size=6) * [1, 1, 1, 0.01, 0.01, 0.01]
        y0 = rng.normal(size=E.shape[1]) * rng.choice([0.1, 10.0, 100.0])
        start = force_closure_quality(G, E, -directions, w, y0=y0)
        default = force_closure_quality(G, E, -directions, w)
        assert start.iterations < 50 and default.iterations < 50
        assert math.isclose(start.v_star, default.v_star, rel_tol=1e-8)


def test_quality_warm_start_needs_fewer_iterations():
    G, E, normals, w = _five_contact_problem()
    previous = force_closure_quality(G, E, normals, w)
    w_next = w + np.array([0.05, -0.02, 0.0, 0.0, 0.002, 0.0])  # next control tick
    cold = force_closure_quality(G, E, normals, w_next)
    warm = force_closure_quality(G, E, normals, w_next, y0=previous.y)
    assert math.isclose(cold.v_star, warm.v_star, rel_tol=1e-8)
    assert warm.iterations < cold.iterations
    assert force_closure_quality(G, E, normals, w_next, y0=warm.y).iterations <= 1
    # The default start (a squeeze along the normals) beats y = 0, the apex of
    # every friction cone, from where the barrier is crossed in few steps.
    zero = force_closure_quality(G, E, normals, w_next, y0=np.zeros(E.shape[1]))
    assert math.isclose(zero.v_star, cold.v_star, rel_tol=1e-8)
    assert cold.iterations < zero.iterations <= 20


def test_quality_of_infeasible_grasp_is_finite():
    points, _, G, E = _antipodal()
    same = np.array([[-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])  # both normals alike
    result = force_closure_quality(G, E, same)
    assert not result.feasible
    assert math.isfinite(result.v_star)
    # One contact always pulls: sigma_1 >= f_min > 0, so V >= c = 3 / k^2.
    assert result.v_star >= 3.0 / K**2
    s = np.linspace(-60, 60, 2001)
    brute = min(force_closure_cost(E[:, 0] * t, same) for t in s)
    assert result.v_star <= brute * (1 + 1e-12)


def test_quality_unbalanced_torque_is_infeasible():
    # Two hard fingers cannot resist a moment about the line joining them.
    points, normals, G, E = _antipodal()
    result = force_closure_quality(G, E, normals, w=[0, 0, 0, 0.01, 0, 0])
    assert not result.feasible
    assert force_closure_quality(G, E, normals).feasible


def test_quality_with_empty_basis():
    G, _, normals, w = _five_contact_problem()
    result = force_closure_quality(G, np.zeros((15, 0)), normals, w)
    lambda_0 = -np.linalg.pinv(G) @ w
    assert result.y.shape == (0,)
    assert result.iterations == 0
    assert math.isclose(
        result.v_star, force_closure_cost(lambda_0, normals), rel_tol=1e-12
    )
    assert not result.feasible  # no squeeze: sigma_1 > 0 somewhere


def test_quality_with_synergy_basis():
    rng = np.random.default_rng(13)
    _, _, G, normals = _sphere_grasp(rng, 5)
    J, S = 0.05 * rng.normal(size=(15, 20)), rng.normal(size=(20, 4))
    E = internal_force_basis(synergy_internal_forces(G, J, S, 3e3, 5.0, 5.0))
    result = force_closure_quality(G, E, normals)
    full = force_closure_quality(G, _full_internal_basis(G), normals)
    # Fewer controllable internal forces cannot give a better grasp.
    assert full.v_star <= result.v_star * (1 + 1e-10)
    for _ in range(10):
        trial = result.y + rng.normal(size=4)
        assert result.v_star <= force_closure_cost(E @ trial, normals)


def test_quality_with_rank_deficient_basis():
    # A synergy-mapped basis E S (the paper's E_s) may have dependent columns:
    # the minimum is that of its range.
    G, E, normals, w = _five_contact_problem()
    mapped = E[:, :4] @ np.random.default_rng(14).normal(size=(4, 6))
    result = force_closure_quality(G, mapped, normals, w)
    reference = force_closure_quality(G, internal_force_basis(mapped), normals, w)
    assert result.y.shape == (6,) and result.iterations < 50
    assert math.isclose(result.v_star, reference.v_star, rel_tol=1e-9)


def test_quality_rejects_bad_input():
    G, E, normals, w = _five_contact_problem()
    with pytest.raises(ValueError, match=r"E must have shape \(15, n\)"):
        force_closure_quality(G, E[:12], normals)
    with pytest.raises(ValueError, match="G E = 0"):
        force_closure_quality(G, np.eye(15)[:, :3], normals)
    with pytest.raises(ValueError, match=r"y0 must have shape \(9,\)"):
        force_closure_quality(G, E, normals, y0=np.zeros(3))
    with pytest.raises(ValueError, match=r"w must have shape \(6,\)"):
        force_closure_quality(G, E, normals, w=np.zeros(3))
    with pytest.raises(ValueError, match=r"normals must have shape \(5, 3\)"):
        force_closure_quality(G, E, normals[:4])


# ------------------------------------------------------------------- geometry


def test_contact_polygon_area_closed_forms():
    rotation = Rotation.from_euler("xyz", [0.3, -0.7, 1.1]).as_matrix()
    offset = np.array([0.1, -0.05, 0.2])

    def place(points):
        return np.asarray(points) @ rotation.T + offset

    a, b, c = (
        np.array([0.0, 0, 0]),
        np.array([0.05, 0.01, 0.02]),
        np.array([0.01, 0.04, -0.01]),
    )
    triangle = 0.5 * np.linalg.norm(np.cross(b - a, c - a))
    assert math.isclose(contact_polygon_area([a, b, c]), triangle, rel_tol=1e-12)
    # Square of side s with an interior contact, in a tilted plane.
    s = 0.04
    square = [[0, 0, 0], [s, 0, 0], [s, s, 0], [0, s, 0], [0.3 * s, 0.6 * s, 0]]
    assert math.isclose(contact_polygon_area(place(square)), s * s, rel_tol=1e-12)
    # Regular pentagon of circumradius R, contacts in shuffled order.
    R = 0.03
    angles = 2 * np.pi * np.array([3, 0, 4, 1, 2]) / 5
    pentagon = np.column_stack([R * np.cos(angles), R * np.sin(angles), np.zeros(5)])
    expected = 2.5 * R**2 * math.sin(2 * math.pi / 5)
    assert math.isclose(contact_polygon_area(place(pentagon)), expected, rel_tol=1e-12)
    # Square corners alternately +-d off its plane: the best-fit plane is the
    # mid-plane and the projected area is s^2 (the skew polygon's is larger).
    d = 0.005
    skew = [[s, s, d], [-s, s, -d], [-s, -s, d], [s, -s, -d]]
    assert math.isclose(contact_polygon_area(place(skew)), 4 * s * s, rel_tol=1e-12)
    # Degenerate: collinear or fewer than three contacts.
    assert contact_polygon_area(place([[0, 0, 0], [0.01, 0, 0], [0.03, 0, 0]])) < 1e-15
    assert contact_polygon_area(place([[0, 0, 0], [0.01, 0, 0]])) == 0.0


def test_distance_point_to_line_closed_form():
    rotation = Rotation.from_euler("zyx", [0.4, 1.0, -0.2]).as_matrix()
    offset = np.array([0.02, 0.03, -0.01])

    def place(p):
        return rotation @ np.asarray(p, dtype=float) + offset

    # Line = x axis; p = (7, 3, 4) is 5 away, also beyond the segment ends.
    a, b = place([0, 0, 0]), place([2, 0, 0])
    assert math.isclose(
        distance_point_to_line(place([7, 3, 4]), a, b), 5.0, rel_tol=1e-12
    )
    assert distance_point_to_line(place([-3, 0, 0]), a, b) < 1e-12
    with pytest.raises(ValueError, match="a and b must be distinct"):
        distance_point_to_line(a, b, b)


def test_pinch_offset_closed_form():
    rotation = Rotation.from_euler("zyx", [-0.7, 0.3, 1.1]).as_matrix()
    offset = np.array([0.01, -0.02, 0.05])

    def place(p):
        return rotation @ np.asarray(p, dtype=float) + offset

    # Contacts on the two faces of a 2 mm plate (normal x), 3 and 4 apart
    # along the faces: offset 5, whatever the normal's length or sign.
    a, b = place([0, 0, 0]), place([0.002, 0.003, 0.004])
    normal = rotation @ np.array([1.0, 0.0, 0.0])
    assert math.isclose(pinch_offset(a, normal, b), 0.005, rel_tol=1e-12)
    assert math.isclose(pinch_offset(a, -3.0 * normal, b), 0.005, rel_tol=1e-12)
    # Opposed contacts: no offset; the friction-cone condition offset <= mu t.
    assert pinch_offset(a, normal, place([0.002, 0, 0])) < 1e-15
    with pytest.raises(ValueError, match="normal must be a non-zero"):
        pinch_offset(a, np.zeros(3), b)
