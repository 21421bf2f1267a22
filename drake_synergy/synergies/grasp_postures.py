"""Grasp postures of the paradigmatic hand and the default synergies from them.

The postural synergies of M. Santello, M. Flanders and J. F. Soechting,
"Postural hand synergies for tool use" (J. Neurosci. 1998) are the principal
components of human hand postures recorded while grasping imagined objects.
This module builds a synthetic counterpart on the paradigmatic hand model:
a fixed catalogue of grasp tasks (spheres, cylinders, small objects pinched
or held in a tripod, a plate in a lateral grip), one posture per task found
by a bounded nonlinear least-squares fit of the fingertip spheres to the
object surface, and a principal component analysis of the postures. The
shipped data (``drake_synergy/data``) are written by
``write_default_synergies``; ``data/README.md`` describes the derivation.

Frames and conventions: every position is in the palm frame P of the hand
(fingers along +y, the palm side is -z, the thumb on the -x side); lengths
in m, angles in rad.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, ModelInstanceIndex
from pydrake.systems.framework import Context
from scipy.optimize import least_squares

from drake_synergy.hands import kinematics, models
from drake_synergy.hands.hand_definitions import TIP_RADII
from drake_synergy.replay import write_atomically
from drake_synergy.synergies.basis import PARADIGMATIC_JOINT_NAMES, SynergyBasis, pca

GRASP_TYPES = (
    "bipodal",
    "tripodal",
    "sphere_five_finger",
    "cylinder_five_finger",
    "lateral",
)
# Object shapes, named relative to the hand so that the catalogue fits other
# hands: "across" = perpendicular to the fingers and parallel to the palm
# (the paradigmatic palm's x), "normal" = along the palm normal (its z). A
# plate's normal is across the palm.
SHAPES = ("sphere", "cylinder_across", "cylinder_normal", "plate")
# Radius of the paradigmatic hand's fingertip spheres and phalanx capsules.
TIP_RADIUS = TIP_RADII["paradigmatic_hand"]
# A cylinder along the palm normal is a disc (a lid) of this thickness (m),
# touched on its rim at mid-height.
DISC_THICKNESS = 0.024

HAND_NAME = "paradigmatic_hand"
POSTURES_FILE = "paradigmatic_postures.csv"
SYNERGIES_FILE = "paradigmatic_synergies.csv"
MEAN_FILE = "paradigmatic_mean.csv"
# Principal components written to the synergy file: all 16 of the coupled
# posture space (the 4 DIP joints follow their PIP joints, so the postures
# span at most 20 - 4 directions; the last 4 of 20 carry no variance).
SHIPPED_SYNERGIES = 16
NUMBER_FORMAT = "%.12e"

# DIP = 2/3 PIP on every long finger: the coupling of the human finger that
# the paradigmatic-hand synergies of the literature obey.
DIP_PIP_RATIO = 2.0 / 3.0
_LONG_FINGERS = ("index", "middle", "ring", "little")
_FIVE_FINGERS = ("thumb",) + _LONG_FINGERS


@dataclasses.dataclass(frozen=True)
class GraspTask:
    """One grasp of the catalogue.

    Attributes:
        name: unique task name.
        grasp_type: one of GRASP_TYPES.
        shape: one of SHAPES.
        size: centre-to-surface distance (m): the radius of a sphere or
            cylinder, half the thickness of a plate.
        fingers: the fingers in contact, thumb first (for "lateral", the
            index touches with the radial side of its middle phalanx).
    """

    name: str
    grasp_type: str
    shape: str
    size: float
    fingers: tuple[str, ...]

    def __post_init__(self):
        if self.grasp_type not in GRASP_TYPES:
            raise ValueError(
                f"grasp_type must be one of {list(GRASP_TYPES)}, "
                f"got {self.grasp_type!r}"
            )
        if self.shape not in SHAPES:
            raise ValueError(f"shape must be one of {list(SHAPES)}, got {self.shape!r}")
        if not self.size > 0.0:
            raise ValueError(f"size must be > 0 m, got {self.size}")
        unknown = set(self.fingers) - set(_FIVE_FINGERS)
        if not self.fingers or self.fingers[0] != "thumb" or unknown:
            raise ValueError(
                f"fingers must start with 'thumb' and name fingers of "
                f"{list(_FIVE_FINGERS)}, got {self.fingers}"
            )


def _family(prefix, grasp_type, shape, fingers, sizes_mm):
    # Names carry the size: "r" a radius, "h" a plate's half thickness.
    letter = "h" if shape == "plate" else "r"
    return [
        GraspTask(f"{prefix}_{letter}{size}mm", grasp_type, shape, size * 1e-3, fingers)
        for size in sizes_mm
    ]


def _catalogue() -> tuple[GraspTask, ...]:
    five, pinch = _FIVE_FINGERS, ("thumb", "index")
    tripod = ("thumb", "index", "middle")
    power = "cylinder_five_finger"
    return tuple(
        _family("sphere", "sphere_five_finger", "sphere", five, range(20, 50, 5))
        + _family("cylinder_across", power, "cylinder_across", five, range(15, 45, 5))
        + _family("cylinder_normal", power, "cylinder_normal", five, range(20, 50, 5))
        + _family("pinch", "bipodal", "sphere", pinch, range(5, 35, 5))
        + _family("tripod", "tripodal", "sphere", tripod, range(10, 40, 5))
        + _family("lateral", "lateral", "plate", pinch, range(1, 7))
    )


# The grasp catalogue: 36 tasks in a fixed order (the row order of the
# shipped posture file).
GRASP_TASKS = _catalogue()


@dataclasses.dataclass(frozen=True, eq=False)
class GraspPosture:
    """A solved grasp.

    Attributes:
        task: the grasp task.
        q: joint angles (rad), shape (20,), in ``spec.joint_names`` order.
        p_PO: object centre in the palm frame (m), shape (3,).
        residual: largest |distance to the object surface - TIP_RADIUS|
            over the contacts (m).
        fingertip_positions: ``<finger>_tip`` positions in the palm frame,
            shape (5, 3), in finger order.
    """

    task: GraspTask
    q: np.ndarray
    p_PO: np.ndarray
    residual: float
    fingertip_positions: np.ndarray

    @property
    def X_PO(self) -> RigidTransform:
        """Object pose in the palm frame; a cylinder's axis is the object
        frame's z (Drake's convention), a plate's normal its x."""
        rotation = (
            RotationMatrix.MakeYRotation(np.pi / 2)
            if self.task.shape == "cylinder_across"
            else RotationMatrix()
        )
        return RigidTransform(rotation, self.p_PO)


