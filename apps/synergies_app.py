"""Derives the package's default postural synergies of the paradigmatic hand:
solves the grasp catalogue of drake_synergy.grasp_postures, runs the PCA and
writes paradigmatic_postures.csv, paradigmatic_synergies.csv and
paradigmatic_mean.csv (by default into the installed package's data folder)."""

from __future__ import annotations

import argparse
import importlib.resources
import os
import time
from pathlib import Path

from drake_synergy import grasp_postures

WHICH = ("paradigmatic",)


def package_data_folder() -> Path:
    """The ``drake_synergy/data`` folder of the imported package."""
    return Path(str(importlib.resources.files("drake_synergy"))) / "data"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("which", choices=WHICH, help="the synergy set to derive")
    parser.add_argument(
        "--output-dir",
        help="folder for the data files (default: the package's own data folder)",
    )


def run(args: argparse.Namespace) -> int:
    if args.which not in WHICH:
        raise ValueError(f"which must be one of {list(WHICH)}, got {args.which!r}")
    folder = Path(args.output_dir) if args.output_dir else package_data_folder()
    if not folder.is_dir():
        raise ValueError(f"--output-dir: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise ValueError(f"--output-dir: folder {folder} is not writable")
    start = time.perf_counter()
    result = grasp_postures.write_default_synergies(folder)
    elapsed = time.perf_counter() - start
    variance = result.basis.explained_variance
    print(
        f"solved {len(result.tasks)} grasp postures in {elapsed:.1f} s; "
        f"max contact residual {1e3 * result.residuals.max():.2e} mm"
    )
    print(
        f"explained variance: synergies 1-2 {100 * variance[:2].sum():.1f} %, "
        f"1-3 {100 * variance[:3].sum():.1f} % "
        f"(each: {', '.join(f'{100 * v:.1f}' for v in variance[:3])} %)"
    )
    for path in result.paths:
        print(f"wrote {path}")
    return 0
