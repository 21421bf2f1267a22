"""Object-aware force-closure quality of the S5FH grasp (seed 001 §IV-B).

Seed 001 minimises the force-closure cost V of its ref. [19] for the grasp
of a *known* object (recognised and placed at a known pose, §IV and §V).
This module builds V on that object model (``object_geometry``), not on
the fingertips' own centroid:

* per employed finger, its contact is the finger's closest point to the
  object model over the finger's collision geometry (the S5FH URDF links
  carry an 8 mm capsule along each phalanx and a 9 mm sphere at the
  fingertip: urdf/schunk_s5fh); the object point is the closest point on
  the object's surface, the normal is the object's inward surface normal
  there, and G is taken about the object's centre;
* the posture is the *measured* motor vector m; a synergy displacement
  moves only the free (unfrozen) motors, m(δσ) = m + diag(free) S_s δσ, so
  E_s and ∂V/∂σ use S_m diag(free) S_s (``freeze_aware_synergies``);
* a gradient below a documented noise floor is zero (``GradientDeadband``),
  a declared deviation from eq. (8), which normalises any non-zero gradient.

Everything is in the palm frame and SI units.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import NamedTuple

import numpy as np
from pydrake.geometry import Capsule, Sphere
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from drake_synergy.hands import models
from drake_synergy.s5fh.grasp_quality import GraspQualityModel, evaluate_quality
from drake_synergy.s5fh.object_geometry import (
    ObjectModel,
    object_closest_points,
    segment_closest_parameters,
)
from drake_synergy.s5fh.synergy_clik import S5fhKinematics

# Deadband of the quality gradient (see GradientDeadband): the noise of the
# central difference of V at step h. On a V that is constant by symmetry
# (two fingertips with normals along their own line) the difference
# quotient is ~1e-7 |V| / rad or below (round-off of the Newton solve,
# warm starts, closest points); real slopes on the Table II grasps are
# >= 1e-3 |V| / rad (measured on the Table II grasps). The floor sits between.
GRADIENT_RELATIVE_NOISE = 1e-5
GRADIENT_ABSOLUTE_NOISE = 1e-9


# --- the finger geometry of the hand model ------------------------------------


class FingerPrimitive(NamedTuple):
    """A collision primitive of a finger link: a capsule (segment p0-p1 in
    the body frame, radius) or a sphere (p0 = p1)."""

    finger: int
    body: str
    p0: np.ndarray
    p1: np.ndarray
    radius: float


@functools.cache
def _finger_primitives(name: str) -> tuple[FingerPrimitive, ...]:
    return tuple(_read_finger_primitives(models.hand_spec(name)))


def finger_primitives(spec: models.HandSpec) -> list[FingerPrimitive]:
    """The capsules and spheres of every finger link of the hand's model
    (read once per hand from its proximity geometry; palm links excluded)."""
    return list(_finger_primitives(spec.name))


def _read_finger_primitives(spec: models.HandSpec) -> list[FingerPrimitive]:
    """The capsules and spheres of every finger link of the hand's model
    (read from its proximity geometry; palm and palm_link excluded)."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    instance = models.add_hand(plant, spec.name)
    plant.Finalize()
    inspector = scene_graph.model_inspector()
    primitives = []
    for index in plant.GetBodyIndices(instance):
        body = plant.get_body(index)
        finger = next(
            (k for k, f in enumerate(spec.fingers) if body.name().startswith(f"{f}_")),
            None,
        )
        if finger is None:
            continue
        for geometry in plant.GetCollisionGeometriesForBody(body):
            shape = inspector.GetShape(geometry)
            X_BG = inspector.GetPoseInFrame(geometry)
            if isinstance(shape, Capsule):
                half = shape.length() / 2
                p0 = X_BG @ np.array([0.0, 0.0, -half])
                p1 = X_BG @ np.array([0.0, 0.0, half])
                primitives.append(
                    FingerPrimitive(finger, body.name(), p0, p1, shape.radius())
                )
            elif isinstance(shape, Sphere):
                p = X_BG.translation()
                primitives.append(
                    FingerPrimitive(finger, body.name(), p, p, shape.radius())
                )
    return primitives


