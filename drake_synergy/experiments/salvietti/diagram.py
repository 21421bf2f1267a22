"""make_diagram(scenario, meshcat): the Salvietti et al. pipeline as one Diagram.

Synergy source → virtual-sphere mapper → (s-IPC references → s-IPC, or
eq. (5) joint references → joint impedance) → robot hand in a SAP plant with
the object; the paradigmatic hand is drawn beside it by a kinematic plant in
the same SceneGraph.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from pydrake.geometry import Role
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder, PortDataType
from pydrake.systems.primitives import VectorLogSink, ZeroOrderHold
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from drake_synergy import replay
from drake_synergy.experiments.salvietti.scenarios import Scenario, Sipc, validate
from drake_synergy.hands import kinematics, models
from drake_synergy.synergies import basis as synergies
from drake_synergy.synergies.profiles import make_evaluator
from drake_synergy.systems.actuation_cut import ActuationCut
from drake_synergy.systems.joint_impedance import (
    JointImpedanceController,
    JointReferenceIntegrator,
)
from drake_synergy.systems.joint_noise import JointSensorNoise
from drake_synergy.systems.monitors import FingerForces, PoseToVector
from drake_synergy.systems.object_support import ObjectSupport
from drake_synergy.systems.recorder import SignalRecorder
from drake_synergy.systems.replay_overlay import ReplayOverlay
from drake_synergy.systems.sipc_controller import SipcController
from drake_synergy.systems.sphere_to_sipc_reference import SphereToSipcReference
from drake_synergy.systems.synergy_sliders import SynergySliders
from drake_synergy.systems.synergy_source import SynergySource
from drake_synergy.systems.virtual_sphere_mapper import VirtualSphereMapper

# The paradigmatic hand's fingers point along its palm's +y and flex towards
# −z; the robot palms' fingers point along +z and flex towards +y (DLR Hand
# II). This rotation (human palm in robot palm) aligns the two hands.
R_ROBOT_HUMAN = {
    "dlr_hand_ii": RotationMatrix.MakeXRotation(np.pi / 2),
    # S5FH: fingers along +y, flexing towards +z: a half turn about y.
    "schunk_s5fh": RotationMatrix.MakeYRotation(np.pi),
}


@dataclasses.dataclass
class BuiltDiagram:
    """What make_diagram returns: the diagram, its parts, and its logs."""

    diagram: object
    plant: MultibodyPlant
    scene_graph: object
    hand_instance: object
    object_body: object
    spec: models.HandSpec
    X_WP: RigidTransform
    # The logs: object_state, hand_state, z, sphere, finger_forces, and for
    # the s-IPC: X_WO, X_WO_desired (as [x, y, z, qw, qx, qy, qz]),
    # rest_lengths, connection_forces, object_wrench, potential_energy.
    recorder: SignalRecorder
    visualizer: object | None = None
    meshcat: object | None = None
    # With make_diagram(record_actuation=True): a VectorLogSink of what the
    # plant's actuation input receives at every plant step.
    actuation_log: VectorLogSink | None = None

    def logs(self, root_context) -> dict:
        """{name: (times (k,), samples (k, n))} of a simulation's context."""
        return self.recorder.logs(root_context)


def load_basis(scenario: Scenario) -> synergies.SynergyBasis:
    """The scenario's paradigmatic synergy basis."""
    if scenario.synergies == "default":
        return synergies.default_paradigmatic(scenario.num_synergies)
    path = Path(scenario.synergies)
    if not path.is_file():
        raise ValueError(
            f'scenario field synergies must be "default" or a CSV file, got {path}'
        )
    return synergies.load_synergies(path, n=scenario.num_synergies)


def flexion_offset(spec: models.HandSpec, angle: float) -> np.ndarray:
    """``angle`` on every flexion joint of the independent joints, else 0."""
    flexing = ("_prox", "_med", "_mcp", "_pip", "_cmc", "_flexion")
    return np.array(
        [
            angle if name.endswith(flexing) else 0.0
            for name in spec.independent_joint_names
        ]
    )


def _sampled_by_control_loop(builder, scenario, controller, name):
    """The controller's output ``name`` as its control loop samples it.

    With a control period, the value held since the last control tick (what
    the controller's telemetry reports): a log then reads the held sample
    instead of making the controller compute once more at its own times.
    A pose is held as [x, y, z, qw, qx, qy, qz]: Drake holds abstract values
    by an unrestricted update, which runs before the plant's step is
    applied, so it would sample a different state than the actuation hold.
    """
    port = controller.GetOutputPort(name)
    if scenario.control_period <= 0:
        return port
    if port.get_data_type() != PortDataType.kVectorValued:
        converter = builder.AddNamedSystem(f"{name}_to_vector", PoseToVector())
        builder.Connect(port, converter.get_input_port())
        port = converter.get_output_port()
    hold = builder.AddNamedSystem(
        f"{name}_hold", ZeroOrderHold(scenario.control_period, port.size())
    )
    builder.Connect(port, hold.get_input_port())
    return hold.get_output_port()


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


