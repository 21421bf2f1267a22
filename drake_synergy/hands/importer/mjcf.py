"""Reading an MJCF model: includes resolved, default classes looked up, the
body tree extracted, and the palm made the root.

MuJoCo resolves <include> and <compiler meshdir> relative to the main file;
the converted model must stand alone in its own folder, so both are resolved
here and the compiler keeps only what changes the meaning of numbers (angle
unit, Euler sequence, limit inference)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from drake_synergy.hands.importer.common import BodyTree, Record

ACTUATOR_TAGS = (
    "general",
    "motor",
    "position",
    "velocity",
    "intvelocity",
    "damper",
    "cylinder",
    "muscle",
    "adhesion",
)
# Compiler attributes kept: they change what the numbers in the file mean.
KEPT_COMPILER = ("angle", "eulerseq", "autolimits", "inertiafromgeom")
POSE_ATTRIBUTES = ("pos", "quat", "euler", "axisangle", "xyaxes", "zaxis")


def parse_xml(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except ET.ParseError as error:
        raise ValueError(f"{path} does not parse as XML: {error}") from None


def load(path: Path, record: Record) -> ET.Element:
    """The model with every <include> replaced by the included elements."""
    root = parse_xml(path)
    if root.tag != "mujoco":
        raise ValueError(f"{path}: the root element is <{root.tag}>, not <mujoco>")
    count = _resolve_includes(root, path.parent, path.parent, set())
    if root.find("worldbody") is None:
        raise ValueError(
            f"{path} has no <worldbody> (an <include> fragment?); pass the MJCF "
            "file that includes it"
        )
    if count:
        record.step(f"resolved {count} <include> files into one model")
    return root


def _resolve_includes(element, folder: Path, main_dir: Path, seen) -> int:
    count = 0
    for child in list(element):
        if child.tag != "include":
            count += _resolve_includes(child, folder, main_dir, seen)
            continue
        name = child.get("file", "")
        candidates = [main_dir / name, folder / name]
        found = next((c for c in candidates if c.is_file()), None)
        if found is None:
            raise ValueError(f"<include file={name!r}>: file not found")
        if found.resolve() in seen:
            raise ValueError(f"<include file={name!r}> includes itself")
        included = parse_xml(found)
        count += 1 + _resolve_includes(
            included, found.parent, main_dir, seen | {found.resolve()}
        )
        position = list(element).index(child)
        element.remove(child)
        for offset, grandchild in enumerate(list(included)):
            element.insert(position + offset, grandchild)
    return count


def merge_compilers(root: ET.Element, model_dir: Path) -> dict[str, str]:
    """All <compiler> attributes merged (later ones win), with meshdir made
    absolute; the model keeps one <compiler> with the kept attributes."""
    merged: dict[str, str] = {}
    for compiler in root.findall("compiler"):
        merged.update(compiler.attrib)
        root.remove(compiler)
    if merged.get("coordinate", "local") != "local":
        raise ValueError("<compiler coordinate='global'> is not supported by Drake")
    kept = {k: v for k, v in merged.items() if k in KEPT_COMPILER}
    root.insert(0, ET.Element("compiler", kept))
    mesh_dir = merged.get("meshdir", merged.get("assetdir", ""))
    merged["meshdir"] = str((model_dir / mesh_dir).resolve())
    return merged


class Defaults:
    """MuJoCo's default classes: the value of an attribute of an element is
    its own, else its class's (class attribute, else the nearest enclosing
    childclass, else "main"), else that class's parent's, and so on."""

    def __init__(self, root: ET.Element):
        self.classes: dict[str, tuple[ET.Element, str | None]] = {}
        for top in root.findall("default"):
            self._collect(top, None)
        self.parents = {c: p for p in root.iter() for c in p}

    def _collect(self, element: ET.Element, parent: str | None) -> None:
        name = element.get("class", "main" if parent is None else None)
        if name is None:
            return
        self.classes[name] = (element, parent)
        for child in element.findall("default"):
            self._collect(child, name)

    def class_of(self, element: ET.Element) -> str:
        if element.get("class"):
            return element.get("class")
        node = self.parents.get(element)
        while node is not None:
            if node.tag == "body" and node.get("childclass"):
                return node.get("childclass")
            node = self.parents.get(node)
        return "main"

    def childclass_of(self, body: ET.Element) -> str | None:
        """The childclass that applies inside ``body`` (its own or inherited)."""
        node = body
        while node is not None:
            if node.tag == "body" and node.get("childclass"):
                return node.get("childclass")
            node = self.parents.get(node)
        return None

    def get(self, element: ET.Element, attribute: str, default=None):
        if attribute in element.attrib:
            return element.get(attribute)
        tags = ACTUATOR_TAGS if element.tag in ACTUATOR_TAGS else (element.tag,)
        name: str | None = self.class_of(element)
        while name is not None and name in self.classes:
            node, parent = self.classes[name]
            for child in reversed(list(node)):
                if child.tag in tags and attribute in child.attrib:
                    return child.get(attribute)
            name = parent
        return default


def body_tree(root: ET.Element, defaults: Defaults) -> BodyTree:
    tree = BodyTree()

    def visit(element: ET.Element, parent: str | None) -> None:
        for index, body in enumerate(element.findall("body")):
            name = body.get("name") or f"{parent or 'world'}_body{index}"
            body.set("name", name)
            joints = []
            for joint in body:
                if joint.tag == "freejoint":
                    joints.append((joint.get("name", f"{name}_free"), "free"))
                elif joint.tag == "joint":
                    kind = defaults.get(joint, "type", "hinge")
                    joints.append((joint.get("name", ""), kind))
            tree.add(name, parent, joints)
            visit(body, name)

    visit(root.find("worldbody"), None)
    return tree


def find_body(root: ET.Element, name: str) -> ET.Element:
    for body in root.find("worldbody").iter("body"):
        if body.get("name") == name:
            return body
    raise KeyError(name)


def make_palm_root(
    root: ET.Element, defaults: Defaults, tree: BodyTree, palm: str, record: Record
) -> set[str]:
    """Makes ``palm`` the only child of <worldbody>, at the origin, free (so
    that Drake adds no joint and the caller's weld fixes it); returns the
    names of the joints dropped with the bodies above and beside it."""
    worldbody = root.find("worldbody")
    palm_body = find_body(root, palm)
    childclass = defaults.childclass_of(palm_body)
    kept = set(tree.subtree(palm))
    dropped_bodies = [b for b in tree.order if b not in kept]
    dropped_joints = {j for b in dropped_bodies for j, _ in tree.joints[b]}
    dropped_joints |= {j for j, _ in tree.joints[palm]}
    world_items = [c for c in worldbody if c.tag != "body"]
    for child in list(worldbody):
        worldbody.remove(child)
    for key in POSE_ATTRIBUTES:
        palm_body.attrib.pop(key, None)
    palm_body.set("pos", "0 0 0")
    if childclass and not palm_body.get("childclass"):
        palm_body.set("childclass", childclass)
    for joint in [j for j in palm_body if j.tag in ("joint", "freejoint")]:
        palm_body.remove(joint)
    palm_body.insert(0, ET.Element("freejoint"))
    worldbody.append(palm_body)
    if dropped_bodies:
        record.step(
            f"made {palm} the root: dropped {len(dropped_bodies)} bodies above or "
            f"beside it ({', '.join(dropped_bodies)}) and the joints "
            f"{', '.join(sorted(dropped_joints)) or 'none'}"
        )
    else:
        record.step(f"{palm} is already the root body")
    if world_items:
        tags = sorted({c.tag for c in world_items})
        record.step(
            f"dropped {len(world_items)} elements of <worldbody> outside the hand "
            f"({', '.join(tags)})"
        )
    if childclass:
        record.step(f"{palm} keeps childclass {childclass!r} of its old ancestors")
    record.step(
        f"{palm} is a direct child of <worldbody> at the origin with a <freejoint/>"
        " (Drake adds no joint for it; the hand description welds it)"
    )
    tree.parent[palm] = None
    tree.joints[palm] = []
    for body in dropped_bodies:
        del tree.parent[body], tree.joints[body]
        tree.order.remove(body)
    return dropped_joints
