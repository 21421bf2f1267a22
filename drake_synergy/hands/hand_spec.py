"""HandSpec: what a controller needs to know about a hand model, as loaded
from its hand description (``hand_description``, ``hand_loading``)."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from drake_synergy.hands.hand_description import rotation_robot_human

HAND_NAMES = ("paradigmatic_hand", "dlr_hand_ii", "schunk_s5fh")
PACKAGE_NAME = "drake_synergy"


def shipped_url(name: str) -> str:
    """The package URL of a shipped hand's model."""
    return f"package://{PACKAGE_NAME}/{name}/{name}.urdf"


@dataclasses.dataclass(frozen=True)
class Mimic:
    """q_follower = multiplier * q_leader + offset (a URDF <mimic> element, or
    a coupling of a hand description)."""

    follower: str
    leader: str
    multiplier: float
    offset: float = 0.0


@dataclasses.dataclass(frozen=True, eq=False)
class HandSpec:
    """What a controller needs to know about a hand model: its hand
    description (``hand_description``), checked against the model.

    Attributes:
        name: the hand's name (a folder of ``urdf/`` for a shipped hand).
        url: the model, ``package://...`` or ``file:///...``.
        fingers: finger names, thumb first.
        tip_frames: ``<finger>_tip`` frame names, in finger order (add_hand
            adds them where the model has none).
        joint_names: every joint of the hand, in the order of q.
        actuated_joint_names: the joints with an actuator, in model order.
        mimics: coupled joints, each follower of an independent leader
            (chains resolved; offsets kept).
        S_m: for the S5FH the 20 x 9 mechanical synergy matrix (q = S_m m),
            rows in ``joint_names`` order; else None.
        motor_names: the S5FH's 9 motors (columns of S_m); else ().
        motor_joint_names: the actuated leader joint of each motor; else ().
        palm_frame: the body or frame welded to the world.
        tip_bodies, tip_offsets, tip_radii: each fingertip's body, its
            contact point in that body (m) and its contact radius (m).
        palm_normal, finger_direction: the palm frame's axes (unit) out of
            its inner face and along the extended fingers.
        couplings: the couplings as the description states them (chains not
            resolved); add_hand adds those the model's parser does not.
        model_followers: the followers the model's own parser couples.
        flexion_joints: the independent joints that close a finger.
        finger_bodies: per finger, the bodies that move only that finger.
        finger_joints: per finger, the joints whose child is such a body.
        default_positions, open_positions: independent-joint postures.
        package_xmls: package.xml files the model's package:// URLs need.
        source: the hand description file ("" if none).
        self_collisions: False: the diagrams filter every contact within
            the hand (models.filter_self_collisions).
    """

    name: str
    url: str
    fingers: tuple[str, ...]
    tip_frames: tuple[str, ...]
    joint_names: tuple[str, ...]
    actuated_joint_names: tuple[str, ...]
    mimics: tuple[Mimic, ...]
    S_m: np.ndarray | None = None
    motor_names: tuple[str, ...] = ()
    motor_joint_names: tuple[str, ...] = ()
    palm_frame: str = "palm"
    tip_bodies: tuple[str, ...] = ()
    tip_offsets: np.ndarray | None = None
    tip_radii: np.ndarray | None = None
    palm_normal: np.ndarray | None = None
    finger_direction: np.ndarray | None = None
    couplings: tuple[Mimic, ...] = ()
    model_followers: frozenset = frozenset()
    flexion_joints: tuple[str, ...] = ()
    finger_bodies: tuple[tuple[str, ...], ...] = ()
    finger_joints: tuple[tuple[str, ...], ...] = ()
    default_positions: np.ndarray | None = None
    open_positions: np.ndarray | None = None
    package_xmls: tuple[str, ...] = ()
    source: str = ""
    self_collisions: bool = True

    @property
    def num_fingers(self) -> int:
        return len(self.fingers)

    @property
    def independent_joint_names(self) -> tuple[str, ...]:
        followers = {m.follower for m in self.mimics}
        return tuple(j for j in self.joint_names if j not in followers)

    @property
    def shipped(self) -> bool:
        """True for the package's own hands (their closed-form kernels)."""
        return self.name in HAND_NAMES and self.url == shipped_url(self.name)

    @property
    def R_robot_human(self):
        """R_rh: the paradigmatic hand's palm frame in this palm frame, from
        the two palms' axes (hand_description.rotation_robot_human)."""
        from pydrake.math import RotationMatrix

        return RotationMatrix(
            rotation_robot_human(self.palm_normal, self.finger_direction)
        )

    def check_fully_actuated(self) -> None:
        """Raises unless every independent joint has an actuator (what a
        controller of the hand needs)."""
        missing = [
            j
            for j in self.independent_joint_names
            if j not in self.actuated_joint_names
        ]
        if missing:
            raise ValueError(
                f"hand {self.source or self.name}: every independent joint needs an "
                f"actuator, these have none: {missing} (a URDF without "
                "<transmission> has no actuators in Drake; drake-synergy "
                "import-hand adds them)"
            )

    def finger_index(self, finger: str) -> int:
        if finger not in self.fingers:
            raise ValueError(
                f"finger must be one of {list(self.fingers)} of {self.name}, "
                f"got {finger!r}"
            )
        return self.fingers.index(finger)

    def finger_of_body(self, body_name: str) -> int | None:
        """The finger a body moves alone (None: the palm or a shared link)."""
        return self._finger_of_body.get(body_name)

    def finger_of_joint(self, joint_name: str) -> int | None:
        """The finger a joint moves alone (None: a joint shared by fingers)."""
        return self._finger_of_joint.get(joint_name)

    @functools.cached_property
    def _finger_of_body(self) -> dict[str, int]:
        return {b: k for k, names in enumerate(self.finger_bodies) for b in names}

    @functools.cached_property
    def _finger_of_joint(self) -> dict[str, int]:
        return {j: k for k, names in enumerate(self.finger_joints) for j in names}
