"""The S5FH grasps of Table II of F. Ficuciello, G. Palli, C. Melchiorri and
B. Siciliano, "Synergy-based Control of Underactuated Anthropomorphic
Hands" (IEEE Trans. Industrial Informatics), §V, as scenarios and runs.

For each grasp type the hand (palm facing down) starts open, m = 0 as in
§IV-A, and the object waits on a stand (its gravity cancelled, its position
held by a spring). The synergy CLIK drives the hand towards the library
pre-shape x_d of the grasp (§IV) with (a) the centroid correction of
eq. (3) only, law "centroid", or (b) the centroid correction plus the
force-closure gradient of eqs. (5)-(8), law "centroid_quality"; motor
currents over their thresholds freeze the references (§IV-C); then the
stand is removed and the object must stay held.

Between the CLIK and the motor servos a set-point ramp (systems.ReferenceRamp)
moves each motor at a bounded rate: the CLIK's first reference, the home
posture of the synergy subspace, is 3.1 rad of thumb flexion away from the
open hand (m̄ is far from m = 0), and a step there would saturate the
motors and trip every current threshold at the first tick. The ramp holds a
motor's set point once the CLIK freezes it, so the applied reference is the
one frozen.

The stand position follows one rule for every grasp (``stand_position``):
the pre-shape's employed fingertips sink a few millimetres into the object,
its thumb tip touches it. Table II's quality index V* of the final grasp is
evaluated at the actual contacts (``contact_quality``): the hand-object
contact points and normals of the simulation, their Jacobians at the final
posture, the soft-synergy internal forces through S_m S_s and the object's
weight, with the controller's quality parameters. The controller's own
model (the employed fingertips as contacts, normals towards their centroid,
``fingertip_model_quality``) is reported beside it.
"""

import dataclasses
import time

import numpy as np
import scipy.optimize
from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_load_typed
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import VectorLogSink

from drake_synergy import replay
from drake_synergy.experiments.salvietti.scenarios import top_level_keys
from drake_synergy.grasp import grasp_matrix, quality_index, shape_measures
from drake_synergy.hands import models
from drake_synergy.hands.hand_definitions import TIP_RADII
from drake_synergy.hands.object_definitions import object_def
from drake_synergy.s5fh import grasp_library, grasp_quality, motor_model, synergy_clik
from drake_synergy.synergies.grasp_postures import GRASP_TYPES
from drake_synergy.systems.monitors import FingerForces, finger_of_body
from drake_synergy.systems.object_support import ObjectSupport
from drake_synergy.systems.recorder import SignalRecorder
from drake_synergy.systems.reference_ramp import ReferenceRamp
from drake_synergy.systems.s5fh_motor_servo import S5fhLinearMotorServo
from drake_synergy.systems.s5fh_synergy_clik import S5fhSynergyClik

HAND_NAME = "schunk_s5fh"
LAWS = ("centroid", "centroid_quality")
HAND_STARTS = ("open", "synergy_home")
# The library's shape of each object shape (s5fh_synergies shape names); a
# cylinder is "cylinder_normal" when its axis is closer to the palm normal
# than to the palm plane, else "cylinder_across".
_LIBRARY_SHAPES = {"sphere": "sphere", "box": "plate"}
# A finger touches the object when its contact force exceeds this (N).
_TOUCH_FORCE = 0.05
# The stand position keeps the object this far from the hand's start
# posture (m).
START_CLEARANCE = 0.005
# Radius of the S5FH's fingertip spheres (m, urdf/schunk_s5fh), centred at
# the <finger>_tip frames.
TIP_RADIUS = TIP_RADII["schunk_s5fh"]
# Point pairs of one hand body closer than this (m) are one contact.
CONTACT_MERGE_DISTANCE = 0.005
# Weight of the thumb's depth in stand_position, relative to the fingers'.
THUMB_PLACEMENT_WEIGHT = 10.0
# Weight of the pull towards the fingertips' centroid in stand_position
# (per metre of depth error): 1 cm of pull weighs like 0.1 mm of depth.
PLACEMENT_REGULARISATION = 0.01
# Newton steps of the final V* solves (converged: ~10-30 are needed).
_QUALITY_ITERATIONS = 200
# Bisection of the stand position: search length (m) and steps (2^-40 of it).
_PLACEMENT_RANGE = 0.15
_PLACEMENT_STEPS = 40


