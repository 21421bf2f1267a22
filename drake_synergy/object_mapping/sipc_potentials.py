"""s-IPC desired potential V_d = V_s + V_hc and its gradient (Salvietti et al. §III).

V_s is the spatial spring between the virtual object frame and its desired
pose (stiffnesses in the desired frame D; orientation error the quaternion
of R_des^T R_O), V_hc one connecting spring per fingertip; the gradient is
taken with respect to the fingertips, for tau = -D theta_dot - sum_i J_i^T
dV/dx_i + g (eq. (8)).
"""

from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_synergy.object_mapping.sipc_frame import (
    _IDENTITY3,
    ObjectFrame,
    _as_tips,
    _vee_of_skew_part,
    object_frame,
)


def _as_pose(X_des):
    if isinstance(X_des, RigidTransform):
        return X_des.rotation().matrix(), X_des.translation()
    try:
        R_des, x_des = X_des
    except (TypeError, ValueError):
        raise ValueError(
            "X_des must be a RigidTransform or a pair (R_des (3, 3), x_des (3,))"
        ) from None
    R_des = np.asarray(R_des, dtype=float)
    x_des = np.asarray(x_des, dtype=float)
    if R_des.shape != (3, 3) or x_des.shape != (3,):
        raise ValueError(
            "X_des must be a pair (R_des (3, 3), x_des (3,)), got shapes "
            f"{R_des.shape} and {x_des.shape}"
        )
    return R_des, x_des


def _as_matrix3(K, name):
    K = np.asarray(K, dtype=float)
    if K.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {K.shape}")
    return K


def orientation_error_quaternion(R, R_des):
    """Unit quaternion (eta, eps) of R_des^T R with eta >= 0.

    Args:
        R: Current rotation, (3, 3).
        R_des: Desired rotation, (3, 3).

    Returns:
        (eta, eps): scalar part and vector part (3,) expressed in the desired
        frame (the same coordinates as in the current frame).
    """
    R = _as_matrix3(R, "R")
    R_des = _as_matrix3(R_des, "R_des")
    q = RotationMatrix(R_des.T @ R).ToQuaternion()
    eta, eps = q.w(), np.array([q.x(), q.y(), q.z()])
    if eta < 0.0:
        eta, eps = -eta, -eps
    return eta, eps


def _rotational_spring(R, R_des, K_r):
    """V_r = 2 eps^T K_r eps and the world torque -dV_r/dphi on the frame.

    Uses 2 eps eps^T = sym(R_rel) - (tr(R_rel) - 1)/2 I, R_rel = R_des^T R,
    so V_r = tr(A R_rel) + tr(K_r)/2 with A = K_r - tr(K_r)/2 I is linear in
    R: exact and branch-free at every angle including 180 degrees, and even
    in the quaternion sign. For a world rotation R -> exp(S(phi)) R,
    dV_r = tr(R A R_des^T S(phi)) = -vee(B - B^T) . phi with
    B = R A R_des^T, so the torque is vee(B - B^T); it equals
    R (-2 (eta I - S(eps)) K_r eps), the body torque of the spring in world.
    K_r must be symmetric (tr(K_r sym(R_rel)) = tr(K_r R_rel)).
    """
    half_trace = 0.5 * (K_r[0, 0] + K_r[1, 1] + K_r[2, 2])
    # tr(A R_rel) = tr(R A R_des^T) = tr(B).
    B = R @ (K_r - half_trace * _IDENTITY3) @ R_des.T
    V_r = float(B[0, 0] + B[1, 1] + B[2, 2]) + half_trace
    return V_r, _vee_of_skew_part(B)


def spatial_spring_potential(R, x, R_des, x_des, K_t, K_r):
    """Spatial spring potential V_s between the object frame and its target.

    V_s = 1/2 dp_D^T K_t dp_D + 2 eps^T K_r eps, dp_D = R_des^T (x - x_des),
    eps the vector part of the unit quaternion of R_des^T R (the sign is
    taken with eta >= 0; V_s is even in the quaternion, so the choice does
    not change it). For a small rotation phi (in D), 2 eps^T K_r eps
    = 1/2 phi^T K_r phi + O(phi^4): K_r is the rotational stiffness per
    radian. A half turn about a unit axis a gives 2 a^T K_r a, the largest
    value along that axis.

    Args:
        R: Current rotation R_O, (3, 3).
        x: Current origin x_O, (3,), m.
        R_des: Desired rotation, (3, 3).
        x_des: Desired origin, (3,), m.
        K_t: Translational stiffness in the desired frame, (3, 3) SPD, N/m.
        K_r: Rotational stiffness in the desired frame, (3, 3) SPD, N·m/rad.

    Returns:
        V_s in J.
    """
    R = _as_matrix3(R, "R")
    R_des = _as_matrix3(R_des, "R_des")
    K_t = _as_matrix3(K_t, "K_t")
    K_r = _as_matrix3(K_r, "K_r")
    dp_D = R_des.T @ (np.asarray(x, dtype=float) - np.asarray(x_des, dtype=float))
    V_r, _ = _rotational_spring(R, R_des, K_r)
    return 0.5 * float(dp_D @ K_t @ dp_D) + V_r


