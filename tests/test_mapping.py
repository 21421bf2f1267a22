import itertools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drake_synergy.object_mapping.virtual_sphere import (
    damped_pinv,
    minimum_enclosing_sphere,
    minimum_enclosing_sphere_and_support,
    robot_joint_velocities,
    scale_factor,
    scaling_matrix,
    skew,
    sphere_motion_matrix,
    sphere_twist,
)


def brute_force_sphere(points):
    """Minimum over the circumcentres of all 1-4 point subsets (centre in the
    subset's affine hull) of the largest distance to a point.

    The optimal centre is the circumcentre of its support, and every other
    centre needs a larger radius to enclose the points.
    """
    best = None
    for k in range(1, 5):
        for subset in itertools.combinations(range(len(points)), k):
            p = points[list(subset)]
            V = (p[1:] - p[0]).T
            if k == 1:
                center = p[0]
            else:
                G = V.T @ V
                if np.linalg.matrix_rank(G, tol=1e-9 * np.trace(G)) < k - 1:
                    continue
                center = p[0] + V @ np.linalg.solve(G, 0.5 * np.diag(G))
            radius = np.max(np.linalg.norm(points - center, axis=1))
            if best is None or radius < best[1]:
                best = (center, radius)
    return best


def degenerate_sets():
    rng = np.random.default_rng(7)
    a, b, c = rng.normal(size=(3, 3))
    cube = np.array(list(itertools.product([0.0, 1.0], repeat=3)))
    yield np.array([[0.1, -0.2, 0.3]])
    yield np.array([a, b])
    yield np.array([a, a, a])
    yield np.array([a, b, a, b, b])
    # Collinear, including points between the extremes.
    yield np.array([a + s * (b - a) for s in (0.0, 0.3, 1.0, 0.7, -0.4)])
    # Coplanar points.
    yield np.array([a + s * (b - a) + t * (c - a) for s, t in rng.uniform(size=(7, 2))])
    # Cospherical: the cube's vertices (many coplanar quadruples).
    yield cube
    yield cube[rng.permutation(8)]
    # Cocircular: a regular polygon.
    angles = np.linspace(0.0, 2.0 * np.pi, 6, endpoint=False)
    yield np.column_stack([np.cos(angles), np.sin(angles), np.zeros(6)])
    # Duplicates of a non-trivial support.
    yield np.vstack([cube[:4], cube[:4], [[0.5, 0.5, 0.5]]])


def random_sets():
    rng = np.random.default_rng(1)
    for n in range(1, 9):
        for _ in range(40):
            yield rng.normal(size=(n, 3)) * rng.uniform(0.01, 2.0)
        # Hand-sized sets far from the origin.
        for _ in range(5):
            yield rng.normal(size=(n, 3)) * 0.05 + [1.2, -0.8, 2.5]
        # Points on a sphere: all of them support candidates.
        for _ in range(5):
            u = rng.normal(size=(n, 3))
            yield 0.3 * u / np.linalg.norm(u, axis=1, keepdims=True) + [1, -2, 0.5]


@pytest.mark.parametrize(
    "points", list(degenerate_sets()) + list(random_sets()), ids=lambda p: f"n{len(p)}"
)
def test_minimum_enclosing_sphere_matches_brute_force(points):
    center, radius = minimum_enclosing_sphere(points)
    expected_center, expected_radius = brute_force_sphere(points)
    assert radius == pytest.approx(expected_radius, abs=1e-12)
    np.testing.assert_allclose(center, expected_center, atol=1e-12)
    assert np.all(np.linalg.norm(points - center, axis=1) <= radius * (1 + 1e-15))


