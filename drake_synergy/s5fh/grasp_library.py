"""The S5FH synergy subspace and pre-shape grasp library (Ficuciello et al. §III-IV).

The principal components of the mapped motor vectors give the synergy
matrix S_s (9 x 3) and the offset m̄ of m = S_s sigma + m̄. The library
holds, per grasp, the motor vector, its synergy coordinates
sigma = S_s⁺ (m - m̄) and the fingertips x_d of its 3-synergy
approximation, from which the controller's pre-shape x_d is chosen.

The shipped files (``drake_synergy/data``) are written by
``write_s5fh_synergies``; ``data/README.md`` describes the derivation.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.resources
import json
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from drake_synergy.hands import models
from drake_synergy.replay import write_atomically
from drake_synergy.s5fh.grasp_mapping import (
    HAND_NAME,
    REGULARISATION,
    S5fhMotorKinematics,
    SimilarityTransform,
    _read_only,
    palm_similarity,
    solve_motor_grasp,
)
from drake_synergy.synergies import grasp_postures, grasp_tasks
from drake_synergy.synergies.basis import SynergyBasis, pca

MOTOR_GRASPS_FILE = "s5fh_motor_grasps.csv"
SYNERGIES_FILE = "s5fh_synergies.csv"
LIBRARY_FILE = "s5fh_grasp_library.json"
N_SYNERGIES = 3
NUMBER_FORMAT = "%.12e"
_EXPLAINED_VARIANCE_TAG = "explained_variance,"


# The motors that neither flex nor extend a finger: positive synergy-1
# activation flexes the other seven on balance (the hand closes).
NON_FLEXION_MOTORS = ("thumb_opposition", "spread")


def flexion_weights(spec: models.HandSpec) -> np.ndarray:
    """(9,) ones on the flexion motors, zeros on ``NON_FLEXION_MOTORS``."""
    return np.array([0.0 if n in NON_FLEXION_MOTORS else 1.0 for n in spec.motor_names])


def derive_s5fh_synergies(motor_vectors, n: int = N_SYNERGIES) -> SynergyBasis:
    """The first n principal components S_s of mapped motor vectors (k, 9),
    with the offset m̄ (their mean); positive synergy-1 activation closes
    the hand (see ``flexion_weights``)."""
    spec = models.hand_spec(HAND_NAME)
    motor_vectors = np.asarray(motor_vectors, dtype=float)
    return pca(
        motor_vectors,
        n,
        joint_names=spec.motor_names,
        source=f"PCA of {len(motor_vectors)} grasps of the "
        f"{grasp_tasks.HAND_NAME} mapped onto the {HAND_NAME} "
        "(drake_synergy.s5fh.grasp_library)",
        flexion_weights=flexion_weights(spec),
    )


def synergy_coordinates(m, S_s, m_bar) -> np.ndarray:
    """sigma = S_s⁺ (m - m̄), the least-squares inverse of m = S_s sigma + m̄.

    Args:
        m: motor positions (9,) or (k, 9), rad.
        S_s: synergy matrix (9, n_s).
        m_bar: offset (9,), rad.
    """
    S_s = np.asarray(S_s, dtype=float)
    m = np.asarray(m, dtype=float)
    if m.shape[-1:] != (S_s.shape[0],):
        raise ValueError(f"m must have shape (..., {S_s.shape[0]}), got {m.shape}")
    return (m - m_bar) @ np.linalg.pinv(S_s).T


def synergy_motor_vector(sigma, S_s, m_bar, lower, upper) -> np.ndarray:
    """m = S_s sigma + m̄ clipped to the motor range [lower, upper]."""
    return np.clip(S_s @ np.asarray(sigma, dtype=float) + m_bar, lower, upper)


@dataclasses.dataclass(frozen=True, eq=False)
class PreshapeEntry:
    """One grasp of the S5FH grasp library.

    Attributes:
        task: the grasp task's name (``grasp_tasks.GRASP_TASKS``).
        grasp_type: one of ``grasp_tasks.GRASP_TYPES``.
        shape: one of ``grasp_tasks.SHAPES`` (named relative to the hand,
            so the same for both hands).
        size: centre-to-surface distance scaled to the S5FH (m).
        position_in_palm: the mapped object centre (3,), palm frame (m).
        fingers: the employed fingers, thumb first.
        motor_vector: the mapped motor positions m (9,), rad.
        sigma: S_s⁺ (m - m̄) (3,).
        x_d: the five fingertips (15,) at m₃ = S_s sigma + m̄ clipped to the
            motor range, palm frame (m).
        mapped_fingertips: the human fingertips mapped into the S5FH palm
            frame (15,), m; the employed ones are the inverse kinematics'
            targets.
        fingertip_residuals: |x_f(m) - mapped target| per employed finger (m).
    """

    task: str
    grasp_type: str
    shape: str
    size: float
    position_in_palm: np.ndarray
    fingers: tuple[str, ...]
    motor_vector: np.ndarray
    sigma: np.ndarray
    x_d: np.ndarray
    mapped_fingertips: np.ndarray
    fingertip_residuals: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class S5fhGenerationResult:
    """What ``write_s5fh_synergies`` wrote and found."""

    paths: tuple[Path, ...]
    basis: SynergyBasis
    transform: SimilarityTransform
    library: tuple[PreshapeEntry, ...]
    elapsed: float


def solve_human_postures(
    tasks: tuple[grasp_tasks.GraspTask, ...] = grasp_tasks.GRASP_TASKS,
) -> list[grasp_tasks.GraspPosture]:
    """The paradigmatic-hand postures of the catalogue (as
    ``grasp_postures.generate_postures`` solves them), with their object
    centres and fingertips."""
    plant, context, spec, instance = grasp_postures.make_hand_plant()
    return [
        grasp_postures.solve_posture(task, plant, context, spec, instance)
        for task in tasks
    ]


def build_library(
    postures: Sequence[grasp_tasks.GraspPosture],
    transform: SimilarityTransform,
    calculator: S5fhMotorKinematics,
) -> tuple[tuple[PreshapeEntry, ...], SynergyBasis]:
    """Maps every human posture onto the S5FH, runs the PCA and fills in
    sigma and x_d: the library and its synergy basis."""
    mapped = []
    for posture in postures:
        targets = transform.apply(posture.fingertip_positions)
        m, residuals = solve_motor_grasp(calculator, targets, posture.task.fingers)
        mapped.append((posture, targets, m, residuals))
    basis = derive_s5fh_synergies([m for _, _, m, _ in mapped])
    library = []
    for posture, targets, m, residuals in mapped:
        task = posture.task
        sigma = synergy_coordinates(m, basis.S, basis.mean)
        m_3 = synergy_motor_vector(
            sigma, basis.S, basis.mean, calculator.lower, calculator.upper
        )
        library.append(
            PreshapeEntry(
                task=task.name,
                grasp_type=task.grasp_type,
                shape=task.shape,
                size=transform.scale * task.size,
                position_in_palm=_read_only(transform.apply(posture.p_PO)),
                fingers=task.fingers,
                motor_vector=_read_only(m),
                sigma=_read_only(sigma),
                x_d=_read_only(calculator.tips(m_3).ravel()),
                mapped_fingertips=_read_only(targets.ravel()),
                fingertip_residuals=_read_only(residuals),
            )
        )
    return tuple(library), basis


# --- text of the data files ---------------------------------------------------


def _format_row(values) -> str:
    return ",".join(NUMBER_FORMAT % v for v in values)


def motor_grasps_text(library: Sequence[PreshapeEntry]) -> str:
    """CSV text, one row per grasp: task, grasp type, m1..m9 (rad).
    ``numpy.loadtxt(path, delimiter=",", usecols=range(2, 11))`` reads the
    motors back."""
    spec = models.hand_spec(HAND_NAME)
    lines = [
        f"# Grasps of the {grasp_tasks.HAND_NAME} mapped onto the {HAND_NAME}: "
        "motor positions (rad), one task a row (drake_synergy.s5fh.grasp_library)",
        "# task,grasp_type," + ",".join(spec.motor_names),
    ]
    lines.extend(
        f"{entry.task},{entry.grasp_type}," + _format_row(entry.motor_vector)
        for entry in library
    )
    return "\n".join(lines) + "\n"


def synergies_text(basis: SynergyBasis) -> str:
    """CSV text: one row per motor m1..m9, columns S_s (one per synergy) and
    m̄ last; the comments hold the provenance and the explained variance."""
    lines = [
        f"# drake_synergy S5FH motor synergies: {basis.source}",
        "# " + _EXPLAINED_VARIANCE_TAG + _format_row(basis.explained_variance),
        "# rows: " + ",".join(basis.joint_names),
        "# columns: " + ",".join(f"S_s_{k + 1}" for k in range(basis.n_z)) + ",m_bar",
    ]
    lines.extend(
        _format_row([*row, mean]) for row, mean in zip(basis.S, basis.mean, strict=True)
    )
    return "\n".join(lines) + "\n"


def _json_value(value, indent: str) -> str:
    """JSON text with fixed number formatting; lists of numbers or strings
    stay on one line."""
    if isinstance(value, dict):
        inner = indent + "  "
        items = [
            f"{inner}{json.dumps(k)}: {_json_value(v, inner)}" for k, v in value.items()
        ]
        return "{\n" + ",\n".join(items) + "\n" + indent + "}"
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, list | tuple):
        if all(isinstance(v, float | int | str) for v in value):
            return "[" + ", ".join(_json_value(v, indent) for v in value) + "]"
        inner = indent + "  "
        items = [inner + _json_value(v, inner) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + indent + "]"
    if isinstance(value, float):
        return NUMBER_FORMAT % value
    return json.dumps(value)


def library_text(
    library: Sequence[PreshapeEntry],
    transform: SimilarityTransform,
    calculator: S5fhMotorKinematics,
) -> str:
    """JSON text of the grasp library (see data/README.md)."""
    document = {
        "description": f"Pre-shape grasp library of the {HAND_NAME}: grasps of "
        f"the {grasp_tasks.HAND_NAME} mapped onto it by their fingertips "
        "(drake_synergy.s5fh.grasp_library)",
        "frame": "S5FH palm base frame (fingers along +y, flexion towards +z, "
        "thumb on the +x side)",
        "units": "m, rad",
        "motor_names": list(calculator.spec.motor_names),
        "motor_lower": calculator.lower,
        "motor_upper": calculator.upper,
        "synergies_file": SYNERGIES_FILE,
        "similarity_transform": {
            "equation": "p_r = c_r + scale R (p_h - c_h)",
            "R": transform.rotation,
            "scale": transform.scale,
            "c_h": transform.c_h,
            "c_r": transform.c_r,
        },
        "regularisation": REGULARISATION,
        "grasps": [
            {
                "task": entry.task,
                "grasp_type": entry.grasp_type,
                "object": {
                    "shape": entry.shape,
                    "size": entry.size,
                    "position_in_palm": entry.position_in_palm,
                },
                "fingers": list(entry.fingers),
                "motor_vector": entry.motor_vector,
                "sigma": entry.sigma,
                "x_d": entry.x_d,
                "mapped_fingertips": entry.mapped_fingertips,
                "fingertip_residuals": entry.fingertip_residuals,
            }
            for entry in library
        ],
    }
    return _json_value(document, "") + "\n"


def write_s5fh_synergies(output_dir) -> S5fhGenerationResult:
    """Solves the human grasp catalogue, maps it onto the S5FH and writes
    the motor grasps, the synergies and the grasp library (each atomically:
    a temporary file beside it, then a rename).

    Args:
        output_dir: an existing, writable folder.
    """
    folder = Path(output_dir)
    if not folder.is_dir():
        raise ValueError(f"output_dir must be an existing folder, got {folder}")
    start = time.perf_counter()
    postures = solve_human_postures()
    transform = palm_similarity()
    calculator = S5fhMotorKinematics()
    library, basis = build_library(postures, transform, calculator)
    paths = (
        write_atomically(folder / MOTOR_GRASPS_FILE, motor_grasps_text(library)),
        write_atomically(folder / SYNERGIES_FILE, synergies_text(basis)),
        write_atomically(
            folder / LIBRARY_FILE, library_text(library, transform, calculator)
        ),
    )
    elapsed = time.perf_counter() - start
    return S5fhGenerationResult(paths, basis, transform, library, elapsed)


# --- the shipped data ---------------------------------------------------------


def data_file(name: str) -> Path:
    """A file of the installed package's ``drake_synergy/data`` folder."""
    installed = Path(str(importlib.resources.files("drake_synergy"))) / "data" / name
    if installed.is_file():
        return installed
    # A source checkout on PYTHONPATH: the folder beside this module.
    return Path(__file__).resolve().parents[1] / "data" / name


