"""Static Intrinsically Passive Controller (s-IPC) math on fingertip positions.

Implements Section III of G. Salvietti, T. Wimböck and D. Prattichizzo, "A
Static Intrinsically Passive Controller to Enhance Grasp Stability of
Object-based Mapping between Human and Robotic Hands": a virtual object frame
H_ho = [R_O, x_O] defined by the fingertip positions (eqs. (6)-(7)), the
desired potential V_d = V_s + V_hc (a spatial spring between the virtual
object and its desired pose plus one connecting spring per fingertip), its
analytic gradient with respect to the fingertips, and the damping design by
double diagonalisation on the task coordinates of eqs. (9)-(10).

The controller built on these functions applies (eq. (8))

    tau = -D(theta) theta_dot - sum_i J_i^T dV_dtips[i] + g(theta),

with J_i the translational Jacobian of fingertip i.

Conventions:
    * Fingertips are given as an (n, 3) array of world positions, n >= 3,
      in the hand's finger order (finger 1 = thumb).
    * Stiffnesses are expressed in the DESIRED object frame D: the
      translational error is dp_D = R_des^T (x_O - x_des), the orientation
      error is the unit quaternion (eta, eps) of R_des^T R_O, whose rotation
      axis has the same coordinates in D and in O.
    * Angular velocities and torques are world-frame vectors unless a name
      says otherwise; wrenches are ordered [torque; force] as Drake's
      SpatialForce, taken about x_O.
    * The task coordinates of eqs. (9)-(10) are x_bar = [x_O; orientation;
      ||x_i - x_O||, i = 1..n], with the orientation rate represented by the
      world angular velocity of the frame.
"""

import dataclasses
import functools
import math
from typing import NamedTuple

import numpy as np
import scipy.linalg
from pydrake.math import RigidTransform, RotationMatrix

from drake_synergy import small_linalg

# A frame is singular when a pair vector, the sum of the pair unit vectors or
# the (squared-length-normalised) plane normal falls below this fraction of
# its regular size; the frame and its derivatives are then a finite fallback.
SINGULAR_TOLERANCE = 1e-6
# Relative Tikhonov term added to J_tot M^-1 J_tot^T before inverting it, in
# units of its mean diagonal entry: keeps the task inertia SPD (and finite)
# when J_tot loses rank, and is negligible otherwise.
TASK_INERTIA_REGULARIZATION = 1e-9

_IDENTITY3 = np.eye(3)
_IDENTITY3.setflags(write=False)
_IDENTITY9 = _IDENTITY3.reshape(9)


def _skew_stack(v):
    """S(v_k) for each row of v (k, 3); returns (k, 3, 3)."""
    s = np.zeros((v.shape[0], 3, 3))
    s[:, 0, 1] = -v[:, 2]
    s[:, 0, 2] = v[:, 1]
    s[:, 1, 0] = v[:, 2]
    s[:, 1, 2] = -v[:, 0]
    s[:, 2, 0] = -v[:, 1]
    s[:, 2, 1] = v[:, 0]
    return s


def _cross(a, b):
    """a x b for two 3-vectors (np.cross has a large fixed cost)."""
    return np.array(
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    )


def _vee_of_skew_part(B):
    """vee(B - B^T): the vector a with S(a) = B - B^T for a skew B."""
    return np.array([B[2, 1] - B[1, 2], B[0, 2] - B[2, 0], B[1, 0] - B[0, 1]])


def _as_tips(tips):
    tips = np.asarray(tips, dtype=float)
    if tips.ndim != 2 or tips.shape[1] != 3 or tips.shape[0] < 3:
        raise ValueError(f"tips must have shape (n, 3) with n >= 3, got {tips.shape}")
    return tips


class _Topology(NamedTuple):
    """Constant matrices of the frame rule for a given number of fingers."""

    # (k, n): row k is +1 at the first and -1 at the second finger of pair k,
    # so incidence @ tips stacks the pair vectors x_a - x_b.
    incidence: np.ndarray
    # (n, k): incidence^T (contiguous), sums the pair projectors per finger.
    incidence_T: np.ndarray
    # (n, n): (next_finger @ P)_i = P_{i+1 mod n}.
    next_finger: np.ndarray
    # (n, n): (across @ tips)_i = x_{i+1} - x_{i-1}, cyclic.
    across: np.ndarray


