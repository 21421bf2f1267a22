"""The physics of a Salvietti et al. scenario: the SAP plant with the robot hand
and the object, the object's support and disturbances."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from drake_synergy.experiments.salvietti.scenarios import (
    Scenario,
    Sipc,
    object_radius,
    scenario_hand,
)
from drake_synergy.hands import kinematics, models
from drake_synergy.hands.object_definitions import OBJECTS
from drake_synergy.systems.fingertip_pull import FingertipPull, Pull
from drake_synergy.systems.monitors import finger_of_body
from drake_synergy.systems.object_support import ObjectSupport
from drake_synergy.systems.object_support_config import ObjectSupportConfig


def object_start_pose(scenario: Scenario) -> RigidTransform:
    """X_WO of the object at t = 0."""
    X_WP = scenario.X_WP.GetDeterministicValue()
    return X_WP @ RigidTransform(
        np.asarray(scenario.object.position_in_palm, dtype=float)
    )


@dataclasses.dataclass
class ScenarioPhysics:
    """What add_scenario_physics adds."""

    plant: MultibodyPlant
    scene_graph: object
    hand_instance: object
    object_body: object
    # The FingertipPull (scenario.fingertip_pulls), else None.
    fingertip_pull: object | None = None


def add_scenario_physics(builder, scenario: Scenario) -> ScenarioPhysics:
    """The scenario's physics, everything of make_diagram but the pipeline:
    the SAP plant (coupled joints need it) and its SceneGraph, the robot hand
    welded at X_WP at its initial positions, the object at its start pose,
    and the object's support and disturbances wired to the plant. The
    plant's actuation input is left for the caller."""
    spec = scenario_hand(scenario)
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    hand = models.add_hand(plant, spec, scenario.X_WP.GetDeterministicValue())
    obj = scenario.object
    object_instance = models.add_object(
        plant,
        obj.name,
        object_start_pose(scenario),
        scale=obj.scale,
        friction=obj.friction,
        mass=obj.mass,
        # Checked at the scenario's start posture by check_object_clear_of_hand.
        check_clear=False,
    )
    plant.Finalize()
    if not spec.self_collisions:
        models.filter_self_collisions(plant, scene_graph, hand)
    object_body = plant.GetBodyByName(obj.name, object_instance)
    q0 = np.asarray(
        scenario.initial_positions or np.zeros(len(spec.independent_joint_names))
    )
    kinematics.set_default_hand_positions(plant, spec, hand, q0)
    # The support (gravity cancelled until release) and the disturbances.
    support = builder.AddNamedSystem(
        "object_support",
        ObjectSupport(
            ObjectSupportConfig(
                release_time=scenario.support_release_time,
                disturbances=list(scenario.disturbances),
            ),
            plant=plant,
            body_index=object_body.index(),
        ),
    )
    forces = support.GetOutputPort("spatial_forces")
    pull = None
    if scenario.fingertip_pulls:
        pull = builder.AddNamedSystem(
            "fingertip_pull",
            FingertipPull(
                object_body=object_body.index(),
                pulls=[_pull(plant, spec, hand, p) for p in scenario.fingertip_pulls],
            ),
        )
        builder.Connect(
            plant.get_body_poses_output_port(), pull.GetInputPort("body_poses")
        )
        builder.Connect(forces, pull.GetInputPort("spatial_forces_in"))
        forces = pull.GetOutputPort("spatial_forces")
    builder.Connect(forces, plant.get_applied_spatial_force_input_port())
    return ScenarioPhysics(plant, scene_graph, hand, object_body, pull)


def _pull(plant, spec, hand, pull) -> Pull:
    finger = spec.fingers.index(pull.finger)
    body = plant.GetBodyByName(spec.tip_bodies[finger], hand)
    return Pull(
        tip_body=body.index(),
        p_BT=np.asarray(spec.tip_offsets[finger], dtype=float),
        force=pull.force,
        start=pull.start,
        end=pull.end,
    )


