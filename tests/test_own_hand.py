"""Your own hand, end to end: a hand nobody wrote code for is imported
(drake-synergy import-hand), described, and runs paper 1's pipeline
(synergies -> virtual sphere -> s-IPC, or eq. (5) -> joint impedance) from a
scenario file that names it, with the generic grasp start. Synergy 1 grips
the ball so that it stays held; without the synergy it falls."""

import textwrap

import browser
import numpy as np
import pytest
from hand_fixtures import allegro_model, shadow_model, write_three_finger_urdf

from drake_synergy.apps import main as cli
from drake_synergy.experiments.salvietti import grasp_start, runs, scenarios
from drake_synergy.hands import models

SCENARIOS = """\
grasp: &grasp
  hand: hands/three_finger_hand.yaml
  palm_down: true
  X_WP: {translation: [0.0, 0.0, 0.3]}
  object: {name: ball}
  profile: !Ramp {start_time: 0.2, duration: 1.0, start: [0.0, 0.0], end: [1.0, 0.0]}
  controller: !Sipc
    params: {K_t: [1000.0, 1000.0, 1000.0], K_r: [0.05, 0.05, 0.05], K_hc: [300.0],
             damping_period: 0.02}
    alpha: 0.2
    preload_to_contact: true
  control_period: 0.004
  support_release_time: 1.5
  duration: 2.5
no_synergy:
  <<: *grasp
  profile: !Ramp {start_time: 0.2, duration: 1.0, start: [0.0, 0.0], end: [0.0, 0.0]}
joint_mapping:
  <<: *grasp
  controller: !JointMapping {kp: 3.0, kd: 0.05, preload_to_contact: true}
"""


@pytest.fixture(scope="module")
def scenario_file(tmp_path_factory):
    """The test's 3-finger URDF imported into hands/, and a scenario file
    beside that folder."""
    root = tmp_path_factory.mktemp("own_hand")
    model = write_three_finger_urdf(root)
    assert cli.main(["import-hand", str(model), "--out", str(root / "hands")]) == 0
    path = root / "mine.yaml"
    path.write_text(SCENARIOS)
    return path


def _run(scenario_file, name, capsys=None):
    scenario = scenarios.load_scenario_file(scenario_file, name)
    return scenario, runs.run_scenario(scenario, name=name)


def test_synergy_one_grips_an_imported_hand_and_none_does_not(scenario_file, capsys):
    scenario, result = _run(scenario_file, "grasp")
    # The generic grasp start printed what it chose, so that it can be pinned.
    assert "grasp start of three_finger_hand: initial_positions:" in (
        capsys.readouterr().err
    )
    assert len(scenario.initial_positions) == 5
    metrics = result.metrics
    assert metrics["object_held"], metrics
    assert metrics["fingers_in_contact"] == 3
    assert metrics["grip_force_n"] > metrics["min_grip_force_n"]
    _, control = _run(scenario_file, "no_synergy")
    assert not control.metrics["object_held"]
    assert control.metrics["grip_force_n"] < metrics["min_grip_force_n"]


def test_joint_mapping_baseline_runs_on_an_imported_hand(scenario_file):
    scenario, result = _run(scenario_file, "joint_mapping")
    times, state = result.logs["hand_state"]
    spec = models.resolve_hand(scenario.hand)
    # Eq. (5) moves the joints with the synergy: the hand closes.
    q = state[:, : len(spec.joint_names)]
    assert np.abs(q[-1] - q[0]).max() > 0.05
    assert np.isfinite(result.metrics["max_deviation_m"])


def test_the_grasp_start_surrounds_the_ball(scenario_file):
    spec = models.load_hand(scenario_file.parent / "hands/three_finger_hand.yaml")
    start = grasp_start.grasp_start(spec, 0.035)
    assert start.reached
    np.testing.assert_array_less(np.abs(start.tip_gaps - grasp_start.START_GAP), 5e-4)


def test_models_describes_an_imported_hand(scenario_file, capsys, tmp_path):
    hand = scenario_file.parent / "hands/three_finger_hand.yaml"
    html = tmp_path / "models.html"
    assert cli.main(["models", "--hand", str(hand), "--html", str(html)]) == 0
    out = capsys.readouterr().out
    assert "three_finger_hand" in out and "thumb_med = 1 * thumb_prox +0.2" in out
    assert html.stat().st_size > 100_000


