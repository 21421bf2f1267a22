"""Reproduces Table II of "Synergy-based Control of Underactuated
Anthropomorphic Hands" (Ficuciello et al.) on the simulated SCHUNK S5FH:
every grasp scenario of diagrams/s5fh.scenarios.yaml closed with the
centroid correction alone and with the quality gradient added; prints V* of
the final grasp, whether it held, and the grasp-shape measures (contact
triangle area of the tripodal grasp, centre-to-thumb-index-line distance of
the bipodal one).

--json writes {"rows": [...]}, one row per run with the fields of ROW_FIELDS
and the run's other metrics; --plots the sigma(t) plots of Fig. 7
(sigma_<scenario>.png); --html one replay per grasp and law."""

from __future__ import annotations

import argparse
import json
import textwrap
import time
from pathlib import Path

import numpy as np

from drake_synergy import progress, replay
from drake_synergy.experiments.ficuciello import grasp_run, scenarios
from drake_synergy.hands import models

# The documented fields of every JSON row (with their types); each row
# also carries the run's other metrics (measurement.grasp_metrics).
ROW_FIELDS = {
    "scenario": "str: the scenario name",
    "trial": "int: 0 nominal, > 0 perturbed stand position",
    "grasp": "str: the grasp type",
    "law": "str: centroid | centroid_quality",
    "v_star": "float | null: V* at the final contacts (null: < 2 contacts)",
    "held": "bool: moved < held_tolerance after the release, >= 2 fingers on",
    "contact_polygon_area_m2": "float | null: tripodal contact triangle (m^2)",
    "center_to_thumb_index_line_m": "float | null: bipodal line distance (m)",
}
# Where the replay's camera looks from, in the palm frame: the thumb side,
# towards the fingertips, from the flexion side (below a palm facing down).
_CAMERA_DIRECTION_P = (1.0, 0.45, 0.7)
# Palm-frame corners of the box the camera frames (the hand, m).
_HAND_BOX_P = ((-0.05, 0.03, 0.0), (0.08, 0.2, 0.08))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", help="write the rows as JSON to this file")
    parser.add_argument(
        "--plots", help="write sigma(t) plots (Fig. 7) into this folder"
    )
    parser.add_argument("--html", help="write one replay per run into this folder")
    parser.add_argument(
        "--grasps",
        nargs="+",
        metavar="SCENARIO",
        help="grasp scenarios to run (default: all of the scenario file)",
    )
    parser.add_argument(
        "--scenarios",
        metavar="FILE.yaml",
        help="a grasp scenario file of your own (fields: S5fhGraspScenario of "
        "drake_synergy/experiments/ficuciello/scenarios.py; default "
        "diagrams/s5fh.scenarios.yaml)",
    )
    parser.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar (there is none either when stderr is no terminal)",
    )
    parser.add_argument(
        "--trials",
        type=int,
        default=1,
        help="runs per grasp and law: the nominal stand position, then "
        "positions perturbed by up to --jitter along each palm axis (the same "
        "perturbations for both laws); prints medians when > 1",
    )
    parser.add_argument(
        "--jitter",
        type=float,
        default=0.001,
        help="largest perturbation of the stand position per axis (m)",
    )
    parser.add_argument(
        "--laws",
        nargs="+",
        metavar="LAW",
        help=f"control laws to run (default: both, {' '.join(scenarios.LAWS)})",
    )


def _format(value, fmt):
    """format(value, fmt), or "-" of the same width for None."""
    if value is None:
        return "-".rjust(int(fmt.split(".")[0]))
    return format(value, fmt)


# The fingers of the tripodal contact triangle.
_TRIPOD = ("thumb", "index", "middle")
# Printed under the table: what every column means.
LEGEND = (
    "V*: force-closure cost min_y V at the final contacts (1/N^2; smaller is "
    "better; - with < 2 contacts). regime: feasible = every contact force "
    "within [f_min, f_max] and its friction cone and the weight balanced "
    "(V* = sum 1/(2 sigma^2)), else infeasible (V* from the quadratic "
    "penalty or an unbalanced load). held: moved < held_tolerance "
    "after the release, >= 2 fingers on. area: tripodal thumb-index-middle "
    "contact triangle (mm^2; – when one of them does not touch). line: "
    "bipodal object centre to thumb-index contact line (mm)."
)


def _area_mm2(row: dict) -> str:
    """The tripod area column: "–" when a tripod finger does not touch."""
    area = row["contact_polygon_area_m2"]
    fingers = row.get("fingers_in_contact", [])
    if area is None:
        return _format(None, "9.1f")
    if not all(f in fingers for f in _TRIPOD):
        return "–".rjust(9)
    return format(area * 1e6, "9.1f")


def _in_hand_order(row: dict) -> list[str]:
    """The row's fingers in contact, thumb first."""
    order = models.hand_spec(scenarios.HAND_NAME).fingers
    return sorted(row.get("fingers_in_contact", []), key=order.index)


