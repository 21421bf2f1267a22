"""Criteria fixed before the results: "held", the manipulation bounded by its
intended motion, and the paired contact-loss comparison."""

import numpy as np
import pytest

from drake_synergy.experiments.salvietti import metrics, runs, scenarios, trials


def test_held_criterion_is_fixed_a_priori():
    assert metrics.HELD_RADIUS_FRACTION == 0.25
    assert metrics.MIN_FINGERS_IN_CONTACT == 3
    assert metrics.GRIP_SAFETY == 2.0
    assert metrics.GRIP_WINDOW_S == 0.5
    # The default ball: r = 35 mm (8.75 mm allowed), 2 m g / mu = 1.18 N.
    assert metrics.held_verdict(np.array([0.008]), 3, 1.2, 0.035, 1.18)
    assert not metrics.held_verdict(np.array([0.009]), 3, 1.2, 0.035, 1.18)
    assert not metrics.held_verdict(np.array([0.001]), 2, 5.0, 0.035, 1.18)
    assert not metrics.held_verdict(np.array([0.001]), 4, 1.0, 0.035, 1.18)
    scenario = scenarios.load_scenario("sipc_ball_grasp")
    assert metrics.object_radius(scenario) == pytest.approx(0.035)


def test_manipulation_follows_the_intended_motion():
    scenario = scenarios.load_scenario("sipc_ball_manipulation")
    m = runs.run_scenario(scenario, name="sipc_ball_manipulation").metrics
    assert m["object_held"]
    # Error and intended motion over the same window (the whole run: the
    # hand carries the free, gravity-supported ball while it closes).
    assert m["tracking_rms_run_m"] <= 0.3 * m["desired_motion_rms_m"]
    desired = np.array(m["desired_displacement_palm_m"])
    moved = np.array(m["object_displacement_palm_m"])
    cosine = desired @ moved / np.linalg.norm(desired) / np.linalg.norm(moved)
    assert cosine == pytest.approx(m["displacement_cosine"])
    assert cosine >= 0.9
    # Eq. (4): k = r_r / r_h.
    assert m["sphere_scale"] == pytest.approx(1.731, abs=0.01)


def test_contact_loss_paired_comparison():
    report = trials.compare_paired(
        "sipc_ball_grasp_contact_loss",
        "joint_mapping_ball_grasp_contact_loss",
        n=20,
        seed=0,
    )
    a, b = report["median_displacement_a_m"], report["median_displacement_b_m"]
    # The verdict follows the rule fixed before the comparison.
    p = report["wilcoxon_p"]
    if p < trials.CLAIM_P and b >= trials.CLAIM_RATIO * a:
        assert report["verdict"] == "a beats b"
    elif p < trials.CLAIM_P and a >= trials.CLAIM_RATIO * b:
        assert report["verdict"] == "b beats a"
    else:
        assert report["verdict"] == "no difference shown"
    # Every s-IPC trial's own run had its energy balanced at every plant
    # step (what the balances find: tests/test_run_energy_balance.py).
    for trial in report["trials_a"]:
        energy = trial["energy_violations"]
        assert energy["steps"] == 3499
        assert trial["passive"] == (energy["closed_loop"] + energy["controller"] == 0)
