"""Grasp postures of the paradigmatic hand, one per task of the catalogue.

Each posture is a bounded nonlinear least-squares fit of the fingertip
spheres to the object surface (the phalanges kept clear of it, the other
joints as relaxed as the grasp allows). Every position is in the palm frame
P (fingers along +y, the palm side is -z, the thumb on the -x side); m, rad.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable, ModelInstanceIndex
from pydrake.systems.framework import Context
from scipy.optimize import least_squares

from drake_synergy.hands import kinematics, models
from drake_synergy.synergies.basis import PARADIGMATIC_JOINT_NAMES
from drake_synergy.synergies.grasp_tasks import (
    _LONG_FINGERS,
    DIP_PIP_RATIO,
    GRASP_TASKS,
    HAND_NAME,
    TIP_RADIUS,
    GraspPosture,
    GraspTask,
    _clearance_distance,
    _object_bounds,
    object_placement,
    surface_distance,
)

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
