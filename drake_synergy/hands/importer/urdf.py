"""Reading and converting a URDF model for Drake 1.51.

Drake creates an actuator only for a joint named by a <transmission> (its
SimpleTransmission form), with the joint's <limit effort> as effort limit, and
turns <mimic> into a coupler constraint itself, so mimics are kept and only
the independent joints get a transmission. A root link has no joint: Drake
leaves it free and the hand description's weld fixes it."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from drake_synergy.hands.importer.common import (
    DEFAULT_EFFORT,
    MOVING_JOINT_TYPES,
    SMALL_INERTIA,
    SMALL_MASS,
    BodyTree,
    Coupling,
    Record,
    format_float,
    physical_inertia,
)
from drake_synergy.hands.importer.meshes import MeshConverter, resolve_uri


def read(path: Path) -> tuple[ET.Element, BodyTree, dict[str, str]]:
    """(root element, body tree, extra frame name -> its link)."""
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as error:
        raise ValueError(f"{path} does not parse as XML: {error}") from None
    if root.tag != "robot":
        raise ValueError(f"{path}: the root element is <{root.tag}>, not <robot>")
    links = [link.get("name") for link in root.findall("link")]
    parent: dict[str, tuple[str, str, str]] = {}
    for joint in root.findall("joint"):
        child = joint.find("child").get("link")
        if child in parent:
            raise ValueError(f"{path}: link {child} is the child of two joints")
        parent[child] = (joint.find("parent").get("link"), joint.get("name"), joint)
    tree = BodyTree()
    for link in links:
        if link in parent:
            up, name, joint = parent[link]
            tree.add(link, up, [(name, joint.get("type", "fixed"))])
        else:
            tree.add(link, None, [])
    missing = sorted({p for p, _, _ in parent.values()} - set(links))
    if missing:
        raise ValueError(f"{path}: joints name links that do not exist: {missing}")
    frames = {f.get("name"): f.get("link") for f in root.findall("frame")}
    return root, tree, frames


def _joint(root: ET.Element, name: str) -> ET.Element:
    return next(j for j in root.findall("joint") if j.get("name") == name)


def cut_to_palm(
    root: ET.Element, tree: BodyTree, palm_link: str, record: Record
) -> set[str]:
    """Removes the links above and beside ``palm_link``; returns the names of
    the joints removed with them."""
    kept = set(tree.subtree(palm_link))
    dropped_links = [b for b in tree.order if b not in kept]
    dropped_joints = set()
    for joint in root.findall("joint"):
        # Also the palm's own joint to its (dropped) parent.
        ends = (joint.find("child").get("link"), joint.find("parent").get("link"))
        if not all(end in kept for end in ends):
            dropped_joints.add(joint.get("name"))
            root.remove(joint)
    for link in root.findall("link"):
        if link.get("name") not in kept:
            root.remove(link)
    for frame in root.findall("frame"):
        if frame.get("link") not in kept:
            root.remove(frame)
    if dropped_links:
        record.step(
            f"made {palm_link} the root: dropped {len(dropped_links)} links above "
            f"or beside it ({', '.join(dropped_links)}) and the joints "
            f"{', '.join(sorted(dropped_joints))}"
        )
    else:
        record.step(f"{palm_link} is already the root link (Drake leaves it free)")
    for body in dropped_links:
        del tree.parent[body], tree.joints[body]
        tree.order.remove(body)
    tree.parent[palm_link] = None
    tree.joints[palm_link] = []
    return dropped_joints


def couplings_and_transmissions(
    root: ET.Element, tree: BodyTree, dropped: set[str], record: Record
) -> tuple[list[Coupling], dict[str, tuple[float, str]]]:
    """The <mimic>s as couplings; a SimpleTransmission on every independent
    joint. Returns (couplings, joint -> (effort limit, its source))."""
    moving = [
        j for b in tree.order for j, t in tree.joints[b] if t in MOVING_JOINT_TYPES
    ]
    couplings = []
    for name in moving:
        joint = _joint(root, name)
        mimic = joint.find("mimic")
        if mimic is None:
            continue
        leader = mimic.get("joint")
        if leader not in moving and leader not in dropped:
            # A leader named without the model's prefix (the Alex humanoid's
            # Ability hands name index_q1 for Left_index_q1): the one moving
            # joint of the hand whose name ends in it, if there is exactly one.
            matches = [j for j in moving if j.endswith(f"_{leader}") and j != name]
            if len(matches) == 1:
                record.warn(
                    f"{name} mimics {leader}, which is no joint of the model: "
                    f"read as {matches[0]}, the one joint of the hand named so"
                )
                leader = matches[0]
                mimic.set("joint", leader)
        if leader not in moving:
            joint.remove(mimic)
            why = "was dropped" if leader in dropped else "is no joint of the hand"
            record.warn(f"{name} mimics {leader}, which {why}: now independent")
            continue
        coupling = Coupling(
            name,
            leader,
            float(mimic.get("multiplier", "1")),
            float(mimic.get("offset", "0")),
            f"<mimic> of {name}",
        )
        couplings.append(coupling)
        record.step(
            f"coupling from {coupling.source} (kept; Drake adds the coupler "
            f"constraint): {name} = {format_float(coupling.multiplier)} * {leader}"
            f" + {format_float(coupling.offset)}"
        )
    followers = {c.follower for c in couplings}
    independent = [j for j in moving if j not in followers]
    have: set[str] = set()
    removed = []
    for transmission in root.findall("transmission"):
        names = [j.get("name") for j in transmission.findall("joint")]
        kind = (transmission.findtext("type") or "").strip()
        simple = kind.endswith("SimpleTransmission") and len(names) == 1
        if not simple or names[0] not in independent or names[0] in have:
            removed.append(transmission.get("name", "?"))
            root.remove(transmission)
        else:
            have.add(names[0])
    if removed:
        record.step(
            f"removed {len(removed)} transmissions on dropped, coupled or "
            f"non-simple joints: {', '.join(removed)}"
        )
    efforts = {}
    defaulted = []
    for name in independent:
        limit = _joint(root, name).find("limit")
        if limit is None:
            limit = ET.SubElement(_joint(root, name), "limit")
        effort = float(limit.get("effort", "0") or 0)
        if effort <= 0:
            limit.set("effort", format_float(DEFAULT_EFFORT))
            defaulted.append(name)
            efforts[name] = (DEFAULT_EFFORT, "default (no <limit effort>)")
        else:
            efforts[name] = (effort, "the joint's <limit effort>")
        if name not in have:
            _add_transmission(root, name)
    if defaulted:
        record.warn(
            f"{len(defaulted)} joints without <limit effort> get effort "
            f"{DEFAULT_EFFORT:g}: {', '.join(defaulted)}"
        )
    record.step(
        f"added {len(independent) - len(have)} SimpleTransmissions (kept "
        f"{len(have)}) so that every independent joint has an actuator; effort "
        "limit from the joint's <limit effort>"
    )
    return couplings, efforts


def _add_transmission(root: ET.Element, joint: str) -> None:
    transmission = ET.SubElement(root, "transmission", {"name": f"{joint}_trans"})
    ET.SubElement(
        transmission, "type"
    ).text = "transmission_interface/SimpleTransmission"
    joint_element = ET.SubElement(transmission, "joint", {"name": joint})
    ET.SubElement(joint_element, "hardwareInterface").text = "EffortJointInterface"
    actuator = ET.SubElement(transmission, "actuator", {"name": f"{joint}_motor"})
    ET.SubElement(actuator, "mechanicalReduction").text = "1"


def fix_masses(root: ET.Element, record: Record) -> None:
    fixed, invalid = [], []
    for link in root.findall("link"):
        if link.get("name") == "world":
            continue
        inertial = link.find("inertial")
        mass = None if inertial is None else inertial.find("mass")
        if mass is not None and float(mass.get("value", "0")) > 0:
            if _fix_inertia(link, inertial):
                invalid.append(link.get("name"))
            continue
        if inertial is not None:
            link.remove(inertial)
        inertial = ET.SubElement(link, "inertial")
        ET.SubElement(inertial, "mass", {"value": format_float(SMALL_MASS)})
        value = format_float(SMALL_INERTIA)
        ET.SubElement(
            inertial,
            "inertia",
            {"ixx": value, "iyy": value, "izz": value, "ixy": "0", "ixz": "0"}
            | {"iyz": "0"},
        )
        fixed.append(link.get("name"))
    if invalid:
        record.warn(
            f"{len(invalid)} links have an inertia that is not physically valid "
            f"(Drake refuses it: {', '.join(invalid)}); their smallest principal "
            "moment was raised to satisfy the triangle inequality (same axes)"
        )
    if fixed:
        record.warn(
            f"{len(fixed)} links without mass ({', '.join(fixed)}) get "
            f"{SMALL_MASS:g} kg and inertia {SMALL_INERTIA:g} kg m^2 (Drake needs "
            "mass > 0 on a joint)"
        )


_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _fix_inertia(link: ET.Element, inertial: ET.Element) -> bool:
    element = inertial.find("inertia")
    if element is None:
        return False
    v = {k: float(element.get(k, "0")) for k in _INERTIA_KEYS}
    matrix = [
        [v["ixx"], v["ixy"], v["ixz"]],
        [v["ixy"], v["iyy"], v["iyz"]],
        [v["ixz"], v["iyz"], v["izz"]],
    ]
    fixed, changed = physical_inertia(matrix)
    if changed:
        entries = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]
        for key, (i, j) in zip(_INERTIA_KEYS, entries, strict=True):
            element.set(key, f"{fixed[i][j]:.9g}")
    return changed


def convert_meshes(
    root: ET.Element,
    base: Path,
    packages: dict[str, Path],
    converter: MeshConverter,
) -> None:
    for mesh in root.iter("mesh"):
        uri = mesh.get("filename")
        if uri is None:
            continue
        scale = [float(v) for v in mesh.get("scale", "1 1 1").split()]
        mesh.set("filename", converter.convert(resolve_uri(uri, base, packages), scale))
        mesh.attrib.pop("scale", None)


def clean(root: ET.Element, record: Record) -> None:
    """Removes what Drake's URDF parser ignores or warns about."""
    dropped: dict[str, int] = {}
    for child in list(root):
        if child.tag in ("gazebo", "ros2_control", "sensor", "plugin"):
            dropped[f"<{child.tag}>"] = dropped.get(f"<{child.tag}>", 0) + 1
            root.remove(child)
    for material in root.iter("material"):
        for texture in material.findall("texture"):
            material.remove(texture)
            dropped["<texture>"] = dropped.get("<texture>", 0) + 1
    for joint in root.findall("joint"):
        for dynamics in joint.findall("dynamics"):
            if float(dynamics.attrib.pop("friction", "0") or 0) != 0:
                dropped["joint friction"] = dropped.get("joint friction", 0) + 1
        for key in ("safety_controller", "calibration"):
            for element in joint.findall(key):
                joint.remove(element)
                dropped[f"<{key}>"] = dropped.get(f"<{key}>", 0) + 1
    if dropped:
        text = ", ".join(f"{n} {t}" for t, n in sorted(dropped.items()))
        record.step(f"dropped what Drake does not use: {text}")


def write(root: ET.Element, path: Path, model_name: str) -> None:
    root.set("name", model_name)
    ET.indent(root)
    ET.ElementTree(root).write(path, encoding="unicode", xml_declaration=True)