# Postures of the regulariser (rad), per joint kind: a relaxed, slightly
# flexed hand, and a curled finger (the fingers outside a lateral grip).
_RELAXED = {
    "thumb_1": -0.6,
    "thumb_2": 0.6,
    "thumb_3": 0.2,
    "thumb_4": 0.0,
    "abd": 0.0,
    "mcp": 0.35,
    "pip": 0.45,
}
_CURLED = {"abd": 0.0, "mcp": 1.2, "pip": 1.3}
# Fixed starts of the search: thumb joints, then (abd, mcp, pip) of each
# finger in contact.
_START_THUMB = {"lateral": (-0.2, 0.5, 0.3, 0.0)}
_START_FINGER = {"lateral": (0.0, 1.0, 1.2)}
_DEFAULT_START_THUMB = (-0.9, 1.0, 0.3, 0.2)
_DEFAULT_START_FINGER = (0.0, 0.6, 0.6)

# Residual weights. 1 mm of contact error weighs like 10 rad of posture
# change, so the contacts hold to ~1e-6 m while the posture stays as relaxed
# as the grasp allows.
W_CONTACT = 1.0e3  # 1/m
# On the squared penetration depth of a phalanx: a quadratic penalty keeps
# the gradient continuous (a plain hinge stalls the Gauss-Newton steps).
W_CLEAR = 1.0e5  # 1/m^2
W_ALIGN = 1.0e2  # 1/m: lateral-grip opposition, disc-grip contact height
W_POSTURE = 1.0e-1  # 1/rad: fingers in contact (and the thumb)
W_IDLE = 1.0e-1  # 1/rad: fingers outside the grasp
W_PLACE = 1.0  # 1/m: weak pull of the object centre to its nominal point
W_PALM = 1.0e3  # 1/m: power grasps hold the object at a set gap off the palm
W_DISC = 10.0  # 1/m: the disc stays centred under the palm
# How far (m) the object centre may leave its nominal point along each axis.
_OBJECT_BOX = 0.04
# Half thickness of the palm (m): the palm's face is at z = -_PALM_FACE.
_PALM_FACE = 0.010
# Gap (m) between the palm's face and the object in the power grasps.
_PALM_GAP = {"sphere": 0.008, "cylinder_across": 0.003, "cylinder_normal": 0.025}
# The thumb's base (palm y, m): the disc's near rim sits just ahead of it.
_THUMB_BASE_Y = 0.045
# Phalanx points kept clear of the object, as fractions of each phalanx
# (proximal, middle, distal): its proximal joint, and the middle of the
# first two (the distal phalanx ends in the tip sphere).
_CLEARANCE_FRACTIONS = ((0.0, 0.5), (0.0, 0.5), (0.0,))
# Typical step sizes of the unknowns: 1 rad per joint, 2 cm for the object.
_X_SCALE = np.concatenate([np.ones(16), np.full(3, 0.02)])
_MAX_EVALUATIONS = 3000


