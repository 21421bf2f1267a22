"""The virtual sphere's motion as the s-IPC's references (Salvietti et al. §IV)."""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_synergy.hands import kinematics, models
from drake_synergy.linalg_kernels import cross
from drake_synergy.object_mapping import sipc_frame
from drake_synergy.object_mapping import virtual_sphere as mapping


def quaternion_step(wxyz: np.ndarray, omega_W: np.ndarray, dt: float) -> np.ndarray:
    """Integrates Ṙ = S(ω) R over dt with ω constant (world frame):
    q ← exp(ω dt / 2) ⊗ q, renormalised (unit quaternion [w, x, y, z])."""
    angle = float(np.linalg.norm(omega_W)) * dt
    if angle < 1e-12:
        return wxyz / np.linalg.norm(wxyz)
    axis = omega_W / np.linalg.norm(omega_W)
    dw, dv = np.cos(angle / 2), np.sin(angle / 2) * axis
    w, v = wxyz[0], wxyz[1:]
    out = np.empty(4)
    out[0] = dw * w - dv @ v
    # np.cross's formula, compiled; v copied: writable, as the kernels' own
    # arrays (wxyz is often a read-only view of a state), one specialisation.
    out[1:] = dw * v + w * dv + cross(dv, np.array(v, dtype=float))
    return out / np.linalg.norm(out)