def frame_pairs(n):
    """The finger pairs (i, j) whose unit vectors unit(x_i - x_j) define r_1.

    Fingers are 1-based in the hand's order (finger 1 = thumb).

    * n = 3: (1, 2), (1, 3): the thumb against each opposing finger, so r_1
      bisects the thumb's angle of the fingertip triangle.
    * n >= 4: every diagonal (i, j), j - i >= 2, (i, j) != (1, n), of the
      fingertip polygon 1-2-...-n; for n = 4 this is (1, 3), (2, 4) of eq. (7).

    Args:
        n: Number of fingers, n >= 3.

    Returns:
        List of (i, j) tuples, i < j, 1-based.
    """
    if n < 3:
        raise ValueError(f"n must be >= 3, got {n}")
    if n == 3:
        return [(1, 2), (1, 3)]
    return [
        (i, j) for i in range(1, n + 1) for j in range(i + 2, n + 1) if (i, j) != (1, n)
    ]


@functools.lru_cache(maxsize=16)
def _topology(n):
    pairs = np.array(frame_pairs(n)) - 1
    rows = np.arange(len(pairs))
    incidence = np.zeros((len(pairs), n))
    incidence[rows, pairs[:, 0]] = 1.0
    incidence[rows, pairs[:, 1]] = -1.0
    next_finger = np.roll(np.eye(n), 1, axis=1)
    previous_finger = np.roll(np.eye(n), -1, axis=1)
    topology = _Topology(
        incidence=incidence,
        incidence_T=np.ascontiguousarray(incidence.T),
        next_finger=next_finger,
        across=next_finger - previous_finger,
    )
    for array in topology:
        array.setflags(write=False)
    return topology


class ObjectFrame(NamedTuple):
    """The virtual object frame H_ho = [R_O, x_O] and its first derivatives.

    Attributes:
        R: Rotation R_O = [r_1, r_2, r_3] of the frame in world, (3, 3).
        x: Origin x_O (the fingertip centroid) in world, (3,).
        singular: True when the frame rule is degenerate at these tips (see
            `object_frame`); R is then a finite fallback and W_omega is zero.
        W_omega: (3, 3n) matrix mapping the stacked fingertip velocities
            [p_1_dot; ...; p_n_dot] to the frame's world angular velocity
            omega, with R_dot = S(omega) R.
    """

    R: np.ndarray
    x: np.ndarray
    singular: bool
    W_omega: np.ndarray

    @property
    def n_fingers(self):
        return self.W_omega.shape[1] // 3

    @property
    def dR_dtips(self):
        """dR[a, b] / d tips[i, c] as an array of shape (3, 3, n, 3).

        Derived from W_omega: dR/dp_j = S(W_omega[:, j]) R.
        """
        columns = _skew_stack(self.W_omega.T)  # (3n, 3, 3)
        dR = np.einsum("jac,cb->abj", columns, self.R)
        return dR.reshape(3, 3, self.n_fingers, 3)


def _perpendicular(r1):
    """A vector perpendicular to the unit vector r1 (fallback for r_2)."""
    axis = np.zeros(3)
    axis[np.argmin(np.abs(r1))] = 1.0
    return _cross(axis, r1)


def _fallback_frame(tips, x, offsets, pair_vectors, pair_lengths, s, m, scale2):
    """A finite orthonormal frame for degenerate tips (zero derivatives)."""
    s_norm = math.sqrt(s @ s)
    if s_norm > SINGULAR_TOLERANCE:
        r1 = s / s_norm
    elif pair_lengths.max() > 0.0:
        k = int(np.argmax(pair_lengths))
        r1 = pair_vectors[k] / pair_lengths[k]
    elif scale2 > 0.0:
        i = int(np.argmax(np.einsum("ij,ij->i", offsets, offsets)))
        r1 = offsets[i] / math.sqrt(offsets[i] @ offsets[i])
    else:
        r1 = np.array([1.0, 0.0, 0.0])
    w = _cross(m, r1)
    w_norm = math.sqrt(w @ w)
    if not w_norm > SINGULAR_TOLERANCE * scale2:
        w = _perpendicular(r1)
        w_norm = math.sqrt(w @ w)
    r2 = w / w_norm
    r3 = _cross(r1, r2)
    R = np.column_stack((r1, r2, r3))
    return ObjectFrame(R=R, x=x, singular=True, W_omega=np.zeros((3, 3 * len(tips))))


