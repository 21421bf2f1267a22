"""make_diagram(scenario, meshcat): the Salvietti et al. pipeline as one Diagram.

Synergy source → virtual-sphere mapper → (s-IPC references → s-IPC, or
eq. (5) joint references → joint impedance) → robot hand in a SAP plant with
the object; the paradigmatic hand is drawn beside it by a kinematic plant in
the same SceneGraph.
"""

from __future__ import annotations

import dataclasses
import functools
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink, ZeroOrderHold

from drake_synergy.experiments.salvietti.diagram_logs import (
    add_energy_logs,
    record_signals,
    record_telemetry,
)
from drake_synergy.experiments.salvietti.diagram_parts import (
    DiagramParts,
    add_human_hand,
    add_visualization,
)
from drake_synergy.experiments.salvietti.physics import (
    add_scenario_physics,
    check_object_clear_of_hand,
    joint_reference_offset,
    lock_finger,
    sipc_preload,
)
from drake_synergy.experiments.salvietti.scenarios import (
    Scenario,
    Sipc,
    complete_start,
    scenario_hand,
    validate,
)
from drake_synergy.hands import models
from drake_synergy.synergies import basis as synergies
from drake_synergy.synergies.profiles import make_evaluator
from drake_synergy.systems.actuation_cut import ActuationCut
from drake_synergy.systems.joint_impedance import (
    JointImpedanceController,
    JointReferenceIntegrator,
)
from drake_synergy.systems.joint_noise import JointSensorNoise
from drake_synergy.systems.recorder import SignalRecorder
from drake_synergy.systems.sipc_controller import SipcController
from drake_synergy.systems.sphere_to_sipc_reference import SphereToSipcReference
from drake_synergy.systems.synergy_sliders import SynergySliders
from drake_synergy.systems.synergy_source import SynergySource
from drake_synergy.systems.virtual_sphere_mapper import VirtualSphereMapper

# The period (s) at which the joint mapping's observer integrates the mapped
# object frame: the s-IPC's default reference_period.
SIPC_REFERENCE_PERIOD = Sipc().reference_period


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
    # The logs: object_state, hand_state, z, sphere, sphere_twist,
    # finger_forces, finger_normal_forces, for the joint mapping
    # joint_references and mapped_X_WO (the eq. (4) frame the mapping
    # intends, as [x, y, z, qw, qx, qy, qz]), and for the s-IPC: X_WO, X_WO_desired (as
    # [x, y, z, qw, qx, qy, qz]), rest_lengths, sphere_integrals,
    # connection_forces, object_wrench, potential_energy.
    recorder: SignalRecorder
    visualizer: object | None = None
    meshcat: object | None = None
    # With make_diagram(record_actuation=True): a VectorLogSink of what the
    # plant's actuation input receives at every plant step.
    actuation_log: VectorLogSink | None = None
    # With make_diagram(record_energy=True): {"hand_state", "object_state",
    # "V_d"} VectorLogSinks sampled at every plant step.
    energy_logs: dict | None = None
    # Changes of the simulation's context at given times, [(time,
    # action(root_context))], in time order: e.g. a finger_block's joint
    # lock. runs.advance_to applies them; a Simulator advanced otherwise
    # misses them.
    timed_actions: list = dataclasses.field(default_factory=list)
    # How many timed actions each context (by id) has had applied.
    actions_done: dict = dataclasses.field(default_factory=dict)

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


