"""Tests of the s-IPC math: object frame, potentials, gradients, damping."""

import dataclasses
import math

import numpy as np
import pytest
import scipy.linalg
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RotationMatrix

from drake_synergy.object_mapping.sipc_damping import (
    double_diagonalization_damping,
    joint_damping_matrix,
    stiffness_block,
    task_inertia,
    task_jacobian_from_tips,
)
from drake_synergy.object_mapping.sipc_frame import (
    frame_pairs,
    object_frame,
    pose_vector,
    virtual_object_frame,
)
from drake_synergy.object_mapping.sipc_params import SipcParams
from drake_synergy.object_mapping.sipc_potentials import (
    connection_potential,
    orientation_error_quaternion,
    sipc_potential_and_gradient,
    spatial_spring_potential,
)
from drake_synergy.systems.recorder import pose_to_vector


def skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def unit(v):
    return v / np.linalg.norm(v)


def rotation(angle, axis):
    return AngleAxis(angle, unit(np.asarray(axis, dtype=float))).rotation()


def random_rotation(rng, max_angle=math.pi):
    return rotation(rng.uniform(0.0, max_angle), rng.normal(size=3))


def random_tips(rng, n):
    """A non-degenerate grasp: tips around an ellipse, in order, then posed."""
    angles = 2.0 * math.pi * (np.arange(n) + rng.uniform(-0.2, 0.2, n)) / n
    radii = rng.uniform(0.03, 0.05, n)
    local = np.column_stack(
        (
            radii * np.cos(angles),
            0.8 * radii * np.sin(angles),
            rng.uniform(-0.01, 0.01, n),
        )
    )
    return local @ random_rotation(rng).T + rng.uniform(-0.1, 0.1, 3)


def random_spd(rng, low, high):
    Q = random_rotation(rng)
    return Q @ np.diag(rng.uniform(low, high, 3)) @ Q.T


def relative_error(actual, expected):
    return np.linalg.norm(actual - expected) / np.linalg.norm(expected)


def assert_rotation(R):
    assert np.all(np.isfinite(R))
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-12)


def eq7_frame(tips):
    """Eq. (7) written out literally for four fingers."""
    u13 = unit(tips[0] - tips[2])
    u24 = unit(tips[1] - tips[3])
    r1 = unit(u13 + u24)
    r3 = unit(np.cross(u13, u24))
    r2 = np.cross(r3, r1)
    return np.column_stack((r1, r2, r3))


# ---------------------------------------------------------------- the frame


def test_four_finger_frame_by_hand():
    # x1 - x3 = (0.08, 0, 0) and x2 - x4 = (0, 0.06, 0.08), so u13 = (1, 0, 0),
    # u24 = (0, 0.6, 0.8): r1 = (1, 0.6, 0.8)/sqrt(2), r3 = u13 x u24 =
    # (0, -0.8, 0.6), r2 = r3 x r1 = (-1, 0.6, 0.8)/sqrt(2).
    tips = np.array(
        [
            [0.05, 0.01, 0.01],
            [0.01, 0.04, 0.02],
            [-0.03, 0.01, 0.01],
            [0.01, -0.02, -0.06],
        ]
    )
    dut = object_frame(tips)
    s = math.sqrt(2.0)
    expected = np.array(
        [[1.0 / s, -1.0 / s, 0.0], [0.6 / s, 0.6 / s, -0.8], [0.8 / s, 0.8 / s, 0.6]]
    )
    np.testing.assert_allclose(dut.R, expected, atol=1e-14)
    np.testing.assert_allclose(dut.x, [0.01, 0.01, -0.005], atol=1e-15)
    assert not dut.singular