def independent_joint_names() -> tuple[str, ...]:
    """The 16 joints the posture search varies (all but the DIP joints)."""
    return tuple(n for n in PARADIGMATIC_JOINT_NAMES if not n.endswith("_dip"))


def coupling_matrix() -> np.ndarray:
    """C (20 x 16) with q = C q_ind: the DIP joints follow DIP = 2/3 PIP.

    q_ind holds the thumb's 4 joints and, per long finger, abduction, MCP and
    PIP (``independent_joint_names`` order).
    """
    independent = independent_joint_names()
    C = np.zeros((len(PARADIGMATIC_JOINT_NAMES), len(independent)))
    for row, name in enumerate(PARADIGMATIC_JOINT_NAMES):
        if name.endswith("_dip"):
            C[row, independent.index(name.replace("_dip", "_pip"))] = DIP_PIP_RATIO
        else:
            C[row, independent.index(name)] = 1.0
    return C


def flexion_weights() -> np.ndarray:
    """Weights (20,) marking the flexion joints: thumb_2, thumb_3 and every
    long finger's MCP, PIP and DIP (1), the rest (0). Positive synergy-1
    activation flexes them on balance (the hand closes)."""
    return np.array(
        [
            1.0
            if name in ("thumb_2", "thumb_3") or name.endswith(("_mcp", "_pip", "_dip"))
            else 0.0
            for name in PARADIGMATIC_JOINT_NAMES
        ]
    )


def _joint_kind(name: str) -> str:
    return name if name.startswith("thumb") else name.split("_", 1)[1]


def _posture_targets(task: GraspTask) -> tuple[np.ndarray, np.ndarray]:
    """Regulariser targets and weights over the independent joints."""
    idle_posture = _CURLED if task.grasp_type == "lateral" else _RELAXED
    target, weight = [], []
    for name in independent_joint_names():
        employed = name.split("_", 1)[0] in task.fingers
        target.append((_RELAXED if employed else idle_posture)[_joint_kind(name)])
        weight.append(W_POSTURE if employed else W_IDLE)
    return np.array(target), np.array(weight)


def _initial_guess(task: GraspTask) -> np.ndarray:
    """The fixed start of the search (independent joints) of a task."""
    guess = list(_START_THUMB.get(task.grasp_type, _DEFAULT_START_THUMB))
    idle = _CURLED if task.grasp_type == "lateral" else _RELAXED
    for finger in _LONG_FINGERS:
        if finger in task.fingers:
            guess.extend(_START_FINGER.get(task.grasp_type, _DEFAULT_START_FINGER))
        else:
            guess.extend((idle["abd"], idle["mcp"], idle["pip"]))
    return np.array(guess)


def object_placement(task: GraspTask) -> tuple[np.ndarray, np.ndarray]:
    """Nominal object centre p_PO (m) under the palm, and the per-axis
    weights (1/m) of the pull towards it.

    Power grasps (five fingers) hold the object a few mm off the palm's face
    (a strong pull along the palm normal), the disc centred under the palm;
    otherwise the pull is weak and the fingers place the object. The search
    keeps the centre within +-4 cm of the nominal point along each axis.
    """
    size = task.size
    weak = np.full(3, W_PLACE)
    if task.grasp_type == "lateral":
        # Beside the radial side of the curled index's middle phalanx.
        return np.array([-0.024 - TIP_RADIUS - size, 0.085, -0.045]), weak
    if task.grasp_type in ("bipodal", "tripodal"):
        # Near the tips of the half-flexed index and the opposed thumb.
        return np.array([-0.02, 0.09, -(size + 0.04)]), weak
    gap = _PALM_FACE + _PALM_GAP[task.shape]
    if task.shape == "cylinder_normal":
        # The thumb reaches down to the near rim, the fingers over the far one.
        nominal = [-0.008, _THUMB_BASE_Y + size + 0.015, -(gap + DISC_THICKNESS / 2)]
        return np.array(nominal), np.array([W_DISC, W_DISC, W_PALM])
    return np.array([-0.008, 0.075, -(gap + size)]), np.array(
        [W_PLACE, W_PLACE, W_PALM]
    )