@functools.cache
def load_s5fh_synergies() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The shipped S5FH motor synergies.

    Returns:
        (S_s (9, 3), m̄ (9,) rad, explained-variance fractions (3,)), read
        only.
    """
    path = data_file(SYNERGIES_FILE)
    table = np.loadtxt(path, delimiter=",", comments="#", ndmin=2)
    with open(path) as text:
        tagged = [
            line.lstrip("# ").strip()
            for line in text
            if line.startswith("# " + _EXPLAINED_VARIANCE_TAG)
        ]
    if not tagged or table.shape != (len(models.hand_spec(HAND_NAME).motor_names), 4):
        raise ValueError(
            f"{path} must hold 9 rows of 4 columns and an "
            f"'# {_EXPLAINED_VARIANCE_TAG}...' line"
        )
    variance = [float(v) for v in tagged[0][len(_EXPLAINED_VARIANCE_TAG) :].split(",")]
    return _read_only(table[:, :3]), _read_only(table[:, 3]), _read_only(variance)


def _entry_from_json(grasp: dict) -> PreshapeEntry:
    return PreshapeEntry(
        task=grasp["task"],
        grasp_type=grasp["grasp_type"],
        shape=grasp["object"]["shape"],
        size=float(grasp["object"]["size"]),
        position_in_palm=_read_only(grasp["object"]["position_in_palm"]),
        fingers=tuple(grasp["fingers"]),
        motor_vector=_read_only(grasp["motor_vector"]),
        sigma=_read_only(grasp["sigma"]),
        x_d=_read_only(grasp["x_d"]),
        mapped_fingertips=_read_only(grasp["mapped_fingertips"]),
        fingertip_residuals=_read_only(grasp["fingertip_residuals"]),
    )


@functools.cache
def load_library() -> tuple[PreshapeEntry, ...]:
    """The shipped grasp library, one entry per grasp task, in the
    catalogue's order."""
    with open(data_file(LIBRARY_FILE)) as text:
        document = json.load(text)
    return tuple(_entry_from_json(grasp) for grasp in document["grasps"])


