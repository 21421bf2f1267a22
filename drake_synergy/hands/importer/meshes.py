"""Mesh conversion to OBJ with trimesh, and package:// resolution.

Drake's MJCF parser reads only OBJ meshes and its convex hulls need OBJ (or
VTK/glTF), so every mesh of an imported model is rewritten as OBJ. A mesh's
scale is baked into the vertices so that the converted model needs no scale
attribute (Drake's parsers handle non-uniform scales unevenly)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

from drake_synergy.hands.importer.common import Record, format_float


def find_packages(model: Path) -> dict[str, Path]:
    """The packages (name -> folder) whose package.xml sits in the model's
    folder or any folder above it; the nearest one wins for a given name."""
    packages: dict[str, Path] = {}
    for folder in [model.parent, *model.parent.parents]:
        manifest = folder / "package.xml"
        if manifest.is_file():
            try:
                name = ET.parse(manifest).getroot().findtext("name")
            except ET.ParseError:
                name = None
            packages.setdefault((name or folder.name).strip(), folder)
            packages.setdefault(folder.name, folder)
    return packages


def resolve_uri(uri: str, base: Path, packages: dict[str, Path]) -> Path:
    """The file that a mesh reference names: package://, model://, file:// or
    a path relative to ``base``."""
    match = re.match(r"^(package|model)://([^/]+)/(.*)$", uri)
    if match:
        package, rest = match.group(2), match.group(3)
        if package not in packages:
            known = ", ".join(sorted(packages)) or "none"
            raise ValueError(
                f"mesh {uri!r}: package {package!r} not found in a package.xml "
                f"above the model (packages found: {known})"
            )
        return packages[package] / rest
    if uri.startswith("file://"):
        return Path(uri[len("file://") :])
    path = Path(uri)
    return path if path.is_absolute() else base / path


class MeshConverter:
    """Writes each (source file, scale) once as OBJ under ``folder`` and
    returns its path relative to the converted model."""

    def __init__(self, folder: Path, model_dir: Path, record: Record):
        self.folder = folder
        self.model_dir = model_dir
        self.record = record
        self.written: dict[tuple[Path, tuple[float, ...]], str] = {}
        self.names: set[str] = set()

    def convert(self, source: Path, scale: list[float] | None = None) -> str:
        scale3 = tuple(scale or (1.0, 1.0, 1.0))
        if len(scale3) == 1:
            scale3 = scale3 * 3
        key = (source.resolve(), scale3)
        if key in self.written:
            return self.written[key]
        if not source.is_file():
            raise ValueError(f"mesh file not found: {source}")
        name = re.sub(r"[^A-Za-z0-9_.-]", "_", source.stem)
        if scale3 != (1.0, 1.0, 1.0):
            shown = scale3[:1] if len(set(scale3)) == 1 else scale3
            name += "_x" + "_".join(format_float(s) for s in shown)
        base, count = name, 1
        while name in self.names:
            count += 1
            name = f"{base}_{count}"
        self.names.add(name)
        target = self.folder / f"{name}.obj"
        self.folder.mkdir(parents=True, exist_ok=True)
        self._write(source, target, scale3)
        relative = target.relative_to(self.model_dir).as_posix()
        self.written[key] = relative
        return relative

    def _write(self, source: Path, target: Path, scale: tuple[float, ...]) -> None:
        import numpy as np
        import trimesh

        try:
            mesh = trimesh.load(str(source), force="mesh", process=False)
        except Exception as error:  # trimesh raises many kinds
            message = str(error).splitlines()[0] if str(error) else type(error).__name__
            raise ValueError(f"cannot read mesh {source}: {message}") from None
        if len(mesh.vertices) == 0:
            raise ValueError(f"mesh {source} has no vertices")
        if scale != (1.0, 1.0, 1.0):
            mesh.apply_transform(np.diag([*scale, 1.0]))
        mesh.export(str(target), file_type="obj", include_texture=False)

    def summary(self) -> str:
        scaled = sum(1 for _, s in self.written if s != (1.0, 1.0, 1.0))
        return (
            f"converted {len(self.written)} meshes to OBJ with trimesh "
            f"({scaled} with their scale baked into the vertices)"
        )
