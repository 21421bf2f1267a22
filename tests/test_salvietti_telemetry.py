"""The s-IPC's logged telemetry is what its control loop sampled: each log
sample holds the controller's values at the last control tick before it."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from drake_synergy.experiments.salvietti import scenarios
from drake_synergy.experiments.salvietti.diagram import make_diagram
from drake_synergy.systems.recorder import pose_to_vector


@pytest.mark.parametrize("control_period", [0.004, 0.001])
def test_logged_telemetry_is_the_last_control_ticks(control_period):
    scenario = scenarios.load_scenario("sipc_ball_manipulation")
    scenario.control_period = control_period
    scenario.duration = 0.1
    built = make_diagram(scenario, record_energy=True)
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    simulator.AdvanceTo(scenario.duration)
    context = simulator.get_context()
    logs = built.logs(context)
    # The per-step sinks: the one at t + h (h the plant step) sees the state
    # the control tick at t samples (the plant's step at t, an unrestricted
    # update, runs before the holds' discrete updates).
    h = scenario.plant_config.time_step
    V_d = built.energy_logs["V_d"].FindLog(context)
    hand = built.energy_logs["hand_state"].FindLog(context)
    controller = built.diagram.GetSubsystemByName("sipc_controller")
    times, V = logs["potential_energy"]
    _, X_WO = logs["X_WO"]
    assert len(times) > 3
    # Before the first tick the hold has Drake's initial zero.
    assert not V[0].any() and not X_WO[0].any()
    for t, v, pose in zip(times[1:], V[1:, 0], X_WO[1:], strict=True):
        tick = t - control_period
        k = int(np.argmin(np.abs(V_d.sample_times() - (tick + h))))
        assert V_d.sample_times()[k] == pytest.approx(tick + h, abs=1e-9)
        assert v == V_d.data()[0, k]
        X, _ = controller.CalcVirtualObject(hand.data()[:, k])
        np.testing.assert_allclose(pose, pose_to_vector(X), rtol=0, atol=1e-12)
    for name, size in controller.telemetry_layout():
        assert logs[name][1].shape == (len(times), size)
