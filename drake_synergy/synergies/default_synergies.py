"""The default synergies: the principal components of the catalogue's postures.

The synthetic counterpart of Santello et al.'s postural synergies on the
paradigmatic hand model. The shipped data (``drake_synergy/data``) are
written by ``write_default_synergies``; ``data/README.md`` describes the
derivation.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from drake_synergy.replay import write_atomically
from drake_synergy.synergies.basis import PARADIGMATIC_JOINT_NAMES, SynergyBasis, pca
from drake_synergy.synergies.grasp_postures import flexion_weights, generate_postures
from drake_synergy.synergies.grasp_tasks import HAND_NAME, GraspTask

POSTURES_FILE = "paradigmatic_postures.csv"
SYNERGIES_FILE = "paradigmatic_synergies.csv"
MEAN_FILE = "paradigmatic_mean.csv"
# Principal components written to the synergy file: all 16 of the coupled
# posture space (the 4 DIP joints follow their PIP joints, so the postures
# span at most 20 - 4 directions; the last 4 of 20 carry no variance).
SHIPPED_SYNERGIES = 16
NUMBER_FORMAT = "%.12e"


def derive_synergies(postures: np.ndarray, n: int) -> SynergyBasis:
    """The first n principal components of paradigmatic-hand postures (m, 20);
    positive synergy-1 activation closes the hand (see ``flexion_weights``)."""
    return pca(
        postures,
        n,
        joint_names=PARADIGMATIC_JOINT_NAMES,
        source=f"PCA of {len(postures)} grasp postures of the {HAND_NAME} "
        "(drake_synergy.synergies.grasp_postures)",
        flexion_weights=flexion_weights(),
    )


def _format_row(values) -> str:
    return ",".join(NUMBER_FORMAT % v for v in values)


def postures_text(postures: np.ndarray, tasks: tuple[GraspTask, ...]) -> str:
    """CSV text, one row per task: name, grasp type, then q1..q20 (rad).
    ``numpy.loadtxt(path, delimiter=",", usecols=range(2, 22))`` reads the
    angles back."""
    lines = [
        f"# Grasp postures of the {HAND_NAME} (rad), one task a row "
        "(drake_synergy.synergies.grasp_postures)",
        "# task,grasp_type," + ",".join(PARADIGMATIC_JOINT_NAMES),
    ]
    lines.extend(
        f"{task.name},{task.grasp_type}," + _format_row(q)
        for task, q in zip(tasks, postures, strict=True)
    )
    return "\n".join(lines) + "\n"


def synergies_text(basis: SynergyBasis) -> str:
    """CSV text of S: one row per joint q1..q20, one column per synergy; the
    comment lines hold the provenance and the explained-variance fractions."""
    lines = [
        f"# drake_synergy default synergies: {basis.source}",
        "# explained_variance," + _format_row(basis.explained_variance),
        "# rows: " + ",".join(basis.joint_names),
    ]
    lines.extend(_format_row(row) for row in basis.S)
    return "\n".join(lines) + "\n"


def mean_text(basis: SynergyBasis) -> str:
    """CSV text of the mean posture: one row of q1..q20 (rad)."""
    return (
        f"# Mean grasp posture of the {HAND_NAME} (rad): "
        + ",".join(basis.joint_names)
        + "\n"
        + _format_row(basis.mean)
        + "\n"
    )


@dataclasses.dataclass(frozen=True, eq=False)
class GenerationResult:
    """What ``write_default_synergies`` wrote and found."""

    paths: tuple[Path, ...]
    basis: SynergyBasis
    tasks: tuple[GraspTask, ...]
    residuals: np.ndarray


def write_default_synergies(output_dir, n: int = SHIPPED_SYNERGIES) -> GenerationResult:
    """Solves the catalogue and writes the posture, synergy and mean files
    (each atomically: a temporary file beside it, then a rename).

    Args:
        output_dir: an existing, writable folder.
        n: principal components to write, 1 <= n <= 20.
    """
    folder = Path(output_dir)
    if not folder.is_dir():
        raise ValueError(f"output_dir must be an existing folder, got {folder}")
    postures, tasks, residuals = generate_postures()
    basis = derive_synergies(postures, n)
    paths = (
        write_atomically(folder / POSTURES_FILE, postures_text(postures, tasks)),
        write_atomically(folder / SYNERGIES_FILE, synergies_text(basis)),
        write_atomically(folder / MEAN_FILE, mean_text(basis)),
    )
    return GenerationResult(paths, basis, tasks, residuals)