class FingerContact(NamedTuple):
    """One finger's contact with the object model (palm frame)."""

    finger: int
    body: str
    object_point: np.ndarray  # closest point on the object's surface
    hand_point: np.ndarray  # closest point on the finger's surface
    normal: np.ndarray  # inward object normal at object_point
    distance: float  # signed gap, m (< 0: penetration)
    jacobian: np.ndarray  # (3, 20) of the hand point, spec.joint_names order


class ObjectContactModel:
    """Per-finger closest contacts of the S5FH with an object model.

    Uses S5fhKinematics' private plant (palm = world) as a calculator, the
    finger primitives of the hand's collision geometry. ``contacts(m,
    fingers)`` poses the hand at q = S_m m.
    """

    def __init__(self, kinematics: S5fhKinematics):
        self.kinematics = kinematics
        spec = kinematics.spec
        plant = kinematics.plant
        self.primitives = finger_primitives(spec)
        self._frames = [
            plant.GetBodyByName(p.body, kinematics.instance).body_frame()
            for p in self.primitives
        ]
        self._finger = np.array([p.finger for p in self.primitives])
        self._radius = np.array([p.radius for p in self.primitives])
        self._p0 = np.array([p.p0 for p in self.primitives])
        self._p1 = np.array([p.p1 for p in self.primitives])
        self._columns = np.array(
            [plant.GetJointByName(n).velocity_start() for n in spec.joint_names]
        )

    def contacts(self, m, obj: ObjectModel, fingers) -> list[FingerContact]:
        """Closest contact of each finger index in ``fingers`` at motors m."""
        kin = self.kinematics
        kin.set_motors(m)
        plant, context = kin.plant, kin.context
        wanted = np.isin(self._finger, list(fingers))
        rows = np.flatnonzero(wanted)
        poses = [
            plant.EvalBodyPoseInWorld(context, self._frames[i].body()) for i in rows
        ]
        a = np.array([X @ self._p0[i] for X, i in zip(poses, rows, strict=True)])
        b = np.array([X @ self._p1[i] for X, i in zip(poses, rows, strict=True)])
        t = segment_closest_parameters(obj, a, b)
        axis = a + t[:, None] * (b - a)
        c, n_out, d = object_closest_points(obj, axis)
        gap = d - self._radius[rows]
        result = []
        for f in fingers:
            mine = np.flatnonzero(self._finger[rows] == f)
            j = mine[np.argmin(gap[mine])]
            i = rows[j]
            hand_point = axis[j] - self._radius[i] * n_out[j]
            X = poses[j]
            p_B = X.inverse() @ hand_point
            J = plant.CalcJacobianTranslationalVelocity(
                context,
                JacobianWrtVariable.kV,
                self._frames[i],
                p_B,
                plant.world_frame(),
                plant.world_frame(),
            )[:, self._columns]
            result.append(
                FingerContact(
                    int(f),
                    self.primitives[i].body,
                    c[j].copy(),
                    hand_point,
                    -n_out[j].copy(),
                    float(gap[j]),
                    J,
                )
            )
        return result


# --- the quality of the grasp of the object -----------------------------------


def freeze_aware_synergies(S_m, S_s, free) -> np.ndarray:
    """S_m diag(free) S_s (20, n_s): the joint motion of a synergy
    displacement when only the free motors follow sigma (a frozen motor's
    reference is latched, §IV-C, so its row of S_s contributes nothing)."""
    free = np.asarray(free, dtype=float)
    return S_m @ (free[:, None] * np.asarray(S_s, dtype=float))


@dataclasses.dataclass(frozen=True)
class GradientDeadband:
    """No noise-driven steps: ∇V is set to zero when
    |∇V| <= relative |V| + absolute (per rad).

    Deviation from eq. (8), which normalises any non-zero gradient into a
    full step of length |alpha_q|: a central difference of a V that is flat
    (constant by symmetry, or the frozen grasp) is round-off, and eq. (8)
    would turn it into an arbitrary 5 mm reference offset.
    """

    relative: float = GRADIENT_RELATIVE_NOISE
    absolute: float = GRADIENT_ABSOLUTE_NOISE

    def apply(self, gradient, v) -> np.ndarray:
        gradient = np.asarray(gradient, dtype=float)
        floor = self.relative * abs(v) + self.absolute
        if not np.isfinite(floor) or np.linalg.norm(gradient) <= floor:
            return np.zeros_like(gradient)
        return gradient