def object_frame(tips):
    """Virtual object frame of the fingertips, eqs. (6)-(7), with derivatives.

    x_O is the fingertip centroid (eq. (6)). For n fingers the orientation is

        s   = sum_k unit(x_a_k - x_b_k),       r_1 = unit(s),
        m   = sum_i x_i x x_{i+1} (cyclic),    r_2 = unit(m x r_1),
        r_3 = r_1 x r_2,

    with the pairs (a_k, b_k) of `frame_pairs` and m the (twice) vector area
    of the fingertip polygon 1-2-...-n (Newell's normal). For n = 4,
    m = (x_1 - x_3) x (x_2 - x_4) is perpendicular to s, so r_3 = unit(u_13 x
    u_24), r_2 = r_3 x r_1 and the rule is exactly eq. (7): r_1 is the
    normalised sum of the unit diagonals and r_3 is perpendicular to the
    plane they span. For n = 3, m is the normal of the fingertip triangle and
    r_1 bisects the thumb's angle. Sign: r_3 is the right-hand normal of the
    finger order (fingers 1, 2, 3, ... counter-clockwise seen from +r_3).
    For n >= 5 the polygon may be non-planar; r_2 = unit(m x r_1) keeps r_1
    exact and r_3 as close to m as orthogonality allows. The rule is smooth
    wherever it is not singular and equivariant: rigidly moving the tips
    moves the frame with them.

    Singular configurations (a pair with coincident tips, s = 0, e.g.
    u_13 + u_24 = 0, or m parallel to r_1 or zero, e.g. parallel diagonals or
    collinear tips for n = 3) are detected against SINGULAR_TOLERANCE
    (relative to the tips' spread); the frame is then a finite orthonormal
    fallback (r_1 from s, the longest pair or the farthest tip; r_2 from m
    or any perpendicular) with W_omega = 0.

    Args:
        tips: Fingertip positions in world, shape (n, 3), n >= 3, in the
            hand's finger order (finger 1 = thumb).

    Returns:
        ObjectFrame with R, x, singular and W_omega (3, 3n).
    """
    tips = _as_tips(tips)
    n = tips.shape[0]
    topology = _topology(n)
    x = tips.sum(axis=0) * (1.0 / n)
    if not math.isfinite(x[0] + x[1] + x[2]):
        raise ValueError(f"tips must be finite, got {tips.tolist()}")
    offsets = tips - x
    scale2 = float(np.vdot(offsets, offsets))

    pair_vectors = topology.incidence @ tips
    pair_lengths = np.sqrt((pair_vectors * pair_vectors).sum(axis=1))
    # Newell's normal from the centred tips (the same sum, without the
    # cancellation of large absolute positions): m = sum_i P_i x P_{i+1}.
    C = offsets.T @ (topology.next_finger @ offsets)
    m = np.array([C[1, 2] - C[2, 1], C[2, 0] - C[0, 2], C[0, 1] - C[1, 0]])

    if not pair_lengths.min() > SINGULAR_TOLERANCE * math.sqrt(scale2):
        return _fallback_frame(
            tips, x, offsets, pair_vectors, pair_lengths, np.zeros(3), m, scale2
        )
    units = pair_vectors / pair_lengths[:, None]
    s = units.sum(axis=0)
    # The 3-vector algebra below runs on Python floats: for single vectors it
    # is several times cheaper than small numpy arrays.
    sx, sy, sz = s.tolist()
    s_norm = math.sqrt(sx * sx + sy * sy + sz * sz)
    if not s_norm > SINGULAR_TOLERANCE:
        return _fallback_frame(
            tips, x, offsets, pair_vectors, pair_lengths, s, m, scale2
        )
    inv_s_norm = 1.0 / s_norm
    ax, ay, az = sx * inv_s_norm, sy * inv_s_norm, sz * inv_s_norm  # r_1
    mx, my, mz = m.tolist()
    wx, wy, wz = my * az - mz * ay, mz * ax - mx * az, mx * ay - my * ax
    w_norm = math.sqrt(wx * wx + wy * wy + wz * wz)
    if not w_norm > SINGULAR_TOLERANCE * scale2:
        return _fallback_frame(
            tips, x, offsets, pair_vectors, pair_lengths, s, m, scale2
        )
    inv_w_norm = 1.0 / w_norm
    bx, by, bz = wx * inv_w_norm, wy * inv_w_norm, wz * inv_w_norm  # r_2
    cx, cy, cz = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx  # r_3

    # ds/dtips (3, 3n): block i = sum_k incidence[k, i] (I - u_k u_k^T) / L_k.
    k = units.shape[0]
    outer_units = (units[:, :, None] * units[:, None, :]).reshape(k, 9)
    projectors = (_IDENTITY9 - outer_units) / pair_lengths[:, None]
    ds = (topology.incidence_T @ projectors).reshape(n, 3, 3)
    ds = ds.transpose(1, 0, 2).reshape(3, 3 * n)
    # omega = r_1 x r1_dot + (r_3 . r2_dot) r_1 for R = [r_1, r_2, r_3], with
    # r1_dot = (I - r_1 r_1^T) s_dot / |s| and, as r_3 is normal to r_2,
    # r_3 . r2_dot = r_3 . w_dot / |w|, w_dot = m_dot x r_1 + m x r1_dot,
    # m_dot = sum_i (x_{i+1} - x_{i-1}) x x_i_dot:
    #   r_3 . (m x r1_dot) = ((r_3 x m) normal to r_1) . s_dot / |s|,
    #   r_3 . (m_dot x r_1) = sum_i (r_2 x (x_{i+1} - x_{i-1})) . x_i_dot.
    ex, ey, ez = cy * mz - cz * my, cz * mx - cx * mz, cx * my - cy * mx
    along = ex * ax + ey * ay + ez * az
    scale_c = inv_s_norm * inv_w_norm
    c = np.array(
        [
            (ex - along * ax) * scale_c,
            (ey - along * ay) * scale_c,
            (ez - along * az) * scale_c,
        ]
    )
    skew_r2_T = np.array(
        [
            [0.0, bz * inv_w_norm, -by * inv_w_norm],
            [-bz * inv_w_norm, 0.0, bx * inv_w_norm],
            [by * inv_w_norm, -bx * inv_w_norm, 0.0],
        ]
    )
    r3_dot_r2_rate = c @ ds
    r3_dot_r2_rate += ((topology.across @ tips) @ skew_r2_T).reshape(3 * n)
    skew_r1 = np.array(
        [
            [0.0, -az * inv_s_norm, ay * inv_s_norm],
            [az * inv_s_norm, 0.0, -ax * inv_s_norm],
            [-ay * inv_s_norm, ax * inv_s_norm, 0.0],
        ]
    )
    W_omega = skew_r1 @ ds
    W_omega += np.array([[ax], [ay], [az]]) * r3_dot_r2_rate
    R = np.array([[ax, bx, cx], [ay, by, cy], [az, bz, cz]])
    return ObjectFrame(R=R, x=x, singular=False, W_omega=W_omega)


