"""Command-line options that several subcommands share."""

from __future__ import annotations

import argparse


def add_quiet_argument(parser: argparse.ArgumentParser) -> None:
    """--quiet: no progress bar (``drake_synergy.progress.wanted`` reads it)."""
    parser.add_argument(
        "--quiet",
        action="store_true",
        help="no progress bar (there is none either when stderr is no terminal)",
    )