@dataclasses.dataclass
class S5fhObject:
    """The grasped object and its start pose in the palm frame."""

    # One of models.OBJECT_NAMES.
    name: str = "cylinder"
    # Lengths scaled by this, mass by its cube (> 0).
    scale: float = 1.0
    # Object centre in the palm frame (m); empty: stand_position's rule.
    position_in_palm: list[float] = dataclasses.field(default_factory=list)
    # Added to that position (m, palm frame): a perturbed trial.
    position_offset: list[float] = dataclasses.field(
        default_factory=lambda: [0.0, 0.0, 0.0]
    )
    # Object orientation in the palm frame, roll-pitch-yaw (deg).
    rpy_deg: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    # The placement rule's depths of the pre-shape's fingertips in the
    # object (m, see stand_position): the fingers' and the thumb's.
    preshape_depth: float = 0.005
    thumb_depth: float = 0.0


@dataclasses.dataclass
class ClikGains:
    """Gains of the synergy CLIK (§IV)."""

    # Proportional gain k of K = k I; must satisfy 0 < k < 1/(T δ²).
    k: float = 3000.0
    # Step of the centroid correction, eq. (3) (m).
    alpha_c: float = 0.01
    # Step of the quality-gradient correction, eq. (8) (m, <= 0 as in the
    # seed); used by the "centroid_quality" law only.
    alpha_q: float = -0.005
    # CLIK sample time T (s) and quality refresh period (s, a multiple of T).
    period: float = 1e-3
    quality_period: float = 0.02
    # Current thresholds c_d as a fraction of each motor's current limit.
    threshold_fraction: float = 0.5


@dataclasses.dataclass
class S5fhGraspScenario:
    """One grasp of Table II."""

    # One of grasp_postures.GRASP_TYPES.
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
    # The simulation plant (SAP: the hand's coupled joints need it).
    plant_config: MultibodyPlantConfig = dataclasses.field(
        default_factory=lambda: MultibodyPlantConfig(
            time_step=1e-3, discrete_contact_approximation="sap"
        )
    )
    # CLIK gains.
    clik: ClikGains = dataclasses.field(default_factory=ClikGains)
    # Start posture: "open" (m = 0, §IV-A) or "synergy_home" (the CLIK's
    # first reference, S_s sigma_0 + m̄ clipped to the motor range).
    hand_start: str = "open"
    # Set-point ramp in front of the motor servos (rad/s per motor; 0: the
    # CLIK's references go straight to the servos).
    reference_rate: float = 3.0
    # The stand is removed at this time (s).
    support_release_time: float = 1.5
    # Stand stiffness (N/m).
    support_stiffness: float = 300.0
    # Simulated duration (s): the release plus 1 s of holding.
    duration: float = 2.5
    # Held: the object moves less than this (m) after the release.
    held_tolerance: float = 0.01


def _scenario_file():
    return models.data_folder("diagrams") / "s5fh.scenarios.yaml"


def scenario_names() -> list[str]:
    """The named grasps of diagrams/s5fh.scenarios.yaml, in file order (keys
    starting with "_" hold shared settings, not scenarios)."""
    return [n for n in top_level_keys(_scenario_file()) if not n.startswith("_")]


