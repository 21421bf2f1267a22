"""The runnable own-diagram scripts of examples/ and the helpers they use:
documented grasp poses, start postures, references from the tips, add_object's
check that the object starts clear of the hand."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant

from drake_synergy.experiments import grasp_poses
from drake_synergy.hands import kinematics, models
from drake_synergy.hands.dh_chains import TIP_RADII
from drake_synergy.object_mapping.sipc_references import references_from_tips

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _example(name):
    """Imports examples/<name>.py (the checkout's, found from this file)."""
    path = EXAMPLES / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"example_{name}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_sipc_own_diagram_holds_the_ball_and_writes_a_replay(tmp_path, capsys):
    html = tmp_path / "sipc.html"
    dut = _example("sipc_own_diagram")
    result = dut.main(["--duration", "0.6", "--release", "0.2", "--html", str(html)])
    # Released at 0.2 s, the ball would fall 0.8 m by 0.6 s; held, it stays
    # within a few mm of its grasp pose.
    assert result["drift_m"] < 0.006
    assert "wrote replay" in capsys.readouterr().out
    assert html.stat().st_size > 1_000_000
    assert not list(tmp_path.glob(".sipc.html.*"))


def test_sipc_own_diagram_ball_is_drawn_translucent():
    dut = _example("sipc_own_diagram")
    from drake_synergy import replay

    built = dut.build(meshcat=replay.make_meshcat())
    plant, ball = built["plant"], built["ball"]
    scene_graph = built["diagram"].GetSubsystemByName("scene_graph")
    inspector = scene_graph.model_inspector()
    (geometry,) = plant.GetVisualGeometriesForBody(ball)
    rgba = inspector.GetIllustrationProperties(geometry).GetProperty("phong", "diffuse")
    assert rgba.a() == pytest.approx(replay.OBJECT_ALPHA)


def test_synergy_chain_closes_and_holds_the_ball(capsys):
    dut = _example("synergy_chain")
    result = dut.main(["--duration", "0.7", "--release", "0.4"])
    assert result["drift_m"] < 0.005
    # The chain moved the references: the sphere closed the rest lengths.
    assert "after its release" in capsys.readouterr().out


def test_s5fh_clik_own_diagram_holds_the_ball(capsys):
    dut = _example("s5fh_clik_own_diagram")
    result = dut.main(["--duration", "1.8", "--release", "1.5"])
    assert result["drift_m"] < 0.005
    # The current threshold froze some motors on contact (§IV-C).
    assert result["frozen"].sum() >= 1
    assert "motors frozen" in capsys.readouterr().out


def test_grasp_poses_put_the_objects_where_the_hands_grasp_them():
    from drake_synergy.experiments.ficuciello import placement
    from drake_synergy.experiments.ficuciello import scenarios as s5fh
    from drake_synergy.experiments.ficuciello.grasp_setup import grasp_object
    from drake_synergy.hands.object_definitions import object_def

    # The DLR Hand II's ball: every fingertip sphere 8 mm from its surface,
    # their centroid at its centre (the Salvietti et al. start).
    pose = grasp_poses.grasp_pose("dlr_hand_ii")
    spec = models.hand_spec("dlr_hand_ii")
    tips = kinematics.fingertip_positions_at(spec, pose.q_independent)
    radius = object_def(pose.object).size[0] * pose.scale
    np.testing.assert_allclose(tips.mean(axis=0), pose.p_PO, atol=1e-3)
    gaps = np.linalg.norm(tips - pose.p_PO, axis=1) - radius - TIP_RADII[spec.name]
    np.testing.assert_allclose(gaps, 0.008, atol=1e-3)
    # The S5FH's Table II grasps: the object clear of the hand at its start
    # posture, and the start posture open (m = 0).
    assert grasp_poses.grasp_names("schunk_s5fh") == s5fh.scenario_names()
    for name in s5fh.scenario_names():
        pose = grasp_poses.grasp_pose("schunk_s5fh", name)
        scenario = s5fh.load_grasp_scenario(name)
        assert (pose.object, pose.scale) == (
            scenario.object.name,
            scenario.object.scale,
        )
        assert not any(pose.q_independent)
        distances = placement.HandObjectGeometry(
            grasp_object(scenario.object)
        ).distances(np.zeros(9), np.asarray(pose.p_PO))
        assert min(distances.values()) > 0.0, (name, distances)


def test_grasp_pose_rejects_unknown_names():
    with pytest.raises(ValueError, match="hand must be one of"):
        grasp_poses.grasp_pose("paradigmatic_hand")
    with pytest.raises(ValueError, match=r"grasp must be one of \['ball'\]"):
        grasp_poses.grasp_pose("dlr_hand_ii", "box")


def test_start_positions_set_the_mimic_followers():
    pose = grasp_poses.grasp_pose("dlr_hand_ii")
    spec = models.hand_spec("dlr_hand_ii")
    q = pose.start_positions()
    for mimic in spec.mimics:
        leader = q[spec.joint_names.index(mimic.leader)]
        follower = q[spec.joint_names.index(mimic.follower)]
        assert follower == pytest.approx(mimic.multiplier * leader + mimic.offset)
    with pytest.raises(ValueError, match="q_independent must have 12 values"):
        grasp_poses.start_positions(spec, [0.0] * 3)


def test_fingertips_at_the_grasp_pose_surround_the_ball():
    pose = grasp_poses.grasp_pose("dlr_hand_ii")
    spec = models.hand_spec("dlr_hand_ii")
    X_WP = RigidTransform([0.1, 0.0, 0.3])
    tips = kinematics.fingertip_positions_at(spec, pose.q_independent, X_WP)
    # The full q gives the same tips as the independent joints.
    np.testing.assert_allclose(
        tips,
        kinematics.fingertip_positions_at(spec, pose.start_positions(), X_WP),
        atol=1e-12,
    )
    # Their centroid is the ball centre (within 2 mm), every tip equally far.
    p_WO = pose.X_WO(X_WP).translation()
    assert np.linalg.norm(tips.mean(axis=0) - p_WO) < 0.002
    distances = np.linalg.norm(tips - p_WO, axis=1)
    assert distances.max() - distances.min() < 0.001
    X_WO, rest_lengths = references_from_tips(tips, preload=0.03)
    np.testing.assert_allclose(X_WO.translation(), tips.mean(axis=0), atol=1e-12)
    np.testing.assert_allclose(
        rest_lengths, np.linalg.norm(tips - tips.mean(axis=0), axis=1) - 0.03
    )
    with pytest.raises(ValueError, match="preload must be"):
        references_from_tips(tips, preload=-1.0)


def test_add_object_refuses_an_object_inside_the_hand():
    plant = MultibodyPlant(1e-3)
    models.add_hand(plant, "dlr_hand_ii")
    # The README's old example: the ball at the origin is inside the palm.
    with pytest.raises(ValueError, match=r"ball .* 25\.0 mm inside the dlr_hand_ii"):
        models.add_object(plant, "ball")
    # At the documented grasp pose it is clear; the opt-out skips the check.
    pose = grasp_poses.grasp_pose("dlr_hand_ii")
    plant = MultibodyPlant(1e-3)
    hand = models.add_hand(plant, "dlr_hand_ii")
    spec = models.hand_spec("dlr_hand_ii")
    kinematics.set_default_hand_positions(plant, spec, hand, pose.q_independent)
    models.add_object(plant, "ball", pose.X_WO())
    models.add_object(plant, "ball", model_name="pressed", check_clear=False)
    # The check sees the hand's default posture at the call: closed around
    # the ball's place, the hand holds it inside.
    plant = MultibodyPlant(1e-3)
    hand = models.add_hand(plant, "dlr_hand_ii")
    q = np.array(pose.q_independent) + 0.5 * np.tile([0, 1, 1], 4)
    kinematics.set_default_hand_positions(plant, spec, hand, q)
    with pytest.raises(ValueError, match="inside the dlr_hand_ii"):
        models.add_object(plant, "ball", pose.X_WO())
