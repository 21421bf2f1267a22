"""s-IPC desired potential V_d = V_s + V_hc and its gradient (Salvietti et al. §III).

V_s is the spatial spring between the virtual object frame and its desired
pose (stiffnesses in the desired frame D; orientation error the quaternion
of R_des^T R_O), V_hc one connecting spring per fingertip; the gradient is
taken with respect to the fingertips, for tau = -D theta_dot - sum_i J_i^T
dV/dx_i + g (eq. (8)).
"""

import math
from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_synergy.jit import kernel
from drake_synergy.linalg_kernels import difference, matmul, matvec
from drake_synergy.object_mapping.sipc_frame import (
    ObjectFrame,
    _as_tips,
    _object_frame_kernel,
    object_frame,
)


def _as_pose(X_des):
    if isinstance(X_des, RigidTransform):
        return (
            np.ascontiguousarray(X_des.rotation().matrix()),
            np.ascontiguousarray(X_des.translation()),
        )
    try:
        R_des, x_des = X_des
    except (TypeError, ValueError):
        raise ValueError(
            "X_des must be a RigidTransform or a pair (R_des (3, 3), x_des (3,))"
        ) from None
    R_des = np.ascontiguousarray(R_des, dtype=float)
    x_des = np.ascontiguousarray(x_des, dtype=float)
    if R_des.shape != (3, 3) or x_des.shape != (3,):
        raise ValueError(
            "X_des must be a pair (R_des (3, 3), x_des (3,)), got shapes "
            f"{R_des.shape} and {x_des.shape}"
        )
    return R_des, x_des


def _as_matrix3(K, name):
    K = np.ascontiguousarray(K, dtype=float)
    if K.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {K.shape}")
    return K


def _as_vector(v, name, n):
    v = np.ascontiguousarray(v, dtype=float)
    if v.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},), got {v.shape}")
    return v


def _as_vector3(v, name):
    return _as_vector(v, name, 3)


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


