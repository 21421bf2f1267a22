"""Randomized trials of a scenario: object size ±20 %, start offset ±5 mm,
friction 0.6-1.2, joint-sensor noise, and (for contact-loss scenarios) the
finger and time of the loss; reports the held rate, displacements,
passivity violations and NaNs."""

from __future__ import annotations

import argparse
import json

# Light imports only (numpy and the experiments come with run): --help and a
# mistyped option answer at once.
from drake_synergy import outputs
from drake_synergy.apps import options
from drake_synergy.experiments import trial_runner


def add_runner_arguments(parser: argparse.ArgumentParser, unit: str) -> None:
    """--seed, --workers, --scheduler, --json, --out and --quiet: the options
    of a command that runs its ``unit``s through trial_runner."""
    parser.add_argument("--seed", type=int, default=0, help="seed of the variants")
    parser.add_argument(
        "--workers", type=int, default=1, help="local worker processes (>= 1)"
    )
    parser.add_argument(
        "--scheduler",
        help="address of an existing Dask scheduler (needs the [cluster] extra)",
    )
    parser.add_argument("--json", help="write the report as JSON to this file")
    parser.add_argument(
        "--out",
        help=f"append one JSON line per finished {unit} to this .jsonl file; a "
        f"rerun with the same arguments skips the {unit}s already in it",
    )
    options.add_quiet_argument(parser)


def check_runner_arguments(args: argparse.Namespace) -> None:
    """The runner options' one-line errors, before any work."""
    if args.workers < 1:
        raise ValueError(f"--workers must be >= 1, got {args.workers}")
    if args.json:
        outputs.check_writable(args.json, "--json")
    if args.out:
        outputs.check_writable(args.out, "--out")
    if args.scheduler:
        trial_runner.require_dask()


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "name",
        metavar="NAME|FILE.yaml[:NAME]",
        help="a shipped scenario (see drake-synergy list) or a file of your own",
    )
    parser.add_argument("--n", type=int, default=20, help="number of trials (>= 1)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario field for every trial",
    )
    add_runner_arguments(parser, "trial")


def run(args: argparse.Namespace) -> int:
    if args.n < 1:
        raise ValueError(f"--n must be >= 1, got {args.n}")
    check_runner_arguments(args)
    import numpy as np

    from drake_synergy.experiments.salvietti import trials

    report = trials.run_trials(
        args.name,
        args.n,
        args.seed,
        workers=args.workers,
        scheduler=args.scheduler,
        overrides=tuple(args.set),
        out=args.out,
        quiet=args.quiet,
    )
    displacement = np.array(report["max_displacement_m"]) * 1e3
    print(f"{report['scenario']}: {report['n']} trials, seed {report['seed']}")
    print(f"  held rate            {report['held_rate']:.2f}")
    print(
        "  max displacement mm  "
        f"median {np.median(displacement):.1f}, "
        f"90% {np.percentile(displacement, 90):.1f}, "
        f"max {displacement.max():.1f}"
    )
    print(
        f"  passivity violations {report['passivity_violations']} "
        f"of {report['passivity_checked']} trials' own runs (the closed "
        f"loop's {report['passivity_closed_loop_violations']}, the "
        f"controller's {report['passivity_controller_violations']})"
    )
    print(f"  NaN count            {report['nan_count']}")
    if args.json:
        outputs.write_atomically(args.json, json.dumps(report, indent=2) + "\n")
    return 0
