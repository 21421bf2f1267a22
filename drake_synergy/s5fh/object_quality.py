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
  ∂V/∂σ moves them alone; E_s is the synergy-limited E S_m S_s of Table
  II's measure whatever is frozen (the controller descends the V that is
  measured; ``freeze_aware_synergies`` gives S_m diag(free) S_s);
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
from pydrake.systems.framework import DiagramBuilder

from drake_synergy.hands import models
from drake_synergy.hands.fingertip_chains import (
    coupled_link_frames_kernel,
    fingertip_chains,
    point_jacobian_kernel,
)
from drake_synergy.jit import kernel
from drake_synergy.s5fh import object_geometry
from drake_synergy.s5fh.grasp_quality import GraspQualityModel, evaluate_quality
from drake_synergy.s5fh.object_geometry import (
    ObjectModel,
    closest_point_kernel,
    segment_parameter_kernel,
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
    instance = models.add_hand(plant, spec)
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

    The finger primitives of the hand's collision geometry on the
    closed-form link chains of the hand's definition (hands.fingertip_chains,
    palm = world, equal to the MultibodyPlant's to 1e-12): ``contacts(m,
    obj, fingers)`` poses the links at q = S_m m and finds every finger's
    contact in one compiled call (finger_contacts_kernel).
    """

    def __init__(self, kinematics: S5fhKinematics):
        self.kinematics = kinematics
        spec = kinematics.spec
        self.primitives = finger_primitives(spec)
        # Finger f's chain (the fingertip chains, palm = world) and, per
        # primitive, the chain joint whose child link carries it.
        self.chains = c = fingertip_chains(spec)
        start = c.finger_start
        self._finger = np.array([p.finger for p in self.primitives], dtype=np.int64)
        self._link = np.array(
            [
                start[p.finger]
                + c.links[start[p.finger] : start[p.finger + 1]].index(p.body)
                for p in self.primitives
            ],
            dtype=np.int64,
        )
        self._radius = np.array([p.radius for p in self.primitives], dtype=float)
        self._p0 = np.ascontiguousarray([p.p0 for p in self.primitives], dtype=float)
        self._p1 = np.ascontiguousarray([p.p1 for p in self.primitives], dtype=float)
        self._chain_arguments = (
            np.eye(4), c.X_PJ, c.axes, c.joints, start, c.X_LT,
            self._p0, self._p1, self._radius, self._finger, self._link,
        )  # fmt: skip
        n_q, n_f, k = len(spec.joint_names), len(start) - 1, len(c.joints)
        self._m = np.zeros(kinematics.S_m.shape[1])
        self._work = (
            np.empty(n_q),
            np.empty((k, 4, 4)),
            np.empty((k, 3)),
            np.empty((k, 3)),
            np.empty(n_f, dtype=np.int64),
            np.empty(object_geometry.SEGMENT_SCRATCH),
        )
        self._outputs = {
            k: (
                np.empty(k, dtype=np.int64),
                np.empty((k, 3)),
                np.empty((k, 3)),
                np.empty((k, 3)),
                np.empty(k),
                np.empty((3 * k, n_q)),
            )
            for k in range(1, n_f + 1)
        }

    def contact_arrays(self, m, obj: ObjectModel, fingers):
        """The contacts of ``contacts`` as arrays (internal buffers, valid
        until the next call with as many fingers): (primitive index (k,),
        object points (k, 3), hand points (k, 3), inward normals (k, 3),
        gaps (k,), Jacobians (3 k, 20))."""
        fingers = checked_fingers(fingers, len(self._outputs), m, self._m.shape)
        self._m[:] = m  # (a writeable copy: one kernel signature)
        outputs = self._outputs[len(fingers)]
        finger_contacts_kernel(
            self._m, self.kinematics.S_m,
            *self._chain_arguments, fingers, *obj.kernel_arguments,
            *self._work, *outputs,
        )  # fmt: skip
        return outputs

    def contacts(self, m, obj: ObjectModel, fingers) -> list[FingerContact]:
        """Closest contact of each finger index in ``fingers`` at motors m."""
        return self.finger_contacts(fingers, self.contact_arrays(m, obj, fingers))

    def finger_contacts(self, fingers, arrays) -> list[FingerContact]:
        """The FingerContacts of contact_arrays' ``arrays`` (copied)."""
        chosen, points, hand, normals, gaps, J = arrays
        rows = zip(
            np.asarray(fingers).tolist(),
            chosen.tolist(),
            points.copy(),
            hand.copy(),
            normals.copy(),
            gaps.tolist(),
            J.reshape(len(chosen), 3, -1).copy(),
            strict=True,
        )
        return [
            FingerContact(f, self.primitives[i].body, p, h, n, d, J_k)
            for f, i, p, h, n, d, J_k in rows
        ]