def connection_potential(tips, x, rest_lengths, K_hc):
    """Connecting-spring potential V_hc = 1/2 sum_i K_hc,i (||dx_i|| - l_i)^2.

    Args:
        tips: Fingertip positions, (n, 3), m.
        x: Object frame origin x_O, (3,), m.
        rest_lengths: Rest lengths l_i,des, (n,), m.
        K_hc: Connecting stiffnesses, (n,), N/m.

    Returns:
        V_hc in J.
    """
    tips = _as_tips(tips)
    distances = np.linalg.norm(tips - np.asarray(x, dtype=float), axis=1)
    stretch = distances - np.asarray(rest_lengths, dtype=float)
    return 0.5 * float(np.asarray(K_hc, dtype=float) @ (stretch * stretch))


class SipcTerms(NamedTuple):
    """What the s-IPC reports besides V_d and its gradient.

    Attributes:
        frame: The ObjectFrame at the given tips.
        object_wrench: Spatial spring wrench on the virtual object about x_O
            in world, [torque (N·m); force (N)], shape (6,).
        connection_forces: f_i = K_hc,i (||x_i - x_O|| - l_i), (n,), N;
            positive when stretched, i.e. pulling tip i towards x_O.
        spatial_potential: V_s in J.
        connection_potential: V_hc in J.
    """

    frame: ObjectFrame
    object_wrench: np.ndarray
    connection_forces: np.ndarray
    spatial_potential: float
    connection_potential: float


def sipc_potential_and_gradient(tips, X_des, rest_lengths, K_t, K_r, K_hc):
    """Desired potential V_d = V_s + V_hc and its analytic tip gradient.

    The gradient flows through x_O (dx_O/dx_i = I/n), through dR_O/dx_i (the
    rotational spring's torque mapped by W_omega^T) and through the distances
    ||x_i - x_O||. A tip at x_O contributes no connecting-spring gradient
    (its direction is undefined there). At a singular frame the rotational
    spring still counts in V_d but exerts no gradient (W_omega = 0).

    Args:
        tips: Fingertip positions in world, (n, 3), n >= 3, m.
        X_des: Desired object pose: a RigidTransform or (R_des, x_des).
        rest_lengths: Rest lengths l_i,des, (n,), m.
        K_t: Translational stiffness in the desired frame, (3, 3) SPD, N/m.
        K_r: Rotational stiffness in the desired frame, (3, 3) SPD, N·m/rad.
        K_hc: Connecting stiffnesses, (n,), N/m.

    Returns:
        (V_d, dV_dtips, terms): V_d in J, dV_dtips of shape (n, 3) in N (row
        i is dV_d/dx_i), and SipcTerms.
    """
    frame = object_frame(tips)
    tips = np.asarray(tips, dtype=float)
    n = tips.shape[0]
    R_des, x_des = _as_pose(X_des)
    K_t = _as_matrix3(K_t, "K_t")
    K_r = _as_matrix3(K_r, "K_r")
    rest_lengths = np.asarray(rest_lengths, dtype=float)
    K_hc = np.asarray(K_hc, dtype=float)
    if rest_lengths.shape != (n,):
        raise ValueError(
            f"rest_lengths must have shape ({n},), got {rest_lengths.shape}"
        )
    if K_hc.shape != (n,):
        raise ValueError(f"K_hc must have shape ({n},), got {K_hc.shape}")

    # Spatial spring.
    dp_D = R_des.T @ (frame.x - x_des)
    K_dp = K_t @ dp_D
    force = R_des @ K_dp
    force *= -1.0
    V_r, torque = _rotational_spring(frame.R, R_des, K_r)
    V_s = 0.5 * float(dp_D @ K_dp) + V_r

    # Connecting springs.
    offsets = tips - frame.x
    distances = np.sqrt((offsets * offsets).sum(axis=1))
    stretch = distances - rest_lengths
    connection_forces = K_hc * stretch
    V_hc = 0.5 * float(connection_forces @ stretch)
    if distances.min() > 0.0:
        pulls = offsets * (connection_forces / distances)[:, None]
    else:
        safe = np.where(distances > 0.0, distances, 1.0)
        pulls = offsets * (connection_forces / safe)[:, None]
        pulls[distances == 0.0] = 0.0

    # dV/dx_i = pull_i - (sum_j pull_j)/n  (connecting springs, via x_O)
    #           - force/n                 (translational spring, via x_O)
    #           - (W_omega^T torque)_i    (rotational spring, via R_O).
    dV_dtips = (frame.W_omega.T @ torque).reshape(n, 3)
    dV_dtips *= -1.0
    dV_dtips += pulls
    dV_dtips -= (pulls.sum(axis=0) + force) * (1.0 / n)
    terms = SipcTerms(
        frame=frame,
        object_wrench=np.concatenate((torque, force)),
        connection_forces=connection_forces,
        spatial_potential=V_s,
        connection_potential=V_hc,
    )
    return V_s + V_hc, dV_dtips, terms