def load_grasp_scenario(name: str, law: str | None = None) -> S5fhGraspScenario:
    """The named scenario, with ``law`` (one of LAWS) if given, validated."""
    names = scenario_names()
    if name not in names:
        raise ValueError(
            f"unknown S5FH grasp scenario {name!r}; they are: {', '.join(names)}"
        )
    if law is not None and law not in LAWS:
        raise ValueError(f"law must be one of {list(LAWS)}, got {law!r}")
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
    """Raises ValueError naming the first field out of its range."""

    def fail(field, allowed, got):
        raise ValueError(f"scenario field {field} must be {allowed}, got {got!r}")

    if scenario.grasp_type not in GRASP_TYPES:
        fail("grasp_type", f"one of {list(GRASP_TYPES)}", scenario.grasp_type)
    if scenario.law not in LAWS:
        fail("law", f"one of {list(LAWS)}", scenario.law)
    if scenario.hand_start not in HAND_STARTS:
        fail("hand_start", f"one of {list(HAND_STARTS)}", scenario.hand_start)
    obj = scenario.object
    if obj.name not in models.OBJECT_NAMES:
        fail("object.name", f"one of {list(models.OBJECT_NAMES)}", obj.name)
    if not obj.scale > 0:
        fail("object.scale", "> 0", obj.scale)
    if len(obj.position_in_palm) not in (0, 3):
        fail("object.position_in_palm", "empty or 3 values (m)", obj.position_in_palm)
    if len(obj.position_offset) != 3:
        fail("object.position_offset", "3 values (m)", obj.position_offset)
    if len(obj.rpy_deg) != 3:
        fail("object.rpy_deg", "3 angles (deg)", obj.rpy_deg)
    for field in ("preshape_depth", "thumb_depth"):
        if not -TIP_RADIUS < getattr(obj, field) < TIP_RADIUS:
            limits = f"in (-{TIP_RADIUS}, {TIP_RADIUS}) m"
            fail(f"object.{field}", limits, getattr(obj, field))
    gains = scenario.clik
    for field in ("k", "alpha_c", "period", "quality_period", "threshold_fraction"):
        if not getattr(gains, field) > 0:
            fail(f"clik.{field}", "> 0", getattr(gains, field))
    if not gains.alpha_q <= 0:
        fail("clik.alpha_q", "<= 0 (the paper's sign: descent of V)", gains.alpha_q)
    if not gains.threshold_fraction <= 1:
        fail(
            "clik.threshold_fraction",
            "<= 1 (of the current limit)",
            gains.threshold_fraction,
        )
    if not scenario.reference_rate >= 0:
        fail("reference_rate", ">= 0 (rad/s)", scenario.reference_rate)
    if not scenario.support_stiffness >= 0:
        fail("support_stiffness", ">= 0 (N/m)", scenario.support_stiffness)
    if not 0 <= scenario.support_release_time < scenario.duration:
        fail(
            "support_release_time",
            f"in [0, duration = {scenario.duration}) s",
            scenario.support_release_time,
        )
    if not scenario.held_tolerance > 0:
        fail("held_tolerance", "> 0 (m)", scenario.held_tolerance)
    if not scenario.plant_config.time_step > 0:
        fail("plant_config.time_step", "> 0", scenario.plant_config.time_step)


def preshape_for(scenario: S5fhGraspScenario) -> grasp_library.PreshapeEntry:
    """The library entry closest to the scenario's grasp and object: same
    grasp type, same shape, nearest centre-to-surface distance (a sphere's or
    cylinder's radius, a box's half smallest edge: a plate's half
    thickness)."""
    spec = object_def(scenario.object.name)
    size = min(spec.size) / 2 if spec.shape == "box" else spec.size[0]
    if spec.shape == "cylinder":
        along_normal = abs(_symmetry_axis(scenario.object)[2]) > np.sqrt(0.5)
        shape = "cylinder_normal" if along_normal else "cylinder_across"
    else:
        shape = _LIBRARY_SHAPES[spec.shape]
    return grasp_library.select_preshape(
        scenario.grasp_type, shape, size * scenario.object.scale
    )


def _symmetry_axis(obj: S5fhObject) -> np.ndarray:
    """A cylinder's axis (its frame's z) in the palm frame."""
    return _object_rotation(obj).col(2)


def _motor_range():
    return motor_model.motor_range(models.hand_spec(HAND_NAME))


def home_motors(S_s, m_bar) -> np.ndarray:
    """The CLIK's first reference, the home posture of the synergy subspace:
    S_s sigma_0 + m̄ clipped to the motor range, sigma_0 = S_s^+ (0 - m̄)."""
    lower, upper = _motor_range()
    sigma0 = synergy_clik.default_sigma0(S_s, m_bar)
    return np.clip(S_s @ sigma0 + m_bar, lower, upper)


def preshape_motors(entry: grasp_library.PreshapeEntry, S_s, m_bar) -> np.ndarray:
    """The motors of the pre-shape x_d: S_s sigma + m̄ clipped to the range."""
    lower, upper = _motor_range()
    return np.clip(S_s @ np.asarray(entry.sigma) + m_bar, lower, upper)