def make_diagram(
    scenario: Scenario,
    meshcat=None,
    *,
    record_actuation: bool = False,
    record_energy: bool = False,
    sliders: bool = False,
) -> BuiltDiagram:
    """Builds the scenario's diagram: a recipe of named steps.

    Args:
        scenario: a validated Scenario.
        meshcat: a Meshcat for the replay, or None (no visualization).
        record_actuation: also log the plant's actuation at every plant step
            (BuiltDiagram.actuation_log; the benchmarks replay it).
        record_energy: also log, at every plant step, the hand's and the
            object's states and the s-IPC's V_d (BuiltDiagram.energy_logs;
            passivity.check_deployed_passivity).
        sliders: drive the synergies from Meshcat sliders (SynergySliders)
            instead of the scenario's profile; needs ``meshcat``.
    """
    validate(scenario)
    # What the scenario left to the generic rules (palm_down, grasp start).
    complete_start(scenario)
    if sliders and meshcat is None:
        raise ValueError("make_diagram: sliders=True needs a meshcat")
    builder = DiagramBuilder()
    spec = scenario_hand(scenario)
    parts = DiagramParts(
        scenario=scenario,
        spec=spec,
        X_WP=scenario.X_WP.GetDeterministicValue(),
        # R_rh, the human palm in the robot's, from the hand description's
        # palm axes (the palms aligned finger along finger, normal along normal).
        R_rh=spec.R_robot_human,
    )
    # 1. The simulation plant with the hand, the object and its support.
    parts.physics = add_scenario_physics(builder, scenario)
    # 2. The paradigmatic hand, drawn beside the robot (replays only).
    add_human_hand(builder, parts, meshcat)
    # 3. Synergy source → virtual-sphere mapper (eqs. (1)-(3)).
    _add_synergy_mapping(builder, parts, meshcat if sliders else None)
    # 4. The joint sensors the controllers read (optionally noisy).
    _add_joint_sensors(builder, parts)
    # 5. The hand controller: s-IPC (eqs. (4), (6)-(11)) or eq. (5) + joint
    #    impedance. One recorder samples every logged signal.
    parts.recorder = builder.AddNamedSystem(
        "recorder", SignalRecorder(scenario.log_period)
    )
    if isinstance(scenario.controller, Sipc):
        _add_sipc(builder, parts)
    else:
        _add_joint_mapping(builder, parts)
    # 6. The control loop's sample and hold, an optional loss of a finger's
    #    actuation, the plant's actuation input.
    actuation_log = _add_actuation_path(builder, parts, record_actuation)
    # 7. The other logs.
    record_signals(builder, parts)
    energy_logs = add_energy_logs(builder, parts) if record_energy else None
    # 8. Visualization: both hands, contact forces and the overlay.
    visualizer = add_visualization(builder, parts, meshcat)

    diagram = builder.Build()
    physics = parts.physics
    timed_actions = []
    if scenario.finger_block is not None:
        lock = functools.partial(
            lock_finger,
            physics.plant,
            spec,
            physics.hand_instance,
            scenario.finger_block.finger,
        )
        timed_actions.append((scenario.finger_block.time, lock))
    check_object_clear_of_hand(diagram, physics.plant, physics.scene_graph, scenario)
    return BuiltDiagram(
        diagram=diagram,
        plant=physics.plant,
        scene_graph=physics.scene_graph,
        hand_instance=physics.hand_instance,
        object_body=physics.object_body,
        spec=parts.spec,
        X_WP=parts.X_WP,
        recorder=parts.recorder,
        visualizer=visualizer,
        meshcat=meshcat,
        actuation_log=actuation_log,
        energy_logs=energy_logs,
        timed_actions=timed_actions,
    )


def _add_synergy_mapping(builder, parts: DiagramParts, slider_meshcat) -> None:
    """The synergy source (the scenario's profile, or Meshcat sliders that
    start where the profile starts) and the virtual-sphere mapper."""
    scenario = parts.scenario
    basis = load_basis(scenario)
    if slider_meshcat is not None:
        z0, _ = make_evaluator(scenario.profile, basis.n_z)(0.0)
        source = builder.AddNamedSystem(
            "synergy_sliders",
            SynergySliders(
                meshcat=slider_meshcat,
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
            robot=None if is_sipc else parts.spec,
            R_robot_human=parts.R_rh,
        ),
    )
    builder.Connect(source.GetOutputPort("z"), mapper.GetInputPort("z"))
    builder.Connect(source.GetOutputPort("zdot"), mapper.GetInputPort("zdot"))
    if parts.to_pose is not None:
        builder.Connect(
            mapper.GetOutputPort("human_positions"), parts.to_pose.get_input_port()
        )
    parts.source, parts.mapper = source, mapper


