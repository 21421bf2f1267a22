"""Running a scenario: simulation with an optional replay, metrics, plots.

``run_scenario(scenario, html=..., plots=..., metrics=...)`` is what
``drake-synergy run`` does; tests and trials call it directly.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import ZeroOrderHold

from drake_synergy import outputs, replay
from drake_synergy.experiments import scenario_files
from drake_synergy.experiments.salvietti import plots as plotting
from drake_synergy.experiments.salvietti.diagram import (
    BuiltDiagram,
    make_diagram,
    object_positions_in_palm,  # noqa: F401 (re-exported)
)
from drake_synergy.experiments.salvietti.metrics import (  # noqa: F401 (re-exported)
    METRIC_FIELDS,
    compute_metrics,
)
from drake_synergy.experiments.salvietti.scenarios import (
    Scenario,
    Sipc,  # noqa: F401
)
from drake_synergy.progress import SimulationBar


@dataclasses.dataclass
class RunResult:
    scenario: Scenario
    built: BuiltDiagram
    logs: dict  # name -> (times (k,), data (k, n))
    metrics: dict
    wall_time_s: float
    # The simulation's root context (energy_balance.run_energy_balance reads
    # its energy logs).
    root_context: object = None


def initialize_holds(built: BuiltDiagram, root_context) -> None:
    """Sets every ZeroOrderHold of the diagram to its input's value now.

    Call after Simulator.Initialize(): Drake's holds start at zero and take
    their first sample at t = 0 in the same step as the plant's first
    update, which still reads the zero; without this the first plant step
    runs with no actuation (no gravity compensation either), an energy rise
    that the deployed-loop passivity check sees at t = 0.
    """
    for system in built.diagram.GetSystems():
        if isinstance(system, ZeroOrderHold):
            context = system.GetMyMutableContextFromRoot(root_context)
            system.SetVectorState(context, system.get_input_port().Eval(context))


def advance_to(simulator, built: BuiltDiagram, t: float) -> None:
    """simulator.AdvanceTo(t), applying on the way the diagram's timed
    actions (BuiltDiagram.timed_actions, e.g. a finger_block's lock) that
    fall due: each at its own time, once."""
    context = simulator.get_mutable_context()
    done = built.actions_done.get(id(context), 0)
    actions = built.timed_actions
    while done < len(actions) and actions[done][0] <= t:
        time, action = actions[done]
        if time > context.get_time():
            simulator.AdvanceTo(time)
        action(context)
        done += 1
        built.actions_done[id(context)] = done
    simulator.AdvanceTo(t)


def run_scenario(
    scenario: Scenario,
    *,
    name: str = "scenario",
    html: str | Path | None = None,
    plots: str | Path | None = None,
    metrics: str | Path | None = None,
    progress: bool = False,
    host: str = "localhost",
    interactive: bool = False,
    on_meshcat=None,
    record_energy: bool = False,
    verbose: bool = False,
) -> RunResult:
    """Simulates ``scenario``; writes the requested outputs atomically.

    Output paths are checked before any work: a bad path raises ValueError
    and nothing is simulated or written.

    With ``interactive``, Meshcat sliders drive the synergies instead of the
    profile (SynergySliders) and the run goes at real time until the
    Meshcat button "Stop simulation" is pressed or ``scenario.duration``
    is reached; the metrics cover the simulated part. ``on_meshcat(meshcat)``
    is called once the scene is up (e.g. to print its URL). With
    ``record_energy`` the diagram logs what the run's energy balance needs
    at every plant step (BuiltDiagram.energy_logs). Drake's "Meshcat
    listening ..." line is logged only when ``interactive`` or ``verbose``.
    """
    if html is not None:
        outputs.check_writable(html, "--html")
    if metrics is not None:
        outputs.check_writable(metrics, "--metrics")
    if plots is not None:
        plots = outputs.check_writable_folder(plots, "--plots")
    wants_meshcat = html is not None or interactive
    meshcat = (
        replay.make_meshcat(host, announce=interactive or verbose)
        if wants_meshcat
        else None
    )
    # A diagram-build error names the scenario's file and name, as a field
    # error does.
    with scenario_files.errors_from(scenario_files.origin_of(scenario)):
        built = make_diagram(
            scenario, meshcat, sliders=interactive, record_energy=record_energy
        )
    simulator = Simulator(built.diagram)
    context = simulator.get_context()
    if built.visualizer is not None and html is not None:
        built.visualizer.StartRecording()
    stop_button = "Stop simulation"
    if interactive:
        meshcat.AddButton(stop_button)
        simulator.set_target_realtime_rate(1.0)
    simulator.Initialize()
    # The control loop's holds start from the controller's first output.
    initialize_holds(built, context)
    if interactive:
        replay.set_camera_for_scene(meshcat, built, scenario)
    if on_meshcat is not None and meshcat is not None:
        on_meshcat(meshcat)
    bar = SimulationBar(
        scenario.duration, enabled=progress and not interactive, desc=name
    )
    start = time.perf_counter()
    step = 0.05 if interactive else max(scenario.duration / 100, 0.01)
    t = 0.0
    try:
        while t < scenario.duration - 1e-12:
            if interactive and meshcat.GetButtonClicks(stop_button) > 0:
                break
            t = min(t + step, scenario.duration)
            advance_to(simulator, built, t)
            bar.advance_to(t)
    finally:
        bar.close()
    wall = time.perf_counter() - start
    if interactive:
        meshcat.DeleteButton(stop_button)
        built.diagram.GetSubsystemByName("synergy_sliders").remove_sliders()
        scenario = dataclasses.replace(scenario, duration=context.get_time())
    logs = built.logs(context)
    result_metrics = compute_metrics(name, scenario, built, logs, wall)
    result = RunResult(scenario, built, logs, result_metrics, wall, context)
    write_outputs(result, meshcat, name=name, html=html, plots=plots, metrics=metrics)
    return result


def write_outputs(
    result: RunResult, meshcat, *, name: str, html=None, plots=None, metrics=None
) -> None:
    """Writes the run's requested outputs, each whole (drake_synergy.outputs:
    inside a command they stay temporary files, and a new plots folder a
    temporary folder, until the command renames them all together)."""
    built, scenario = result.built, result.scenario
    if built.visualizer is not None and html is not None:
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()
        replay.set_camera_for_scene(meshcat, built, scenario)
        replay.export_html(meshcat, html)
    if plots is not None:
        folder = outputs.staged_folder(plots)
        plotting.write_plots(folder, scenario, built, result.logs, name=name)
    if metrics is not None:
        text = json.dumps(result.metrics, indent=2) + "\n"
        outputs.write_atomically(metrics, text)