def test_a_hand_that_cannot_surround_the_ball_says_so_in_one_line(
    scenario_file, tmp_path
):
    path = tmp_path / "big.yaml"
    path.write_text(
        SCENARIOS.replace("hands/", f"{scenario_file.parent}/hands/").replace(
            "object: {name: ball}", "object: {name: ball, scale: 3.0}"
        )
    )
    with pytest.raises(ValueError, match="cannot surround the ball") as error:
        scenarios.load_scenario_file(path, "grasp")
    assert "\n" not in str(error.value) and "the closest it got" in str(error.value)


@pytest.mark.parametrize("model, name", [(shadow_model, "shadow_hand"),
                                         (allegro_model, "allegro_hand")])  # fmt: skip
def test_third_party_hands_load_as_descriptions(model, name, tmp_path):
    from drake_synergy.hands.importer import import_hand

    result = import_hand(model(), tmp_path, name=name, log=lambda line: None)
    spec = models.load_hand(result.yaml_path)
    spec.check_fully_actuated()
    assert spec.num_fingers == {"shadow_hand": 5, "allegro_hand": 4}[name]
    assert not spec.self_collisions
    # The grasp start finds the ball's place for the shipped ball.
    start = grasp_start.grasp_start(spec, 0.035)
    assert start.reached, start.summary(spec)


def test_scenario_names_an_unknown_hand_file_in_one_line(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(
        textwrap.dedent(
            """\
            grasp:
              hand: nowhere/hand.yaml
            """
        )
    )
    with pytest.raises(ValueError, match="scenario field hand: .*does not exist"):
        scenarios.load_scenario_file(path, "grasp")


@pytest.fixture(scope="module")
def third_party_scenarios(tmp_path_factory):
    """examples/own_hand/scenarios.yaml beside the Shadow and Allegro hands
    imported from their wheels (the README's "Your own hand")."""
    import shutil
    from pathlib import Path

    from drake_synergy.hands.importer import import_hand

    root = tmp_path_factory.mktemp("third_party")
    for model, name in ((shadow_model, "shadow_hand"), (allegro_model, "allegro_hand")):
        import_hand(model(), root / "hands", name=name, log=lambda line: None)
    examples = Path(__file__).resolve().parents[1] / "examples" / "own_hand"
    shutil.copy(examples / "scenarios.yaml", root / "scenarios.yaml")
    return root / "scenarios.yaml"


@pytest.mark.parametrize("hand", ["shadow", "allegro"])
def test_paper_ones_grasp_holds_on_third_party_hands(third_party_scenarios, hand):
    _, result = _run(third_party_scenarios, f"{hand}_grasp")
    metrics = result.metrics
    assert metrics["object_held"], metrics
    assert metrics["fingers_in_contact"] >= 3
    _, control = _run(third_party_scenarios, f"{hand}_no_synergy")
    assert not control.metrics["object_held"]
    assert control.metrics["grip_force_n"] < metrics["min_grip_force_n"]


def test_controllers_take_the_description_file(scenario_file):
    from drake_synergy.systems import JointImpedanceController, SipcController

    hand = scenario_file.parent / "hands/three_finger_hand.yaml"
    sipc = SipcController(str(hand))
    assert sipc.hand.source == str(hand.resolve())
    assert sipc.GetOutputPort("actuation").size() == 5
    impedance = JointImpedanceController(hand=hand, kp=3.0, kd=0.05)
    assert impedance.GetOutputPort("actuation").size() == 5


def test_the_replay_draws_an_imported_hand(scenario_file, tmp_path):
    from pydrake.math import RigidTransform

    from drake_synergy import replay
    from drake_synergy.systems.replay_overlay import ReplayOverlay

    hand = scenario_file.parent / "hands/three_finger_hand.yaml"
    overlay = ReplayOverlay(
        meshcat=replay.make_meshcat(),
        X_WH=RigidTransform(),
        hand=hand,
        X_WP=RigidTransform(),
        period=0.05,
    )
    # The springs' hand state: every joint's position and velocity.
    assert overlay.GetInputPort("hand_state").size() == 18


@pytest.mark.skipif(browser.CHROMIUM is None, reason="chromium is not installed")
def test_the_replay_of_an_imported_hand_opens_in_chromium(scenario_file, tmp_path):
    page = tmp_path / "grasp.html"
    scenario = scenarios.load_scenario_file(scenario_file, "grasp")
    scenario.duration = 0.3
    result = runs.run_scenario(scenario, name="grasp", html=str(page))
    info = browser.probe(page, tmp_path)
    assert info["errors"] == []
    # The hand is in view: against an empty scene with the same camera, at
    # least 2 % of the pixels differ.
    assert browser.changed_against_empty_scene(info, result, tmp_path) > 0.02
