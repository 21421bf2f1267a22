"""The MJCF rewrites that Drake 1.51 needs: tendons and joint equalities become
couplings of the hand description, every actuator a plain <motor> whose
control range is the joint's force range, massless bodies a small mass, and
the elements Drake ignores (sites, sensors, cameras, ...) are removed so that
it loads the model without a warning.

Measured on drake 1.51.1: a <position> actuator becomes a PD actuator whose
effort limit is min(|ctrlrange|, forcerange), not the force range; a <motor>'s
effort limit is its control range; tendons and <equality> are dropped with a
warning; a body of zero mass on a joint is refused."""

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
    choose_follower,
    creates_loop,
    format_float,
    parse_floats,
)
from drake_synergy.hands.importer.meshes import MeshConverter
from drake_synergy.hands.importer.mjcf import Defaults

# A two-joint fixed tendon is a coupling when its length range, divided by
# its smaller joint coefficient, is at most this angle (rad): the tendon then
# holds a*q0 + b*q1 within a few degrees of 0 (the Shadow hand's T_*J1c
# tendons: 0.001 / 0.00705 = 0.14 rad), unlike the actuation tendons.
TIGHT_TENDON = 0.2


def _limited(element: ET.Element, defaults: Defaults, autolimits: bool) -> bool:
    value = defaults.get(element, "limited", "auto")
    if value in ("true", "false"):
        return value == "true"
    return autolimits and defaults.get(element, "range") is not None


def find_couplings(
    root: ET.Element,
    defaults: Defaults,
    joints: set[str],
    actuated: set[str],
    autolimits: bool,
    record: Record,
) -> tuple[list[Coupling], list[str], dict[str, str]]:
    """(couplings, not-converted notes, tendon name -> its leader joint)."""
    couplings: list[Coupling] = []
    notes: list[str] = []
    tendon_leader: dict[str, str] = {}
    single: list[str] = []
    cut: list[str] = []
    loose: list[str] = []

    def add(first, second, mult, offset, source, inverse) -> bool:
        choice = choose_follower(
            first, second, {c.follower for c in couplings}, actuated
        )
        if choice is not None and choice[0] != first:
            if inverse is None:
                choice = None
            else:
                mult, offset = inverse
        if choice is None or creates_loop(couplings, *choice):
            notes.append(f"{source}: not converted (both joints already coupled)")
            return False
        couplings.append(Coupling(choice[0], choice[1], mult, offset, source))
        return True

    for tendon_group in root.findall("tendon"):
        for tendon in tendon_group:
            name = tendon.get("name", "?")
            source = f"tendon {name}"
            if tendon.tag != "fixed":
                notes.append(f"{source}: a <{tendon.tag}> tendon, not converted")
                continue
            terms = [
                (j.get("joint"), float(j.get("coef", "1")))
                for j in tendon.findall("joint")
            ]
            if any(j not in joints for j, _ in terms):
                cut.append(name)
                continue
            lo, hi = parse_floats(defaults.get(tendon, "range", "0 0"))
            tight = _limited(tendon, defaults, autolimits) and lo <= 0 <= hi
            if len(terms) == 2 and tight:
                (q0, a), (q1, b) = terms
                tight = max(abs(lo), abs(hi)) / min(abs(a), abs(b)) <= TIGHT_TENDON
            if len(terms) == 2 and tight:
                # a q0 + b q1 = 0  <=>  q0 = (-b/a) q1  <=>  q1 = (-a/b) q0
                if add(q0, q1, -b / a, 0.0, source, (-a / b, 0.0)):
                    tendon_leader[name] = couplings[-1].leader
            elif len(terms) == 1:
                single.append(name)
            else:
                loose.append(f"{name} [{format_float(lo)}, {format_float(hi)}]")
            if name not in tendon_leader and terms:
                tendon_leader.setdefault(name, terms[0][0])
        root.remove(tendon_group)
    if cut:
        notes.append(
            f"{len(cut)} tendons on joints cut with the palm: {', '.join(cut)}"
        )
    if loose:
        notes.append(
            f"{len(loose)} multi-joint tendons whose length range is not tight "
            f"around 0 (not couplings): {', '.join(loose)}"
        )
    if single:
        notes.append(
            f"{len(single)} single-joint tendons (length limits of one joint, "
            f"not couplings): {', '.join(single)}"
        )
    for equality_group in root.findall("equality"):
        for equality in equality_group:
            source = f"equality {equality.tag} {equality.get('name', '')}".rstrip()
            if equality.tag != "joint":
                notes.append(f"{source}: not converted (only joint equalities are)")
                continue
            if defaults.get(equality, "active", "true") == "false":
                notes.append(f"{source}: inactive, not converted")
                continue
            j1, j2 = equality.get("joint1"), equality.get("joint2")
            coef = parse_floats(defaults.get(equality, "polycoef", "0 1 0 0 0"))
            coef = (coef + [0.0] * 5)[:5]
            if j1 not in joints or (j2 is not None and j2 not in joints):
                notes.append(f"{source}: on a joint dropped with the palm cut")
            elif j2 is None or any(coef[2:]) or coef[1] == 0:
                notes.append(f"{source}: not linear in a second joint, not converted")
            else:
                # MuJoCo: q1 - ref1 = c0 + c1 (q2 - ref2)
                ref1, ref2 = (
                    float(_joint_attr(root, defaults, j, "ref", "0")) for j in (j1, j2)
                )
                c0, c1 = coef[0] + ref1 - coef[1] * ref2, coef[1]
                add(j1, j2, c1, c0, source, (1.0 / c1, -c0 / c1))
        root.remove(equality_group)
    for c in couplings:
        record.step(
            f"coupling from {c.source}: {c.follower} = {format_float(c.multiplier)}"
            f" * {c.leader} + {format_float(c.offset)}"
        )
    return couplings, notes, tendon_leader