def add_scenario_physics(builder, scenario: Scenario) -> ScenarioPhysics:
    """The scenario's physics, everything of make_diagram but the pipeline:
    the SAP plant (coupled joints need it) and its SceneGraph, the robot hand
    welded at X_WP at its initial positions, the object at its start pose,
    and the object's support and disturbances wired to the plant. The
    plant's actuation input is left for the caller."""
    spec = models.hand_spec(scenario.hand)
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    hand = models.add_hand(plant, scenario.hand, scenario.X_WP.GetDeterministicValue())
    obj = scenario.object
    object_instance = models.add_object(
        plant,
        obj.name,
        object_start_pose(scenario),
        scale=obj.scale,
        friction=obj.friction,
        mass=obj.mass,
    )
    plant.Finalize()
    object_body = plant.GetBodyByName(obj.name, object_instance)
    q0 = np.asarray(
        scenario.initial_positions or np.zeros(len(spec.independent_joint_names))
    )
    kinematics.set_default_hand_positions(plant, spec, hand, q0)
    # The support (gravity cancelled until release) and the disturbances.
    support = builder.AddNamedSystem(
        "object_support",
        ObjectSupport(
            plant=plant,
            body_index=object_body.index(),
            release_time=scenario.support_release_time,
            disturbances=[(d.force, d.start, d.end) for d in scenario.disturbances],
        ),
    )
    builder.Connect(
        support.GetOutputPort("spatial_forces"),
        plant.get_applied_spatial_force_input_port(),
    )
    return ScenarioPhysics(plant, scene_graph, hand, object_body)


def _check_object_clear_of_hand(diagram, plant, scene_graph, scenario) -> None:
    """Raises before any simulation if the object starts inside the hand."""
    context = diagram.CreateDefaultContext()
    query = scene_graph.get_query_output_port().Eval(
        scene_graph.GetMyContextFromRoot(context)
    )
    inspector = query.inspector()
    for pair in query.ComputePointPairPenetration():
        names = [
            plant.GetBodyFromFrameId(inspector.GetFrameId(g)).name()
            for g in (pair.id_A, pair.id_B)
        ]
        if scenario.object.name in names and pair.depth > 1e-4:
            raise ValueError(
                f"scenario field object.position_in_palm: the {scenario.object.name} "
                f"starts {1e3 * pair.depth:.1f} mm inside the hand ({names}); "
                "move it or open the hand (initial_positions)"
            )


