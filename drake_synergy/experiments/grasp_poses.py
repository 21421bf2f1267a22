"""Documented grasp poses: where a shipped object sits in a hand, and the
hand's start posture, so that an own diagram need not copy numbers out of
the scenario files.

``grasp_pose(hand, grasp)`` returns a GraspPose: the object (name, scale,
orientation), its centre in the palm frame, and the start posture of the
hand's independent joints (the ``<mimic>`` followers follow from
``start_positions``). The poses are read from the shipped experiments' starts
(``diagrams/*.scenarios.yaml``):

* dlr_hand_ii / ball: the Salvietti et al. grasp (``sipc_ball_grasp``):
  every fingertip 8 mm from the 35 mm ball, their centroid at its centre;
  the s-IPC closes the fingers from there.
* schunk_s5fh / one per Table II grasp type: the hand open (m = 0) and the
  object where the stand holds it (the placement rule of
  ``experiments.ficuciello.placement``); the synergy CLIK closes the hand
  from there.

The box and the small cube have no documented grasp pose.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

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


_DEFAULT_GRASP = {"dlr_hand_ii": "ball", "schunk_s5fh": "sphere_five_finger"}


@functools.cache
def _poses() -> tuple[GraspPose, ...]:
    """The poses, read from the shipped scenarios (so they cannot drift from
    the experiments): the Salvietti et al. grasp's start, and each Table II
    grasp's start by the placement rule of experiments.ficuciello."""
    from drake_synergy.experiments.ficuciello import grasp_plant
    from drake_synergy.experiments.ficuciello import scenarios as s5fh
    from drake_synergy.experiments.salvietti import scenarios as salvietti

    dlr = salvietti.load_scenario("sipc_ball_grasp")
    poses = [
        GraspPose(
            hand="dlr_hand_ii",
            grasp="ball",
            object=dlr.object.name,
            scale=dlr.object.scale,
            p_PO=tuple(float(v) for v in dlr.object.position_in_palm),
            rpy_PO_deg=(0.0, 0.0, 0.0),
            q_independent=tuple(float(v) for v in dlr.initial_positions),
            source="diagrams/sipc.scenarios.yaml (sipc_ball_grasp): every "
            "fingertip 8 mm from the ball, their centroid at its centre",
        )
    ]
    spec = models.hand_spec("schunk_s5fh")
    independent = [spec.joint_names.index(n) for n in spec.independent_joint_names]
    for grasp in s5fh.scenario_names():
        scenario = s5fh.load_grasp_scenario(grasp)
        start = grasp_plant.grasp_start(scenario)
        q = spec.S_m @ start.m_start
        rpy = RollPitchYaw(RotationMatrix(start.R_PO)).vector()
        poses.append(
            GraspPose(
                hand="schunk_s5fh",
                grasp=grasp,
                object=scenario.object.name,
                scale=scenario.object.scale,
                p_PO=tuple(float(v) for v in start.p_PO),
                rpy_PO_deg=tuple(float(v) for v in np.degrees(rpy)),
                q_independent=tuple(float(v) for v in q[independent]),
                source=f"diagrams/s5fh.scenarios.yaml ({grasp}): the start "
                "posture and the stand position of experiments.ficuciello."
                "placement",
            )
        )
    return tuple(poses)


def grasp_names(hand: str) -> list[str]:
    """The documented grasps of ``hand`` ([] for a hand without any)."""
    return [pose.grasp for pose in _poses() if pose.hand == hand]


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
    for pose in _poses():
        if pose.hand == hand and pose.grasp == grasp:
            return pose
    raise ValueError(
        f"grasp must be one of {grasp_names(hand)} for {hand}, got {grasp!r}"
    )
