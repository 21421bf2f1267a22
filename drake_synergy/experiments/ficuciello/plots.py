"""Ficuciello et al.'s figures from Table II runs (matplotlib, Agg; the grasp
pictures rendered from the replays in headless Chromium).

* Fig. 7 (fig7_sigma_cylinder.png): σ(t) of the cylinder grasp under both
  laws, each motor's freeze time marked (m_k, the motors named under it),
  and under each σ(t) the force-closure cost V(t) (v_trace): the
  controller's own V, Table II's measured V* and the pads model's V*;
* Figs. 9-11 (fig9_11_<grasp>.png): the two final grasps of each grasp
  side by side, centroid left, centroid + gradient right, rendered from
  the replays with the camera on the contacts, the contact forces' green
  arrows explained under them;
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


# Motors freezing closer together than this share of the time axis share
# one label ("m2,4").
_SAME_FREEZE = 0.015
# A label's width on the time axis: per character, and its margin (shares of
# the axis at the figure's 6 pt labels, generous so that rows never touch).
_LABEL_CHAR, _LABEL_MARGIN = 0.009, 0.01


def freeze_labels(freezes, span: float) -> list[tuple[float, str, int]]:
    """Fig. 7's freeze labels: ``freezes`` [(time, motor index from 0)] →
    [(time, "m2,4", row)]. Motors freezing at nearly the same time share a
    label; a label that would overlap one already placed goes a row lower,
    so none overlaps another."""
    groups: list[list] = []
    for when, motor in sorted(freezes):
        if groups and when - groups[-1][0] <= _SAME_FREEZE * span:
            groups[-1][1].append(motor)
        else:
            groups.append([when, [motor]])
    placed: list[tuple[float, str, int]] = []
    for when, motors in groups:
        text = "m" + ",".join(str(m + 1) for m in sorted(motors))
        row = 0
        while any(
            r == row and abs(when - t) < _half_width(text, span) + _half_width(x, span)
            for t, x, r in placed
        ):
            row += 1
        placed.append((when, text, row))
    return placed


def _half_width(text: str, span: float) -> float:
    return 0.5 * (len(text) * _LABEL_CHAR + _LABEL_MARGIN) * span


def _motor_key(motors) -> str:
    """What the labels' numbers stand for: "m1 thumb opposition, ..." for the
    ``motors`` (indices from 0) that froze."""
    from drake_synergy.hands import models

    names = models.hand_spec("schunk_s5fh").motor_names
    return ", ".join(f"m{m + 1} {names[m].replace('_', ' ')}" for m in sorted(motors))


def write_sigma_plot(path: Path, runs: dict, grasp: str = "cylinder") -> Path:
    """Fig. 7: runs {law: {"sigma": (t, σ), "frozen": (t, mask)}} of one
    grasp; σ_k(t) per law, one panel each, each motor's freeze time a dotted
    line labelled with the motor (m_k: motor k, named under the figure) on
    its law's panel; labels of close freezes are merged or stacked."""
    import textwrap

    laws = [law for law in LAW_LABELS if law in runs]
    with_v = all("v" in runs[law] for law in laws)
    plt, figure, all_axes = new_figure(len(laws) * (2 if with_v else 1))
    axes = all_axes[::2] if with_v else all_axes
    frozen_motors = set()
    if with_v:
        for axis, law in zip(all_axes[1::2], laws, strict=True):
            _v_panel(axis, runs[law]["v"], law)
    for axis, law in zip(axes, laws, strict=True):
        t, sigma = runs[law]["sigma"]
        t_frozen, frozen = runs[law]["frozen"]
        for k in range(sigma.shape[1]):
            axis.plot(t, sigma[:, k], label=f"σ{k + 1}")
        freezes = [
            (float(t_frozen[int(np.argmax(column > 0.5))]), motor)
            for motor, column in enumerate(frozen.T)
            if column.any()
        ]
        frozen_motors.update(motor for _, motor in freezes)
        for when, _ in freezes:
            axis.axvline(when, color="0.5", lw=0.7, ls=":")
        span = float(t[-1] - t[0]) or 1.0
        for when, text, row in freeze_labels(freezes, span):
            axis.text(
                when,
                0.97 - 0.11 * row,
                text,
                transform=axis.get_xaxis_transform(),
                fontsize=6,
                ha="center",
                va="top",
                bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none"},
            )
        axis.set_ylabel("σ (rad)")
        axis.set_title(f"{LAW_LABELS[law]}: motor freeze times dotted", fontsize=9)
        axis.legend(fontsize=7, loc="lower right")
        axis.grid(alpha=0.3)
    all_axes[-1].set_xlabel("time (s)")
    title = f"Fig. 7: synergy coordinates σ(t), {grasp} grasp"
    figure.suptitle(title, fontsize=10)
    key = "m_k: the time motor k froze (its current reached its threshold)"
    if frozen_motors:
        key += "; " + _motor_key(frozen_motors)
    lines = textwrap.wrap(key, width=130)
    figure.text(0.01, 0.005, "\n".join(lines), fontsize=6.5, va="bottom")
    layout = (0, 0.035 * len(lines), 1, 1)  # the key below the axes
    return save_figure(plt, figure, path, metadata={"Title": title}, rect=layout)


# Fig. 7's V(t) curves: (v_trace key, label, style).
_V_CURVES = (
    ("controller", "the controller's V (its model, each refresh)", "-", "C3"),
    ("measured", "Table II's V* (object model, closest points)", "--", "C0"),
    ("pads", "V* of the pads model (proprioceptive)", ":", "C2"),
)


def _v_panel(axis, traces: dict, law: str) -> None:
    """One law's V(t) on a log axis (v_trace.v_traces' curves; the
    controller's is absent under the centroid law, which computes none)."""
    for key, label, style, color in _V_CURVES:
        t, v = traces[key]
        v = np.asarray(v, dtype=float)
        keep = np.isfinite(v) & (v > 0)
        if keep.any():
            axis.plot(
                np.asarray(t)[keep], v[keep], style, color=color, lw=1.0, label=label
            )
    axis.set_yscale("log")
    axis.set_ylabel("V (1/N²)")
    axis.set_title(f"{LAW_LABELS[law]}: force-closure cost V(t)", fontsize=9)
    axis.legend(fontsize=6, loc="upper right")
    axis.grid(alpha=0.3)


# The legend strip under Figs. 9-11: what the replays' green marks are.
CONTACT_LEGEND = (
    "green: the contact forces, Drake's ContactVisualizer (a double-sided "
    "arrow at each point contact, 1 cm per N)"
)
_LEGEND_STRIP = 20


def write_grasp_pictures(path: Path, pages: dict, title: str) -> Path:
    """Figs. 9-11: pages {law: replay HTML}; the final frames side by side
    (centroid left, gradient right) under a caption strip, above a legend
    strip (CONTACT_LEGEND, with a green swatch)."""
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
    canvas = Image.new("RGB", (width, height + _LEGEND_STRIP), "white")
    draw = ImageDraw.Draw(canvas)
    x = 0
    for law, image in zip(LAW_LABELS, images, strict=True):
        canvas.paste(image, (x, 24))
        draw.text((x + 8, 6), f"{title}: {LAW_LABELS[law]}", fill="black")
        x += image.width
    # The swatch in the ContactVisualizer's own point-contact green.
    draw.rectangle((8, height + 5, 26, height + 14), fill=(0, 255, 0))
    draw.text((32, height + 4), CONTACT_LEGEND, fill="black")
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
