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
import textwrap
import time
from pathlib import Path

from drake_synergy import outputs as output_files
from drake_synergy import progress
from drake_synergy.experiments import catalogue, trial_runner
from drake_synergy.lazy import lazy_module

# Imported on first use (pydrake, scipy): --help and a mistyped option
# answer at once.
np = lazy_module("numpy")
parallel = lazy_module("drake_synergy.experiments.parallel")
scenarios = lazy_module("drake_synergy.experiments.ficuciello.scenarios")
trials = lazy_module("drake_synergy.experiments.ficuciello.trials")
models = lazy_module("drake_synergy.hands.models")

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
# What every column of the trials summary means (printed under it).
SUMMARY_LEGEND = (
    (
        "held",
        "trials whose object stayed (moved < held_tolerance after the release, "
        ">= 2 fingers on)",
    ),
    ("allC", "trials with every employed finger pressing at the end"),
    (
        "allC@rel",
        "the same just before the stand's release (what the closing made, "
        "before the hold)",
    ),
    ("feas", "V* on the feasible branch"),
    ("release", "trials per release rule (frozen: all_frozen, timeout)"),
    (
        "ratio",
        "V*(centroid) / V*(gradient) per trial (both laws see the same "
        "perturbation), median [IQR]",
    ),
    (
        "lower",
        "pairs whose gradient-law V* is lower, per measure: V* (Table II's), "
        "V* touching (the employed fingers within 0.5 mm of the object model "
        "only), V* Drake (the simulation's contacts)",
    ),
    ("touching", "trials with every employed finger within 0.5 mm of the object"),
    (
        "reachable",
        "the bound of benchmarks/investigations/ficuciello_vstar_bound.py (--bounds)",
    ),
)
# The printed tables and their legends fit a terminal this wide.
LINE_WIDTH = 100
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
    parser.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar (there is none either when stderr is no terminal)",
    )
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


def _format(value, fmt):
    """format(value, fmt), or "-" of the same width for None."""
    if value is None:
        return "-".rjust(int(fmt.split(".")[0] or 1))
    return format(value, fmt)


# The fingers of the tripodal contact triangle.
_TRIPOD = ("thumb", "index", "middle")
# Printed under the table: what every column means.
LEGEND = (
    (
        "V*",
        "force-closure cost min_y V of the final grasp, SynGrasp-style, "
        "SynGrasp's constants (mu 0.8, f_min 1 N, f_max 30 N, k 0.01); its "
        "contact set: one contact per employed finger at its closest point to "
        "the object model, whatever the gap, the object's normals; "
        "synergy-limited internal forces E_s = E S_m S_s, w = 0; 1/N^2, "
        "smaller is better",
    ),
    (
        "regime",
        "feasible: every contact force within [f_min, f_max] and inside its "
        "friction cone (V* = sum 1/(2 sigma^2)); violated: some constraint is "
        "not met (V* ~ 1.5e8 per N^2 short)",
    ),
    ("margin N", "the worst constraint's margin (N; < 0 when violated)"),
    ("held", "moved < held_tolerance after the release, >= 2 fingers on"),
    (
        "touching",
        "the fingers pressing on the object at the end, by initial: Thumb "
        "Index Middle Ring Little (· for one that does not)",
    ),
    (
        "shape",
        "area: the tripodal thumb-index-middle contact triangle (mm2; – when "
        "one of them does not touch); line: the bipodal object centre to the "
        "thumb-index line (mm); pinch: the lateral thumb-index contacts' offset "
        "across the plate (mm; a two-finger pinch needs <= mu x thickness)",
    ),
    ("V* Drake", "V* at the simulation's contacts (those pressing > 0.05 N)"),
    (
        "depths",
        "the placement rule: how deep each employed fingertip of the "
        "pre-shape lies in the object at the start (mm; rule: 1.5-6 mm)",
    ),
    (
        "release",
        "the stand's release: once every employed finger froze (all_frozen) "
        "or at the time-out (timeout)",
    ),
)


def format_legend(entries, width: int = LINE_WIDTH) -> list[str]:
    """A legend as lines of at most ``width`` characters: each term, then its
    meaning wrapped under a hanging indent."""
    indent = max(len(term) for term, _ in entries) + 2
    lines = []
    for term, text in entries:
        lines.extend(
            textwrap.wrap(
                text,
                width=width,
                initial_indent=f"{term:{indent}s}",
                subsequent_indent=" " * indent,
            )
        )
    return lines


def _shape(row: dict) -> str:
    """The grasp-shape measure of the row's grasp type: the tripod area ("–"
    when a tripod finger does not touch), the bipodal line distance or the
    lateral pinch offset; "-" for none."""
    measures = []
    area = row.get("area_mm2")
    if area is not None:
        touching = row.get("fingers_in_contact", [])
        whole = all(f in touching for f in _TRIPOD)
        measures.append(f"area {area:.1f} mm2" if whole else "area –")
    for key, kind in (("line_distance_mm", "line"), ("pinch_offset_mm", "pinch")):
        if row.get(key) is not None:
            measures.append(f"{kind} {row[key]:.2f} mm")
    return "; ".join(measures) or "-"


def _touching(row: dict) -> str:
    """The fingers in contact as the initials of the hand's fingers, in hand
    order, "·" for one that does not touch (one fixed-width column)."""
    touching = row.get("fingers_in_contact", [])
    order = models.hand_spec(scenarios.HAND_NAME).fingers
    return "".join(f[0].upper() if f in touching else "·" for f in order)


def _by_grasp(rows: list[dict], key: str = "scenario"):
    """(grasp, its consecutive rows) in the rows' order."""
    groups: list[tuple[str, list[dict]]] = []
    for row in rows:
        if not groups or groups[-1][0] != row[key]:
            groups.append((row[key], []))
        groups[-1][1].append(row)
    return groups