def make_diagram(
    scenario: Scenario,
    meshcat=None,
    *,
    record_actuation: bool = False,
    sliders: bool = False,
) -> BuiltDiagram:
    """Builds the scenario's diagram (a commented recipe).

    Args:
        scenario: a validated Scenario.
        meshcat: a Meshcat for the replay, or None (no visualization).
        record_actuation: also log the plant's actuation at every plant step
            (BuiltDiagram.actuation_log; the benchmarks replay it).
        sliders: drive the synergies from Meshcat sliders (SynergySliders)
            instead of the scenario's profile; needs ``meshcat``.
    """
    validate(scenario)
    if sliders and meshcat is None:
        raise ValueError("make_diagram: sliders=True needs a meshcat")
    builder = DiagramBuilder()
    spec = models.hand_spec(scenario.hand)
    X_WP = scenario.X_WP.GetDeterministicValue()

    # 1.-2. The simulation plant with the hand, the object and its support.
    physics = add_scenario_physics(builder, scenario)
    plant, scene_graph = physics.plant, physics.scene_graph
    hand, object_body = physics.hand_instance, physics.object_body
    object_instance = object_body.model_instance()

    # 3. The paradigmatic hand: a kinematic plant in the same SceneGraph,
    #    posed from the mapper's joint positions (no proximity geometry, or
    #    the simulation plant would meet geometry it does not own). Only
    #    drawn: without a Meshcat it is left out (it costs a pose update of
    #    its 20 links at every step).
    vis = scenario.visualization
    R_rh = R_ROBOT_HUMAN[scenario.hand]
    X_WH = X_WP @ RigidTransform(R_rh, np.asarray(vis.human_offset, dtype=float))
    to_pose = None
    if meshcat is not None and vis.show_human_hand:
        human_plant = MultibodyPlant(0.0)
        human_plant.RegisterAsSourceForSceneGraph(scene_graph)
        models.add_hand(human_plant, "paradigmatic_hand", X_WH)
        human_plant.Finalize()
        source_id = human_plant.get_source_id()
        for body_index in human_plant.GetBodyIndices(
            human_plant.GetModelInstanceByName("paradigmatic_hand")
        ):
            body = human_plant.get_body(body_index)
            for geometry_id in human_plant.GetCollisionGeometriesForBody(body):
                scene_graph.RemoveRole(source_id, geometry_id, Role.kProximity)
        to_pose = builder.AddNamedSystem(
            "human_hand_pose", MultibodyPositionToGeometryPose(human_plant)
        )
        builder.Connect(
            to_pose.get_output_port(), scene_graph.get_source_pose_port(source_id)
        )

    # 4. Synergy source → virtual-sphere mapper (eqs. (1)-(3)).
    basis = load_basis(scenario)
    if sliders:
        # Interactive: the synergies follow Meshcat sliders, starting where
        # the scenario's profile starts.
        z0, _ = make_evaluator(scenario.profile, basis.n_z)(0.0)
        source = builder.AddNamedSystem(
            "synergy_sliders",
            SynergySliders(
                meshcat=meshcat,
                initial=z0,
                lower=np.minimum(-1.0, z0),
                upper=np.maximum(1.0, z0),
            ),
        )
    else:
        source = builder.AddNamedSystem(
            "synergy_source", SynergySource(n_z=basis.n_z, profile=scenario.profile)
        )
    is_sipc = isinstance(scenario.controller, Sipc)
    mapper = builder.AddNamedSystem(
        "virtual_sphere_mapper",
        VirtualSphereMapper(
            synergies=basis,
            robot=None if is_sipc else spec,
            R_robot_human=R_rh,
        ),
    )
    builder.Connect(source.GetOutputPort("z"), mapper.GetInputPort("z"))
    builder.Connect(source.GetOutputPort("zdot"), mapper.GetInputPort("zdot"))
    if to_pose is not None:
        builder.Connect(
            mapper.GetOutputPort("human_positions"), to_pose.get_input_port()
        )
    hand_state = plant.get_state_output_port(hand)
    true_hand_state = hand_state
    if scenario.joint_noise_std > 0:
        # The controllers read noisy joint sensors; the logs the true state.
        noise = builder.AddNamedSystem(
            "joint_sensor_noise",
            JointSensorNoise(
                n_q=len(spec.joint_names),
                position_std=scenario.joint_noise_std,
                velocity_std=10 * scenario.joint_noise_std,
                seed=scenario.noise_seed,
                period=scenario.plant_config.time_step,
            ),
        )
        builder.Connect(hand_state, noise.get_input_port())
        hand_state = noise.get_output_port()

    # 5. The hand controller. One recorder samples every logged signal.
    recorder = builder.AddNamedSystem("recorder", SignalRecorder(scenario.log_period))
    control = scenario.controller
    if is_sipc:
        # The sphere's motion → s-IPC references (eqs. (4), (11)) → s-IPC.
        reference = builder.AddNamedSystem(
            "sipc_reference",
            SphereToSipcReference(
                hand=spec,
                X_WP=X_WP,
                alpha=control.alpha,
                preload=control.preload,
                period=control.reference_period,
                R_robot_human=R_rh,
            ),
        )
        builder.Connect(
            mapper.GetOutputPort("sphere"), reference.GetInputPort("sphere")
        )
        builder.Connect(
            mapper.GetOutputPort("sphere_twist"), reference.GetInputPort("sphere_twist")
        )
        builder.Connect(hand_state, reference.GetInputPort("hand_state"))
        controller = builder.AddNamedSystem(
            "sipc_controller",
            SipcController(
                spec,
                control.params,
                X_WP,
                gravity_vector=plant.gravity_field().gravity_vector(),
            ),
        )
        builder.Connect(hand_state, controller.GetInputPort("hand_state"))
        builder.Connect(
            reference.GetOutputPort("X_WO_desired"),
            controller.GetInputPort("X_WO_desired"),
        )
        builder.Connect(
            reference.GetOutputPort("rest_lengths"),
            controller.GetInputPort("rest_lengths"),
        )
        for name in ("X_WO", "connection_forces", "object_wrench", "potential_energy"):
            recorder.record(
                builder,
                _sampled_by_control_loop(builder, scenario, controller, name),
                name,
            )
        for name in ("X_WO_desired", "rest_lengths"):
            recorder.record(builder, reference.GetOutputPort(name), name)
    else:
        # Eq. (5) joint velocities → joint references → joint impedance.
        references = builder.AddNamedSystem(
            "joint_references",
            JointReferenceIntegrator(
                hand=spec,
                offset=flexion_offset(spec, control.preload),
                period=control.reference_period,
            ),
        )
        builder.Connect(hand_state, mapper.GetInputPort("robot_state"))
        builder.Connect(
            mapper.GetOutputPort("robot_joint_velocities"),
            references.GetInputPort("joint_velocities"),
        )
        builder.Connect(hand_state, references.GetInputPort("hand_state"))
        controller = builder.AddNamedSystem(
            "joint_impedance",
            JointImpedanceController(
                hand=spec, kp=control.kp, kd=control.kd, X_WP=X_WP
            ),
        )
        builder.Connect(hand_state, controller.GetInputPort("hand_state"))
        builder.Connect(
            references.GetOutputPort("joint_references"),
            controller.GetInputPort("joint_references"),
        )
    # The controllers stop the run on a NaN/Inf command (naming themselves,
    # the port and the time) before it reaches the plant.
    actuation = controller.GetOutputPort("actuation")
    if scenario.control_period > 0:
        # The control loop's sample and hold: the controller is evaluated
        # once per control period, not at every plant step.
        hold = builder.AddNamedSystem(
            "control_hold", ZeroOrderHold(scenario.control_period, actuation.size())
        )
        builder.Connect(actuation, hold.get_input_port())
        actuation = hold.get_output_port()

    # 6. An optional one-finger loss of actuation between controller and plant.
    if scenario.contact_loss is not None:
        cut = builder.AddNamedSystem(
            "contact_loss",
            ActuationCut(
                hand=spec,
                finger=scenario.contact_loss.finger,
                cut_time=scenario.contact_loss.time,
            ),
        )
        builder.Connect(actuation, cut.GetInputPort("actuation_in"))
        actuation = cut.GetOutputPort("actuation")
    builder.Connect(actuation, plant.get_actuation_input_port(hand))
    actuation_log = None
    if record_actuation:
        # What the plant receives, every plant step (replayed by the
        # benchmarks).
        actuation_log = builder.AddNamedSystem(
            "actuation_log",
            VectorLogSink(actuation.size(), scenario.plant_config.time_step),
        )
        builder.Connect(actuation, actuation_log.get_input_port())

    # 7. The other logs.
    recorder.record(
        builder, plant.get_state_output_port(object_instance), "object_state"
    )
    recorder.record(builder, true_hand_state, "hand_state")
    recorder.record(builder, source.GetOutputPort("z"), "z")
    recorder.record(builder, mapper.GetOutputPort("sphere"), "sphere")
    FingerForces(
        plant=plant, hand_instance=hand, spec=spec, object_body=object_body
    ).record(recorder, builder)

    # 8. Visualization: both hands, contact forces and the overlay.
    visualizer = None
    if meshcat is not None:
        visualizer = replay.add_visualization(
            builder, scene_graph, plant, meshcat, vis.publish_period
        )
        overlay = builder.AddNamedSystem(
            "replay_overlay",
            ReplayOverlay(
                meshcat=meshcat,
                X_WH=X_WH,
                hand=spec,
                X_WP=X_WP,
                period=vis.publish_period,
                sipc=is_sipc,
            ),
        )
        builder.Connect(mapper.GetOutputPort("sphere"), overlay.GetInputPort("sphere"))
        if is_sipc:
            builder.Connect(
                controller.GetOutputPort("X_WO"), overlay.GetInputPort("X_WO")
            )
            builder.Connect(
                reference.GetOutputPort("X_WO_desired"),
                overlay.GetInputPort("X_WO_desired"),
            )
            builder.Connect(true_hand_state, overlay.GetInputPort("hand_state"))

    diagram = builder.Build()
    _check_object_clear_of_hand(diagram, plant, scene_graph, scenario)
    return BuiltDiagram(
        diagram=diagram,
        plant=plant,
        scene_graph=scene_graph,
        hand_instance=hand,
        object_body=object_body,
        spec=spec,
        X_WP=X_WP,
        recorder=recorder,
        visualizer=visualizer,
        meshcat=meshcat,
        actuation_log=actuation_log,
    )


def object_positions_in_palm(built: BuiltDiagram, logs: dict) -> tuple:
    """(times, object centre positions (k, 3) in the palm frame)."""
    times, state = logs["object_state"]
    p_W = state[:, 4:7]
    X_PW = built.X_WP.inverse()
    return times, (X_PW.rotation().matrix() @ p_W.T).T + X_PW.translation()
