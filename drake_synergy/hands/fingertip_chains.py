"""Closed-form fingertip kinematics of the shipped hands (a compiled kernel).

Each finger is the serial chain of revolute joints its model is written
from (hand_definitions.MODELS: the DH tables of the paradigmatic hand and
the S5FH's Table I, the DLR Hand II's joint list): joint k sits at X_PJ,k
in its parent link and turns about its axis a_k by q_j(k); the tip frame
sits at X_LT in the last link. With T_k the world pose of joint k's frame,

    p_tip = (X_WP T_1 Rot(a_1, q_1) ... T_m Rot(a_m, q_m) X_LT) origin,
    dp_tip/dq_j = sum over the finger's joints k with j(k) = j of
                  (R_k a_k) x (p_tip - o_k),

R_k, o_k the rotation and origin of joint k's frame in world. The pose of
the link after joint k is X_WP T_1 Rot(a_1, q_1) ... T_k Rot(a_k, q_k)
(link_frames_kernel: every link of the fingers, for points on the links'
geometry), and the same sum over the chain's joints 1 .. k is the Jacobian
of any point fixed on that link (point_jacobian_kernel). A joint shared
by two chains (the S5FH's palm joint) enters both; coupled joints (URDF
``<mimic>``, the S5FH's S_m) enter through the coupling matrix C (q = C
theta): J_theta = J_q C. This is what the MultibodyPlant computes for the
same models (tests check both to 1e-12), without its per-call overhead.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_synergy.jit import kernel


@dataclasses.dataclass(frozen=True)
class FingertipChains:
    """The fingers of one hand as arrays for the kernel.

    Attributes:
        joint_names: The hand's joints (HandSpec.joint_names), q's order.
        X_PJ: (k, 4, 4) pose of each chain joint's frame in its parent link.
        axes: (k, 3) each joint's unit axis in its own frame.
        joints: (k,) index of each chain joint in ``joint_names``.
        finger_start: (n + 1,) finger f's joints are [start[f], start[f+1]).
        X_LT: (n, 4, 4) each tip frame in its finger's last link.
        links: (k,) the child link of each chain joint (link_frames_kernel's
            poses).
    """

    joint_names: tuple[str, ...]
    X_PJ: np.ndarray
    axes: np.ndarray
    joints: np.ndarray
    finger_start: np.ndarray
    X_LT: np.ndarray
    links: tuple[str, ...] = ()


def fingertip_chains(spec) -> FingertipChains:
    """The chains of a shipped hand's HandSpec, from its definition."""
    from drake_synergy.hands.hand_definitions import MODELS

    if spec.name not in MODELS:
        raise ValueError(
            f"no closed-form kinematics for {spec.name!r}; shipped hands: "
            f"{sorted(MODELS)}"
        )
    frames = {frame.name: frame for frame in MODELS[spec.name]()["frames"]}
    return link_chains(
        spec, [(frames[tip].link, frames[tip].X_LF) for tip in spec.tip_frames]
    )


def link_chains(spec, points) -> FingertipChains:
    """Chains ending at given points of a shipped hand's links: ``points``
    is a list of (link name, X_LT 4 x 4 pose of the point's frame in the
    link); a link on no joint's child side (the palm) gives an empty chain."""
    from drake_synergy.hands.hand_definitions import MODELS

    if spec.name not in MODELS:
        raise ValueError(
            f"no closed-form kinematics for {spec.name!r}; shipped hands: "
            f"{sorted(MODELS)}"
        )
    model = MODELS[spec.name]()
    by_child = {joint.child: joint for joint in model["joints"]}
    X_PJ, axes, joints, starts, X_LT, links = [], [], [], [0], [], []
    for link, X_L in points:
        chain = []
        while link in by_child:
            chain.append(by_child[link])
            link = by_child[link].parent
        for joint in reversed(chain):
            X_PJ.append(joint.X_PC)
            axis = np.asarray(joint.axis, dtype=float)
            axes.append(axis / np.linalg.norm(axis))
            joints.append(spec.joint_names.index(joint.name))
            links.append(joint.child)
        starts.append(len(joints))
        X_LT.append(np.asarray(X_L, dtype=float))
    return FingertipChains(
        joint_names=tuple(spec.joint_names),
        X_PJ=np.ascontiguousarray(X_PJ, dtype=float).reshape(-1, 4, 4),
        axes=np.ascontiguousarray(axes, dtype=float).reshape(-1, 3),
        joints=np.asarray(joints, dtype=np.int64),
        finger_start=np.asarray(starts, dtype=np.int64),
        X_LT=np.ascontiguousarray(X_LT, dtype=float),
        links=tuple(links),
    )


