"""The Salvietti et al. figures from a run's logs (PNG, matplotlib's Agg backend),
numbered as in the paper:

* a grasp (only synergy 1 moves) writes fig6.png, Fig. 6 (a) synergy
  activations, (b) forces on the s-IPC object, (c) connection forces,
  (d) contact forces;
* a manipulation (a further synergy moves) writes fig7.png, Fig. 7 (a)
  synergy activations, (b) forces on the s-IPC object, (c) contact forces,
  (d) desired (s-IPC frame) vs actual object trajectory, in the palm frame.

Without an s-IPC (the eq. (5) baseline) the s-IPC panels are left out. Each
figure is titled with the scenario's name, the support release is a labelled
line, and legends sit beside the panels, off the curves. The PNG's metadata
holds the title and the panel titles.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_synergy.experiments.salvietti.diagram import object_positions_in_palm
from drake_synergy.figures import new_figure, save_figure

# A synergy other than the first counts as moving above this activation.
_MOVING = 1e-9


def is_manipulation(logs: dict) -> bool:
    """Whether a synergy beyond the first moves (Fig. 7) or not (Fig. 6)."""
    _, z = logs["z"]
    return z.shape[1] > 1 and bool(np.abs(z[:, 1:] - z[0, 1:]).max() > _MOVING)


def _legend(axis, figure):
    """A legend beside the panel, clear of the curves; with a twin axis (the
    same place in the figure) its curves too, beside the twin's labels."""
    handles, labels = axis.get_legend_handles_labels()
    twins = [
        other
        for other in figure.axes
        if other is not axis
        and other.get_position().bounds == axis.get_position().bounds
    ]
    for twin in twins:
        more = twin.get_legend_handles_labels()
        handles, labels = handles + more[0], labels + more[1]
    offset = 1.13 if twins else 1.01
    axis.legend(
        handles, labels, loc="upper left", bbox_to_anchor=(offset, 1.0), fontsize=8
    )


def _synergies(axis, logs):
    t, z = logs["z"]
    for k in range(z.shape[1]):
        axis.plot(t, z[:, k], label=f"z{k + 1}")
    axis.set_ylabel("activation (rad)")
    return "synergy activations"


def _object_force(axis, logs, built):
    t, wrench = logs["object_wrench"]
    R_PW = built.X_WP.inverse().rotation().matrix()
    force_P = wrench[:, 3:] @ R_PW.T
    for k, name in enumerate("xyz"):
        axis.plot(t, force_P[:, k], label=f"f_{name}")
    axis.set_ylabel("force (N)")
    return "forces on the s-IPC object (palm frame)"


def _connection_forces(axis, logs, built):
    t, connection = logs["connection_forces"]
    for k, finger in enumerate(built.spec.fingers):
        axis.plot(t, connection[:, k], label=finger)
    axis.set_ylabel("force (N)")
    _radius_and_rest_lengths(axis.twinx(), built, logs)
    return (
        "connection forces K_i (|x_i - x_O| - l_i), with eq. (11): radius, rest lengths"
    )


def _contact_forces(axis, logs, built):
    t, forces = logs["finger_normal_forces"]
    for k, finger in enumerate(built.spec.fingers):
        axis.plot(t, forces[:, k], label=finger)
    axis.set_ylabel("force (N)")
    return "normal contact forces on the object"


def _trajectory(axis, logs, built):
    t_obj, p_P = object_positions_in_palm(built, logs)
    t_des, desired = logs["X_WO_desired"]
    X_PW = built.X_WP.inverse()
    d_P = (X_PW.rotation().matrix() @ desired[:, :3].T).T + X_PW.translation()
    for k, name in enumerate("xyz"):
        (line,) = axis.plot(t_obj, 1e3 * (p_P[:, k] - p_P[0, k]), label=f"{name}")
        axis.plot(
            t_des,
            1e3 * (d_P[:, k] - d_P[0, k]),
            ls="--",
            color=line.get_color(),
            label=f"{name} desired",
        )
    axis.set_ylabel("motion (mm)")
    return "object (solid) vs desired s-IPC frame (dashed), palm frame"


def write_plots(
    folder: Path, scenario, built, logs: dict, name: str = "scenario"
) -> list[Path]:
    """Writes the paper's figure for the run (fig6.png for a grasp,
    fig7.png for a manipulation) into ``folder``; returns the paths."""
    has_sipc = "object_wrench" in logs
    manipulation = is_manipulation(logs)
    if manipulation:
        number, file_name = 7, "fig7.png"
        panels = [_synergies, _object_force, _contact_forces, _trajectory]
        task = "manipulation"
    else:
        number, file_name = 6, "fig6.png"
        panels = [_synergies, _object_force, _connection_forces, _contact_forces]
        task = "grasp"
    if not has_sipc:
        panels = [p for p in panels if p in (_synergies, _contact_forces)]
    plt, figure, axes = new_figure(len(panels))
    titles = []
    release = scenario.support_release_time
    letters = "abcd"[: len(panels)]
    for letter, axis, panel in zip(letters, axes, panels, strict=True):
        if panel is _synergies:
            text = panel(axis, logs)
        else:
            text = panel(axis, logs, built)
        title = f"({letter}) {text}"
        axis.set_title(title, fontsize=9, loc="left")
        titles.append(title)
        if release >= 0:
            axis.axvline(release, color="0.5", lw=0.8, ls=":", label="support released")
        axis.grid(alpha=0.3)
        _legend(axis, figure)
    axes[-1].set_xlabel("time (s)")
    controller = "s-IPC" if has_sipc else "eq. (5) joint mapping, no s-IPC"
    title = f"Fig. {number}: {name} — {task}, {controller}"
    figure.suptitle(title, fontsize=10)
    metadata = {"Title": title, "Description": "; ".join(titles)}
    return [save_figure(plt, figure, Path(folder) / file_name, metadata=metadata)]


def _radius_and_rest_lengths(axis, built, logs) -> None:
    """Eq. (11) beside the connection forces: the change of the human
    sphere's radius that drives them (r_h0 ρ, ρ the integral of eq. (3)'s
    ṙ_h / r_h) and of each rest length (mm)."""
    t_ref, integrals = logs["sphere_integrals"]
    _, sphere = logs["sphere"]
    axis.plot(
        t_ref,
        1e3 * sphere[0, 3] * integrals[:, 3],
        "k",
        lw=2.5,
        alpha=0.5,
        label="human radius r_h0 ρ",
    )
    t_l, lengths = logs["rest_lengths"]
    for k, finger in enumerate(built.spec.fingers):
        axis.plot(
            t_l,
            1e3 * (lengths[:, k] - lengths[0, k]),
            ls=":",
            color=f"C{k}",
            label=f"rest length {finger}",
        )
    axis.set_ylabel("change (mm)")