def _object_bounds(task: GraspTask) -> tuple[np.ndarray, np.ndarray]:
    nominal, _ = object_placement(task)
    lower, upper = nominal - _OBJECT_BOX, nominal + _OBJECT_BOX
    if task.shape != "plate":
        # The object stays below the palm's face.
        depth = DISC_THICKNESS / 2 if task.shape == "cylinder_normal" else task.size
        upper[2] = min(upper[2], -(_PALM_FACE + depth))
    return lower, upper


def surface_distance(task: GraspTask, p_PQ, p_PO, side: float = 1.0):
    """Distance from a point Q to the object's surface, and its gradient with
    respect to p_PQ (the gradient with respect to p_PO is its negative).

    Spheres and the cylinder across the palm (a long bar) are exact; for the
    disc along the palm normal it is the distance to the rim's cylinder; a
    plate's is signed, ``side`` (+1 or -1) naming the side of its normal
    (palm x) on which Q lies.

    Args:
        task: the grasp (its shape and size).
        p_PQ: the point, shape (3,), palm frame (m).
        p_PO: the object centre, shape (3,), palm frame (m).
        side: +1 or -1, for plates.
    """
    u = np.asarray(p_PQ, dtype=float) - p_PO
    if task.shape == "plate":
        return side * u[0] - task.size, np.array([side, 0.0, 0.0])
    if task.shape == "cylinder_across":
        u[0] = 0.0
    elif task.shape == "cylinder_normal":
        u[2] = 0.0
    norm = np.linalg.norm(u)
    # On the centre (or axis) the distance has no gradient; any unit
    # direction would do, zero keeps the step finite.
    gradient = u / norm if norm > 1e-12 else np.zeros(3)
    return norm - task.size, gradient


def _clearance_distance(task: GraspTask, p_PQ, p_PO):
    """Like surface_distance, for keeping the phalanges out: the disc is
    closed by its faces (the larger of its radial and axial distances)."""
    radial, gradient = surface_distance(task, p_PQ, p_PO)
    if task.shape != "cylinder_normal":
        return radial, gradient
    axial = abs(p_PQ[2] - p_PO[2]) - DISC_THICKNESS / 2
    if axial > radial:
        return axial, np.array([0.0, 0.0, np.sign(p_PQ[2] - p_PO[2])])
    return radial, gradient


def _phalanx_frames(plant, spec, instance, finger):
    """(body frame, far end in it) of a finger's three phalanges: the child
    bodies of its last three joints, each ending at the next joint or (the
    distal one) at the tip frame."""
    joints = [
        plant.GetJointByName(name, instance)
        for name in spec.joint_names
        if name.startswith(f"{finger}_")
    ]
    ends = [j.frame_on_parent() for j in joints[2:]]
    ends.append(plant.GetFrameByName(f"{finger}_tip", instance))
    return [
        (joint.child_body().body_frame(), end.GetFixedPoseInBodyFrame().translation())
        for joint, end in zip(joints[1:], ends, strict=True)
    ]


def _clearance_points(plant, spec, instance, task):
    """(frame, points (3, k)) kept clear of the object: points along every
    phalanx, and the tips of the fingers outside the grasp."""
    result = []
    for finger in spec.fingers:
        phalanges = _phalanx_frames(plant, spec, instance, finger)
        for (frame, end), fractions in zip(
            phalanges, _CLEARANCE_FRACTIONS, strict=True
        ):
            result.append((frame, np.array([s * end for s in fractions]).T))
        if finger not in task.fingers:
            tip = plant.GetFrameByName(f"{finger}_tip", instance)
            result.append((tip, np.zeros((3, 1))))
    return result


