"""Reproduces Table II of "Synergy-based Control of Underactuated
Anthropomorphic Hands" (Ficuciello et al.) on the simulated SCHUNK S5FH:
every grasp scenario of diagrams/s5fh.scenarios.yaml closed with the
centroid correction alone and with the quality gradient added; prints the
SynGrasp-style V* of the final grasp (w = 0), its constraint margin and
branch, whether it held, which employed fingers touch, and the grasp-shape
measures (tripod contact-triangle area, bipodal centre-to-thumb-index-line
distance).

--trials N --seed S adds N - 1 perturbed trials per grasp (object position
U(±2 mm) per axis, size U(0.95, 1.05), friction U(0.7, 1.0); the same for
both laws) and prints medians, interquartile ranges, the paired ratio
V*(centroid) / V*(centroid + gradient) and held counts; the runs go to
--workers processes (or a Dask --scheduler) with a progress bar on stderr.
--json writes {"rows": [...]}, one row per grasp x law x trial with the
fields of ROW_FIELDS and the run's other metrics; --plots writes Figs. 7,
9-11 and 12 (experiments.ficuciello.plots); --html one replay per grasp and
law of trial 0."""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from drake_synergy import outputs as output_files
from drake_synergy import progress
from drake_synergy.apps import options
from drake_synergy.apps.table2_tables import (  # noqa: F401 (the app's API)
    LINE_WIDTH,
    format_legend,
    print_summary,
    print_table,
    summary_lines,
    table_lines,
)
from drake_synergy.experiments import catalogue, trial_runner
from drake_synergy.lazy import lazy_module

# Imported on first use (pydrake, scipy): --help and a mistyped option
# answer at once.
np = lazy_module("numpy")
parallel = lazy_module("drake_synergy.experiments.parallel")
scenarios = lazy_module("drake_synergy.experiments.ficuciello.scenarios")
trials = lazy_module("drake_synergy.experiments.ficuciello.trials")

