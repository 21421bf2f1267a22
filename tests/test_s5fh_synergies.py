"""The S5FH motor synergies and its pre-shape grasp library."""

import argparse
import contextlib
import io

import numpy as np
import pytest
import shipped_data
from pydrake.multibody.plant import MultibodyPlant

from drake_synergy.apps import synergies_app
from drake_synergy.hands import models
from drake_synergy.s5fh import grasp_library, grasp_mapping
from drake_synergy.synergies import default_synergies, grasp_postures, grasp_tasks

FILES = (
    grasp_library.MOTOR_GRASPS_FILE,
    grasp_library.SYNERGIES_FILE,
    grasp_library.LIBRARY_FILE,
)
MM = 1e-3
# Motor range from the model README: upper joint limit of each motor's leader
# over its S_m entry (every lower limit is 0).
MOTOR_UPPER = np.array(
    [0.99 / 0.5, 0.97 / 0.29, 0.80, 1.33 / 0.49, 0.80, 1.33 / 0.49]
    + [0.98 / 0.26, 0.98 / 0.26, 0.29 / 0.25]
)
# Motors m2..m8 flex a finger; m1 (opposition) and m9 (spread) do not.
FLEXION_MOTORS = [1, 2, 3, 4, 5, 6, 7]
# The similarity transform by hand from the two model READMEs (q = 0):
# human knuckles (-24, 73, 0), (-8, 73, 0), (8, 73, 0), (24, 73, 0) mm,
# long fingers 37+30+15, 40+35+17, 37+30+15, 27+25+10 mm; S5FH MCP origins
# index (25, 110, 6), middle (0, 110, -6), ring (-18.4, 103, -6), little
# (-39.9, 93.5, 0) mm, fingers 48.04+26+15, 50.04+32+15, 50.04+32+15,
# 44.54+22+15 mm.
C_H = np.array([0.0, 73.0, 0.0]) * MM
C_R = np.array([-8.325, 104.125, -1.5]) * MM
SCALE = (89.04 + 97.04 + 97.04 + 81.54) / (82.0 + 92.0 + 82.0 + 62.0)
R = np.diag([-1.0, 1.0, -1.0])
# Median fingertip error (m) of the employed fingers of the precision grasps:
# the index (spread, MCP and PIP/DIP motors) reaches its mapped tip, the
# thumb (two motors: its tip moves on a surface) and the middle finger (two
# motors, no spread) miss theirs by a few mm to 15 mm.
PRECISION_TOLERANCE = 6.0 * MM


@pytest.fixture(scope="module")
def regenerated(tmp_path_factory):
    folder = tmp_path_factory.mktemp("s5fh")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = synergies_app.run(
            argparse.Namespace(which="s5fh", output_dir=str(folder))
        )
    assert code == 0
    return folder, out.getvalue()


@pytest.fixture(scope="module")
def s5fh():
    plant = MultibodyPlant(0.0)
    models.add_hand(plant, "schunk_s5fh")
    plant.Finalize()
    return plant, plant.CreateDefaultContext(), models.hand_spec("schunk_s5fh")


def forward_kinematics(s5fh, m):
    """The five fingertips (5, 3) at q = S_m m, palm (= world) frame."""
    plant, context, spec = s5fh
    for name, angle in zip(spec.joint_names, spec.S_m @ m, strict=True):
        plant.GetJointByName(name).set_angle(context, angle)
    return np.array(
        [
            plant.CalcPointsPositions(
                context, plant.GetFrameByName(tip), np.zeros(3), plant.world_frame()
            ).ravel()
            for tip in spec.tip_frames
        ]
    )


def employed_rows(entry):
    return [models.hand_spec("schunk_s5fh").finger_index(f) for f in entry.fingers]


def test_regenerating_gives_the_shipped_files(regenerated):
    folder, out = regenerated
    shipped_data.assert_regenerated(folder, FILES)
    _, _, variance = grasp_library.load_s5fh_synergies()
    assert f"1-3 {100 * variance.sum():.1f} %" in out
    for grasp_type in grasp_tasks.GRASP_TYPES:
        assert f"  {grasp_type} " in out
    assert "scale 1.1467" in out


