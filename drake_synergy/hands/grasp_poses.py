"""Documented grasp poses: where a shipped object sits in a hand, and the
hand's start posture, so that an own diagram need not copy numbers out of
the scenario files.

``grasp_pose(hand, grasp)`` returns a GraspPose: the object (name, scale,
orientation), its centre in the palm frame, and the start posture of the
hand's independent joints (the ``<mimic>`` followers follow from
``start_positions``). The poses are the ones the shipped experiments start
from (``diagrams/*.scenarios.yaml``; tests check they still agree):

* dlr_hand_ii / ball: the Salvietti et al. grasp (``sipc_ball_grasp``):
  every fingertip 8 mm from the 35 mm ball, their centroid at its centre;
  the s-IPC closes the fingers from there.
* schunk_s5fh / one per Table II grasp type: the hand open (m = 0) and the
  object where the stand holds it (the placement rule of
  ``experiments.ficuciello.placement``: the pre-shape's fingertips 5 mm deep
  in the object); the synergy CLIK closes the hand from there.

The box and the small cube have no documented grasp pose.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw

from drake_synergy.hands import models


@dataclasses.dataclass(frozen=True)
class GraspPose:
    """An object placed for a grasp by a hand, and the hand's start posture.

    Attributes:
        hand: the hand model (one of models.HAND_NAMES).
        grasp: the grasp's name (the object's, or the S5FH grasp type).
        object: the object model (one of models.OBJECT_NAMES).
        scale: the object's scale (as models.add_object's ``scale``).
        p_PO: object centre in the palm frame (m).
        rpy_PO_deg: object orientation in the palm frame, roll-pitch-yaw (deg).
        q_independent: start positions of the hand's independent joints
            (rad, ``HandSpec.independent_joint_names`` order).
        source: where the numbers come from.
    """

    hand: str
    grasp: str
    object: str
    scale: float
    p_PO: tuple[float, float, float]
    rpy_PO_deg: tuple[float, float, float]
    q_independent: tuple[float, ...]
    source: str

    def X_PO(self) -> RigidTransform:
        """The object's pose in the palm frame."""
        rpy = RollPitchYaw(np.radians(np.asarray(self.rpy_PO_deg, dtype=float)))
        return RigidTransform(rpy, np.asarray(self.p_PO, dtype=float))

    def X_WO(self, X_WP: RigidTransform | None = None) -> RigidTransform:
        """The object's pose in world for a palm welded at ``X_WP``."""
        return (X_WP if X_WP is not None else RigidTransform()) @ self.X_PO()

    def start_positions(self) -> np.ndarray:
        """Every joint of the hand at the start (``HandSpec.joint_names``
        order), the ``<mimic>`` followers set from their leaders."""
        return start_positions(models.hand_spec(self.hand), self.q_independent)


def start_positions(spec: models.HandSpec, q_independent) -> np.ndarray:
    """Every joint of ``spec`` (``joint_names`` order) from its independent
    joints: q = C q_ind, so that coupled joints start consistent."""
    from drake_synergy.hands.kinematics import coupling_matrix

    C = coupling_matrix(spec)
    q_ind = np.asarray(q_independent, dtype=float)
    if q_ind.shape != (C.shape[1],):
        raise ValueError(
            f"q_independent must have {C.shape[1]} values (the independent joints "
            f"of {spec.name}), got shape {q_ind.shape}"
        )
    return C @ q_ind


_S5FH_OPEN = (0.0,) * 9
_S5FH_SOURCE = (
    "diagrams/s5fh.scenarios.yaml ({grasp}): the open hand and the stand "
    "position of experiments.ficuciello.placement"
)

_POSES = (
    GraspPose(
        hand="dlr_hand_ii",
        grasp="ball",
        object="ball",
        scale=1.0,
        p_PO=(0.0, 0.0924, 0.074),
        rpy_PO_deg=(0.0, 0.0, 0.0),
        # abd, prox, med of thumb, index, middle, ring.
        q_independent=(
            0.0,
            0.061,
            0.567,
            0.138,
            0.231,
            1.094,
            0.0,
            -0.048,
            0.679,
            -0.138,
            0.231,
            1.094,
        ),  # fmt: skip
        source="diagrams/sipc.scenarios.yaml (sipc_ball_grasp): every fingertip "
        "8 mm from the ball, their centroid at its centre",
    ),
    *(
        GraspPose(
            hand="schunk_s5fh",
            grasp=grasp,
            object=obj,
            scale=scale,
            p_PO=p_PO,
            rpy_PO_deg=rpy,
            q_independent=_S5FH_OPEN,
            source=_S5FH_SOURCE.format(grasp=grasp),
        )
        for grasp, obj, scale, p_PO, rpy in (
            ("bipodal", "small_sphere", 0.906, (0.02059, 0.12819, 0.05791), (0, 0, 0)),
            ("tripodal", "small_sphere", 1.264, (0.01292, 0.13537, 0.05098), (0, 0, 0)),
            (
                "sphere_five_finger",
                "ball",
                1.1,
                (-0.00019, 0.14786, 0.05092),
                (0, 0, 0),
            ),
            (
                "cylinder_five_finger",
                "cylinder",
                0.662,
                (-0.00377, 0.12641, 0.05518),
                (0, 0, 0),
            ),
            ("lateral", "plate", 0.636, (0.02858, 0.11568, 0.05432), (0, 90, 0)),
        )
    ),
)
_DEFAULT_GRASP = {"dlr_hand_ii": "ball", "schunk_s5fh": "sphere_five_finger"}


def grasp_names(hand: str) -> list[str]:
    """The documented grasps of ``hand`` ([] for a hand without any)."""
    return [pose.grasp for pose in _POSES if pose.hand == hand]


def grasp_pose(hand: str, grasp: str | None = None) -> GraspPose:
    """The documented grasp pose ``grasp`` of ``hand`` (default: the ball for
    the DLR Hand II, the five-finger sphere grasp for the S5FH).

    Raises:
        ValueError: naming the hands and grasps that have a pose.
    """
    if hand not in _DEFAULT_GRASP:
        raise ValueError(
            f"hand must be one of {sorted(_DEFAULT_GRASP)} (the hands with a "
            f"documented grasp pose), got {hand!r}"
        )
    grasp = _DEFAULT_GRASP[hand] if grasp is None else grasp
    for pose in _POSES:
        if pose.hand == hand and pose.grasp == grasp:
            return pose
    raise ValueError(
        f"grasp must be one of {grasp_names(hand)} for {hand}, got {grasp!r}"
    )