class _GraspProblem:
    """Residuals and Jacobian of one grasp task; the unknowns x are the 16
    independent joint angles and the object centre p_PO."""

    def __init__(self, task, plant, context, spec, instance):
        self.task = task
        self.plant = plant
        self.context = context
        self.spec = spec
        self.instance = instance
        self.palm = plant.GetFrameByName("palm", instance)
        self.C = coupling_matrix()
        self.columns = kinematics.hand_velocity_columns(plant, spec, instance)
        self.position_indices = np.array(
            [
                plant.GetJointByName(name, instance).position_start()
                for name in spec.joint_names
            ]
        )
        self.target, self.weight = _posture_targets(task)
        self.nominal, self.place_weight = object_placement(task)
        self.lateral = task.grasp_type == "lateral"
        # A lateral grip presses the plate on the radial (-x) side of the
        # index's middle phalanx, at the middle of its axis.
        index_pip = plant.GetJointByName("index_pip", instance)
        index_dip = plant.GetJointByName("index_dip", instance)
        self.side_frame = index_pip.child_body().body_frame()
        self.side_point = 0.5 * (
            index_dip.frame_on_parent().GetFixedPoseInBodyFrame().translation()
        ).reshape(3, 1)
        self.clearance = (
            []
            if task.shape == "plate"
            else _clearance_points(plant, spec, instance, task)
        )
        self._x = None

    def q(self, x):
        return self.C @ x[:16]

    def _points(self, frame, points):
        """Positions (k, 3) and Jacobians (k, 3, 16) w.r.t. q_ind of points
        fixed in ``frame``."""
        p = self.plant.CalcPointsPositions(self.context, frame, points, self.palm)
        J = self.plant.CalcJacobianTranslationalVelocity(
            self.context, JacobianWrtVariable.kV, frame, points, self.palm, self.palm
        )[:, self.columns]
        return p.T, J.reshape(-1, 3, J.shape[1]) @ self.C

    def _update(self, x):
        if self._x is not None and np.array_equal(x, self._x):
            return
        self._x = x.copy()
        positions = self.plant.GetPositions(self.context).copy()
        positions[self.position_indices] = self.q(x)
        self.plant.SetPositions(self.context, positions)
        self.tips = kinematics.fingertip_positions(
            self.plant, self.context, self.spec, self.instance, self.palm
        )
        J_tips = (
            kinematics.fingertip_jacobian(
                self.plant, self.context, self.spec, self.instance, self.palm
            ).reshape(-1, 3, len(self.spec.joint_names))
            @ self.C
        )
        # (point, Jacobian, side of a plate) per contact.
        self.contacts = []
        for finger in self.task.fingers:
            if self.lateral and finger == "index":
                p, J = self._points(self.side_frame, self.side_point)
                self.contacts.append((p[0], J[0], 1.0))
            else:
                i = self.spec.finger_index(finger)
                self.contacts.append((self.tips[i], J_tips[i], -1.0))
        self.clearance_points = [self._points(f, p) for f, p in self.clearance]

    def contact_errors(self, x):
        """Distance to the object surface minus TIP_RADIUS per contact (m)."""
        self._update(x)
        return np.array(
            [
                surface_distance(self.task, p, x[16:], side)[0] - TIP_RADIUS
                for p, _, side in self.contacts
            ]
        )

    def _penetrations(self, x):
        """(depth <= 0, gradient d/dp or None, Jacobian) per clearance point."""
        result = []
        for points, jacobians in self.clearance_points:
            for p, J in zip(points, jacobians, strict=True):
                distance, gradient = _clearance_distance(self.task, p, x[16:])
                depth = distance - TIP_RADIUS
                result.append((min(depth, 0.0), gradient if depth < 0 else None, J))
        return result

    def _alignment(self, c):
        if self.lateral:
            # The thumb presses straight across the plate onto the index.
            return (self.contacts[0][0] - self.contacts[1][0])[1:]
        if self.task.shape == "cylinder_normal":
            # The fingertips touch the disc's rim at its mid-height.
            return np.array([p[2] - c[2] for p, _, _ in self.contacts])
        return np.zeros(0)

    def _alignment_jacobian(self):
        if self.lateral:
            difference = self.contacts[0][1] - self.contacts[1][1]
            return np.hstack([difference[1:], np.zeros((2, 3))])
        if self.task.shape == "cylinder_normal":
            return np.array(
                [np.concatenate([J[2], [0.0, 0.0, -1.0]]) for _, J, _ in self.contacts]
            )
        return np.zeros((0, 19))

    def residuals(self, x):
        self._update(x)
        c = x[16:]
        depths = np.array([depth for depth, _, _ in self._penetrations(x)])
        return np.concatenate(
            [
                W_CONTACT * self.contact_errors(x),
                W_CLEAR * depths**2,
                W_ALIGN * self._alignment(c),
                self.weight * (x[:16] - self.target),
                self.place_weight * (c - self.nominal),
            ]
        )

    def jacobian(self, x):
        self._update(x)
        c = x[16:]
        rows = []
        for p, J, side in self.contacts:
            _, gradient = surface_distance(self.task, p, c, side)
            rows.append(W_CONTACT * np.concatenate([gradient @ J, -gradient]))
        for depth, gradient, J in self._penetrations(x):
            if gradient is None:
                rows.append(np.zeros(19))
            else:
                scale = 2.0 * W_CLEAR * depth
                rows.append(scale * np.concatenate([gradient @ J, -gradient]))
        return np.vstack(
            [
                np.array(rows).reshape(-1, 19),
                W_ALIGN * self._alignment_jacobian(),
                np.diag(np.concatenate([self.weight, self.place_weight])),
            ]
        )


