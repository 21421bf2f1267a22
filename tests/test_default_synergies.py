"""The shipped default synergies of the paradigmatic hand and their grasps."""

import argparse
import dataclasses

import numpy as np
import pytest
import shipped_data

from drake_synergy.apps import synergies_app
from drake_synergy.hands import models
from drake_synergy.synergies import default_synergies, grasp_postures, grasp_tasks
from drake_synergy.synergies.basis import (
    PARADIGMATIC_JOINT_NAMES,
    default_paradigmatic,
    pca,
)

FILES = (
    default_synergies.POSTURES_FILE,
    default_synergies.SYNERGIES_FILE,
    default_synergies.MEAN_FILE,
)
MM = 1e-3
TIP_RADIUS = 0.008  # the model's fingertip spheres and capsules (URDF)
PALM_CENTRE = np.array([-0.005, 0.035, 0.0])  # the palm box's centre (URDF)


def shipped_postures():
    rows = shipped_data.csv_rows(default_synergies.POSTURES_FILE)
    names = [row[0] for row in rows]
    grasp_types = [row[1] for row in rows]
    return names, grasp_types, np.array([[float(v) for v in row[2:]] for row in rows])


@pytest.fixture(scope="module")
def hand():
    return grasp_postures.make_hand_plant()


@pytest.fixture(scope="module")
def solved(hand):
    plant, context, spec, instance = hand
    return [
        grasp_postures.solve_posture(task, plant, context, spec, instance)
        for task in grasp_tasks.GRASP_TASKS
    ]


def _origins_in_palm(hand, q, frames):
    """Forward kinematics: origins of the frames in the palm frame."""
    plant, context, _, instance = hand
    plant.SetPositions(context, instance, q)
    palm = plant.GetFrameByName("palm", instance)
    return np.array(
        [
            plant.CalcPointsPositions(context, frame, np.zeros(3), palm).ravel()
            for frame in frames
        ]
    )


def palm_positions(hand, q, frames):
    """The origins of the frames named ``frames``, in the palm frame."""
    plant, _, _, instance = hand
    return _origins_in_palm(
        hand, q, [plant.GetFrameByName(name, instance) for name in frames]
    )


def joint_origins(hand, q, joints):
    """The origins of the joints' child frames, in the palm frame."""
    plant, _, _, instance = hand
    return _origins_in_palm(
        hand,
        q,
        [plant.GetJointByName(name, instance).frame_on_child() for name in joints],
    )


def distance_to_surface(task, p, center):
    """Unsigned distance (m) from points p (k, 3) to the object's surface
    (the disc: its rim)."""
    u = np.atleast_2d(p) - center
    if task.shape == "sphere":
        return np.linalg.norm(u, axis=1) - task.size
    if task.shape == "cylinder_across":
        return np.linalg.norm(u[:, 1:], axis=1) - task.size
    if task.shape == "cylinder_normal":
        return np.linalg.norm(u[:, :2], axis=1) - task.size
    return np.abs(u[:, 0]) - task.size


def joint_limits(hand):
    plant, _, spec, instance = hand
    joints = [plant.GetJointByName(n, instance) for n in spec.joint_names]
    return (
        np.array([j.position_lower_limits()[0] for j in joints]),
        np.array([j.position_upper_limits()[0] for j in joints]),
    )


def test_catalogue_covers_every_grasp_type():
    tasks = grasp_tasks.GRASP_TASKS
    assert len(tasks) >= 30
    assert {t.grasp_type for t in tasks} == set(grasp_tasks.GRASP_TYPES)
    assert set(grasp_tasks.GRASP_TYPES) == {
        "bipodal",
        "tripodal",
        "sphere_five_finger",
        "cylinder_five_finger",
        "lateral",
    }
    assert len({t.name for t in tasks}) == len(tasks)
    shapes = {t.shape for t in tasks if t.grasp_type == "cylinder_five_finger"}
    assert shapes == {"cylinder_across", "cylinder_normal"}
    for t in tasks:
        expected = {
            "bipodal": ("thumb", "index"),
            "tripodal": ("thumb", "index", "middle"),
            "lateral": ("thumb", "index"),
        }.get(t.grasp_type, ("thumb", "index", "middle", "ring", "little"))
        assert t.fingers == expected
    # Several sizes per grasp type.
    for grasp_type in grasp_tasks.GRASP_TYPES:
        assert len({t.size for t in tasks if t.grasp_type == grasp_type}) >= 5


