"""A generic grasp start: where any hand's fingertips surround the ball.

The shipped scenarios pin their start posture and the ball's place (the
DLR Hand II's: every fingertip 8 mm from the ball). A scenario for a hand
nobody here wrote may leave both out; this rule computes them, the same way
for every hand:

1. Least squares over the independent joints q (within their limits) and
   the ball's centre o: every fingertip at R + r_tip,i + gap from o (R the
   ball's radius, r_tip,i the tip's contact radius), the tips' centroid on
   o (weight 3 per m: the s-IPC's virtual object frame starts at the
   centroid, eq. (6), so that its springs squeeze the tips onto the ball;
   the shipped DLR start has its centroid at the ball centre too), the
   ball at least the gap from every link other than the fingertip bodies
   (weight 3 per m of shortfall), and the least change from the hand
   description's open posture (weight 0.01 per rad); from the open
   posture, o at the open tips' centroid moved R along the palm normal.
2. Only where step 1's start does not count: the tips close along the
   radius row of the robot sphere's A_r about a centre o (eq. (3): the
   virtual sphere's relative radius rate, no translation or rotation) to
   the same distances, the joints following by the damped pseudo-inverse
   of the fingertips' Jacobian through the couplings, clipped to the joint
   limits, until every tip is within 0.5 mm of its distance or the motion
   stalls. o follows the tips: their centroid; the same kept clear of the
   links; the centre of their minimum enclosing sphere (the virtual
   sphere's, eq. (2)); the same kept clear, in this order until a start
   counts. "Kept clear": moved out along SceneGraph's signed-distance
   gradient wherever a ball there would come nearer than the gap to the
   geometry of the palm or of a finger link other than a fingertip body.
3. A start counts when every tip's gap lies within [gap / 2, 2 gap] (4-16
   mm for the default 8 mm) and the ball is clear of every link other than
   the fingertip bodies (signed distance >= 0); else the rule says how far
   it got. The ball goes at o.

Everything is in the palm frame; the result is printed so a user can pin it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.geometry import Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from scipy.optimize import least_squares

from drake_synergy.hands import kinematics, models
from drake_synergy.object_mapping.minimum_sphere import minimum_enclosing_sphere
from drake_synergy.object_mapping.virtual_sphere import damped_pinv

# The gap between each tip's surface and the ball at the start (m): the
# shipped DLR Hand II start's (7.5-8.1 mm).
START_GAP = 0.008
# Step 1's weights: the tips' centroid on the ball centre (per m, against
# the tips' distance errors), and the least change from the open posture
# (per rad).
_CENTROID_WEIGHT = 3.0
_POSTURE_WEIGHT = 0.01
# ... and the ball clear of the links other than the fingertip bodies: each
# one's shortfall below the gap (per m).
_CLEARANCE_WEIGHT = 3.0
# Every tip within this of its target distance ends the closing (m).
_TOLERANCE = 5e-4
# The largest fingertip motion per iteration (m).
_STEP = 1e-3
_MAX_ITERATIONS = 2000


@dataclasses.dataclass
class GraspStart:
    """What grasp_start found (palm frame, m and rad)."""

    # The independent joints' start posture.
    q_independent: np.ndarray
    # The ball's centre o.
    position_in_palm: np.ndarray
    # Each tip's surface gap to the ball at the start.
    tip_gaps: np.ndarray
    # The start counts (step 3): every gap within [gap / 2, 2 gap] and the
    # ball clear of the links.
    reached: bool
    # The closing's iterations, or the least squares' evaluations.
    iterations: int

    def summary(self, spec: models.HandSpec) -> str:
        q = ", ".join(f"{v:.3f}" for v in self.q_independent)
        p = ", ".join(f"{v:.4f}" for v in self.position_in_palm)
        gaps = ", ".join(
            f"{f} {1e3 * g:.1f}"
            for f, g in zip(spec.fingers, self.tip_gaps, strict=True)
        )
        return (
            f"grasp start of {spec.name}: initial_positions: [{q}]; "
            f"object.position_in_palm: [{p}]; tip gaps (mm): {gaps}"
        )


def grasp_start(hand, object_radius: float, gap: float = START_GAP) -> GraspStart:
    """The generic grasp start of ``hand`` around a ball of ``object_radius``
    (see the module docstring)."""
    spec = models.resolve_hand(hand)
    if not (np.isfinite(object_radius) and object_radius > 0):
        raise ValueError(f"object_radius must be > 0 (m), got {object_radius!r}")
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.0), builder)
    instance = models.add_hand(plant, spec)  # in the palm frame
    probe = plant.AddRigidBody(
        "grasp_start_ball",
        plant.AddModelInstance("grasp_start_ball"),
        SpatialInertia.SolidSphereWithMass(1.0, object_radius),
    )
    plant.RegisterCollisionGeometry(
        probe, RigidTransform(), Sphere(object_radius), "ball", CoulombFriction()
    )
    plant.Finalize()
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    context = plant.GetMyMutableContextFromRoot(root)
    tips = kinematics.FingertipKinematics(plant, spec, instance)
    C = kinematics.coupling_matrix(spec)
    joints = [plant.GetJointByName(n, instance) for n in spec.independent_joint_names]
    lower = np.array([j.position_lower_limits()[0] for j in joints])
    upper = np.array([j.position_upper_limits()[0] for j in joints])
    q0 = np.clip(spec.open_positions.astype(float), lower, upper)
    target = object_radius + np.asarray(spec.tip_radii) + gap
    clearance = _LinkClearance(plant, scene_graph, root, spec, instance, probe, gap)
    normal = np.asarray(spec.palm_normal, dtype=float)

    def evaluate(q, o, iterations) -> GraspStart:
        """Step 3 at posture q with the ball at o."""
        kinematics.set_hand_positions(plant, context, spec, instance, q)
        x = tips.positions(context)
        gaps = np.linalg.norm(x - o, axis=1) - object_radius - spec.tip_radii
        reached = bool(np.all((gaps >= 0.5 * gap) & (gaps <= 2.0 * gap)))
        clear = clearance.distance(o) >= 0.0
        return GraspStart(q, np.asarray(o), gaps, reached and clear, iterations)

    def close(centre_of):
        """Step 2 with o = centre_of(the tips' positions)."""
        q = q0.copy()
        iterations = 0
        for iterations in range(1, _MAX_ITERATIONS + 1):  # noqa: B007 (reported)
            kinematics.set_hand_positions(plant, context, spec, instance, q)
            x = tips.positions(context)
            centre = centre_of(x)
            offset = x - centre
            distance = np.linalg.norm(offset, axis=1)
            error = distance - target
            if np.abs(error).max() < _TOLERANCE:
                break
            # Each tip along its radius, towards its distance (the radius row
            # of A_r per tip: p_i - o), at most _STEP per iteration.
            velocity = -(error / np.maximum(distance, 1e-9))[:, None] * offset
            velocity *= min(1.0, _STEP / np.abs(velocity).max())
            J = tips.jacobian(context) @ C
            step = damped_pinv(J, 1e-3) @ velocity.ravel()
            q_next = np.clip(q + step, lower, upper)
            if np.abs(q_next - q).max() < 1e-7:
                break  # stalled at the joint limits or a singularity
            q = q_next
        kinematics.set_hand_positions(plant, context, spec, instance, q)
        return evaluate(q, centre_of(tips.positions(context)), iterations)

    def fit():
        """Step 1: least squares over (q, o)."""
        n_q = q0.size

        def residual(z):
            q, o = z[:n_q], z[n_q:]
            kinematics.set_hand_positions(plant, context, spec, instance, q)
            x = tips.positions(context)
            return np.concatenate(
                [
                    np.linalg.norm(x - o, axis=1) - target,
                    _CENTROID_WEIGHT * (x.mean(axis=0) - o),
                    _POSTURE_WEIGHT * (q - q0),
                    _CLEARANCE_WEIGHT * clearance.shortfalls(o),
                ]
            )

        kinematics.set_hand_positions(plant, context, spec, instance, q0)
        o0 = tips.positions(context).mean(axis=0) + object_radius * normal
        free = np.full(3, np.inf)
        solution = least_squares(
            residual,
            np.concatenate([q0, o0]),
            bounds=(np.concatenate([lower, -free]), np.concatenate([upper, free])),
        )
        q, o = solution.x[:n_q], solution.x[n_q:]
        return evaluate(q, o, int(solution.nfev))

    start = fit()
    if start.reached:
        return start

    # Step 2's centres in order; the first start that counts wins (else the
    # last one tried, which the caller reports).
    def centroid(x):
        return x.mean(axis=0)

    def sphere_centre(x):
        return minimum_enclosing_sphere(x)[0]

    for centre_of in (
        centroid,
        lambda x: clearance(centroid(x)),
        sphere_centre,
        lambda x: clearance(sphere_centre(x)),
    ):
        start = close(centre_of)
        if start.reached:
            break
    return start


class _LinkClearance:
    """Keeps a ball centre ``gap`` clear of the hand's geometry other than
    the fingertip bodies' (the palm and the finger links):
    a centre nearer than that moves out along the signed distance's
    gradient (SceneGraph's closest points, on the private plant)."""

    def __init__(self, plant, scene_graph, root, spec, instance, probe, gap):
        self._plant, self._scene_graph, self._root = plant, scene_graph, root
        self._probe, self._gap = probe, gap
        self._context = plant.GetMyMutableContextFromRoot(root)
        self._links = [
            g
            for index in plant.GetBodyIndices(instance)
            if plant.get_body(index).name() not in spec.tip_bodies
            for g in plant.GetCollisionGeometriesForBody(plant.get_body(index))
        ]
        (self._ball,) = plant.GetCollisionGeometriesForBody(probe)

    def shortfalls(self, centre: np.ndarray) -> np.ndarray:
        """Per link geometry, how much nearer than the gap the ball at
        ``centre`` comes to it (m, >= 0), at the positions last set."""
        query = self._query(centre)
        return np.array(
            [
                max(
                    0.0,
                    self._gap
                    - query.ComputeSignedDistancePairClosestPoints(
                        self._ball, g
                    ).distance,
                )
                for g in self._links
            ]
        )

    def _query(self, centre):
        self._plant.SetFreeBodyPose(self._context, self._probe, RigidTransform(centre))
        return self._scene_graph.get_query_output_port().Eval(
            self._scene_graph.GetMyContextFromRoot(self._root)
        )

    def distance(self, centre: np.ndarray) -> float:
        """The ball's smallest signed distance to those links at ``centre``."""
        return self._nearest(centre).distance

    def _nearest(self, centre):
        query = self._query(centre)
        nearest = None
        for g in self._links:
            pair = query.ComputeSignedDistancePairClosestPoints(self._ball, g)
            if nearest is None or pair.distance < nearest.distance:
                nearest = pair
        return nearest

    def __call__(self, centre: np.ndarray) -> np.ndarray:
        centre = np.array(centre, dtype=float)
        for _ in range(20):
            nearest = self._nearest(centre)
            if nearest is None or nearest.distance >= self._gap - 1e-6:
                return centre
            # nhat_BA_W points from B towards A: away from the palm when A is
            # the ball.
            away = (
                nearest.nhat_BA_W if nearest.id_A == self._ball else -nearest.nhat_BA_W
            )
            centre += (self._gap - nearest.distance) * away
        return centre


def palm_down_rotation(spec: models.HandSpec) -> np.ndarray:
    """R_WP with the palm normal along world −z (gravity pulls an object out
    of the hand, so that "held" means the grip holds it) and the fingers
    along world +x."""
    d = np.asarray(spec.finger_direction, dtype=float)
    n = np.asarray(spec.palm_normal, dtype=float)
    n = n - (n @ d) * d
    n /= np.linalg.norm(n)
    palm = np.column_stack([d, n, np.cross(d, n)])
    world = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    return world @ palm.T
