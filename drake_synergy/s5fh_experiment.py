"""Seed 001 §V: the S5FH grasps of Table II, as scenarios and runs.

For each grasp type the object starts on a stand (its gravity cancelled and
its position held softly), the hand pre-shapes towards the closest grasp of
the library and closes with (a) the centroid correction only or (b) the
centroid correction plus the force-closure quality gradient; motor currents
freeze the references; then the stand is removed and the object must stay
held for the rest of the run.
"""

import dataclasses
import time

import numpy as np
from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from drake_synergy import grasp, models, s5fh_control, s5fh_synergies
from drake_synergy.grasp_postures import GRASP_TYPES
from drake_synergy.systems.monitors import FingerContactForces
from drake_synergy.systems.object_support import ObjectSupport
from drake_synergy.systems.s5fh_motor_servo import S5fhMotorServo
from drake_synergy.systems.s5fh_synergy_clik import S5fhSynergyClik

LAWS = ("centroid", "centroid_quality")


@dataclasses.dataclass
class S5fhObject:
    """The grasped object and its start pose in the palm frame."""

    # One of models.OBJECT_NAMES.
    name: str = "cylinder"
    # Lengths scaled by this, mass by its cube (> 0).
    scale: float = 1.0
    # Object centre in the palm frame (m); empty: the library entry's.
    position_in_palm: list[float] = dataclasses.field(default_factory=list)
    # Object orientation in the palm frame, roll-pitch-yaw (deg).
    rpy_deg: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])


@dataclasses.dataclass
class ClikGains:
    """Gains of the synergy CLIK (seed 001 §IV)."""

    # Proportional gain k of K = k I (1/s); must satisfy 0 < k < 1/(T δ²).
    k: float = 3000.0
    # Step of the centroid correction, eq. (3) (m).
    alpha_c: float = 0.01
    # Step of the quality-gradient correction, eq. (8) (m, < 0 as in the
    # seed); used by the "centroid_quality" law only.
    alpha_q: float = -0.005
    # CLIK sample time T (s) and quality refresh period (s, a multiple of T).
    period: float = 1e-3
    quality_period: float = 0.02
    # Current thresholds as a fraction of each motor's current limit.
    threshold_fraction: float = 0.5


@dataclasses.dataclass
class S5fhGraspScenario:
    """One grasp of Table II."""

    # One of s5fh_synergies grasp types.
    grasp_type: str = "cylinder_five_finger"
    # "centroid" or "centroid_quality".
    law: str = "centroid"
    # The object (shape and size pick the library's pre-shape).
    object: S5fhObject = dataclasses.field(default_factory=S5fhObject)
    # Palm pose in world; the default faces the palm down, so an object that
    # is not held falls away from the hand.
    X_WP: Transform = dataclasses.field(
        default_factory=lambda: Transform(
            RigidTransform(RotationMatrix.MakeYRotation(np.pi), [0.0, 0.0, 0.3])
        )
    )
    # The simulation plant.
    plant_config: MultibodyPlantConfig = dataclasses.field(
        default_factory=lambda: MultibodyPlantConfig(
            time_step=1e-3, discrete_contact_approximation="sap"
        )
    )
    # CLIK gains.
    clik: ClikGains = dataclasses.field(default_factory=ClikGains)
    # The stand is removed at this time (s).
    support_release_time: float = 1.5
    # Stand stiffness (N/m).
    support_stiffness: float = 300.0
    # Simulated duration (s): the release plus 1 s of holding.
    duration: float = 2.5
    # Held: the object moves less than this (m) after the release.
    held_tolerance: float = 0.01


def scenario_names() -> list[str]:
    from drake_synergy.scenarios import _top_level_keys

    return _top_level_keys(_scenario_file())


def _scenario_file():
    return models.data_folder("diagrams") / "s5fh.scenarios.yaml"


def load_grasp_scenario(name: str, law: str | None = None) -> S5fhGraspScenario:
    if name not in scenario_names():
        raise ValueError(
            f"unknown S5FH scenario {name!r}; they are: {', '.join(scenario_names())}"
        )
    try:
        scenario = yaml_load_typed(
            schema=S5fhGraspScenario,
            filename=str(_scenario_file()),
            child_name=name,
            defaults=S5fhGraspScenario(),
        )
    except RuntimeError as error:
        raise ValueError(f"scenario {name!r}: {error}") from None
    if law is not None:
        scenario.law = law
    validate(scenario)
    return scenario


