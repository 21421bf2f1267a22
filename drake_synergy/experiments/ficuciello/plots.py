"""Ficuciello et al.'s figures from Table II runs (matplotlib, Agg).

Fig. 7: the synergy coordinates sigma(t) of each run.
"""

from __future__ import annotations

from pathlib import Path

from drake_synergy.figures import new_figure, save_figure


def write_sigma_plots(folder: Path, runs: dict) -> list[Path]:
    """sigma_<grasp>.png: σ(t) of each grasp under both laws (Ficuciello et
    al., Fig. 7)."""
    written = []
    for grasp in sorted({name for name, _ in runs}):
        plt, figure, axes = new_figure(1)
        for (name, law), result in runs.items():
            if name != grasp:
                continue
            t, sigma = result.logs["sigma"]
            style = "-" if law == "centroid_quality" else "--"
            for k in range(sigma.shape[1]):
                axes[0].plot(t, sigma[:, k], style, label=f"σ{k + 1} ({law})")
        axes[0].axvline(
            result.scenario.support_release_time,
            color="0.5",
            lw=0.8,
            ls=":",
            label="stand removed",
        )
        axes[0].set_xlabel("time (s)")
        axes[0].set_ylabel("synergy coefficient (rad)")
        title = f"Fig. 7: synergy coordinates σ(t), {grasp} grasp"
        axes[0].set_title(f"{title}\n(solid: centroid_quality, dashed: centroid)")
        axes[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        axes[0].grid(alpha=0.3)
        path = folder / f"sigma_{grasp}.png"
        written.append(save_figure(plt, figure, path, metadata={"Title": title}))
    return written
