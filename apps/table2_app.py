"""Reproduces Table II of "Synergy-based Control of Underactuated
Anthropomorphic Hands" (Ficuciello et al.) on the simulated SCHUNK S5FH:
every grasp scenario of diagrams/s5fh.scenarios.yaml closed with the
centroid correction alone and with the quality gradient added; prints V* of
the final grasp, whether it held, and the grasp-shape measures (contact
triangle area of the tripodal grasp, centre-to-thumb-index-line distance of
the bipodal one)."""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from drake_synergy import replay, s5fh_experiment

# The JSON rows' fields (each row also carries the run's other metrics).
ROW_FIELDS = (
    "scenario",
    "grasp",
    "law",
    "v_star",
    "held",
    "contact_polygon_area_m2",
    "center_to_thumb_index_line_m",
)
# Where the replay's camera looks from, in the palm frame: the thumb side,
# towards the fingertips, from the flexion side (below a palm facing down).
_CAMERA_DIRECTION_P = (1.0, 0.45, 0.7)
# Palm-frame corners of the box the camera frames (the hand, m).
_HAND_BOX_P = ((-0.06, -0.01, -0.02), (0.12, 0.21, 0.09))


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
        help="grasp scenarios to run (default: all of diagrams/s5fh.scenarios.yaml)",
    )
    parser.add_argument(
        "--laws",
        nargs="+",
        metavar="LAW",
        help=f"control laws to run (default: both, {' '.join(s5fh_experiment.LAWS)})",
    )


def _format(value, fmt):
    return "-" if value is None else format(value, fmt)


def print_table(rows: list[dict]) -> None:
    """Table II: one line per grasp and law (V*, held, area mm², line mm)."""
    header = (
        f"{'grasp':22s} {'law':17s} {'V*':>10s} {'held':>5s} "
        f"{'area mm2':>9s} {'line mm':>8s}"
    )
    print(header)
    print("-" * len(header))
    for row in rows:
        area = row["contact_polygon_area_m2"]
        line = row["center_to_thumb_index_line_m"]
        print(
            f"{row['scenario']:22s} {row['law']:17s} "
            f"{_format(row['v_star'], '10.3g')} {str(row['held']):>5s} "
            f"{_format(None if area is None else area * 1e6, '9.1f')} "
            f"{_format(None if line is None else line * 1e3, '8.2f')}"
        )


def _check_folder(folder, field):
    if folder and not Path(folder).is_dir():
        replay.check_writable(folder, field)


def _set_camera(meshcat, scenario, result):
    X_WP = scenario.X_WP.GetDeterministicValue()
    p_PO = np.asarray(result.metrics["stand_position_in_palm_m"])
    points = [X_WP @ np.asarray(p) for p in (*_HAND_BOX_P, p_PO)]
    direction = X_WP.rotation() @ np.asarray(_CAMERA_DIRECTION_P)
    replay.set_camera_to_fit(meshcat, np.array(points), direction=direction)


def run(args: argparse.Namespace) -> int:
    names = args.grasps or s5fh_experiment.scenario_names()
    laws = args.laws or list(s5fh_experiment.LAWS)
    # Every input is checked before the first simulation.
    for law in laws:
        if law not in s5fh_experiment.LAWS:
            raise ValueError(
                f"--laws must name laws of {list(s5fh_experiment.LAWS)}, got {law!r}"
            )
    for name in names:
        s5fh_experiment.load_grasp_scenario(name)
    if args.json:
        replay.check_writable(args.json, "--json")
    _check_folder(args.plots, "--plots")
    _check_folder(args.html, "--html")

    rows, runs = [], {}
    start = time.perf_counter()
    for name in names:
        for law in laws:
            scenario = s5fh_experiment.load_grasp_scenario(name, law)
            meshcat = replay.make_meshcat() if args.html else None
            result = s5fh_experiment.run_grasp(scenario, meshcat)
            rows.append(dict(result.metrics, scenario=name))
            runs[(name, law)] = result
            if meshcat is not None:
                Path(args.html).mkdir(parents=True, exist_ok=True)
                _set_camera(meshcat, scenario, result)
                replay.export_html(meshcat, Path(args.html) / f"{name}_{law}.html")
    print_table(rows)
    print(f"{len(rows)} runs in {time.perf_counter() - start:.1f} s wall time")
    if args.plots:
        from drake_synergy.plots import write_sigma_plots

        Path(args.plots).mkdir(parents=True, exist_ok=True)
        write_sigma_plots(Path(args.plots), runs)
    if args.json:
        replay.write_atomically(args.json, json.dumps({"rows": rows}, indent=2) + "\n")
    return 0
