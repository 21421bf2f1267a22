"""The joint-space baseline of Salvietti et al.: eq. (5) joint velocities integrated
into joint references, tracked by a joint impedance controller."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_synergy.hands import kinematics, models
from drake_synergy.systems.finite_guard import check_finite


def actuator_order(plant, instance, spec: models.HandSpec) -> np.ndarray:
    """For each actuator of ``instance`` (in the plant's actuation-port order),
    the index of its joint among ``spec.independent_joint_names``."""
    independent = spec.independent_joint_names
    order = []
    for index in plant.GetJointActuatorIndices(instance):
        joint = plant.get_joint_actuator(index).joint()
        if joint.name() not in independent:
            raise ValueError(f"actuator on {joint.name()} is not an independent joint")
        order.append(independent.index(joint.name()))
    return np.array(order)


class _ControlPlant:
    """A private plant of the hand at X_WP: gravity and joint maps only."""

    def __init__(self, spec: models.HandSpec, X_WP: RigidTransform):
        self.plant = MultibodyPlant(0.0)
        self.instance = models.add_hand(self.plant, spec, X_WP)
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.C = kinematics.coupling_matrix(spec)
        self.order = actuator_order(self.plant, self.instance, spec)
        self.effort = np.array(
            [
                self.plant.get_joint_actuator(i).effort_limit()
                for i in self.plant.GetJointActuatorIndices(self.instance)
            ]
        )
        n_q = self.plant.num_positions()
        # Independent coordinates from all joints: q_ind = P q (P picks).
        self.pick = np.array(
            [spec.joint_names.index(name) for name in spec.independent_joint_names]
        )
        self.n_q = n_q

    def gravity_compensation(self, q) -> np.ndarray:
        """Cᵀ(−τ_g): independent generalized forces that hold the hand."""
        self.plant.SetPositions(self.context, q)
        return -self.C.T @ self.plant.CalcGravityGeneralizedForces(self.context)


class JointReferenceIntegrator(LeafSystem):
    """Integrates mapped joint velocities into joint references.

    .. pydrake_system::

        name: JointReferenceIntegrator
        input_ports:
        - joint_velocities
        - hand_state
        output_ports:
        - joint_references

    q_ref(t0) = the hand's independent joints at initialization plus
    ``offset`` (e.g. a closing preload); then q_ref ← q_ref + T q̇_r every
    ``period``, clipped to the joint limits.
    """

    def __init__(self, *, hand: models.HandSpec, offset, period: float = 1e-3):
        super().__init__()
        hand = models.resolve_hand(hand)
        if not period > 0:
            raise ValueError(f"period must be > 0, got {period}")
        plant = MultibodyPlant(0.0)
        instance = models.add_hand(plant, hand)
        plant.Finalize()
        independent = hand.independent_joint_names
        self._pick = np.array([hand.joint_names.index(n) for n in independent])
        joints = [plant.GetJointByName(n, instance) for n in independent]
        self._lower = np.array([j.position_lower_limits()[0] for j in joints])
        self._upper = np.array([j.position_upper_limits()[0] for j in joints])
        self._offset = np.asarray(offset, dtype=float)
        n = len(independent)
        if self._offset.shape != (n,):
            raise ValueError(f"offset must have shape ({n},), got {self._offset.shape}")
        self._n_q = len(hand.joint_names)
        self._period = period
        self._qdot_port = self.DeclareVectorInputPort("joint_velocities", n)
        self._state_port = self.DeclareVectorInputPort("hand_state", 2 * self._n_q)
        self._index = self.DeclareDiscreteState(n)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._integrate)
        self.DeclareStateOutputPort("joint_references", self._index)

    def _initialize(self, context, state):
        q = self._state_port.Eval(context)[: self._n_q]
        value = np.clip(q[self._pick] + self._offset, self._lower, self._upper)
        state.set_value(self._index, value)

    def _integrate(self, context, state):
        old = context.get_discrete_state(self._index).get_value()
        qdot = self._qdot_port.Eval(context)
        value = np.clip(old + self._period * qdot, self._lower, self._upper)
        state.set_value(self._index, value)


class JointImpedanceController(LeafSystem):
    """u = Kp (q_ref − q) − Kd q̇ + g(q) on the independent joints.

    .. pydrake_system::

        name: JointImpedanceController
        input_ports:
        - hand_state
        - joint_references
        output_ports:
        - actuation

    Gravity compensation from a private control plant of the hand at X_WP;
    the actuation is in the plant's actuation order for the hand and
    saturated at the effort limits.
    """

    def __init__(
        self,
        *,
        hand: models.HandSpec,
        kp: float,
        kd: float,
        X_WP: RigidTransform | None = None,
    ):
        super().__init__()
        hand = models.resolve_hand(hand)
        hand.check_fully_actuated()
        for name, value in (("kp", kp), ("kd", kd)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value}")
        self._control = _ControlPlant(hand, X_WP or RigidTransform())
        self._kp, self._kd = kp, kd
        n = len(hand.independent_joint_names)
        n_q = len(hand.joint_names)
        self._state_port = self.DeclareVectorInputPort("hand_state", 2 * n_q)
        self._ref_port = self.DeclareVectorInputPort("joint_references", n)
        self.DeclareVectorOutputPort("actuation", BasicVector(n), self._calc)

    def _calc(self, context, output):
        control = self._control
        x = self._state_port.Eval(context)
        check_finite(x, system=self, port="hand_state", context=context)
        q, v = x[: control.n_q], x[control.n_q :]
        q_ref = self._ref_port.Eval(context)
        tau = (
            self._kp * (q_ref - q[control.pick])
            - self._kd * v[control.pick]
            + control.gravity_compensation(q)
        )
        u = tau[control.order]
        check_finite(u, system=self, port="actuation", context=context)
        output.SetFromVector(np.clip(u, -control.effort, control.effort))