class SphereToSipcReference(LeafSystem):
    """Integrates the (scaled) virtual-sphere twist into s-IPC references.

    .. pydrake_system::

        name: SphereToSipcReference
        input_ports:
        - sphere
        - sphere_twist
        - hand_state
        output_ports:
        - X_WO_desired
        - rest_lengths
        - sphere_integrals

    ``sphere`` ([o_h; r_h]) and ``sphere_twist`` ([ȯ_h; ω_h; ṙ_h/r_h], human
    palm frame) come from the VirtualSphereMapper; ``hand_state`` is the robot
    hand's [q; v]. At initialization (t0) the desired frame is the robot's own
    virtual object frame (eqs. (6)-(7)), the rest lengths are the current
    fingertip-to-centroid distances l_off minus ``preload`` (per finger; at
    most each tip's gap to the object, so the springs start at contact), and
    k = r_r / r_h (r_r: minimum enclosing sphere of the robot fingertips).
    Then, every ``period`` (eq. (4) scaling, palms aligned through
    ``R_robot_human``):

    * position:    ẋ_des = k R_WH ȯ_h
    * orientation: Ṙ_des = S(R_WH ω_h) R_des, integrated on the unit
      quaternion and renormalised
    * rest lengths, the rate form of eq. (11): l̇_i = α (ṙ_h / r_h) l_off,i,
      i.e. l_i(t) = l_i(t0) + α l_off,i ρ(t) with ρ(t) = ∫ ṙ_h / r_h dt

    The reading of eq. (11). It reads literally l_i,des = α ṙ l_off; with ṙ
    a rate that is 0 whenever the human hand is still, so the springs would
    collapse to zero length: it cannot be meant literally. Read as a rate law
    it keeps l = l_off while the paradigmatic hand does not move, and
    shortens every connection spring in proportion as the sphere shrinks
    (closing synergy), which is what raises the connection forces in the
    paper's Fig. 6-c. ρ is the radius strain of eq. (3)'s twist (the
    least-squares fit of all the reference points), the input eq. (12)
    names. The other candidate, the minimum enclosing sphere's radius
    l = l_off (1 + α (r_h / r_h0 − 1)), is not monotone along synergy 1 for
    the paradigmatic hand (its r_h / r_h0 − 1 is −0.050 at z1 = 0.5, −0.057
    at 0.7, −0.048 at 1; ρ is −0.079, −0.104, −0.131): half the synergy would
    grip harder than all of it. Likewise the centre follows ∫ ȯ_h (eq. (4)),
    which departs from the minimum enclosing sphere's centre by up to 4 mm.
    R_WH is the robot palm orientation in world times ``R_robot_human``.

    ``sphere_integrals`` = [∫ ȯ_h dt (3, human palm frame, m); ρ; k]: the
    human sphere's motion mapped so far (metrics and plots read it).

    Args:
        hand: the robot HandSpec (the s-IPC hand).
        X_WP: the robot palm pose in world (as welded in the plant).
        alpha: α of eq. (11) (0.2 in the paper), >= 0.
        preload: subtracted from the initial rest lengths (m), >= 0: one
            value for every finger or one per finger (e.g. each fingertip's
            gap to the object, physics.contact_gaps); with 0 the springs
            start relaxed.
        period: integration period (s), > 0.
        R_robot_human: human palm orientation in the robot palm frame.
    """

    def __init__(
        self,
        *,
        hand: models.HandSpec,
        X_WP: RigidTransform | None = None,
        alpha: float = 0.2,
        preload=0.0,
        period: float = 1e-3,
        R_robot_human: RotationMatrix | None = None,
    ):
        super().__init__()
        hand = models.resolve_hand(hand)
        preload = np.asarray(preload, dtype=float)
        if preload.shape not in ((), (hand.num_fingers,)):
            raise ValueError(
                f"preload must be a scalar or {hand.num_fingers} values (one per "
                f"finger), got shape {preload.shape}"
            )
        preload = np.broadcast_to(preload, (hand.num_fingers,)).copy()
        lowest = preload.min() if np.isfinite(preload).all() else np.nan
        for name, value, ok in (
            ("alpha", alpha, alpha >= 0),
            ("preload", lowest, lowest >= 0),
            ("period", period, period > 0),
        ):
            if not (np.isfinite(value) and ok):
                allowed = "> 0" if name == "period" else ">= 0"
                raise ValueError(f"{name} must be finite and {allowed}, got {value}")
        X_WP = X_WP if X_WP is not None else RigidTransform()
        self._alpha, self._preload, self._period = alpha, preload, period
        self._n = hand.num_fingers
        self._R_WH = (X_WP.rotation() @ (R_robot_human or RotationMatrix())).matrix()
        # Private calculator plant of the robot hand at X_WP (fingertips in
        # world at initialization only).
        self._plant = MultibodyPlant(0.0)
        instance = models.add_hand(self._plant, hand, X_WP)
        self._plant.Finalize()
        self._plant_context = self._plant.CreateDefaultContext()
        self._tips = kinematics.FingertipKinematics(self._plant, hand, instance)
        n_x = self._plant.num_multibody_states()

        self._sphere_port = self.DeclareVectorInputPort("sphere", 4)
        self._twist_port = self.DeclareVectorInputPort("sphere_twist", 7)
        self._state_port = self.DeclareVectorInputPort("hand_state", n_x)
        # [x_des (3); quaternion wxyz (4); l (n); l_off (n); k (1);
        #  ∫ ȯ_h dt (3, human palm frame); ρ = ∫ ṙ_h / r_h dt (1)]
        n = self._n
        self._x = slice(0, 3)
        self._quat = slice(3, 7)
        self._l = slice(7, 7 + n)
        self._l_off = slice(7 + n, 7 + 2 * n)
        self._k = 7 + 2 * n
        self._o_h = slice(8 + 2 * n, 11 + 2 * n)
        self._rho = 11 + 2 * n
        initial = np.zeros(12 + 2 * n)
        initial[3] = 1.0
        self._state_index = self.DeclareDiscreteState(initial)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialize)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._integrate)
        self.DeclareAbstractOutputPort(
            "X_WO_desired",
            lambda: AbstractValue.Make(RigidTransform()),
            self._calc_pose,
            {self.discrete_state_ticket(self._state_index)},
        )
        self.DeclareVectorOutputPort(
            "rest_lengths",
            BasicVector(n),
            self._calc_rest_lengths,
            {self.discrete_state_ticket(self._state_index)},
        )
        self.DeclareVectorOutputPort(
            "sphere_integrals",
            BasicVector(5),
            self._calc_integrals,
            {self.discrete_state_ticket(self._state_index)},
        )

    def initial_references(self, hand_state, r_h):
        """(X_WO, l_off, k) for a robot hand state and human sphere radius."""
        self._plant.SetPositionsAndVelocities(self._plant_context, hand_state)
        tips = self._tips.positions(self._plant_context)
        frame = sipc_frame.object_frame(tips)
        l_off = np.linalg.norm(tips - frame.x, axis=1)
        _, r_r = mapping.minimum_enclosing_sphere(tips)
        X_WO = RigidTransform(RotationMatrix(frame.R), frame.x)
        return X_WO, l_off, mapping.scale_factor(r_r, r_h)

    def _initialize(self, context, discrete_state):
        X_WO, l_off, k = self.initial_references(
            self._state_port.Eval(context), float(self._sphere_port.Eval(context)[3])
        )
        value = discrete_state.get_mutable_value(self._state_index)
        value[self._x] = X_WO.translation()
        value[self._quat] = X_WO.rotation().ToQuaternion().wxyz()
        value[self._l] = np.maximum(l_off - self._preload, 0.0)
        value[self._l_off] = l_off
        value[self._k] = k

    def _integrate(self, context, discrete_state):
        twist = self._twist_port.Eval(context)
        old = context.get_discrete_state(self._state_index).get_value()
        value = discrete_state.get_mutable_value(self._state_index)
        dt = self._period
        value[self._x] = old[self._x] + dt * old[self._k] * (self._R_WH @ twist[:3])
        value[self._quat] = quaternion_step(
            old[self._quat], self._R_WH @ twist[3:6], dt
        )
        value[self._l] = np.maximum(
            old[self._l] + dt * self._alpha * twist[6] * old[self._l_off], 0.0
        )
        value[self._o_h] = old[self._o_h] + dt * twist[:3]
        value[self._rho] = old[self._rho] + dt * twist[6]

    def _calc_pose(self, context, output):
        value = context.get_discrete_state(self._state_index).get_value()
        R = RotationMatrix(Quaternion(value[self._quat]))
        output.set_value(RigidTransform(R, value[self._x]))

    def _calc_rest_lengths(self, context, output):
        value = context.get_discrete_state(self._state_index).get_value()
        output.SetFromVector(value[self._l])

    def _calc_integrals(self, context, output):
        value = context.get_discrete_state(self._state_index).get_value()
        out = output.get_mutable_value()
        out[:3] = value[self._o_h]
        out[3] = value[self._rho]
        out[4] = value[self._k]

    def scale(self, context) -> float:
        """k = r_r / r_h of this context (after initialization)."""
        return float(context.get_discrete_state(self._state_index).get_value()[self._k])
