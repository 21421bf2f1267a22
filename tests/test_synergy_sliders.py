"""SynergySliders: Meshcat sliders as a synergy source, and interactive runs."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from drake_synergy import replay
from drake_synergy.experiments.salvietti import runs, scenarios
from drake_synergy.systems.synergy_sliders import SynergySliders, rate_limited_step


@pytest.fixture(scope="module")
def meshcat():
    return replay.make_meshcat()


def _simulate(meshcat, targets, duration, **kwargs):
    builder = DiagramBuilder()
    sliders = builder.AddSystem(SynergySliders(meshcat=meshcat, **kwargs))
    z_log = LogVectorOutput(sliders.GetOutputPort("z"), builder, 1e-3)
    zdot_log = LogVectorOutput(sliders.GetOutputPort("zdot"), builder, 1e-3)
    simulator = Simulator(builder.Build())
    for name, value in zip(sliders.slider_names, targets, strict=True):
        meshcat.SetSliderValue(name, value)
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    z = z_log.FindLog(context)
    zdot = zdot_log.FindLog(context).data()
    sliders.remove_sliders()
    return z.sample_times(), z.data(), zdot


def test_rate_limited_step():
    z = rate_limited_step(np.array([0.0, 0.0, 1.0]), np.array([1.0, -0.005, 1.0]), 0.01)
    np.testing.assert_allclose(z, [0.01, -0.005, 1.0])


def test_sliders_reach_their_values_at_the_rate_limit(meshcat):
    times, z, zdot = _simulate(
        meshcat, [0.5, -0.1], 0.5, initial=[0.0, 0.0], max_rate=2.0, period=0.01
    )
    # z moves at 2 /s towards each slider, then stays there.
    # (updates at t = 0, 0.01, ...; a log at t sees those before it).
    updates = np.ceil(times / 0.01 - 1e-9)
    expected = np.stack(
        [np.clip(0.02 * updates, 0.0, 0.5), -np.clip(0.02 * updates, 0.0, 0.1)]
    )
    np.testing.assert_allclose(z, expected, atol=1e-12)
    assert np.abs(zdot).max() <= 2.0 + 1e-12
    # zdot integrates to z: the mapper's twist stays consistent with z.
    np.testing.assert_allclose(
        np.cumsum(zdot[:, :-1], axis=1)[:, -1] * 1e-3, z[:, -1] - z[:, 0], atol=1e-9
    )
    np.testing.assert_allclose(zdot[:, -1], 0.0, atol=1e-12)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"initial": [0.0], "lower": 1.0, "upper": 0.0}, "lower < upper"),
        ({"initial": [2.0]}, "initial must lie"),
        ({"initial": [np.nan]}, "initial must be a finite"),
        ({"initial": [0.0], "period": 0.0}, "period must be > 0"),
        ({"initial": [0.0], "max_rate": -1.0}, "max_rate must be > 0"),
    ],
)
def test_bad_arguments(meshcat, kwargs, field):
    with pytest.raises(ValueError, match=field):
        SynergySliders(meshcat=meshcat, **kwargs)


def test_sliders_need_a_meshcat():
    scenario = scenarios.load_scenario("sipc_ball_grasp")
    from drake_synergy.experiments.salvietti.diagram import make_diagram

    with pytest.raises(ValueError, match="sliders=True needs a meshcat"):
        make_diagram(scenario, sliders=True)


def test_interactive_run_follows_the_sliders():
    scenario = scenarios.load_scenario("sipc_ball_grasp")
    scenario.duration = 0.4
    scenario.visualization.show_human_hand = False

    def close_the_hand(meshcat):
        meshcat.SetSliderValue("Synergy 1", 1.0)

    result = runs.run_scenario(scenario, interactive=True, on_meshcat=close_the_hand)
    times, z = result.logs["z"]
    # Synergy 1 rises at the default 1 /s from the profile's start (0).
    np.testing.assert_allclose(z[:, 0], 0.01 * np.ceil(times / 0.01 - 1e-9), atol=1e-9)
    np.testing.assert_allclose(z[:, 1], 0.0)
    # The desired object frame stays put while the sphere shrinks onto the
    # ball: the fingers close (connection rest lengths fall).
    _, rest = result.logs["rest_lengths"]
    assert np.all(rest[-1] < rest[0])
    # Interactive runs go at real time.
    assert result.wall_time_s >= 0.9 * scenario.duration
    assert result.metrics["sim_time_s"] == pytest.approx(0.4)


def test_stop_button_ends_an_interactive_run():
    msgpack = pytest.importorskip("msgpack")
    scenario = scenarios.load_scenario("sipc_ball_grasp")
    scenario.duration = 30.0

    def press_stop(meshcat):
        meshcat._InjectWebsocketMessage(
            msgpack.packb({"type": "button", "name": "Stop simulation"})
        )

    result = runs.run_scenario(scenario, interactive=True, on_meshcat=press_stop)
    assert result.metrics["sim_time_s"] == 0.0
    assert result.wall_time_s < 5.0