def table_lines(rows: list[dict]) -> list[str]:
    """Table II as lines of at most LINE_WIDTH characters (for the shipped
    grasps): a line per grasp, under it a line per law (V* with its regime
    and margin, held, the fingers touching, the grasp's shape measure, the
    Drake-contact V*, the release rule), then the legend."""
    header = (
        f"{'grasp / law':18s} {'V* 1/N^2':>9s} {'regime':8s} {'margin N':>8s} "
        f"{'held':>5s} {'touching':8s} {'shape':15s} {'V* Drake':>8s} release"
    )
    lines = [header, "-" * len(header)]
    for grasp, group in _by_grasp(rows):
        depths = group[0].get("preshape_depths_mm") or {}
        shown = " ".join(f"{f[0].upper()} {d:.1f}" for f, d in depths.items())
        lines.append(f"{grasp}  (pre-shape depths, mm: {shown})" if shown else grasp)
        for row in group:
            lines.append(
                f"  {row['law']:16s} {_format(row['v_star'], '9.3g')} "
                f"{row.get('branch') or '-':8s} "
                f"{_format(row.get('margin_n'), '8.2f')} {str(row['held']):>5s} "
                f"{_touching(row):8s} {_shape(row):15s} "
                f"{_format(row.get('v_star_contacts'), '8.3g')} "
                f"{row.get('release_rule') or '-'}"
            )
    return [*lines, "", *format_legend(LEGEND)]


def print_table(rows: list[dict]) -> None:
    """Prints table_lines(rows)."""
    print("\n".join(table_lines(rows)))


def _quartiles(q, fmt="9.3g"):
    if q is None:
        return "-"
    return (
        f"{format(q['median'], fmt)} [{format(q['q25'], '.3g')}, "
        f"{format(q['q75'], '.3g')}]"
    )


# The release rules as the summary counts them.
_RULES = {"all_frozen": "frozen", "timeout": "timeout"}


def summary_lines(summary: list[dict]) -> list[str]:
    """Per grasp, and under it per law: median V* [IQR], held, all employed
    fingers in contact at the end and at the release, feasible, the release
    rules; per grasp the paired ratio [IQR] and the shape win rates; then the
    legend. Lines of at most LINE_WIDTH characters (for < 100 trials)."""
    lines = [
        f"{'grasp / law':18s} {'median V* [IQR]':>29s} {'held':>6s} "
        f"{'allC':>6s} {'allC@rel':>8s} {'feas':>6s} release"
    ]
    for entry in summary:
        lines.append(entry["scenario"])
        for law, s in entry["laws"].items():
            n = s["n"]
            rules = ", ".join(
                f"{_RULES.get(rule, rule)} {count}"
                for rule, count in s["release_rules"].items()
            )
            lines.append(
                f"  {law:16s} {_quartiles(s['v_star'], '.3g'):>29s} "
                f"{s['held']:>3d}/{n:<2d} {s['all_employed_in_contact']:>3d}/{n:<2d} "
                f"{s['all_employed_in_contact_at_release']:>5d}/{n:<2d} "
                f"{s['feasible']:>3d}/{n:<2d} {rules}"
            )
        ratio = _quartiles(entry["ratio"], ".3g")
        lines.append(f"  {'ratio V*(centroid)/V*(gradient)':33s} {ratio}")
        lines.extend(_measure_lines(entry))
        for key, text in (
            ("area_mm2", "tripod area larger"),
            ("line_distance_mm", "bipod line smaller"),
            ("pinch_offset_mm", "lateral pinch offset smaller"),
        ):
            if f"{key}_gradient_wins" in entry:
                lines.append(
                    f"  {text} with gradient {entry[f'{key}_gradient_wins']}"
                    f"/{entry[f'{key}_pairs']}"
                )
    return [*lines, "", *format_legend(SUMMARY_LEGEND)]


# The measures of the summary's paired comparison, as printed.
_MEASURES = (
    ("v_star", "V*"),
    ("v_star_touching", "V* touching"),
    ("v_star_contacts", "V* Drake"),
)


def _measure_lines(entry: dict) -> list[str]:
    """The summary's lines under a grasp's ratio: per measure the paired
    ratio and the gradient's wins; the employed fingers touching per law;
    the held pairs; the reachable bound against each law's median."""
    lines = []
    for key, label in _MEASURES:
        m = entry.get("measures", {}).get(key)
        if m is None:
            continue
        wins = f"{m['gradient_wins']:>2d}/{m['pairs']:<2d}"
        ratio = _quartiles(m["ratio"], ".3g")
        lines.append(f"  {label + ': gradient lower':27s} {wins} ratio {ratio}")
    touching = [
        f"{law} {s['all_employed_touching']}/{s['n']} (median "
        f"{_format((s.get('employed_touching') or {}).get('median'), '.1f')})"
        for law, s in entry["laws"].items()
        if "all_employed_touching" in s
    ]
    if touching:
        lines.append("  every employed finger touching: " + ", ".join(touching))
    held = entry.get("held_pairs")
    if held:
        lines.append(
            f"  held: by the gradient only {held['gradient_only']}, by the "
            f"centroid only {held['centroid_only']}, by both {held['both']}"
        )
    bound = entry.get("v_star_bound_subspace")
    if bound is not None:
        medians = ", ".join(
            f"{law} {_format((s['v_star'] or {}).get('median'), '.3g')}"
            for law, s in entry["laws"].items()
        )
        lines.append(f"  reachable V* (3 synergies) {bound:.3g}; medians {medians}")
    return lines


def print_summary(summary: list[dict]) -> None:
    """Prints summary_lines(summary)."""
    print("\n".join(summary_lines(summary)))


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