def test_four_finger_planar_square_by_hand():
    centre = np.array([0.1, -0.2, 0.3])
    tips = centre + np.array(
        [[0.04, 0.0, 0.0], [0.0, 0.03, 0.0], [-0.04, 0.0, 0.0], [0.0, -0.03, 0.0]]
    )
    dut = object_frame(tips)
    s = math.sqrt(0.5)
    expected = np.array([[s, -s, 0.0], [s, s, 0.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(dut.R, expected, atol=1e-14)
    np.testing.assert_allclose(dut.x, centre, atol=1e-15)


def test_general_rule_is_eq7_for_four_fingers():
    rng = np.random.default_rng(1)
    for _ in range(50):
        tips = random_tips(rng, 4)
        # Out-of-plane tips make the diagonals skew, the general case.
        tips += rng.uniform(-0.02, 0.02, (4, 3))
        np.testing.assert_allclose(object_frame(tips).R, eq7_frame(tips), atol=1e-12)
    assert frame_pairs(4) == [(1, 3), (2, 4)]


def test_three_finger_frame_by_hand():
    # u12 = unit(x1 - x2) = (-0.6, -0.8, 0), u13 = (0.6, -0.8, 0):
    # r1 = (0, -1, 0); the triangle 1-2-3 runs counter-clockwise about +z,
    # so r3 = (0, 0, 1) and r2 = r3 x r1 = (1, 0, 0).
    tips = np.array([[0.0, 0.0, 0.0], [0.03, 0.04, 0.0], [-0.03, 0.04, 0.0]])
    dut = object_frame(tips)
    np.testing.assert_allclose(
        dut.R, [[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], atol=1e-14
    )
    np.testing.assert_allclose(dut.x, [0.0, 0.08 / 3.0, 0.0], atol=1e-15)
    # Reversing the finger order flips the normal.
    reversed_order = object_frame(tips[[0, 2, 1]])
    np.testing.assert_allclose(reversed_order.R[:, 2], [0.0, 0.0, -1.0], atol=1e-14)


def test_five_finger_planar_frame():
    rng = np.random.default_rng(2)
    pairs = [(1, 3), (1, 4), (2, 4), (2, 5), (3, 5)]
    assert frame_pairs(5) == pairs
    for _ in range(20):
        # Strictly increasing within one turn: a simple, convex pentagon.
        angles = 2.0 * math.pi * (np.arange(5) + rng.uniform(-0.3, 0.3, 5)) / 5
        local = 0.04 * np.column_stack((np.cos(angles), np.sin(angles), np.zeros(5)))
        R_plane = random_rotation(rng)
        tips = local @ R_plane.T
        dut = object_frame(tips)
        expected_r1 = unit(sum(unit(tips[i - 1] - tips[j - 1]) for i, j in pairs))
        np.testing.assert_allclose(dut.R[:, 0], expected_r1, atol=1e-12)
        # Counter-clockwise in the plane: r3 is the plane's +z.
        np.testing.assert_allclose(dut.R[:, 2], R_plane[:, 2], atol=1e-12)


@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_frame_orthonormal_and_equivariant(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        tips = random_tips(rng, n)
        dut = object_frame(tips)
        assert not dut.singular
        assert_rotation(dut.R)
        np.testing.assert_allclose(dut.x, tips.mean(axis=0), atol=1e-15)
        Q = random_rotation(rng)
        t = rng.normal(size=3)
        moved = object_frame(tips @ Q.T + t)
        np.testing.assert_allclose(moved.R, Q @ dut.R, atol=1e-12)
        np.testing.assert_allclose(moved.x, Q @ dut.x + t, atol=1e-14)


def _rotations_of_every_quaternion_branch():
    """Random rotations and half turns about each axis (and near them), so
    that the trace and each diagonal entry is the largest."""
    rng = np.random.default_rng(7)
    rotations = [np.eye(3)]
    for _ in range(2000):
        q = rng.normal(size=4)
        rotations.append(RotationMatrix(Quaternion(q / np.linalg.norm(q))).matrix())
    for axis in np.eye(3):
        for angle in (np.pi, np.pi - 1e-9, np.pi - 0.3, -np.pi + 1e-6):
            rotations.append(RotationMatrix(AngleAxis(angle, axis)).matrix())
    return rotations


def test_pose_vector_is_drakes_pose_to_vector():
    rng = np.random.default_rng(8)
    for R in _rotations_of_every_quaternion_branch():
        x = rng.normal(size=3)
        X = RigidTransform(RotationMatrix(R), x)
        ours = pose_vector(R, x)
        np.testing.assert_allclose(ours, pose_to_vector(X), rtol=0, atol=1e-12)
        assert ours[3] >= 0.0  # Drake's sign: w >= 0
    with pytest.raises(ValueError, match="shape"):
        pose_vector(np.eye(3), np.zeros(4))


def test_virtual_object_frame_is_a_rigid_transform():
    tips = random_tips(np.random.default_rng(3), 4)
    X_WO, singular = virtual_object_frame(tips)
    frame = object_frame(tips)
    assert isinstance(X_WO, RigidTransform)
    assert singular is False
    np.testing.assert_allclose(X_WO.rotation().matrix(), frame.R, atol=1e-15)
    np.testing.assert_allclose(X_WO.translation(), frame.x, atol=1e-15)


def finite_difference_rotation_rate(tips, h=1e-7):
    """Columns vee(dR/dp_j R^T) and dR/dp_j by central differences."""
    n = tips.shape[0]
    R = object_frame(tips).R
    W = np.zeros((3, 3 * n))
    dR = np.zeros((3, 3, n, 3))
    for i in range(n):
        for c in range(3):
            step = np.zeros((n, 3))
            step[i, c] = h
            rate = (object_frame(tips + step).R - object_frame(tips - step).R) / (2 * h)
            dR[:, :, i, c] = rate
            Omega = rate @ R.T
            W[:, 3 * i + c] = [Omega[2, 1], Omega[0, 2], Omega[1, 0]]
    return W, dR


@pytest.mark.parametrize("n", [3, 4, 5])
def test_frame_derivatives_match_finite_differences(n):
    rng = np.random.default_rng(10 + n)
    for _ in range(5):
        tips = random_tips(rng, n)
        dut = object_frame(tips)
        W_fd, dR_fd = finite_difference_rotation_rate(tips)
        assert dut.W_omega.shape == (3, 3 * n)
        assert dut.dR_dtips.shape == (3, 3, n, 3)
        assert relative_error(dut.W_omega, W_fd) < 1e-6
        assert relative_error(dut.dR_dtips, dR_fd) < 1e-6


# ------------------------------------------------------ potentials, gradient


def random_problem(rng, n, max_angle=math.pi / 2):
    tips = random_tips(rng, n)
    frame = object_frame(tips)
    R_des = random_rotation(rng, max_angle) @ frame.R
    x_des = frame.x + rng.uniform(-0.02, 0.02, 3)
    distances = np.linalg.norm(tips - frame.x, axis=1)
    rest_lengths = distances * rng.uniform(0.5, 1.5, n)
    K_t = random_spd(rng, 100.0, 500.0)
    K_r = random_spd(rng, 0.5, 2.0)
    K_hc = rng.uniform(100.0, 500.0, n)
    return tips, (R_des, x_des), rest_lengths, K_t, K_r, K_hc


def potential(tips, *args):
    return sipc_potential_and_gradient(tips, *args)[0]


@pytest.mark.parametrize("n", [3, 4, 5])
def test_gradient_matches_finite_differences(n):
    rng = np.random.default_rng(20 + n)
    h = 1e-7
    for _ in range(5):
        tips, *args = random_problem(rng, n)
        V_d, dV_dtips, terms = sipc_potential_and_gradient(tips, *args)
        expected = np.zeros((n, 3))
        for i in range(n):
            for c in range(3):
                step = np.zeros((n, 3))
                step[i, c] = h
                expected[i, c] = (
                    potential(tips + step, *args) - potential(tips - step, *args)
                ) / (2 * h)
        assert dV_dtips.shape == (n, 3)
        assert relative_error(dV_dtips, expected) < 1e-6
        # V_d is the sum of the two potentials of the section.
        (R_des, x_des), rest_lengths, K_t, K_r, K_hc = args
        frame = terms.frame
        V_s = spatial_spring_potential(frame.R, frame.x, R_des, x_des, K_t, K_r)
        V_hc = connection_potential(tips, frame.x, rest_lengths, K_hc)
        assert V_d == pytest.approx(V_s + V_hc, rel=1e-12)
        assert terms.spatial_potential == pytest.approx(V_s, rel=1e-12)
        assert terms.connection_potential == pytest.approx(V_hc, rel=1e-12)


def test_potential_and_gradient_vanish_at_the_desired_state():
    rng = np.random.default_rng(4)
    for n in (3, 4, 5):
        tips = random_tips(rng, n)
        frame = object_frame(tips)
        rest_lengths = np.linalg.norm(tips - frame.x, axis=1)
        V_d, dV_dtips, terms = sipc_potential_and_gradient(
            tips,
            RigidTransform(RotationMatrix(frame.R), frame.x),
            rest_lengths,
            random_spd(rng, 100.0, 500.0),
            random_spd(rng, 0.5, 2.0),
            np.full(n, 300.0),
        )
        assert V_d == pytest.approx(0.0, abs=1e-13)
        np.testing.assert_allclose(dV_dtips, 0.0, atol=1e-10)
        np.testing.assert_allclose(terms.object_wrench, 0.0, atol=1e-10)
        np.testing.assert_allclose(terms.connection_forces, 0.0, atol=1e-10)


def test_connection_forces():
    tips = np.array(
        [[0.03, 0.0, 0.0], [0.0, 0.04, 0.0], [-0.03, 0.0, 0.0], [0.0, -0.04, 0.0]]
    )
    K_hc = np.array([100.0, 200.0, 300.0, 400.0])
    rest_lengths = np.array([0.02, 0.05, 0.03, 0.01])
    _, dV_dtips, terms = sipc_potential_and_gradient(
        tips, (np.eye(3), np.zeros(3)), rest_lengths, np.eye(3), np.eye(3), K_hc
    )
    distances = np.array([0.03, 0.04, 0.03, 0.04])
    np.testing.assert_allclose(
        terms.connection_forces, K_hc * (distances - rest_lengths), rtol=1e-12
    )
    # A stretched spring pulls its tip towards x_O: dV/dx_1 along +x.
    assert terms.connection_forces[0] > 0.0
    assert dV_dtips[0, 0] > 0.0


def test_spatial_potential_is_the_quaternion_formula():
    rng = np.random.default_rng(5)
    K_t = random_spd(rng, 100.0, 500.0)
    K_r = random_spd(rng, 0.5, 2.0)
    angles = [0.0, 0.3, 1.0, math.pi / 2, 3.0, math.pi - 1e-9, math.pi]
    for angle in angles:
        R_des = random_rotation(rng)
        R = rotation(angle, rng.normal(size=3)) @ R_des
        x_des = rng.normal(size=3)
        x = x_des + rng.uniform(-0.02, 0.02, 3)
        eta, eps = orientation_error_quaternion(R, R_des)
        assert eta >= 0.0
        dp_D = R_des.T @ (x - x_des)
        expected = 0.5 * dp_D @ K_t @ dp_D + 2.0 * eps @ K_r @ eps
        assert spatial_spring_potential(R, x, R_des, x_des, K_t, K_r) == (
            pytest.approx(expected, rel=1e-12, abs=1e-15)
        )


def test_rotational_stiffness_is_per_radian():
    rng = np.random.default_rng(6)
    K_r = random_spd(rng, 0.5, 2.0)
    R_des = random_rotation(rng)
    phi = 1e-3 * unit(rng.normal(size=3))  # in the desired frame
    R = R_des @ rotation(np.linalg.norm(phi), phi)
    V = spatial_spring_potential(R, np.zeros(3), R_des, np.zeros(3), np.eye(3), K_r)
    assert V == pytest.approx(0.5 * phi @ K_r @ phi, rel=1e-6)


def rotate_tips_about(tips, centre, phi):
    Q = rotation(np.linalg.norm(phi), phi) if np.linalg.norm(phi) > 0 else np.eye(3)
    return (tips - centre) @ Q.T + centre


def spatial_potential_of_tips(tips, X_des, K_t, K_r):
    frame = object_frame(tips)
    return spatial_spring_potential(frame.R, frame.x, *X_des, K_t, K_r)


@pytest.mark.parametrize("n", [3, 4, 5])
def test_wrench_is_minus_the_spatial_potential_gradient(n):
    rng = np.random.default_rng(30 + n)
    h = 1e-6
    for _ in range(5):
        tips, X_des, rest_lengths, K_t, K_r, K_hc = random_problem(rng, n)
        _, _, terms = sipc_potential_and_gradient(
            tips, X_des, rest_lengths, K_t, K_r, K_hc
        )
        torque, force = terms.object_wrench[:3], terms.object_wrench[3:]
        x_O = terms.frame.x

        expected_force = np.zeros(3)
        expected_torque = np.zeros(3)
        for c in range(3):
            step = np.zeros(3)
            step[c] = h
            expected_force[c] = -(
                spatial_potential_of_tips(tips + step, X_des, K_t, K_r)
                - spatial_potential_of_tips(tips - step, X_des, K_t, K_r)
            ) / (2 * h)
            expected_torque[c] = -(
                spatial_potential_of_tips(
                    rotate_tips_about(tips, x_O, step), X_des, K_t, K_r
                )
                - spatial_potential_of_tips(
                    rotate_tips_about(tips, x_O, -step), X_des, K_t, K_r
                )
            ) / (2 * h)
        assert relative_error(force, expected_force) < 1e-6
        assert relative_error(torque, expected_torque) < 1e-6
        # The closed forms of the section: force = -R_des K_t dp_D, torque =
        # R_O times the body torque -2 (eta I - S(eps)) K_r eps.
        R_des, x_des = X_des
        np.testing.assert_allclose(
            force, -R_des @ K_t @ R_des.T @ (x_O - x_des), rtol=1e-12
        )
        eta, eps = orientation_error_quaternion(terms.frame.R, R_des)
        body_torque = -2.0 * (eta * np.eye(3) - skew(eps)) @ K_r @ eps
        np.testing.assert_allclose(
            torque, terms.frame.R @ body_torque, rtol=1e-10, atol=1e-14
        )


# -------------------------------------------------------------- damping


def random_mass_matrix(rng, n):
    A = rng.normal(size=(n, n)) * 0.01
    return A @ A.T + 1e-4 * np.eye(n)


def task_coordinates(tips):
    """[x_O; ||x_i - x_O||]: the non-rotational task coordinates."""
    x_O = object_frame(tips).x
    return np.concatenate((x_O, np.linalg.norm(tips - x_O, axis=1)))


def test_task_jacobian_matches_finite_differences():
    rng = np.random.default_rng(7)
    h = 1e-7
    for n in (3, 4, 5):
        tips = random_tips(rng, n)
        frame = object_frame(tips)
        B = task_jacobian_from_tips(frame, tips)
        assert B.shape == (6 + n, 3 * n)
        p_dot = rng.normal(size=(n, 3))

        rates = (
            task_coordinates(tips + h * p_dot) - task_coordinates(tips - h * p_dot)
        ) / (2 * h)
        x_bar_dot = B @ p_dot.ravel()
        np.testing.assert_allclose(x_bar_dot[:3], rates[:3], rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(x_bar_dot[6:], rates[3:], rtol=1e-6, atol=1e-9)
        np.testing.assert_array_equal(B[3:6], frame.W_omega)


def test_one_dof_damping_closed_form():
    m, k, xi = 0.3, 250.0, 0.7
    D = joint_damping_matrix([[1.0]], [[m]], [[k]], xi=xi)
    assert D[0, 0] == pytest.approx(2.0 * xi * math.sqrt(k * m), rel=1e-8)
    D_x = double_diagonalization_damping([[k]], [[m]], xi)
    assert D_x[0, 0] == pytest.approx(2.0 * xi * math.sqrt(k * m), rel=1e-14)


def test_double_diagonalization_multi_dof():
    rng = np.random.default_rng(8)
    for xi in (0.3, 0.7, 1.0):
        A = rng.normal(size=(7, 7))
        Lambda_x = A @ A.T + 0.1 * np.eye(7)
        K_x = scipy.linalg.block_diag(
            random_spd(rng, 100.0, 500.0), random_spd(rng, 0.5, 2.0), [[300.0]]
        )
        D_x = double_diagonalization_damping(K_x, Lambda_x, xi)
        np.testing.assert_allclose(D_x, D_x.T, atol=1e-12)
        np.testing.assert_allclose(
            D_x @ np.linalg.solve(Lambda_x, D_x),
            4.0 * xi**2 * K_x,
            rtol=1e-9,
            atol=1e-8,
        )
        # Independent closed form: D_x = 2 xi (Lambda_x # K_x), the geometric mean.
        L_half = scipy.linalg.sqrtm(Lambda_x).real
        L_half_inv = np.linalg.inv(L_half)
        mean = L_half @ scipy.linalg.sqrtm(L_half_inv @ K_x @ L_half_inv).real @ L_half
        np.testing.assert_allclose(D_x, 2.0 * xi * mean, rtol=1e-8, atol=1e-8)
        # Every mode of Lambda x'' + D x' + K x = 0 has damping ratio xi.
        if xi < 1.0:
            n = K_x.shape[0]
            state = np.block(
                [
                    [np.zeros((n, n)), np.eye(n)],
                    [-np.linalg.solve(Lambda_x, K_x), -np.linalg.solve(Lambda_x, D_x)],
                ]
            )
            poles = np.linalg.eigvals(state)
            np.testing.assert_allclose(-poles.real / np.abs(poles), xi, rtol=1e-7)


def test_per_mode_damping_ratios_follow_ascending_eigenvalues():
    K_x = np.diag([400.0, 100.0, 900.0])
    D_x = double_diagonalization_damping(K_x, np.eye(3), xi=[0.1, 0.5, 0.9])
    # Ascending lambda: 100 (xi 0.1), 400 (0.5), 900 (0.9).
    np.testing.assert_allclose(
        D_x, np.diag([2 * 0.5 * 20.0, 2 * 0.1 * 10.0, 2 * 0.9 * 30.0]), atol=1e-12
    )


def test_joint_damping_is_symmetric_positive_definite():
    rng = np.random.default_rng(9)
    n = 4
    for _ in range(5):
        tips = random_tips(rng, n)
        frame = object_frame(tips)
        J_tips = rng.normal(size=(3 * n, 12)) * 0.05
        J_tot = task_jacobian_from_tips(frame, tips) @ J_tips
        assert np.linalg.matrix_rank(J_tot) == 6 + n
        M = random_mass_matrix(rng, 12)
        K_x = stiffness_block(np.diag([300.0] * 3), np.eye(3), np.full(n, 300.0))
        D = joint_damping_matrix(J_tot, M, K_x, xi=0.7, joint_damping=0.01)
        np.testing.assert_allclose(D, D.T, atol=1e-12)
        assert np.linalg.eigvalsh(D).min() >= 0.01 * (1 - 1e-9)
        # Without the joint term D is PSD with the task rank.
        D_task = joint_damping_matrix(J_tot, M, K_x, xi=0.7)
        eigenvalues = np.linalg.eigvalsh(D_task)
        assert eigenvalues.min() > -1e-12 * eigenvalues.max()
        assert np.sum(eigenvalues > 1e-9 * eigenvalues.max()) == 6 + n


def test_task_inertia_closed_form_and_rank_loss():
    rng = np.random.default_rng(10)
    J = rng.normal(size=(5, 7))
    M = random_mass_matrix(rng, 7)
    expected = np.linalg.inv(J @ np.linalg.solve(M, J.T))
    np.testing.assert_allclose(task_inertia(J, M), expected, rtol=1e-6)
    np.testing.assert_allclose(
        task_inertia(J, M_inv=np.linalg.inv(M)), expected, rtol=1e-6
    )
    # A task row the joints cannot move: Lambda_x stays finite and SPD.
    J_lost = J.copy()
    J_lost[3] = 0.0
    Lambda_x = task_inertia(J_lost, M)
    assert np.all(np.isfinite(Lambda_x))
    np.testing.assert_allclose(Lambda_x, Lambda_x.T, atol=1e-9 * np.abs(Lambda_x).max())
    assert np.linalg.eigvalsh(Lambda_x).min() > 0.0
    D = joint_damping_matrix(J_lost, M, np.diag(rng.uniform(1.0, 300.0, 5)))
    assert np.all(np.isfinite(D))
    assert np.linalg.eigvalsh(D).min() > -1e-9 * np.abs(D).max()


def test_stiffness_block_is_the_hessian_of_the_spatial_spring():
    rng = np.random.default_rng(11)
    K_t = random_spd(rng, 100.0, 500.0)
    K_r = random_spd(rng, 0.5, 2.0)
    K_hc = np.array([100.0, 200.0, 300.0])
    R_des = random_rotation(rng)
    x_des = rng.normal(size=3)
    K_x = stiffness_block(K_t, K_r, K_hc, R_des=R_des)
    assert K_x.shape == (9, 9)
    np.testing.assert_array_equal(K_x[6:, 6:], np.diag(K_hc))
    np.testing.assert_array_equal(K_x[:6, 6:], 0.0)
    np.testing.assert_allclose(
        stiffness_block(K_t, K_r, K_hc)[:6, :6], scipy.linalg.block_diag(K_t, K_r)
    )

    # Second differences in world coordinates [dx; dphi] about the target.
    def V(delta):
        angle = np.linalg.norm(delta[3:])
        R = rotation(angle, delta[3:]) @ R_des if angle > 0.0 else R_des
        return spatial_spring_potential(R, x_des + delta[:3], R_des, x_des, K_t, K_r)

    h = 1e-4
    hessian = np.zeros((6, 6))
    for a in range(6):
        for b in range(6):
            ea, eb = np.eye(6)[a] * h, np.eye(6)[b] * h
            hessian[a, b] = (V(ea + eb) - V(ea - eb) - V(-ea + eb) + V(-ea - eb)) / (
                4 * h * h
            )
    # The rotational block is symmetric only to first order (rotations do not
    # commute), hence the symmetric part.
    np.testing.assert_allclose(
        0.5 * (hessian + hessian.T), K_x[:6, :6], rtol=1e-4, atol=1e-4
    )


# ------------------------------------------------------------ singularities


def singular_cases():
    a = 0.04
    return {
        "x1 = x3": [[0, 0, 0], [0, a, 0], [0, 0, 0], [0, -a, 0]],
        "x2 = x4": [[a, 0, 0], [0, 0, 0.01], [-a, 0, 0], [0, 0, 0.01]],
        "parallel diagonals": [[a, 0, 0], [a, a, 0], [-a, 0, 0], [-a, a, 0]],
        "u13 + u24 = 0": [[a, 0, 0], [-a, a, 0], [-a, 0, 0], [a, a, 0]],
        "all tips together": [[a, a, a]] * 4,
        "collinear three tips": [[0, 0, 0], [a, 0, 0], [2 * a, 0, 0]],
        "collinear five tips": [[k * a, 0, 0] for k in range(5)],
    }


@pytest.mark.parametrize("name", list(singular_cases()))
def test_singular_frames_are_flagged_and_finite(name):
    tips = np.array(singular_cases()[name], dtype=float)
    n = tips.shape[0]
    dut = object_frame(tips)
    assert dut.singular
    assert_rotation(dut.R)
    assert np.all(np.isfinite(dut.W_omega))
    assert np.all(np.isfinite(dut.dR_dtips))
    assert virtual_object_frame(tips)[1] is True
    V_d, dV_dtips, terms = sipc_potential_and_gradient(
        tips,
        (rotation(0.5, [1, 2, 3]), np.array([0.01, 0.0, 0.0])),
        np.full(n, 0.03),
        np.eye(3) * 300.0,
        np.eye(3),
        np.full(n, 300.0),
    )
    assert math.isfinite(V_d)
    assert np.all(np.isfinite(dV_dtips))
    assert np.all(np.isfinite(terms.object_wrench))
    assert np.all(np.isfinite(task_jacobian_from_tips(dut, tips)))


def test_near_singular_frame_is_regular_and_finite():
    # Diagonals 1e-3 rad from parallel: still a frame, with large derivatives.
    a = 0.04
    tips = np.array(
        [[a, 0, 0], [a, a, 0], [-a, 0, 0], [-a, a + 2 * a * 1e-3, 0]], dtype=float
    )
    dut = object_frame(tips)
    assert not dut.singular
    assert_rotation(dut.R)
    np.testing.assert_allclose(dut.R, eq7_frame(tips), atol=1e-12)
    assert np.all(np.isfinite(dut.W_omega))


# ------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "tips", [np.zeros((2, 3)), np.zeros((4, 2)), np.zeros(12)], ids=str
)
def test_tips_shape_is_checked(tips):
    with pytest.raises(ValueError, match=r"tips must have shape \(n, 3\) with n >= 3"):
        object_frame(tips)


def test_non_finite_tips_are_rejected():
    tips = random_tips(np.random.default_rng(12), 4)
    tips[2, 1] = np.nan
    with pytest.raises(ValueError, match="tips must be finite"):
        object_frame(tips)


def test_potential_arguments_are_checked():
    tips = random_tips(np.random.default_rng(13), 4)
    X_des = (np.eye(3), np.zeros(3))
    good = dict(rest_lengths=np.full(4, 0.03), K_t=np.eye(3), K_r=np.eye(3))
    with pytest.raises(ValueError, match=r"rest_lengths must have shape \(4,\)"):
        sipc_potential_and_gradient(
            tips, X_des, np.full(3, 0.03), np.eye(3), np.eye(3), np.ones(4)
        )
    with pytest.raises(ValueError, match=r"K_hc must have shape \(4,\)"):
        sipc_potential_and_gradient(tips, X_des, **good, K_hc=np.ones(5))
    with pytest.raises(ValueError, match=r"K_t must have shape \(3, 3\)"):
        sipc_potential_and_gradient(
            tips, X_des, np.full(4, 0.03), np.ones(3), np.eye(3), np.ones(4)
        )
    with pytest.raises(ValueError, match="X_des must be"):
        sipc_potential_and_gradient(tips, np.eye(4), **good, K_hc=np.ones(4))
    with pytest.raises(ValueError, match="xi must be > 0"):
        double_diagonalization_damping(np.eye(2), np.eye(2), xi=0.0)
    with pytest.raises(ValueError, match="exactly one of M and M_inv"):
        task_inertia(np.eye(2))


# ------------------------------------------------------------ parameters


def test_params_load_from_yaml_and_broadcast():
    dut = yaml_load_typed(
        schema=SipcParams,
        data="K_t: [100, 200, 300]\nK_hc: [250]\nxi: 0.9\n",
        defaults=SipcParams(),
    )
    dut.validate(4)
    np.testing.assert_array_equal(dut.K_t_matrix(), np.diag([100.0, 200.0, 300.0]))
    # K_r keeps its default (not given in the YAML).
    np.testing.assert_array_equal(dut.K_r_matrix(), np.diag(SipcParams().K_r))
    np.testing.assert_array_equal(dut.K_hc_vector(4), np.full(4, 250.0))
    np.testing.assert_array_equal(dut.K_hc_vector(3), np.full(3, 250.0))
    assert dut.xi == 0.9
    defaults = yaml_load_typed(schema=SipcParams, data="{}", defaults=SipcParams())
    assert defaults == SipcParams()
    for n_fingers in (3, 4, 5):
        defaults.validate(n_fingers)
        np.testing.assert_array_equal(
            defaults.K_hc_vector(n_fingers), np.full(n_fingers, 300.0)
        )


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("K_t", [300.0, -1.0, 300.0], "K_t entries must be finite and > 0"),
        ("K_t", [300.0, 300.0], "K_t must have 3 entries"),
        ("K_r", [1.0, 0.0, 1.0], "K_r entries must be finite and > 0"),
        ("K_r", [1.0, math.nan, 1.0], "K_r entries must be finite and > 0"),
        ("K_hc", [300.0] * 3, "K_hc must have 1 or 4 entries"),
        ("K_hc", [], "K_hc must have 1 or 4 entries"),
        ("K_hc", [300.0, 0.0, 300.0, 300.0], "K_hc entries must be finite and > 0"),
        ("xi", 0.0, "xi must be finite and > 0"),
        ("xi", math.nan, "xi must be finite and > 0"),
        ("joint_damping", -0.1, "joint_damping must be finite and >= 0"),
        ("damping_period", -1e-3, "damping_period must be finite and >= 0"),
    ],
)
def test_params_validation_names_the_field(field, value, message):
    dut = dataclasses.replace(SipcParams(), **{field: value})
    with pytest.raises(ValueError, match=message):
        dut.validate(4)
