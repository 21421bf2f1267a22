"""s-IPC virtual object frame H_ho = [R_O, x_O] of Salvietti et al. eqs. (6)-(7).

x_O is the mean fingertip; R_O is built from the two fingertip-pair
diagonals (4 fingers) and generalised to n >= 3 fingers, with analytic
derivatives with respect to the tips and a finite fallback at singular
configurations. Fingertips are an (n, 3) array of world positions, thumb
first.
"""

import functools
import math
from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

# A frame is singular when a pair vector, the sum of the pair unit vectors or
# the (squared-length-normalised) plane normal falls below this fraction of
# its regular size; the frame and its derivatives are then a finite fallback.
SINGULAR_TOLERANCE = 1e-6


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