def test_minimum_enclosing_sphere_closed_forms():
    center, radius = minimum_enclosing_sphere([[1.0, 2.0, 3.0]])
    np.testing.assert_array_equal(center, [1.0, 2.0, 3.0])
    assert radius == 0.0
    center, radius = minimum_enclosing_sphere([[-1.0, 0, 0], [1.0, 0, 0], [0, 0.5, 0]])
    np.testing.assert_allclose(center, 0.0, atol=1e-15)
    assert radius == pytest.approx(1.0, abs=1e-15)
    # Regular tetrahedron with its vertices on the unit sphere.
    tetra = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) / np.sqrt(3)
    center, radius = minimum_enclosing_sphere(tetra + [5.0, 6.0, 7.0])
    np.testing.assert_allclose(center, [5.0, 6.0, 7.0], atol=1e-14)
    assert radius == pytest.approx(1.0, abs=1e-14)


def test_minimum_enclosing_sphere_is_deterministic_and_order_free():
    points = np.random.default_rng(3).normal(size=(6, 3))
    first = minimum_enclosing_sphere(points)
    again = minimum_enclosing_sphere(points)
    np.testing.assert_array_equal(first[0], again[0])
    assert first[1] == again[1]
    flipped = minimum_enclosing_sphere(points[::-1])
    np.testing.assert_allclose(flipped[0], first[0], atol=1e-13)


@pytest.mark.parametrize(
    "points", [np.zeros((0, 3)), np.zeros((4, 2)), np.zeros(3), [[0, np.nan, 0]]]
)
def test_minimum_enclosing_sphere_rejects_bad_points(points):
    with pytest.raises(ValueError, match="points"):
        minimum_enclosing_sphere(points)


def test_skew_is_cross_product():
    v, w = np.array([0.3, -1.2, 2.0]), np.array([-0.7, 0.4, 1.1])
    np.testing.assert_allclose(skew(v) @ w, np.cross(v, w), atol=1e-15)
    np.testing.assert_array_equal(skew(v), -skew(v).T)
    with pytest.raises(ValueError, match="v must have shape"):
        skew([1.0, 2.0])


def test_sphere_motion_matrix_matches_eq1():
    rng = np.random.default_rng(4)
    points, center = rng.normal(size=(5, 3)), rng.normal(size=3)
    o_dot, omega, rdot = rng.normal(size=3), rng.normal(size=3), 0.37
    A = sphere_motion_matrix(points, center)
    expected = o_dot + np.cross(omega, points - center) + rdot * (points - center)
    np.testing.assert_allclose(
        A @ np.concatenate([o_dot, omega, [rdot]]), expected.ravel(), atol=1e-14
    )
    out = np.full((15, 7), np.nan)
    assert sphere_motion_matrix(points, center, out=out) is out
    np.testing.assert_array_equal(out, A)
    with pytest.raises(ValueError, match="out must have shape"):
        sphere_motion_matrix(points, center, out=np.empty((14, 7)))
    with pytest.raises(ValueError, match="center must have shape"):
        sphere_motion_matrix(points, center[:2])


def test_pinv_of_A_recovers_a_known_sphere_motion():
    rng = np.random.default_rng(5)
    points = rng.normal(size=(4, 3)) * 0.05
    center, _ = minimum_enclosing_sphere(points)
    A = sphere_motion_matrix(points, center)
    twist = np.concatenate([rng.normal(size=3) * 0.1, rng.normal(size=3), [-0.8]])
    np.testing.assert_allclose(damped_pinv(A) @ (A @ twist), twist, atol=1e-12)