def start_motors(scenario: S5fhGraspScenario, S_s, m_bar) -> np.ndarray:
    """The hand's motors at t = 0 (9,), rad."""
    if scenario.hand_start == "synergy_home":
        return home_motors(S_s, m_bar)
    return np.zeros(S_s.shape[0])


def _object_rotation(obj: S5fhObject) -> RotationMatrix:
    return RotationMatrix(RollPitchYaw(np.radians(obj.rpy_deg)))


class HandObjectGeometry:
    """Signed distances between the S5FH and an object, for posing both.

    A private plant and SceneGraph (palm at the origin, so world = palm
    frame), used only as a geometry calculator.

    Args:
        obj: The object (name, scale, orientation).
    """

    def __init__(self, obj: S5fhObject):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlant(
            MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap"),
            builder,
        )
        self._hand = models.add_hand(plant, HAND_NAME)
        instance = models.add_object(plant, obj.name, scale=obj.scale)
        plant.Finalize()
        self._plant = plant
        self._scene_graph = scene_graph
        self._body = plant.GetBodyByName(obj.name, instance)
        self._R_PO = _object_rotation(obj)
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._sg_context = scene_graph.GetMyContextFromRoot(self._context)
        self._spec = models.hand_spec(HAND_NAME)

    def distances(self, m, p_PO, max_distance=0.2) -> dict[str, float]:
        """{hand body name: signed distance to the object (m)} with the hand
        at q = S_m m and the object centre at p_PO (bodies farther than
        ``max_distance`` are left out)."""
        plant, context = self._plant, self._plant_context
        for name, angle in zip(self._spec.joint_names, self._spec.S_m @ m, strict=True):
            plant.GetJointByName(name, self._hand).set_angle(context, angle)
        plant.SetFreeBodyPose(
            context, self._body, RigidTransform(self._R_PO, np.asarray(p_PO))
        )
        query = self._scene_graph.get_query_output_port().Eval(self._sg_context)
        inspector = query.inspector()
        distances = {}
        for pair in query.ComputeSignedDistancePairwiseClosestPoints(max_distance):
            a, b = (
                plant.GetBodyFromFrameId(inspector.GetFrameId(i))
                for i in (pair.id_A, pair.id_B)
            )
            if self._body not in (a, b):
                continue
            other = (b if a == self._body else a).name()
            distances[other] = min(distances.get(other, np.inf), pair.distance)
        return distances


def object_signed_distance(obj: S5fhObject, p_PO, points) -> np.ndarray:
    """Signed distances (m) from points (n, 3) to the surface of the object
    with its centre at p_PO (palm frame): > 0 outside, < 0 inside."""
    spec = object_def(obj.name)
    size = np.asarray(spec.size) * obj.scale
    q = (np.asarray(points, dtype=float) - p_PO) @ _object_rotation(obj).matrix()
    if spec.shape == "sphere":
        return np.linalg.norm(q, axis=1) - size[0]
    if spec.shape == "cylinder":
        excess = np.stack(
            [np.linalg.norm(q[:, :2], axis=1) - size[0], np.abs(q[:, 2]) - size[1] / 2],
            axis=1,
        )
    else:
        excess = np.abs(q) - size / 2
    outside = np.linalg.norm(np.maximum(excess, 0.0), axis=1)
    return outside + np.minimum(excess.max(axis=1), 0.0)


