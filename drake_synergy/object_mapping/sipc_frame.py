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

from drake_synergy.jit import kernel
from drake_synergy.linalg_kernels import cross, difference, scaled

# A frame is singular when a pair vector, the sum of the pair unit vectors or
# the (squared-length-normalised) plane normal falls below this fraction of
# its regular size; the frame and its derivatives are then a finite fallback.
SINGULAR_TOLERANCE = 1e-6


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


def _as_tips(tips):
    tips = np.ascontiguousarray(tips, dtype=float)
    if tips.ndim != 2 or tips.shape[1] != 3 or tips.shape[0] < 3:
        raise ValueError(f"tips must have shape (n, 3) with n >= 3, got {tips.shape}")
    return tips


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
def frame_pair_indices(n):
    """`frame_pairs` as two read-only 0-based index arrays (first, second)."""
    pairs = np.array(frame_pairs(n), dtype=np.int64) - 1
    first = np.ascontiguousarray(pairs[:, 0])
    second = np.ascontiguousarray(pairs[:, 1])
    first.setflags(write=False)
    second.setflags(write=False)
    return first, second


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


@kernel
def _fallback_frame_kernel(tips, x, pair_vectors, pair_lengths, s, m, scale2, R):
    """A finite orthonormal frame R for degenerate tips (see object_frame)."""
    n = tips.shape[0]
    s_norm = math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
    r1 = np.zeros(3)
    longest = 0
    for k in range(pair_lengths.shape[0]):
        if pair_lengths[k] > pair_lengths[longest]:
            longest = k
    if s_norm > SINGULAR_TOLERANCE:
        for c in range(3):
            r1[c] = s[c] / s_norm
    elif pair_lengths[longest] > 0.0:
        for c in range(3):
            r1[c] = pair_vectors[longest, c] / pair_lengths[longest]
    elif scale2 > 0.0:
        farthest, farthest2 = 0, -1.0
        for i in range(n):
            d2 = 0.0
            for c in range(3):
                d2 += (tips[i, c] - x[c]) ** 2
            if d2 > farthest2:
                farthest, farthest2 = i, d2
        for c in range(3):
            r1[c] = (tips[farthest, c] - x[c]) / math.sqrt(farthest2)
    else:
        r1[0] = 1.0
    w = cross(m, r1)
    w_norm = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    if not w_norm > SINGULAR_TOLERANCE * scale2:
        # Any vector perpendicular to r1: its least-aligned axis times r1.
        axis = np.zeros(3)
        smallest = 0
        for c in range(1, 3):
            if abs(r1[c]) < abs(r1[smallest]):
                smallest = c
        axis[smallest] = 1.0
        w = cross(axis, r1)
        w_norm = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    r2 = scaled(w, 1.0 / w_norm)
    r3 = cross(r1, r2)
    for c in range(3):
        R[c, 0], R[c, 1], R[c, 2] = r1[c], r2[c], r3[c]


