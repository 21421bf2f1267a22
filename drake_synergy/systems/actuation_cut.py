"""A Drake system that cuts one finger's actuation from a given time on.

Models a finger losing its actuation, and hence its contact with a grasped
object, in the robustness experiments of the static Intrinsically Passive
Controller (G. Salvietti, T. Wimböck and D. Prattichizzo, "A Static
Intrinsically Passive Controller to Enhance Grasp Stability of Object-based
Mapping between Human and Robotic Hands"), which claims stability when a
finger loses contact.
"""

import math

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_synergy.hands import models


def finger_actuator_mask(hand, finger, actuator_joint_names=None):
    """Which actuators belong to a finger: those of the joints that move it
    alone (``HandSpec.finger_of_joint``).

    Args:
        hand: The hand's HandSpec.
        finger: One of ``hand.fingers``.
        actuator_joint_names: The joint of each actuator in actuation order;
            default ``hand.actuated_joint_names`` (the model order).

    Returns:
        Boolean mask over the actuators, True for the finger's.
    """
    hand = models.resolve_hand(hand)
    k = hand.finger_index(finger)  # raises naming the allowed fingers
    names = (
        hand.actuated_joint_names
        if actuator_joint_names is None
        else tuple(actuator_joint_names)
    )
    unknown = [name for name in names if name not in hand.joint_names]
    if unknown:
        raise ValueError(
            f"actuator_joint_names must be joints of {hand.name}, got {unknown}"
        )
    mask = np.array([hand.finger_of_joint(name) == k for name in names], dtype=bool)
    if not mask.any():
        raise ValueError(f"finger {finger!r} of {hand.name} has no actuator in {names}")
    return mask


class ActuationCut(LeafSystem):
    """Passes a hand's actuation through, zeroing one finger's from a time on.

    .. pydrake_system::

        name: ActuationCut
        input_ports:
        - actuation_in
        output_ports:
        - actuation

    ``actuation`` equals ``actuation_in`` for t < ``cut_time``; for
    t >= ``cut_time`` the entries of the actuators of ``finger`` are zero: the
    finger goes limp (only gravity, joint damping and contact act on it), as
    a finger that loses its actuation and with it its contact. Place it
    between a controller's actuation output and the plant's actuation input.
    With a discrete plant the cut takes effect at the first step that starts
    at or after ``cut_time``.

    Args:
        hand: The hand's HandSpec.
        finger: The finger to cut, one of ``hand.fingers``.
        cut_time: Time from which the finger is cut, s (finite).
        actuator_joint_names: The joint of each actuation entry, in port
            order; default ``hand.actuated_joint_names`` (the model order,
            as SipcController.actuator_joint_names).
    """

    def __init__(self, *, hand, finger, cut_time, actuator_joint_names=None):
        super().__init__()
        cut_time = float(cut_time)
        if not math.isfinite(cut_time):
            raise ValueError(f"cut_time must be finite, got {cut_time}")
        self._keep = ~finger_actuator_mask(hand, finger, actuator_joint_names)
        self._cut_time = cut_time
        n_u = self._keep.size
        self._input_port = self.DeclareVectorInputPort("actuation_in", n_u)
        self.DeclareVectorOutputPort(
            "actuation",
            n_u,
            self._calc_actuation,
            prerequisites_of_calc={self.time_ticket(), self._input_port.ticket()},
        )

    @property
    def cut_time(self):
        return self._cut_time

    @property
    def cut_mask(self):
        """True for the actuation entries that are cut."""
        return ~self._keep

    def _calc_actuation(self, context, output):
        u = self._input_port.Eval(context)
        if context.get_time() >= self._cut_time:
            u = u * self._keep
        output.SetFromVector(u)

    @staticmethod
    def AddToBuilder(
        *,
        builder,
        hand,
        finger,
        cut_time,
        actuator_joint_names=None,
        name="actuation_cut",
    ):
        """Adds an ActuationCut named ``name`` to ``builder`` and returns it."""
        return builder.AddNamedSystem(
            name,
            ActuationCut(
                hand=hand,
                finger=finger,
                cut_time=cut_time,
                actuator_joint_names=actuator_joint_names,
            ),
        )
