"""The closed-loop benchmark's baseline: the s-IPC replay times the same
physics as the closed loop (it ends in the very same state)."""

import numpy as np
import pytest

from drake_synergy.benchmarks import bench_closed_loop as bench
from drake_synergy.experiments.salvietti import scenarios


@pytest.mark.parametrize("control_period", [0.004, 0.001])
def test_recorded_actuation_replays_the_sipc_closed_loop(control_period):
    scenario = scenarios.load_scenario("sipc_ball_manipulation")
    scenario.control_period = control_period
    # Past the support's release, so the replay must reproduce the grasp too.
    scenario.duration = 0.3
    scenario.support_release_time = 0.2
    _, times, u, x_closed = bench.closed_loop(scenario)
    assert u.shape == (12, times.size)
    assert times[-1] == pytest.approx(scenario.duration)
    _, x_replay = bench.replay(scenario, times, u)
    assert np.abs(x_closed).max() > 0.0
    np.testing.assert_array_equal(x_replay, x_closed)
