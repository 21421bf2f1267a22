"""One S5FH grasp run of Table II: the plant and stand (grasp_plant), servos,
set-point ramp, CLIK and logs.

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
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from drake_synergy import replay
from drake_synergy.experiments import scenario_files
from drake_synergy.experiments.ficuciello.grasp_plant import (
    add_grasp_plant,
    advance,
    grasp_start,
)
from drake_synergy.experiments.ficuciello.measurement import (
    _FinalGrasp,
    grasp_metrics,
    hand_object_contacts,
)
from drake_synergy.experiments.ficuciello.placement import (
    preshape_motors,
)
from drake_synergy.experiments.ficuciello.scenarios import (
    HAND_NAME,
    S5fhGraspScenario,
    validate,
)
from drake_synergy.hands import models
from drake_synergy.systems.monitors import FingerForces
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
    # Where it started (grasp_plant.GraspStart).
    start: object = None


def _log(builder, port, name, logs, period):
    logger = builder.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), period))
    builder.Connect(port, logger.get_input_port())
    logs[name] = logger


def ramp_rates(scenario, entry, S_s, m_bar, m_start):
    """The set-point ramp's rate per motor (rad/s): reference_rate for all
    ("uniform"), or scaled to each motor's travel from m_start to the
    pre-shape ("travel": the largest travel at reference_rate, the others
    proportionally, with a floor of 10 % so that no motor crawls), so that
    every motor arrives at about the same time and the thumb is not last."""
    if scenario.reference_rate_scaling != "travel":
        return scenario.reference_rate
    travel = np.abs(preshape_motors(entry, S_s, m_bar) - m_start)
    return scenario.reference_rate * np.maximum(travel / travel.max(), 0.1)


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
    # A start or build error (an object inside the hand, a depth range no
    # pose meets) names the scenario's file and name, as a field error does.
    with scenario_files.errors_from(scenario_files.origin_of(scenario)):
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
    ramped = scenario.reference_rate > 0
    weight_P = X_WP.rotation().inverse() @ (
        body.default_mass() * plant.gravity_field().gravity_vector()
    )
    # The scenario's clik: with the law's quality step (none for "centroid")
    # and set-point feedback only where a ramp gives set points.
    config = dataclasses.replace(
        gains,
        alpha_q=gains.alpha_q if scenario.law == "centroid_quality" else 0.0,
        set_point_feedback=ramped and gains.set_point_feedback,
    )
    clik = builder.AddNamedSystem(
        "s5fh_synergy_clik",
        S5fhSynergyClik(
            config,
            synergies_S_s=S_s,
            motor_mean=m_bar,
            x_d=np.asarray(entry.x_d),
            employed=employed,
            # The wrench of Table II's measure (w = 0): the controller
            # descends the V that is measured.
            object_weight=np.zeros(3),
            object_model=start.object if config.quality_contacts == "object" else None,
        ),
    )
    if physics.stand.HasInputPort("frozen"):
        builder.Connect(
            clik.GetOutputPort("frozen"), physics.stand.GetInputPort("frozen")
        )
    for port in ("motor_positions", "motor_currents"):
        builder.Connect(servo.GetOutputPort(port), clik.GetInputPort(port))
    references = clik.GetOutputPort("motor_references")
    if scenario.reference_rate > 0:
        ramp = builder.AddNamedSystem(
            "reference_ramp",
            ReferenceRamp(
                m_start, ramp_rates(scenario, entry, S_s, m_bar, m_start), gains.period
            ),
        )
        builder.Connect(references, ramp.GetInputPort("motor_references"))
        builder.Connect(clik.GetOutputPort("frozen"), ramp.GetInputPort("frozen"))
        references = ramp.get_output_port()
        if config.set_point_feedback:
            builder.Connect(references, clik.GetInputPort("motor_set_points"))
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
    on_release, held_at_release = None, []
    if scenario.hold == "references":

        def on_release(root_context):
            clik_context = clik.GetMyMutableContextFromRoot(root_context)
            frozen = clik.GetOutputPort("frozen").Eval(clik_context)
            held_at_release.extend(bool(f < 0.5) for f in frozen)
            clik.FreezeAllMotors(clik_context)

    release = advance(
        simulator,
        physics,
        scenario,
        frozen=clik.GetOutputPort("frozen"),
        on_release=on_release,
    )
    wall = time.perf_counter() - t0
    if visualizer is not None:
        visualizer.StopRecording()
        visualizer.PublishRecording()

    context = simulator.get_context()
    data = recorder.logs(context)
    for name, logger in logs.items():
        log = logger.FindLog(context)
        data[name] = (log.sample_times().copy(), log.data().T.copy())
    if held_at_release:
        data["held_at_release"] = held_at_release
    final = _FinalGrasp(
        plant=plant,
        plant_context=plant.GetMyContextFromRoot(context),
        hand=hand,
        body=body,
        X_WP=X_WP,
        weight_P=weight_P,
    )
    metrics = grasp_metrics(scenario, final, start, data, release["release_time_s"])
    metrics.update(release)
    metrics["stand_position_in_palm_m"] = [float(v) for v in p_PO]
    metrics["stand_rotation_in_palm"] = start.R_PO.tolist()
    metrics["preshape_depths_mm"] = {
        f: 1e3 * d for f, d in start.preshape_depths.items()
    }
    metrics["real_time_factor"] = release["simulated_s"] / wall
    return GraspRun(scenario, metrics, data, wall, hand_object_contacts(final), start)
