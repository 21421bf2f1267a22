"""One S5FH grasp run of Table II: plant, stand, servos, set-point ramp and CLIK.

Between the CLIK and the motor servos a set-point ramp (systems.ReferenceRamp)
moves each motor at a bounded rate: the CLIK's first reference, the home
posture of the synergy subspace, is 3.1 rad of thumb flexion away from the
open hand (m̄ is far from m = 0), and a step there would saturate the
motors and trip every current threshold at the first tick. The ramp holds a
motor's set point once the CLIK freezes it, so the applied reference is the
one frozen. Motor currents over their thresholds freeze the references
(§IV-C); then the stand is removed and the object must stay held.
"""

import dataclasses
import time

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlant,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from drake_synergy import replay
from drake_synergy.experiments.ficuciello.measurement import (
    _FinalGrasp,
    grasp_metrics,
    hand_object_contacts,
)
from drake_synergy.experiments.ficuciello.placement import (
    HandObjectGeometry,
    _object_rotation,
    object_start_position,
    preshape_for,
    start_motors,
)
from drake_synergy.experiments.ficuciello.scenarios import (
    HAND_NAME,
    S5fhGraspScenario,
    validate,
)
from drake_synergy.hands import models
from drake_synergy.s5fh import grasp_library, motor_model
from drake_synergy.systems.monitors import FingerForces
from drake_synergy.systems.object_support import ObjectSupport
from drake_synergy.systems.recorder import SignalRecorder
from drake_synergy.systems.reference_ramp import ReferenceRamp
from drake_synergy.systems.s5fh_motor_servo import S5fhLinearMotorServo
from drake_synergy.systems.s5fh_synergy_clik import S5fhSynergyClik


@dataclasses.dataclass
class GraspRun:
    """A finished run: its scenario, Table II metrics, logs {name: (t, data)}
    and wall-clock time (s)."""

    scenario: S5fhGraspScenario
    metrics: dict
    logs: dict
    wall_time_s: float
    # The hand-object contacts at the end.
    contacts: list = dataclasses.field(default_factory=list)


def _log(builder, port, name, logs, period):
    logger = builder.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), period))
    builder.Connect(port, logger.get_input_port())
    logs[name] = logger


@dataclasses.dataclass
class GraspStart:
    """Where a grasp starts: its pre-shape, the synergies, the hand's motors
    and the object's centre (palm frame) at t = 0."""

    entry: grasp_library.PreshapeEntry
    S_s: np.ndarray
    m_bar: np.ndarray
    employed: list
    m_start: np.ndarray
    p_PO: np.ndarray


def grasp_start(scenario: S5fhGraspScenario) -> GraspStart:
    """The start of a validated scenario (the pre-shape, the start motors,
    the stand position; raises ValueError for an object inside the hand)."""
    entry = preshape_for(scenario)
    S_s, m_bar, _ = grasp_library.load_s5fh_synergies()
    spec = models.hand_spec(HAND_NAME)
    employed = [finger in entry.fingers for finger in spec.fingers]
    m_start = start_motors(scenario, S_s, m_bar)
    p_PO = object_start_position(scenario, entry)
    _check_start_clearance(scenario, m_start, p_PO)
    return GraspStart(entry, S_s, m_bar, employed, m_start, p_PO)


@dataclasses.dataclass
class GraspPlant:
    """The physics of a grasp diagram: the plant with the hand (at rest at
    the start motors) and the object, and the object's stand."""

    plant: object
    scene_graph: object
    hand: object
    instance: object
    body: object
    stand: ObjectSupport
    X_WP: RigidTransform
    X_WO: RigidTransform


def add_grasp_plant(builder, scenario: S5fhGraspScenario, start: GraspStart):
    """Adds the plant (hand welded at X_WP, at rest at start.m_start; the
    object at start.p_PO) and the stand (ObjectSupport on the object's
    state) to ``builder``, wired to each other: everything of run_grasp's
    diagram but the controllers and loggers. Returns the GraspPlant; the
    hand's actuation input is left for the caller."""
    spec = models.hand_spec(HAND_NAME)
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    X_WP = scenario.X_WP.GetDeterministicValue()
    hand = models.add_hand(plant, HAND_NAME, X_WP)
    for name, angle in zip(spec.joint_names, spec.S_m @ start.m_start, strict=True):
        plant.GetJointByName(name, hand).set_default_angle(angle)
    obj = scenario.object
    X_WO = X_WP @ RigidTransform(_object_rotation(obj), start.p_PO)
    instance = models.add_object(plant, obj.name, X_WO, scale=obj.scale)
    plant.Finalize()
    body = plant.GetBodyByName(obj.name, instance)
    stand = builder.AddNamedSystem(
        "stand",
        ObjectSupport(
            plant=plant,
            body_index=body.index(),
            release_time=scenario.support_release_time,
            hold_stiffness=scenario.support_stiffness,
            p_WO=X_WO.translation(),
        ),
    )
    builder.Connect(plant.get_state_output_port(instance), stand.get_input_port())
    builder.Connect(
        stand.get_output_port(), plant.get_applied_spatial_force_input_port()
    )
    return GraspPlant(plant, scene_graph, hand, instance, body, stand, X_WP, X_WO)


