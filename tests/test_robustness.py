"""drake-synergy robustness: every perturbation acts (and its evidence fails
when it does not), the joint mapping's grip is matched to the s-IPC's, the
verdict follows the trials' rule, and a run resumes from its log."""

from __future__ import annotations

import copy
import dataclasses
import json
import re

import numpy as np
import pytest

from drake_synergy.apps import main as cli
from drake_synergy.experiments.salvietti import perturbations, runs, scenarios
from drake_synergy.experiments.salvietti import robustness as rb

# Long enough for every perturbation struck at 2.0 s to show (the pull's and
# the push's windows are 0.5 and 0.3 s), short of the whole 4 s task.
SHORT = 2.7
START = 2.0


@pytest.fixture(scope="module")
def task():
    scenario = scenarios.load_scenario(rb.TASK)
    scenario.duration = SHORT
    return scenario


@pytest.fixture(scope="module")
def unperturbed(task):
    return runs.run_scenario(task)


def _perturbation(name, start=START):
    return rb.Perturbation(name, "index", start, [0.0, 0.0, 1.0])


@pytest.mark.parametrize("name", ["block", "pull", "push", "cut", "reach"])
def test_each_perturbation_acts_and_a_no_op_fails_its_evidence(name, task, unperturbed):
    """A perturbation that acted shows it in its own run; the same evidence
    read off a run where the perturbation did not act (the unperturbed run,
    or for the cut one whose cut comes after the window starts) fails. So a
    perturbation made a no-op (a cut that passes the actuation, a lock that
    does not lock) cannot pass."""
    p = _perturbation(name)
    acted, figure = rb.evidence(
        p, runs.run_scenario(rb.perturbed(task, p)), unperturbed
    )
    assert acted, f"{name}: the perturbation did not act ({figure})"
    if name == "cut":
        late = rb.perturbed(task, _perturbation("cut", START + 0.3))
        no_op = runs.run_scenario(late)
    else:
        no_op = unperturbed
    acted, figure = rb.evidence(p, no_op, unperturbed)
    assert not acted, f"{name}: the evidence holds without the perturbation ({figure})"


def test_perturbations_are_scenario_fields_of_any_scenario(task):
    """Each perturbation is a scenario field (or the profile, for reach) and
    changes nothing before its start: the profile's local interpolation
    keeps the reach's synergies equal to the task's before the swing."""
    from drake_synergy.synergies.profiles import make_evaluator

    fields = {
        "block": lambda s: s.finger_block,
        "pull": lambda s: s.fingertip_pulls,
        "push": lambda s: s.disturbances,
        "cut": lambda s: s.contact_loss,
    }
    for name, field in fields.items():
        assert field(rb.perturbed(task, _perturbation(name)))
        assert not field(task)
    reach = rb.perturbed(task, _perturbation("reach"))
    z_task = make_evaluator(task.profile, 2)
    z_reach = make_evaluator(reach.profile, 2)
    for t in np.linspace(0.0, 2.0, 41):
        assert np.array_equal(z_task(t)[0], z_reach(t)[0]), t
    assert abs(z_reach(2.5)[0][1]) == pytest.approx(perturbations.REACH_AMPLITUDE)
    with pytest.raises(ValueError, match="unknown perturbation 'twist'"):
        rb.perturbed(task, _perturbation("twist"))


def test_the_joint_mappings_grip_is_matched_to_the_sipcs(unperturbed):
    """match_grip finds the baseline's contact preload whose grip over the
    grip window is the s-IPC's within 10 %, on the nominal ball; the
    preload opens the references (the unmatched baseline grips ~25 N)."""
    target = rb.grip_before(unperturbed.logs)
    baseline = scenarios.load_scenario(rb.BASELINE)
    match = rb.match_grip(baseline, target)
    assert match["matched"], match
    assert abs(match["grip"] - target) <= 0.1 * target
    assert match["preload"] < -0.1
    assert target == pytest.approx(2.0, abs=0.5)


def _record(level, index, sipc_dev, jm_dev, n):
    def side(dev):
        return {
            "grip_before_n": 2.0,
            "acted": True,
            "evidence": 0.0,
            "held": dev < 4e-3,
            "kept": dev < 4e-3,
            "max_deviation_m": dev,
            "max_contact_force_n": 3.0,
            "grip_end_n": 2.0,
            "fingers_in_contact": 3,
            "passivity_violations": {"closed_loop": 0, "controller": 0, "steps": 9},
            "centroid_lag_m": 0.0,
        }

    return {
        "index": rb._flat_index(level, index, n),
        "grip_level": level,
        "variant": {},
        "perturbations": {"pull": {"sipc": side(sipc_dev), "jm": side(jm_dev)}},
        "match": {"matched": True},
    }


@pytest.mark.parametrize(
    "factor, verdict",
    [
        (3.0, "s-IPC better"),
        (1 / 3, "joint mapping better"),
        (1.2, "no difference shown"),
    ],
)
def test_the_verdict_follows_the_trials_rule(factor, verdict):
    """Medians >= 1.5x apart and Wilcoxon p < 0.01, else no difference."""
    n = 20
    rng = np.random.default_rng(0)
    records = []
    for level in rb.GRIP_LEVELS:
        for i in range(n):
            d = 0.003 * (1 + 0.1 * rng.random())
            records.append(_record(level, i, d, d * factor, n))
    report = rb.summarize(records, ("pull",), n, 0)
    row = report["rows"][0]
    assert row["verdict"] == verdict, row
    assert row["jm_median_deviation_m"] == pytest.approx(
        factor * row["sipc_median_deviation_m"], rel=0.1
    )


