"""Proprioceptive force-closure quality of the S5FH grasp: the "pads" model.

Ficuciello et al. §III: the CLIK's corrections "just rely on proprioceptive
sensors of the hand". This model knows no object: per employed finger one
hard-finger contact at its fingertip pad, with the pad's normal as contact
normal, both from forward kinematics at the joint positions q = S_m m
(eq. (1)), and V* = min_y V(-G^+ w + E_s y) of eq. (4) on them, E_s the
synergy-limited internal forces of eqs. (5)-(6).

The pad of a finger is the palmar (flexion) side of its tip sphere
(urdf/schunk_s5fh: radius TIP_RADII, centred on the ``<finger>_tip`` frame
of the distal link). The palmar normal is read from the kinematics, not
assumed: it is the direction the tip centre moves when the distal joint
turns positively (flexes), n_L = a x p_T / |a x p_T| in the distal link
(a the joint's axis, p_T the tip centre; the joint sits at the link's
origin). For the S5FH that is +y of every ``<finger>_dip_link``, the thumb's
included (tests/test_pad_quality.py checks it against the tip's velocity).

Everything is in the palm frame and SI units.
"""

from __future__ import annotations

import numpy as np

from drake_synergy.hands.dh_chains import TIP_RADII
from drake_synergy.hands.fingertip_chains import (
    coupled_link_frames_kernel,
    fingertip_chains,
    point_jacobian_kernel,
)
from drake_synergy.jit import kernel
from drake_synergy.s5fh.grasp_quality import GraspQualityModel, evaluate_quality
from drake_synergy.s5fh.object_quality import (
    FingerContact,
    GradientDeadband,
    ObjectGraspQuality,
    checked_fingers,
    motor_gradient,
)
from drake_synergy.s5fh.synergy_clik import S5fhKinematics


class PadContactModel:
    """The fingertip pads of the S5FH at motors m (palm frame).

    A pad point is fixed on its distal link (tip centre + r n_L), so its pose
    and Jacobian come from the closed-form fingertip chains
    (hands.fingertip_chains, equal to the MultibodyPlant's): link_frames_kernel
    poses the distal links, point_jacobian_kernel differentiates the point.
    """

    def __init__(self, kinematics: S5fhKinematics):
        self.kinematics = kinematics
        spec = kinematics.spec
        self.chains = c = fingertip_chains(spec)
        self.radius = TIP_RADII[spec.name]
        # The last joint of each chain is the distal (dip) joint; its child
        # link carries the tip frame, whose origin is the tip sphere's centre.
        self._last = c.finger_start[1:] - 1
        self.bodies = tuple(c.links[k] for k in self._last)
        tip = c.X_LT[:, :3, 3]
        # Velocity of the tip centre for a unit positive distal joint rate,
        # in the distal link: a x (p_T - 0). Its direction is where the
        # finger closes, hence where the pad faces.
        velocity = np.cross(c.axes[self._last], tip)
        self.normals_L = velocity / np.linalg.norm(velocity, axis=1)[:, None]
        self.points_L = tip + self.radius * self.normals_L
        # Palm = world: everything in the palm frame.
        self._chain_arguments = (
            np.eye(4), c.X_PJ, c.axes, c.joints, c.finger_start, c.X_LT,
            self._last, self.points_L, self.normals_L,
        )  # fmt: skip
        n_q, n_f, k = len(spec.joint_names), len(self._last), len(c.joints)
        self._m = np.zeros(kinematics.S_m.shape[1])
        # The kernel's q, active, frames, origins and world_axes.
        self._work = (
            np.empty(n_q), np.empty(n_f, dtype=np.int64), np.empty((k, 4, 4)),
            np.empty((k, 3)), np.empty((k, 3)),
        )  # fmt: skip
        self._outputs = {
            k: (np.empty((k, 3)), np.empty((k, 3)), np.empty((3 * k, n_q)))
            for k in range(1, n_f + 1)
        }

    def contact_arrays(self, m, fingers):
        """(pad points (k, 3), inward pad normals (k, 3): the direction the
        pad pushes into what it touches, Jacobians d(pad point)/dq (3 k, 20)
        in spec.joint_names order) of fingers ``fingers`` at q = S_m m
        (internal buffers, valid until the next call with as many fingers)."""
        # A fresh writeable int64 copy (and m copied below): one kernel
        # specialisation whatever the caller passes.
        fingers = checked_fingers(fingers, len(self._outputs), m, self._m.shape)
        self._m[:] = m
        outputs = self._outputs[len(fingers)]
        pad_contacts_kernel(
            self._m, self.kinematics.S_m, *self._chain_arguments, fingers,
            *self._work, *outputs,
        )  # fmt: skip
        return outputs

    def contacts(self, m, fingers) -> list[FingerContact]:
        """The pads of ``contact_arrays`` as FingerContacts."""
        return self.finger_contacts(fingers, self.contact_arrays(m, fingers))

    def finger_contacts(self, fingers, arrays) -> list[FingerContact]:
        """FingerContacts of contact_arrays' ``arrays``: object_point =
        hand_point = the pad point, distance NaN (no object is known)."""
        points, normals, J = arrays
        rows = zip(
            np.asarray(fingers).tolist(), points.copy(), normals.copy(),
            J.reshape(len(points), 3, -1).copy(), strict=True,
        )  # fmt: skip
        return [
            FingerContact(f, self.bodies[f], p, p.copy(), n, float("nan"), J_k)
            for f, p, n, J_k in rows
        ]


