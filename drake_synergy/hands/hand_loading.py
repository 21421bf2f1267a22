"""A hand description checked against its model: the HandSpec.

Drake parses the model once (a throwaway plant): every name of the
description must exist in it, every independent joint must have an
actuator, the palm must be the root of the hand's tree, and the fingers'
bodies are read off the tree (the bodies between the palm and each tip that
move that finger alone).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex

from drake_synergy import checks
from drake_synergy.hands import hand_description as hd
from drake_synergy.hands.hand_spec import HandSpec, Mimic
from drake_synergy.hands.packages import make_parser

_NAME_CHARACTERS = set("abcdefghijklmnopqrstuvwxyz0123456789_")


def model_url(model: str, base: Path) -> str:
    """The parser URL of a description's ``model`` field (relative to the
    description's folder, absolute, or package://)."""
    if model.startswith("package://"):
        return model
    path = Path(model)
    if not path.is_absolute():
        path = base / path
    if not path.is_file():
        raise ValueError(f"field model: the model file {path} does not exist")
    if path.suffix.lower() not in (".urdf", ".sdf", ".xml"):
        raise ValueError(
            f"field model must be a .urdf, .sdf or MJCF .xml file, got {path.name}"
        )
    return path.resolve().as_uri()


def model_followers(url: str, package_map) -> frozenset:
    """The joints that the model's own parser couples: URDF <mimic> (and
    SDFormat <mimic>) followers. Drake drops MJCF tendons and equalities, so
    add_hand adds those couplings itself."""
    path = package_map.ResolveUrl(url) if url.startswith("package://") else None
    if path is None:
        path = url.removeprefix("file://")
    if not path.endswith((".urdf", ".sdf")):
        return frozenset()
    root = ET.parse(path).getroot()
    followers = set()
    for joint in root.iter("joint"):
        if joint.find(".//mimic") is not None:
            followers.add(joint.get("name"))
    return frozenset(followers)


def _path_to_palm(plant, body, palm_body) -> list:
    """The bodies from ``body`` up to (not including) the palm's body."""
    path = []
    while body.index() != palm_body.index():
        if body.index() == plant.world_body().index():
            return []
        path.append(body)
        joints = [
            plant.get_joint(j)
            for j in plant.GetJointIndices(body.model_instance())
            if plant.get_joint(j).child_body().index() == body.index()
        ]
        if not joints:
            return []
        body = joints[0].parent_body()
    return path


def _finger_topology(plant, instance, palm_body, tip_bodies, source):
    """Per finger, the bodies between the tip and the palm that no other
    finger shares, and the joints whose child is one of them."""
    paths = []
    for body in tip_bodies:
        path = _path_to_palm(plant, body, palm_body)
        if not path and body.index() != palm_body.index():
            raise ValueError(
                f"{source}: tip body {body.name()!r} is not below the palm "
                f"{palm_body.name()!r} in the model's tree"
            )
        paths.append([b.name() for b in path])
    counts = {}
    for path in paths:
        for name in path:
            counts[name] = counts.get(name, 0) + 1
    bodies = tuple(tuple(n for n in path if counts[n] == 1) for path in paths)
    joints = []
    for own in bodies:
        joints.append(
            tuple(
                plant.get_joint(j).name()
                for j in plant.GetJointIndices(instance)
                if plant.get_joint(j).child_body().name() in own
                and plant.get_joint(j).num_positions() == 1
            )
        )
    return bodies, tuple(joints)


def _posture(values: dict, independent, source, field) -> np.ndarray:
    unknown = sorted(set(values) - set(independent))
    if unknown:
        raise ValueError(
            f"{source}: field {field} names {unknown}, which are not independent "
            f"joints of the hand ({list(independent)[:6]}...)"
        )
    return np.array([float(values.get(name, 0.0)) for name in independent])


