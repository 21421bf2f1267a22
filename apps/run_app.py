"""Runs a scenario: a named one of diagrams/*.scenarios.yaml (see list) or one
of your own files, FILE.yaml[:NAME] (fields: Scenario of
drake_synergy/experiments/salvietti/scenarios.py; NAME may be left out when
the file holds one scenario). Simulates it and writes an HTML replay, the
paper's plots (Fig. 6 for a grasp, Fig. 7 for a manipulation) and a metrics
JSON."""

from __future__ import annotations

import argparse
import json
import math

# Light imports only: the experiments (pydrake, scipy) are imported by run
# itself, so that --help, list and a mistyped option answer at once.
from drake_synergy import outputs, progress
from drake_synergy.apps import options

DEFAULT_SCENARIO = "sipc_ball_manipulation"
# Longest interactive session without --duration (s of simulated time).
INTERACTIVE_DURATION = 3600.0


def add_list_arguments(parser: argparse.ArgumentParser) -> None:
    del parser  # no options


def run_list(args: argparse.Namespace) -> int:
    del args
    from drake_synergy.experiments import catalogue

    print("Salvietti et al. scenarios (drake-synergy run NAME):")
    rows = [
        (f"{name}{'  (default)' if name == DEFAULT_SCENARIO else ''}", text)
        for name, text in catalogue.salvietti_descriptions().items()
    ]
    rows_s5fh = list(catalogue.s5fh_descriptions().items())
    width = max(len(name) for name, _ in rows + rows_s5fh)
    for name, text in rows:
        print(f"  {name:{width}s}  {text}")
    print("S5FH grasps of Table II (drake-synergy table2 --grasps NAME):")
    for name, text in rows_s5fh:
        print(f"  {name:{width}s}  {text}")
    return 0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "name",
        nargs="?",
        default=DEFAULT_SCENARIO,
        metavar="NAME|FILE.yaml[:NAME]",
        help="a shipped scenario (see list) or a scenario file of your own",
    )
    parser.add_argument("--html", help="write the HTML replay to this file")
    parser.add_argument(
        "--plots",
        help="write the paper's figure into this folder: fig6.png (a grasp) or "
        "fig7.png (a manipulation)",
    )
    parser.add_argument("--metrics", help="write the metrics JSON to this file")
    parser.add_argument("--duration", type=float, help="override the duration (s)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario field, e.g. --set controller.alpha=0.4",
    )
    parser.add_argument(
        "--host",
        default="localhost",
        help="interface the replay's Meshcat binds to (default localhost)",
    )
    parser.add_argument(
        "--opaque-object",
        action="store_true",
        help="draw the object opaque in the replay (default: translucent, "
        "showing the s-IPC frame and springs inside it)",
    )
    options.add_quiet_argument(parser)
    parser.add_argument(
        "--verbose",
        action="store_true",
        help="also show Drake's own log lines (e.g. where Meshcat listens)",
    )
    parser.add_argument(
        "--interactive",
        action="store_true",
        help="drive the synergies from Meshcat sliders, at real time, until the "
        f"Meshcat button 'Stop simulation' (or --duration, default "
        f"{INTERACTIVE_DURATION:g} s)",
    )


def _scenario_label(argument: str) -> str:
    """The name a run reports: the scenario's, for FILE.yaml[:NAME] its NAME
    (or the file's only scenario, or the file's stem for a bare one)."""
    from drake_synergy.experiments import scenario_files
    from drake_synergy.experiments.salvietti import scenarios

    if not scenario_files.is_file_reference(argument):
        return argument
    path, name = scenario_files.split_file_reference(argument)
    return scenario_files.resolve_name(path, name, scenarios.Scenario) or path.stem


def _check_outputs(args: argparse.Namespace) -> None:
    """One line for an output path that cannot be written, before any work
    (run_scenario checks them again, for its other callers)."""
    if args.html:
        outputs.check_writable(args.html, "--html")
    if args.metrics:
        outputs.check_writable(args.metrics, "--metrics")
    if args.plots:
        outputs.check_writable_folder(args.plots, "--plots")


def _check_duration(duration) -> None:
    """--duration: a finite time > 0 (s), named as the flag the user typed."""
    if duration is None:
        return
    if not math.isfinite(duration):
        raise ValueError(
            f"--duration must be a finite time (s), got {duration}; for a session "
            "that lasts until you stop it, use run --interactive"
        )
    if not duration > 0:
        raise ValueError(f"--duration must be > 0 (s), got {duration}")


def run(args: argparse.Namespace) -> int:
    _check_duration(args.duration)
    _check_outputs(args)
    from drake_synergy.experiments.salvietti import runs, scenarios

    scenario = scenarios.load_scenario(args.name)
    label = _scenario_label(args.name)
    for assignment in args.set:
        scenarios.apply_override(scenario, assignment)
    if args.opaque_object:
        scenario.visualization.opaque_object = True
    if args.duration is not None:
        scenario.duration = args.duration
    elif args.interactive:
        scenario.duration = INTERACTIVE_DURATION
    scenarios.validate(scenario)

    def announce(meshcat):
        print(
            f"Meshcat: {meshcat.web_url()} — drag the Synergy sliders; press "
            "'Stop simulation' to end",
            flush=True,
        )

    result = runs.run_scenario(
        scenario,
        name=label,
        html=args.html,
        plots=args.plots,
        metrics=args.metrics,
        progress=progress.wanted(args.quiet),
        host=args.host,
        interactive=args.interactive,
        on_meshcat=announce if args.interactive else None,
        verbose=args.verbose,
    )
    print(json.dumps(result.metrics, indent=2))
    # The last step that may be cut: the outputs, all complete, go into place
    # together, and only then are they announced.
    outputs.commit()
    written = (("replay", args.html), ("plots", args.plots), ("metrics", args.metrics))
    for label, path in written:
        if path:
            print(f"wrote {label}: {path}")
    return 0
