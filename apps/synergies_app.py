"""Derives the package's shipped synergy data into --output-dir (default: the
current folder; the installed package is never changed unless you name its
data folder) and prints how the files differ from the shipped ones.

paradigmatic: solves the grasp catalogue of drake_synergy.synergies.grasp_postures, runs
the PCA and writes paradigmatic_postures.csv, paradigmatic_synergies.csv and
paradigmatic_mean.csv.

s5fh: maps the catalogue's human grasps onto the SCHUNK S5FH by their
fingertips (drake_synergy.s5fh.grasp_library), runs the PCA of the motor vectors
and writes s5fh_motor_grasps.csv, s5fh_synergies.csv and
s5fh_grasp_library.json."""

from __future__ import annotations

import argparse
import importlib.resources
import os
import time
from pathlib import Path

from drake_synergy import outputs
from drake_synergy.lazy import lazy_module

# Imported on first use (pydrake, scipy): --help and a mistyped option
# answer at once.
np = lazy_module("numpy")
grasp_library = lazy_module("drake_synergy.s5fh.grasp_library")
default_synergies = lazy_module("drake_synergy.synergies.default_synergies")
grasp_tasks = lazy_module("drake_synergy.synergies.grasp_tasks")

WHICH = ("paradigmatic", "s5fh")


def package_data_folder() -> Path:
    """The ``drake_synergy/data`` folder of the imported package."""
    return Path(str(importlib.resources.files("drake_synergy"))) / "data"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("which", choices=WHICH, help="the synergy set to derive")
    parser.add_argument(
        "--output-dir",
        default=".",
        help="folder for the data files, created if missing (default: the "
        "current folder)",
    )


def run(args: argparse.Namespace) -> int:
    if args.which not in WHICH:
        raise ValueError(f"which must be one of {list(WHICH)}, got {args.which!r}")
    folder = Path(args.output_dir or ".")
    created = _make_folder(folder)
    if created:
        outputs.made_folder(folder)  # taken back too if the files never come
    try:
        if args.which == "s5fh":
            return _run_s5fh(folder)
        return _run_paradigmatic(folder)
    except BaseException:
        # A folder made for files that never came is taken back, so that a
        # failed or interrupted run leaves nothing behind.
        if created and not any(folder.iterdir()):
            folder.rmdir()
        raise


def _make_folder(folder: Path) -> bool:
    """Checks that ``folder`` is a writable folder, creating it (and its
    parents) when missing, before any work; True if it was created."""
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"--output-dir: {folder} is a file, not a folder")
    created = not folder.exists()
    if created:
        try:
            folder.mkdir(parents=True)
        except OSError as error:
            raise ValueError(
                f"--output-dir: cannot create folder {folder} ({error.strerror})"
            ) from None
    if not os.access(folder, os.W_OK):
        raise ValueError(f"--output-dir: folder {folder} is not writable")
    return created


def describe_differences(paths, shipped_folder: Path | None = None) -> list[str]:
    """One line per written file: identical to the shipped file of the same
    name, or how many lines differ, with the first differing line of each."""
    shipped_folder = package_data_folder() if shipped_folder is None else shipped_folder
    lines = []
    for path in map(Path, paths):
        shipped = shipped_folder / path.name
        if not shipped.is_file():
            lines.append(f"{path.name}: new (no shipped file of that name)")
            continue
        if path.resolve() == shipped.resolve():
            lines.append(f"{path.name}: written over the shipped file")
            continue
        new, old = path.read_text().splitlines(), shipped.read_text().splitlines()
        if new == old:
            lines.append(f"{path.name}: identical to the shipped {shipped}")
            continue
        changed = [
            i for i in range(max(len(new), len(old)))
            if i >= len(new) or i >= len(old) or new[i] != old[i]
        ]  # fmt: skip
        first = changed[0]
        lines.append(
            f"{path.name}: {len(changed)} of {len(old)} lines differ from the "
            f"shipped {shipped}; first, line {first + 1}:"
        )
        lines.append(f"  - {old[first] if first < len(old) else '(none)'}")
        lines.append(f"  + {new[first] if first < len(new) else '(none)'}")
    return lines


def _print_differences(paths) -> None:
    print("against the shipped data:")
    for line in describe_differences(paths):
        print(f"  {line}")


def _print_variance(variance) -> None:
    print(
        f"explained variance: synergies 1-2 {100 * variance[:2].sum():.1f} %, "
        f"1-3 {100 * variance[:3].sum():.1f} % "
        f"(each: {', '.join(f'{100 * v:.1f}' for v in variance[:3])} %)"
    )


def _report(result) -> int:
    """The variance the synergies explain, the files written and how they
    differ from the shipped ones."""
    _print_variance(result.basis.explained_variance)
    for path in result.paths:
        print(f"wrote {path}")
    _print_differences(result.paths)
    return 0


def _run_paradigmatic(folder: Path) -> int:
    start = time.perf_counter()
    result = default_synergies.write_default_synergies(folder)
    # The files go into place (together) before they are announced and read.
    outputs.commit()
    elapsed = time.perf_counter() - start
    print(
        f"solved {len(result.tasks)} grasp postures in {elapsed:.1f} s; "
        f"max contact residual {1e3 * result.residuals.max():.2e} mm"
    )
    return _report(result)


def _run_s5fh(folder: Path) -> int:
    result = grasp_library.write_s5fh_synergies(folder)
    outputs.commit()
    transform = result.transform
    print(
        f"mapped {len(result.library)} grasps onto the S5FH in "
        f"{result.elapsed:.1f} s (scale {transform.scale:.4f}, "
        f"c_h {np.round(1e3 * transform.c_h, 3).tolist()} mm, "
        f"c_r {np.round(1e3 * transform.c_r, 3).tolist()} mm)"
    )
    print("fingertip residuals of the employed fingers (mm):")
    for grasp_type in grasp_tasks.GRASP_TYPES:
        residuals = np.concatenate(
            [
                e.fingertip_residuals
                for e in result.library
                if e.grasp_type == grasp_type
            ]
        )
        print(
            f"  {grasp_type:21s} median {1e3 * np.median(residuals):5.1f}, "
            f"max {1e3 * residuals.max():5.1f}"
        )
    return _report(result)
