"""Ficuciello et al.'s figures from Table II runs (matplotlib, Agg; the grasp
pictures rendered from the replays in headless Chromium).

* Fig. 7 (fig7_sigma_cylinder.png): σ(t) of the cylinder grasp under both
  laws, each motor's freeze time marked;
* Figs. 9-11 (fig9_11_<grasp>.png): the two final grasps of each grasp
  side by side, centroid left, centroid + gradient right, rendered from
  the replays with the camera on the contacts;
* Fig. 12 (fig12_one_preshape.png): one pre-shape (the cylinder's), four
  objects of different shape and size, both laws: V* and held per object.
"""

from __future__ import annotations

import io
import tempfile
from pathlib import Path

import numpy as np

from drake_synergy import replay
from drake_synergy.figures import new_figure, save_figure

LAW_LABELS = {"centroid": "centroid", "centroid_quality": "centroid + gradient"}


def write_sigma_plot(path: Path, runs: dict, grasp: str = "cylinder") -> Path:
    """Fig. 7: runs {law: {"sigma": (t, σ), "frozen": (t, mask)}} of one
    grasp; σ_k(t) per law, one panel each, each motor's freeze time a dotted
    line labelled with the motor on its law's panel."""
    laws = [law for law in LAW_LABELS if law in runs]
    plt, figure, axes = new_figure(len(laws))
    for axis, law in zip(axes, laws, strict=True):
        t, sigma = runs[law]["sigma"]
        t_frozen, frozen = runs[law]["frozen"]
        for k in range(sigma.shape[1]):
            axis.plot(t, sigma[:, k], label=f"σ{k + 1}")
        low, high = axis.get_ylim()
        for motor, column in enumerate(frozen.T):
            if column.any():
                when = t_frozen[int(np.argmax(column > 0.5))]
                axis.axvline(when, color="0.5", lw=0.7, ls=":")
                axis.text(when, high, f"m{motor + 1}", fontsize=6, ha="center")
        axis.set_ylabel("σ (rad)")
        axis.set_title(f"{LAW_LABELS[law]}: freeze times dotted", fontsize=9)
        axis.legend(fontsize=7, loc="lower right")
        axis.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    title = f"Fig. 7: synergy coordinates σ(t), {grasp} grasp"
    figure.suptitle(title, fontsize=10)
    return save_figure(plt, figure, path, metadata={"Title": title})


def write_grasp_pictures(path: Path, pages: dict, title: str) -> Path:
    """Figs. 9-11: pages {law: replay HTML}; the final frames side by side
    (centroid left, gradient right)."""
    from PIL import Image, ImageDraw

    from drake_synergy.replay_render import render_replay

    images = []
    with tempfile.TemporaryDirectory(prefix="fig9_11") as folder:
        for law in LAW_LABELS:
            png = Path(folder) / f"{law}.png"
            render_replay(pages[law], png)
            images.append(Image.open(png).convert("RGB"))
    width = sum(image.width for image in images)
    height = max(image.height for image in images) + 24
    canvas = Image.new("RGB", (width, height), "white")
    draw = ImageDraw.Draw(canvas)
    x = 0
    for law, image in zip(LAW_LABELS, images, strict=True):
        canvas.paste(image, (x, 24))
        draw.text((x + 8, 6), f"{title}: {LAW_LABELS[law]}", fill="black")
        x += image.width
    buffer = io.BytesIO()
    canvas.save(buffer, format="PNG")
    return replay.write_atomically(path, buffer.getvalue())


def write_one_preshape_plot(path: Path, rows: list[dict]) -> Path:
    """Fig. 12: rows with "object" (a label), "law", "v_star", "held"; V*
    per object and law (log scale), held marked over the bar."""
    objects = list(dict.fromkeys(r["object"] for r in rows))
    plt, figure, axes = new_figure(1)
    axis = axes[0]
    width = 0.38
    for j, law in enumerate(LAW_LABELS):
        values, held = [], []
        for name in objects:
            row = next(r for r in rows if r["object"] == name and r["law"] == law)
            values.append(row["v_star"] if row["v_star"] else np.nan)
            held.append(row["held"])
        x = np.arange(len(objects)) + (j - 0.5) * width
        axis.bar(x, values, width, label=LAW_LABELS[law])
        for xi, value, h in zip(x, values, held, strict=True):
            axis.text(xi, value, "held" if h else "dropped", ha="center", fontsize=7)
    axis.set_yscale("log")
    axis.set_xticks(np.arange(len(objects)), objects, fontsize=8)
    axis.set_ylabel("V* (SynGrasp-style, w = 0)")
    axis.set_title("one pre-shape (cylinder_normal_r20mm), four objects", fontsize=9)
    axis.legend(fontsize=8)
    axis.grid(alpha=0.3, axis="y")
    return save_figure(plt, figure, path)
