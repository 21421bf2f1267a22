"""Turning the diagrams' signals into loggable vectors."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.plant import ContactResults
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_synergy.hands import models
from drake_synergy.systems.recorder import pose_to_vector


class PoseToVector(LeafSystem):
    """A RigidTransform as the vector [x, y, z, qw, qx, qy, qz].

    .. pydrake_system::

        name: PoseToVector
        input_ports:
        - pose
        output_ports:
        - vector
    """

    def __init__(self):
        super().__init__()
        self._input = self.DeclareAbstractInputPort(
            "pose", AbstractValue.Make(RigidTransform())
        )
        self.DeclareVectorOutputPort("vector", BasicVector(7), self._calc)

    def _calc(self, context, output):
        output.SetFromVector(pose_to_vector(self._input.Eval(context)))


def finger_of_body(body_name: str, spec: models.HandSpec) -> int | None:
    """The finger index of a hand link that moves one finger alone (the
    hand's tree between its palm and that fingertip), else None."""
    return spec.finger_of_body(body_name)


class FingerForces:
    """ContactResults → per-finger contact force magnitude (n_fingers,), N.

    Sums |f| of the point contacts between each finger's links and the
    object body (0 where a finger does not touch); with ``normal=True`` the
    normal components |f·n̂| instead (the finger's grip force). A plain
    callable, so a SignalRecorder can apply it when it samples (no system
    of its own).
    """

    def __init__(
        self,
        *,
        plant,
        hand_instance,
        spec: models.HandSpec,
        object_body,
        normal: bool = False,
    ):
        self._normal = normal
        self._finger_of = {}
        for index in plant.GetBodyIndices(hand_instance):
            finger = finger_of_body(plant.get_body(index).name(), spec)
            if finger is not None:
                self._finger_of[index] = finger
        self._object = object_body.index()
        self._contact_results = plant.get_contact_results_output_port()
        self.num_fingers = spec.num_fingers

    def record(self, recorder, builder, name: str = "finger_forces"):
        """Has ``recorder`` (a SignalRecorder) log these forces from the
        plant's contact results as the signal ``name``."""
        return recorder.record(
            builder,
            self._contact_results,
            name,
            to_vector=self,
            model_value=AbstractValue.Make(ContactResults()),
        )

    def __call__(self, results: ContactResults) -> np.ndarray:
        forces = [0.0] * self.num_fingers
        finger_of, target = self._finger_of, self._object
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            a, b = info.bodyA_index(), info.bodyB_index()
            other = b if a == target else a if b == target else None
            finger = finger_of.get(other)
            if finger is not None:
                f = info.contact_force()
                if self._normal:
                    n = info.point_pair().nhat_BA_W
                    forces[finger] += abs(f[0] * n[0] + f[1] * n[1] + f[2] * n[2])
                else:
                    forces[finger] += math.hypot(*f)
        return np.array(forces)
