"""Hand descriptions: a hand model described by data (a YAML file), not code.

A hand description names what the controllers need to know about a hand
model that they cannot read from the model itself: which frame is the palm
(and how the palm is oriented), which body carries each fingertip and where
its contact point is, which joints are coupled and how, which are actuated.
The shipped hands are described the same way (``urdf/<hand>/<hand>.hand.yaml``),
so every layer takes one path; ``drake-synergy import-hand`` writes one for a
third-party model. Loading checks the description against the model (Drake
parses it) and returns a ``models.HandSpec``.
"""

import dataclasses
from pathlib import Path

import numpy as np

from drake_synergy import checks


@dataclasses.dataclass
class FingerDescription:
    # The finger's name (by convention the thumb is listed first).
    name: str = ""
    # The body (link) of the model that carries the fingertip.
    tip_body: str = ""
    # The fingertip's contact point in tip_body's frame (m): the centre of
    # the fingertip's pad (of its sphere, for a spherical tip).
    tip_offset: list[float] = dataclasses.field(default_factory=lambda: [0.0] * 3)
    # The fingertip's contact radius (m, > 0): the object-side gap of a tip
    # is its distance to the object minus this radius.
    contact_radius: float = 0.01


@dataclasses.dataclass
class CouplingDescription:
    # q_follower = multiplier * q_leader + offset (a URDF <mimic>, an MJCF
    # tendon or joint equality). The leader may itself be a follower (a
    # chain); the loader resolves chains to independent joints.
    follower: str = ""
    leader: str = ""
    multiplier: float = 1.0
    offset: float = 0.0


@dataclasses.dataclass
class HandDescription:
    # The hand's name ([a-z0-9_]; the model instance's name in a plant).
    name: str = ""
    # The model file (URDF, SDF or MJCF .xml): a path relative to this YAML
    # file, an absolute path, or a package:// URL.
    model: str = ""
    # package.xml files (paths relative to this YAML file) whose packages the
    # model's package:// URLs use. The project's own package is always known.
    packages: list[str] = dataclasses.field(default_factory=list)
    # The palm: a body or frame of the model, welded to the world at X_WP.
    palm: str = "palm"
    # Palm frame: the unit axis out of the palm's inner face, the side towards
    # which the fingers close. With finger_direction it fixes R_rh, the
    # rotation that aligns the human palm with this one (the mapping).
    palm_normal: list[float] = dataclasses.field(default_factory=lambda: [0, 1, 0])
    # Palm frame: the unit axis from the palm along the extended fingers.
    finger_direction: list[float] = dataclasses.field(
        default_factory=lambda: [0.0, 0.0, 1.0]
    )
    # The fingers, in order (the s-IPC's x_1..x_n; thumb first).
    fingers: list[FingerDescription] = dataclasses.field(default_factory=list)
    # Every moving joint of the hand, in the order of q (empty: the model's
    # 1-dof joints in model order).
    joints: list[str] = dataclasses.field(default_factory=list)
    # The joints that have an actuator in the model (empty: every
    # independent joint). Every independent joint must be actuated.
    actuated: list[str] = dataclasses.field(default_factory=list)
    # The joint couplings (followers of other joints).
    couplings: list[CouplingDescription] = dataclasses.field(default_factory=list)
    # The joints that close (flex) a finger; they carry a grasp's closing
    # preload (empty: none).
    flexion_joints: list[str] = dataclasses.field(default_factory=list)
    # Posture of the independent joints at rest (joint name: rad or m;
    # missing joints: 0).
    default_positions: dict[str, float] = dataclasses.field(default_factory=dict)
    # The open hand, from which a generic grasp start closes (missing
    # joints: their default position).
    open_positions: dict[str, float] = dataclasses.field(default_factory=dict)
    # True: the hand's links collide with each other (beyond the parent-child
    # pairs Drake always filters). False (the default): the diagrams filter
    # every contact within the hand (models.filter_self_collisions), so that
    # fingers whose collision geometry overlaps (as the convex hulls of an
    # imported model's meshes often do) do not push each other apart; the
    # contacts with the object are untouched.
    self_collisions: bool = False


def read_hand_description(path) -> HandDescription:
    """The HandDescription of a YAML file (typed: an unknown or mistyped field
    is an error naming the file)."""
    from pydrake.common.yaml import yaml_load_typed

    path = Path(path)
    if path.is_dir():
        raise ValueError(f"hand description {path} is a directory, not a YAML file")
    if not path.is_file():
        raise ValueError(f"hand description {path} does not exist")
    try:
        return yaml_load_typed(
            schema=HandDescription, filename=str(path), defaults=HandDescription()
        )
    except RuntimeError as error:
        message = str(error).splitlines()[0]
        raise ValueError(f"hand description {path}: {message}") from None


def unit_axis(values, field: str) -> np.ndarray:
    """A non-zero 3-vector normalised (ValueError naming ``field``)."""
    axis = checks.vector(values, field, 3)
    norm = np.linalg.norm(axis)
    if not norm > 1e-9:
        raise ValueError(f"{field} must be a non-zero 3-vector, got {list(values)}")
    return axis / norm


def resolve_couplings(
    couplings: list[CouplingDescription], source: str
) -> dict[str, tuple[str, float, float]]:
    """{follower: (independent leader, multiplier, offset)} with chains
    resolved: q_f = m_2 (m_1 q_L + o_1) + o_2 = (m_2 m_1) q_L + (m_2 o_1 + o_2)."""
    direct = {}
    for c in couplings:
        if c.follower in direct:
            raise ValueError(f"{source}: joint {c.follower!r} is a follower twice")
        if c.follower == c.leader:
            raise ValueError(f"{source}: joint {c.follower!r} follows itself")
        checks.vector([c.multiplier, c.offset], f"{source}: coupling {c.follower}", 2)
        direct[c.follower] = (c.leader, float(c.multiplier), float(c.offset))
    resolved = {}
    for follower in direct:
        leader, multiplier, offset = direct[follower]
        seen = {follower}
        while leader in direct:
            if leader in seen:
                raise ValueError(f"{source}: couplings form a cycle through {leader!r}")
            seen.add(leader)
            next_leader, m, o = direct[leader]
            # q_leader = m q_next + o, so q_f = multiplier (m q_next + o) + offset.
            leader, multiplier, offset = (
                next_leader,
                multiplier * m,
                multiplier * o + offset,
            )
        resolved[follower] = (leader, multiplier, offset)
    return resolved


def rotation_robot_human(palm_normal, finger_direction) -> np.ndarray:
    """R_rh: the paradigmatic hand's palm frame in a robot's palm frame, from
    the two palms' axes. The paradigmatic hand's fingers point along its
    palm's +y and close towards its −z; R_rh maps those two axes (and their
    cross product) onto the robot's finger_direction and palm_normal."""
    d = unit_axis(finger_direction, "finger_direction")
    n = np.asarray(palm_normal, dtype=float)
    # The palm normal made orthogonal to the finger direction.
    n = unit_axis(n - (n @ d) * d, "palm_normal (orthogonal to finger_direction)")
    human = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])
    human = np.column_stack([human, np.cross(human[:, 0], human[:, 1])])
    robot = np.column_stack([d, n, np.cross(d, n)])
    return robot @ human.T