@kernel
def _rotational_spring_kernel(R, R_des, K_r, torque):
    """V_r = 2 eps^T K_r eps; writes the world torque -dV_r/dphi on the frame.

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
    A = np.empty((3, 3))
    for r in range(3):
        for c in range(3):
            A[r, c] = K_r[r, c] - (half_trace if r == c else 0.0)
    # tr(A R_rel) = tr(R A R_des^T) = tr(B).
    B = matmul(matmul(R, A), np.ascontiguousarray(R_des.T))
    torque[0] = B[2, 1] - B[1, 2]
    torque[1] = B[0, 2] - B[2, 0]
    torque[2] = B[1, 0] - B[0, 1]
    return B[0, 0] + B[1, 1] + B[2, 2] + half_trace


@kernel
def _spatial_spring_kernel(R, x, R_des, x_des, K_t, K_r, wrench):
    """V_s of `spatial_spring_potential`; writes its wrench [torque; force]
    on the virtual object (world, about x_O): force = -R_des K_t dp_D."""
    dp_D = matvec(np.ascontiguousarray(R_des.T), difference(x, x_des))
    K_dp = matvec(K_t, dp_D)
    force = matvec(R_des, K_dp)
    torque = np.empty(3)
    V_r = _rotational_spring_kernel(R, R_des, K_r, torque)
    for c in range(3):
        wrench[c] = torque[c]
        wrench[3 + c] = -force[c]
    return 0.5 * (dp_D[0] * K_dp[0] + dp_D[1] * K_dp[1] + dp_D[2] * K_dp[2]) + V_r


@kernel
def _connection_kernel(tips, x, rest_lengths, K_hc, forces, pulls):
    """V_hc = 1/2 sum_i K_hc,i (||x_i - x_O|| - l_i)^2; writes f_i = K_hc,i
    (||x_i - x_O|| - l_i) and the pulls f_i unit(x_i - x_O) (zero for a tip
    at x_O, where the direction is undefined)."""
    V_hc = 0.0
    for i in range(tips.shape[0]):
        offset = difference(tips[i], x)
        distance = math.sqrt(offset[0] ** 2 + offset[1] ** 2 + offset[2] ** 2)
        stretch = distance - rest_lengths[i]
        forces[i] = K_hc[i] * stretch
        V_hc += 0.5 * forces[i] * stretch
        scale = forces[i] / distance if distance > 0.0 else 0.0
        for c in range(3):
            pulls[i, c] = offset[c] * scale
    return V_hc


@kernel
def _sipc_gradient_kernel(
    tips, R, x, W_omega, references, gains, dV_dtips, wrench, forces
):
    """V_s, V_hc and dV_d/dtips (n, 3) of `sipc_potential_and_gradient`, with
    references = (R_des, x_des, rest_lengths) and gains = (K_t, K_r, K_hc)."""
    R_des, x_des, rest_lengths = references
    K_t, K_r, K_hc = gains
    n = tips.shape[0]
    V_s = _spatial_spring_kernel(R, x, R_des, x_des, K_t, K_r, wrench)
    pulls = np.empty((n, 3))
    V_hc = _connection_kernel(tips, x, rest_lengths, K_hc, forces, pulls)
    # dV/dx_i = pull_i - (sum_j pull_j)/n  (connecting springs, via x_O)
    #           - force/n                 (translational spring, via x_O)
    #           - (W_omega^T torque)_i    (rotational spring, via R_O).
    # with force = wrench[3:] (the spring's force on the object).
    mean = np.zeros(3)
    for c in range(3):
        total = wrench[3 + c]
        for i in range(n):
            total += pulls[i, c]
        mean[c] = total * (1.0 / n)
    for i in range(n):
        for c in range(3):
            j = 3 * i + c
            dV_dtips[i, c] = (
                pulls[i, c]
                - mean[c]
                - (
                    W_omega[0, j] * wrench[0]
                    + W_omega[1, j] * wrench[1]
                    + W_omega[2, j] * wrench[2]
                )
            )
    return V_s, V_hc


@kernel
def sipc_spring_kernel(
    tips, first, second, J, references, gains, R, x, W_omega, wrench, forces, spring
):
    """The s-IPC's spring term of eq. (8) in one call.

    The virtual object frame of the tips (eqs. (6)-(7), `object_frame`; pairs
    `frame_pair_indices`) into R, x, W_omega; V_d = V_s + V_hc and its tip
    gradient (`sipc_potential_and_gradient`, references = (R_des, x_des,
    rest_lengths) and gains = (K_t, K_r, K_hc)) into wrench and forces; and
    spring = -(dV_d/dtheta)^T = -J^T vec(dV_d/dtips) for the stacked
    fingertip Jacobian J (3n, n_theta). Returns (singular, V_d).
    """
    n = tips.shape[0]
    singular = _object_frame_kernel(tips, first, second, R, x, W_omega)
    dV_dtips = np.empty((n, 3))
    V_s, V_hc = _sipc_gradient_kernel(
        tips, R, x, W_omega, references, gains, dV_dtips, wrench, forces
    )
    for j in range(J.shape[1]):
        total = 0.0
        for i in range(n):
            for c in range(3):
                total += dV_dtips[i, c] * J[3 * i + c, j]
        spring[j] = -total
    return singular, V_s + V_hc


@kernel
def sipc_actuation_kernel(
    spring, gravity, D, v, joint_of_actuator, limits, u, saturated
):
    """Eq. (8) on the actuators: tau = -D theta_dot - (dV_d/dtheta)^T + g
    with spring = -(dV_d/dtheta)^T and gravity = g on the independent
    joints; actuator a drives joint joint_of_actuator[a] with
    u_a = clip(tau, +-limits[a]) and saturated_a = 1.0 when clipped.
    Returns False (u then unclipped) when tau is not finite."""
    finite = True
    for a in range(u.shape[0]):
        i = joint_of_actuator[a]
        tau = spring[i] + gravity[i]
        for j in range(v.shape[0]):
            tau -= D[i, j] * v[j]
        if not math.isfinite(tau):
            finite = False
        limit = limits[a]
        saturated[a] = 1.0 if abs(tau) > limit else 0.0
        u[a] = min(max(tau, -limit), limit) if finite else tau
    return finite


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
    x = _as_vector3(x, "x")
    x_des = _as_vector3(x_des, "x_des")
    return float(_spatial_spring_kernel(R, x, R_des, x_des, K_t, K_r, np.empty(6)))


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
    n = tips.shape[0]
    x = _as_vector3(x, "x")
    rest_lengths = _as_vector(rest_lengths, "rest_lengths", n)
    K_hc = _as_vector(K_hc, "K_hc", n)
    forces, pulls = np.empty(n), np.empty((n, 3))
    return float(_connection_kernel(tips, x, rest_lengths, K_hc, forces, pulls))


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
    tips = _as_tips(tips)
    n = tips.shape[0]
    R_des, x_des = _as_pose(X_des)
    K_t = _as_matrix3(K_t, "K_t")
    K_r = _as_matrix3(K_r, "K_r")
    rest_lengths = _as_vector(rest_lengths, "rest_lengths", n)
    K_hc = _as_vector(K_hc, "K_hc", n)
    dV_dtips, wrench, forces = np.empty((n, 3)), np.empty(6), np.empty(n)
    references, gains = (R_des, x_des, rest_lengths), (K_t, K_r, K_hc)
    V_s, V_hc = _sipc_gradient_kernel(
        tips,
        frame.R,
        frame.x,
        frame.W_omega,
        references,
        gains,
        dV_dtips,
        wrench,
        forces,
    )
    terms = SipcTerms(
        frame=frame,
        object_wrench=wrench,
        connection_forces=forces,
        spatial_potential=V_s,
        connection_potential=V_hc,
    )
    return V_s + V_hc, dV_dtips, terms