def stand_position(scenario: S5fhGraspScenario, entry=None) -> np.ndarray:
    """Where the stand holds the object centre (palm frame, m): the rule.

    The pre-shape should close on the object: the object, in its scenario
    orientation, is centred at the weighted least-squares point where each
    employed fingertip of x_d (a sphere of TIP_RADIUS) sinks
    ``object.preshape_depth`` into it and the thumb's tip
    ``object.thumb_depth``. The thumb's depth weighs THUMB_PLACEMENT_WEIGHT
    times a finger's: the synergies barely move the thumb (its flexion is
    near its limit in every pre-shape of the library) and it is the only
    digit that opposes the fingers, so the object must meet it. Where the
    depths leave the centre free (two fingertips on a sphere, along a
    cylinder's axis, in a plate's plane) it is pulled weakly
    (PLACEMENT_REGULARISATION) towards the employed fingertips' centroid.
    An object that then comes closer than START_CLEARANCE to the hand in its
    start posture is moved away from the palm, along the palm normal, to
    that clearance.

    Args:
        scenario: The grasp.
        entry: Its pre-shape (default preshape_for(scenario)).

    Returns:
        p_PO (3,), m.
    """
    entry = entry if entry is not None else preshape_for(scenario)
    spec = models.hand_spec(HAND_NAME)
    obj = scenario.object
    rows = [spec.finger_index(f) for f in entry.fingers]
    tips = np.asarray(entry.x_d).reshape(-1, 3)[rows]
    centroid = tips.mean(axis=0)
    thumb = np.array([f == "thumb" for f in entry.fingers])
    target = TIP_RADIUS - np.where(thumb, obj.thumb_depth, obj.preshape_depth)
    weights = np.where(thumb, THUMB_PLACEMENT_WEIGHT, 1.0)

    def residuals(p):
        depth_error = weights * (object_signed_distance(obj, p, tips) - target)
        return np.concatenate([depth_error, PLACEMENT_REGULARISATION * (p - centroid)])

    p = scipy.optimize.least_squares(residuals, centroid, xtol=1e-12).x
    S_s, m_bar, _ = grasp_library.load_s5fh_synergies()
    m_start = start_motors(scenario, S_s, m_bar)
    geometry = HandObjectGeometry(obj)

    def start_gap(p):
        return min(geometry.distances(m_start, p).values(), default=np.inf)

    if start_gap(p) < START_CLEARANCE:
        near, far = 0.0, _PLACEMENT_RANGE
        for _ in range(_PLACEMENT_STEPS):
            middle = 0.5 * (near + far)
            if start_gap(p + [0.0, 0.0, middle]) < START_CLEARANCE:
                near = middle
            else:
                far = middle
        p = p + [0.0, 0.0, far]
    return p


def object_start_position(scenario, entry=None) -> np.ndarray:
    """The object's start centre in the palm frame (m): the scenario's
    position_in_palm, else stand_position's rule, plus position_offset."""
    obj = scenario.object
    if obj.position_in_palm:
        p = np.asarray(obj.position_in_palm, dtype=float)
    else:
        p = stand_position(scenario, entry)
    return p + np.asarray(obj.position_offset, dtype=float)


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


@dataclasses.dataclass
class _FinalGrasp:
    """The simulation's plant and context at the end of a run."""

    plant: object
    plant_context: object
    hand: object
    body: object
    X_WP: RigidTransform
    weight_P: np.ndarray


@dataclasses.dataclass(frozen=True)
class GraspContact:
    """One hand-object contact, palm frame."""

    # The hand body and its finger index (spec.fingers; None for the palm).
    body: str
    finger: int | None
    # Contact point (m), unit normal into the object, and the force the hand
    # applies to the object (N).
    point: np.ndarray
    normal: np.ndarray
    force: np.ndarray
    # Translational Jacobian of the hand point at the contact w.r.t. the
    # hand's joint velocities (3, 20), spec.joint_names order.
    jacobian: np.ndarray


def hand_object_contacts(final: _FinalGrasp) -> list[GraspContact]:
    """The hand-object contacts in the final state, one hard-finger contact
    per patch: the point pairs of one hand body closer than
    CONTACT_MERGE_DISTANCE (a fingertip's capsule end and tip sphere touch
    at nearly the same place) merge into one, at their normal-force-weighted
    mean point and normal, carrying their summed force."""
    plant, context, body = final.plant, final.plant_context, final.body
    results = plant.get_contact_results_output_port().Eval(context)
    hand_bodies = set(plant.GetBodyIndices(final.hand))
    pairs = {}  # hand body index -> [(p_WC, n_W, f_W)]
    for i in range(results.num_point_pair_contacts()):
        info = results.point_pair_contact_info(i)
        a, b = info.bodyA_index(), info.bodyB_index()
        if body.index() not in (a, b):
            continue
        other = b if a == body.index() else a
        if other not in hand_bodies:
            continue
        # nhat_BA_W points from B into A: into the object when it is A;
        # contact_force is the force on B.
        sign = 1.0 if a == body.index() else -1.0
        pairs.setdefault(other, []).append(
            (
                info.contact_point(),
                sign * info.point_pair().nhat_BA_W,
                -sign * info.contact_force(),
            )
        )
    contacts = []
    for index, body_pairs in pairs.items():
        for patch in _patches(body_pairs):
            contacts.append(_merged_contact(final, plant.get_body(index), patch))
    return contacts