# The documented fields of every JSON row (with their types); each row
# also carries the run's other metrics (measurement.grasp_metrics).
ROW_FIELDS = {
    "scenario": "str: the scenario name",
    "grasp": "str: the grasp type",
    "law": "str: centroid | centroid_quality",
    "trial": "int: 0 nominal, > 0 perturbed (position, size, friction)",
    "v_star": "float: SynGrasp-style V* of the final grasp, w = 0",
    "v_star_weight": "float: the same with the object's weight",
    "v_star_contacts": "float | null: V* at Drake's contacts (null: < 2)",
    "margin_n": "float: the worst force-closure constraint margin (N)",
    "branch": "str: feasible | violated",
    "held": "bool: moved < held_tolerance after the release, >= 2 fingers on",
    "fingers_in_contact": "list[str]: fingers pressing on the object at the end",
    "employed": "list[str]: the grasp's employed fingers",
    "employed_in_contact_at_release": "list[str]: employed fingers pressing on"
    " the object just before the stand's release",
    "max_object_displacement_m": "float: the object's largest distance from"
    " its position at the release, during the hold (m)",
    "hold_motor_travel_rad": "float: the motors' largest travel from the"
    " release to the end (rad)",
    "area_mm2": "float | null: tripod contact triangle (mm^2)",
    "line_distance_mm": "float | null: bipodal centre-to-thumb-index line (mm)",
    "pinch_offset_mm": "float | null: lateral thumb-index contacts' offset"
    " across the plate (mm; a pinch needs <= mu x thickness)",
    "quality_model": "str: the model the controller's V used (pads | object |"
    " fingertips)",
    "preshape_depths_mm": "dict[str, float]: the placement rule's depth of each"
    " employed fingertip of the pre-shape in the object at the start (mm)",
    "v_star_touching": "float | null: V* over the employed fingers touching the"
    " object model (gap <= 0.5 mm) only (null: < 2)",
    "fingers_touching_employed": "int: the employed fingers touching the object"
    " model at the end (gap <= 0.5 mm)",
    "v_star_bound_subspace": "float | null: the best V* reachable in the"
    " 3-synergy subspace at the placed pose (benchmarks/investigations/"
    "ficuciello_vstar_bound.py via --bounds; null where it was not run)",
}
TRIALS_RANGE = (1, 1000)
SEED_RANGE = (0, 2**32 - 1)
WORKERS_RANGE = (1, 64)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", help="write the rows as JSON to this file")
    parser.add_argument(
        "--plots", help="write Figs. 7, 9-11 and 12 (PNG) into this folder"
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
    options.add_quiet_argument(parser)
    parser.add_argument(
        "--trials",
        default="1",
        help="runs per grasp and law: the nominal grasp, then perturbed ones "
        f"(integer in {list(TRIALS_RANGE)}; default 1)",
    )
    parser.add_argument(
        "--seed",
        default="1",
        help=f"seed of the perturbations (integer in {list(SEED_RANGE)}; default 1)",
    )
    parser.add_argument(
        "--workers",
        default=str(min(os.cpu_count() or 1, 4)),
        help=f"local worker processes (integer in {list(WORKERS_RANGE)})",
    )
    parser.add_argument("--scheduler", help="Dask scheduler address (instead)")
    parser.add_argument(
        "--laws",
        nargs="+",
        metavar="LAW",
        help=f"control laws to run (default: both, {' '.join(catalogue.S5FH_LAWS)})",
    )
    parser.add_argument(
        "--bounds",
        metavar="FILE.json",
        help="the reachable V* bounds of benchmarks/investigations/"
        "ficuciello_vstar_bound.py --json (fills v_star_bound_subspace; default: "
        "null)",
    )
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a field of every grasp scenario (before the trials' "
        "perturbations), e.g. --set hold=references or --set clik.alpha_c=0.02",
    )


def _integer(value, field, bounds) -> int:
    low, high = bounds
    try:
        number = int(value)
    except (TypeError, ValueError):
        number = None
    if number is None or str(number) != str(value).strip() or not low <= number <= high:
        raise ValueError(
            f"{field} must be an integer in [{low}, {high}], got {value!r}"
        )
    return number


def _check_folder(folder, field):
    if folder:
        output_files.check_writable_folder(folder, field)


def write_plots(folder: Path, outputs, laws, args) -> list[Path]:
    """The figures of the recorded (trial 0) runs: Fig. 7 with the cylinder
    grasp; Figs. 9-11 per grasp with both laws (skipped, with a note,
    without Chromium); Fig. 12 with the cylinder grasp and both laws (its
    own eight runs). Returns the files written."""
    from drake_synergy.experiments.ficuciello import plots
    from drake_synergy.replay_render import chromium_path

    written = []
    recorded = {}
    for out in outputs:
        if "html" in out:
            recorded[(out["row"]["scenario"], out["row"]["law"])] = out
    # Fig. 7 (the paper's is the cylinder grasp's): sigma(t) of every grasp.
    for name in dict.fromkeys(n for n, _ in recorded):
        runs = {law: recorded[(name, law)] for law in laws if (name, law) in recorded}
        path = folder / f"fig7_sigma_{name}.png"
        written.append(plots.write_sigma_plot(path, runs, name))
    cylinder = {
        law: recorded[("cylinder_five_finger", law)]
        for law in laws
        if ("cylinder_five_finger", law) in recorded
    }
    if set(laws) == set(scenarios.LAWS):
        if chromium_path() is None:
            print("--plots: no Chromium (apt-get install chromium): Figs. 9-11 skipped")
        else:
            for name in dict.fromkeys(n for n, _ in recorded):
                pages = {law: recorded[(name, law)]["html"] for law in laws}
                path = folder / f"fig9_11_{name}.png"
                written.append(plots.write_grasp_pictures(path, pages, name))
    if set(laws) == set(scenarios.LAWS) and cylinder:
        # Fig. 12 takes the cylinder grasp's pre-shape.
        jobs = [
            (label, name, scale, law, tuple(args.set))
            for label, name, scale in trials.ONE_PRESHAPE_OBJECTS
            for law in scenarios.LAWS
        ]
        rows = parallel.map_jobs(
            trials.run_one_preshape_job,
            *zip(*jobs, strict=True),
            workers=args.workers_n,
            scheduler=args.scheduler,
            progress="fig12" if progress.wanted(args.quiet) else None,
        )
        written.append(
            plots.write_one_preshape_plot(folder / "fig12_one_preshape.png", rows)
        )
        for row in rows:
            print(
                f"fig12 {row['object']:12s} {row['law']:17s} V* {row['v_star']:.3g} "
                f"held {row['held']} contact "
                f"{len(row['employed_in_contact'])}/{len(row['employed'])}"
            )
    return written


def read_bounds(path) -> dict:
    """{scenario: v_star_bound_subspace} of a --bounds file (the --json of
    benchmarks/investigations/ficuciello_vstar_bound.py); one-line errors naming it."""
    try:
        document = json.loads(Path(path).read_text())
        grasps = document["grasps"]
        return {
            name: (None if v.get("v_star_bound_subspace") is None
                   else float(v["v_star_bound_subspace"]))
            for name, v in grasps.items()
        }  # fmt: skip
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as error:
        raise ValueError(
            f"--bounds: {path} is no bound file of "
            f"benchmarks/investigations/ficuciello_vstar_bound.py --json ({error})"
        ) from None


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def run(args: argparse.Namespace) -> int:
    # Every input is checked before the first simulation; the output paths
    # and the cluster extra first, before the experiments load.
    if args.json:
        output_files.check_writable(args.json, "--json")
    _check_folder(args.plots, "--plots")
    _check_folder(args.html, "--html")
    if args.scheduler:
        trial_runner.require_dask()
    path = args.scenarios
    names = args.grasps or scenarios.scenario_names(path)
    laws = args.laws or list(scenarios.LAWS)
    for law in laws:
        if law not in scenarios.LAWS:
            raise ValueError(
                f"--laws must name laws of {list(scenarios.LAWS)}, got {law!r}"
            )
    for name in names:
        scenarios.load_grasp_scenario(name, path=path, overrides=args.set)
    if args.plots:  # Fig. 12's runs take the shipped cylinder grasp
        scenarios.load_grasp_scenario(trials.ONE_PRESHAPE_SCENARIO, overrides=args.set)
    bounds = read_bounds(args.bounds) if args.bounds else {}
    n_trials = _integer(args.trials, "--trials", TRIALS_RANGE)
    seed = _integer(args.seed, "--seed", SEED_RANGE)
    args.workers_n = _integer(args.workers, "--workers", WORKERS_RANGE)

    start = time.perf_counter()
    outputs = trials.run_table2(
        names,
        laws,
        n_trials,
        seed,
        workers=args.workers_n,
        scheduler=args.scheduler,
        record=bool(args.plots or args.html),
        path=path,
        progress="table2" if progress.wanted(args.quiet) else None,
        overrides=args.set,
    )
    rows = [_jsonable(out["row"]) for out in outputs]
    for row in rows:
        row["v_star_bound_subspace"] = bounds.get(row["scenario"])
    print_table([row for row in rows if row["trial"] == 0])
    if n_trials > 1:
        print()
        print_summary(trials.summarize(rows))
    print(f"{len(rows)} runs in {time.perf_counter() - start:.1f} s wall time")
    # The outputs stay temporary (a new folder a temporary one) until the
    # command ends: then they go into place together (drake_synergy.outputs).
    if args.html:
        folder = output_files.staged_folder(args.html)
        for out in outputs:
            if "html" in out:
                row = out["row"]
                path = folder / f"{row['scenario']}_{row['law']}.html"
                output_files.write_atomically(path, out["html"])
    if args.plots:
        write_plots(output_files.staged_folder(args.plots), outputs, laws, args)
    if args.json:
        document = {"rows": rows}
        if n_trials > 1:
            document["summary"] = _jsonable(trials.summarize(rows))
        text = json.dumps(document, indent=2) + "\n"
        output_files.write_atomically(args.json, text)
    return 0
