"""The grip comes from the mapped synergy (Salvietti et al. eqs. (4), (11);
Fig. 6): the springs start at contact, and the control cases.

Short horizons: the support releases at 1.5 s, the grip is the mean normal
force over the last 0.5 s of a 2.5 s run.
"""

import numpy as np
import pytest

from drake_synergy.experiments.salvietti import physics, runs, scenarios
from drake_synergy.experiments.salvietti.diagram import make_diagram

DURATION = 2.5


def _grasp(*overrides, name="sipc_ball_grasp"):
    scenario = scenarios.load_scenario(name)
    for assignment in overrides:
        scenarios.apply_override(scenario, assignment)
    scenario.duration = DURATION
    return runs.run_scenario(scenario, name=name)


@pytest.fixture(scope="module")
def full():
    return _grasp()


def test_the_springs_start_with_the_tips_at_contact():
    scenario = scenarios.load_scenario("sipc_ball_grasp")
    assert scenario.controller.preload_to_contact
    gaps = physics.contact_gaps(scenario)
    # The experimenter's start posture: every tip ~8 mm from the ball.
    assert np.all((gaps > 0.005) & (gaps < 0.010)), gaps
    # A preload beyond the smallest gap would squeeze the ball: refused.
    scenarios.apply_override(scenario, "controller.preload_to_contact=false")
    scenarios.apply_override(scenario, "controller.preload=0.03")
    with pytest.raises(ValueError, match="controller.preload must be <="):
        make_diagram(scenario)


def test_the_joint_mapping_references_start_at_contact():
    scenario = scenarios.load_scenario("joint_mapping_ball_grasp")
    assert scenario.controller.preload_to_contact
    offset = physics.contact_flexion_offsets(scenario)
    geometry = physics._Geometry(scenario)
    before = geometry.finger_gaps()
    after = geometry.finger_gaps(geometry.q0 + offset)
    assert np.all(before > 0.005)
    np.testing.assert_allclose(after, 0.0, atol=1e-4)
    assert np.abs(offset).max() < 0.2


def test_full_synergy_holds_with_a_grip_from_the_synergy(full):
    m = full.metrics
    assert m["object_held"], m
    assert m["grip_force_n"] >= 2.0
    assert m["fingers_in_contact"] >= 3
    # Eq. (11): the rest lengths move only with the sphere's radius strain:
    # l(t) - l(0) = alpha l_off rho, 1.4 mm at z1 = 1.
    _, lengths = full.logs["rest_lengths"]
    _, integrals = full.logs["sphere_integrals"]
    shortening = lengths[0] - lengths[-1]
    assert np.all(shortening > 0.001) and np.all(shortening < 0.003)
    assert integrals[-1, 3] == pytest.approx(-0.131, abs=0.005)


def test_connection_forces_rise_with_synergy_one(full):
    t, connection = full.logs["connection_forces"]
    _, z = full.logs["z"]
    before = connection[(t > 0.15) & (t <= 0.2)].sum(axis=1).mean()
    closed = connection[(t > 1.2) & (t <= 1.5)].sum(axis=1).mean()
    assert z[t <= 0.2, 0].max() < 0.01 and z[(t > 1.2), 0].min() > 0.99
    assert closed > before + 1.0


def test_no_synergy_does_not_hold():
    m = _grasp("profile.end=[0.0,0.0]").metrics
    assert not m["object_held"], m
    assert m["grip_force_n"] < m["min_grip_force_n"]


def test_half_synergy_grips_less_than_full(full):
    half = _grasp("profile.end=[0.5,0.0]").metrics
    assert half["grip_force_n"] < full.metrics["grip_force_n"]


def test_grip_grows_with_alpha(full):
    grips = [_grasp("controller.alpha=0.1").metrics["grip_force_n"]]
    grips.append(full.metrics["grip_force_n"])
    grips.append(_grasp("controller.alpha=0.4").metrics["grip_force_n"])
    assert grips[0] < grips[1] < grips[2], grips


def test_the_joint_mapping_baseline_also_needs_the_synergy():
    m = _grasp("profile.end=[0.0,0.0]", name="joint_mapping_ball_grasp").metrics
    assert not m["object_held"], m