@kernel
def _compose_into(A, B, out):
    """out = A B for two 4 x 4 homogeneous transforms (out not A or B)."""
    for i in range(3):
        for j in range(4):
            total = A[i, 3] if j == 3 else 0.0
            for k in range(3):
                total += A[i, k] * B[k, j]
            out[i, j] = total


@kernel
def _turn_into(axis, angle, R):
    """R = the homogeneous rotation by ``angle`` about the unit ``axis``
    (Rodrigues); R's last row must be [0, 0, 0, 1]."""
    x, y, z = axis[0], axis[1], axis[2]
    c, s = math.cos(angle), math.sin(angle)
    v = 1.0 - c
    R[0, 0], R[0, 1], R[0, 2] = c + x * x * v, x * y * v - z * s, x * z * v + y * s
    R[1, 0], R[1, 1], R[1, 2] = y * x * v + z * s, c + y * y * v, y * z * v - x * s
    R[2, 0], R[2, 1], R[2, 2] = z * x * v - y * s, z * y * v + x * s, c + z * z * v
    R[0, 3] = R[1, 3] = R[2, 3] = 0.0


@kernel
def _chain_kernel(
    q, X_WP, X_PJ, axes, joints, start, end, X_LT, buffers, origins, world_axes,
    tip, link_frames,
):  # fmt: skip
    """One chain's forward kinematics: the world origin and axis of each of
    its joints k in [start, end) (into origins[k], world_axes[k]) and its
    end point (into tip). ``buffers`` (3, 4, 4): scratch poses whose last
    rows are [0, 0, 0, 1]. When link_frames (k, 4, 4) has rows, the world
    pose of joint k's child link, T_1 Rot(a_1, q_1) ... T_k Rot(a_k, q_k),
    goes into link_frames[k] (pass an empty array otherwise)."""
    record = link_frames.shape[0] > 0
    T, frame, R = buffers[0], buffers[1], buffers[2]
    for i in range(4):
        for j in range(4):
            T[i, j] = X_WP[i, j]
    for k in range(start, end):
        _compose_into(T, X_PJ[k], frame)
        for c in range(3):
            origins[k, c] = frame[c, 3]
            world_axes[k, c] = (
                frame[c, 0] * axes[k, 0]
                + frame[c, 1] * axes[k, 1]
                + frame[c, 2] * axes[k, 2]
            )
        _turn_into(axes[k], q[joints[k]], R)
        _compose_into(frame, R, T)
        if record:
            for i in range(4):
                for j in range(4):
                    link_frames[k, i, j] = T[i, j]
    _compose_into(T, X_LT, frame)
    for c in range(3):
        tip[c] = frame[c, 3]


@kernel
def point_jacobian_kernel(origins, world_axes, joints, start, end, p, row, J):
    """Adds the Jacobian dp/dq of a world point p fixed on the child link of
    chain joint end - 1 (a chain's joints [start, end)) into rows row ..
    row + 2 of J (3 m, n_q):
    (R_k a_k) x (p - o_k) into column j(k) for each of its joints k
    (origins and world_axes as _chain_kernel or link_frames_kernel left
    them)."""
    for k in range(start, end):
        d0 = p[0] - origins[k, 0]
        d1 = p[1] - origins[k, 1]
        d2 = p[2] - origins[k, 2]
        a0, a1, a2 = world_axes[k, 0], world_axes[k, 1], world_axes[k, 2]
        j = joints[k]
        J[row, j] += a1 * d2 - a2 * d1
        J[row + 1, j] += a2 * d0 - a0 * d2
        J[row + 2, j] += a0 * d1 - a1 * d0


@kernel
def _add_gravity_moment(tau, mass, p, origins, world_axes, joints, k, minus_g):
    """Adds joint k's share of the gravity torque of a mass at world point p:
    tau[j(k)] += m ((R_k a_k) x (p - o_k)) . (-g)."""
    d0 = p[0] - origins[k, 0]
    d1 = p[1] - origins[k, 1]
    d2 = p[2] - origins[k, 2]
    a0, a1, a2 = world_axes[k, 0], world_axes[k, 1], world_axes[k, 2]
    tau[joints[k]] += mass * (
        (a1 * d2 - a2 * d1) * minus_g[0]
        + (a2 * d0 - a0 * d2) * minus_g[1]
        + (a0 * d1 - a1 * d0) * minus_g[2]
    )