def virtual_object_frame(tips):
    """The virtual object frame H_ho of eqs. (6)-(7) as a RigidTransform.

    Args:
        tips: Fingertip positions in world, shape (n, 3), n >= 3.

    Returns:
        (X_WO, singular): the pose of the frame in world and the singularity
        flag of `object_frame`.
    """
    frame = object_frame(tips)
    X_WO = RigidTransform(RotationMatrix(frame.R), frame.x)
    return X_WO, frame.singular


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


def task_jacobian_from_tips(frame, tips):
    """B with x_bar_dot = B p_dot on the task coordinates of eqs. (9)-(10).

    x_bar = [x_O (3); orientation (3), as the world angular velocity;
    ||x_i - x_O||, i = 1..n], p = [x_1; ...; x_n]. Rows: I/n per tip;
    W_omega; u_i^T (delta_ij - 1/n) with u_i = unit(x_i - x_O) (zero when
    x_i = x_O). Then J_tot = B J_tips with J_tips the (3n, n_theta) stacked
    translational fingertip Jacobians. At a singular frame the orientation
    rows are zero (W_omega = 0); task_inertia's regularisation covers the
    rank loss.

    Args:
        frame: ObjectFrame of `tips`.
        tips: Fingertip positions, (n, 3), m.

    Returns:
        B of shape (6 + n, 3n).
    """
    tips = _as_tips(tips)
    n = tips.shape[0]
    if frame.W_omega.shape != (3, 3 * n):
        raise ValueError(
            f"frame must belong to {n} tips, its W_omega has shape "
            f"{frame.W_omega.shape}"
        )
    offsets = tips - frame.x
    distances = np.linalg.norm(offsets, axis=1)
    units = offsets / np.where(distances > 0.0, distances, 1.0)[:, None]
    units[distances == 0.0] = 0.0
    B = np.empty((6 + n, 3 * n))
    B[0:3] = np.tile(_IDENTITY3 / n, (1, n))
    B[3:6] = frame.W_omega
    radial = np.zeros((n, n, 3))
    radial[np.arange(n), np.arange(n)] = units
    radial -= units[:, None, :] / n
    B[6:] = radial.reshape(n, 3 * n)
    return B