def test_app_rejects_a_folder_it_cannot_make(tmp_path):
    # A missing --output-dir is made (test_default_synergies); one under a
    # file cannot be.
    blocker = tmp_path / "file"
    blocker.write_text("")
    args = argparse.Namespace(which="s5fh", output_dir=str(blocker / "no"))
    with pytest.raises(ValueError, match="--output-dir: cannot create folder"):
        synergies_app.run(args)
    with pytest.raises(ValueError, match="output_dir"):
        grasp_library.write_s5fh_synergies(tmp_path / "no")


def test_similarity_transform_from_the_models():
    transform = grasp_mapping.palm_similarity()
    np.testing.assert_allclose(transform.c_h, C_H, atol=1e-12)
    np.testing.assert_allclose(transform.c_r, C_R, atol=1e-12)
    assert transform.scale == pytest.approx(SCALE, rel=1e-12)
    assert transform.scale == pytest.approx(1.1467, abs=1e-4)
    np.testing.assert_array_equal(transform.rotation, R)
    # The human's flexion side (-z) and thumb side (-x) land on the S5FH's.
    np.testing.assert_array_equal(R @ [0, 0, -1], [0, 0, 1])
    np.testing.assert_array_equal(R @ [-1, 0, 0], [1, 0, 0])
    assert np.linalg.det(R) == 1.0
    # Knuckle centre onto knuckle centre; lengths scale by s.
    np.testing.assert_allclose(transform.apply(C_H), C_R, atol=1e-15)
    p = np.array([[0.01, 0.1, -0.03], [-0.02, 0.05, 0.0]])
    mapped = transform.apply(p)
    np.testing.assert_allclose(
        np.linalg.norm(mapped[0] - mapped[1]),
        SCALE * np.linalg.norm(p[0] - p[1]),
        rtol=1e-12,
    )
    with pytest.raises(ValueError, match=r"points_h must have shape \(\.\.\., 3\)"):
        transform.apply(np.zeros((4, 2)))


def test_mapped_fingertips_are_the_images_of_the_shipped_human_postures():
    rows = shipped_data.csv_rows(default_synergies.POSTURES_FILE)
    plant, context, spec, instance = grasp_postures.make_hand_plant()
    palm = plant.GetFrameByName("palm", instance)
    library = grasp_library.load_library()
    assert [row[0] for row in rows] == [e.task for e in library]
    for row, entry in zip(rows, library, strict=True):
        plant.SetPositions(context, instance, np.array(row[2:], dtype=float))
        tips_h = np.array(
            [
                plant.CalcPointsPositions(
                    context, plant.GetFrameByName(t, instance), np.zeros(3), palm
                ).ravel()
                for t in spec.tip_frames
            ]
        )
        expected = C_R + SCALE * (tips_h - C_H) @ R.T
        np.testing.assert_allclose(
            entry.mapped_fingertips.reshape(5, 3), expected, atol=1e-10
        )


def test_library_covers_the_catalogue():
    library = grasp_library.load_library()
    tasks = grasp_tasks.GRASP_TASKS
    assert len(library) == len(tasks) == 36
    assert {e.grasp_type for e in library} == set(grasp_tasks.GRASP_TYPES)
    for entry, task in zip(library, tasks, strict=True):
        assert (entry.task, entry.grasp_type, entry.shape) == (
            task.name,
            task.grasp_type,
            task.shape,
        )
        assert entry.fingers == task.fingers
        assert entry.size == pytest.approx(SCALE * task.size, rel=1e-11)
        assert entry.motor_vector.shape == (9,)
        assert entry.sigma.shape == (3,)
        assert entry.x_d.shape == (15,)
        assert entry.position_in_palm.shape == (3,)
        assert entry.fingertip_residuals.shape == (len(task.fingers),)
    # The object centres are on the S5FH's flexion side (+z) of the palm.
    assert all(e.position_in_palm[2] > 0.0 for e in library)


def test_motor_grasps_file_holds_the_library_motors():
    table = np.loadtxt(
        shipped_data.DATA / grasp_library.MOTOR_GRASPS_FILE,
        delimiter=",",
        usecols=range(2, 11),
    )
    library = grasp_library.load_library()
    np.testing.assert_array_equal(table, [e.motor_vector for e in library])


