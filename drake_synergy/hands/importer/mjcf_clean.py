"""Removing from an MJCF model what Drake 1.51's MJCF parser ignores or warns
about (measured against its parser: sites, cameras, lights, sensors, MuJoCo
solver settings, joint springs and friction loss, condim, torsional and
rolling friction, collision bitmasks), so that it loads without a warning;
each removal is recorded."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from drake_synergy.hands.importer.common import Record
from drake_synergy.hands.importer.mjcf import ACTUATOR_TAGS, Defaults

KEPT_TOP = ("compiler", "default", "asset", "worldbody", "actuator")
DROPPED_IN_BODIES = ("site", "camera", "light", "plugin", "composite", "flexcomp")
DROPPED_DEFAULTS = ("site", "camera", "light", "tendon", "equality", "pair")
DROPPED_DEFAULTS += ACTUATOR_TAGS
# Attributes that Drake 1.51's MJCF parser warns about (it ignores them).
UNSUPPORTED_ATTRIBUTES = {
    "joint": (
        "group",
        "springdamper",
        "stiffness",
        "actuatorfrcrange",
        "actuatorfrclimited",
        "actuatorgravcomp",
        "springref",
        "frictionloss",
        "user",
    ),
    "geom": ("shellinertia", "fitscale", "fluidshape", "fluidcoef", "user", "condim"),
    "body": ("mocap", "gravcomp", "user"),
    "mesh": ("smoothnormal", "maxhullvert", "refpos", "refquat"),
}


def collision_masks(root: ET.Element, defaults: Defaults, record: Record) -> None:
    """Drake's MJCF parser refuses contype/conaffinity bitmasks other than
    "collides" (any bit set) and "visual only" (both 0): each geom gets the
    one its masks come closest to."""
    changed = 0
    for geom in root.find("worldbody").iter("geom"):
        masks = [int(defaults.get(geom, k, "1")) for k in ("contype", "conaffinity")]
        value = "1" if any(masks) else "0"
        changed += masks != [int(value)] * 2
        geom.set("contype", value)
        geom.set("conaffinity", value)
    for default in root.iter("default"):
        for geom in default.findall("geom"):
            geom.attrib.pop("contype", None)
            geom.attrib.pop("conaffinity", None)
    if changed:
        record.warn(
            f"{changed} geoms had MuJoCo collision bitmasks (contype/conaffinity) "
            "that Drake does not implement: they now collide with everything "
            "(Drake still filters bodies joined by a joint)"
        )


def clean(root: ET.Element, record: Record) -> None:
    """Removes what Drake's MJCF parser ignores or warns about."""
    dropped: dict[str, int] = {}

    def drop(parent: ET.Element, child: ET.Element, label: str) -> None:
        dropped[label] = dropped.get(label, 0) + 1
        parent.remove(child)

    bodies = {b.get("name") for b in root.find("worldbody").iter("body")}
    for child in list(root):
        if child.tag == "contact":
            for item in list(child):
                kept = {item.get("body1"), item.get("body2")} <= bodies
                if item.tag != "exclude" or not kept:
                    drop(child, item, f"<contact><{item.tag}>")
            if len(child):
                continue
        if child.tag not in KEPT_TOP:
            drop(root, child, f"<{child.tag}>")
    for parent in list(root.find("worldbody").iter()):
        for child in list(parent):
            if child.tag in DROPPED_IN_BODIES:
                drop(parent, child, f"<{child.tag}>")
    for default in root.iter("default"):
        for child in list(default):
            if child.tag in DROPPED_DEFAULTS:
                default.remove(child)
    for asset in root.findall("asset"):
        for child in list(asset):
            if child.tag in ("texture", "hfield", "skin"):
                drop(asset, child, f"<{child.tag}>")
            elif child.tag == "material":
                for key in ("texture", "texrepeat", "texuniform"):
                    child.attrib.pop(key, None)
    stripped: dict[str, int] = {}
    for element in root.iter():
        for attribute in UNSUPPORTED_ATTRIBUTES.get(element.tag, ()):
            if element.attrib.pop(attribute, None) is not None:
                key = f"{element.tag} {attribute}"
                stripped[key] = stripped.get(key, 0) + 1
        friction = element.get("friction") if element.tag == "geom" else None
        if friction and len(friction.split()) > 1:
            element.set("friction", friction.split()[0])
            stripped["geom torsional/rolling friction"] = (
                stripped.get("geom torsional/rolling friction", 0) + 1
            )
    if dropped:
        text = ", ".join(f"{n} {t}" for t, n in sorted(dropped.items()))
        record.step(f"dropped what Drake does not use: {text}")
    if stripped:
        text = ", ".join(f"{k} ({n})" for k, n in sorted(stripped.items()))
        record.step(
            "removed attributes that Drake ignores (MuJoCo solver settings, "
            f"springs, friction loss, condim; Drake uses condim 3): {text}"
        )


def drop_unused_meshes(root: ET.Element, defaults: Defaults, record: Record) -> None:
    """Meshes no geom uses any more (e.g. the forearm's after the palm cut)."""
    used = {defaults.get(g, "mesh") for g in root.find("worldbody").iter("geom")}
    unused = []
    for asset in root.findall("asset"):
        for mesh in asset.findall("mesh"):
            name = mesh.get("name") or Path(mesh.get("file", "")).stem
            if name not in used:
                unused.append(name)
                asset.remove(mesh)
    if unused:
        record.step(f"dropped {len(unused)} unused meshes: {', '.join(unused)}")