@kernel
def _coupled_into(tau, C, out):
    """out = C^T tau: joint torques onto the coupled coordinates theta."""
    for i in range(C.shape[1]):
        total = 0.0
        for j in range(C.shape[0]):
            total += tau[j] * C[j, i]
        out[i] = total


@kernel
def link_frames_kernel(
    q, X_WP, X_PJ, axes, joints, finger_start, X_LT, active, frames, origins,
    world_axes,
):  # fmt: skip
    """The world pose of every link of each chain f with active[f] (into
    frames (k, 4, 4): frames[k] that of chain joint k's child link,
    FingertipChains.links[k]) and the world origin and axis of its joints
    (into origins, world_axes (k, 3): point_jacobian_kernel's data, a point
    on link k taking the chain's joints [start[f], k + 1)) for q (n_q,) in
    the chains' order; the other chains' rows are left as they are."""
    buffers = np.zeros((3, 4, 4))
    buffers[:, 3, 3] = 1.0
    end_point = np.empty(3)
    for f in range(finger_start.shape[0] - 1):
        if active[f]:
            _chain_kernel(
                q, X_WP, X_PJ, axes, joints, finger_start[f], finger_start[f + 1],
                X_LT[f], buffers, origins, world_axes, end_point, frames,
            )  # fmt: skip


@kernel
def coupled_link_frames_kernel(
    m, S_m, fingers, X_WP, X_PJ, axes, joints, finger_start, X_LT, q, active,
    frames, origins, world_axes,
):  # fmt: skip
    """link_frames_kernel for the chains of ``fingers`` only, at the joints
    q = S_m m (written into q) of the motors m; active: work space."""
    for j in range(S_m.shape[0]):
        total = 0.0
        for i in range(S_m.shape[1]):
            total += S_m[j, i] * m[i]
        q[j] = total
    active[:] = 0
    for f in fingers:
        active[f] = 1
    link_frames_kernel(
        q, X_WP, X_PJ, axes, joints, finger_start, X_LT, active, frames, origins,
        world_axes,
    )  # fmt: skip


@kernel
def _fingertip_terms_into(
    q, X_WP, X_PJ, axes, joints, finger_start, X_LT, C, tips, J_q, J_theta,
    link_frames, origins, world_axes,
):  # fmt: skip
    """fingertip_kinematics_kernel, also leaving each chain joint's world
    origin and axis (origins, world_axes (k, 3)) and, when link_frames
    (k, 4, 4) has rows, each joint's child-link pose (_chain_kernel)."""
    n = finger_start.shape[0] - 1
    for r in range(J_q.shape[0]):
        for j in range(J_q.shape[1]):
            J_q[r, j] = 0.0
    buffers = np.zeros((3, 4, 4))
    buffers[:, 3, 3] = 1.0
    for f in range(n):
        start, end = finger_start[f], finger_start[f + 1]
        _chain_kernel(
            q, X_WP, X_PJ, axes, joints, start, end, X_LT[f], buffers, origins,
            world_axes, tips[f], link_frames,
        )  # fmt: skip
        point_jacobian_kernel(
            origins, world_axes, joints, start, end, tips[f], 3 * f, J_q
        )
    for r in range(J_q.shape[0]):
        for i in range(C.shape[1]):
            total = 0.0
            for j in range(C.shape[0]):
                total += J_q[r, j] * C[j, i]
            J_theta[r, i] = total


@kernel
def fingertip_kinematics_kernel(
    q, X_WP, X_PJ, axes, joints, finger_start, X_LT, C, tips, J_q, J_theta
):
    """The module's equations: tips (n, 3) in world, J_q (3n, n_q) = dp/dq
    and J_theta = J_q C (3n, n_theta) for q (n_q,) in the chains' order."""
    _fingertip_terms_into(
        q, X_WP, X_PJ, axes, joints, finger_start, X_LT, C, tips, J_q, J_theta,
        np.empty((0, 4, 4)), np.empty((X_PJ.shape[0], 3)),
        np.empty((X_PJ.shape[0], 3)),
    )  # fmt: skip