def run_grasp(
    scenario: S5fhGraspScenario,
    meshcat=None,
    log_period=0.01,
    *,
    record_actuation: bool = False,
) -> GraspRun:
    """Simulates one grasp of Table II and returns its metrics.

    Args:
        scenario: The grasp (validated here).
        meshcat: Optional Meshcat to record the run into.
        log_period: Sampling period of the logs (s).
        record_actuation: Also log the hand actuation the plant receives at
            every plant step (logs["actuation"]: times (k,) and u (k, 9) in
            the plant's actuation order, sampled at the plant's time step,
            a C++ VectorLogSink). Off by default; it changes no result.

    Raises:
        ValueError: for an invalid scenario, or an object that starts inside
            the hand.
    """
    validate(scenario)
    start = grasp_start(scenario)
    entry, S_s, m_bar = start.entry, start.S_s, start.m_bar
    employed, m_start, p_PO = start.employed, start.m_start, start.p_PO
    spec = models.hand_spec(HAND_NAME)

    # Plant: the hand welded at X_WP, at rest at m_start, the object and
    # its stand.
    builder = DiagramBuilder()
    physics = add_grasp_plant(builder, scenario, start)
    plant, scene_graph, hand = physics.plant, physics.scene_graph, physics.hand
    instance, body, X_WP = physics.instance, physics.body, physics.X_WP

    # Low level (servos, set-point ramp) and the synergy CLIK.
    # The servos run at the plant step: the C++ form of the same law.
    servo = S5fhLinearMotorServo.AddToBuilder(
        builder=builder, plant=plant, instance=hand
    )
    gains = scenario.clik
    weight_P = X_WP.rotation().inverse() @ (
        body.default_mass() * plant.gravity_field().gravity_vector()
    )
    clik = builder.AddNamedSystem(
        "s5fh_synergy_clik",
        S5fhSynergyClik(
            synergies_S_s=S_s,
            motor_mean=m_bar,
            x_d=np.asarray(entry.x_d),
            employed=employed,
            k=gains.k,
            alpha_c=gains.alpha_c,
            alpha_q=gains.alpha_q if scenario.law == "centroid_quality" else 0.0,
            period=gains.period,
            quality_period=gains.quality_period,
            current_thresholds=gains.threshold_fraction
            * motor_model.S5FH_CURRENT_LIMITS,
            object_weight=weight_P,
        ),
    )
    for port in ("motor_positions", "motor_currents"):
        builder.Connect(servo.GetOutputPort(port), clik.GetInputPort(port))
    references = clik.GetOutputPort("motor_references")
    if scenario.reference_rate > 0:
        ramp = builder.AddNamedSystem(
            "reference_ramp",
            ReferenceRamp(m_start, scenario.reference_rate, gains.period),
        )
        builder.Connect(references, ramp.GetInputPort("motor_references"))
        builder.Connect(clik.GetOutputPort("frozen"), ramp.GetInputPort("frozen"))
        references = ramp.get_output_port()
    builder.Connect(references, servo.GetInputPort("motor_references"))
    set_points = references

    # Logs: one SignalRecorder for the log_period signals (a system per
    # signal costs at every plant step).
    recorder = builder.AddNamedSystem("recorder", SignalRecorder(log_period))
    logs = {}
    for name, port in (
        ("sigma", clik.GetOutputPort("sigma")),
        ("frozen", clik.GetOutputPort("frozen")),
        ("quality", clik.GetOutputPort("quality")),
        ("motor_references", clik.GetOutputPort("motor_references")),
        ("motor_set_points", set_points),
        ("motor_positions", servo.GetOutputPort("motor_positions")),
        ("motor_currents", servo.GetOutputPort("motor_currents")),
        ("object_state", plant.get_state_output_port(instance)),
    ):
        recorder.record(builder, port, name)
    FingerForces(plant=plant, hand_instance=hand, spec=spec, object_body=body).record(
        recorder, builder
    )
    if record_actuation:
        _log(
            builder,
            servo.GetOutputPort("actuation"),
            "actuation",
            logs,
            scenario.plant_config.time_step,
        )

    visualizer = None
    if meshcat is not None:
        visualizer = replay.add_visualization(builder, scene_graph, plant, meshcat)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    if visualizer is not None:
        visualizer.StartRecording()
    t0 = time.perf_counter()
    simulator.AdvanceTo(scenario.duration)
    wall = time.perf_counter() - t0
    if visualizer is not None:
        visualizer.StopRecording()
        visualizer.PublishRecording()

    context = simulator.get_context()
    data = recorder.logs(context)
    for name, logger in logs.items():
        log = logger.FindLog(context)
        data[name] = (log.sample_times().copy(), log.data().T.copy())
    final = _FinalGrasp(
        plant=plant,
        plant_context=plant.GetMyContextFromRoot(context),
        hand=hand,
        body=body,
        X_WP=X_WP,
        weight_P=weight_P,
    )
    metrics = grasp_metrics(scenario, final, employed, S_s, m_bar, data)
    metrics["stand_position_in_palm_m"] = [float(v) for v in p_PO]
    metrics["real_time_factor"] = scenario.duration / wall
    return GraspRun(scenario, metrics, data, wall, hand_object_contacts(final))


def _check_start_clearance(scenario, m_start, p_PO):
    distances = HandObjectGeometry(scenario.object).distances(m_start, p_PO)
    inside = {name: d for name, d in distances.items() if d < 0.0}
    if inside:
        name, depth = min(inside.items(), key=lambda item: item[1])
        raise ValueError(
            f"object.position_in_palm {np.round(1e3 * p_PO, 1).tolist()} mm puts "
            f"the {scenario.object.name} {-1e3 * depth:.1f} mm inside the hand's "
            f"{name} at the start posture; move it out of the hand"
        )
