"""Runs a named scenario of diagrams/*.scenarios.yaml: simulates it and writes
an HTML replay, the paper's plots and a metrics JSON."""

from __future__ import annotations

import argparse
import json

from drake_synergy.experiments.salvietti import runs, scenarios

DEFAULT_SCENARIO = "sipc_ball_manipulation"
# Longest interactive session without --duration (s of simulated time).
INTERACTIVE_DURATION = 3600.0


def add_list_arguments(parser: argparse.ArgumentParser) -> None:
    del parser  # no options


def run_list(args: argparse.Namespace) -> int:
    del args
    for name in scenarios.scenario_names():
        marker = "  (default)" if name == DEFAULT_SCENARIO else ""
        print(f"{name}{marker}")
    return 0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "name", nargs="?", default=DEFAULT_SCENARIO, help="scenario name (see list)"
    )
    parser.add_argument("--html", help="write the HTML replay to this file")
    parser.add_argument("--plots", help="write fig6.png / fig7.png into this folder")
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
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument(
        "--interactive",
        action="store_true",
        help="drive the synergies from Meshcat sliders, at real time, until the "
        f"Meshcat button 'Stop simulation' (or --duration, default "
        f"{INTERACTIVE_DURATION:g} s)",
    )


def run(args: argparse.Namespace) -> int:
    scenario = scenarios.load_scenario(args.name)
    for assignment in args.set:
        scenarios.apply_override(scenario, assignment)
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
        name=args.name,
        html=args.html,
        plots=args.plots,
        metrics=args.metrics,
        progress=not args.quiet,
        host=args.host,
        interactive=args.interactive,
        on_meshcat=announce if args.interactive else None,
    )
    print(json.dumps(result.metrics, indent=2))
    for label, path in (("replay", args.html), ("plots", args.plots)):
        if path:
            print(f"wrote {label}: {path}")
    return 0