def _patches(pairs):
    """Greedy clusters of (point, normal, force) closer than
    CONTACT_MERGE_DISTANCE to their cluster's first point."""
    patches = []
    for pair in pairs:
        for patch in patches:
            if np.linalg.norm(pair[0] - patch[0][0]) < CONTACT_MERGE_DISTANCE:
                patch.append(pair)
                break
        else:
            patches.append([pair])
    return patches


def _merged_contact(final, hand_body, patch) -> GraspContact:
    plant, context = final.plant, final.plant_context
    spec = models.hand_spec(HAND_NAME)
    points = np.array([p for p, _, _ in patch])
    normals = np.array([n for _, n, _ in patch])
    forces = np.array([f for _, _, f in patch])
    weights = np.maximum(np.einsum("ij,ij->i", forces, normals), 0.0) + 1e-12
    p_WC = weights @ points / weights.sum()
    n_W = weights @ normals
    n_W /= np.linalg.norm(n_W)
    p_BC = plant.EvalBodyPoseInWorld(context, hand_body).inverse() @ p_WC
    J_W = plant.CalcJacobianTranslationalVelocity(
        context,
        JacobianWrtVariable.kV,
        hand_body.body_frame(),
        p_BC,
        plant.world_frame(),
        plant.world_frame(),
    )
    columns = [
        plant.GetJointByName(n, final.hand).velocity_start() for n in spec.joint_names
    ]
    R_PW = final.X_WP.rotation().inverse()
    return GraspContact(
        body=hand_body.name(),
        finger=finger_of_body(hand_body.name(), spec),
        point=final.X_WP.inverse() @ p_WC,
        normal=R_PW @ n_W,
        force=R_PW @ forces.sum(axis=0),
        jacobian=R_PW.matrix() @ J_W[:, columns],
    )


def contact_quality(
    contacts: list[GraspContact], center, weight, S, model=None
) -> quality_index.ForceClosureQuality | None:
    """V* of eq. (4) at the actual contacts (palm frame).

    G of the contact points about the object's centre of mass, E the
    soft-synergy internal forces of the contact Jacobians through the
    synergies S (grasp_quality.synergy_internal_force_basis), w = [weight; 0],
    and the friction, force bounds and margin of ``model`` (the controller's
    grasp_quality.GraspQualityModel).

    Args:
        contacts: The hand-object contacts.
        center: Object centre of mass (3,), m.
        weight: Object weight (3,), N.
        S: Joint synergies S_m S_s (20, n_s).
        model: Quality parameters (default GraspQualityModel()).

    Returns:
        The ForceClosureQuality, or None with fewer than two contacts.
    """
    if len(contacts) < 2:
        return None
    points = np.array([c.point for c in contacts])
    normals = np.array([c.normal for c in contacts])
    J = np.vstack([c.jacobian for c in contacts])
    return _quality(points, center, normals, J, S, weight, model)


def fingertip_model_quality(m, employed, S_s, weight, model=None):
    """V* of the controller's model at motors m (the ForceClosureQuality):
    the employed fingertips as contacts, normals towards their centroid, the
    object centred there (grasp_quality.synergy_quality's conventions), at
    the measured posture q = S_m m instead of a synergy posture."""
    employed = np.asarray(employed, dtype=bool)
    kinematics = synergy_clik.S5fhKinematics(models.hand_spec(HAND_NAME))
    kinematics.set_motors(m)
    points = kinematics.tips()[employed].copy()
    J = kinematics.joint_jacobian()[np.repeat(employed, 3)].copy()
    center = points.mean(axis=0)
    normals = grasp_matrix.default_normals(points, center)
    return _quality(points, center, normals, J, kinematics.S_m @ S_s, weight, model)