def select_preshape(
    grasp_type: str,
    shape: str,
    size: float,
    library: Sequence[PreshapeEntry] | None = None,
) -> PreshapeEntry:
    """The library grasp closest to a target grasp: the feedforward term's
    choice of §IV.

    Among the entries of the same grasp type, those of the same shape if
    there are any, the one of the nearest size (the first in library order
    on ties).

    Args:
        grasp_type: one of ``grasp_tasks.GRASP_TYPES``.
        shape: one of ``grasp_tasks.SHAPES``.
        size: the object's centre-to-surface distance (m), > 0.
        library: the entries to choose from (default: ``load_library()``).
    """
    if grasp_type not in grasp_tasks.GRASP_TYPES:
        raise ValueError(
            f"grasp_type must be one of {list(grasp_tasks.GRASP_TYPES)}, "
            f"got {grasp_type!r}"
        )
    if shape not in grasp_tasks.SHAPES:
        raise ValueError(
            f"shape must be one of {list(grasp_tasks.SHAPES)}, got {shape!r}"
        )
    if not (np.isfinite(size) and size > 0.0):
        raise ValueError(f"size must be a finite distance > 0 m, got {size}")
    entries = load_library() if library is None else tuple(library)
    candidates = [e for e in entries if e.grasp_type == grasp_type]
    if not candidates:
        raise ValueError(f"library holds no grasp of type {grasp_type!r}")
    same_shape = [e for e in candidates if e.shape == shape]
    candidates = same_shape or candidates
    return min(candidates, key=lambda e: abs(e.size - size))