@kernel
def pad_contacts_kernel(
    m, S_m, X_WP, X_PJ, axes, joints, finger_start, X_LT, last, points_L,
    normals_L, fingers, q, active, frames, origins, world_axes,
    points, normals, J,
):  # fmt: skip
    """The pads of fingers ``fingers`` at q = S_m m (into q): pad k of finger
    f is points_L[f] on the child link of chain joint last[f] (posed by
    link_frames_kernel), its normal that link's rotation times normals_L[f],
    rows 3k .. 3k + 2 of J its Jacobian (point_jacobian_kernel). active,
    frames, origins, world_axes: work space."""
    # Only the employed chains are posed.
    coupled_link_frames_kernel(
        m, S_m, fingers, X_WP, X_PJ, axes, joints, finger_start, X_LT, q, active,
        frames, origins, world_axes,
    )  # fmt: skip
    J[:, :] = 0.0
    for k in range(fingers.shape[0]):
        f = fingers[k]
        X = frames[last[f]]
        for r in range(3):
            p, n = X[r, 3], 0.0
            for c in range(3):
                p += X[r, c] * points_L[f, c]
                n += X[r, c] * normals_L[f, c]
            points[k, r], normals[k, r] = p, n
        point_jacobian_kernel(
            origins, world_axes, joints, finger_start[f], finger_start[f + 1],
            points[k], 3 * k, J,
        )  # fmt: skip


class PadQualityModel:
    """The CLIK's V on the fingertip pads (Ficuciello et al. §III, eq. (4)).

    The call interface of object_quality.ObjectQualityModel (the CLIK's
    refresh, systems.s5fh_quality_refresh, takes either), with:

    * contacts: the employed fingers' pad points and pad normals
      (PadContactModel);
    * G about the pads' centroid. With w = 0 the centre does not change V*:
      moving it maps G to T G, T invertible, so range(G^T), the internal
      forces E_s and the balancing forces -G^+ w = 0 stay the same;
    * E_s of S = S_m S_s, all motors: the same V the measure computes. The
      ``free`` mask only decides which motors a gradient step moves; it
      does not enter E_s (unlike ObjectQualityModel's freeze-aware E_s);
    * w = 0 by default (the measure's), whatever the model's object weight.

    Args:
        kinematics: The hand calculator (shared with the CLIK).
        S_s: Motor synergies (9, n_s).
        employed: Employed fingers, bool (5,), at least two.
        model: μ, f_min, f_max, k and the stiffnesses.
        deadband: The gradient's noise floor.
        wrench: External wrench on the grasp (6,), about the pads' centroid;
            default zero.
    """

    def __init__(
        self, kinematics, S_s, employed, model=None, deadband=None, *, wrench=None
    ):
        self.kinematics = kinematics
        self.S_s = np.asarray(S_s, dtype=float)
        employed = np.asarray(employed, dtype=bool)
        if employed.shape != (kinematics.n_fingers,):
            raise ValueError(
                f"employed must have shape ({kinematics.n_fingers},), "
                f"got {employed.shape}"
            )
        self.fingers = np.flatnonzero(employed)
        if len(self.fingers) < 2:
            raise ValueError("the quality model needs at least two employed fingers")
        self.model = model if model is not None else GraspQualityModel()
        self.wrench = np.zeros(6) if wrench is None else np.array(wrench, dtype=float)
        if self.wrench.shape != (6,):
            raise ValueError(f"wrench must have shape (6,), got {self.wrench.shape}")
        self.deadband = deadband if deadband is not None else GradientDeadband()
        self.contact_model = PadContactModel(kinematics)
        self._S = np.ascontiguousarray(kinematics.S_m @ self.S_s)

    def quality(self, m, free, y0_forces=None, max_iter=50) -> ObjectGraspQuality:
        """V* at motors m (``free`` is accepted for the common interface; it
        does not change V*)."""
        arrays, (v, internal, feasible, forces, terms) = self._evaluate(
            m, y0_forces, max_iter
        )
        contacts = self.contact_model.finger_contacts(self.fingers, arrays)
        return ObjectGraspQuality(
            float(v), internal, bool(feasible), contacts, forces, terms
        )

    def value(self, m, free, y0_forces=None, max_iter=50) -> tuple[float, np.ndarray]:
        """(V*, internal forces) of ``quality`` without its contacts."""
        _, (v, internal, *_) = self._evaluate(m, y0_forces, max_iter)
        return float(v), internal

    def _evaluate(self, m, y0_forces, max_iter):
        arrays = self.contact_model.contact_arrays(m, self.fingers)
        points, normals, J = arrays
        return arrays, evaluate_quality(
            points, points.mean(axis=0), normals, J, self._S, self.model,
            self.wrench, y0_forces, max_iter,
        )  # fmt: skip

    def gradient(self, m, free, h=1e-3, perturbed_newton_steps=None):
        """(∇_sigma V with the deadband, raw ∇V, the quality at m).

        Central differences of V*(m + diag(free) S_s δσ) at δσ = ±h e_i,
        clipped to the motor range (frozen motors stay where they are), as
        ObjectQualityModel.gradient: perturbed_newton_steps = 0 evaluates
        the perturbed postures at the centre's optimal internal forces (the
        envelope theorem, grasp_quality.quality_gradient), None solves each.
        """
        return motor_gradient(self, m, free, h, perturbed_newton_steps)