def stiffness_block(K_t, K_r, K_hc, R_des=None):
    """Task stiffness K_x = blkdiag(K_t, K_r, diag(K_hc)) on x_bar.

    K_r is the stiffness per radian of small rotations: 2 eps^T K_r eps
    = 1/2 phi^T K_r phi + O(phi^4). Since B (task_jacobian_from_tips) uses
    world coordinates, pass R_des to rotate the stiffnesses given in the
    desired frame into world (R_des K R_des^T); without it they are used as
    given (exact for isotropic K_t and K_r).

    Args:
        K_t: (3, 3) SPD, N/m.
        K_r: (3, 3) SPD, N·m/rad.
        K_hc: (n,) positive, N/m.
        R_des: Optional desired rotation (3, 3).

    Returns:
        K_x of shape (6 + n, 6 + n).
    """
    K_t = _as_matrix3(K_t, "K_t")
    K_r = _as_matrix3(K_r, "K_r")
    K_hc = np.asarray(K_hc, dtype=float)
    if K_hc.ndim != 1:
        raise ValueError(f"K_hc must have shape (n,), got {K_hc.shape}")
    if R_des is not None:
        R_des = _as_matrix3(R_des, "R_des")
        K_t = R_des @ K_t @ R_des.T
        K_r = R_des @ K_r @ R_des.T
    return scipy.linalg.block_diag(K_t, K_r, np.diag(K_hc))


def task_inertia(J_tot, M=None, *, M_inv=None, regularization=None):
    """Task-space inertia Lambda_x = (J_tot M^-1 J_tot^T + mu I)^-1.

    mu = regularization * tr(J_tot M^-1 J_tot^T) / m: a relative
    Tikhonov term that keeps Lambda_x SPD and finite when J_tot loses rank
    (directions the joints cannot move then get a large, finite inertia).

    Args:
        J_tot: Task Jacobian (m, n_theta).
        M: Joint inertia (n_theta, n_theta) SPD; or give M_inv instead.
        M_inv: Inverse joint inertia (n_theta, n_theta).
        regularization: Relative mu; TASK_INERTIA_REGULARIZATION if None.

    Returns:
        Lambda_x of shape (m, m), symmetric positive definite.
    """
    J_tot = np.asarray(J_tot, dtype=float)
    if J_tot.ndim != 2:
        raise ValueError(f"J_tot must have shape (m, n_theta), got {J_tot.shape}")
    if (M is None) == (M_inv is None):
        raise ValueError("give exactly one of M and M_inv")
    n_theta = J_tot.shape[1]
    matrix = np.asarray(M if M is not None else M_inv, dtype=float)
    if matrix.shape != (n_theta, n_theta):
        name = "M" if M is not None else "M_inv"
        raise ValueError(
            f"{name} must have shape ({n_theta}, {n_theta}), got {matrix.shape}"
        )
    # LAPACK directly (small_linalg): the wrappers of numpy and scipy cost
    # more than the 10 x 12 algebra (the controller refreshes D at every
    # damping period).
    if M is not None:
        M_inv_Jt = small_linalg.spd_solve(matrix, J_tot.T)
    else:
        M_inv_Jt = matrix @ J_tot.T
    mobility = J_tot @ M_inv_Jt
    mobility = 0.5 * (mobility + mobility.T)
    if regularization is None:
        regularization = TASK_INERTIA_REGULARIZATION
    if regularization < 0.0:
        raise ValueError(f"regularization must be >= 0, got {regularization}")
    m = mobility.shape[0]
    mu = regularization * np.trace(mobility) / m
    # Guards an all-zero J_tot, where the relative term would vanish too.
    mobility[np.diag_indices(m)] += max(mu, np.finfo(float).tiny)
    Lambda_x = small_linalg.spd_solve(mobility, np.eye(m))
    return 0.5 * (Lambda_x + Lambda_x.T)


