"""Object-based mapping: the paradigmatic hand's synergy motion as the motion
of a virtual sphere through its fingertips (Salvietti et al. §II, eqs. (1)-(5))."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_synergy.hands import kinematics, models
from drake_synergy.hands.fingertip_chains import ClosedFormFingertips
from drake_synergy.object_mapping import virtual_sphere as mapping
from drake_synergy.object_mapping.minimum_sphere import minimum_sphere_kernel
from drake_synergy.synergies.basis import SynergyBasis


@dataclasses.dataclass
class _MappedSphere:
    """One evaluation of the mapping, shared by every output port."""

    q_h: np.ndarray
    center: np.ndarray
    radius: float
    twist: np.ndarray
    robot_qdot: np.ndarray | None = None


def _allocate_mapped_sphere():
    empty = _MappedSphere(np.zeros(0), np.zeros(3), 0.0, np.zeros(7))
    return AbstractValue.Make(empty)


class _HandCalculator:
    """A private plant of one hand, palm at the origin, used only as a
    kinematics calculator (fingertips and Jacobians in the palm frame); a
    shipped hand's fingertips come from the compiled closed form instead."""

    def __init__(self, spec: models.HandSpec):
        self.spec = spec
        self.plant = MultibodyPlant(time_step=0.0)
        self.instance = models.add_hand(self.plant, spec)
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.C = kinematics.coupling_matrix(spec)
        self._tips = kinematics.FingertipKinematics(self.plant, spec, self.instance)
        self._closed_form = None
        if spec.shipped:
            self._closed_form = ClosedFormFingertips(spec, C=self.C)
            # The instance's positions (the plant's, from 0) in spec order.
            self._q_of_joint = np.array(
                [
                    self.plant.GetJointByName(name, self.instance).position_start()
                    for name in spec.joint_names
                ]
            )
            self._in_order = np.array_equal(
                self._q_of_joint, np.arange(len(spec.joint_names))
            )

    def set_positions(self, q: np.ndarray) -> None:
        if self._closed_form is None:
            self.plant.SetPositions(self.context, self.instance, q)
        else:
            self._closed_form.update(q if self._in_order else q[self._q_of_joint])

    def tips(self) -> np.ndarray:
        if self._closed_form is None:
            return self._tips.positions(self.context)
        return self._closed_form.tips.copy()

    def jacobian(self) -> np.ndarray:
        if self._closed_form is None:
            return self._tips.jacobian(self.context)
        return self._closed_form.J_q.copy()