@kernel
def _object_frame_kernel(tips, first, second, R, x, W_omega):
    """Eqs. (6)-(7) for n tips: writes R (3, 3), x (3,) and W_omega (3, 3n);
    returns True at a singular frame (R a fallback, W_omega = 0). The rule
    and its derivative are documented in `object_frame`."""
    n = tips.shape[0]
    n_pairs = first.shape[0]
    for c in range(3):
        total = 0.0
        for i in range(n):
            total += tips[i, c]
        x[c] = total * (1.0 / n)
    offsets = np.empty((n, 3))
    scale2 = 0.0
    for i in range(n):
        for c in range(3):
            offsets[i, c] = tips[i, c] - x[c]
            scale2 += offsets[i, c] * offsets[i, c]
    pair_vectors = np.empty((n_pairs, 3))
    pair_lengths = np.empty(n_pairs)
    shortest = np.inf
    for k in range(n_pairs):
        length2 = 0.0
        for c in range(3):
            pair_vectors[k, c] = tips[first[k], c] - tips[second[k], c]
            length2 += pair_vectors[k, c] * pair_vectors[k, c]
        pair_lengths[k] = math.sqrt(length2)
        shortest = min(shortest, pair_lengths[k])
    # Newell's normal from the centred tips (the same sum, without the
    # cancellation of large absolute positions): m = sum_i P_i x P_{i+1}.
    m = np.zeros(3)
    for i in range(n):
        area = cross(offsets[i], offsets[(i + 1) % n])
        for c in range(3):
            m[c] += area[c]
    for r in range(3):
        for j in range(3 * n):
            W_omega[r, j] = 0.0
    s = np.zeros(3)
    if not shortest > SINGULAR_TOLERANCE * math.sqrt(scale2):
        _fallback_frame_kernel(tips, x, pair_vectors, pair_lengths, s, m, scale2, R)
        return True
    units = np.empty((n_pairs, 3))
    for k in range(n_pairs):
        for c in range(3):
            units[k, c] = pair_vectors[k, c] / pair_lengths[k]
            s[c] += units[k, c]
    s_norm = math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
    if not s_norm > SINGULAR_TOLERANCE:
        _fallback_frame_kernel(tips, x, pair_vectors, pair_lengths, s, m, scale2, R)
        return True
    r1 = scaled(s, 1.0 / s_norm)
    w = cross(m, r1)
    w_norm = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    if not w_norm > SINGULAR_TOLERANCE * scale2:
        _fallback_frame_kernel(tips, x, pair_vectors, pair_lengths, s, m, scale2, R)
        return True
    r2 = scaled(w, 1.0 / w_norm)
    r3 = cross(r1, r2)

    # ds/dtips (3, 3n): block i = sum_k incidence[k, i] (I - u_k u_k^T) / L_k.
    ds = np.zeros((3, 3 * n))
    for k in range(n_pairs):
        a, b = 3 * first[k], 3 * second[k]
        for r in range(3):
            for c in range(3):
                P = ((1.0 if r == c else 0.0) - units[k, r] * units[k, c]) / (
                    pair_lengths[k]
                )
                ds[r, a + c] += P
                ds[r, b + c] -= P
    # omega = r_1 x r1_dot + (r_3 . r2_dot) r_1 for R = [r_1, r_2, r_3], with
    # r1_dot = (I - r_1 r_1^T) s_dot / |s| and, as r_3 is normal to r_2,
    # r_3 . r2_dot = r_3 . w_dot / |w|, w_dot = m_dot x r_1 + m x r1_dot,
    # m_dot = sum_i (x_{i+1} - x_{i-1}) x x_i_dot:
    #   r_3 . (m x r1_dot) = ((r_3 x m) normal to r_1) . s_dot / |s|,
    #   r_3 . (m_dot x r_1) = sum_i (r_2 x (x_{i+1} - x_{i-1})) . x_i_dot.
    e = cross(r3, m)
    along = e[0] * r1[0] + e[1] * r1[1] + e[2] * r1[2]
    c_vec = scaled(difference(e, scaled(r1, along)), 1.0 / (s_norm * w_norm))
    rate = np.zeros(3 * n)
    for j in range(3 * n):
        rate[j] = c_vec[0] * ds[0, j] + c_vec[1] * ds[1, j] + c_vec[2] * ds[2, j]
    for i in range(n):
        across = difference(tips[(i + 1) % n], tips[(i - 1) % n])
        turn = cross(r2, across)
        for c in range(3):
            rate[3 * i + c] += turn[c] / w_norm
    # W_omega = S(r_1) ds / |s| + r_1 rate.
    for j in range(3 * n):
        d0, d1, d2 = ds[0, j] / s_norm, ds[1, j] / s_norm, ds[2, j] / s_norm
        W_omega[0, j] = r1[1] * d2 - r1[2] * d1 + r1[0] * rate[j]
        W_omega[1, j] = r1[2] * d0 - r1[0] * d2 + r1[1] * rate[j]
        W_omega[2, j] = r1[0] * d1 - r1[1] * d0 + r1[2] * rate[j]
    for c in range(3):
        R[c, 0], R[c, 1], R[c, 2] = r1[c], r2[c], r3[c]
    return False


@kernel
def pose_vector_kernel(R, x, out):
    """The frame (R, x) as [x, y, z, qw, qx, qy, qz] into out[:7].

    The quaternion follows Drake's RotationMatrix.ToQuaternion: built from
    the largest of the trace and the diagonal entries (the best conditioned
    of the four formulas), w >= 0, unit norm; it equals Drake's to rounding
    (the order in which its compiled code sums the norm). A log then reads
    the numbers of a RigidTransform without one being built at every tick.
    """
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    if trace >= R[0, 0] and trace >= R[1, 1] and trace >= R[2, 2]:
        w = 1.0 + trace
        qx = R[2, 1] - R[1, 2]
        qy = R[0, 2] - R[2, 0]
        qz = R[1, 0] - R[0, 1]
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        w = R[2, 1] - R[1, 2]
        qx = 1.0 - (trace - 2 * R[0, 0])
        qy = R[0, 1] + R[1, 0]
        qz = R[0, 2] + R[2, 0]
    elif R[1, 1] >= R[2, 2]:
        w = R[0, 2] - R[2, 0]
        qx = R[0, 1] + R[1, 0]
        qy = 1.0 - (trace - 2 * R[1, 1])
        qz = R[1, 2] + R[2, 1]
    else:
        w = R[1, 0] - R[0, 1]
        qx = R[0, 2] + R[2, 0]
        qy = R[1, 2] + R[2, 1]
        qz = 1.0 - (trace - 2 * R[2, 2])
    norm = math.sqrt((qx * qx + qz * qz) + (qy * qy + w * w))
    scale = (-1.0 if w < 0 else 1.0) / norm
    out[0], out[1], out[2] = x[0], x[1], x[2]
    out[3], out[4], out[5], out[6] = w * scale, qx * scale, qy * scale, qz * scale


def pose_vector(R, x):
    """A frame's rotation R (3, 3) and origin x (3,) as the vector
    [x, y, z, qw, qx, qy, qz] (recorder.pose_to_vector's layout)."""
    R = np.ascontiguousarray(R, dtype=float)
    x = np.ascontiguousarray(x, dtype=float)
    if R.shape != (3, 3) or x.shape != (3,):
        raise ValueError(
            f"R must have shape (3, 3) and x shape (3,), got {R.shape}, {x.shape}"
        )
    out = np.empty(7)
    pose_vector_kernel(R, x, out)
    return out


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
    if not np.all(np.isfinite(tips)):
        raise ValueError(f"tips must be finite, got {tips.tolist()}")
    n = tips.shape[0]
    R, x, W_omega = np.empty((3, 3)), np.empty(3), np.empty((3, 3 * n))
    singular = _object_frame_kernel(tips, *frame_pair_indices(n), R, x, W_omega)
    return ObjectFrame(R=R, x=x, singular=bool(singular), W_omega=W_omega)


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
