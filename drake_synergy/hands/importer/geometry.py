"""Loading the converted model in Drake (strict parsing: any warning is an
error, so nothing unsupported is left) and the guesses that need kinematics:
tip offsets, contact radii, finger names, palm axes and flexion joints.

Rules (also written into the hand description's comments):
- tip offset: a site of the tip body (names with "tip" first); else the
  centre of a sphere of the contact radius touching the far end, along the
  chain, of the tip body's collision geometry (for a capsule: the centre of
  its far cap; for a sphere: its centre).
- contact radius: the radius of a sphere/capsule/cylinder collision geometry
  of the tip body, else half the smallest extent of its bounding box, else
  0.01 m.
- finger_direction: the mean direction from the palm origin to the non-thumb
  fingertips at the open posture.
- palm_normal: the direction the non-thumb fingertips' centroid moves (all
  fingertips if no thumb is known; the thumb's opposition would tilt it) when
  every joint
  goes from the open posture to the middle of its range, made orthogonal to
  finger_direction.
- flexion joints: the independent joints whose axis at the open posture is
  within 45 degrees of palm_normal x finger_direction (the palm's lateral
  axis)."""

from __future__ import annotations

import logging
import re

import numpy as np

from drake_synergy.hands.importer.common import Coupling, Record, format_float

DEFAULT_RADIUS = 0.01  # m
FINGER_TOKENS = (
    ("thumb", "thumb"),
    ("th", "thumb"),
    ("index", "index"),
    ("ff", "index"),
    ("middle", "middle"),
    ("mf", "middle"),
    ("ring", "ring"),
    ("rf", "ring"),
    ("little", "little"),
    ("pinky", "little"),
    ("lf", "little"),
)


class _Collect(logging.Handler):
    def __init__(self):
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record):
        self.messages.append(record.getMessage())


def load(model_path, palm: str):
    """(diagram-free plant, scene graph, Drake's warnings) of the converted
    model with its palm welded to the world, finalized as a SAP plant."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder

    handler = _Collect()
    logger = logging.getLogger("drake")
    logger.addHandler(handler)
    try:
        builder = DiagramBuilder()
        config = MultibodyPlantConfig(
            time_step=1e-3, discrete_contact_approximation="sap"
        )
        plant, scene_graph = AddMultibodyPlant(config, builder)
        parser = Parser(plant)
        parser.SetStrictParsing()
        try:
            parser.AddModels(str(model_path))
            plant.WeldFrames(
                plant.world_frame(), plant.GetFrameByName(palm), RigidTransform()
            )
            plant.Finalize()
        except RuntimeError as error:
            message = " ".join(str(error).split())
            raise ValueError(
                f"Drake does not load the converted model: {message}"
            ) from None
        diagram = builder.Build()
    finally:
        logger.removeHandler(handler)
    return diagram, plant, scene_graph, handler.messages


def one_dof_joints(plant) -> list:
    from pydrake.multibody.tree import JointIndex

    joints = [plant.get_joint(JointIndex(i)) for i in range(plant.num_joints())]
    joints = [j for j in joints if j.num_positions() == 1]
    return sorted(joints, key=lambda j: j.position_start())


def resolve(couplings: list[Coupling], values: dict[str, float]) -> dict[str, float]:
    """``values`` of the independent joints, with every follower computed
    through its chain of couplings."""
    out = dict(values)
    rule = {c.follower: c for c in couplings}

    def value(joint: str, depth: int = 0) -> float:
        if joint in out:
            return out[joint]
        c = rule[joint]
        out[joint] = c.multiplier * value(c.leader, depth + 1) + c.offset
        return out[joint]

    for joint in rule:
        value(joint)
    return out


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    n = np.linalg.norm(v)
    return v / n if n > 1e-12 else v * 0.0


def _support_and_radius(shape, R, d):
    """(extent of the shape along unit d from its centre, contact radius);
    R: the shape's orientation in the body frame."""
    from pydrake.geometry import Box, Capsule, Convex, Cylinder, Ellipsoid, Mesh, Sphere

    local = R.T @ d
    if isinstance(shape, Sphere):
        return shape.radius(), shape.radius(), "sphere radius"
    if isinstance(shape, Capsule):
        reach = shape.length() / 2 * abs(local[2]) + shape.radius()
        return reach, shape.radius(), "capsule radius"
    if isinstance(shape, Cylinder):
        side = np.sqrt(max(0.0, 1 - local[2] ** 2))
        r = shape.radius()
        return shape.length() / 2 * abs(local[2]) + r * side, r, "cylinder radius"
    if isinstance(shape, Box):
        half = np.array(shape.size()) / 2
        rule = "half the box's smallest size"
        return float(np.abs(local) @ half), float(min(half)), rule
    if isinstance(shape, Ellipsoid):
        axes = np.array([shape.a(), shape.b(), shape.c()])
        reach = float(np.linalg.norm(axes * local))
        return reach, float(min(axes)), "smallest semi-axis"
    if isinstance(shape, Mesh | Convex):
        vertices = np.array(shape.GetConvexHull().vertices())
        centre = (vertices.max(0) + vertices.min(0)) / 2
        extent = (vertices - centre) @ local
        half = float(min(vertices.max(0) - vertices.min(0)) / 2)
        return float(extent.max()), half, "half the mesh box's smallest extent"
    return 0.0, DEFAULT_RADIUS, f"default {DEFAULT_RADIUS} m"


