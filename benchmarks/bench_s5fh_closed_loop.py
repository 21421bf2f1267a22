"""Closed-loop overhead of the S5FH grasp controllers over the physics.

For a Table II grasp: the wall time of the closed loop as
s5fh_experiment.run_grasp builds it (servos, set-point ramp, synergy CLIK,
stand, loggers; no visualization) divided by the wall time of the same
plant, object and stand replaying the actuation the closed loop applied,
through a C++ TrajectorySource (zero-order hold at the plant step) —
measured in the same process, alternating, >= 5 repeats, median and
min-max. Only
``Simulator.AdvanceTo`` is timed in both. Also the closed loop's real-time
factor.

    python benchmarks/bench_s5fh_closed_loop.py
"""

from __future__ import annotations

import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_synergy.benchmarks.alternating import alternate
from drake_synergy.experiments.ficuciello import grasp_plant, grasp_run, scenarios


def _closed_loop(scenario):
    """(wall time of AdvanceTo, the record that ``replay`` takes after the
    scenario: (actuation times, actuation (9, k), the run's metrics), final
    object state (13,))."""
    run = grasp_run.run_grasp(scenario, record_actuation=True)
    times, u = run.logs["actuation"]
    t_object, object_state = run.logs["object_state"]
    # A run ended by its release rule stops between two object samples:
    # then there is no final state to compare the replay with (NaN), the
    # replay's fidelity being tested in tests/test_bench_replay.py.
    final = object_state[-1].copy()
    if not np.isclose(t_object[-1], run.metrics["simulated_s"]):
        final = np.full_like(final, np.nan)
    return run.wall_time_s, (times, u.T.copy(), run.metrics), final


def replay(scenario, times, u, metrics):
    """The same plant, object and stand (grasp_plant.add_grasp_plant), the actuation
    u (9, k) at ``times`` from a C++ zero-order-hold source; the stand is
    released and its weld switched off as in the recorded run (``metrics``:
    grasp_plant.replay_scenario).

    Returns:
        (wall time of AdvanceTo (s), final object state (13,)).
    """
    scenario = grasp_plant.replay_scenario(scenario, metrics)
    builder = DiagramBuilder()
    physics = grasp_plant.add_grasp_plant(
        builder, scenario, grasp_plant.grasp_start(scenario)
    )
    source = builder.AddSystem(
        TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, u))
    )
    plant = physics.plant
    builder.Connect(
        source.get_output_port(), plant.get_actuation_input_port(physics.hand)
    )
    simulator = Simulator(builder.Build())
    start = time.perf_counter()
    grasp_plant.advance(simulator, physics, scenario, metrics["weld_off_time_s"])
    wall = time.perf_counter() - start
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())
    state = plant.GetPositionsAndVelocities(plant_context, physics.instance)
    return wall, state


def overhead(
    grasp: str = "tripodal",
    law: str = "centroid_quality",
    repeats: int = 5,
    duration=None,
    *,
    details: dict | None = None,
):
    """(overhead ratio, real-time factor) of a Table II grasp, medians of
    ``repeats`` alternating closed-loop / replay runs.

    Args:
        grasp: A scenario of diagrams/s5fh.scenarios.yaml.
        law: One of s5fh_experiment.LAWS.
        repeats: Closed-loop / replay pairs (>= 1).
        duration: Simulated time (s); default the scenario's. A duration
            that ends before the stand's release moves the release to half
            the duration.
        details: If given, filled with the wall times, the min-max of the
            ratio and of the real-time factor, and the largest
            difference between the closed loop's and the replay's final
            object states ("object_state_error").
    """
    scenario = scenarios.load_grasp_scenario(grasp, law)
    if duration is not None:
        scenario.duration = duration
        if scenario.support_release_time >= duration:
            scenario.support_release_time = 0.5 * duration
    return alternate(
        scenario,
        _closed_loop,
        replay,
        repeats,
        details,
        error_name="object_state_error",
    )


def main() -> None:
    for law in scenarios.LAWS:
        details = {}
        ratio, rtf = overhead("tripodal", law, details=details)
        print(
            f"tripodal, {law}: overhead {ratio:.2f}, real-time factor {rtf:.2f} "
            f"(closed loop {np.median(details['closed_s']):.3f} s, replay "
            f"{np.median(details['replay_s']):.3f} s; replay's final object "
            f"state within {details['object_state_error']:.1e} of the closed loop)"
        )


if __name__ == "__main__":
    main()