class ObjectGraspQuality(NamedTuple):
    v_star: float
    internal_forces: np.ndarray
    feasible: bool
    contacts: list
    forces: np.ndarray  # (n_c, 3) optimal contact forces, N
    terms: np.ndarray  # (n_c, 3) constraint values sigma_ij at the optimum, N


def grasp_quality(
    contacts: list[FingerContact],
    center,
    S,
    wrench,
    model: GraspQualityModel,
    y0_forces=None,
    max_iter: int = 50,
) -> ObjectGraspQuality:
    """V* = min_y V(-G^+ w + E y) of eq. (4) for the given contacts: G of the
    object points about the object centre, inward object normals, E the
    soft-synergy internal forces of the hand points' Jacobians through S."""
    points = np.array([c.object_point for c in contacts])
    normals = np.array([c.normal for c in contacts])
    J = np.vstack([c.jacobian for c in contacts])
    v, internal, feasible, forces, terms = evaluate_quality(
        points, np.asarray(center, dtype=float), normals, J,
        np.ascontiguousarray(S, dtype=float), model, np.asarray(wrench, dtype=float),
        y0_forces, max_iter,
    )  # fmt: skip
    return ObjectGraspQuality(
        float(v), internal, bool(feasible), contacts, forces, terms
    )


class ObjectQualityModel:
    """The CLIK's V(sigma) on the known object (Ficuciello et al. §IV-B).

    Args:
        kinematics: The hand calculator (shared with the CLIK).
        S_s: Motor synergies (9, n_s).
        employed: Employed fingers, bool (5,), at least two.
        obj: The object model (palm frame).
        model: μ, f_min, f_max, k, stiffnesses and the object's weight.
        deadband: The gradient's noise floor.
    """

    def __init__(self, kinematics, S_s, employed, obj, model=None, deadband=None):
        self.kinematics = kinematics
        self.S_s = np.asarray(S_s, dtype=float)
        self.fingers = np.flatnonzero(np.asarray(employed, dtype=bool))
        if len(self.fingers) < 2:
            raise ValueError("the quality model needs at least two employed fingers")
        self.obj = obj
        self.model = model if model is not None else GraspQualityModel()
        self.wrench = self.model.wrench()
        self.deadband = deadband if deadband is not None else GradientDeadband()
        self.contact_model = ObjectContactModel(kinematics)

    def quality(self, m, free, y0_forces=None, max_iter=50) -> ObjectGraspQuality:
        """V* at motors m with the free motors' synergy freedom."""
        contacts = self.contact_model.contacts(m, self.obj, self.fingers)
        S = freeze_aware_synergies(self.kinematics.S_m, self.S_s, free)
        return grasp_quality(
            contacts, self.obj.p_PO, S, self.wrench, self.model, y0_forces, max_iter
        )

    def gradient(self, m, free, h=1e-3, perturbed_newton_steps=None):
        """(∇_sigma V with the deadband, raw ∇V, the quality at m).

        Central differences of V*(m + diag(free) S_s δσ) at δσ = ±h e_i
        (frozen motors stay at their measured positions). With
        perturbed_newton_steps = 0 the perturbed values are taken at the
        centre's optimal internal forces (the envelope theorem, see
        grasp_quality.quality_gradient); None solves each one fully.
        """
        m = np.asarray(m, dtype=float)
        free = np.asarray(free, dtype=bool)
        center = self.quality(m, free)
        direction = free[:, None] * self.S_s
        steps = 50 if perturbed_newton_steps is None else perturbed_newton_steps
        raw = np.zeros(self.S_s.shape[1])
        if not free.any():
            return raw, raw, center
        lower, upper = self.kinematics.lower, self.kinematics.upper
        for i in range(self.S_s.shape[1]):
            mp = np.clip(m + h * direction[:, i], lower, upper)
            mm = np.clip(m - h * direction[:, i], lower, upper)
            vp = self.quality(mp, free, center.internal_forces, steps).v_star
            vm = self.quality(mm, free, center.internal_forces, steps).v_star
            raw[i] = (vp - vm) / (2 * h)
        return self.deadband.apply(raw, center.v_star), raw, center
