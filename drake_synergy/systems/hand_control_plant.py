"""A private plant of a hand, used by controllers as a calculator.

Kinematics (fingertip positions and Jacobians), mass matrix and gravity of
the hand welded at X_WP, and the maps between its joints, its independent
(actuated) joints and its actuators. Its context carries no state of any
system: every use first writes the positions it needs into it.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import (
    ApplyMultibodyPlantConfig,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import JacobianWrtVariable

from drake_synergy.hands import models
from drake_synergy.hands.fingertip_chains import (
    ClosedFormFingertips,
    chain_prefixes,
    gravity_kernel,
    hand_terms_kernel,
    hand_terms_shared_kernel,
    link_chains,
)
from drake_synergy.hands.kinematics import coupling_matrix

# Tolerance of the palm pose check (m and rotation-matrix entries): the weld
# is the same transform, up to rounding.
_X_WP_TOLERANCE = 1e-9


class HandControlPlant:
    """The hand alone at X_WP (see the module docstring).

    Attributes:
        plant, instance, context: the calculator plant, its hand and its
            scratch context.
        tip_frames: the fingertip frames, in finger order.
        C_v: (n_v, n_ind) map from independent joint velocities to all.
        independent_v: velocity indices of the independent joints.
        actuator_joint_names: the actuated joints in model order (the order
            of the simulation plant's actuation input for this hand).
        independent_of_actuator: the independent joint each actuator drives.
        effort_limits: the actuators' effort limits.
    """

    def __init__(self, hand, X_WP, gravity_vector=None):
        # A plant of the hand alone, used only as a calculator of kinematics,
        # mass matrix and gravity. Discrete with SAP because the parser turns
        # <mimic> into coupler constraints, which need it; it is never
        # stepped.
        plant = MultibodyPlant(time_step=1e-3)
        ApplyMultibodyPlantConfig(
            MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap"),
            plant,
        )
        hand = models.resolve_hand(hand)
        instance = models.add_hand(plant, hand, X_WP)
        if gravity_vector is not None:
            gravity_vector = np.asarray(gravity_vector, dtype=float)
            if gravity_vector.shape != (3,) or not np.all(np.isfinite(gravity_vector)):
                raise ValueError(
                    "gravity_vector must be a finite (3,) vector, got "
                    f"{gravity_vector!r}"
                )
            plant.mutable_gravity_field().set_gravity_vector(gravity_vector)
        plant.Finalize()
        self.plant = plant
        self.instance = instance
        self.X_WP = X_WP
        self.palm_frame = hand.palm_frame
        # Scratch context of the calculator plant. It carries no state of this
        # system: every use first writes the positions it needs into it.
        self.context = plant.CreateDefaultContext()
        self.tip_frames = [plant.GetFrameByName(f, instance) for f in hand.tip_frames]
        self._world = plant.world_frame()
        self._origin = np.zeros(3)
        self._index_maps(hand)
        self._closed_form = self._closed_form_kinematics(hand)
        self._closed_form_gravity = self._closed_form_gravity_terms(hand)
        # The links' centres of mass ride on the fingertip chains (their
        # chains are prefixes of those): hand_terms then computes each
        # joint's frame once (hand_terms_shared_kernel, the same numbers).
        self._prefixes = None
        if self._closed_form_gravity is not None:
            self._prefixes = chain_prefixes(
                self._closed_form.chains, self._closed_form_gravity[0]
            )
            self._poses = np.tile(
                np.eye(4), (len(self._closed_form.chains.joints), 1, 1)
            )
        self._gravity_ind = np.zeros(self.n_ind)
        self._q_joint_order = np.zeros(self.n_q)

    def _closed_form_kinematics(self, hand):
        """The compiled closed-form fingertip kinematics of a shipped hand,
        if they agree with this plant's (else None: the plant computes)."""
        if not hand.shipped:
            return None
        try:
            closed_form = ClosedFormFingertips(hand, self.X_WP, coupling_matrix(hand))
        except ValueError:
            return None
        # q in hand.joint_names order, from the plant's positions.
        self._q_of_joint = np.array(
            [
                self.plant.GetJointByName(name, self.instance).position_start()
                for name in hand.joint_names
            ]
        )
        q = np.random.default_rng(0).uniform(-0.5, 0.5, self.n_q)
        tips, _, J_ind = closed_form.update(q[self._q_of_joint])
        if not (
            np.allclose(tips, self.tip_positions(q), rtol=0.0, atol=1e-9)
            and np.allclose(J_ind, self.fingertip_jacobian() @ self.C_v, atol=1e-9)
        ):
            return None
        return closed_form

    def _closed_form_gravity_terms(self, hand):
        """The links' centres of mass as closed-form chains (link_chains),
        their masses and -g, if their gravity agrees with this plant's to
        1e-12 (else None: the plant computes)."""
        if self._closed_form is None:
            return None
        plant, points, masses = self.plant, [], []
        for index in plant.GetBodyIndices(self.instance):
            body = plant.get_body(index)
            if body.default_mass() > 0.0:
                X_LC = np.eye(4)
                X_LC[:3, 3] = body.default_com()
                points.append((body.name(), X_LC))
                masses.append(body.default_mass())
        try:
            chains = link_chains(hand, points)
        except (ValueError, KeyError):
            return None
        terms = (
            chains,
            np.ascontiguousarray(self.X_WP.GetAsMatrix4()),
            np.asarray(masses, dtype=float),
            -np.asarray(plant.gravity_field().gravity_vector(), dtype=float),
            np.ascontiguousarray(coupling_matrix(hand)),
        )
        for seed in range(3):
            q = np.random.default_rng(seed).uniform(-0.7, 0.7, self.n_q)
            self.set_positions(q)
            reference = (
                -self.plant.CalcGravityGeneralizedForces(self.context) @ self.C_v
            )
            ours = self._gravity_from(terms, q)
            scale = max(1.0, np.abs(reference).max())
            if not np.allclose(ours, reference, rtol=0.0, atol=1e-12 * scale):
                return None
        return terms

    def _gravity_from(self, terms, q):
        chains, X_WP, masses, minus_g, C = terms
        out = np.empty(self.n_ind)
        gravity_kernel(
            np.ascontiguousarray(q[self._q_of_joint]), X_WP, chains.X_PJ,
            chains.axes, chains.joints, chains.finger_start, chains.X_LT,
            masses, minus_g, C, out,
        )  # fmt: skip
        return out

    @property
    def closed_form_gravity(self) -> bool:
        """True when gravity_compensation uses the closed form."""
        return self._closed_form_gravity is not None

    def gravity_compensation(self, q):
        """-C^T tau_g(q) (n_ind,): the independent joints' gravity
        compensation, sum over the links of -m_l J_l^T g (J_l the Jacobian
        of link l's centre of mass through C) by the compiled closed form
        for a shipped hand, else the plant's (buffer overwritten by the next
        call)."""
        if self._closed_form_gravity is None:
            self.set_positions(q)
            tau_g = self.plant.CalcGravityGeneralizedForces(self.context)
            np.matmul(tau_g, self.C_v, out=self._gravity_ind)
            self._gravity_ind *= -1.0
            return self._gravity_ind
        chains, X_WP, masses, minus_g, C = self._closed_form_gravity
        gravity_kernel(
            np.ascontiguousarray(q[self._q_of_joint]), X_WP, chains.X_PJ,
            chains.axes, chains.joints, chains.finger_start, chains.X_LT,
            masses, minus_g, C, self._gravity_ind,
        )  # fmt: skip
        return self._gravity_ind

    def hand_terms(self, q, out=None):
        """(tips (n, 3), J_ind (3n, n_ind), gravity_compensation (n_ind,)) at
        plant positions q: one compiled call for a shipped hand whose
        closed forms hold.

        ``q`` may be longer than n_q (e.g. the hand's [q; v]): only its
        first n_q entries are read. Written into ``out`` = (tips, J_ind,
        gravity) (contiguous float arrays of those shapes) when given, else
        into buffers the next call overwrites.
        """
        if self._closed_form is None or self._closed_form_gravity is None:
            q = q[: self.n_q]
            tips, J_ind = self.tips_and_independent_jacobian(q)
            terms = tips.copy(), J_ind.copy(), self.gravity_compensation(q)
            if out is None:
                return terms
            for buffer, value in zip(out, terms, strict=True):
                buffer[...] = value
            return out
        f = self._closed_form
        if out is None:
            out = (f.tips, f.J_theta, self._gravity_ind)
        tips, J_ind, gravity = out
        c = f.chains
        chains, X_WP, masses, minus_g, C = self._closed_form_gravity
        # The kernels read q through q_of_joint (indices < n_q) only.
        if self._prefixes is not None:
            link_joint, link_end = self._prefixes
            hand_terms_shared_kernel(
                q, self._q_of_joint, X_WP, c.X_PJ, c.axes, c.joints,
                c.finger_start, c.X_LT, C, chains.finger_start, link_joint,
                link_end, chains.X_LT, masses, minus_g, self._q_joint_order,
                tips, f.J_q, J_ind, gravity, self._poses,
            )  # fmt: skip
            return tips, J_ind, gravity
        hand_terms_kernel(
            q, self._q_of_joint, X_WP, c.X_PJ, c.axes, c.joints, c.finger_start,
            c.X_LT, C, chains.X_PJ, chains.axes, chains.joints,
            chains.finger_start, chains.X_LT, masses, minus_g,
            self._q_joint_order, tips, f.J_q, J_ind, gravity,
        )  # fmt: skip
        return tips, J_ind, gravity

    def tips_and_independent_jacobian(self, q):
        """Fingertip positions (n, 3) and J_ind = J C_v (3n, n_ind) at q, by
        the compiled closed form for a shipped hand (buffers overwritten by
        the next call)."""
        if self._closed_form is None:
            tips = self.tip_positions(q)
            return tips, self.fingertip_jacobian() @ self.C_v
        tips, _, J_ind = self._closed_form.update(q[self._q_of_joint])
        return tips, J_ind

    def _index_maps(self, hand):
        plant = self.plant
        n_q, n_v = plant.num_positions(), plant.num_velocities()
        if n_q != n_v or n_q != len(hand.joint_names):
            raise ValueError(
                f"hand {hand.name} must have one-DoF joints only: {n_q} positions, "
                f"{n_v} velocities, {len(hand.joint_names)} joints"
            )
        independent = hand.independent_joint_names
        C_joints = coupling_matrix(hand)  # rows in hand.joint_names order
        # C_v: the same map with rows in the plant's velocity order.
        self.C_v = np.zeros((n_v, len(independent)))
        for j, name in enumerate(hand.joint_names):
            joint = plant.GetJointByName(name, self.instance)
            self.C_v[joint.velocity_start()] = C_joints[j]
        self.independent_v = np.array(
            [
                plant.GetJointByName(name, self.instance).velocity_start()
                for name in independent
            ]
        )
        # Actuators in the instance's model order (the order of the
        # simulation plant's actuation input port for this hand), each
        # mapped to the independent joint it drives.
        actuators = [
            plant.get_joint_actuator(index)
            for index in plant.GetJointActuatorIndices(self.instance)
        ]
        actuated = [actuator.joint().name() for actuator in actuators]
        if sorted(actuated) != sorted(independent):
            raise ValueError(
                f"hand {hand.name} must have exactly one actuator per independent "
                f"joint {list(independent)}, its actuators drive {actuated}"
            )
        self.actuator_joint_names = tuple(actuated)
        self.independent_of_actuator = np.array(
            [independent.index(name) for name in actuated]
        )
        self.effort_limits = np.array([a.effort_limit() for a in actuators])
        self.n_q, self.n_v, self.n_ind = n_q, n_v, len(independent)
        self.n_u = len(actuators)

    def set_positions(self, q):
        self.plant.SetPositions(self.context, q)

    def tip_positions(self, q):
        """World positions (n, 3) of the fingertips at positions q."""
        self.set_positions(q)
        return np.array(
            [
                frame.CalcPoseInWorld(self.context).translation()
                for frame in self.tip_frames
            ]
        )

    def fingertip_jacobian(self, out=None):
        """Stacked translational Jacobians (3n, n_v) of the fingertips at the
        last positions set."""
        if out is None:
            out = np.empty((3 * len(self.tip_frames), self.n_v))
        for i, frame in enumerate(self.tip_frames):
            out[3 * i : 3 * i + 3] = self.plant.CalcJacobianTranslationalVelocity(
                self.context,
                JacobianWrtVariable.kV,
                frame,
                self._origin,
                self._world,
                self._world,
            )
        return out

    def check_compatible(self, plant, hand_instance, joint_names):
        """Raises ValueError unless ``plant``'s ``hand_instance`` matches this
        hand: the same relative joint position and velocity order, actuators
        driving the same joints in the same order, the palm welded at X_WP and
        the same gravity."""
        names = joint_names
        for what, start in (
            ("position", "position_start"),
            ("velocity", "velocity_start"),
        ):
            ours = [
                getattr(self.plant.GetJointByName(n, self.instance), start)()
                for n in names
            ]
            theirs = [
                getattr(plant.GetJointByName(n, hand_instance), start)() for n in names
            ]
            if np.argsort(ours).tolist() != np.argsort(theirs).tolist():
                raise ValueError(
                    f"the {what} order of the hand's joints in plant differs from "
                    "the controller's"
                )
        theirs = tuple(
            plant.get_joint_actuator(index).joint().name()
            for index in plant.GetJointActuatorIndices(hand_instance)
        )
        if theirs != self.actuator_joint_names:
            raise ValueError(
                f"plant's actuators of the hand drive {list(theirs)}, the "
                f"controller expects {list(self.actuator_joint_names)}"
            )
        X_WP = palm_pose_in_world(plant, hand_instance, self.palm_frame)
        if not X_WP.IsNearlyEqualTo(self.X_WP, _X_WP_TOLERANCE):
            raise ValueError(
                "X_WP must be the pose of the hand's palm in plant, "
                f"{X_WP.GetAsMatrix34().tolist()}, got "
                f"{self.X_WP.GetAsMatrix34().tolist()}"
            )
        gravity = plant.gravity_field().gravity_vector()
        ours = self.plant.gravity_field().gravity_vector()
        if not np.allclose(gravity, ours, rtol=0.0, atol=1e-12):
            raise ValueError(
                f"plant's gravity {gravity.tolist()} differs from the controller's "
                f"{ours.tolist()}"
            )


def palm_pose_in_world(plant, hand_instance, palm_frame: str = "palm"):
    """X_WP of the palm frame of a hand welded to world in ``plant``.

    Raises:
        ValueError: if the palm can move relative to world.
    """
    palm = plant.GetFrameByName(palm_frame, hand_instance)
    welded = {body.index() for body in plant.GetBodiesWeldedTo(plant.world_body())}
    if palm.body().index() not in welded:
        raise ValueError(
            "the hand's palm must be welded to world (a fixed-base hand), "
            f"instance {plant.GetModelInstanceName(hand_instance)!r} is not"
        )
    return palm.CalcPoseInWorld(plant.CreateDefaultContext())
