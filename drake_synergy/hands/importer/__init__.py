"""Import a third-party robot-hand model (URDF, SDF or MJCF) as a hand
description: a YAML file naming the palm, the fingertips, the joints and
their couplings, next to a converted copy of the model that Drake 1.51 loads
as given (OBJ meshes, one actuator per independent joint, nothing that Drake
ignores or warns about).

Everything is built in a hidden temporary folder inside the output folder
and moved into place only when the converted model has loaded in Drake, so
a failed import leaves the output folder as it was."""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from drake_synergy import outputs
from drake_synergy.hands.importer import description_yaml, formats, guess
from drake_synergy.hands.importer.common import Record
from drake_synergy.hands.importer.describe import describe, provenance

__all__ = ["ImportResult", "import_hand"]


@dataclass
class ImportResult:
    yaml_path: Path
    model_path: Path
    steps: list[str] = field(default_factory=list)
    guesses: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    description: dict = field(default_factory=dict)


def default_name(model: Path) -> str:
    return re.sub(r"[^a-z0-9_]+", "_", model.stem.lower()).strip("_") or "hand"


def _check_inputs(model, out_dir, name, fingertips, force) -> None:
    if not model.is_file():
        raise ValueError(f"model file not found: {model}")
    if model.suffix.lower() not in formats.EXTENSIONS:
        known = ", ".join(sorted(formats.EXTENSIONS))
        raise ValueError(f"unknown model extension {model.suffix!r} (known: {known})")
    if not re.fullmatch(r"[a-z0-9_]+", name):
        raise ValueError(f"--name {name!r}: use lower-case letters, digits and _")
    if fingertips is not None:
        if len(fingertips) < 3:
            raise ValueError(
                f"--fingertips: a hand needs 3 or more fingertips, got "
                f"{len(fingertips)} ({', '.join(fingertips) or 'none'})"
            )
        if len(set(fingertips)) != len(fingertips):
            raise ValueError("--fingertips: a body is named twice")
    if out_dir.exists() and not out_dir.is_dir():
        raise ValueError(f"--out {out_dir} is not a folder")
    existing = [p for p in (out_dir / f"{name}.yaml", out_dir / name) if p.exists()]
    if existing and not force:
        raise ValueError(
            f"{existing[0]} exists; use --force to overwrite it (or another --name)"
        )


def import_hand(
    model,
    out_dir,
    *,
    name: str | None = None,
    palm: str | None = None,
    fingertips: list[str] | None = None,
    force: bool = False,
    log: Callable[[str], None] = print,
) -> ImportResult:
    """Converts ``model`` into ``out_dir``/NAME/ and writes
    ``out_dir``/NAME.yaml; prints every step and guess through ``log``.
    Raises ValueError (one line) on bad input, before writing anything."""
    model, out_dir = Path(model), Path(out_dir)
    name = name or default_name(model)
    _check_inputs(model, out_dir, name, fingertips, force)
    record = Record(log)
    kind = formats.EXTENSIONS[model.suffix.lower()]
    record.step(f"read {model} as {kind.upper()}")
    source = formats.read(model, record)
    palm, palm_body, tips = guess.palm_and_tips(
        source.tree, source.frames, palm, fingertips, record
    )
    created = not out_dir.exists()
    out_dir.mkdir(parents=True, exist_ok=True)
    temp = Path(tempfile.mkdtemp(prefix=f".{name}.", dir=out_dir))
    try:
        (temp / name).mkdir()
        converted = formats.convert(source, palm_body, temp / name, name, record)
        description = describe(source, converted, palm, tips, name, record)
        header = provenance(model, name, palm, tips)
        sections = {
            "steps": record.steps,
            "guesses (edit the fields below if they are wrong)": record.guesses,
            "warnings": record.warnings,
            "couplings": [converted.kept_in_model],
        }
        text = description_yaml.render(description, header, sections)
        (temp / f"{name}.yaml").write_text(text)
        # Both in place and noted as written, or neither (Ctrl-C waits).
        with outputs.shielded():
            _move_into_place(temp, out_dir, name)
            outputs.note_written([out_dir / f"{name}.yaml", out_dir / name])
            created = False  # the folder holds the outputs now
    except BaseException:
        shutil.rmtree(temp, ignore_errors=True)
        if created:
            shutil.rmtree(out_dir, ignore_errors=True)
        raise
    shutil.rmtree(temp, ignore_errors=True)
    model_path = out_dir / name / converted.model_path.name
    log(f"wrote {out_dir / f'{name}.yaml'} and {model_path}")
    return ImportResult(
        out_dir / f"{name}.yaml",
        model_path,
        record.steps,
        record.guesses,
        record.warnings,
        description,
    )


def _move_into_place(temp: Path, out_dir: Path, name: str) -> None:
    """Old outputs are first moved into ``temp`` (deleted with it), so that
    the new ones replace them whole."""
    old = temp / ".old"
    old.mkdir()
    for item in (f"{name}.yaml", name):
        if (out_dir / item).exists():
            os.replace(out_dir / item, old / item)
    os.replace(temp / name, out_dir / name)
    os.replace(temp / f"{name}.yaml", out_dir / f"{name}.yaml")