@kernel
def gravity_kernel(
    q, X_WP, X_PJ, axes, joints, finger_start, X_LT, masses, minus_g, C, out
):
    """Gravity compensation -C^T tau_g (n_theta,) of links whose centres of
    mass end the chains (link_chains, X_LT the centres in their links):
    -tau_g,j = sum over the chains' joints k with j(k) = j of
    m_l ((R_k a_k) x (c_l - o_k)) . (-g), the moment of the link's weight
    about the joint's axis (dp/dq_j of the module's Jacobian, projected)."""
    n = finger_start.shape[0] - 1
    n_q = C.shape[0]
    tau = np.zeros(n_q)
    buffers = np.zeros((3, 4, 4))
    buffers[:, 3, 3] = 1.0
    origins = np.empty((X_PJ.shape[0], 3))
    world_axes = np.empty((X_PJ.shape[0], 3))
    no_frames = np.empty((0, 4, 4))
    centre = np.empty(3)
    for f in range(n):
        start, end = finger_start[f], finger_start[f + 1]
        _chain_kernel(
            q, X_WP, X_PJ, axes, joints, start, end, X_LT[f], buffers, origins,
            world_axes, centre, no_frames,
        )  # fmt: skip
        for k in range(start, end):
            _add_gravity_moment(
                tau, masses[f], centre, origins, world_axes, joints, k, minus_g
            )
    _coupled_into(tau, C, out)


class ClosedFormFingertips:
    """Fingertip positions and Jacobians of a shipped hand at X_WP.

    Args:
        spec: The hand's HandSpec (a shipped model).
        X_WP: Pose of the palm in world (RigidTransform or 4 x 4); default
            identity (palm-frame kinematics).
        C: Coupling q = C theta (n_q, n_theta); default
            kinematics.coupling_matrix(spec).
        chains: Other points than the fingertips (link_chains); default
            fingertip_chains(spec).
    """

    def __init__(self, spec, X_WP=None, C=None, chains=None):
        from drake_synergy.hands.kinematics import coupling_matrix

        self.chains = fingertip_chains(spec) if chains is None else chains
        if X_WP is None:
            X_WP = np.eye(4)
        elif hasattr(X_WP, "GetAsMatrix4"):
            X_WP = X_WP.GetAsMatrix4()
        self._X_WP = np.ascontiguousarray(X_WP, dtype=float)
        if self._X_WP.shape != (4, 4):
            raise ValueError(f"X_WP must be 4 x 4, got {self._X_WP.shape}")
        C = coupling_matrix(spec) if C is None else C
        self.C = np.ascontiguousarray(C, dtype=float)
        n_q, n = len(self.chains.joint_names), len(self.chains.X_LT)
        if self.C.shape[0] != n_q:
            raise ValueError(f"C must have {n_q} rows, got {self.C.shape}")
        self.tips = np.empty((n, 3))
        self.J_q = np.empty((3 * n, n_q))
        self.J_theta = np.empty((3 * n, self.C.shape[1]))

    def update(self, q):
        """Computes tips, J_q and J_theta (the attributes, overwritten) at q
        (n_q,) in ``spec.joint_names`` order; returns (tips, J_q, J_theta)."""
        q = np.ascontiguousarray(q, dtype=float)
        if q.shape != (self.J_q.shape[1],):
            raise ValueError(f"q must have shape ({self.J_q.shape[1]},), got {q.shape}")
        c = self.chains
        fingertip_kinematics_kernel(
            q, self._X_WP, c.X_PJ, c.axes, c.joints, c.finger_start, c.X_LT,
            self.C, self.tips, self.J_q, self.J_theta,
        )  # fmt: skip
        return self.tips, self.J_q, self.J_theta


@kernel
def hand_terms_kernel(
    q_plant, q_of_joint, X_WP, X_PJ, axes, joints, finger_start, X_LT, C,
    X_PJ_m, axes_m, joints_m, start_m, X_LC, masses, minus_g,
    q, tips, J_q, J_theta, gravity,
):  # fmt: skip
    """One control tick's hand terms in one call: q = q_plant[q_of_joint]
    (into q), the fingertips and their Jacobians (fingertip_kinematics_kernel
    on the first chains) and the gravity compensation -C^T tau_g
    (gravity_kernel on the centre-of-mass chains, suffix _m)."""
    for j in range(q_of_joint.shape[0]):
        q[j] = q_plant[q_of_joint[j]]
    fingertip_kinematics_kernel(
        q, X_WP, X_PJ, axes, joints, finger_start, X_LT, C, tips, J_q, J_theta
    )
    gravity_kernel(
        q, X_WP, X_PJ_m, axes_m, joints_m, start_m, X_LC, masses, minus_g, C, gravity
    )


