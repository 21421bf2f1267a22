"""Reading and converting a single-model SDFormat file for Drake 1.51.

Drake's SDFormat parser adds an actuator for every joint whose <limit
<effort>> is not 0 (a missing effort, -1, means unlimited), so an independent
joint gets a finite effort and a follower of a <mimic> gets 0 (no actuator).
Link poses are in the model frame; after the palm cut the palm keeps its pose
and the hand description's weld fixes it."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from drake_synergy.hands.importer.common import (
    DEFAULT_EFFORT,
    MOVING_JOINT_TYPES,
    BodyTree,
    Coupling,
    Record,
    format_float,
)
from drake_synergy.hands.importer.meshes import MeshConverter, resolve_uri


def read(path: Path) -> tuple[ET.Element, BodyTree]:
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as error:
        raise ValueError(f"{path} does not parse as XML: {error}") from None
    models = root.findall("model")
    if root.tag != "sdf" or len(models) != 1 or models[0].find("model") is not None:
        raise ValueError(f"{path}: only an <sdf> with one (non-nested) <model>")
    model = models[0]
    parent = {}
    for joint in model.findall("joint"):
        parent[joint.findtext("child").strip()] = (
            joint.findtext("parent").strip(),
            joint.get("name"),
            joint.get("type", "fixed"),
        )
    tree = BodyTree()
    for link in model.findall("link"):
        name = link.get("name")
        if name in parent and parent[name][0] != "world":
            up, joint, kind = parent[name]
            tree.add(name, up, [(joint, kind)])
        else:
            tree.add(name, None, [])
    return root, tree


def convert(
    root: ET.Element, tree: BodyTree, palm: str, record: Record
) -> tuple[list[Coupling], dict[str, tuple[float, str]]]:
    model = root.find("model")
    kept = set(tree.subtree(palm))
    dropped = [b for b in tree.order if b not in kept]
    for link in model.findall("link"):
        if link.get("name") not in kept:
            model.remove(link)
    for joint in model.findall("joint"):
        if joint.findtext("child").strip() not in kept or (
            joint.findtext("child").strip() == palm
        ):
            model.remove(joint)
    if dropped:
        record.step(f"made {palm} the root: dropped the links {', '.join(dropped)}")
    for body in dropped:
        del tree.parent[body], tree.joints[body]
        tree.order.remove(body)
    tree.parent[palm], tree.joints[palm] = None, []
    joints = {j.get("name"): j for j in model.findall("joint")}
    couplings = []
    for name, joint in joints.items():
        mimic = joint.find("axis/mimic")
        if mimic is not None and mimic.get("joint") in joints:
            couplings.append(
                Coupling(
                    name,
                    mimic.get("joint"),
                    float(mimic.findtext("multiplier", "1")),
                    float(mimic.findtext("offset", "0")),
                    f"<mimic> of {name}",
                )
            )
            record.step(f"coupling from <mimic> of {name} (kept)")
    followers = {c.follower for c in couplings}
    efforts = {}
    for name, joint in joints.items():
        if joint.get("type") not in MOVING_JOINT_TYPES:
            continue
        axis = joint.find("axis")
        if axis is None:
            axis = ET.SubElement(joint, "axis")
        limit = axis.find("limit")
        if limit is None:
            limit = ET.SubElement(axis, "limit")
        effort = limit.find("effort")
        if effort is None:
            effort = ET.SubElement(limit, "effort")
            effort.text = "-1"
        if name in followers:
            effort.text = "0"
            continue
        value = float(effort.text)
        if value <= 0:
            record.warn(f"{name} has no finite effort: {DEFAULT_EFFORT:g} assumed")
            value = DEFAULT_EFFORT
            effort.text = format_float(value)
        efforts[name] = (value, "the joint's <limit><effort>")
    record.step(f"{len(efforts)} independent joints get an actuator (their effort)")
    return couplings, efforts


def convert_meshes(
    root: ET.Element, base: Path, packages: dict[str, Path], converter: MeshConverter
) -> None:
    for mesh in root.iter("mesh"):
        uri = mesh.find("uri")
        if uri is None:
            continue
        scale_element = mesh.find("scale")
        scale = None
        if scale_element is not None:
            scale = [float(v) for v in scale_element.text.split()]
            mesh.remove(scale_element)
        path = resolve_uri(uri.text.strip(), base, packages)
        uri.text = converter.convert(path, scale)


def write(root: ET.Element, path: Path, model_name: str) -> None:
    root.find("model").set("name", model_name)
    ET.indent(root)
    ET.ElementTree(root).write(path, encoding="unicode", xml_declaration=True)