def checked_fingers(fingers, n_f, m, m_shape) -> np.ndarray:
    """``fingers`` as a fresh writeable int64 array (one kernel
    specialisation whatever the caller passes), after checking that they
    are 1 to n_f finger indices and that m has the shape m_shape."""
    fingers = np.array(fingers, dtype=np.int64)
    if not (
        fingers.ndim == 1
        and 0 < len(fingers) <= n_f
        and all(0 <= f < n_f for f in fingers.tolist())
        and np.shape(m) == m_shape
    ):
        raise ValueError(
            f"fingers must be 1 to {n_f} finger indices and m of shape "
            f"{m_shape}, got {fingers} and {np.shape(m)}"
        )
    return fingers


@kernel
def finger_contacts_kernel(
    m, S_m, X_WP, X_PJ, axes, joints, finger_start, X_LT, p0, p1, radius,
    finger_of, link_of, fingers, shape, dims, R_PO, p_PO,
    q, frames, origins, world_axes, active, scratch,
    chosen, object_points, hand_points, normals, gaps, J,
):  # fmt: skip
    """Every finger's closest contact with the object at q = S_m m.

    Primitive i (a capsule of axis p0[i]-p1[i] and radius[i] in its link's
    frame, a sphere for p0 = p1) is on finger finger_of[i], the child link
    of joint link_of[i] of that finger's chain (link_frames_kernel). For each
    finger fingers[k]: per primitive, the axis point of least signed
    distance to the object (segment_parameter_kernel), its closest object
    point and outward normal n (closest_point_kernel) and the gap d - r;
    the primitive of least gap (the first of equal ones) gives chosen[k],
    the object point, the hand point (axis point - r n), the inward normal
    -n, the gap and rows 3k .. 3k + 2 of J = d(hand point)/dq
    (point_jacobian_kernel, the point fixed on the link). q, frames,
    origins, world_axes, active, scratch: work space."""
    # Only the employed chains are posed.
    coupled_link_frames_kernel(
        m, S_m, fingers, X_WP, X_PJ, axes, joints, finger_start, X_LT, q, active,
        frames, origins, world_axes,
    )  # fmt: skip
    a, b = np.empty(3), np.empty(3)
    out = np.empty(6)
    for r in range(J.shape[0]):
        for c in range(J.shape[1]):
            J[r, c] = 0.0
    for k in range(fingers.shape[0]):
        best = -1
        for i in range(finger_of.shape[0]):
            if finger_of[i] != fingers[k]:
                continue
            X = frames[link_of[i]]
            for c in range(3):
                a[c] = X[c, 0] * p0[i, 0] + X[c, 1] * p0[i, 1] + X[c, 2] * p0[i, 2]
                a[c] += X[c, 3]
                b[c] = X[c, 0] * p1[i, 0] + X[c, 1] * p1[i, 1] + X[c, 2] * p1[i, 2]
                b[c] += X[c, 3]
            t = segment_parameter_kernel(shape, dims, R_PO, p_PO, a, b, scratch)
            x0 = a[0] + t * (b[0] - a[0])
            x1 = a[1] + t * (b[1] - a[1])
            x2 = a[2] + t * (b[2] - a[2])
            gap = closest_point_kernel(shape, dims, R_PO, p_PO, x0, x1, x2, out)
            gap -= radius[i]
            if best < 0 or gap < gaps[k]:
                best = i
                gaps[k] = gap
                for c in range(3):
                    object_points[k, c] = out[c]
                    normals[k, c] = -out[3 + c]
                hand_points[k, 0] = x0 - radius[i] * out[3]
                hand_points[k, 1] = x1 - radius[i] * out[4]
                hand_points[k, 2] = x2 - radius[i] * out[5]
        chosen[k] = best
        point_jacobian_kernel(
            origins, world_axes, joints, finger_start[fingers[k]], link_of[best] + 1,
            hand_points[k], 3 * k, J,
        )  # fmt: skip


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
        self.wrench = np.asarray(self.model.wrench(), dtype=float)
        self.deadband = deadband if deadband is not None else GradientDeadband()
        self.contact_model = ObjectContactModel(kinematics)
        # Table II's E_s: S_m S_s whatever is frozen.
        self._S = np.ascontiguousarray(kinematics.S_m @ self.S_s)

    def quality(self, m, free, y0_forces=None, max_iter=50) -> ObjectGraspQuality:
        """V* at motors m with the free motors' synergy freedom."""
        arrays, (v, internal, feasible, forces, terms) = self._evaluate(
            m, free, y0_forces, max_iter
        )
        contacts = self.contact_model.finger_contacts(self.fingers, arrays)
        return ObjectGraspQuality(
            float(v), internal, bool(feasible), contacts, forces, terms
        )

    def value(self, m, free, y0_forces=None, max_iter=50) -> tuple[float, np.ndarray]:
        """(V*, internal forces) of ``quality`` alone, without building its
        contacts (the CLIK's per-tick evaluations)."""
        _, (v, internal, *_) = self._evaluate(m, free, y0_forces, max_iter)
        return float(v), internal

    def _evaluate(self, m, free, y0_forces, max_iter):
        """(the contact arrays at m, evaluate_quality's results on them)."""
        arrays = self.contact_model.contact_arrays(m, self.obj, self.fingers)
        _, points, _, normals, _, J = arrays
        return arrays, evaluate_quality(
            points, self.obj.p_PO, normals, J, self._S, self.model, self.wrench,
            y0_forces, max_iter,
        )  # fmt: skip

    def gradient(self, m, free, h=1e-3, perturbed_newton_steps=None):
        """(∇_sigma V with the deadband, raw ∇V, the quality at m).

        Central differences of V*(m + diag(free) S_s δσ) at δσ = ±h e_i
        (frozen motors stay at their measured positions). With
        perturbed_newton_steps = 0 the perturbed values are taken at the
        centre's optimal internal forces (the envelope theorem, see
        grasp_quality.quality_gradient); None solves each one fully.
        """
        return motor_gradient(self, m, free, h, perturbed_newton_steps)