def test_motor_vectors_within_the_motor_range(s5fh):
    plant, _, spec = s5fh
    leaders = [spec.joint_names.index(n) for n in spec.motor_joint_names]
    model_upper = (
        np.array(
            [
                plant.GetJointByName(n).position_upper_limits()[0]
                for n in spec.joint_names
            ]
        )[leaders]
        / spec.S_m[leaders, range(9)]
    )
    np.testing.assert_allclose(model_upper, MOTOR_UPPER, rtol=1e-12)
    calculator = grasp_mapping.S5fhMotorKinematics()
    np.testing.assert_allclose(calculator.upper, MOTOR_UPPER, rtol=1e-12)
    np.testing.assert_array_equal(calculator.lower, np.zeros(9))
    for entry in grasp_library.load_library():
        assert np.all(entry.motor_vector >= 0.0), entry.task
        assert np.all(entry.motor_vector <= MOTOR_UPPER * (1 + 1e-12)), entry.task


def test_synergies_are_the_principal_components_of_the_motor_grasps():
    S_s, m_bar, variance = grasp_library.load_s5fh_synergies()
    assert S_s.shape == (9, 3) and m_bar.shape == (9,) and variance.shape == (3,)
    np.testing.assert_allclose(S_s.T @ S_s, np.eye(3), atol=1e-11)
    assert np.all(np.diff(variance) < 0.0)
    assert np.all((variance > 0.0) & (variance <= 1.0)) and variance.sum() <= 1.0
    # Brute force: eigenvectors of the covariance of the shipped motor grasps.
    motors = np.array([e.motor_vector for e in grasp_library.load_library()])
    np.testing.assert_allclose(m_bar, motors.mean(axis=0), atol=1e-12)
    centred = motors - motors.mean(axis=0)
    eigenvalues, eigenvectors = np.linalg.eigh(centred.T @ centred)
    order = np.argsort(eigenvalues)[::-1][:3]
    np.testing.assert_allclose(
        variance, eigenvalues[order] / eigenvalues.sum(), atol=1e-11
    )
    for k, column in enumerate(order):
        assert abs(eigenvectors[:, column] @ S_s[:, k]) == pytest.approx(1.0, abs=1e-9)
    # Synergy 1 closes the hand: it flexes the flexion motors on balance.
    assert S_s[FLEXION_MOTORS, 0].sum() > 0.0


def test_sigma_and_x_d_are_the_three_synergy_approximation(s5fh):
    S_s, m_bar, _ = grasp_library.load_s5fh_synergies()
    for entry in grasp_library.load_library():
        np.testing.assert_allclose(
            entry.sigma, S_s.T @ (entry.motor_vector - m_bar), atol=1e-10
        )
        m_3 = np.clip(S_s @ entry.sigma + m_bar, 0.0, MOTOR_UPPER)
        np.testing.assert_allclose(
            entry.x_d, forward_kinematics(s5fh, m_3).ravel(), atol=1e-10
        )


def test_precision_grasps_reproduce_the_mapped_fingertips(s5fh):
    thumb, index = [], []
    residuals = []
    for entry in grasp_library.load_library():
        rows = employed_rows(entry)
        tips = forward_kinematics(s5fh, entry.motor_vector)[rows]
        error = np.linalg.norm(
            tips - entry.mapped_fingertips.reshape(5, 3)[rows], axis=1
        )
        np.testing.assert_allclose(entry.fingertip_residuals, error, atol=1e-10)
        if entry.grasp_type in ("bipodal", "tripodal"):
            residuals.extend(error)
            thumb.append(error[0])
            index.append(error[1])
    assert np.median(residuals) < PRECISION_TOLERANCE
    assert np.median(index) < 1e-4
    assert np.max(thumb) < 20.0 * MM