def double_diagonalization_damping(K_x, Lambda_x, xi=0.7):
    """Task damping D_x by double diagonalisation of K_x and Lambda_x.

    Solves K_x v = lambda Lambda_x v; with V the Lambda_x-orthonormal
    eigenvectors, Q = V^T Lambda_x = V^-1 gives Lambda_x = Q^T Q and
    K_x = Q^T diag(lambda) Q, and D_x = 2 Q^T diag(xi_i sqrt(lambda_i)) Q:
    each decoupled mode of the linearised system gets damping ratio xi_i.

    Args:
        K_x: Task stiffness (m, m), symmetric positive semi-definite.
        Lambda_x: Task inertia (m, m), symmetric positive definite.
        xi: Damping ratio, a positive scalar or (m,) positive values applied
            to the modes in ascending order of lambda.

    Returns:
        D_x of shape (m, m), symmetric positive semi-definite.
    """
    K_x = np.asarray(K_x, dtype=float)
    Lambda_x = np.asarray(Lambda_x, dtype=float)
    if K_x.ndim != 2 or K_x.shape[0] != K_x.shape[1]:
        raise ValueError(f"K_x must be square, got shape {K_x.shape}")
    if Lambda_x.shape != K_x.shape:
        raise ValueError(
            f"Lambda_x must have the shape of K_x {K_x.shape}, got {Lambda_x.shape}"
        )
    xi = np.broadcast_to(np.asarray(xi, dtype=float), (K_x.shape[0],))
    if not np.all(xi > 0.0):
        raise ValueError(f"xi must be > 0 (scalar or ({K_x.shape[0]},)), got {xi}")
    # The generalised problem through the Cholesky factor Lambda_x = L L^T:
    # L^-1 K_x L^-T u = lambda u, V = L^-T U (Lambda_x-orthonormal) and
    # Q = V^T Lambda_x = U^T L^T.
    L = small_linalg.cholesky(Lambda_x)
    L_inv = small_linalg.solve(L, np.eye(L.shape[0]))
    C = L_inv @ K_x @ L_inv.T
    eigenvalues, U = small_linalg.eigh(0.5 * (C + C.T))
    Q = U.T @ L.T
    # Rounding can leave tiny negative eigenvalues for a PSD K_x.
    gains = 2.0 * xi * np.sqrt(np.clip(eigenvalues, 0.0, None))
    D_x = Q.T @ (gains[:, None] * Q)
    return 0.5 * (D_x + D_x.T)


def joint_damping_matrix(J_tot, M, K_x, xi=0.7, joint_damping=0.0):
    """Joint damping D = J_tot^T D_x J_tot + joint_damping I of eq. (8).

    Args:
        J_tot: Task Jacobian (6 + n, n_theta), J_tot = B J_tips.
        M: Joint inertia (n_theta, n_theta) SPD, kg·m².
        K_x: Task stiffness (6 + n, 6 + n), see stiffness_block.
        xi: Damping ratio (scalar or per mode).
        joint_damping: Extra diagonal joint damping >= 0, N·m·s/rad.

    Returns:
        D of shape (n_theta, n_theta): symmetric PSD, PD if joint_damping > 0.
    """
    if not joint_damping >= 0.0:
        raise ValueError(f"joint_damping must be >= 0, got {joint_damping}")
    J_tot = np.asarray(J_tot, dtype=float)
    Lambda_x = task_inertia(J_tot, M)
    D_x = double_diagonalization_damping(K_x, Lambda_x, xi)
    D = J_tot.T @ D_x @ J_tot
    D = 0.5 * (D + D.T)
    D[np.diag_indices(D.shape[0])] += joint_damping
    return D


