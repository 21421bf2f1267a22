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

from drake_synergy import replay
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
) -> RunResult:
    """Simulates ``scenario``; writes the requested outputs atomically.

    Output paths are checked before any work: a bad path raises ValueError
    and nothing is simulated or written.

    With ``interactive``, Meshcat sliders drive the synergies instead of the
    profile (SynergySliders) and the run goes at real time until the
    Meshcat button "Stop simulation" is pressed or ``scenario.duration``
    is reached; the metrics cover the simulated part. ``on_meshcat(meshcat)``
    is called once the scene is up (e.g. to print its URL).
    """
    if html is not None:
        replay.check_writable(html, "--html")
    if metrics is not None:
        replay.check_writable(metrics, "--metrics")
    if plots is not None:
        plots = Path(plots)
        if plots.exists() and not plots.is_dir():
            raise ValueError(f"--plots must be a folder, got the file {plots}")
        # An existing folder must be writable; a new one needs its parent.
        replay.check_writable(
            plots / "fig6.png" if plots.exists() else plots, "--plots"
        )
    wants_meshcat = html is not None or interactive
    meshcat = replay.make_meshcat(host) if wants_meshcat else None
    built = make_diagram(scenario, meshcat, sliders=interactive)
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
            simulator.AdvanceTo(t)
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
    if built.visualizer is not None and html is not None:
        built.visualizer.StopRecording()
        built.visualizer.PublishRecording()
        replay.set_camera_for_scene(meshcat, built, scenario)
        replay.export_html(meshcat, html)
    if plots is not None:
        plots.mkdir(parents=True, exist_ok=True)
        plotting.write_plots(plots, scenario, built, logs, name=name)
    if metrics is not None:
        replay.write_atomically(metrics, json.dumps(result_metrics, indent=2) + "\n")
    return RunResult(scenario, built, logs, result_metrics, wall)