def motor_gradient(model, m, free, h=1e-3, perturbed_newton_steps=None):
    """(∇_sigma V with ``model.deadband``, raw ∇V, the quality at m) of a
    quality model with ``quality(m, free)`` and ``value(m, free, warm,
    steps)`` (ObjectQualityModel, pad_quality.PadQualityModel): central
    differences of V*(m + diag(free) S_s δσ) at δσ = ±h e_i, clipped to the
    motor range (frozen motors stay at their measured positions); with
    perturbed_newton_steps = 0 the perturbed values at the centre's optimal
    internal forces (the envelope theorem, grasp_quality.quality_gradient),
    None solves each one fully."""
    m = np.asarray(m, dtype=float)
    free = np.asarray(free, dtype=bool)
    center = model.quality(m, free)
    raw = np.zeros(model.S_s.shape[1])
    if not free.any():
        return raw, raw, center
    direction = free[:, None] * model.S_s
    steps = 50 if perturbed_newton_steps is None else perturbed_newton_steps
    lower, upper = model.kinematics.lower, model.kinematics.upper
    warm = center.internal_forces
    for i in range(model.S_s.shape[1]):
        vp, _ = model.value(
            np.clip(m + h * direction[:, i], lower, upper), free, warm, steps
        )
        vm, _ = model.value(
            np.clip(m - h * direction[:, i], lower, upper), free, warm, steps
        )
        raw[i] = (vp - vm) / (2 * h)
    return model.deadband.apply(raw, center.v_star), raw, center
