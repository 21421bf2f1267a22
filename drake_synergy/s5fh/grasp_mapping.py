"""Human grasps mapped onto the S5FH by their fingertips (Ficuciello et al. §III).

Every grasp posture of the paradigmatic human hand
(``drake_synergy.synergies.grasp_postures``) is carried into the S5FH palm
frame by a similarity transform p_r = c_r + s R (p_h - c_h) fitted on the
knuckle rows, and its employed fingertips are the targets of a bounded
least-squares inverse kinematics in the 9 motor positions m (motor Jacobian
J_hm = J_h S_m of eq. (2)). The Jacobian is tall (15 x 9 for a five-finger
grasp) and the thumb, middle and little fingertips each move on a 2-D
surface, so the fit is approximate: the residuals are part of the result.

Frames and units: positions in the S5FH palm base frame (fingers along +y,
flexion towards +z, thumb on the +x side) unless named human; m, rad.
Motors in the column order of S_m (m1 thumb opposition ... m9 spread).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from scipy.optimize import least_squares

from drake_synergy.hands import kinematics, models
from drake_synergy.synergies import grasp_postures

HAND_NAME = "schunk_s5fh"


# Half turn about the palms' common y axis (the fingers' direction): takes
# the human palm's flexion side (-z) and thumb side (-x) onto the S5FH's
# (+z, +x).
R_HUMAN_TO_S5FH = np.diag([-1.0, 1.0, -1.0])
R_HUMAN_TO_S5FH.flags.writeable = False
# The homologous points of the two hands: the MCP flexion axes of the long
# fingers (the knuckle row). The thumbs are left out: the human thumb's base
# is its CMC joint inside the palm, the S5FH's its opposition axis in front
# of it.
KNUCKLE_FINGERS = ("index", "middle", "ring", "little")
# Weight (m/rad) of the pull of the free motors towards 0: 1 rad of motor
# weighs like 0.1 mm of fingertip error, enough to make the solution unique
# where J_hm loses rank, too little to move a reachable fit.
REGULARISATION = 1.0e-4


_SOLVER_TOLERANCE = 1e-12
_MAX_EVALUATIONS = 2000


def _read_only(values) -> np.ndarray:
    array = np.array(values, dtype=float)
    array.flags.writeable = False
    return array


class S5fhMotorKinematics:
    """Fingertips of the S5FH as functions of its 9 motor positions.

    A private plant of the hand with the palm at the world origin (so world
    = palm frame), posed at q = S_m m (eq. (1) with q0 = 0).

    Attributes:
        spec: the hand's HandSpec.
        lower, upper: the motor range (9,), rad: the leader joints' limits
            divided by S_m[leader_k, k].
        moves_finger: (9, 5) booleans, motor k moves fingertip f.
    """

    def __init__(self):
        spec = models.hand_spec(HAND_NAME)
        plant = MultibodyPlant(time_step=0.0)
        instance = models.add_hand(plant, HAND_NAME)
        plant.Finalize()
        self.spec = spec
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self._fingertips = kinematics.FingertipKinematics(plant, spec, instance)
        # q = S_q m in the plant's position order.
        self._S_q = np.zeros((plant.num_positions(), spec.S_m.shape[1]))
        for j, name in enumerate(spec.joint_names):
            start = plant.GetJointByName(name, instance).position_start()
            self._S_q[start] = spec.S_m[j]
        leaders = [plant.GetJointByName(n, instance) for n in spec.motor_joint_names]
        ratios = np.array(
            [
                spec.S_m[spec.joint_names.index(joint.name()), k]
                for k, joint in enumerate(leaders)
            ]
        )
        self.lower = _read_only(
            [j.position_lower_limits()[0] for j in leaders] / ratios
        )
        self.upper = _read_only(
            [j.position_upper_limits()[0] for j in leaders] / ratios
        )
        self.moves_finger = self._motor_finger_incidence(instance)

    def _motor_finger_incidence(self, instance) -> np.ndarray:
        plant, spec = self.plant, self.spec
        tip_bodies = [
            plant.GetFrameByName(name, instance).body().index()
            for name in spec.tip_frames
        ]
        incidence = np.zeros((spec.S_m.shape[1], len(tip_bodies)), dtype=bool)
        for k in range(spec.S_m.shape[1]):
            joints = [
                plant.GetJointByName(spec.joint_names[j], instance).index()
                for j in np.flatnonzero(spec.S_m[:, k])
            ]
            moved = set(plant.GetBodiesKinematicallyAffectedBy(joints))
            incidence[k] = [body in moved for body in tip_bodies]
        incidence.flags.writeable = False
        return incidence

    def set_motors(self, m) -> None:
        """Poses the plant at q = S_m m (m (9,), rad)."""
        self.plant.SetPositions(self.context, self._S_q @ m)

    def tips(self, m) -> np.ndarray:
        """Fingertip positions (5, 3) at motors m, palm frame (m)."""
        self.set_motors(m)
        return self._fingertips.positions(self.context)

    def motor_jacobian(self, m) -> np.ndarray:
        """J_hm = J_h S_m (15, 9) at motors m, eq. (2)."""
        self.set_motors(m)
        return self._fingertips.jacobian(self.context) @ self.spec.S_m


@dataclasses.dataclass(frozen=True, eq=False)
class SimilarityTransform:
    """p_r = c_r + scale R (p_h - c_h): human palm frame to S5FH palm frame.

    Attributes:
        rotation: R (3, 3).
        scale: s > 0.
        c_h: the centre in the human palm frame (3,), m.
        c_r: its image in the S5FH palm frame (3,), m.
    """

    rotation: np.ndarray
    scale: float
    c_h: np.ndarray
    c_r: np.ndarray

    def apply(self, points_h) -> np.ndarray:
        """Maps points (..., 3) of the human palm frame."""
        points_h = np.asarray(points_h, dtype=float)
        if points_h.shape[-1:] != (3,):
            raise ValueError(f"points_h must have shape (..., 3), got {points_h.shape}")
        return self.c_r + self.scale * (points_h - self.c_h) @ self.rotation.T


def _knuckles_and_lengths(plant, context, spec, instance):
    """MCP joint origins (4, 3) of the long fingers and their straight
    lengths |tip - MCP| (4,) at q = 0, palm frame."""
    plant.SetPositions(context, instance, np.zeros(plant.num_positions(instance)))
    palm = plant.GetFrameByName("palm", instance)
    knuckles = np.array(
        [
            plant.CalcPointsPositions(
                context,
                plant.GetJointByName(f"{finger}_mcp", instance).frame_on_child(),
                np.zeros(3),
                palm,
            ).ravel()
            for finger in KNUCKLE_FINGERS
        ]
    )
    tips = kinematics.fingertip_positions(plant, context, spec, instance, palm)
    rows = [spec.finger_index(finger) for finger in KNUCKLE_FINGERS]
    return knuckles, np.linalg.norm(tips[rows] - knuckles, axis=1)


def palm_similarity() -> SimilarityTransform:
    """The human-to-S5FH similarity transform, from the two models at q = 0.

    c_h and c_r are the centroids of the long fingers' MCP joint origins
    (the knuckle rows), s the ratio of the mean straight lengths (MCP joint
    to fingertip) of the long fingers, R = ``R_HUMAN_TO_S5FH``.
    """
    human = grasp_postures.make_hand_plant()
    robot = MultibodyPlant(time_step=0.0)
    instance = models.add_hand(robot, HAND_NAME)
    robot.Finalize()
    knuckles_h, lengths_h = _knuckles_and_lengths(*human)
    knuckles_r, lengths_r = _knuckles_and_lengths(
        robot, robot.CreateDefaultContext(), models.hand_spec(HAND_NAME), instance
    )
    return SimilarityTransform(
        rotation=R_HUMAN_TO_S5FH,
        scale=float(lengths_r.mean() / lengths_h.mean()),
        c_h=_read_only(knuckles_h.mean(axis=0)),
        c_r=_read_only(knuckles_r.mean(axis=0)),
    )


def _finger_rows(spec, fingers) -> np.ndarray:
    return np.array([spec.finger_index(finger) for finger in fingers])


def free_motors(calculator: S5fhMotorKinematics, fingers) -> np.ndarray:
    """Indices of the motors that move at least one of ``fingers``."""
    rows = _finger_rows(calculator.spec, fingers)
    return np.flatnonzero(calculator.moves_finger[:, rows].any(axis=1))


def solve_motor_grasp(
    calculator: S5fhMotorKinematics, targets, fingers
) -> tuple[np.ndarray, np.ndarray]:
    """Motor positions that best place the employed fingertips on targets.

    The approximate solution of the tall inverse kinematics problem of §III:
    minimises, within the motor range,
        sum_f |x_f(m) - x*_f|^2 + REGULARISATION^2 |m_free|^2
    over the employed fingers f, with x(m) the forward kinematics of
    q = S_m m. Only the motors that move an employed finger are unknowns;
    the others stay at 0, the minimiser of any pull towards 0, as nothing
    else constrains them. The search (trust-region reflective, Jacobian
    J_hm = J_h S_m of eq. (2)) starts from m = 0, so it is deterministic.
    Its stationarity condition J_hmᵀ (x* - x) = 0 on the free motors (away
    from the bounds, up to the REGULARISATION term) is the equilibrium of
    the CLIK iteration
    ṁ = J_hm⁺ K (x* - x) with which the paper maps human fingertips; the
    solver adds the motor range.

    Args:
        calculator: the S5FH's motor kinematics.
        targets: fingertip targets (5, 3), palm frame (m); rows of fingers
            outside ``fingers`` are ignored.
        fingers: the employed fingers (names of ``spec.fingers``).

    Returns:
        (m (9,), the employed fingertips' position errors |x_f - x*_f| (m),
        in ``fingers`` order).
    """
    targets = np.asarray(targets, dtype=float)
    n_fingers = calculator.spec.num_fingers
    if targets.shape != (n_fingers, 3) or not np.all(np.isfinite(targets)):
        raise ValueError(
            f"targets must be finite with shape ({n_fingers}, 3), got {targets.shape}"
        )
    if len(fingers) == 0 or len(set(fingers)) != len(fingers):
        raise ValueError(f"fingers must be distinct and not empty, got {fingers}")
    rows = _finger_rows(calculator.spec, fingers)
    jacobian_rows = (3 * rows[:, None] + np.arange(3)).ravel()
    free = free_motors(calculator, fingers)
    m = np.zeros(calculator.spec.S_m.shape[1])

    def full(m_free):
        m[free] = m_free
        return m

    def residuals(m_free):
        errors = calculator.tips(full(m_free))[rows] - targets[rows]
        return np.concatenate([errors.ravel(), REGULARISATION * m_free])

    def jacobian(m_free):
        J = calculator.motor_jacobian(full(m_free))[np.ix_(jacobian_rows, free)]
        return np.vstack([J, REGULARISATION * np.eye(len(free))])

    solution = least_squares(
        residuals,
        np.zeros(len(free)),
        jac=jacobian,
        bounds=(calculator.lower[free], calculator.upper[free]),
        method="trf",
        xtol=_SOLVER_TOLERANCE,
        ftol=_SOLVER_TOLERANCE,
        gtol=_SOLVER_TOLERANCE,
        max_nfev=_MAX_EVALUATIONS,
    )
    m_star = full(solution.x).copy()
    errors = calculator.tips(m_star)[rows] - targets[rows]
    return m_star, np.linalg.norm(errors, axis=1)