def test_solver_recovers_reachable_fingertips(s5fh):
    calculator = grasp_mapping.S5fhMotorKinematics()
    m_star = np.array([0.6, 1.5, 0.3, 1.0, 0.4, 0.9, 1.2, 1.4, 0.5])
    targets = forward_kinematics(s5fh, m_star)
    five = ("thumb", "index", "middle", "ring", "little")
    m, errors = grasp_mapping.solve_motor_grasp(calculator, targets, five)
    assert np.all(errors < 1e-6)
    np.testing.assert_allclose(m, m_star, atol=1e-4)
    # A pinch leaves the motors of the middle, ring and little fingers at 0.
    m, errors = grasp_mapping.solve_motor_grasp(calculator, targets, ("thumb", "index"))
    assert np.all(errors < 1e-6)
    np.testing.assert_array_equal(m[4:8], 0.0)
    np.testing.assert_allclose(m[[0, 1, 2, 3, 8]], m_star[[0, 1, 2, 3, 8]], atol=1e-4)
    with pytest.raises(ValueError, match=r"targets must be finite with shape \(5, 3\)"):
        grasp_mapping.solve_motor_grasp(calculator, targets[:4], five)
    with pytest.raises(ValueError, match="fingers must be distinct"):
        grasp_mapping.solve_motor_grasp(calculator, targets, ())


def test_free_motors_follow_the_coupling():
    calculator = grasp_mapping.S5fhMotorKinematics()
    free = grasp_mapping.free_motors
    # m1 turns the thumb and the palm joint (ring, little); m9 spreads index,
    # ring and little.
    assert free(calculator, ("thumb",)).tolist() == [0, 1]
    assert free(calculator, ("index",)).tolist() == [2, 3, 8]
    assert free(calculator, ("middle",)).tolist() == [4, 5]
    assert free(calculator, ("ring",)).tolist() == [0, 6, 8]
    assert free(calculator, ("little",)).tolist() == [0, 7, 8]


def test_select_preshape_picks_the_type_shape_and_nearest_size():
    library = grasp_library.load_library()
    for grasp_type, shape in [
        ("bipodal", "sphere"),
        ("tripodal", "sphere"),
        ("sphere_five_finger", "sphere"),
        ("cylinder_five_finger", "cylinder_across"),
        ("cylinder_five_finger", "cylinder_normal"),
        ("lateral", "plate"),
    ]:
        sizes = [
            e.size for e in library if (e.grasp_type, e.shape) == (grasp_type, shape)
        ]
        for size in np.linspace(0.5 * min(sizes), 1.5 * max(sizes), 7):
            entry = grasp_library.select_preshape(grasp_type, shape, size)
            assert (entry.grasp_type, entry.shape) == (grasp_type, shape)
            assert abs(entry.size - size) == min(abs(s - size) for s in sizes)
    # A shape the type was never shown with: the type's nearest size.
    entry = grasp_library.select_preshape("bipodal", "plate", 0.02)
    assert entry.grasp_type == "bipodal" and entry.shape == "sphere"
    assert entry.task == "pinch_r15mm"  # 17.2 mm at the S5FH's scale
    # An explicit library.
    only = [e for e in library if e.task == "tripod_r35mm"]
    assert grasp_library.select_preshape("tripodal", "sphere", 0.01, only) is only[0]


@pytest.mark.parametrize(
    "args, message",
    [
        (("power", "sphere", 0.02), r"grasp_type must be one of \['bipodal'"),
        (("bipodal", "cube", 0.02), "shape must be one of"),
        (("bipodal", "sphere", 0.0), "size must be a finite distance > 0"),
        (("bipodal", "sphere", float("nan")), "size must be a finite distance > 0"),
    ],
)
def test_select_preshape_rejects_bad_input(args, message):
    with pytest.raises(ValueError, match=message):
        grasp_library.select_preshape(*args)


def test_synergy_coordinates_invert_the_synergy_map():
    S_s, m_bar, _ = grasp_library.load_s5fh_synergies()
    sigma = np.array([0.3, -0.2, 0.1])
    m = S_s @ sigma + m_bar
    np.testing.assert_allclose(
        grasp_library.synergy_coordinates(m, S_s, m_bar), sigma, atol=1e-12
    )
    with pytest.raises(ValueError, match=r"m must have shape \(\.\.\., 9\)"):
        grasp_library.synergy_coordinates(np.zeros(8), S_s, m_bar)