def print_table(rows: list[dict]) -> None:
    """Table II: one line per grasp and law (V* and its regime, held, the
    fingers in contact, area mm², line mm), then the legend."""
    fingers = [",".join(_in_hand_order(row)) or "-" for row in rows]
    width = max([len("fingers in contact"), *map(len, fingers)])
    header = (
        f"{'grasp':22s} {'law':17s} {'V* (1/N^2)':>10s} {'regime':10s} "
        f"{'held':>5s} {'fingers in contact':{width}s} "
        f"{'area mm2':>9s} {'line mm':>8s}"
    )
    print(header)
    print("-" * len(header))
    for row, touching in zip(rows, fingers, strict=True):
        line = row["center_to_thumb_index_line_m"]
        regime = "feasible" if row.get("feasible") else "infeasible"
        if row["v_star"] is None:
            regime = "-"
        print(
            f"{row['scenario']:22s} {row['law']:17s} "
            f"{_format(row['v_star'], '10.3g')} {regime:10s} "
            f"{str(row['held']):>5s} {touching:{width}s} "
            f"{_area_mm2(row)} "
            f"{_format(None if line is None else line * 1e3, '8.2f')}"
        )
    print(textwrap.fill(LEGEND, width=max(len(header), 72)))


def _check_folder(folder, field):
    if folder and not Path(folder).is_dir():
        replay.check_writable(folder, field)


def _set_camera(meshcat, scenario, result):
    X_WP = scenario.X_WP.GetDeterministicValue()
    p_PO = np.asarray(result.metrics["stand_position_in_palm_m"])
    points = [X_WP @ np.asarray(p) for p in (*_HAND_BOX_P, p_PO)]
    direction = X_WP.rotation() @ np.asarray(_CAMERA_DIRECTION_P)
    replay.set_camera_to_fit(meshcat, np.array(points), direction=direction)


def trial_offsets(trials: int, jitter: float) -> list[np.ndarray]:
    """Stand-position offsets (m, palm frame): zero for trial 0, then
    uniform in [-jitter, jitter]^3, seeded by the trial number."""
    return [
        np.zeros(3)
        if trial == 0
        else np.random.default_rng(trial).uniform(-jitter, jitter, 3)
        for trial in range(trials)
    ]


def print_summary(rows: list[dict]) -> None:
    """Per grasp and law over the trials: median V*, runs held, and per
    grasp the median of the trials' V* ratios centroid / centroid_quality."""
    print(f"{'grasp':22s} {'law':17s} {'median V*':>10s} {'held':>7s} {'ratio':>9s}")
    by_key = {}
    for row in rows:
        by_key.setdefault((row["scenario"], row["law"]), []).append(row)
    for (name, law), group in by_key.items():
        values = [r["v_star"] for r in group if r["v_star"] is not None]
        median = float(np.median(values)) if values else None
        held = sum(r["held"] for r in group)
        ratio = None
        if law == "centroid_quality" and (name, "centroid") in by_key:
            pairs = zip(by_key[(name, "centroid")], group, strict=True)
            ratios = [
                a["v_star"] / b["v_star"]
                for a, b in pairs
                if a["v_star"] and b["v_star"]
            ]
            ratio = float(np.median(ratios)) if ratios else None
        print(
            f"{name:22s} {law:17s} {_format(median, '10.3g')} "
            f"{held:>3d}/{len(group):<3d} {_format(ratio, '9.3g')}"
        )


def run(args: argparse.Namespace) -> int:
    path = args.scenarios
    names = args.grasps or scenarios.scenario_names(path)
    laws = args.laws or list(scenarios.LAWS)
    # Every input is checked before the first simulation.
    for law in laws:
        if law not in scenarios.LAWS:
            raise ValueError(
                f"--laws must name laws of {list(scenarios.LAWS)}, got {law!r}"
            )
    for name in names:
        scenarios.load_grasp_scenario(name, path=path)
    if args.trials < 1:
        raise ValueError(f"--trials must be >= 1, got {args.trials}")
    if not 0 <= args.jitter <= 0.01:
        raise ValueError(f"--jitter must be in [0, 0.01] m, got {args.jitter}")
    if args.json:
        replay.check_writable(args.json, "--json")
    _check_folder(args.plots, "--plots")
    _check_folder(args.html, "--html")

    rows, runs, replays = [], {}, {}
    start = time.perf_counter()
    offsets = trial_offsets(args.trials, args.jitter)
    bar = progress.counter(
        len(names) * len(offsets) * len(laws),
        desc="table2",
        unit="run",
        enabled=progress.wanted(args.quiet),
    )
    with bar:
        for name in names:
            for trial, offset in enumerate(offsets):
                for law in laws:
                    bar.set_postfix_str(f"{name} {law}")
                    scenario = scenarios.load_grasp_scenario(name, law, path=path)
                    scenario.object.position_offset = offset.tolist()
                    record = trial == 0 and args.html
                    meshcat = replay.make_meshcat() if record else None
                    result = grasp_run.run_grasp(scenario, meshcat)
                    rows.append(dict(result.metrics, scenario=name, trial=trial))
                    if trial == 0:
                        runs[(name, law)] = result
                    if meshcat is not None:
                        _set_camera(meshcat, scenario, result)
                        replays[f"{name}_{law}.html"] = meshcat.StaticHtml()
                    bar.update()
    print_table([row for row in rows if row["trial"] == 0])
    if args.trials > 1:
        print()
        print_summary(rows)
    print(f"{len(rows)} runs in {time.perf_counter() - start:.1f} s wall time")
    # The outputs, once every run is done (an interrupted table2 writes none).
    if args.plots:
        from drake_synergy.experiments.ficuciello.plots import write_sigma_plots

        Path(args.plots).mkdir(parents=True, exist_ok=True)
        write_sigma_plots(Path(args.plots), runs)
    if replays:
        Path(args.html).mkdir(parents=True, exist_ok=True)
        for file_name, html in replays.items():
            replay.write_atomically(Path(args.html) / file_name, html)
    if args.json:
        replay.write_atomically(args.json, json.dumps({"rows": rows}, indent=2) + "\n")
    return 0
