"""Benchmarks (not tests): per-step cost of every system (µs), the
closed-loop overhead over the physics, the real-time factor and the V* solve
time, with the machine they ran on."""

from __future__ import annotations

import argparse
import json

from drake_synergy import outputs, progress
from drake_synergy.apps import options


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", help="write the figures as JSON to this file")
    parser.add_argument(
        "--quick", action="store_true", help="short runs (a smoke check, noisy figures)"
    )
    options.add_quiet_argument(parser)


def run(args: argparse.Namespace) -> int:
    if args.json:
        outputs.check_writable(args.json, "--json")
    from drake_synergy.benchmarks import suite

    # The suite's stages: per-step costs, closed loop, V*, start-up.
    stages = progress.StageBar(4, desc="bench", enabled=progress.wanted(args.quiet))
    try:
        results = suite.run(quick=args.quick, progress=stages)
    finally:
        stages.close()
    print(suite.format_table(results))
    if args.json:
        outputs.write_atomically(args.json, json.dumps(results, indent=2) + "\n")
    return 0
