"""The Salvietti et al. figures from a run's logs (PNG, matplotlib's Agg backend)."""

from __future__ import annotations

from pathlib import Path

from drake_synergy.experiments.salvietti.diagram import object_positions_in_palm
from drake_synergy.figures import new_figure, save_figure


def write_plots(folder: Path, scenario, built, logs: dict) -> list[Path]:
    """fig6.png (synergies, s-IPC object forces, the connection forces with
    the human sphere's radius and the rest lengths of eq. (11) on a twin
    axis, normal contact forces) and, with an s-IPC, fig7.png (desired vs
    actual object motion)."""

    folder = Path(folder)
    written = []
    has_sipc = "object_wrench" in logs
    plt, figure, axes = new_figure(4 if has_sipc else 2)
    t, z = logs["z"]
    for k in range(z.shape[1]):
        axes[0].plot(t, z[:, k], label=f"z{k + 1}")
    axes[0].set_ylabel("synergy activation (rad)")
    axes[0].legend(loc="upper right", fontsize=8)
    row = 1
    if has_sipc:
        t, wrench = logs["object_wrench"]
        for k, axis in enumerate("xyz"):
            axes[row].plot(t, wrench[:, 3 + k], label=f"f_{axis}")
        axes[row].set_ylabel("force on s-IPC object (N)")
        axes[row].legend(loc="upper right", fontsize=8)
        row += 1
        t, connection = logs["connection_forces"]
        for k, finger in enumerate(built.spec.fingers):
            axes[row].plot(t, connection[:, k], label=finger)
        axes[row].set_ylabel("connection force (N)")
        axes[row].legend(loc="upper left", fontsize=8)
        _radius_and_rest_lengths(axes[row].twinx(), built, logs)
        row += 1
    t, forces = logs["finger_normal_forces"]
    for k, finger in enumerate(built.spec.fingers):
        axes[row].plot(t, forces[:, k], label=finger)
    axes[row].set_ylabel("normal contact force (N)")
    axes[row].set_xlabel("time (s)")
    axes[row].legend(loc="upper right", fontsize=8)
    for axis in axes:
        axis.axvline(scenario.support_release_time, color="0.6", lw=0.8, ls="--")
        axis.grid(alpha=0.3)
    written.append(save_figure(plt, figure, folder / "fig6.png"))
    if has_sipc:
        plt, figure, axes = new_figure(3)
        t_obj, p_P = object_positions_in_palm(built, logs)
        t_des, desired = logs["X_WO_desired"]
        X_PW = built.X_WP.inverse()
        d_P = (X_PW.rotation().matrix() @ desired[:, :3].T).T + X_PW.translation()
        for k, axis in enumerate("xyz"):
            axes[k].plot(
                t_des, 1e3 * (d_P[:, k] - d_P[0, k]), label="desired (s-IPC frame)"
            )
            axes[k].plot(t_obj, 1e3 * (p_P[:, k] - p_P[0, k]), label="object")
            axes[k].set_ylabel(f"{axis} motion (mm)")
            axes[k].grid(alpha=0.3)
        axes[0].legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("time (s)")
        written.append(save_figure(plt, figure, folder / "fig7.png"))
    return written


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
    axis.legend(loc="lower right", fontsize=7)
