"""The s-IPC loop as deployed (sample and hold at the control period, the
damping refreshed at its period, constant references) is passive, with and
without the object; Colgate's discrete-time condition for the record."""

import pytest

from drake_synergy.experiments.salvietti import passivity


@pytest.mark.parametrize("with_object", [False, True])
def test_deployed_loop_is_passive(with_object):
    results = [
        passivity.check_deployed_passivity(
            "sipc_ball_grasp", seed=seed, with_object=with_object, duration=0.3
        )
        for seed in range(20)
    ]
    assert sum(r.violations for r in results) == 0, [r.max_rise for r in results]
    assert all(r.final_energy < r.initial_energy for r in results)


def test_an_uninitialized_hold_breaks_the_first_step():
    # Drake's hold starts at zero: the first plant step runs unactuated.
    result = passivity.check_deployed_passivity(
        "sipc_ball_grasp", seed=0, with_object=False, initialize_hold=False
    )
    assert result.violations >= 1 and result.first_violation_time == 0.0


def test_colgate_condition_numbers():
    numbers = passivity.colgate_numbers("sipc_ball_grasp")
    # At the grasp's start posture the s-IPC's joint stiffness peaks at
    # ~7.7 N m/rad: b > K T / 2 needs 0.015 N m s/rad at 4 ms (the URDF has
    # 0.01, so the sufficient condition fails there) and 0.004 at 1 ms.
    assert numbers["joint_stiffness_max"] == pytest.approx(7.66, abs=0.1)
    assert numbers["physical_joint_damping"] == pytest.approx(0.01)
    assert not numbers["condition_met"]
    assert numbers["condition_met_at_1ms"]