def test_sphere_twist_equals_finite_differences_of_a_sphere_motion():
    # p_i(t) = o(t) + exp(rho t) R(t) d_i: translation, rotation and uniform
    # scaling about the centre; the minimum enclosing sphere follows it.
    rng = np.random.default_rng(6)
    d0 = rng.normal(size=(5, 3)) * 0.04
    o0, v, omega, rho = (
        rng.normal(size=3) * 0.1,
        rng.normal(size=3) * 0.2,
        rng.normal(size=3),
        0.6,
    )

    def points_at(t):
        R = Rotation.from_rotvec(omega * t).as_matrix()
        return o0 + v * t + np.exp(rho * t) * d0 @ R.T

    t, h = 0.3, 1e-6
    p = points_at(t)
    p_dot = (points_at(t + h) - points_at(t - h)) / (2 * h)
    center, radius = minimum_enclosing_sphere(p)
    # Eq. (3) with J_h = S_h = I: the point velocities are the input.
    n = 3 * len(p)
    twist = sphere_twist(
        sphere_motion_matrix(p, center), np.eye(n), np.eye(n), p_dot.ravel()
    )
    center_dot = (
        minimum_enclosing_sphere(points_at(t + h))[0]
        - minimum_enclosing_sphere(points_at(t - h))[0]
    ) / (2 * h)
    np.testing.assert_allclose(twist[:3], center_dot, atol=1e-7)
    np.testing.assert_allclose(twist[3:6], omega, atol=1e-7)
    radius_rate = (
        minimum_enclosing_sphere(points_at(t + h))[1]
        - minimum_enclosing_sphere(points_at(t - h))[1]
    ) / (2 * h)
    assert twist[6] == pytest.approx(rho, abs=1e-7)
    assert twist[6] == pytest.approx(radius_rate / radius, abs=1e-6)


def test_sphere_twist_composes_eq3():
    rng = np.random.default_rng(8)
    A_h, J_h, S_h, zdot = (
        rng.normal(size=(15, 7)),
        rng.normal(size=(15, 20)),
        rng.normal(size=(20, 2)),
        rng.normal(size=2),
    )
    expected = np.linalg.pinv(A_h) @ J_h @ S_h @ zdot
    np.testing.assert_allclose(sphere_twist(A_h, J_h, S_h, zdot), expected, atol=1e-12)
    with pytest.raises(ValueError, match="J_h must have shape"):
        sphere_twist(A_h, J_h[:12], S_h, zdot)
    with pytest.raises(ValueError, match="S_h must have shape"):
        sphere_twist(A_h, J_h, S_h[:19], zdot)
    with pytest.raises(ValueError, match="zdot must have shape"):
        sphere_twist(A_h, J_h, S_h, np.ones(3))
    with pytest.raises(ValueError, match="A_h must have shape"):
        sphere_twist(A_h[:, :6], J_h, S_h, zdot)


def test_damped_pinv_is_exact_when_well_conditioned():
    rng = np.random.default_rng(9)
    for shape in [(6, 4), (4, 6), (5, 5)]:
        A = rng.normal(size=shape)
        np.testing.assert_allclose(damped_pinv(A), np.linalg.pinv(A), atol=1e-12)
    # Rank-deficient: the Moore-Penrose conditions still hold.
    A = rng.normal(size=(6, 2)) @ rng.normal(size=(2, 5))
    P = damped_pinv(A)
    np.testing.assert_allclose(A @ P @ A, A, atol=1e-12)
    np.testing.assert_allclose(P @ A @ P, P, atol=1e-12)
    np.testing.assert_allclose(P, np.linalg.pinv(A), atol=1e-12)


def test_damped_pinv_damping_rule():
    sigma = np.array([2.0, 1e-3, 1e-8])
    U = Rotation.from_rotvec([0.2, -0.4, 0.9]).as_matrix()
    V = Rotation.from_rotvec([-1.0, 0.3, 0.5]).as_matrix()
    A = U @ np.diag(sigma) @ V.T
    eps = 1e-6 * 2.0
    expected_gain = np.array([1 / 2.0, 1 / 1e-3, 1e-8 / eps**2])
    np.testing.assert_allclose(
        damped_pinv(A), V @ np.diag(expected_gain) @ U.T, rtol=1e-6
    )
    # Bounded by 1 / eps; zero damping inverts every singular value.
    assert np.linalg.norm(damped_pinv(A), 2) <= 1 / eps * (1 + 1e-9)
    np.testing.assert_allclose(
        damped_pinv(A, damping=0.0), V @ np.diag(1 / sigma) @ U.T, rtol=1e-6
    )
    np.testing.assert_array_equal(damped_pinv(np.zeros((3, 2))), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="damping"):
        damped_pinv(A, damping=-1.0)
    with pytest.raises(ValueError, match="A must be"):
        damped_pinv(np.ones(3))


