"""Closed-loop overhead of the controllers over the physics.

For a scenario: the wall time of the full closed loop (synergy source,
mapper, references, controller, support, recorder, and the actuation log
the replay needs; no visualization) divided
by the wall time of the same plant and contact replaying the actuation the
closed loop applied, through a C++ TrajectorySource (zero-order hold at the
plant step) — measured in the same process, alternating closed loop and
replay, >= 5 repeats, median and min-max. Also the closed loop's real-time
factor. The replay ends in the closed loop's state exactly (a test checks
it), so both time the same physics.

    python benchmarks/bench_closed_loop.py
"""

from __future__ import annotations

import time

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_synergy.benchmarks.alternating import alternate
from drake_synergy.experiments.salvietti import scenarios
from drake_synergy.experiments.salvietti.diagram import make_diagram
from drake_synergy.experiments.salvietti.physics import add_scenario_physics


def _plant_state(plant, root_context):
    return plant.GetPositionsAndVelocities(
        plant.GetMyContextFromRoot(root_context)
    ).copy()


def closed_loop(scenario):
    """(wall time of AdvanceTo, actuation times, actuation (n_u, k), final
    plant state)."""
    built = make_diagram(scenario, record_actuation=True)
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(scenario.duration)
    wall = time.perf_counter() - start
    context = simulator.get_context()
    log = built.actuation_log.FindLog(context)
    state = _plant_state(built.plant, context)
    return wall, log.sample_times().copy(), log.data().copy(), state


def replay(scenario, times, u):
    """The same plant, object and support, the actuation from a C++ source.

    Returns:
        (wall time of AdvanceTo (s), final plant state).
    """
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
    wall = time.perf_counter() - start
    return wall, _plant_state(physics.plant, simulator.get_context())


def overhead(
    name: str = "sipc_ball_manipulation",
    repeats: int = 5,
    duration=None,
    *,
    overrides=(),
    details: dict | None = None,
):
    """(overhead ratio, real-time factor) of a scenario, medians of
    ``repeats`` alternating closed-loop / replay pairs.

    Args:
        name: A scenario of diagrams/sipc.scenarios.yaml.
        repeats: Closed-loop / replay pairs (>= 1).
        duration: Simulated time (s); default the scenario's.
        overrides: ``key=value`` scenario overrides (as ``run --set``).
        details: If given, filled with the wall times, the min-max of the
            ratio and of the real-time factor, and the largest difference
            between the closed loop's and the replay's final plant states.
    """
    scenario = scenarios.load_scenario(name)
    for assignment in overrides:
        scenarios.apply_override(scenario, assignment)
    if duration is not None:
        scenario.duration = duration

    def closed(scenario):
        wall, times, u, x = closed_loop(scenario)
        return wall, (times, u), x

    return alternate(scenario, closed, replay, repeats, details)


if __name__ == "__main__":
    details = {}
    ratio, rtf = overhead(details=details)
    low, high = details["ratio_min_max"]
    print(
        f"sipc_ball_manipulation: overhead {ratio:.2f} ({low:.2f}-{high:.2f}), "
        f"real-time factor {rtf:.2f}"
    )
