"""Reproduces seed 001's Table II: every S5FH grasp type closed with the
centroid correction alone and with the quality gradient added; prints V* of
the final grasp, whether it held, and the grasp-shape measures."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from drake_synergy import replay, s5fh_experiment


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", help="write the rows as JSON to this file")
    parser.add_argument(
        "--plots", help="write sigma(t) plots (Fig. 7) into this folder"
    )
    parser.add_argument("--html", help="write one replay per run into this folder")
    parser.add_argument(
        "--grasps",
        nargs="+",
        help="grasp scenarios to run (default: all of diagrams/s5fh.scenarios.yaml)",
    )


def _format(value, fmt):
    return "-" if value is None else format(value, fmt)


def print_table(rows: list[dict]) -> None:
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
            f"{row['grasp']:22s} {row['law']:17s} {_format(row['v_star'], '10.3g')} "
            f"{str(row['held']):>5s} {_format(area and area * 1e6, '9.1f')} "
            f"{_format(line and line * 1e3, '8.2f')}"
        )


def run(args: argparse.Namespace) -> int:
    names = args.grasps or s5fh_experiment.scenario_names()
    for name in names:
        s5fh_experiment.load_grasp_scenario(name)  # validates before any work
    if args.json:
        replay.check_writable(args.json, "--json")
    for folder, field in ((args.plots, "--plots"), (args.html, "--html")):
        if folder and not Path(folder).is_dir():
            replay.check_writable(folder, field)
    rows, runs = [], {}
    for name in names:
        for law in s5fh_experiment.LAWS:
            scenario = s5fh_experiment.load_grasp_scenario(name, law)
            meshcat = replay.make_meshcat() if args.html else None
            result = s5fh_experiment.run_grasp(scenario, meshcat)
            row = dict(result.metrics, scenario=name)
            rows.append(row)
            runs[(name, law)] = result
            if meshcat is not None:
                Path(args.html).mkdir(parents=True, exist_ok=True)
                replay.set_camera_to_fit(
                    meshcat,
                    [[-0.1, -0.05, 0.2], [0.12, 0.25, 0.35]],
                    direction=(0.6, -0.3, -1.0),
                )
                replay.export_html(meshcat, Path(args.html) / f"{name}_{law}.html")
    print_table(rows)
    if args.plots:
        from drake_synergy.plots import write_sigma_plots

        Path(args.plots).mkdir(parents=True, exist_ok=True)
        write_sigma_plots(Path(args.plots), runs)
    if args.json:
        replay.write_atomically(args.json, json.dumps({"rows": rows}, indent=2) + "\n")
    return 0