def validate(scenario: S5fhGraspScenario) -> None:
    def fail(field, allowed, got):
        raise ValueError(f"scenario field {field} must be {allowed}, got {got!r}")

    if scenario.grasp_type not in GRASP_TYPES:
        fail(
            "grasp_type",
            f"one of {list(GRASP_TYPES)}",
            scenario.grasp_type,
        )
    if scenario.law not in LAWS:
        fail("law", f"one of {list(LAWS)}", scenario.law)
    if scenario.object.name not in models.OBJECT_NAMES:
        fail("object.name", f"one of {list(models.OBJECT_NAMES)}", scenario.object.name)
    if not scenario.object.scale > 0:
        fail("object.scale", "> 0", scenario.object.scale)
    if len(scenario.object.position_in_palm) not in (0, 3):
        fail(
            "object.position_in_palm",
            "empty or 3 values (m)",
            scenario.object.position_in_palm,
        )
    gains = scenario.clik
    for field in ("k", "alpha_c", "period", "quality_period", "threshold_fraction"):
        if not getattr(gains, field) > 0:
            fail(f"clik.{field}", "> 0", getattr(gains, field))
    if not gains.alpha_q <= 0:
        fail("clik.alpha_q", "<= 0 (the seed's sign: descent of V)", gains.alpha_q)
    if not scenario.duration > 0:
        fail("duration", "> 0 (s)", scenario.duration)
    if not scenario.plant_config.time_step > 0:
        fail("plant_config.time_step", "> 0", scenario.plant_config.time_step)


def preshape_for(scenario: S5fhGraspScenario) -> dict:
    """The library entry closest to the scenario's grasp and object."""
    from drake_synergy.object_definitions import object_def

    spec = object_def(scenario.object.name)
    shape = {"sphere": "sphere", "cylinder": "cylinder_across", "box": "plate"}[
        spec.shape
    ]
    # The library's size is the centre-to-surface distance: a sphere's or
    # cylinder's radius, a box's half smallest edge (a plate's half thickness).
    size = (
        min(spec.size) / 2 if spec.shape == "box" else spec.size[0]
    ) * scenario.object.scale
    return s5fh_synergies.select_preshape(scenario.grasp_type, shape, size)


@dataclasses.dataclass
class GraspRun:
    scenario: S5fhGraspScenario
    metrics: dict
    logs: dict
    wall_time_s: float


def home_motors(S_s, m_bar) -> np.ndarray:
    """The motors of the synergy home posture: S_s sigma_0 + m̄ clipped to the
    motor range, sigma_0 = S_s^+ (0 - m̄) (the CLIK's default start)."""
    lower, upper = s5fh_control.motor_range(models.hand_spec("schunk_s5fh"))
    sigma0 = s5fh_control.default_sigma0(S_s, m_bar)
    return np.clip(S_s @ sigma0 + m_bar, lower, upper)


def _log(builder, port, name, logs, period=0.01):
    logger = builder.AddNamedSystem(f"log_{name}", VectorLogSink(port.size(), period))
    builder.Connect(port, logger.get_input_port())
    logs[name] = logger


def run_grasp(scenario: S5fhGraspScenario, meshcat=None) -> GraspRun:
    """Simulates one grasp of Table II and returns its metrics."""
    validate(scenario)
    entry = preshape_for(scenario)
    S_s, m_bar, _ = s5fh_synergies.load_s5fh_synergies()
    spec = models.hand_spec("schunk_s5fh")
    employed = [finger in entry.fingers for finger in spec.fingers]

    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    X_WP = scenario.X_WP.GetDeterministicValue()
    hand = models.add_hand(plant, "schunk_s5fh", X_WP)
    # The hand starts at rest at the CLIK's first reference, the home posture
    # of the synergy subspace: m = 0 itself lies outside it (m̄ is far from
    # 0), and a step from m = 0 to that reference would saturate the motors
    # and trip every current threshold at the first tick.
    m_start = home_motors(S_s, m_bar)
    for name, angle in zip(spec.joint_names, spec.S_m @ m_start, strict=True):
        plant.GetJointByName(name, hand).set_default_angle(angle)
    obj = scenario.object
    p_PO = obj.position_in_palm or list(entry.position_in_palm)
    X_PO = RigidTransform(RollPitchYaw(np.radians(obj.rpy_deg)), np.asarray(p_PO))
    X_WO = X_WP @ X_PO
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
    builder.Connect(
        plant.get_state_output_port(instance), stand.GetInputPort("object_state")
    )
    builder.Connect(
        stand.GetOutputPort("spatial_forces"),
        plant.get_applied_spatial_force_input_port(),
    )
    servo = S5fhMotorServo.AddToBuilder(builder=builder, plant=plant, instance=hand)
    gains = scenario.clik
    weight_P = X_WP.rotation().inverse() @ (
        body.default_mass() * plant.gravity_field().gravity_vector()
    )
    clik = S5fhSynergyClik.AddToBuilder(
        builder=builder,
        servo=servo,
        synergies_S_s=S_s,
        motor_mean=m_bar,
        x_d=np.asarray(entry.x_d),
        employed=employed,
        k=gains.k,
        alpha_c=gains.alpha_c,
        alpha_q=gains.alpha_q if scenario.law == "centroid_quality" else 0.0,
        period=gains.period,
        quality_period=gains.quality_period,
        current_thresholds=gains.threshold_fraction * s5fh_control.S5FH_CURRENT_LIMITS,
        object_weight=weight_P,
    )
    logs = {}
    _log(builder, clik.GetOutputPort("sigma"), "sigma", logs)
    _log(builder, clik.GetOutputPort("frozen"), "frozen", logs)
    _log(builder, servo.GetOutputPort("motor_positions"), "motor_positions", logs)
    _log(builder, plant.get_state_output_port(instance), "object_state", logs)
    contacts = builder.AddNamedSystem(
        "finger_contact_forces",
        FingerContactForces(
            plant=plant, hand_instance=hand, spec=spec, object_body=body
        ),
    )
    builder.Connect(plant.get_contact_results_output_port(), contacts.get_input_port())
    _log(builder, contacts.get_output_port(), "finger_forces", logs)
    visualizer = None
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
        from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams

        visualizer = MeshcatVisualizer.AddToBuilder(
            builder,
            scene_graph,
            meshcat,
            MeshcatVisualizerParams(role=Role.kIllustration),
        )
        ContactVisualizer.AddToBuilder(
            builder, plant, meshcat, ContactVisualizerParams(newtons_per_meter=100.0)
        )
    diagram = builder.Build()
    simulator = Simulator(diagram)
    if visualizer is not None:
        visualizer.StartRecording()
    start = time.perf_counter()
    simulator.AdvanceTo(scenario.duration)
    wall = time.perf_counter() - start
    if visualizer is not None:
        visualizer.StopRecording()
        visualizer.PublishRecording()
    context = simulator.get_context()
    plant_context = plant.GetMyContextFromRoot(context)
    data = {}
    for name, logger in logs.items():
        log = logger.FindLog(context)
        data[name] = (log.sample_times().copy(), log.data().T.copy())
    metrics = grasp_metrics(
        scenario, plant, plant_context, hand, body, spec, employed, S_s, weight_P, data
    )
    metrics["real_time_factor"] = scenario.duration / wall
    return GraspRun(scenario, metrics, data, wall)


