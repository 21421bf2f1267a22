"""Closed-loop overhead of the controllers over the physics.

For a scenario: the wall time of the full closed loop (synergy source,
mapper, references, controller, support, recorder, and the actuation log
the replay needs; no visualization) divided
by the wall time of the same plant and contact replaying the actuation the
closed loop applied, through a C++ TrajectorySource (zero-order hold at the
plant step) — measured in the same process, alternating, several repeats,
median. Also the closed loop's real-time factor.

    python benchmarks/bench_closed_loop.py
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_synergy.experiments.salvietti import scenarios
from drake_synergy.experiments.salvietti.diagram import make_diagram
from drake_synergy.experiments.salvietti.physics import add_scenario_physics


def _closed_loop(scenario):
    built = make_diagram(scenario, record_actuation=True)
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(scenario.duration)
    wall = time.perf_counter() - start
    log = built.actuation_log.FindLog(simulator.get_context())
    return wall, log.sample_times().copy(), log.data().copy()


def _replay(scenario, times, u):
    """The same plant, object and support, the actuation from a C++ source."""
    builder = DiagramBuilder()
    physics = add_scenario_physics(builder, scenario)
    source = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, u))
    )
    builder.Connect(
        source.get_output_port(),
        physics.plant.get_actuation_input_port(physics.hand_instance),
    )
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(scenario.duration)
    return time.perf_counter() - start


def overhead(name: str = "sipc_ball_manipulation", repeats: int = 3, duration=None):
    """(overhead ratio, real-time factor) of a scenario, medians of repeats."""
    scenario = scenarios.load_scenario(name)
    if duration is not None:
        scenario.duration = duration
    closed, replayed = [], []
    for _ in range(repeats):
        wall, times, u = _closed_loop(scenario)
        closed.append(wall)
        replayed.append(_replay(scenario, times, u))
    ratio = float(np.median(np.array(closed) / np.array(replayed)))
    return ratio, float(scenario.duration / np.median(closed))


if __name__ == "__main__":
    ratio, rtf = overhead()
    print(f"sipc_ball_manipulation: overhead {ratio:.2f}, real-time factor {rtf:.2f}")