def _joint_element(root: ET.Element, name: str) -> ET.Element | None:
    for joint in root.iter("joint"):
        if joint.get("name") == name:
            return joint
    return None


def _joint_attr(root, defaults, name, attribute, default=None):
    joint = _joint_element(root, name)
    return default if joint is None else defaults.get(joint, attribute, default)


def replace_actuators(
    root: ET.Element,
    defaults: Defaults,
    tree: BodyTree,
    couplings: list[Coupling],
    tendon_leader: dict[str, str],
    autolimits: bool,
    record: Record,
) -> dict[str, tuple[float, str]]:
    """Every actuator becomes a <motor> on an independent joint; returns
    joint -> (effort limit, the rule that gave it)."""
    leader = {c.follower: c.leader for c in couplings}

    def independent(joint: str) -> str:
        while joint in leader:
            joint = leader[joint]
        return joint

    moving = [
        j for b in tree.order for j, t in tree.joints[b] if t in MOVING_JOINT_TYPES
    ]
    free = [j for j in moving if j not in leader]
    actuators: dict[str, tuple[str, float, str]] = {}
    dropped: list[str] = []
    replaced = 0
    for group in root.findall("actuator"):
        for act in group:
            name = act.get("name", f"actuator{replaced + len(dropped)}")
            joint = act.get("joint") or act.get("jointinparent")
            if joint is None and act.get("tendon") in tendon_leader:
                joint = tendon_leader[act.get("tendon")]
            if joint is None or joint not in moving:
                dropped.append(f"{name} (no joint of the hand)")
                continue
            joint = independent(joint)
            if joint in actuators:
                dropped.append(f"{name} (a second actuator on {joint})")
                continue
            actuators[joint] = (name, *_effort(act, defaults, root, joint, autolimits))
            replaced += 1
        root.remove(group)
    added = 0
    for joint in free:
        if joint not in actuators:
            frc = _joint_attr(root, defaults, joint, "actuatorfrcrange")
            if frc is not None and max(map(abs, parse_floats(frc))) > 0:
                effort = (max(map(abs, parse_floats(frc))), "joint actuatorfrcrange")
            else:
                effort = (DEFAULT_EFFORT, "default (the model states none)")
                record.warn(
                    f"{joint} has no actuator and no force range: effort limit "
                    f"{DEFAULT_EFFORT:g} assumed"
                )
            actuators[joint] = (f"{joint}_motor", *effort)
            added += 1
    group = ET.SubElement(root, "actuator")
    for joint in free:
        name, effort, _ = actuators[joint]
        limit = format_float(effort)
        ET.SubElement(
            group,
            "motor",
            {
                "name": name,
                "joint": joint,
                "gear": "1",
                "ctrllimited": "true",
                "ctrlrange": f"-{limit} {limit}",
            },
        )
    rules = sorted({rule for _, _, rule in actuators.values()})
    record.step(
        f"replaced {replaced} actuators by <motor>s on their (independent) joints "
        f"and added {added} on unactuated independent joints; effort limit from "
        f"{'; '.join(rules)}"
    )
    if dropped:
        record.step(f"dropped {len(dropped)} actuators: {', '.join(dropped)}")
    return {joint: (actuators[joint][1], actuators[joint][2]) for joint in free}


