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


class ContactNormalPower(LeafSystem):
    """The power of the contacts' normal forces on the bodies they separate.

    .. pydrake_system::

        name: ContactNormalPower
        input_ports:
        - contact_results
        output_ports:
        - power

    ``power`` = [Σ f_n v_sep, Σ max(f_n v_sep, 0)] (W) over the point
    contacts of ``contact_results`` (a discrete plant's: the forces of its
    last step with the separation speeds they produced), f_n >= 0 the
    normal force and v_sep the separation speed (> 0 separating). Times the
    time step, the second entry is the energy the contacts gave back to the
    bodies in that step: the release of what SAP's compliant contact had
    stored, which run_energy_balance allows for (its H does not hold it).
    """

    def __init__(self):
        super().__init__()
        self._results = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults())
        )
        self.DeclareVectorOutputPort("power", 2, self._calc)

    def _calc(self, context, output):
        results = self._results.Eval(context)
        total = released = 0.0
        # At every plant step: plain floats cost less than numpy's calls.
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            # f_Bc on B; the pair's normal points from B into A.
            f, n = info.contact_force(), info.point_pair().nhat_BA_W
            f_n = -(f[0] * n[0] + f[1] * n[1] + f[2] * n[2])
            power = float(f_n * info.separation_speed())
            total += power
            released += power if power > 0.0 else 0.0
        output.SetAtIndex(0, total)
        output.SetAtIndex(1, released)