def _add_joint_sensors(builder, parts: DiagramParts) -> None:
    """The controllers read noisy joint sensors; the logs the true state."""
    scenario, physics = parts.scenario, parts.physics
    hand_state = physics.plant.get_state_output_port(physics.hand_instance)
    parts.true_hand_state = parts.hand_state = hand_state
    if scenario.joint_noise_std <= 0:
        return
    noise = builder.AddNamedSystem(
        "joint_sensor_noise",
        JointSensorNoise(
            n_q=len(parts.spec.joint_names),
            position_std=scenario.joint_noise_std,
            velocity_std=10 * scenario.joint_noise_std,
            seed=scenario.noise_seed,
            period=scenario.plant_config.time_step,
        ),
    )
    builder.Connect(hand_state, noise.get_input_port())
    parts.hand_state = noise.get_output_port()


def _add_sipc(builder, parts: DiagramParts) -> None:
    """The sphere's motion → s-IPC references (eqs. (4), (11)) → s-IPC."""
    scenario, control, mapper = parts.scenario, parts.scenario.controller, parts.mapper
    reference = builder.AddNamedSystem(
        "sipc_reference",
        SphereToSipcReference(
            hand=parts.spec,
            X_WP=parts.X_WP,
            alpha=control.alpha,
            preload=sipc_preload(scenario),
            period=control.reference_period,
            R_robot_human=parts.R_rh,
        ),
    )
    builder.Connect(mapper.GetOutputPort("sphere"), reference.GetInputPort("sphere"))
    builder.Connect(
        mapper.GetOutputPort("sphere_twist"), reference.GetInputPort("sphere_twist")
    )
    builder.Connect(parts.hand_state, reference.GetInputPort("hand_state"))
    controller = builder.AddNamedSystem(
        "sipc_controller",
        SipcController(
            parts.spec,
            control.params,
            parts.X_WP,
            gravity_vector=parts.physics.plant.gravity_field().gravity_vector(),
        ),
    )
    builder.Connect(parts.hand_state, controller.GetInputPort("hand_state"))
    builder.Connect(
        reference.GetOutputPort("X_WO_desired"),
        controller.GetInputPort("X_WO_desired"),
    )
    builder.Connect(
        reference.GetOutputPort("rest_lengths"),
        controller.GetInputPort("rest_lengths"),
    )
    recorder = parts.recorder
    record_telemetry(builder, parts, controller)
    for name in ("X_WO_desired", "rest_lengths", "sphere_integrals"):
        recorder.record(builder, reference.GetOutputPort(name), name)
    parts.controller, parts.reference = controller, reference