def spec_from_description(desc: hd.HandDescription, path: Path) -> HandSpec:
    """The HandSpec of ``desc`` (read from ``path``), checked against its
    model; a ValueError names the file and the field."""
    source = str(path)
    base = path.parent
    if not desc.name or not set(desc.name) <= _NAME_CHARACTERS:
        raise ValueError(
            f"{source}: field name must be non-empty [a-z0-9_], got {desc.name!r}"
        )
    if len(desc.fingers) < 3:
        raise ValueError(
            f"{source}: field fingers must list at least 3 fingers, got "
            f"{len(desc.fingers)}"
        )
    names = [f.name for f in desc.fingers]
    if len(set(names)) != len(names) or not all(names):
        raise ValueError(f"{source}: field fingers: names must be unique, got {names}")
    try:
        url = model_url(desc.model, base)
    except ValueError as error:
        raise ValueError(f"{source}: {error}") from None
    package_xmls = []
    for package in desc.packages:
        xml = (base / package).resolve()
        if not xml.is_file():
            raise ValueError(f"{source}: field packages: {xml} does not exist")
        package_xmls.append(str(xml))
    plant = MultibodyPlant(0.0)
    parser = make_parser(plant, package_xmls)
    try:
        instances = parser.AddModels(url=url)
    except RuntimeError as error:
        message = " ".join(str(error).split())
        raise ValueError(f"{source}: the model does not parse: {message}") from None
    if len(instances) != 1:
        raise ValueError(
            f"{source}: the model must hold one model, got {len(instances)}"
        )
    (instance,) = instances
    if not plant.HasFrameNamed(desc.palm, instance):
        bodies = [plant.get_body(b).name() for b in plant.GetBodyIndices(instance)]
        raise ValueError(
            f"{source}: field palm: no body or frame {desc.palm!r} in the model; "
            f"its bodies include {bodies[:8]}"
        )
    palm_body = plant.GetFrameByName(desc.palm, instance).body()
    for j in plant.GetJointIndices(instance):
        joint = plant.get_joint(j)
        if joint.child_body().index() == palm_body.index():
            raise ValueError(
                f"{source}: field palm: {desc.palm!r} hangs on joint "
                f"{joint.name()!r} ({joint.type_name()}); the palm must be the "
                "root of the hand (import-hand cuts the bodies above it and the "
                "world weld of an MJCF root)"
            )
    tip_bodies, offsets, radii = [], [], []
    for k, finger in enumerate(desc.fingers):
        field = f"fingers[{k}]"
        if not plant.HasBodyNamed(finger.tip_body, instance):
            raise ValueError(
                f"{source}: field {field}.tip_body: no body {finger.tip_body!r} "
                "in the model"
            )
        tip_bodies.append(plant.GetBodyByName(finger.tip_body, instance))
        offsets.append(checks.vector(finger.tip_offset, f"{field}.tip_offset", 3))
        if not (np.isfinite(finger.contact_radius) and finger.contact_radius > 0):
            raise ValueError(
                f"{source}: field {field}.contact_radius must be > 0 (m), got "
                f"{finger.contact_radius!r}"
            )
        radii.append(float(finger.contact_radius))
    model_joints = [
        plant.get_joint(j).name()
        for j in plant.GetJointIndices(instance)
        if plant.get_joint(j).num_positions() == 1
    ]
    joints = list(desc.joints) or model_joints
    if sorted(joints) != sorted(model_joints):
        missing = sorted(set(model_joints) - set(joints))
        extra = sorted(set(joints) - set(model_joints))
        raise ValueError(
            f"{source}: field joints must list every 1-dof joint of the model "
            f"once: missing {missing}, not in the model {extra}"
        )
    resolved = hd.resolve_couplings(desc.couplings, source)
    for follower, (leader, _, _) in resolved.items():
        for name in (follower, leader):
            if name not in joints:
                raise ValueError(
                    f"{source}: field couplings: {name!r} is not a joint of the hand"
                )
    independent = [j for j in joints if j not in resolved]
    # (GetJointActuatorIndices needs a finalized plant.)
    actuated_model = [
        plant.get_joint_actuator(JointActuatorIndex(a)).joint().name()
        for a in range(plant.num_actuators())
        if plant.get_joint_actuator(JointActuatorIndex(a)).model_instance() == instance
    ]
    actuated = list(desc.actuated) or actuated_model
    if sorted(actuated) != sorted(actuated_model):
        raise ValueError(
            f"{source}: field actuated {sorted(actuated)} differs from the "
            f"model's actuated joints {sorted(actuated_model)}"
        )
    followers_actuated = [j for j in actuated_model if j in resolved]
    if followers_actuated:
        raise ValueError(
            f"{source}: a follower joint may not have an actuator: "
            f"{followers_actuated} (the coupling drives it)"
        )
    bad_flexion = sorted(set(desc.flexion_joints) - set(independent))
    if bad_flexion:
        raise ValueError(
            f"{source}: field flexion_joints: {bad_flexion} are not independent "
            "joints of the hand"
        )
    bodies, finger_joints = _finger_topology(
        plant, instance, palm_body, tip_bodies, source
    )
    default = _posture(desc.default_positions, independent, source, "default_positions")
    open_q = _posture(desc.open_positions, independent, source, "open_positions")
    for name in desc.default_positions.keys() - desc.open_positions.keys():
        open_q[independent.index(name)] = desc.default_positions[name]
    palm_normal = hd.unit_axis(desc.palm_normal, f"{source}: field palm_normal")
    finger_direction = hd.unit_axis(
        desc.finger_direction, f"{source}: field finger_direction"
    )
    try:
        hd.rotation_robot_human(palm_normal, finger_direction)  # checks the pair
    except ValueError as error:
        raise ValueError(f"{source}: field {error}") from None
    return HandSpec(
        name=desc.name,
        url=url,
        fingers=tuple(names),
        tip_frames=tuple(f"{f}_tip" for f in names),
        joint_names=tuple(joints),
        actuated_joint_names=tuple(actuated_model),
        mimics=tuple(Mimic(f, *resolved[f]) for f in joints if f in resolved),
        palm_frame=desc.palm,
        tip_bodies=tuple(b.name() for b in tip_bodies),
        tip_offsets=np.array(offsets),
        tip_radii=np.array(radii),
        palm_normal=palm_normal,
        finger_direction=finger_direction,
        couplings=tuple(
            Mimic(c.follower, c.leader, float(c.multiplier), float(c.offset))
            for c in desc.couplings
        ),
        model_followers=model_followers(url, parser.package_map()),
        flexion_joints=tuple(j for j in independent if j in desc.flexion_joints),
        finger_bodies=bodies,
        finger_joints=finger_joints,
        default_positions=default,
        open_positions=open_q,
        package_xmls=tuple(package_xmls),
        source=source,
        self_collisions=bool(desc.self_collisions),
    )