@dataclasses.dataclass
class SipcParams:
    """Gains of the s-IPC, loadable with pydrake.common.yaml.yaml_load_typed.

    For example, in a scenario file::

        K_t: [1000, 1000, 1000]
        K_r: [0.05, 0.05, 0.05]
        K_hc: [250, 300, 300, 300]
        xi: 0.7
    """

    # Diagonal of the translational object stiffness K_t in the desired
    # object frame, 3 entries, N/m.
    # The default is stiff relative to K_hc: the virtual object is the tip
    # centroid, so when a finger loses contact its tip drags the centroid;
    # the other fingers keep the object still when K_t is about
    # (1 + (n-1)^2)/(n-1) K_hc (3.3 K_hc for 4 fingers).
    K_t: list[float] = dataclasses.field(default_factory=lambda: [1000.0] * 3)

    # Diagonal of the rotational object stiffness K_r in the desired object
    # frame, 3 entries, N·m/rad (per radian of small rotations).
    # Soft by default: a finger that loses contact rotates the frame of
    # eq. (7), and a stiff K_r then twists the object out of the grasp.
    K_r: list[float] = dataclasses.field(default_factory=lambda: [0.05] * 3)

    # Connecting stiffness K_hc,i per finger in the hand's order, N/m; a
    # single entry is used for every finger (the default, so it fits any
    # hand), otherwise one entry per finger.
    K_hc: list[float] = dataclasses.field(default_factory=lambda: [300.0])

    # Damping ratio of every task mode (double diagonalisation), > 0.
    xi: float = 0.7

    # Extra diagonal joint damping added to D, N·m·s/rad, >= 0.
    joint_damping: float = 0.01

    # How often the damping matrix D is recomputed, s; 0 = every step.
    damping_period: float = 0.005

    def validate(self, n_fingers):
        """Raises ValueError naming the first invalid field.

        Args:
            n_fingers: Number of fingers of the hand (>= 3).
        """
        if n_fingers < 3:
            raise ValueError(f"n_fingers must be >= 3, got {n_fingers}")
        for name in ("K_t", "K_r"):
            values = getattr(self, name)
            if len(values) != 3:
                raise ValueError(f"{name} must have 3 entries, got {len(values)}")
            _check_positive(name, values)
        if len(self.K_hc) not in (1, n_fingers):
            raise ValueError(
                f"K_hc must have 1 or {n_fingers} entries (one per finger), "
                f"got {len(self.K_hc)}"
            )
        _check_positive("K_hc", self.K_hc)
        if not (math.isfinite(self.xi) and self.xi > 0.0):
            raise ValueError(f"xi must be finite and > 0, got {self.xi}")
        if not (math.isfinite(self.joint_damping) and self.joint_damping >= 0.0):
            raise ValueError(
                f"joint_damping must be finite and >= 0, got {self.joint_damping}"
            )
        if not (math.isfinite(self.damping_period) and self.damping_period >= 0.0):
            raise ValueError(
                f"damping_period must be finite and >= 0 s, got {self.damping_period}"
            )

    def K_t_matrix(self):
        """K_t as a (3, 3) diagonal matrix, N/m."""
        return np.diag(np.asarray(self.K_t, dtype=float))

    def K_r_matrix(self):
        """K_r as a (3, 3) diagonal matrix, N·m/rad."""
        return np.diag(np.asarray(self.K_r, dtype=float))

    def K_hc_vector(self, n_fingers):
        """K_hc as an (n_fingers,) array, broadcasting a single entry, N/m."""
        K_hc = np.asarray(self.K_hc, dtype=float)
        if K_hc.shape not in ((1,), (n_fingers,)):
            raise ValueError(
                f"K_hc must have 1 or {n_fingers} entries, got {K_hc.shape[0]}"
            )
        return np.broadcast_to(K_hc, (n_fingers,)).copy()


def _check_positive(name, values):
    for value in values:
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(
                f"{name} entries must be finite and > 0, got {list(values)}"
            )
