"""The grasp tasks behind the default synergies, and where each object sits.

A fixed catalogue of 36 tasks in the spirit of Santello, Flanders and
Soechting, "Postural hand synergies for tool use" (J. Neurosci. 1998):
spheres, cylinders, small objects pinched or held in a tripod, a plate in a
lateral grip. Every position is in the palm frame P of the paradigmatic hand
(fingers along +y, the palm side is -z, the thumb on the -x side); m, rad.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_synergy.hands.dh_chains import TIP_RADII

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


# Weights of the object placement residuals (see object_placement).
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
