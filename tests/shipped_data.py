"""The data files the package ships (drake_synergy/data), as the tests read
and compare them."""

from __future__ import annotations

import csv
import importlib.resources
from pathlib import Path

DATA = Path(str(importlib.resources.files("drake_synergy"))) / "data"


def csv_rows(name: str) -> list[list[str]]:
    """The rows of the shipped CSV file ``name``, its comment lines left out."""
    with open(DATA / name) as text:
        return [row for row in csv.reader(text) if not row[0].startswith("#")]


def assert_regenerated(folder: Path, names) -> None:
    """``folder`` holds the files ``names``, each byte for byte the shipped
    one, and nothing else (no temporary file left behind)."""
    for name in names:
        assert (folder / name).read_bytes() == (DATA / name).read_bytes(), name
    written = sorted(p.name for p in folder.iterdir())
    assert written == sorted(names), written