def parent_joint(plant, body):
    """The joint whose child is ``body`` (None for a root)."""
    from pydrake.multibody.tree import JointIndex

    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        if joint.child_body().index() == body.index():
            return joint
    return None


def tip_geometry(plant, scene_graph, context, body_name: str, site):
    """(tip offset in the body frame, contact radius, the offset's rule, the
    radius's rule)."""
    from pydrake.geometry import Role

    body = plant.GetBodyByName(body_name)
    inspector = scene_graph.model_inspector()
    frame_id = plant.GetBodyFrameIdOrThrow(body.index())
    ids = inspector.GetGeometries(frame_id, Role.kProximity)
    # The origin of the chain's last moving joint, in the tip body's frame.
    node, joint_origin = body, np.zeros(3)
    while (joint := parent_joint(plant, node)) is not None:
        if joint.num_positions() > 0:
            joint_origin = plant.CalcRelativeTransform(
                context, body.body_frame(), joint.frame_on_child()
            ).translation()
            break
        node = joint.parent_body()
    best = None
    for gid in ids:
        X = inspector.GetPoseInFrame(gid)
        centre = X.translation()
        d = _unit(centre - joint_origin)
        if not d.any():
            d = _unit(-joint_origin) if np.linalg.norm(joint_origin) > 1e-9 else None
            d = np.array([0.0, 0.0, 1.0]) if d is None or not d.any() else d
        extent, radius, kind = _support_and_radius(
            inspector.GetShape(gid), X.rotation().matrix(), d
        )
        reach = float((centre - joint_origin) @ d + extent)
        if best is None or reach > best[0]:
            best = (reach, centre + (extent - radius) * d, radius, kind)
    radius, kind = (best[2], best[3]) if best else (DEFAULT_RADIUS, "default")
    if best is not None and kind.startswith(("sphere", "capsule")):
        # The tip is the centre of the round end that touches: the point the
        # contact radius measures from. (A tip site may sit on or past the
        # surface: the Shadow's S_*tip sites are 1.5-2 mm past its capsules'
        # end-cap centres, which would put the modelled pad outside the real
        # one.)
        rule = f"centre of the {kind.split()[0]}'s far end"
        if site is not None:
            rule += f" (site {site[0]} at {vector(site[1])} not used)"
        return best[1], radius, rule, kind
    if site is not None:
        return np.array(site[1]), radius, f"site {site[0]}", kind
    if best is None:
        return np.zeros(3), radius, "no collision geometry: body origin", kind
    return best[1], radius, "far end of the collision geometry", kind


def finger_name(plant, body_name: str, used: set[str]) -> str | None:
    body = plant.GetBodyByName(body_name)
    names = [body.name()]
    while (joint := parent_joint(plant, body)) is not None:
        body = joint.parent_body()
        names.append(body.name())
    for name in names:
        for token in re.split(r"[^a-z0-9]+", name.lower()):
            for key, finger in FINGER_TOKENS:
                if token.startswith(key) and finger not in used:
                    return finger
    return None


def axes(tips_open, tips_mid, thumbs, record: Record):
    """(finger_direction, palm_normal) in the palm frame."""
    keep = [i for i in range(len(tips_open)) if i not in thumbs] or list(
        range(len(tips_open))
    )
    direction = _unit(np.mean([_unit(tips_open[i]) for i in keep], axis=0))
    move = np.mean([tips_mid[i] - tips_open[i] for i in keep], axis=0)
    normal = _unit(move - (move @ direction) * direction)
    if not normal.any():
        normal = _unit(np.cross(direction, [1.0, 0.0, 0.0]))
        if not normal.any():
            normal = _unit(np.cross(direction, [0.0, 1.0, 0.0]))
        record.warn("the fingertips do not move on closing: palm_normal arbitrary")
    record.guess(
        f"finger_direction = {vector(direction)} (mean direction from the palm "
        "origin to the non-thumb fingertips at the open posture)"
    )
    record.guess(
        f"palm_normal = {vector(normal)} (the non-thumb fingertips' centroid "
        "motion from the open posture to mid-range, made orthogonal to "
        "finger_direction)"
    )
    return direction, normal


def vector(v) -> str:
    return "[" + ", ".join(format_float(round(float(x), 6)) for x in v) + "]"