class VirtualSphereMapper(LeafSystem):
    """Maps synergy activations of the paradigmatic hand to a virtual sphere.

    .. pydrake_system::

        name: VirtualSphereMapper
        input_ports:
        - z
        - zdot
        - robot_state (only with a robot)
        output_ports:
        - human_positions
        - sphere
        - sphere_twist
        - robot_joint_velocities (only with a robot)

    ``human_positions`` = q̄_h + S_h z (eq. (1) with the basis mean).
    ``sphere`` = [o_h; r_h], the minimum enclosing sphere of the reference
    points (the fingertip frames), in the paradigmatic hand's palm frame.
    ``sphere_twist`` = [ȯ_h; ω_h; ṙ_h/r_h] = A_h^# J_h S_h ż (eq. (3)); the
    7th entry is the relative radius rate (SynGrasp convention), so
    ṙ_h = r_h · sphere_twist[6].

    With a robot hand, ``robot_state`` is that hand's [q; v] (all joints, model
    order) and ``robot_joint_velocities`` are its independent joint velocities
    by eq. (5): q̇_r = J_r^# A_r K_c A_h^# J_h S_h ż, with A_r about the robot
    fingertips' own minimum enclosing sphere, K_c = blkdiag(k I3, I3, 1) and
    k = r_r / r_h frozen at the first evaluation of the context (the start of
    the motion, stored in the Context). Twists are expressed in each hand's
    palm frame; ``R_robot_human`` rotates the human palm frame into the
    robot's (identity: palms aligned).

    Pseudo-inverses are ``mapping.damped_pinv`` with relative damping
    ``damping``: exact Moore-Penrose away from singularities, damped least
    squares for singular values below ``damping`` times the largest.

    Args:
        synergies: The paradigmatic hand's synergy basis (20 joints).
        robot: Optional robot hand (a shipped name, a HandSpec or a hand
            description file) for the eq. (5) joint-space mapping.
        R_robot_human: Rotation of the human palm frame in the robot palm frame.
        damping: Relative damping of the pseudo-inverses (>= 0).
    """

    def __init__(
        self,
        *,
        synergies: SynergyBasis,
        robot: models.HandSpec | None = None,
        R_robot_human: RotationMatrix | None = None,
        damping: float = 1e-6,
    ):
        super().__init__()
        human = models.hand_spec("paradigmatic_hand")
        if tuple(synergies.joint_names) != human.joint_names:
            raise ValueError(
                "synergies.joint_names must be the paradigmatic hand's joints "
                f"{list(human.joint_names)}, got {list(synergies.joint_names)}"
            )
        if not damping >= 0:
            raise ValueError(f"damping must be >= 0, got {damping}")
        self._synergies = synergies
        # A writable copy: sphere_twist_kernel's matvec then has one
        # specialisation (its other operands are writable).
        self._S_h = np.array(synergies.S, dtype=float, order="C")
        self._damping = float(damping)
        self._human = _HandCalculator(human)
        # A_h's buffer: the mapping reads it only while computing its twist.
        self._A_h = np.empty((3 * human.num_fingers, 7))
        # The last sphere's support as a hint (see _human_sphere) and the
        # kernel's buffer for the next one.
        self._support_hint = np.zeros(0, dtype=np.int64)
        self._on_sphere = np.empty(human.num_fingers, dtype=np.int64)
        self._no_hint = self._support_hint
        self._robot = (
            _HandCalculator(models.resolve_hand(robot)) if robot is not None else None
        )
        R = (R_robot_human or RotationMatrix()).matrix()
        # Rotates [o_dot; omega; rdot_rel] from the human to the robot palm.
        self._R_twist = np.eye(7)
        self._R_twist[:3, :3] = R
        self._R_twist[3:6, 3:6] = R

        n_z = synergies.n_z
        self._z_port = self.DeclareVectorInputPort("z", n_z)
        self._zdot_port = self.DeclareVectorInputPort("zdot", n_z)
        prerequisites = {
            self._z_port.ticket(),
            self._zdot_port.ticket(),
        }
        if self._robot is not None:
            n_x = self._robot.plant.num_multibody_states()
            self._robot_state_port = self.DeclareVectorInputPort("robot_state", n_x)
            prerequisites.add(self._robot_state_port.ticket())
            # k = r_r / r_h at the start of the motion (NaN until then).
            self._k_index = self.DeclareDiscreteState(np.array([np.nan]))
            self.DeclareInitializationDiscreteUpdateEvent(self._initialize_scale)
            prerequisites.add(self.discrete_state_ticket(self._k_index))
        self._cache = self.DeclareCacheEntry(
            "mapped_sphere",
            ValueProducer(allocate=_allocate_mapped_sphere, calc=self._calc_mapping),
            prerequisites,
        )
        # The joint positions alone (cheap; SceneGraph reads them every step
        # to pose the drawn hand) do not pull the sphere computation.
        self.DeclareVectorOutputPort(
            "human_positions",
            synergies.n_q,
            self._calc_human_positions,
            {self._z_port.ticket()},
        )
        self.DeclareVectorOutputPort(
            "sphere", 4, self._calc_sphere_output, {self._cache.ticket()}
        )
        self.DeclareVectorOutputPort(
            "sphere_twist", 7, self._output("twist"), {self._cache.ticket()}
        )
        if self._robot is not None:
            self.DeclareVectorOutputPort(
                "robot_joint_velocities",
                self._robot.C.shape[1],
                self._output("robot_qdot"),
                {self._cache.ticket()},
            )

    # --- mapping math (eqs. (1)-(5)) ---------------------------------------

    def _human_sphere(self, z):
        q_h = self._synergies.positions(z)
        self._human.set_positions(q_h)
        tips = self._human.tips()
        # The last sphere's support as a hint: a pure speed-up (the result
        # is the minimum enclosing sphere whatever the hint), so it may live
        # outside the Context.
        center = np.empty(3)
        radius, count = minimum_sphere_kernel(
            tips, self._support_hint, center, self._on_sphere
        )
        self._support_hint = (
            self._on_sphere[:count].copy() if 2 <= count <= 4 else self._no_hint
        )
        return q_h, tips, center, radius

    def _robot_sphere(self, robot_state):
        robot = self._robot
        robot.set_positions(robot_state[: robot.plant.num_positions()])
        tips = robot.tips()
        center, radius = mapping.minimum_enclosing_sphere(tips)
        return tips, center, radius

    def _initialize_scale(self, context, discrete_state):
        z = self._z_port.Eval(context)
        _, _, _, r_h = self._human_sphere(z)
        _, _, r_r = self._robot_sphere(self._robot_state_port.Eval(context))
        discrete_state.set_value(self._k_index, [mapping.scale_factor(r_r, r_h)])

    def _calc_mapping(self, context, value):
        z = self._z_port.Eval(context)
        zdot = self._zdot_port.Eval(context)
        q_h, tips, center, radius = self._human_sphere(z)
        # The unchecked forms: the shapes are fixed by construction and the
        # inputs' are checked by their ports.
        # Eq. (3) in one compiled call (A_h into its buffer).
        twist = mapping.sphere_twist_kernel(
            tips,
            center,
            self._human.jacobian(),
            self._S_h,
            zdot,
            self._damping,
            self._A_h,
        )
        result = _MappedSphere(q_h=q_h, center=center, radius=radius, twist=twist)
        if self._robot is not None:
            k = context.get_discrete_state(self._k_index).get_value()[0]
            if not np.isfinite(k):
                raise RuntimeError(
                    "VirtualSphereMapper: the scale k = r_r / r_h is set by the "
                    "context's initialization event; call "
                    "Simulator.Initialize() (or the system's "
                    "ExecuteInitializationEvents) before evaluating outputs"
                )
            tips_r, center_r, _ = self._robot_sphere(
                self._robot_state_port.Eval(context)
            )
            A_r = mapping.sphere_motion_matrix(tips_r, center_r)
            J_r = self._robot.jacobian() @ self._robot.C
            result.robot_qdot = mapping.robot_joint_velocities(
                J_r,
                A_r,
                mapping.scaling_matrix(k),
                self._R_twist @ twist,
                self._damping,
            )
        value.set_value(result)

    # --- outputs -------------------------------------------------------------

    def _output(self, field):
        def calc(context, output):
            output.SetFromVector(getattr(self._cache.Eval(context), field))

        return calc

    def _calc_human_positions(self, context, output):
        output.SetFromVector(self._synergies.positions(self._z_port.Eval(context)))

    def _calc_sphere_output(self, context, output):
        result = self._cache.Eval(context)
        sphere = output.get_mutable_value()
        sphere[:3] = result.center
        sphere[3] = result.radius

    def scale(self, context) -> float:
        """k = r_r / r_h of this context (after initialization)."""
        return float(context.get_discrete_state(self._k_index).get_value()[0])

    @staticmethod
    def AddToBuilder(*, builder, synergies, robot=None, name="virtual_sphere_mapper"):
        """Adds a VirtualSphereMapper named ``name`` to ``builder``."""
        return builder.AddNamedSystem(
            name, VirtualSphereMapper(synergies=synergies, robot=robot)
        )


def sphere_pose(sphere: np.ndarray, X_WP: RigidTransform) -> RigidTransform:
    """World pose of the sphere centre for a palm at X_WP (for drawing)."""
    return X_WP @ RigidTransform(np.asarray(sphere[:3]))