def test_a_run_resumes_from_its_log(tmp_path, monkeypatch):
    """--out: a rerun with the same arguments runs only the missing
    variants, and the summary equals an uninterrupted one's."""
    calls = []

    def fake(seed, index, level, perturbations, n):
        calls.append((level, index))
        return _record(level, index, 0.003 + 1e-4 * index, 0.006, n)

    monkeypatch.setattr(rb, "run_variant", fake)
    out = tmp_path / "log.jsonl"
    first = rb.run_robustness(3, 1, perturbations=("pull",), out=str(out))
    assert len(calls) == 6
    lines = out.read_text().splitlines()
    out.write_text("\n".join(lines[:4]) + "\n")
    calls.clear()
    again = rb.run_robustness(3, 1, perturbations=("pull",), out=str(out))
    assert len(calls) == 2
    assert json.dumps(again["rows"]) == json.dumps(first["rows"])
    with pytest.raises(ValueError, match="other arguments"):
        rb.run_robustness(3, 2, perturbations=("pull",), out=str(out))


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--perturbations", "twist"], "unknown 'twist'"),
        (["--trials", "0"], "--trials must be >= 1"),
        (["--workers", "0"], "--workers must be >= 1"),
    ],
)
def test_bad_arguments_are_one_line_before_any_work(argv, message, capsys):
    assert cli.main(["robustness", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err


def test_a_variant_is_the_same_for_both_controllers():
    """Paired: the s-IPC's and the baseline's variants of one index share
    the object, pose, friction and noise, and start from the same posture."""
    from drake_synergy.experiments.salvietti import trials

    task = scenarios.load_scenario(rb.TASK)
    baseline = scenarios.load_scenario(rb.BASELINE)
    variant = trials.draw_variant(task, 0, 3)
    a = trials.apply_variant(copy.deepcopy(task), variant)
    b = trials.apply_variant(copy.deepcopy(baseline), variant)
    assert dataclasses.asdict(a.object) == dataclasses.asdict(b.object)
    assert a.initial_positions == b.initial_positions
    assert a.joint_noise_std == b.joint_noise_std


def test_fingertip_pull_pulls_straight_off_the_object_in_its_window():
    """FingertipPull appends, inside [start, end) only, a force of the given
    magnitude on the tip point, along the object centre → tip direction,
    to the forces it passes through; ``applied_forces`` reports it."""
    from pydrake.systems.framework import DiagramBuilder

    from drake_synergy.experiments.salvietti.physics import add_scenario_physics

    scenario = scenarios.load_scenario("sipc_ball_grasp")
    scenario.fingertip_pulls = [
        scenarios.FingertipPull(finger="middle", force=2.5, start=1.0, end=1.3)
    ]
    builder = DiagramBuilder()
    physics = add_scenario_physics(builder, scenario)
    pull = physics.fingertip_pull
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pull_context = pull.GetMyContextFromRoot(context)
    plant, spec = physics.plant, scenarios.scenario_hand(scenario)
    plant_context = plant.GetMyContextFromRoot(context)
    finger = spec.fingers.index("middle")
    tip = plant.GetBodyByName(spec.tip_bodies[finger], physics.hand_instance)
    p_tip = tip.EvalPoseInWorld(plant_context).multiply(spec.tip_offsets[finger])
    p_obj = physics.object_body.EvalPoseInWorld(plant_context).translation()
    expected = 2.5 * (p_tip - p_obj) / np.linalg.norm(p_tip - p_obj)
    for t, on in ((0.99, False), (1.0, True), (1.29, True), (1.3, False)):
        context.SetTime(t)
        forces = pull.GetOutputPort("spatial_forces").Eval(pull_context)
        applied = pull.GetOutputPort("applied_forces").Eval(pull_context)
        # The support's force on the object (until 1.5 s) passes through.
        assert forces[0].body_index == physics.object_body.index()
        if on:
            assert len(forces) == 2 and forces[1].body_index == tip.index()
            np.testing.assert_allclose(forces[1].F_Bq_W.translational(), expected)
            np.testing.assert_allclose(forces[1].p_BoBq_B, spec.tip_offsets[finger])
            np.testing.assert_allclose(applied, expected)
        else:
            assert len(forces) == 1 and not applied.any()


def test_the_cli_names_the_perturbations_the_module_runs():
    from drake_synergy.apps import robustness_app

    assert robustness_app.PERTURBATIONS == rb.PERTURBATIONS


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("finger_block", scenarios.FingerBlock(finger="pinky"), "finger_block.finger"),
        ("finger_block", scenarios.FingerBlock(time=-1.0), "finger_block.time"),
        (
            "fingertip_pulls",
            [scenarios.FingertipPull(force=-2.0)],
            "fingertip_pulls[0].force must be >= 0 (N)",
        ),
        (
            "fingertip_pulls",
            [scenarios.FingertipPull(start=2.0, end=1.0)],
            "fingertip_pulls[0].end must be >= start",
        ),
    ],
)
def test_a_bad_perturbation_field_is_one_line(field, value, message, task):
    scenario = copy.deepcopy(task)
    setattr(scenario, field, value)
    with pytest.raises(ValueError, match=re.escape(message)) as error:
        scenarios.validate(scenario)
    assert "\n" not in str(error.value)