def _finger_contacts(plant, plant_context, hand, body, spec):
    """{finger index: mean contact point (world)} of the hand-object contacts."""
    from drake_synergy.systems.monitors import finger_of_body

    results = plant.get_contact_results_output_port().Eval(plant_context)
    points = {}
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        a, b = info.bodyA_index(), info.bodyB_index()
        other = b if a == body.index() else a if b == body.index() else None
        if other is None:
            continue
        finger = finger_of_body(plant.get_body(other).name(), spec)
        if finger is not None:
            points.setdefault(finger, []).append(info.contact_point())
    return {f: np.mean(p, axis=0) for f, p in points.items()}


def grasp_metrics(
    scenario, plant, plant_context, hand, body, spec, employed, S_s, weight_P, data
) -> dict:
    """Table II's columns for one finished run (palm frame, SI)."""
    times, state = data["object_state"]
    after = times >= scenario.support_release_time
    p = state[:, 4:7]
    i0 = int(np.argmax(after)) if after.any() else len(times) - 1
    displacement = float(np.linalg.norm(p[i0:] - p[i0], axis=1).max())
    _, forces = data["finger_forces"]
    touching = int((forces[-1] > 0.05).sum())
    held = displacement < scenario.held_tolerance and touching >= 2
    # V* of the final grasp: the quality index of the controller's model
    # (employed fingertips as contacts) at the measured final motors.
    _, motors = data["motor_positions"]
    kin = s5fh_control.S5fhKinematics(spec)
    sigma = np.linalg.lstsq(
        S_s, motors[-1] - s5fh_synergies.load_s5fh_synergies()[1], rcond=None
    )[0]
    model = s5fh_control.GraspQualityModel(object_weight=tuple(weight_P))
    quality = s5fh_control.synergy_quality(
        sigma,
        kinematics=kin,
        S_s=S_s,
        motor_mean=s5fh_synergies.load_s5fh_synergies()[1],
        employed=employed,
        model=model,
    )
    contacts = _finger_contacts(plant, plant_context, hand, body, spec)
    X_WO = plant.EvalBodyPoseInWorld(plant_context, body)
    area = None
    if scenario.grasp_type == "tripodal":
        pts = [contacts[f] for f in (0, 1, 2) if f in contacts]
        area = grasp.contact_polygon_area(np.array(pts)) if len(pts) == 3 else 0.0
    line_distance = None
    if scenario.grasp_type == "bipodal" and 0 in contacts and 1 in contacts:
        line_distance = float(
            grasp.distance_point_to_line(X_WO.translation(), contacts[0], contacts[1])
        )
    return {
        "grasp": scenario.grasp_type,
        "law": scenario.law,
        "v_star": float(quality.v_star) if np.isfinite(quality.v_star) else None,
        "feasible": bool(quality.feasible),
        "held": bool(held),
        "max_object_displacement_m": displacement,
        "fingers_in_contact": sorted(spec.fingers[f] for f in contacts),
        "contact_polygon_area_m2": area,
        "center_to_thumb_index_line_m": line_distance,
        "final_sigma": data["sigma"][1][-1].tolist(),
    }