def chain_prefixes(tips: FingertipChains, links: FingertipChains):
    """Where the link chains run along the fingertip chains.

    Returns (link_joint, link_end) when every link chain is a prefix of one
    fingertip chain (the same joints, joint frames and axes in the same
    order): link_joint[i] is the position in ``tips`` of the link chains'
    joint i, link_end[l] that of link chain l's last joint (-1 for a chain
    without joints, the palm); else None.
    """
    link_joint, link_end = [], []
    for l in range(len(links.finger_start) - 1):
        start, end = links.finger_start[l], links.finger_start[l + 1]
        if start == end:
            link_end.append(-1)
            continue
        for f in range(len(tips.finger_start) - 1):
            first, last = tips.finger_start[f], tips.finger_start[f + 1]
            if end - start <= last - first and all(
                links.joints[start + i] == tips.joints[first + i]
                and np.array_equal(links.X_PJ[start + i], tips.X_PJ[first + i])
                and np.array_equal(links.axes[start + i], tips.axes[first + i])
                for i in range(end - start)
            ):
                link_joint.extend(range(first, first + end - start))
                link_end.append(first + end - start - 1)
                break
        else:
            return None
    return np.asarray(link_joint, dtype=np.int64), np.asarray(link_end, dtype=np.int64)


@kernel
def hand_terms_shared_kernel(
    q_plant, q_of_joint, X_WP, X_PJ, axes, joints, finger_start, X_LT, C,
    link_start, link_joint, link_end, X_LC, masses, minus_g,
    q, tips, J_q, J_theta, gravity, poses,
):  # fmt: skip
    """hand_terms_kernel when every centre-of-mass chain is a prefix of a
    fingertip chain (chain_prefixes): a link's pose is the pose its
    fingertip chain reaches after the link's joint (poses[k] after joint k,
    (k, 4, 4) scratch whose last rows are [0, 0, 0, 1]), so each joint's
    frame and turn is computed once instead of once per link beyond it. The
    same operations on the same numbers as the two kernels: the same
    results, bit for bit."""
    for j in range(q_of_joint.shape[0]):
        q[j] = q_plant[q_of_joint[j]]
    origins = np.empty((X_PJ.shape[0], 3))
    world_axes = np.empty((X_PJ.shape[0], 3))
    _fingertip_terms_into(
        q, X_WP, X_PJ, axes, joints, finger_start, X_LT, C, tips, J_q, J_theta,
        poses, origins, world_axes,
    )  # fmt: skip
    frame = np.zeros((4, 4))
    frame[3, 3] = 1.0
    # Gravity: gravity_kernel's sums, over the poses computed above.
    n_q = C.shape[0]
    tau = np.zeros(n_q)
    centre = np.empty(3)
    for link in range(link_end.shape[0]):
        if link_end[link] < 0:
            continue  # no joint moves it: no torque
        _compose_into(poses[link_end[link]], X_LC[link], frame)
        for c in range(3):
            centre[c] = frame[c, 3]
        for i in range(link_start[link], link_start[link + 1]):
            _add_gravity_moment(
                tau, masses[link], centre, origins, world_axes, joints,
                link_joint[i], minus_g,
            )  # fmt: skip
    _coupled_into(tau, C, gravity)


@kernel
def motor_fingertip_kernel(
    m, S_m, X_WP, X_PJ, axes, joints, finger_start, X_LT, q, tips, J_q, J_theta
):
    """fingertip_kinematics_kernel at q = S_m m (into q), with C = S_m: the
    tips, J_h and the motor Jacobian J_h S_m of an underactuated hand."""
    for j in range(S_m.shape[0]):
        total = 0.0
        for k in range(S_m.shape[1]):
            total += S_m[j, k] * m[k]
        q[j] = total
    fingertip_kinematics_kernel(
        q, X_WP, X_PJ, axes, joints, finger_start, X_LT, S_m, tips, J_q, J_theta
    )
