"""The command line of the Table II analysis scripts: --trials, --workers."""

from __future__ import annotations

import argparse


def trial_arguments(doc: str, argv=None) -> argparse.Namespace:
    """--trials N (the trials of ``table2 --trials N --seed 1``, in [1, 1000],
    default 10) and --workers W (>= 1, default 2), checked; ``doc`` the
    script's docstring (its first line describes it)."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if not 1 <= args.trials <= 1000:
        parser.error(f"--trials must be in [1, 1000], got {args.trials}")
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    return args