def _add_joint_mapping(builder, parts: DiagramParts) -> None:
    """Eq. (5) joint velocities → joint references → joint impedance."""
    control, spec, mapper = parts.scenario.controller, parts.spec, parts.mapper
    references = builder.AddNamedSystem(
        "joint_references",
        JointReferenceIntegrator(
            hand=spec,
            offset=joint_reference_offset(parts.scenario),
            period=control.reference_period,
        ),
    )
    builder.Connect(parts.hand_state, mapper.GetInputPort("robot_state"))
    builder.Connect(
        mapper.GetOutputPort("robot_joint_velocities"),
        references.GetInputPort("joint_velocities"),
    )
    builder.Connect(parts.hand_state, references.GetInputPort("hand_state"))
    controller = builder.AddNamedSystem(
        "joint_impedance",
        JointImpedanceController(
            hand=spec, kp=control.kp, kd=control.kd, X_WP=parts.X_WP
        ),
    )
    builder.Connect(parts.hand_state, controller.GetInputPort("hand_state"))
    builder.Connect(
        references.GetOutputPort("joint_references"),
        controller.GetInputPort("joint_references"),
    )
    parts.recorder.record(
        builder, references.GetOutputPort("joint_references"), "joint_references"
    )
    # The object motion the mapping intends, the same eq. (4) frame the
    # s-IPC tracks, integrated by an observer: the metrics judge both
    # controllers against the same intended motion.
    observer = builder.AddNamedSystem(
        "mapped_object_pose",
        SphereToSipcReference(
            hand=spec,
            X_WP=parts.X_WP,
            period=SIPC_REFERENCE_PERIOD,
            R_robot_human=parts.R_rh,
        ),
    )
    # Its own human-side mapper: the baseline's mapper scales by the robot
    # hand, which it initializes after the observer reads the sphere.
    human = builder.AddNamedSystem(
        "mapped_object_sphere",
        VirtualSphereMapper(
            synergies=load_basis(parts.scenario), R_robot_human=parts.R_rh
        ),
    )
    for port in ("z", "zdot"):
        builder.Connect(parts.source.GetOutputPort(port), human.GetInputPort(port))
    builder.Connect(human.GetOutputPort("sphere"), observer.GetInputPort("sphere"))
    builder.Connect(
        human.GetOutputPort("sphere_twist"), observer.GetInputPort("sphere_twist")
    )
    builder.Connect(parts.true_hand_state, observer.GetInputPort("hand_state"))
    parts.recorder.record(
        builder, observer.GetOutputPort("X_WO_desired"), "mapped_X_WO"
    )
    parts.controller = controller


def _add_actuation_path(builder, parts: DiagramParts, record_actuation: bool):
    """Controller → sample and hold → optional actuation cut → plant; with
    ``record_actuation`` a VectorLogSink of what the plant receives at every
    plant step (replayed by the benchmarks), else None. The controllers
    stop the run on a NaN/Inf command (naming themselves, the port and the
    time) before it reaches the plant."""
    scenario, physics = parts.scenario, parts.physics
    actuation = parts.controller.GetOutputPort("actuation")
    if parts.held_actuation is not None:
        actuation = parts.held_actuation
    elif scenario.control_period > 0:
        # The controller is evaluated once per control period, not at every
        # plant step.
        hold = builder.AddNamedSystem(
            "control_hold", ZeroOrderHold(scenario.control_period, actuation.size())
        )
        builder.Connect(actuation, hold.get_input_port())
        actuation = hold.get_output_port()
    if scenario.contact_loss is not None:
        cut = builder.AddNamedSystem(
            "contact_loss",
            ActuationCut(
                hand=parts.spec,
                finger=scenario.contact_loss.finger,
                cut_time=scenario.contact_loss.time,
            ),
        )
        builder.Connect(actuation, cut.GetInputPort("actuation_in"))
        # The evidence that the cut acts: what the controller commands and
        # what the plant receives.
        parts.recorder.record(builder, actuation, "actuation_command")
        actuation = cut.GetOutputPort("actuation")
        parts.recorder.record(builder, actuation, "actuation")
    builder.Connect(
        actuation, physics.plant.get_actuation_input_port(physics.hand_instance)
    )
    if not record_actuation:
        return None
    actuation_log = builder.AddNamedSystem(
        "actuation_log",
        VectorLogSink(actuation.size(), scenario.plant_config.time_step),
    )
    builder.Connect(actuation, actuation_log.get_input_port())
    return actuation_log


def object_positions_in_palm(built: BuiltDiagram, logs: dict) -> tuple:
    """(times, object centre positions (k, 3) in the palm frame)."""
    times, state = logs["object_state"]
    p_W = state[:, 4:7]
    X_PW = built.X_WP.inverse()
    return times, (X_PW.rotation().matrix() @ p_W.T).T + X_PW.translation()
