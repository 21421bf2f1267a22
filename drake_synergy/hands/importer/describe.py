"""The hand description of a converted model: what Drake loads (joints,
actuators, limits) checked against what the conversion intended, and the
kinematic guesses (tips, finger names, palm axes, flexion joints)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from drake_synergy.hands.importer import geometry
from drake_synergy.hands.importer.common import Record, format_float
from drake_synergy.hands.importer.formats import Converted, Source

LICENSES = (
    ("Apache License", "Apache-2.0"),
    ("BSD", "BSD"),
    ("MIT License", "MIT"),
    ("GNU General Public", "GPL"),
    ("Creative Commons", "CC"),
)


def provenance(model: Path, name: str, palm: str, tips: list[str]) -> list[str]:
    """Header lines: where the model came from and its licence, if found."""
    lines = [
        f"Hand description {name!r}, imported by `drake-synergy import-hand` from",
        f"  {model.resolve()}",
    ]
    for folder in [model.parent, *list(model.parent.parents)[:4]]:
        for path in sorted(folder.glob("*")):
            licence = _licence(path)
            if licence:
                lines.append(f"Licence of the source: {licence} (see {path})")
                return lines
    lines.append("Licence of the source: not found next to the model; check it.")
    return lines


def _licence(path: Path) -> str | None:
    upper = path.name.upper()
    try:
        if upper == "PACKAGE.XML":
            text = ET.parse(path).getroot().findtext("license")
            return text.strip() if text else None
        if upper.startswith(("LICENSE", "LICENCE", "COPYING", "README")):
            text = path.read_text(errors="replace")[:20000]
            for needle, short in LICENSES:
                if needle in text:
                    return short
    except (OSError, ET.ParseError):
        return None
    return None


def _site(source: Source, body: str):
    sites = source.sites.get(body, [])
    named = [s for s in sites if "tip" in s[0].lower()]
    return (named or sites or [None])[0]


def describe(
    source: Source,
    converted: Converted,
    palm: str,
    tips: list[str],
    name: str,
    record: Record,
) -> dict:
    diagram, plant, scene_graph, messages = geometry.load(converted.model_path, palm)
    for message in messages:
        record.warn(f"Drake: {message}")
    record.step(
        "loaded the converted model in Drake (strict parsing, palm welded, "
        "discrete SAP plant finalized)"
    )
    joints = geometry.one_dof_joints(plant)
    names = [j.name() for j in joints]
    couplings = converted.couplings
    followers = {c.follower for c in couplings}
    independent = [n for n in names if n not in followers]
    actuators = {}
    for index in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(index)
        actuators[actuator.joint().name()] = actuator.effort_limit()
    if set(actuators) != set(independent):
        raise ValueError(
            "the converted model's actuators "
            f"({sorted(actuators)}) are not its independent joints ({independent})"
        )
    for joint, (effort, _) in converted.efforts.items():
        if not np.isclose(actuators[joint], effort, rtol=1e-5):
            raise ValueError(
                f"Drake's effort limit of {joint} is {actuators[joint]}, not {effort}"
            )
    lower = {j.name(): j.position_lower_limits()[0] for j in joints}
    upper = {j.name(): j.position_upper_limits()[0] for j in joints}
    open_q = {j: float(np.clip(0.0, lower[j], upper[j])) for j in independent}
    mid_q = {
        j: (lower[j] + upper[j]) / 2
        if np.isfinite(lower[j]) and np.isfinite(upper[j])
        else open_q[j]
        for j in independent
    }
    context = plant.CreateDefaultContext()

    def pose(values):
        full = geometry.resolve(couplings, values)
        q = plant.GetPositions(context)
        for joint in joints:
            q[joint.position_start()] = full[joint.name()]
        plant.SetPositions(context, q)

    palm_frame = plant.GetFrameByName(palm)
    fingers, tips_open, tips_mid = [], [], []
    used: set[str] = set()
    for body in tips:
        pose(open_q)
        offset, radius, rule, radius_rule = geometry.tip_geometry(
            plant, scene_graph, context, body, _site(source, body)
        )
        frame = plant.GetBodyByName(body).body_frame()

        def tip_position(frame=frame, offset=offset):
            return plant.CalcPointsPositions(
                context, frame, np.asarray(offset).reshape(3, 1), palm_frame
            ).ravel()

        tips_open.append(tip_position())
        pose(mid_q)
        tips_mid.append(tip_position())
        finger = geometry.finger_name(plant, body, used)
        used.add(finger or "")
        fingers.append(
            {
                "name": finger,
                "tip_body": body,
                "tip_offset": [round(float(v), 6) for v in offset],
                "contact_radius": round(float(radius), 6),
                "tip_rule": rule,
                "radius_rule": radius_rule,
            }
        )
    thumbs = [i for i, f in enumerate(fingers) if f["name"] == "thumb"]
    if not thumbs:
        thumbs = _geometric_thumb(tips_open, fingers, record)
    order = thumbs + [i for i in range(len(fingers)) if i not in thumbs]
    count = 0
    for finger in fingers:
        if finger["name"] is None:
            count += 1
            finger["name"] = f"finger{count}"
    for finger in [fingers[i] for i in order]:
        record.guess(
            f"finger {finger['name']}: tip {finger['tip_body']} at "
            f"{geometry.vector(finger['tip_offset'])} ({finger['tip_rule']}), "
            f"contact radius {format_float(finger['contact_radius'])} m "
            f"({finger['radius_rule']})"
        )
    order = thumbs + [i for i in range(len(fingers)) if i not in thumbs]
    direction, normal = geometry.axes(tips_open, tips_mid, thumbs, record)
    lateral = np.cross(normal, direction)
    pose(open_q)
    flexion = []
    for joint in joints:
        if joint.name() not in independent:
            continue
        axis = _axis(plant, context, joint, palm_frame)
        if axis is not None and abs(axis @ lateral) >= np.cos(np.pi / 4):
            flexion.append(joint.name())
    record.guess(
        f"flexion_joints = {', '.join(flexion) or 'none'} (axis within 45 deg of "
        "palm_normal x finger_direction at the open posture)"
    )
    record.guess(
        "open_positions = default_positions = 0 clipped into each joint's range"
    )
    return {
        "name": name,
        "model": f"{name}/{converted.model_path.name}",
        "packages": [],
        "palm": palm,
        "palm_normal": [round(float(v), 6) for v in normal],
        "finger_direction": [round(float(v), 6) for v in direction],
        "fingers": [fingers[i] for i in order],
        "joints": names,
        "actuated": [n for n in names if n in actuators],
        "couplings": [
            {
                "follower": c.follower,
                "leader": c.leader,
                "multiplier": round(c.multiplier, 9),
                "offset": round(c.offset, 9),
                "source": c.source,
            }
            for c in couplings
        ],
        "flexion_joints": flexion,
        "default_positions": dict(open_q),
        "open_positions": dict(open_q),
    }


def _axis(plant, context, joint, palm_frame):
    """The joint's axis in the palm frame (None for other joint types)."""
    if joint.type_name() == "revolute":
        local = joint.revolute_axis()
    elif joint.type_name() == "prismatic":
        local = joint.translation_axis()
    else:
        return None
    R = plant.CalcRelativeRotationMatrix(context, palm_frame, joint.frame_on_parent())
    return R.matrix() @ np.asarray(local)


def _geometric_thumb(tips_open, fingers, record: Record) -> list[int]:
    """With no finger named a thumb: the finger whose open tip direction is
    farthest (> 30 deg, 1.5 times the next) from the mean of the others."""
    if len(fingers) < 3:
        return []
    units = [p / max(np.linalg.norm(p), 1e-12) for p in tips_open]
    angles = []
    for i, u in enumerate(units):
        mean = np.mean([v for k, v in enumerate(units) if k != i], axis=0)
        mean /= max(np.linalg.norm(mean), 1e-12)
        angles.append(float(np.degrees(np.arccos(np.clip(u @ mean, -1, 1)))))
    ranked = sorted(range(len(angles)), key=lambda i: -angles[i])
    best, second = ranked[0], ranked[1]
    if angles[best] > 30 and angles[best] >= 1.5 * angles[second]:
        fingers[best]["name"] = "thumb"
        record.guess(
            f"thumb = the finger of {fingers[best]['tip_body']} (no name says "
            f"thumb; its open tip direction is {angles[best]:.0f} deg from the "
            f"others', next {angles[second]:.0f} deg)"
        )
        return [best]
    return []
