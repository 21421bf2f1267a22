"""Where the S5FH's grasps start: the pre-shape of each grasp and the stand position.

The stand position follows one rule for every grasp (``stand_position``):
the pre-shape's employed fingertips sink a few millimetres into the object,
its thumb tip touches it; the hand starts open (m = 0, §IV-A).
"""

import functools

import numpy as np
import scipy.optimize
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.framework import DiagramBuilder

from drake_synergy.experiments.ficuciello.scenarios import (
    HAND_NAME,
    TIP_RADIUS,
    S5fhGraspScenario,
    S5fhObject,
)
from drake_synergy.hands import models
from drake_synergy.hands.object_definitions import object_def
from drake_synergy.s5fh import grasp_library, motor_model, preshape_fit, synergy_clik
from drake_synergy.s5fh.object_geometry import ObjectModel

# The library's shape of each object shape (s5fh_synergies shape names); a
# cylinder is "cylinder_normal" when its axis is closer to the palm normal
# than to the palm plane, else "cylinder_across".
_LIBRARY_SHAPES = {"sphere": "sphere", "box": "plate"}


# The stand position keeps the object this far from the hand's start
# posture (m).
START_CLEARANCE = 0.005


# Weight of the thumb's depth in stand_position, relative to the fingers'.
THUMB_PLACEMENT_WEIGHT = 10.0
# Weight of the pull towards the fingertips' centroid in stand_position
# (per metre of depth error): 1 cm of pull weighs like 0.1 mm of depth.
PLACEMENT_REGULARISATION = 0.01


# Bisection of the stand position: search length (m) and steps (2^-40 of it).
_PLACEMENT_RANGE = 0.15
_PLACEMENT_STEPS = 40


def preshape_for(scenario: S5fhGraspScenario) -> grasp_library.PreshapeEntry:
    """The library entry closest to the scenario's grasp and object: same
    grasp type, same shape, nearest centre-to-surface distance (a sphere's or
    cylinder's radius, a box's half smallest edge: a plate's half
    thickness)."""
    if scenario.preshape_task:
        entries = {e.task: e for e in grasp_library.load_library()}
        entry = entries.get(scenario.preshape_task)
        if entry is None or entry.grasp_type != scenario.grasp_type:
            raise ValueError(
                f"scenario field preshape_task must name a library grasp of type "
                f"{scenario.grasp_type!r}, got {scenario.preshape_task!r}"
            )
        if scenario.preshape_fit == "fingertips":
            entry = _fitted_preshape(entry)
        return entry
    spec = object_def(scenario.object.name)
    size = min(spec.size) / 2 if spec.shape == "box" else spec.size[0]
    if spec.shape == "cylinder":
        along_normal = abs(_symmetry_axis(scenario.object)[2]) > np.sqrt(0.5)
        shape = "cylinder_normal" if along_normal else "cylinder_across"
    else:
        shape = _LIBRARY_SHAPES[spec.shape]
    entry = grasp_library.select_preshape(
        scenario.grasp_type, shape, size * scenario.object.scale
    )
    if scenario.preshape_fit == "fingertips":
        entry = _fitted_preshape(entry)
    return entry


def _fitted_preshape(entry):
    """The entry with sigma and x_d fitted to its fingertips in the subspace
    (s5fh.preshape_fit; computed once per library entry)."""
    return _fitted(entry.task)


@functools.cache
def _fitted(task: str) -> grasp_library.PreshapeEntry:
    entry = next(e for e in grasp_library.load_library() if e.task == task)
    S_s, m_bar, _ = grasp_library.load_s5fh_synergies()
    return preshape_fit.fitted_entry(entry, S_s, m_bar)


# The motors of each finger (spec.fingers order) whose freeze counts for
# the stand's release: thumb opposition or flexion, index, middle, ring,
# little (the spread is no finger's).
FINGER_MOTORS = ((0, 1), (2, 3), (4, 5), (6,), (7,))


def object_model(scenario: S5fhGraspScenario, p_PO, R_PO=None) -> ObjectModel:
    """The scenario's known object (shape, scaled size, orientation) with its
    centre at p_PO, palm frame: the model the CLIK and the measure use."""
    spec = object_def(scenario.object.name)
    size = np.asarray(spec.size) * scenario.object.scale
    R = _object_rotation(scenario.object).matrix() if R_PO is None else R_PO
    return ObjectModel(spec.shape, tuple(size), R, np.asarray(p_PO, dtype=float))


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
        # A calculator: the object is posed in the context, not by default.
        instance = models.add_object(
            plant, obj.name, scale=obj.scale, check_clear=False
        )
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
