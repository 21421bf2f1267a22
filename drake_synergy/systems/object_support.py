"""External forces on the grasped object: a support that cancels gravity
until it is released, and disturbance forces."""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from drake_synergy.systems.object_support_config import ObjectSupportConfig
from drake_synergy.systems.system_config import validated_copy


class ReleaseRule:
    """The stand's release rule: at time t, release once ``t >=
    release_time`` or every group (the motor indices of one employed
    finger) has a frozen motor (``frozen``: 0/1 per motor)."""

    def __init__(self, groups, num_motors, release_time):
        self.release_time = release_time
        self._groups = [[int(j) for j in g] for g in groups]
        for group in self._groups:
            if not all(0 <= j < num_motors for j in group):
                raise ValueError(
                    f"release groups must name motors in [0, {num_motors}), got {group}"
                )

    def due(self, t, frozen) -> bool:
        # Checked at every plant step: plain Python on a handful of motors
        # costs less than numpy's calls.
        if t >= self.release_time:
            return True
        mask = np.asarray(frozen).tolist()
        return all(any(mask[j] > 0.5 for j in group) for group in self._groups)


class ObjectSupport(LeafSystem):
    """Applies the support and disturbance forces to one body.

    .. pydrake_system::

        name: ObjectSupport
        input_ports:
        - object_state (with hold_stiffness > 0)
        - frozen (with release_groups)
        output_ports:
        - spatial_forces
        - release_time (with release_groups)

    The support is the force −m g at the body's centre of mass while
    t < ``config.release_time`` (the object floats until released); with
    ``config.hold_stiffness`` > 0 it also holds the body's start position with a
    critically damped spring (a stand the fingers can push against, for hands
    that close one finger at a time), which needs the ``object_state`` input
    (the body's free-body state [quaternion; p_WO; ω; v]); the stand also
    damps the body's rotation with the torque −I ω / τ (I its rotational
    inertia about the centre of mass, τ = ``config.rotation_time_constant``:
    scaled by the inertia, so it stays stable on a light object). Each of
    ``config.disturbances`` adds its force (N, world) at the centre of mass
    for start <= t < end. Connect ``spatial_forces`` to
    ``plant.get_applied_spatial_force_input_port()``.

    With ``release_groups`` (lists of motor indices, one per employed finger)
    the release comes earlier, once every group has a frozen motor (the
    ``frozen`` input, 0/1 per motor, sampled every
    ``config.release_period``), or at ``config.release_time`` if some group
    never freezes; the release's time is
    latched in the Context and reported on ``release_time`` (inf before).

    Args:
        config: The stand's parameters (ObjectSupportConfig), validated.
        plant: the finalized simulation plant.
        body_index: the object's body.
        p_WO: the position the stand holds (default: the body's default pose).
        release_groups: motor indices per employed finger (see above).
        num_motors: size of the ``frozen`` input.
    """

    def __init__(
        self,
        config: ObjectSupportConfig,
        *,
        plant,
        body_index,
        p_WO=None,
        release_groups=None,
        num_motors=9,
    ):
        super().__init__()
        self.config = config = validated_copy(config, ObjectSupportConfig)
        release_time, hold_stiffness = config.release_time, config.hold_stiffness
        rotation_time_constant = config.rotation_time_constant
        body = plant.get_body(body_index)
        mass = body.default_mass()
        inertia = body.default_spatial_inertia()
        self._I_B = (
            inertia.Shift(inertia.get_com()).CalcRotationalInertia().CopyToFullMatrix3()
        )
        self._no_torque = np.zeros(3)
        self._rotation_time_constant = rotation_time_constant
        self._hold_stiffness = hold_stiffness
        self._hold_damping = 2.0 * np.sqrt(hold_stiffness * mass)
        self._state = None
        if hold_stiffness > 0:
            if p_WO is None:
                p_WO = plant.GetDefaultFloatingBaseBodyPose(body).translation()
            self._p_hold = np.asarray(p_WO, dtype=float)
            self._state = self.DeclareVectorInputPort("object_state", 13)
        # Release once every group (the motors of one employed
        # finger) has a frozen motor, or at release_time if some never do.
        # The latched release time is discrete state, so it is reported.
        self._rule = None
        if release_groups is not None:
            self._rule = ReleaseRule(release_groups, num_motors, release_time)
            self._frozen = self.DeclareVectorInputPort("frozen", num_motors)
            self._released_at = self.DeclareDiscreteState(np.array([np.inf]))
            self.DeclarePeriodicDiscreteUpdateEvent(
                config.release_period, 0.0, self._latch_release
            )
            self.DeclareStateOutputPort("release_time", self._released_at)
        self._body_index = body_index
        self._p_BoBcm = body.default_spatial_inertia().get_com()
        self._support = -body.default_mass() * plant.gravity_field().gravity_vector()
        self._release_time = release_time
        self._disturbances = [
            (np.asarray(d.force, dtype=float), float(d.start), float(d.end))
            for d in config.disturbances
        ]
        # The one applied force, refilled at every evaluation.
        self._applied = ExternallyAppliedSpatialForce()
        self._applied.body_index = body_index
        self._applied.p_BoBq_B = self._p_BoBcm
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc,
            {self.all_sources_ticket()},
        )

    @classmethod
    def AddToBuilder(
        cls,
        config: ObjectSupportConfig,
        *,
        builder,
        plant,
        body_index,
        name: str = "object_support",
        **wiring,
    ):
        """Adds a stand of ``config`` for the body ``body_index`` of
        ``plant`` and wires it: spatial_forces -> the plant's applied
        spatial force input and, with a hold spring, the body's instance
        state -> object_state. A ``frozen`` input (with release_groups) is
        left for the caller. Other keywords (p_WO, release_groups,
        num_motors) go to the constructor."""
        support = builder.AddNamedSystem(
            name, cls(config, plant=plant, body_index=body_index, **wiring)
        )
        if support.HasInputPort("object_state"):
            instance = plant.get_body(body_index).model_instance()
            builder.Connect(
                plant.get_state_output_port(instance),
                support.GetInputPort("object_state"),
            )
        builder.Connect(
            support.GetOutputPort("spatial_forces"),
            plant.get_applied_spatial_force_input_port(),
        )
        return support

    def force_at(self, t: float) -> np.ndarray:
        """The total force (N, world) on the object's centre of mass at t."""
        force = self._support.copy() if t < self._release_time else np.zeros(3)
        for f, start, end in self._disturbances:
            if start <= t < end:
                force += f
        return force

    def _latch_release(self, context, discrete_state):
        # At every plant step: the cheapest test first (latched already;
        # discrete_state starts as a copy of the context's).
        if discrete_state.get_vector(self._released_at).GetAtIndex(0) != math.inf:
            return
        t = context.get_time()
        if self._rule.due(t, self._frozen.Eval(context)):
            discrete_state.set_value(self._released_at, [min(t, self._release_time)])

    def _calc(self, context, output):
        t = context.get_time()
        supported = t < self._release_time
        if self._rule is not None:
            supported = supported and not np.isfinite(
                context.get_discrete_state(self._released_at).get_value()[0]
            )
        if not supported and not self._disturbances:
            output.set_value([])  # released: nothing to apply (the common case)
            return
        force = self.force_at(t)
        torque = self._no_torque
        if self._state is not None and supported:
            x = self._state.Eval(context)
            force += self._hold_stiffness * (self._p_hold - x[4:7])
            force -= self._hold_damping * x[10:13]
            R_WB = _rotation_from_quaternion(x[:4])
            I_W = R_WB @ self._I_B @ R_WB.T
            torque = (I_W @ x[7:10]) * (-1.0 / self._rotation_time_constant)
        self._applied.F_Bq_W = SpatialForce(torque, force)
        output.set_value([self._applied])


def _rotation_from_quaternion(q):
    """R of the (not necessarily unit) quaternion [w, x, y, z], as
    RotationMatrix(Quaternion(q / |q|)) (Python floats: a 3 x 3 from four
    numbers costs less than the bindings' conversions)."""
    w, x, y, z = q.tolist()
    s = 2.0 / (w * w + x * x + y * y + z * z)
    return np.array(
        [
            [1.0 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
            [s * (x * y + w * z), 1.0 - s * (x * x + z * z), s * (y * z - w * x)],
            [s * (x * z - w * y), s * (y * z + w * x), 1.0 - s * (x * x + y * y)],
        ]
    )