def _joint_bounds(plant, instance) -> tuple[np.ndarray, np.ndarray]:
    joints = [plant.GetJointByName(n, instance) for n in independent_joint_names()]
    lower = np.array([j.position_lower_limits()[0] for j in joints])
    upper = np.array([j.position_upper_limits()[0] for j in joints])
    return lower, upper


def solve_posture(
    task: GraspTask,
    plant: MultibodyPlant,
    context: Context,
    spec: models.HandSpec,
    instance: ModelInstanceIndex,
) -> GraspPosture:
    """Finds the paradigmatic-hand posture of one grasp task.

    Minimises, within the joint limits (``scipy.optimize.least_squares``,
    analytic Jacobian), the stacked residuals
        W_CONTACT (d_i(q, p_PO) - TIP_RADIUS)   per contact i,
        W_CLEAR min(0, d_k(q, p_PO) - TIP_RADIUS)^2   per phalanx point k,
        W_ALIGN (thumb - index) in the plate's plane   (lateral grip),
        W_ALIGN (z_i - z_PO)   per contact   (disc grip),
        w_j (q_j - q_target,j)   per independent joint,
        w_place (p_PO - p_nominal)   (see ``object_placement``),
    where d_i is the distance from the i-th fingertip-sphere centre (for a
    lateral grip's index: the axis of the middle phalanx) to the object
    surface, and the phalanx points (joints and mid-phalanges, radius
    TIP_RADIUS) keep the fingers out of the object. q_target is a relaxed,
    slightly flexed hand; fingers outside a lateral grip are pulled to a
    curled posture instead. The DIP joints are not unknowns: q = C q_ind
    holds DIP = 2/3 PIP exactly. The thumb's joints stay uncoupled (its last
    joint turns the distal phalanx sideways in this model, not in the
    flexion plane). The search starts from a fixed guess per grasp type, so
    it is deterministic.

    Args:
        task: the grasp.
        plant: a finalized plant holding the paradigmatic hand.
        context: the plant's context (its hand positions are overwritten).
        spec: ``models.hand_spec("paradigmatic_hand")``.
        instance: the hand's model instance.

    Returns:
        The posture, with the contact residual measured at the solution.
    """
    if spec.joint_names != PARADIGMATIC_JOINT_NAMES:
        raise ValueError(
            f"spec must be the {HAND_NAME}'s (joints {list(PARADIGMATIC_JOINT_NAMES)}"
            f"), got {spec.name}"
        )
    problem = _GraspProblem(task, plant, context, spec, instance)
    q_lower, q_upper = _joint_bounds(plant, instance)
    c_lower, c_upper = _object_bounds(task)
    lower = np.concatenate([q_lower, c_lower])
    upper = np.concatenate([q_upper, c_upper])
    x0 = np.clip(
        np.concatenate([_initial_guess(task), object_placement(task)[0]]), lower, upper
    )
    solution = least_squares(
        problem.residuals,
        x0,
        jac=problem.jacobian,
        bounds=(lower, upper),
        method="trf",
        x_scale=_X_SCALE,
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=_MAX_EVALUATIONS,
    )
    x = solution.x
    errors = problem.contact_errors(x)
    return GraspPosture(
        task=task,
        q=problem.q(x),
        p_PO=x[16:].copy(),
        residual=float(np.max(np.abs(errors))),
        fingertip_positions=problem.tips.copy(),
    )