def _quality(points, center, normals, J, S, weight, model):
    model = model if model is not None else grasp_quality.GraspQualityModel()
    G = grasp_matrix.grasp_matrix(points, center)
    E = grasp_quality.synergy_internal_force_basis(
        G, J, S, model.contact_stiffness, model.joint_stiffness
    )
    return quality_index.force_closure_quality(
        G,
        E,
        normals,
        np.concatenate([np.asarray(weight, dtype=float), np.zeros(3)]),
        mu=model.mu,
        f_min=model.f_min,
        f_max=model.f_max,
        k=model.margin,
        tol=model.tol,
        max_iter=_QUALITY_ITERATIONS,
    )


def _finite(value):
    return float(value) if value is not None and np.isfinite(value) else None


def grasp_metrics(scenario, final: _FinalGrasp, employed, S_s, m_bar, data) -> dict:
    """Table II's columns for one finished run (SI units, palm frame).

    * held: after the release the object moves less than held_tolerance and
      at least two fingers touch it at the end;
    * v_star: V* at the actual contacts that press on the object with a
      normal force over _TOUCH_FORCE (contact_quality), None with fewer than
      two; v_star_model: the controller's fingertip model at
      the final measured motors;
    * contact_polygon_area_m2 (tripodal): the triangle of the thumb, index
      and middle contacts (each finger's mean contact point; 0 if one of
      them does not touch);
    * center_to_thumb_index_line_m (bipodal): distance from the object's
      centre to the line through the thumb and index contacts.
    """
    spec = models.hand_spec(HAND_NAME)
    times, state = data["object_state"]
    p_WO = state[:, 4:7]
    release = min(
        int(np.searchsorted(times, scenario.support_release_time)), len(times) - 1
    )
    displacement = float(np.linalg.norm(p_WO[release:] - p_WO[release], axis=1).max())
    _, forces = data["finger_forces"]
    touching = int((forces[-1] > _TOUCH_FORCE).sum())
    held = displacement < scenario.held_tolerance and touching >= 2

    plant, context = final.plant, final.plant_context
    X_WO = plant.EvalBodyPoseInWorld(context, final.body)
    p_WBcm = X_WO @ final.body.default_spatial_inertia().get_com()
    center_P = final.X_WP.inverse() @ p_WBcm
    # The grasp's contacts: those that press on the object (a grazing pair
    # with no force is no contact of the grasp).
    contacts = [
        c for c in hand_object_contacts(final) if c.force @ c.normal > _TOUCH_FORCE
    ]
    quality = contact_quality(contacts, center_P, final.weight_P, spec.S_m @ S_s)
    _, motors = data["motor_positions"]
    model_quality = fingertip_model_quality(motors[-1], employed, S_s, final.weight_P)

    finger_points = {}
    for contact in contacts:
        if contact.finger is not None:
            finger_points.setdefault(contact.finger, []).append(contact.point)
    finger_points = {f: np.mean(p, axis=0) for f, p in finger_points.items()}
    area = None
    if scenario.grasp_type == "tripodal":
        triangle = [finger_points[f] for f in (0, 1, 2) if f in finger_points]
        area = (
            shape_measures.contact_polygon_area(np.array(triangle))
            if len(triangle) == 3
            else 0.0
        )
    line_distance = None
    if scenario.grasp_type == "bipodal" and 0 in finger_points and 1 in finger_points:
        line_distance = float(
            shape_measures.distance_point_to_line(
                center_P, finger_points[0], finger_points[1]
            )
        )
    t_frozen, frozen = data["frozen"]
    freeze_times = [
        float(t_frozen[np.argmax(column > 0.5)]) if column.any() else None
        for column in frozen.T
    ]
    return {
        "grasp": scenario.grasp_type,
        "law": scenario.law,
        "v_star": _finite(quality.v_star) if quality is not None else None,
        "feasible": bool(quality.feasible) if quality is not None else False,
        "v_star_model": _finite(model_quality.v_star),
        "held": bool(held),
        "max_object_displacement_m": displacement,
        "fingers_in_contact": sorted(spec.fingers[f] for f in finger_points),
        "num_contacts": len(contacts),
        "contact_polygon_area_m2": area,
        "center_to_thumb_index_line_m": line_distance,
        "final_sigma": data["sigma"][1][-1].tolist(),
        "freeze_times_s": freeze_times,
        "preshape": preshape_for(scenario).task,
    }