def lock_finger(plant, spec, hand, finger: str, root_context) -> None:
    """Jams ``finger`` (FingerBlock): locks its independent joints in
    ``root_context`` (Joint::Lock; their followers keep to them through the
    couplings, while locking a coupled follower too makes SAP's problem
    singular). Locking zeroes their velocities: the jam stops the finger."""
    context = plant.GetMyMutableContextFromRoot(root_context)
    index = spec.fingers.index(finger)
    for name in spec.independent_joint_names:
        if spec.finger_of_joint(name) == index:
            plant.GetJointByName(name, hand).Lock(context)


def check_object_clear_of_hand(diagram, plant, scene_graph, scenario) -> None:
    """Raises before any simulation if the object starts inside the hand."""
    for pair, bodies in models.default_penetrations(diagram, plant, scene_graph):
        names = [body.name() for body in bodies]
        if scenario.object.name in names and pair.depth > 1e-4:
            raise ValueError(
                f"scenario field object.position_in_palm: the {scenario.object.name} "
                f"starts {1e3 * pair.depth:.1f} mm inside the hand ({names}); "
                "move it or open the hand (initial_positions)"
            )


def flexion_offset(spec: models.HandSpec, angle) -> np.ndarray:
    """``angle`` on every flexion joint of the independent joints, else 0;
    ``angle``: one value, or one per finger."""
    angles = np.broadcast_to(np.asarray(angle, dtype=float), (spec.num_fingers,))
    offset = np.zeros(len(spec.independent_joint_names))
    for j, name in enumerate(spec.independent_joint_names):
        finger = spec.finger_of_joint(name)
        if name in spec.flexion_joints and finger is not None:
            offset[j] = angles[finger]
    return offset


class _Geometry:
    """A scratch copy of the scenario's physics, for distance queries."""

    def __init__(self, scenario: Scenario):
        self.spec = scenario_hand(scenario)
        self.name = scenario.object.name
        builder = DiagramBuilder()
        physics = add_scenario_physics(builder, scenario)
        self.plant, self.scene_graph = physics.plant, physics.scene_graph
        self.instance = physics.hand_instance
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.q0 = np.asarray(
            scenario.initial_positions
            or np.zeros(len(self.spec.independent_joint_names)),
            dtype=float,
        )

    def _object_pairs(self, inspector):
        """(object geometry, hand geometry) of every collision candidate."""
        pairs = []
        for a, b in inspector.GetCollisionCandidates():
            names = [
                self.plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name()
                for g in (a, b)
            ]
            if names[0] == self.name:
                pairs.append((a, b))
            elif names[1] == self.name:
                pairs.append((b, a))
        return pairs

    def finger_gaps(self, q_independent=None) -> np.ndarray:
        """Each finger's smallest signed distance (m) between its links and
        the object (inf for a finger with no geometry)."""
        if q_independent is not None:
            kinematics.set_hand_positions(
                self.plant, self.plant_context, self.spec, self.instance, q_independent
            )
        query = self.scene_graph.get_query_output_port().Eval(
            self.scene_graph.GetMyContextFromRoot(self.context)
        )
        inspector = query.inspector()
        gaps = np.full(self.spec.num_fingers, np.inf)
        # Only the object's pairs: all pairs would also measure finger
        # against finger (and some capsule pairs of imported hands take
        # FCL minutes).
        for a, b in self._object_pairs(inspector):
            pair = query.ComputeSignedDistancePairClosestPoints(a, b)
            other = self.plant.GetBodyFromFrameId(inspector.GetFrameId(b)).name()
            finger = finger_of_body(other, self.spec)
            if finger is not None:
                gaps[finger] = min(gaps[finger], pair.distance)
        return gaps


