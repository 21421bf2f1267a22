"""Where the S5FH's grasps start: the pre-shape of each grasp and the stand position.

The stand pose follows one rule for every grasp (``stand_pose``): every
employed fingertip of the pre-shape lies a few millimetres inside the object
(a stated range), the open hand clear of it; the hand starts open (m = 0,
§IV-A). Every function takes the grasp's GraspSetup (or its GraspObject),
read once from the scenario (grasp_setup.grasp_setup).
"""

import functools
from typing import NamedTuple

import numpy as np
import scipy.optimize
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.systems.framework import DiagramBuilder

from drake_synergy.experiments.ficuciello.grasp_setup import GraspObject, GraspSetup
from drake_synergy.experiments.ficuciello.scenarios import HAND_NAME, TIP_RADIUS
from drake_synergy.hands import models
from drake_synergy.s5fh import grasp_library, motor_model, preshape_fit, synergy_clik
from drake_synergy.s5fh.object_geometry import ObjectModel

# The library's shape of each object shape (s5fh_synergies shape names); a
# cylinder is "cylinder_normal" when its axis is closer to the palm normal
# than to the palm plane, else "cylinder_across".
_LIBRARY_SHAPES = {"sphere": "sphere", "box": "plate"}


# The open hand (the start posture) must stay this far from the object at
# the stand (m): the object may not touch the hand before the closing.
START_CLEARANCE = 0.001
# Weight (per metre) of the pull towards the fingertips' centroid in
# stand_pose: 1 cm of pull weighs like 0.1 mm of depth.
PLACEMENT_REGULARISATION = 0.01
# Weight (m per rad) of the object's turn from its scenario orientation in
# stand_pose: a 10° turn weighs like 1.7 mm of depth.
ORIENTATION_REGULARISATION = 0.01
# Weight of a depth outside the range, or of the start clearance's
# shortfall, relative to a depth's distance from the range's middle.
PLACEMENT_CONSTRAINT_WEIGHT = 1e3
# stand_pose's least squares start at the fingertips' centroid and this far
# (m) from it along each palm axis, both ways.
PLACEMENT_START_STEP = 0.01
# What stand_pose accepts as inside the range (m).
RULE_TOLERANCE = 1e-5


def preshape_for(setup: GraspSetup) -> grasp_library.PreshapeEntry:
    """The library entry closest to the grasp and its object: same grasp
    type, same shape, nearest centre-to-surface distance (a sphere's or
    cylinder's radius, a box's half smallest edge: a plate's half
    thickness); the setup's preshape_task when it names one."""
    if setup.preshape_task:
        entries = {e.task: e for e in grasp_library.load_library()}
        entry = entries.get(setup.preshape_task)
        if entry is None or entry.grasp_type != setup.grasp_type:
            raise ValueError(
                f"scenario field preshape_task must name a library grasp of type "
                f"{setup.grasp_type!r}, got {setup.preshape_task!r}"
            )
        if setup.preshape_fit == "fingertips":
            entry = _fitted_preshape(entry)
        return entry
    obj = setup.object
    size = min(obj.size) / 2 if obj.shape == "box" else obj.size[0]
    if obj.shape == "cylinder":
        along_normal = abs(obj.R0[2, 2]) > np.sqrt(0.5)
        shape = "cylinder_normal" if along_normal else "cylinder_across"
    else:
        shape = _LIBRARY_SHAPES[obj.shape]
    entry = grasp_library.select_preshape(setup.grasp_type, shape, size)
    if setup.preshape_fit == "fingertips":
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


def object_model(obj: GraspObject, p_PO, R_PO=None) -> ObjectModel:
    """The known object (shape, scaled size; orientation R_PO, default the
    scenario's) with its centre at p_PO, palm frame: the model the CLIK and
    the measure use."""
    R = obj.R0 if R_PO is None else R_PO
    return ObjectModel(obj.shape, obj.size, R, np.asarray(p_PO, dtype=float))