def make_hand_plant():
    """A finalized plant with the paradigmatic hand, palm welded at the
    world origin; returns (plant, context, spec, instance)."""
    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, HAND_NAME)
    plant.Finalize()
    return plant, plant.CreateDefaultContext(), models.hand_spec(HAND_NAME), instance


def generate_postures(
    tasks: tuple[GraspTask, ...] = GRASP_TASKS,
) -> tuple[np.ndarray, tuple[GraspTask, ...], np.ndarray]:
    """Solves every task.

    Returns:
        (postures, tasks, residuals): joint angles (m, 20), one task a row;
        the tasks; each posture's contact residual (m,), in m.
    """
    plant, context, spec, instance = make_hand_plant()
    solved = [solve_posture(t, plant, context, spec, instance) for t in tasks]
    return (
        np.array([s.q for s in solved]),
        tuple(tasks),
        np.array([s.residual for s in solved]),
    )


def derive_synergies(postures: np.ndarray, n: int) -> SynergyBasis:
    """The first n principal components of paradigmatic-hand postures (m, 20);
    positive synergy-1 activation closes the hand (see ``flexion_weights``)."""
    return pca(
        postures,
        n,
        joint_names=PARADIGMATIC_JOINT_NAMES,
        source=f"PCA of {len(postures)} grasp postures of the {HAND_NAME} "
        "(drake_synergy.grasp_postures)",
        flexion_weights=flexion_weights(),
    )


def _format_row(values) -> str:
    return ",".join(NUMBER_FORMAT % v for v in values)


def postures_text(postures: np.ndarray, tasks: tuple[GraspTask, ...]) -> str:
    """CSV text, one row per task: name, grasp type, then q1..q20 (rad).
    ``numpy.loadtxt(path, delimiter=",", usecols=range(2, 22))`` reads the
    angles back."""
    lines = [
        f"# Grasp postures of the {HAND_NAME} (rad), one task a row "
        "(drake_synergy.grasp_postures)",
        "# task,grasp_type," + ",".join(PARADIGMATIC_JOINT_NAMES),
    ]
    lines.extend(
        f"{task.name},{task.grasp_type}," + _format_row(q)
        for task, q in zip(tasks, postures, strict=True)
    )
    return "\n".join(lines) + "\n"


def synergies_text(basis: SynergyBasis) -> str:
    """CSV text of S: one row per joint q1..q20, one column per synergy; the
    comment lines hold the provenance and the explained-variance fractions."""
    lines = [
        f"# drake_synergy default synergies: {basis.source}",
        "# explained_variance," + _format_row(basis.explained_variance),
        "# rows: " + ",".join(basis.joint_names),
    ]
    lines.extend(_format_row(row) for row in basis.S)
    return "\n".join(lines) + "\n"


def mean_text(basis: SynergyBasis) -> str:
    """CSV text of the mean posture: one row of q1..q20 (rad)."""
    return (
        f"# Mean grasp posture of the {HAND_NAME} (rad): "
        + ",".join(basis.joint_names)
        + "\n"
        + _format_row(basis.mean)
        + "\n"
    )


@dataclasses.dataclass(frozen=True, eq=False)
class GenerationResult:
    """What ``write_default_synergies`` wrote and found."""

    paths: tuple[Path, ...]
    basis: SynergyBasis
    tasks: tuple[GraspTask, ...]
    residuals: np.ndarray


def write_default_synergies(output_dir, n: int = SHIPPED_SYNERGIES) -> GenerationResult:
    """Solves the catalogue and writes the posture, synergy and mean files
    (each atomically: a temporary file beside it, then a rename).

    Args:
        output_dir: an existing, writable folder.
        n: principal components to write, 1 <= n <= 20.
    """
    folder = Path(output_dir)
    if not folder.is_dir():
        raise ValueError(f"output_dir must be an existing folder, got {folder}")
    postures, tasks, residuals = generate_postures()
    basis = derive_synergies(postures, n)
    paths = (
        write_atomically(folder / POSTURES_FILE, postures_text(postures, tasks)),
        write_atomically(folder / SYNERGIES_FILE, synergies_text(basis)),
        write_atomically(folder / MEAN_FILE, mean_text(basis)),
    )
    return GenerationResult(paths, basis, tasks, residuals)
