"""Running a scenario: simulation with an optional replay, metrics, plots.

``run_scenario(scenario, html=..., plots=..., metrics=...)`` is what
``drake-synergy run`` does; tests and trials call it directly.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_synergy import replay
from drake_synergy.experiments.salvietti import plots as plotting
from drake_synergy.experiments.salvietti.diagram import (
    BuiltDiagram,
    make_diagram,
    object_positions_in_palm,
)
from drake_synergy.experiments.salvietti.scenarios import Scenario, Sipc
from drake_synergy.progress import SimulationBar

# Documented fields of the metrics JSON (name: meaning).
METRIC_FIELDS = {
    "scenario": "name of the scenario",
    "object_held": "after release the object centre never strayed more than "
    "held_tolerance from its intended motion (the desired s-IPC frame's; none "
    "for the other controllers), palm frame, and >= 2 fingers touch it at the "
    "end (bool)",
    "max_object_displacement_m": "largest distance of the object centre from its "
    "release position, in the palm frame, after release (m)",
    "tracking_rms_m": "RMS distance between the desired s-IPC frame's motion and the "
    "object's motion after release (m); null without an s-IPC",
    "min_contacts": "fewest fingers touching the object at once after release",
    "max_contact_force_n": "largest contact force of one finger on the object "
    "(N), over the logged samples (scenario log_period)",
    "real_time_factor": "simulated time / wall time of the simulation",
    "sim_time_s": "simulated duration (s)",
    "nan_count": "non-finite values in the logged states",
}
# A finger counts as touching above this force (N).
CONTACT_THRESHOLD_N = 0.05


@dataclasses.dataclass
class RunResult:
    scenario: Scenario
    built: BuiltDiagram
    logs: dict  # name -> (times (k,), data (k, n))
    metrics: dict
    wall_time_s: float


def compute_metrics(
    name: str, scenario: Scenario, built: BuiltDiagram, logs: dict, wall_time: float
) -> dict:
    """The metrics of METRIC_FIELDS from a run's logs."""
    times, p_P = object_positions_in_palm(built, logs)
    release = max(scenario.support_release_time, 0.0)
    after = times >= release
    if not after.any():
        after = times >= times[-1]
    i0 = int(np.argmax(after))
    displacement = np.linalg.norm(p_P[after] - p_P[i0], axis=1)
    max_displacement = float(displacement.max())
    # The object's motion the scenario intends after release: the desired
    # s-IPC frame's (a manipulation), none for the other controllers.
    intended = np.zeros_like(p_P[after])
    tracking = None
    if isinstance(scenario.controller, Sipc) and "X_WO_desired" in logs:
        _, desired = logs["X_WO_desired"]
        X_PW = built.X_WP.inverse()
        d_P = (X_PW.rotation().matrix() @ desired[:, :3].T).T
        intended = d_P[after] - d_P[i0]
    deviation = np.linalg.norm((p_P[after] - p_P[i0]) - intended, axis=1)
    if isinstance(scenario.controller, Sipc) and "X_WO_desired" in logs:
        tracking = float(np.sqrt(np.mean(deviation**2)))
    # Held: the object never strays from its intended motion by more than
    # the tolerance.
    slip = float(deviation.max())
    _, forces = logs["finger_forces"]
    touching = (forces[after] > CONTACT_THRESHOLD_N).sum(axis=1)
    nan_count = int(sum(np.count_nonzero(~np.isfinite(d)) for _, d in logs.values()))
    return {
        "scenario": name,
        "object_held": bool(slip < scenario.held_tolerance)
        and int(touching[-1]) >= 2
        and nan_count == 0,
        "max_object_displacement_m": max_displacement,
        "tracking_rms_m": tracking,
        "min_contacts": int(touching.min()),
        "max_contact_force_n": float(forces.max()),
        "real_time_factor": float(scenario.duration / wall_time),
        "sim_time_s": float(scenario.duration),
        "nan_count": nan_count,
    }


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