def rpy_deg(R_PO) -> list[float]:
    """The roll-pitch-yaw angles (deg) of a rotation matrix, as rpy_deg."""
    return [float(a) for a in np.degrees(RollPitchYaw(RotationMatrix(R_PO)).vector())]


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


def start_motors(hand_start: str, S_s, m_bar) -> np.ndarray:
    """The hand's motors at t = 0 (9,), rad, for the scenario's hand_start:
    "open" (m = 0, §IV-A) or "synergy_home" (home_motors)."""
    if hand_start == "synergy_home":
        return home_motors(S_s, m_bar)
    return np.zeros(S_s.shape[0])


class HandObjectGeometry:
    """Signed distances between the S5FH and an object, for posing both.

    A private plant and SceneGraph (palm at the origin, so world = palm
    frame), used only as a geometry calculator.

    Args:
        obj: The object (name, scale, orientation).
    """

    def __init__(self, obj: GraspObject):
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
        self._R_PO = obj.R0
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._sg_context = scene_graph.GetMyContextFromRoot(self._context)
        self._spec = models.hand_spec(HAND_NAME)

    def distances(self, m, p_PO, max_distance=0.2, R_PO=None) -> dict[str, float]:
        """{hand body name: signed distance to the object (m)} with the hand
        at q = S_m m and the object centre at p_PO, turned R_PO (default the
        scenario's orientation); bodies farther than ``max_distance`` are
        left out."""
        plant, context = self._plant, self._plant_context
        for name, angle in zip(self._spec.joint_names, self._spec.S_m @ m, strict=True):
            plant.GetJointByName(name, self._hand).set_angle(context, angle)
        plant.SetFreeBodyPose(
            context,
            self._body,
            RigidTransform(
                RotationMatrix(self._R_PO if R_PO is None else R_PO),
                np.asarray(p_PO, dtype=float),
            ),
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


def object_signed_distance(obj: GraspObject, p_PO, points, R_PO=None) -> np.ndarray:
    """Signed distances (m) from points (n, 3) to the surface of the object
    with its centre at p_PO, turned R_PO (default the scenario's
    orientation; palm frame): > 0 outside, < 0 inside."""
    size = np.asarray(obj.size)
    R = obj.R0 if R_PO is None else np.asarray(R_PO)
    q = (np.asarray(points, dtype=float) - p_PO) @ R
    if obj.shape == "sphere":
        return np.linalg.norm(q, axis=1) - size[0]
    if obj.shape == "cylinder":
        excess = np.stack(
            [np.linalg.norm(q[:, :2], axis=1) - size[0], np.abs(q[:, 2]) - size[1] / 2],
            axis=1,
        )
    else:
        excess = np.abs(q) - size / 2
    outside = np.linalg.norm(np.maximum(excess, 0.0), axis=1)
    return outside + np.minimum(excess.max(axis=1), 0.0)


class StandPose(NamedTuple):
    """The object's start pose at the stand (palm frame) and the depths of
    the pre-shape's employed fingertips in it."""

    p_PO: np.ndarray  # (3,) m
    R_PO: np.ndarray  # (3, 3)
    # {finger name: depth (m) of its x_d fingertip sphere in the object},
    # the pre-shape's employed fingers in their order (preshape_depths).
    depths: dict


def preshape_depths(obj: GraspObject, entry, p_PO, R_PO) -> dict:
    """{employed finger: how deep (m) its fingertip sphere at the pre-shape
    x_d (radius TIP_RADIUS about the tip point) lies inside the object posed
    at (p_PO, R_PO)}: TIP_RADIUS minus the tip point's signed distance."""
    spec = models.hand_spec(HAND_NAME)
    rows = [spec.finger_index(f) for f in entry.fingers]
    tips = np.asarray(entry.x_d).reshape(-1, 3)[rows]
    gaps = object_signed_distance(obj, p_PO, tips, R_PO)
    return {f: float(TIP_RADIUS - g) for f, g in zip(entry.fingers, gaps, strict=True)}


def stand_pose(setup: GraspSetup, entry=None) -> StandPose:
    """Where the stand holds the object (palm frame): the placement rule.

    The rule (fixed before any V* was looked at; V* never enters it): the
    pre-shape x_d must close on the object, so every employed fingertip of
    x_d (a sphere of TIP_RADIUS) lies inside the object's surface by a depth
    in ``object.preshape_depth_range`` [d_lo, d_hi]. The pose solves

        min over p, θ  Σ_i (d_i - d_mid)² + W Σ_i out_i² + W clear²
                       + ρ_p² |p - c|² + ρ_θ² |θ|²

    by least squares over the stand's freedom, the object's position p and
    a turn θ (rotation vector) from its scenario orientation: d_mid the
    range's middle, out_i how far d_i lies outside the range, clear how far
    the object comes closer than START_CLEARANCE to the hand's start
    posture (it must not touch the open hand), W = PLACEMENT_CONSTRAINT_WEIGHT²,
    c the employed fingertips' centroid (ρ_p = PLACEMENT_REGULARISATION:
    it fixes the directions the depths leave free, two fingertips on a
    sphere, a plate's plane) and ρ_θ = ORIENTATION_REGULARISATION (the
    object turns only as far as the depths need: the symmetric shapes and
    the plate keep their orientation). A translation alone is tried first;
    the turn is added only when it leaves a depth outside the range. The
    start is the fingertips' centroid (the tips' own geometry, not a scan).

    Args:
        setup: The grasp (the object's shape, size, orientation, depth
            range; the hand's start).
        entry: Its pre-shape (default preshape_for(setup)).

    Returns:
        The StandPose.

    Raises:
        ValueError: when no pose meets the rule (naming the depths).
    """
    entry = entry if entry is not None else preshape_for(setup)
    return _stand_pose(
        setup.object.unplaced(),
        setup.hand_start,
        (entry.task, tuple(entry.fingers), tuple(float(v) for v in entry.x_d)),
    )


@functools.lru_cache(maxsize=64)
def _stand_pose(obj: GraspObject, hand_start: str, preshape) -> StandPose:
    task, fingers, x_d = preshape
    low, high = obj.depth_range
    spec = models.hand_spec(HAND_NAME)
    tips = np.asarray(x_d).reshape(-1, 3)[[spec.finger_index(f) for f in fingers]]
    centroid = tips.mean(axis=0)
    R0 = obj.R0
    middle = 0.5 * (low + high)
    S_s, m_bar, _ = grasp_library.load_s5fh_synergies()
    m_start = start_motors(hand_start, S_s, m_bar)
    geometry = HandObjectGeometry(obj)

    def pose(x):
        return x[:3], _turned(x[3:], R0)

    def residuals(x):
        p, R = pose(x)
        depths = TIP_RADIUS - object_signed_distance(obj, p, tips, R)
        outside = np.maximum(depths - high, 0.0) + np.maximum(low - depths, 0.0)
        gap = min(geometry.distances(m_start, p, R_PO=R).values(), default=np.inf)
        return np.concatenate([
            depths - middle,
            PLACEMENT_CONSTRAINT_WEIGHT * outside,
            [PLACEMENT_CONSTRAINT_WEIGHT * max(START_CLEARANCE - gap, 0.0)],
            PLACEMENT_REGULARISATION * (x[:3] - centroid),
            ORIENTATION_REGULARISATION * x[3:],
        ])  # fmt: skip

    def solve(x0, turn):
        if turn:
            return scipy.optimize.least_squares(residuals, x0, xtol=1e-12).x
        fixed = lambda p: residuals(np.concatenate([p, np.zeros(3)]))  # noqa: E731
        p = scipy.optimize.least_squares(fixed, x0[:3], xtol=1e-12).x
        return np.concatenate([p, np.zeros(3)])

    def meets_rule(x):
        p, R = pose(x)
        depths = TIP_RADIUS - object_signed_distance(obj, p, tips, R)
        gap = min(geometry.distances(m_start, p, R_PO=R).values(), default=np.inf)
        inside = np.all(depths >= low - RULE_TOLERANCE) and np.all(
            depths <= high + RULE_TOLERANCE
        )
        return bool(inside and gap >= START_CLEARANCE - RULE_TOLERANCE), depths, gap

    def best(turn, starts):
        # The least cost among the ends that meet the rule, else the least
        # cost: the depths' edges and a cylinder's rim make the residuals
        # piecewise smooth, so one start can stop short.
        ends = [solve(x0, turn) for x0 in starts]
        ranked = sorted(ends, key=lambda x: (not meets_rule(x)[0], _cost(residuals(x))))
        return ranked[0]

    # The starts: the centroid, moved PLACEMENT_START_STEP along each palm
    # axis and by the object's half extent along each of its own axes, both
    # ways (so that a face, not only the middle, may meet the fingertips: a
    # lid grasp closes on a can's rim).
    half = _half_extents(obj.shape, np.asarray(obj.size))
    shifts = [np.zeros(3)]
    for k in range(3):
        for sign in (1.0, -1.0):
            shifts.append(sign * PLACEMENT_START_STEP * np.eye(3)[k])
            shifts.append(sign * half[k] * R0[:, k])
    starts = [np.concatenate([centroid + shift, np.zeros(3)]) for shift in shifts]
    x = best(False, starts)
    ok, depths, gap = meets_rule(x)
    if not ok:
        x = best(True, [x])
        ok, depths, gap = meets_rule(x)
    if not ok:
        shown = ", ".join(
            f"{f} {1e3 * d:.2f}" for f, d in zip(fingers, depths, strict=True)
        )
        raise ValueError(
            f"object.preshape_depth_range: no stand pose of the {obj.name} (scale "
            f"{obj.scale:g}) puts every fingertip of the pre-shape {task} "
            f"{1e3 * low:g}-{1e3 * high:g} mm inside it and the open hand "
            f"{1e3 * START_CLEARANCE:g} mm clear; the best: depths {shown} mm, "
            f"start gap {1e3 * gap:.2f} mm"
        )
    p, R = pose(x)
    return StandPose(p, R, {f: float(d) for f, d in zip(fingers, depths, strict=True)})


def _half_extents(shape, size) -> np.ndarray:
    """Half the object's extent along each of its own axes (m)."""
    if shape == "sphere":
        return np.full(3, size[0])
    if shape == "cylinder":
        return np.array([size[0], size[0], size[1] / 2])
    return np.asarray(size) / 2


def _cost(residuals) -> float:
    return float(residuals @ residuals)


def _turned(theta, R0) -> np.ndarray:
    """exp([theta]x) R0: R0 turned by the rotation vector theta (palm frame)."""
    angle = float(np.linalg.norm(theta))
    if angle == 0.0:
        return R0.copy()
    return AngleAxis(angle, np.asarray(theta) / angle).rotation() @ R0


def object_start_pose(setup: GraspSetup, entry=None) -> StandPose:
    """The object's start pose in the palm frame: the scenario's
    position_in_palm with its rpy_deg, else stand_pose's rule; then moved by
    position_offset (a perturbed trial), the depths those of that pose."""
    entry = entry if entry is not None else preshape_for(setup)
    obj = setup.object
    if obj.position_in_palm:
        p = np.asarray(obj.position_in_palm, dtype=float)
        R = obj.R0
    else:
        placed = stand_pose(setup, entry)
        p, R = placed.p_PO, placed.R_PO
    p = p + np.asarray(obj.position_offset, dtype=float)
    return StandPose(p, R, preshape_depths(obj, entry, p, R))