def contact_gaps(scenario: Scenario) -> np.ndarray:
    """Each finger's gap (m, >= 0) between its links and the object at t = 0.

    The largest preload of the s-IPC's connecting springs that only brings
    the tips to contact: with the tip centroid at the object centre (the
    experimenter's start posture, trials.opening_posture), shortening the
    rest length of finger i by its gap moves its tip onto the surface.
    SceneGraph's signed distances, on a scratch copy of the scenario's
    physics.
    """
    gaps = _Geometry(scenario).finger_gaps()
    if not np.all(np.isfinite(gaps)):
        raise ValueError("contact_gaps: a finger has no geometry near the object")
    return np.maximum(gaps, 0.0)


def contact_flexion_offsets(scenario: Scenario, iterations: int = 20) -> np.ndarray:
    """The joint-mapping baseline's "preload only to contact", the analogue
    of contact_gaps: per independent joint (rad), the smallest change (least
    norm) of each finger's joints that brings its fingertip sphere from the
    scenario's start posture onto the (spherical) object. Gauss-Newton on
    the tip-to-centre distance, finger by finger.

    Flexion alone does not do it. Equal angles on every flexion joint
    (flexion_offset, the fixed preload) push the DLR Hand II's thumb and
    middle finger into the ball and move the index and ring fingers away
    from it; no flexion of the index or ring finger brings its tip closer
    than 4.8 mm from the ball (their abduction does).
    """
    if OBJECTS[scenario.object.name].shape != "sphere":
        raise ValueError(
            "scenario field controller.preload_to_contact: the joint mapping's "
            f"contact flexion needs a spherical object, got {scenario.object.name}"
        )
    spec = scenario_hand(scenario)
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, spec)  # in the palm frame
    plant.Finalize()
    context = plant.CreateDefaultContext()
    tips = kinematics.FingertipKinematics(plant, spec, instance)
    C = kinematics.coupling_matrix(spec)
    centre = np.asarray(scenario.object.position_in_palm, dtype=float)
    q0 = np.asarray(
        scenario.initial_positions or np.zeros(len(spec.independent_joint_names)),
        dtype=float,
    )
    q = q0.copy()
    for finger in range(spec.num_fingers):
        joints = [
            j
            for j, name in enumerate(spec.independent_joint_names)
            if spec.finger_of_joint(name) == finger
        ]
        reach = object_radius(scenario) + spec.tip_radii[finger]
        for _ in range(iterations):
            kinematics.set_hand_positions(plant, context, spec, instance, q)
            offset = tips.positions(context)[finger] - centre
            distance = float(np.linalg.norm(offset))
            J = (tips.jacobian(context)[3 * finger : 3 * finger + 3] @ C)[:, joints]
            row = (offset / distance) @ J
            step = -(distance - reach) * row / (row @ row)
            q[joints] += step
            if np.abs(step).max() < 1e-9:
                break
    return q - q0


def sipc_preload(scenario: Scenario):
    """The s-IPC springs' preload (m; one per finger, or one for all): each
    tip's contact gap (preload_to_contact), else the scenario's preload,
    which must not exceed the smallest gap (the springs may start no shorter
    than what brings the tips to contact)."""
    control = scenario.controller
    assert isinstance(control, Sipc)
    gaps = contact_gaps(scenario)
    if control.preload_to_contact:
        return gaps
    if control.preload > gaps.min() + 1e-6:
        raise ValueError(
            f"scenario field controller.preload must be <= the smallest fingertip "
            f"gap to the object ({gaps.min():.4f} m): a larger one squeezes the "
            f"object beyond contact; got {control.preload!r}"
        )
    return control.preload


def joint_reference_offset(scenario: Scenario) -> np.ndarray:
    """The joint-mapping baseline's initial joint-reference offset (rad, per
    independent joint): each finger's contact flexion (preload_to_contact),
    else the scenario's preload on every flexion joint."""
    control = scenario.controller
    spec = scenario_hand(scenario)
    if control.preload_to_contact:
        return contact_flexion_offsets(scenario) + flexion_offset(
            spec, control.contact_preload
        )
    return flexion_offset(spec, control.preload)
