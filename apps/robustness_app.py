"""Paper 1's thesis, measured its way: the s-IPC and the joint-space mapping
of eq. (5) on the same ball grasp and synergy-2 swing, paired over the
trials' variants, with the joint mapping's grip matched to the s-IPC's,
under perturbations of a still-controlled finger (jammed, pulled off the
ball), a push on the ball, an actuation cut and a motion beyond the hand's
reach. One row per (perturbation, grip level)."""

from __future__ import annotations

import argparse
import json

# Light imports only (the experiments come with run): --help and a
# mistyped option answer at once.
from drake_synergy import outputs
from drake_synergy.apps import trials_app

# robustness.PERTURBATIONS (tests/test_robustness.py checks they agree).
PERTURBATIONS = ("none", "block", "pull", "push", "cut", "reach")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--trials", type=int, default=20, help="paired variants per row (>= 1)"
    )
    parser.add_argument(
        "--perturbations",
        nargs="+",
        default=list(PERTURBATIONS),
        metavar="NAME",
        help="of: " + ", ".join(PERTURBATIONS) + " (default: all)",
    )
    trials_app.add_runner_arguments(parser, "variant")


_HEADER = (
    f"{'perturbation':<12} {'grip':<8} {'grip N s/j':>11} {'acted':>5} "
    f"{'held s/j':>9} {'kept s/j':>9} {'dev mm s/j':>13} {'p':>8}  verdict"
)


def format_row(row: dict) -> str:
    acted = (
        "-" if row["perturbation_acted"] is None else f"{row['perturbation_acted']:.2f}"
    )
    return (
        f"{row['perturbation']:<12} {row['grip_level']:<8} "
        f"{row['sipc_grip_n']:>5.2f}/{row['jm_grip_n']:<5.2f} {acted:>5} "
        f"{row['sipc_held']:>4.2f}/{row['jm_held']:<4.2f} "
        f"{row['sipc_kept']:>4.2f}/{row['jm_kept']:<4.2f} "
        f"{1e3 * row['sipc_median_deviation_m']:>6.1f}/"
        f"{1e3 * row['jm_median_deviation_m']:<6.1f} "
        f"{row['p_value']:>8.1e}  {row['verdict']}"
    )


def run(args: argparse.Namespace) -> int:
    if args.trials < 1:
        raise ValueError(f"--trials must be >= 1, got {args.trials}")
    unknown = [name for name in args.perturbations if name not in PERTURBATIONS]
    if unknown:
        raise ValueError(
            f"--perturbations: unknown {unknown[0]!r}; the perturbations are: "
            + ", ".join(PERTURBATIONS)
        )
    trials_app.check_runner_arguments(args)
    from drake_synergy.experiments.salvietti import robustness

    report = robustness.run_robustness(
        args.trials,
        args.seed,
        perturbations=args.perturbations,
        workers=args.workers,
        scheduler=args.scheduler,
        out=args.out,
        quiet=args.quiet,
    )
    print(
        f"{report['task']} vs {report['baseline']}: {report['n']} paired variants "
        f"per row, seed {report['seed']}; grips matched within "
        f"{100 * robustness.MATCH_TOLERANCE:.0f} % in "
        f"{100 * report['grips_matched']:.0f} % of the variants"
    )
    print("  s/j: s-IPC / joint mapping; dev: median max deviation from the")
    print("  intended motion; p: Wilcoxon signed-rank on the deviations")
    print(_HEADER)
    for row in report["rows"]:
        print(format_row(row))
    rows = report["rows"]
    checked = sum(r["passivity_checked"] for r in rows)
    closed = sum(r["passivity_closed_loop_violations"] for r in rows)
    controller = sum(r["passivity_controller_violations"] for r in rows)
    print(
        f"s-IPC runs breaking an energy balance (of {checked}): the closed "
        f"loop's {closed}, the controller's {controller}"
    )
    if args.json:
        outputs.write_atomically(args.json, json.dumps(report, indent=2) + "\n")
    return 0