def _effort(act, defaults, root, joint, autolimits) -> tuple[float, str]:
    force = defaults.get(act, "forcerange")
    limited = defaults.get(act, "forcelimited", "auto")
    if force is not None and (limited == "true" or (limited == "auto" and autolimits)):
        lo, hi = parse_floats(force)
        if max(abs(lo), abs(hi)) > 0:
            return max(abs(lo), abs(hi)), "the actuator's forcerange"
    ctrl = defaults.get(act, "ctrlrange")
    if act.tag == "position":
        kp = float(defaults.get(act, "kp", "1"))
        span = ctrl or _joint_attr(root, defaults, joint, "range")
        if span is not None:
            lo, hi = parse_floats(span)
            if kp * (hi - lo) > 0:
                return kp * (hi - lo), "kp x control range span (no forcerange)"
    elif ctrl is not None and act.tag in ("motor", "general"):
        gear = parse_floats(defaults.get(act, "gear", "1"))[0]
        lo, hi = parse_floats(ctrl)
        if abs(gear) * max(abs(lo), abs(hi)) > 0:
            return abs(gear) * max(abs(lo), abs(hi)), "gear x ctrlrange"
    return DEFAULT_EFFORT, "default (the actuator states no force range)"


def fix_masses(root: ET.Element, defaults: Defaults, record: Record) -> None:
    fixed = []
    for body in root.find("worldbody").iter("body"):
        inertial = body.find("inertial")
        if inertial is None:
            geoms = body.findall("geom")
            if any(float(defaults.get(g, "mass", "1")) > 0 for g in geoms):
                continue  # Drake computes the inertia from the geometry
            inertial = ET.Element("inertial", {"pos": "0 0 0"})
            body.insert(0, inertial)
        elif float(inertial.get("mass", "0")) > 0:
            continue
        inertial.attrib.pop("fullinertia", None)
        inertial.set("mass", format_float(SMALL_MASS))
        inertial.set("diaginertia", " ".join([format_float(SMALL_INERTIA)] * 3))
        fixed.append(body.get("name"))
    if fixed:
        record.warn(
            f"{len(fixed)} bodies without mass ({', '.join(fixed)}) get "
            f"{SMALL_MASS:g} kg and inertia {SMALL_INERTIA:g} kg m^2 (Drake needs "
            "mass > 0)"
        )


def convert_meshes(
    root: ET.Element, defaults: Defaults, mesh_dir: Path, converter: MeshConverter
) -> None:
    for asset in root.findall("asset"):
        for mesh in asset.findall("mesh"):
            if mesh.get("file") is None:
                continue
            source = Path(mesh.get("file"))
            source = source if source.is_absolute() else mesh_dir / source
            scale = parse_floats(defaults.get(mesh, "scale"), 3)
            mesh.set("name", mesh.get("name") or source.stem)
            mesh.set("file", converter.convert(source, scale))
            mesh.attrib.pop("scale", None)
            mesh.attrib.pop("class", None)
    for default in root.iter("default"):
        for child in default.findall("mesh"):
            default.remove(child)


def write(root: ET.Element, path: Path, model_name: str) -> None:
    root.set("model", model_name)
    ET.indent(root)
    ET.ElementTree(root).write(path, encoding="unicode", xml_declaration=False)
