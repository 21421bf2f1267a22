"""The static Intrinsically Passive Controller (s-IPC) as a Drake system.

Implements the controller of Section III of G. Salvietti, T. Wimböck and D.
Prattichizzo, "A Static Intrinsically Passive Controller to Enhance Grasp
Stability of Object-based Mapping between Human and Robotic Hands", on a
fixed-base hand whose coupled joints are URDF ``<mimic>`` elements. The math
(virtual object frame, potential, gradient, damping design) lives in
`drake_synergy.object_mapping` (sipc_*, compiled kernels); this module only
evaluates the hand's kinematics and dynamics, reduces them to the
independent joints, calls the kernels and maps the result to the hand's
actuators.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem, ValueProducer

from drake_synergy.hands import models
from drake_synergy.linalg_kernels import all_finite
from drake_synergy.object_mapping.sipc_damping import (
    stiffness_block,
)
from drake_synergy.object_mapping.sipc_frame import (
    frame_pair_indices,
    object_frame,
)
from drake_synergy.object_mapping.sipc_params import SipcParams
from drake_synergy.object_mapping.sipc_potentials import (
    sipc_actuation_kernel,
    sipc_spring_kernel,
)
from drake_synergy.systems.finite_guard import check_finite
from drake_synergy.systems.hand_control_plant import (
    HandControlPlant,
    palm_pose_in_world,
)
from drake_synergy.systems.sipc_damping_updates import SipcDampingUpdates
from drake_synergy.systems.sipc_evaluation import Evaluation as _Evaluation
from drake_synergy.systems.sipc_evaluation import telemetry_layout


class SipcController(SipcDampingUpdates, LeafSystem):
    """The s-IPC of a fixed-base hand: eq. (8) on the hand's actuators.

    .. pydrake_system::

        name: SipcController
        input_ports:
        - hand_state
        - X_WO_desired
        - rest_lengths
        output_ports:
        - actuation
        - saturated
        - X_WO
        - object_wrench
        - connection_forces
        - potential_energy
        - singular
        - telemetry
        - actuation_and_telemetry

    The control law, eq. (8), acts on the independent joints theta = q_ind
    (the joints that are no ``<mimic>`` follower, q = C theta):

        tau = -D(theta) theta_dot - (dV_d/dtheta)^T + g(theta),

    with V_d = V_s + V_hc the spatial spring between the virtual object frame
    H_ho (eqs. (6)-(7)) and ``X_WO_desired`` plus the connecting springs of
    rest lengths ``rest_lengths``. Generalised forces are reduced through C:
    the fingertip Jacobians are J C, the gravity compensation is
    C^T (-tau_g) and the damping is designed on M_ind = C^T M C. Each entry
    of tau drives the actuator of its joint (the coupler constraints pass it
    on to the followers) and is clipped at that actuator's effort limit.

    Ports:
        hand_state: [q; v] of the hand's model instance, every joint
            including the followers, in the order of the simulation plant's
            ``get_state_output_port(instance)``.
        X_WO_desired: Desired object frame in world (abstract RigidTransform).
        rest_lengths: Rest lengths l_i,des of the connecting springs, one per
            finger in the hand's order, m.
        actuation: The actuators' efforts in the order of the simulation
            plant's ``get_actuation_input_port(instance)`` (the model order
            of the hand's actuators, see ``actuator_joint_names``).
        saturated: 1.0 for each actuator whose effort was clipped, else 0.0.
        X_WO: The virtual object frame H_ho (abstract RigidTransform).
        object_wrench: The spatial spring's wrench on the virtual object,
            [torque (N·m); force (N)] in world, about x_O (Drake's
            SpatialForce order).
        connection_forces: K_hc,i (||x_i - x_O|| - l_i,des), N; positive when
            stretched, i.e. pulling fingertip i towards x_O.
        potential_energy: V_d = V_s + V_hc, J.
        singular: 1.0 when the frame rule is singular at the current tips
            (the rotational spring then exerts no torque), else 0.0.
        telemetry: X_WO as [x, y, z, qw, qx, qy, qz], object_wrench,
            connection_forces and potential_energy stacked in one vector
            (``telemetry_layout``): one port for a diagram to hold and log
            at its control ticks instead of four, and no RigidTransform.
        actuation_and_telemetry: [actuation; telemetry]: what a sampled
            control loop holds at each tick, in one output evaluation (a
            Python call) instead of two.

    The damping matrix D (n_ind x n_ind, double diagonalisation on the task
    coordinates of eqs. (9)-(10)) is Context state: a discrete state set by an
    initialization event and refreshed every ``params.damping_period``
    seconds from the current configuration and ``X_WO_desired``; with
    ``damping_period = 0`` it is recomputed at every evaluation instead. A
    held D is still symmetric positive definite, so the dissipation
    -theta_dot^T D theta_dot <= 0 and hence passivity are unaffected; only
    the modal damping ratios drift from ``xi`` while the configuration moves
    within a period (for 5 ms at 1 rad/s the joints move by 5 mrad).
    Evaluate ``actuation`` only after the initialization events ran (a
    Simulator does this); before them D holds its value at the model's
    default configuration.

    A finger that loses its actuation (see ActuationCut) still moves x_O and
    R_O with its limp tip. Linearising the balance of the spatial spring
    against the connecting springs, the remaining fingers keep the object in
    place whatever the limp tip does when K_t ~ (1 + (n - 1)^2) / (n - 1)
    K_hc (3.3 K_hc for n = 4), and a soft K_r (~0.05 N·m/rad for the DLR
    Hand II) keeps the turn of the frame from wringing the object; with
    K_t = K_hc the object follows the limp tip by about 40 % of its motion.

    Internally the controller owns a MultibodyPlant with only this hand,
    welded at X_WP (like Drake's InverseDynamicsController), so it composes
    with any simulation plant that holds the hand. Everything that depends on
    the inputs is computed once per input change in one cache entry, which
    every output reads.

    Args:
        hand: The hand: a shipped name, a HandSpec or a hand description
            file (at least 3 fingers; every independent
            joint actuated, one actuator each).
        params: The gains; validated here (ValueError on bad values).
            Default SipcParams().
        X_WP: Pose of the hand's palm in world. Default identity.
        gravity_vector: World gravity (3,), m/s²; default Drake's
            (0, 0, -9.81). It must match the simulation plant's.
    """

    def __init__(self, hand, params=None, X_WP=None, *, gravity_vector=None):
        super().__init__()
        hand = models.resolve_hand(hand)
        hand.check_fully_actuated()
        params = SipcParams() if params is None else params
        params.validate(hand.num_fingers)
        X_WP = RigidTransform() if X_WP is None else X_WP
        self._hand = hand
        self._params = params
        self._n = hand.num_fingers
        self._K_t = params.K_t_matrix()
        self._K_r = params.K_r_matrix()
        self._K_hc = params.K_hc_vector(self._n)
        self._gains = (self._K_t, self._K_r, self._K_hc)
        # K_x = blkdiag(R_des K_t R_des^T, R_des K_r R_des^T, diag K_hc) does
        # not depend on R_des when K_t and K_r are isotropic: build it once.
        isotropic = len(set(params.K_t)) == 1 and len(set(params.K_r)) == 1
        self._fixed_K_x = (
            stiffness_block(self._K_t, self._K_r, self._K_hc) if isotropic else None
        )
        self._xi = np.ascontiguousarray(
            np.broadcast_to(np.asarray(params.xi, dtype=float), (6 + self._n,))
        )
        self._pairs = frame_pair_indices(self._n)

        # A private plant of the hand, used only as a calculator.
        control = HandControlPlant(hand, X_WP, gravity_vector)
        self._control = control
        self._plant, self._instance = control.plant, control.instance
        self._plant_context = control.context
        self._X_WP, self._tip_frames = control.X_WP, control.tip_frames
        self._C_v, self._independent_v = control.C_v, control.independent_v
        self._actuator_joint_names = control.actuator_joint_names
        self._independent_of_actuator = control.independent_of_actuator
        self._effort_limits = control.effort_limits
        self._n_q, self._n_v = control.n_q, control.n_v
        self._n_ind, self._n_u = control.n_ind, control.n_u
        self._declare_ports()
        self._declare_damping()

    # ------------------------------------------------------------------ setup

    def _declare_ports(self):
        n, n_u = self._n, self._n_u
        self._state_port = self.DeclareVectorInputPort(
            "hand_state", self._n_q + self._n_v
        )
        self._X_des_port = self.DeclareAbstractInputPort(
            "X_WO_desired", AbstractValue.Make(RigidTransform())
        )
        self._rest_lengths_port = self.DeclareVectorInputPort("rest_lengths", n)

        sizes = (n, self._n_q, self._n_v, self._n_ind)
        self._v_ind_of_state = self._n_q + self._independent_v
        # The references as arrays (R_des, p_des, rest lengths), converted
        # once per change of the references (a few times slower than the
        # control ticks), read in one evaluation.
        self._references = self.DeclareCacheEntry(
            "references as arrays",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    (np.eye(3), np.zeros(3), np.zeros(n))
                ),
                calc=self._calc_references,
            ),
            {
                self.input_port_ticket(self._X_des_port.get_index()),
                self.input_port_ticket(self._rest_lengths_port.get_index()),
            },
        )
        # Everything that depends on the inputs, once per input change, for
        # every output (the telemetry is sampled at every control tick too).
        self._evaluation = self.DeclareCacheEntry(
            "s-IPC kinematics, potential and gradient",
            ValueProducer(
                allocate=lambda: AbstractValue.Make(_Evaluation(*sizes)),
                calc=self._calc_evaluation,
            ),
            {self.all_input_ports_ticket()},
        )
        # The actuation is computed by its output ports (Drake caches them)
        # from the evaluation and the held D: a few µs of compiled work.
        from_actuation = {self._evaluation.ticket(), self.xd_ticket()}
        # Scratch buffers of that computation, outside the Context: every use
        # writes them whole before copying them into the output.
        self._u = np.zeros(n_u)
        self._saturated = np.zeros(n_u)
        from_evaluation = {self._evaluation.ticket()}
        self.DeclareVectorOutputPort(
            "actuation", n_u, self._output_actuation, from_actuation
        )
        self.DeclareVectorOutputPort(
            "saturated", n_u, self._output_saturated, from_actuation
        )
        self.DeclareAbstractOutputPort(
            "X_WO",
            lambda: AbstractValue.Make(RigidTransform()),
            self._output_X_WO,
            from_evaluation,
        )
        self.DeclareVectorOutputPort(
            "object_wrench", 6, self._output_object_wrench, from_evaluation
        )
        self.DeclareVectorOutputPort(
            "connection_forces", n, self._output_connection_forces, from_evaluation
        )
        self.DeclareVectorOutputPort(
            "potential_energy", 1, self._output_potential_energy, from_evaluation
        )
        self.DeclareVectorOutputPort(
            "singular", 1, self._output_singular, from_evaluation
        )
        self._telemetry_layout = telemetry_layout(n)
        self.DeclareVectorOutputPort(
            "telemetry", 14 + n, self._output_telemetry, from_evaluation
        )
        self.DeclareVectorOutputPort(
            "actuation_and_telemetry",
            n_u + 14 + n,
            self._output_actuation_and_telemetry,
            from_actuation,
        )

    # ------------------------------------------------------------ calculators

    def _calc_references(self, context, value):
        X_des = self._X_des_port.Eval(context)
        # New arrays (not written in place): an evaluation keeps R_des. C
        # order and writable, as the kernels' own arrays: one specialisation
        # of each kernel they reach (Drake's matrix() is F order, its
        # translation() read-only).
        value.set_value(
            (
                np.ascontiguousarray(X_des.rotation().matrix()),
                np.array(X_des.translation()),
                self._rest_lengths_port.Eval(context),
            )
        )

    def _calc_evaluation(self, context, value):
        ev = value.get_mutable_value()
        state = self._state_port.Eval(context)
        if not all_finite(state):
            check_finite(state, system=self, port="hand_state", context=context)
        references = self._references.Eval(context)  # (R_des, p_des, rest lengths)
        ev.q[:] = state[: self._n_q]
        ev.v_ind[:] = state[self._v_ind_of_state]
        # Fingertips, their Jacobians and gravity: compiled closed forms,
        # written into the evaluation.
        self._control.hand_terms(state, (ev.tips, ev.J_ind, ev.gravity_ind))

        singular, V_d = sipc_spring_kernel(
            ev.tips,
            *self._pairs,
            ev.J_ind,
            references,
            self._gains,
            ev.R,
            ev.x,
            ev.W_omega,
            ev.object_wrench,
            ev.connection_forces,
            ev.spring_ind,
        )
        ev.singular = singular
        ev.R_des = references[0]
        ev.potential_energy = V_d

    def _compute_actuation(self, context):
        """Eq. (8) saturated on the actuators, into the scratch buffers;
        returns the evaluation it used."""
        ev = self._evaluation.Eval(context)
        D = self._current_damping(context, ev)
        if not sipc_actuation_kernel(
            ev.spring_ind,
            ev.gravity_ind,
            D,
            ev.v_ind,
            self._independent_of_actuator,
            self._effort_limits,
            self._u,
            self._saturated,
        ):
            check_finite(self._u, system=self, port="actuation", context=context)
        return ev

    # ---------------------------------------------------------------- outputs

    def _output_actuation(self, context, output):
        self._compute_actuation(context)
        output.SetFromVector(self._u)

    def _output_saturated(self, context, output):
        self._compute_actuation(context)
        output.SetFromVector(self._saturated)

    def _output_X_WO(self, context, output):
        frame = self._evaluation.Eval(context).frame
        output.set_value(RigidTransform(RotationMatrix(frame.R), frame.x))

    def _output_object_wrench(self, context, output):
        output.SetFromVector(self._evaluation.Eval(context).object_wrench)

    def _output_connection_forces(self, context, output):
        output.SetFromVector(self._evaluation.Eval(context).connection_forces)

    def _output_potential_energy(self, context, output):
        output.SetAtIndex(0, self._evaluation.Eval(context).potential_energy)

    def _output_singular(self, context, output):
        frame = self._evaluation.Eval(context).frame
        output.SetAtIndex(0, 1.0 if frame.singular else 0.0)

    def _output_telemetry(self, context, output):
        self._evaluation.Eval(context).write_telemetry(output.get_mutable_value())

    def _output_actuation_and_telemetry(self, context, output):
        ev = self._compute_actuation(context)
        out = output.get_mutable_value()
        out[: self._n_u] = self._u
        ev.write_telemetry(out[self._n_u :])

    # ------------------------------------------------------------- public API

    @property
    def hand(self):
        """The HandSpec this controller was built for."""
        return self._hand

    @property
    def params(self):
        """The (validated) SipcParams."""
        return self._params

    @property
    def actuator_joint_names(self):
        """The joint of each entry of ``actuation``, in port order."""
        return self._actuator_joint_names

    def telemetry_layout(self):
        """((name, size), ...) of the ``telemetry`` port's entries in order:
        X_WO (7, [x, y, z, qw, qx, qy, qz]), object_wrench (6),
        connection_forces (n) and potential_energy (1), each as its own
        port gives it."""
        return self._telemetry_layout

    @property
    def effort_limits(self):
        """The actuators' effort limits in ``actuation`` order, N·m."""
        return self._effort_limits.copy()

    def CalcVirtualObject(self, hand_state):
        """The virtual object frame and tip-to-centroid distances of a state.

        Use it to set references equal to the current state (then the
        potential and its gradient are zero).

        Args:
            hand_state: [q; v] of the hand (as the ``hand_state`` port) or
                just q.

        Returns:
            (X_WO, distances): the frame H_ho of eqs. (6)-(7) as a
            RigidTransform in world and ||x_i - x_O|| per finger (n,), m.
        """
        hand_state = np.asarray(hand_state, dtype=float)
        if hand_state.shape not in ((self._n_q,), (self._n_q + self._n_v,)):
            raise ValueError(
                f"hand_state must have shape ({self._n_q + self._n_v},) or "
                f"({self._n_q},), got {hand_state.shape}"
            )
        tips = self._control.tip_positions(hand_state[: self._n_q])
        frame = object_frame(tips)
        distances = np.linalg.norm(tips - frame.x, axis=1)
        return RigidTransform(RotationMatrix(frame.R), frame.x), distances

    def CheckPlantCompatible(self, plant, hand_instance):
        """Raises ValueError unless ``plant``'s instance matches this hand.

        Checks that the instance's joints have the controller's relative
        position and velocity order (so ``hand_state`` can come from
        ``plant.get_state_output_port(hand_instance)``), that its actuators
        drive the same joints in the same order (so ``actuation`` can feed
        ``plant.get_actuation_input_port(hand_instance)``), that the palm is
        welded at X_WP and that gravity is the same.
        """
        self._control.check_compatible(plant, hand_instance, self._hand.joint_names)

    @staticmethod
    def AddToBuilder(
        *,
        builder,
        plant,
        hand_instance,
        hand,
        params=None,
        X_WP=None,
        name="sipc_controller",
    ):
        """Adds an SipcController for ``hand_instance`` of ``plant``.

        Connects ``plant.get_state_output_port(hand_instance)`` to
        ``hand_state`` and ``actuation`` to
        ``plant.get_actuation_input_port(hand_instance)``; the references
        ``X_WO_desired`` and ``rest_lengths`` are left to the caller.

        Args:
            builder: The DiagramBuilder holding ``plant``.
            plant: The finalized simulation MultibodyPlant.
            hand_instance: The hand's model instance in ``plant``.
            hand: The hand (a shipped name, a HandSpec or a hand description).
            params: SipcParams (default SipcParams()).
            X_WP: Pose of the palm in world; default: read from ``plant``
                (the palm must be welded to world), else checked against it.
            name: Name of the system in the diagram.

        Returns:
            The SipcController.
        """
        if not plant.is_finalized():
            raise ValueError("plant must be finalized before AddToBuilder")
        hand = models.resolve_hand(hand)
        if X_WP is None:
            X_WP = palm_pose_in_world(plant, hand_instance, hand.palm_frame)
        controller = SipcController(
            hand,
            params,
            X_WP,
            gravity_vector=plant.gravity_field().gravity_vector(),
        )
        controller.CheckPlantCompatible(plant, hand_instance)
        builder.AddNamedSystem(name, controller)
        builder.Connect(
            plant.get_state_output_port(hand_instance),
            controller.GetInputPort("hand_state"),
        )
        builder.Connect(
            controller.GetOutputPort("actuation"),
            plant.get_actuation_input_port(hand_instance),
        )
        return controller
