"""Draws the mapping's abstractions in Meshcat, into the recording: the
virtual sphere on the paradigmatic hand, the s-IPC virtual object frame (and
its desired pose) as triads, and the connection springs as thin cylinders."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import Cylinder, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import LeafSystem

from drake_synergy import replay
from drake_synergy.hands import kinematics, models

_ROOT = "/synergy"
_AXIS_COLORS = (Rgba(0.9, 0.1, 0.1, 1), Rgba(0.1, 0.8, 0.1, 1), Rgba(0.1, 0.2, 0.9, 1))


def _segment_pose(a: np.ndarray, b: np.ndarray) -> tuple[RigidTransform, float]:
    """Pose of a z-axis cylinder from a to b, and its length."""
    axis = b - a
    length = float(np.linalg.norm(axis))
    if length < 1e-9:
        return RigidTransform(a), 1e-9
    R = RotationMatrix.MakeFromOneVector(axis / length, 2)
    return RigidTransform(R, 0.5 * (a + b)), length


class ReplayOverlay(LeafSystem):
    """Publishes the overlay into Meshcat every ``period`` (and its recording).

    .. pydrake_system::

        name: ReplayOverlay
        input_ports:
        - sphere
        - X_WO
        - X_WO_desired
        - hand_state

    Args:
        meshcat: the Meshcat that records the replay.
        X_WH: the paradigmatic hand's palm pose in world (``sphere`` is in it).
        hand: the robot HandSpec; X_WP its palm pose (for the springs).
        period: publish period (s).
        triad_length: length of the frame triads (m).
        sipc: draw the s-IPC frames and springs (needs X_WO, X_WO_desired and
            hand_state); False: the sphere only.
    """

    def __init__(
        self, *, meshcat, X_WH, hand, X_WP, period, triad_length=0.04, sipc=True
    ):
        super().__init__()
        hand = models.resolve_hand(hand)
        self._meshcat = meshcat
        self._X_WH = X_WH
        self._n = hand.num_fingers
        self._sphere = self.DeclareVectorInputPort("sphere", 4)
        self._sipc = sipc
        self.DeclarePeriodicPublishEvent(period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)
        meshcat.SetObject(f"{_ROOT}/sphere", Sphere(1.0), Rgba(0.3, 0.6, 1.0, 0.25))
        if not sipc:
            return
        self._plant = MultibodyPlant(0.0)
        instance = models.add_hand(self._plant, hand, X_WP)
        self._plant.Finalize()
        self._plant_context = self._plant.CreateDefaultContext()
        self._tips = kinematics.FingertipKinematics(self._plant, hand, instance)
        pose = AbstractValue.Make(RigidTransform())
        self._X_WO = self.DeclareAbstractInputPort("X_WO", pose)
        self._X_WO_desired = self.DeclareAbstractInputPort("X_WO_desired", pose)
        self._state = self.DeclareVectorInputPort(
            "hand_state", self._plant.num_multibody_states()
        )
        # Geometry once; only transforms (and the sphere's scale) animate.
        for name, alpha, length in (
            ("X_WO", 1.0, triad_length),
            ("X_WO_desired", 0.35, 0.8 * triad_length),
        ):
            for k, color in enumerate(_AXIS_COLORS):
                path = f"{_ROOT}/{name}/{'xyz'[k]}"
                meshcat.SetObject(
                    path, Cylinder(0.0015, length), Rgba(*color.rgba[:3], alpha)
                )
                replay.draw_on_top(meshcat, path)
                axis = np.eye(3)[k] * length / 2
                R = RotationMatrix.MakeFromOneVector(np.eye(3)[k], 2)
                meshcat.SetTransform(path, RigidTransform(R, axis))
        for i in range(self._n):
            meshcat.SetObject(
                f"{_ROOT}/spring{i}", Cylinder(0.001, 1.0), Rgba(0.95, 0.7, 0.1, 0.9)
            )
            replay.draw_on_top(meshcat, f"{_ROOT}/spring{i}")

    def _set(self, path, X, t, scale=None):
        self._meshcat.SetTransform(path, X, t)
        if scale is not None:
            self._meshcat.SetProperty(path, "scale", list(scale), t)

    def _publish(self, context):
        t = context.get_time()
        sphere = self._sphere.Eval(context)
        center = self._X_WH @ sphere[:3]
        self._set(f"{_ROOT}/sphere", RigidTransform(center), t, [sphere[3]] * 3)
        if not self._sipc:
            return
        self._set(f"{_ROOT}/X_WO", self._X_WO.Eval(context), t)
        self._set(f"{_ROOT}/X_WO_desired", self._X_WO_desired.Eval(context), t)
        self._plant.SetPositionsAndVelocities(
            self._plant_context, self._state.Eval(context)
        )
        tips = self._tips.positions(self._plant_context)
        x_O = self._X_WO.Eval(context).translation()
        for i, tip in enumerate(tips):
            X, length = _segment_pose(tip, x_O)
            self._set(f"{_ROOT}/spring{i}", X, t, [1.0, 1.0, length])