@pytest.mark.parametrize(
    "field, value",
    [
        ("grasp_type", "power"),
        ("shape", "cube"),
        ("size", 0.0),
        ("fingers", ("index", "thumb")),
        ("fingers", ("thumb", "pinky")),
    ],
)
def test_bad_task_raises(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(grasp_tasks.GRASP_TASKS[0], **{field: value})


def test_regenerating_gives_the_shipped_files(tmp_path, capsys):
    # --output-dir is created when missing, parents too.
    folder = tmp_path / "new" / "data"
    args = argparse.Namespace(which="paradigmatic", output_dir=str(folder))
    assert synergies_app.run(args) == 0
    out = capsys.readouterr().out
    shipped_data.assert_regenerated(folder, FILES)
    variance = default_paradigmatic(3).explained_variance
    assert f"1-2 {100 * variance[:2].sum():.1f} %" in out
    assert f"1-3 {100 * variance.sum():.1f} %" in out
    assert "max contact residual" in out


def test_app_rejects_an_output_dir_it_cannot_make(tmp_path):
    a_file = tmp_path / "notes.txt"
    a_file.write_text("")
    for folder, words in ((a_file, "is a file"), (a_file / "sub", "cannot create")):
        args = argparse.Namespace(which="paradigmatic", output_dir=str(folder))
        with pytest.raises(ValueError, match=f"--output-dir: .*{words}"):
            synergies_app.run(args)


def test_app_takes_back_the_folder_it_made_when_interrupted(tmp_path, monkeypatch):
    def interrupted(folder):
        assert folder.is_dir()  # made before the work
        raise KeyboardInterrupt

    monkeypatch.setattr(synergies_app, "_run_paradigmatic", interrupted)
    folder = tmp_path / "new"
    args = argparse.Namespace(which="paradigmatic", output_dir=str(folder))
    with pytest.raises(KeyboardInterrupt):
        synergies_app.run(args)
    assert not folder.exists()


def test_solver_reproduces_the_shipped_postures(solved):
    names, grasp_types, postures = shipped_postures()
    assert names == [s.task.name for s in solved]
    assert grasp_types == [s.task.grasp_type for s in solved]
    # The file holds 13 significant digits.
    np.testing.assert_allclose(postures, [s.q for s in solved], rtol=1e-11, atol=1e-13)


def test_postures_within_limits_and_coupled(hand):
    _, _, postures = shipped_postures()
    lower, upper = joint_limits(hand)
    assert postures.shape == (len(grasp_tasks.GRASP_TASKS), 20)
    assert np.all(postures >= lower - 1e-12) and np.all(postures <= upper + 1e-12)
    for finger in ("index", "middle", "ring", "little"):
        pip = postures[:, PARADIGMATIC_JOINT_NAMES.index(f"{finger}_pip")]
        dip = postures[:, PARADIGMATIC_JOINT_NAMES.index(f"{finger}_dip")]
        np.testing.assert_allclose(dip, 2.0 / 3.0 * pip, rtol=0, atol=1e-6)
    # Not a degenerate set: the grasps differ (some posture differs by > 0.5 rad
    # from the mean).
    assert np.abs(postures - postures.mean(axis=0)).max() > 0.5


def test_fingertips_touch_the_object(hand, solved):
    _, _, postures = shipped_postures()
    spec = hand[2]
    for posture, q in zip(solved, postures, strict=True):
        task, center = posture.task, posture.p_PO
        tips = palm_positions(hand, q, [f"{f}_tip" for f in task.fingers])
        if task.grasp_type == "lateral":
            # The index touches with the radial side of its middle phalanx:
            # the middle of the segment from its PIP to its DIP joint.
            pip, dip = joint_origins(hand, q, ["index_pip", "index_dip"])
            tips[1] = 0.5 * (pip + dip)
            # Thumb and index on opposite sides of the plate, facing.
            assert tips[0, 0] < center[0] < tips[1, 0], task.name
            assert np.linalg.norm(tips[0, 1:] - tips[1, 1:]) < 1 * MM, task.name
        gap = distance_to_surface(task, tips, center) - TIP_RADIUS
        assert np.all(np.abs(gap) < 1 * MM), (task.name, gap)
        assert np.all(np.abs(gap) < 1e-5), (task.name, gap)  # the solver's level
        assert posture.residual < 1e-5
        if task.shape == "cylinder_normal":
            # On the rim of the 24 mm disc, not above or below it.
            heights = tips[:, 2] - center[2]
            assert np.all(np.abs(heights) < 1 * MM), task.name
        if task.shape in ("sphere", "cylinder_across"):
            # Clear of the palm's face (z = -10 mm).
            assert center[2] + task.size < -10 * MM, task.name
        # No finger joint sinks into the object (8 mm capsules, 1 mm slack).
        if task.shape != "plate":
            origins = joint_origins(hand, q, spec.joint_names)
            clearance = distance_to_surface(task, origins, center) - TIP_RADIUS
            if task.shape == "cylinder_normal":
                above = origins[:, 2] - center[2] > grasp_tasks.DISC_THICKNESS / 2
                clearance = np.where(above, np.inf, clearance)
            assert clearance.min() > -1 * MM, (task.name, clearance.min())


def test_surface_distance_gradient_matches_finite_differences():
    rng = np.random.default_rng(1)
    center = np.array([0.0, 0.09, -0.05])
    for shape, side in [
        ("sphere", 1.0),
        ("cylinder_across", 1.0),
        ("cylinder_normal", 1.0),
        ("plate", -1.0),
    ]:
        task = dataclasses.replace(grasp_tasks.GRASP_TASKS[0], shape=shape)
        p = center + rng.normal(scale=0.03, size=3)
        _, gradient = grasp_tasks.surface_distance(task, p, center, side)
        h = 1e-7
        numeric = [
            (
                grasp_tasks.surface_distance(task, p + h * e, center, side)[0]
                - grasp_tasks.surface_distance(task, p - h * e, center, side)[0]
            )
            / (2 * h)
            for e in np.eye(3)
        ]
        np.testing.assert_allclose(gradient, numeric, atol=1e-7)
        # Hand computation of the value, e.g. the sphere: |p - c| - r.
        value, _ = grasp_tasks.surface_distance(task, p, center, side)
        u = p - center
        expected = {
            "sphere": np.linalg.norm(u),
            "cylinder_across": np.linalg.norm(u[1:]),
            "cylinder_normal": np.linalg.norm(u[:2]),
            "plate": side * u[0],
        }[shape] - task.size
        assert value == pytest.approx(expected, abs=1e-15)


@pytest.mark.parametrize(
    "name", ["sphere_r30mm", "cylinder_normal_r30mm", "tripod_r20mm", "lateral_h3mm"]
)
def test_solver_jacobian_matches_finite_differences(hand, name):
    plant, context, spec, instance = hand
    task = next(t for t in grasp_tasks.GRASP_TASKS if t.name == name)
    problem = grasp_postures._GraspProblem(task, plant, context, spec, instance)
    rng = np.random.default_rng(2)
    x = np.concatenate(
        [
            grasp_postures._initial_guess(task) + rng.normal(scale=0.1, size=16),
            grasp_tasks.object_placement(task)[0] + rng.normal(scale=0.005, size=3),
        ]
    )
    analytic = problem.jacobian(x)
    h = 1e-7
    numeric = np.array(
        [
            (problem.residuals(x + h * e) - problem.residuals(x - h * e)) / (2 * h)
            for e in np.eye(len(x))
        ]
    ).T
    scale = np.abs(analytic).max()
    np.testing.assert_allclose(analytic, numeric, atol=1e-5 * scale)


def test_solver_rejects_another_hand(hand):
    plant, context, _, instance = hand
    with pytest.raises(ValueError, match="spec must be the paradigmatic_hand"):
        grasp_postures.solve_posture(
            grasp_tasks.GRASP_TASKS[0],
            plant,
            context,
            models.hand_spec("dlr_hand_ii"),
            instance,
        )


def test_default_basis_is_orthonormal_and_consistent():
    dut = default_paradigmatic(2)
    assert (dut.n_q, dut.n_z) == (20, 2)
    assert dut.joint_names == PARADIGMATIC_JOINT_NAMES
    np.testing.assert_allclose(dut.S.T @ dut.S, np.eye(2), atol=1e-11)
    variance = dut.explained_variance
    assert np.all(variance > 0) and np.all(variance <= 1) and variance.sum() <= 1
    assert variance[0] > variance[1]
    assert variance[0] > 0.5  # a clearly dominant first synergy
    assert "PCA of 36 grasp postures" in dut.source
    assert "grasp_postures" in dut.source
    # The comment's variance and the basis are those of the shipped postures.
    _, _, postures = shipped_postures()
    recomputed = pca(postures, 16, flexion_weights=grasp_postures.flexion_weights())
    full = default_paradigmatic(16)
    np.testing.assert_allclose(full.explained_variance, recomputed.explained_variance)
    np.testing.assert_allclose(full.mean, postures.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(full.S[:, :6], recomputed.S[:, :6], atol=1e-9)
    np.testing.assert_allclose(full.S.T @ full.S, np.eye(16), atol=1e-11)
    # The postures span the 16-dimensional coupled space only: the DIP rows
    # of S are 2/3 of the PIP rows.
    for finger in ("index", "middle", "ring", "little"):
        pip = PARADIGMATIC_JOINT_NAMES.index(f"{finger}_pip")
        np.testing.assert_allclose(full.S[pip + 1], 2 / 3 * full.S[pip], atol=1e-11)


def test_mean_within_joint_limits(hand):
    lower, upper = joint_limits(hand)
    mean = default_paradigmatic().mean
    assert np.all(mean > lower) and np.all(mean < upper)


def test_synergy_one_closes_the_hand(hand):
    dut = default_paradigmatic(1)
    spec = hand[2]
    tips = [f"{f}_tip" for f in spec.fingers]
    weights = grasp_postures.flexion_weights()
    distances = []
    for z in (-0.3, 0.0, 0.3):
        q = dut.positions(np.array([z]))
        distances.append(
            np.linalg.norm(palm_positions(hand, q, tips) - PALM_CENTRE, axis=1).mean()
        )
    # Increasing z flexes the fingers and brings the tips towards the palm.
    assert distances[0] > distances[1] > distances[2]
    assert dut.S[:, 0] @ weights > 0


@pytest.mark.parametrize("n", [0, 17, -1, 2.0, True])
def test_bad_n_raises(n):
    with pytest.raises(ValueError, match="n must"):
        default_paradigmatic(n)


def test_all_shipped_synergies_load():
    assert default_paradigmatic(16).n_z == 16
    assert default_paradigmatic(default_synergies.SHIPPED_SYNERGIES).n_z == 16
