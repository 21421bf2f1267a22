"""One interface over the model formats: read a model (its body tree, for the
guesses and the name checks, before anything is written), then convert it
into a folder."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from drake_synergy.hands.importer import mjcf, mjcf_clean, mjcf_convert, sdf, urdf
from drake_synergy.hands.importer.common import BodyTree, Coupling, Record
from drake_synergy.hands.importer.meshes import MeshConverter, find_packages

EXTENSIONS = {".xml": "mjcf", ".mjcf": "mjcf", ".urdf": "urdf", ".sdf": "sdf"}


@dataclass
class Source:
    kind: str
    path: Path
    root: ET.Element
    tree: BodyTree
    frames: dict[str, str] = field(default_factory=dict)  # frame -> its body
    sites: dict[str, list[tuple[str, list[float]]]] = field(default_factory=dict)
    defaults: mjcf.Defaults | None = None
    compiler: dict[str, str] = field(default_factory=dict)


@dataclass
class Converted:
    model_path: Path
    couplings: list[Coupling]
    efforts: dict[str, tuple[float, str]]  # independent joint -> (limit, rule)
    not_converted: list[str]
    kept_in_model: str  # how the couplings appear in the converted model


def read(path: Path, record: Record) -> Source:
    kind = EXTENSIONS[path.suffix.lower()]
    if kind == "mjcf":
        root = mjcf.load(path, record)
        compiler = mjcf.merge_compilers(root, path.parent)
        defaults = mjcf.Defaults(root)
        tree = mjcf.body_tree(root, defaults)
        sites = {}
        for body in root.find("worldbody").iter("body"):
            found = []
            for site in body.findall("site"):
                pos = defaults.get(site, "pos", "0 0 0")
                found.append((site.get("name", ""), [float(v) for v in pos.split()]))
            sites[body.get("name")] = found
        return Source(kind, path, root, tree, {}, sites, defaults, compiler)
    if kind == "urdf":
        root, tree, frames = urdf.read(path)
        return Source(kind, path, root, tree, frames)
    root, tree = sdf.read(path)
    return Source(kind, path, root, tree)


def convert(
    source: Source, palm_body: str, model_dir: Path, name: str, record: Record
) -> Converted:
    """Writes the converted model and its OBJ meshes into ``model_dir``."""
    converter = MeshConverter(model_dir / "meshes", model_dir, record)
    root, tree = source.root, source.tree
    if source.kind == "mjcf":
        defaults = source.defaults
        autolimits = source.compiler.get("autolimits", "true") == "true"
        dropped = mjcf.make_palm_root(root, defaults, tree, palm_body, record)
        joints = {j for b in tree.order for j, _ in tree.joints[b]}
        actuated = {a.get("joint") for g in root.findall("actuator") for a in g}
        couplings, notes, tendon_leader = mjcf_convert.find_couplings(
            root, defaults, joints, actuated, autolimits, record
        )
        efforts = mjcf_convert.replace_actuators(
            root, defaults, tree, couplings, tendon_leader, autolimits, record
        )
        mjcf_convert.fix_masses(root, defaults, record)
        mjcf_clean.collision_masks(root, defaults, record)
        mjcf_clean.clean(root, record)
        mjcf_clean.drop_unused_meshes(root, defaults, record)
        mesh_dir = Path(source.compiler["meshdir"])
        mjcf_convert.convert_meshes(root, defaults, mesh_dir, converter)
        model_path = model_dir / f"{name}.xml"
        mjcf_convert.write(root, model_path, name)
        del dropped
        kept = (
            "not in the converted model (Drake drops MJCF tendons and equalities): "
            "whoever loads this description must add them"
        )
    elif source.kind == "urdf":
        palm_link = source.frames.get(palm_body, palm_body)
        dropped = urdf.cut_to_palm(root, tree, palm_link, record)
        couplings, efforts = urdf.couplings_and_transmissions(
            root, tree, dropped, record
        )
        notes = []
        urdf.fix_masses(root, record)
        urdf.clean(root, record)
        packages = find_packages(source.path)
        urdf.convert_meshes(root, source.path.parent, packages, converter)
        model_path = model_dir / f"{name}.urdf"
        urdf.write(root, model_path, name)
        kept = (
            "kept as <mimic> in the converted model: Drake adds their coupler "
            "constraints itself (discrete SAP plant)"
        )
    else:
        couplings, efforts = sdf.convert(root, tree, palm_body, record)
        notes = []
        packages = find_packages(source.path)
        sdf.convert_meshes(root, source.path.parent, packages, converter)
        model_path = model_dir / f"{name}.sdf"
        sdf.write(root, model_path, name)
        kept = "kept as <mimic> in the converted model"
    record.step(converter.summary())
    for note in notes:
        record.step(f"not converted: {note}")
    return Converted(model_path, couplings, efforts, notes, kept)