def test_scaling():
    assert scale_factor(0.06, 0.04) == pytest.approx(1.5)
    np.testing.assert_array_equal(np.diag(scaling_matrix(1.5)), [1.5] * 3 + [1.0] * 4)
    assert np.count_nonzero(scaling_matrix(1.5)) == 7
    for bad in (0.0, -1.0, np.inf, np.nan):
        with pytest.raises(ValueError, match="k must be"):
            scaling_matrix(bad)
        with pytest.raises(ValueError, match="r_human must be"):
            scale_factor(0.1, bad)
        with pytest.raises(ValueError, match="r_robot must be"):
            scale_factor(bad, 0.1)


def robot_problem(n_rows, n_cols, seed):
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(n_rows // 3, 3)) * 0.05
    A_r = sphere_motion_matrix(points, minimum_enclosing_sphere(points)[0])
    J_r = rng.normal(size=(n_rows, n_cols)) * 0.05
    twist_h = np.concatenate([rng.normal(size=3) * 0.1, rng.normal(size=3), [0.4]])
    return J_r, A_r, scaling_matrix(1.3), twist_h


def test_robot_joint_velocities_track_the_scaled_sphere_exactly():
    J_r, A_r, K_c, twist_h = robot_problem(12, 16, seed=10)
    qdot = robot_joint_velocities(J_r, A_r, K_c, twist_h)
    np.testing.assert_allclose(J_r @ qdot, A_r @ K_c @ twist_h, atol=1e-12)
    # Minimum norm: qdot lies in the row space of J_r.
    np.testing.assert_allclose(
        qdot, J_r.T @ np.linalg.lstsq(J_r.T, qdot)[0], atol=1e-12
    )


def test_robot_joint_velocities_least_squares_when_tall():
    J_r, A_r, K_c, twist_h = robot_problem(12, 9, seed=11)
    qdot = robot_joint_velocities(J_r, A_r, K_c, twist_h)
    residual = J_r @ qdot - A_r @ K_c @ twist_h
    assert np.linalg.norm(residual) > 1e-3  # not trivially exact
    np.testing.assert_allclose(J_r.T @ residual, 0.0, atol=1e-13)


def test_robot_joint_velocities_rejects_bad_shapes():
    J_r, A_r, K_c, twist_h = robot_problem(12, 9, seed=12)
    with pytest.raises(ValueError, match="J_r must have shape"):
        robot_joint_velocities(J_r[:9], A_r, K_c, twist_h)
    with pytest.raises(ValueError, match="K_c must have shape"):
        robot_joint_velocities(J_r, A_r, K_c[:6], twist_h)
    with pytest.raises(ValueError, match="twist_h must have shape"):
        robot_joint_velocities(J_r, A_r, K_c, twist_h[:6])


def test_support_hint_changes_only_the_cost():
    rng = np.random.default_rng(11)
    for _ in range(200):
        points = rng.normal(size=(5, 3))
        center, radius, support = minimum_enclosing_sphere_and_support(points)
        # The support points lie on the sphere, the others inside.
        distances = np.linalg.norm(points - center, axis=1)
        assert distances.max() == pytest.approx(radius, rel=1e-12)
        if support is not None:
            np.testing.assert_allclose(distances[list(support)], radius, rtol=1e-6)
        moved = points + 1e-3 * rng.normal(size=points.shape)
        expected = minimum_enclosing_sphere(moved)
        for hint in (support, (0, 1), (0, 1, 2, 3), (4, 9)):
            got = minimum_enclosing_sphere_and_support(moved, hint)
            np.testing.assert_allclose(got[0], expected[0], atol=1e-12)
            assert got[1] == pytest.approx(expected[1], rel=1e-12, abs=1e-15)
