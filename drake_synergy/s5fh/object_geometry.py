"""Closest points between the S5FH's finger geometry and a known object model.

The objects of Table II are recognised and placed at a known pose (seed 001
§IV-B, §V): a sphere, a cylinder or a box (a plate is a thin box). Here:

* ``object_closest_points``: closest surface points, outward normals and
  signed distances of points, in closed form per shape;
* ``segment_closest_parameters``: the point of each finger segment (a
  capsule's axis, or a sphere's centre) of least signed distance to the
  object, in closed form: sphere, the projection of the centre on the
  segment; box, the segment's squared distance is piecewise quadratic in the
  segment parameter t between the t where a coordinate crosses a face plane,
  and inside the box the signed distance is the largest of the linear face
  excesses, so the minimiser is one of a handful of candidates (every
  interval's stationary point, every breakpoint, every crossing of two face
  excesses, the ends); cylinder, the candidates are the segment's closest
  point to the axis line (the side), the crossings of the end planes and
  the ends. The signed distance of a convex set is convex along a segment,
  so a candidate that is a local minimum is the minimum; where none is (a
  segment closest to a cylinder's rim), a golden-section search on the
  convex function decides, for those segments only.

Both are compiled kernels (closest_point_kernel, segment_parameter_kernel:
one point or segment, callable from other kernels); the functions here
check their arguments and run them on arrays.

Everything is in the palm frame and SI units.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from drake_synergy.jit import kernel

SHAPES = ("sphere", "cylinder", "box")
# Golden-section iterations of the fallback search (0.618^50 ~ 3e-11 of the
# segment length) and the step of the candidates' local-minimum test.
_GOLDEN_ITERATIONS = 50
_INV_PHI = (math.sqrt(5.0) - 1.0) / 2.0
_LOCAL_STEP = 1e-6
# A candidate is a local minimum when its neighbours are not lower by more
# than this (m: round-off of the closed forms).
_LOCAL_TOLERANCE = 1e-12


@dataclasses.dataclass(frozen=True)
class ObjectModel:
    """A known object in the palm frame.

    Attributes:
        shape: "sphere" (size (R,)), "cylinder" (size (R, L), axis = the
            object frame's z) or "box" (size = the three edge lengths).
        size: See shape, m.
        R_PO: Object orientation in the palm frame (3, 3).
        p_PO: Object centre in the palm frame (3,), m.
    """

    shape: str
    size: tuple
    R_PO: np.ndarray
    p_PO: np.ndarray

    def __post_init__(self):
        if self.shape not in SHAPES:
            raise ValueError(f"shape must be one of {SHAPES}, got {self.shape!r}")
        n = {"sphere": 1, "cylinder": 2, "box": 3}[self.shape]
        size = np.asarray(self.size, dtype=float)
        if size.shape != (n,) or not np.all(size > 0):
            raise ValueError(f"a {self.shape} needs {n} sizes > 0, got {self.size}")
        R = np.asarray(self.R_PO, dtype=float)
        p = np.asarray(self.p_PO, dtype=float)
        if R.shape != (3, 3) or p.shape != (3,):
            raise ValueError("R_PO must be (3, 3) and p_PO (3,)")
        object.__setattr__(self, "size", tuple(float(s) for s in size))
        object.__setattr__(self, "R_PO", R)
        object.__setattr__(self, "p_PO", p)
        # The kernels' (shape, dims, R_PO, p_PO): dims (3,) = (R, 0, 0),
        # (R, h, 0) with h the half length, or the half edges.
        dims = np.zeros(3)
        if self.shape == "box":
            dims[:] = size / 2
        else:
            dims[0] = size[0]
            if self.shape == "cylinder":
                dims[1] = size[1] / 2
        arguments = (
            SHAPES.index(self.shape),
            dims,
            np.ascontiguousarray(R),
            np.ascontiguousarray(p),
        )
        object.__setattr__(self, "kernel_arguments", arguments)

    def moved(self, p_PO) -> ObjectModel:
        """The same object with its centre at p_PO."""
        return dataclasses.replace(self, p_PO=np.asarray(p_PO, dtype=float))


def object_closest_points(obj: ObjectModel, points):
    """Closest surface points, outward unit normals and signed distances.

    Closed forms in the object frame (q = R_PO^T (p - p_PO)):

    * sphere: c = R q / |q|, n = q / |q|, d = |q| - R;
    * cylinder (radius R, half length h, axis z): outside, clamp the radial
      part to R and z to [-h, h]; inside, project onto the nearer of the
      side (d = rho - R) and the end face (d = |z| - h);
    * box (half edges e): outside, clamp to the box; inside, project onto
      the nearest face.

    Outside, n = (p - c) / |p - c| (a face normal, or the direction from an
    edge); inside, the normal of the face projected on (closest_point_kernel).

    Args:
        obj: The object.
        points: (n, 3) palm-frame points, m.

    Returns:
        (c (n, 3), n_out (n, 3), d (n,)): palm frame, d < 0 inside.
    """
    p = np.ascontiguousarray(np.atleast_2d(np.asarray(points, dtype=float)))
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got {p.shape}")
    c, n, d = np.empty_like(p), np.empty_like(p), np.empty(len(p))
    closest_points_kernel(*obj.kernel_arguments, p, c, n, d)
    return c, n, d


def object_signed_distances(obj: ObjectModel, points) -> np.ndarray:
    """The signed distances of ``object_closest_points`` alone (n,)."""
    return object_closest_points(obj, points)[2]


@kernel
def closest_point_kernel(shape, dims, R, o, p0, p1, p2, out):
    """``object_closest_points`` of the palm-frame point (p0, p1, p2): the
    closest surface point into out[0:3], the outward normal into out[3:6]
    (palm frame); returns the signed distance. shape: the index in SHAPES;
    dims: (R, 0, 0), (R, h, 0) or the half edges e; R, o: R_PO, p_PO."""
    # q = R_PO^T (p - p_PO)
    x0, x1, x2 = p0 - o[0], p1 - o[1], p2 - o[2]
    q0 = x0 * R[0, 0] + x1 * R[1, 0] + x2 * R[2, 0]
    q1 = x0 * R[0, 1] + x1 * R[1, 1] + x2 * R[2, 1]
    q2 = x0 * R[0, 2] + x1 * R[1, 2] + x2 * R[2, 2]
    outside = False
    if shape == 0:
        radius = dims[0]
        rho = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2)
        if rho > 0:
            n0, n1, n2 = q0 / rho, q1 / rho, q2 / rho
        else:
            n0, n1, n2 = 0.0, 0.0, 1.0
        c0, c1, c2 = radius * n0, radius * n1, radius * n2
        d = rho - radius
    elif shape == 1:
        radius, half = dims[0], dims[1]
        rho = math.sqrt(q0 * q0 + q1 * q1)
        if rho > 0:
            r0, r1 = q0 / rho, q1 / rho
        else:
            r0, r1 = 1.0, 0.0
        d_side, d_end = rho - radius, abs(q2) - half
        sign_z = 1.0 if q2 >= 0 else -1.0
        if d_side <= 0 and d_end <= 0:
            d = max(d_side, d_end)
            if d_side >= d_end:  # onto the side
                c0, c1, c2 = r0 * radius, r1 * radius, q2
                n0, n1, n2 = r0, r1, 0.0
            else:  # onto the end face
                c0, c1, c2 = r0 * rho, r1 * rho, sign_z * half
                n0, n1, n2 = 0.0, 0.0, sign_z
        else:
            reach = min(rho, radius)
            c0, c1, c2 = r0 * reach, r1 * reach, _clip(q2, -half, half)
            outside = True
    else:
        e0, e1, e2 = dims[0], dims[1], dims[2]
        x0, x1, x2 = abs(q0) - e0, abs(q1) - e1, abs(q2) - e2
        c0, c1, c2 = _clip(q0, -e0, e0), _clip(q1, -e1, e1), _clip(q2, -e2, e2)
        if x0 <= 0 and x1 <= 0 and x2 <= 0:
            # Onto the face of the largest excess (the first of equal ones).
            n0 = n1 = n2 = 0.0
            if x0 >= x1 and x0 >= x2:
                d = x0
                n0 = 1.0 if q0 >= 0 else -1.0
                c0 = n0 * e0
            elif x1 >= x2:
                d = x1
                n1 = 1.0 if q1 >= 0 else -1.0
                c1 = n1 * e1
            else:
                d = x2
                n2 = 1.0 if q2 >= 0 else -1.0
                c2 = n2 * e2
        else:
            outside = True
    if outside:  # n = (q - c) / |q - c|, 0 for q = c
        v0, v1, v2 = q0 - c0, q1 - c1, q2 - c2
        d = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
        n0 = n1 = n2 = 0.0
        if d > 0:
            n0, n1, n2 = v0 / d, v1 / d, v2 / d
    # Back to the palm frame: c R_PO^T + p_PO, n R_PO^T.
    for i in range(3):
        out[i] = c0 * R[i, 0] + c1 * R[i, 1] + c2 * R[i, 2] + o[i]
        out[3 + i] = n0 * R[i, 0] + n1 * R[i, 1] + n2 * R[i, 2]
    return d


@kernel
def closest_points_kernel(shape, dims, R, o, points, c, n, d):
    """closest_point_kernel of each row of points (k, 3) into c, n (k, 3)
    and d (k,)."""
    out = np.empty(6)
    for i in range(points.shape[0]):
        d[i] = closest_point_kernel(
            shape, dims, R, o, points[i, 0], points[i, 1], points[i, 2], out
        )
        for j in range(3):
            c[i, j] = out[j]
            n[i, j] = out[3 + j]


# --- segments -----------------------------------------------------------------


def segment_closest_parameters(obj: ObjectModel, a, b) -> np.ndarray:
    """t in [0, 1] of the point a + t (b - a) of each segment of least
    signed distance to the object, shapes (n, 3) -> (n,) (closed forms, see
    the module docstring and segment_parameter_kernel; t = 0 for a
    zero-length segment)."""
    a = np.ascontiguousarray(np.atleast_2d(np.asarray(a, dtype=float)))
    b = np.ascontiguousarray(np.atleast_2d(np.asarray(b, dtype=float)))
    if a.ndim != 2 or a.shape[1] != 3 or b.shape != a.shape:
        raise ValueError(f"a and b must have shape (n, 3), got {a.shape}, {b.shape}")
    t = np.empty(len(a))
    segment_parameters_kernel(*obj.kernel_arguments, a, b, t)
    return t


# The work space of segment_parameter_kernel: the candidates (a box's 8
# breakpoints, 7 interval stationary points and 15 crossings; a cylinder's
# ends, axis point and 2 plane crossings), a closest point (6), qa and qd.
_CANDIDATES = 30
SEGMENT_SCRATCH = _CANDIDATES + 12


@kernel
def segment_parameters_kernel(shape, dims, R, o, a, b, t):
    """segment_parameter_kernel of each segment (a[i], b[i]) into t[i]."""
    scratch = np.empty(SEGMENT_SCRATCH)
    for i in range(a.shape[0]):
        t[i] = segment_parameter_kernel(shape, dims, R, o, a[i], b[i], scratch)


@kernel
def segment_parameter_kernel(shape, dims, R, o, a, b, scratch):
    """t in [0, 1] of the point a + t (b - a) of the segment (a, b) (3,) of
    least signed distance to the object (arguments as closest_point_kernel;
    scratch: (SEGMENT_SCRATCH,) work space). The module docstring's candidates;
    where the best of them is no local minimum, _golden_section."""
    d0, d1, d2 = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    length2 = d0 * d0 + d1 * d1 + d2 * d2
    if not length2 > 0:
        return 0.0
    if shape == 0:
        t = ((o[0] - a[0]) * d0 + (o[1] - a[1]) * d1 + (o[2] - a[2]) * d2) / length2
        return _clip(t, 0.0, 1.0)
    # The object frame: q(t) = qa + t qd.
    candidates = scratch[:_CANDIDATES]
    point = scratch[_CANDIDATES : _CANDIDATES + 6]
    qa = scratch[_CANDIDATES + 6 : _CANDIDATES + 9]
    qd = scratch[_CANDIDATES + 9 : _CANDIDATES + 12]
    for j in range(3):
        qa[j] = (
            (a[0] - o[0]) * R[0, j] + (a[1] - o[1]) * R[1, j] + (a[2] - o[2]) * R[2, j]
        )
        qd[j] = d0 * R[0, j] + d1 * R[1, j] + d2 * R[2, j]
    if shape == 2:
        count = _box_candidates(dims, qa, qd, candidates)
    else:
        count = _cylinder_candidates(dims[0], dims[1], qa, qd, candidates)
    t, f = 0.0, math.inf
    for k in range(count):
        s = _clip(candidates[k], 0.0, 1.0)
        value = _distance_along(shape, dims, R, o, a, d0, d1, d2, s, point)
        if value < f or k == 0:
            t, f = s, value
    # A local minimum of a convex function is its minimum; check it.
    below = _distance_along(
        shape, dims, R, o, a, d0, d1, d2, _clip(t - _LOCAL_STEP, 0.0, 1.0), point
    )
    above = _distance_along(
        shape, dims, R, o, a, d0, d1, d2, _clip(t + _LOCAL_STEP, 0.0, 1.0), point
    )
    if min(below, above) < f - _LOCAL_TOLERANCE:
        t = _golden_section(shape, dims, R, o, a, d0, d1, d2, point)
    return t


@kernel
def _distance_along(shape, dims, R, o, a, d0, d1, d2, t, out):
    """The signed distance of the palm-frame point a + t d."""
    return closest_point_kernel(
        shape, dims, R, o, a[0] + t * d0, a[1] + t * d1, a[2] + t * d2, out
    )


@kernel
def _sort_nan_last(values, count):
    """Sorts values[:count] in place, ascending, NaNs last (as np.sort)."""
    for i in range(1, count):
        v = values[i]
        j = i - 1
        while j >= 0 and (math.isnan(values[j]) and not math.isnan(v) or values[j] > v):
            values[j + 1] = values[j]
            j -= 1
        values[j + 1] = v


@kernel
def _clip(x, lo, hi):
    """min(max(x, lo), hi) as np.clip: hi when lo > hi, NaN stays NaN."""
    x = lo if x < lo else x
    return hi if x > hi else x


@kernel
def _box_candidates(half, qa, qd, out):
    """Into out (30,): the 8 sorted breakpoints (the ends, the face-plane
    crossings), every interval's stationary point of the outside squared
    distance, the crossings of two face excesses and the zeros of each
    coordinate (the kinks of the inside distance); returns 30."""
    # The ends and q_k(t) = +-e_k (clipped to [0, 1]), sorted; NaN -> 0.
    out[0], out[1] = 0.0, 1.0
    for k in range(3):
        out[2 + k] = _clip(
            (half[k] - qa[k]) / qd[k] if qd[k] != 0 else math.nan, 0.0, 1.0
        )
        out[5 + k] = _clip(
            (-half[k] - qa[k]) / qd[k] if qd[k] != 0 else math.nan, 0.0, 1.0
        )
    _sort_nan_last(out, 8)
    for k in range(8):
        if math.isnan(out[k]):
            out[k] = 0.0
    # The stationary point of the squared distance in each interval: there,
    # the excess of coordinate k is s_k (qa_k + t qd_k) - e_k for the
    # coordinates outside their slab (s_k its sign), 0 for the others:
    # d²(t) = sum_k (s_k qa_k - e_k |s_k| + t s_k qd_k)^2.
    for i in range(7):
        lo, hi = out[i], out[i + 1]
        middle = 0.5 * (hi + lo)
        den = 0.0
        num = 0.0
        for k in range(3):
            q_mid = qa[k] + middle * qd[k]
            s = (1.0 if q_mid > 0 else -1.0) if abs(q_mid) > half[k] else 0.0
            alpha = s * qd[k]
            beta = s * qa[k] - abs(s) * half[k]
            den += alpha * alpha
            num += alpha * beta
        stationary = -num / den if den > 0 else middle
        out[8 + i] = _clip(stationary, lo, hi)
    # Inside: |q_i| - e_i = |q_j| - e_j, with each sign of q_i and q_j, then
    # q_k(t) = 0 (the kinks of |q_k|); non-finite -> 0.
    r = 15
    for i, j in ((0, 1), (0, 2), (1, 2)):
        for si in (1.0, -1.0):
            for sj in (1.0, -1.0):
                # si (qa_i + t qd_i) - e_i = sj (qa_j + t qd_j) - e_j
                den = si * qd[i] - sj * qd[j]
                num = sj * qa[j] - half[j] - si * qa[i] + half[i]
                out[r] = num / den if den != 0 else math.nan
                r += 1
    for k in range(3):
        out[r + k] = -qa[k] / qd[k] if qd[k] != 0 else math.nan
    for k in range(15, 30):
        if not math.isfinite(out[k]):
            out[k] = 0.0
    return 30


@kernel
def _cylinder_candidates(radius, half, qa, qd, out):
    """Into out: the ends, the closest point to the axis line (the side)
    and the end-plane crossings; returns 5."""
    radial2 = qd[0] * qd[0] + qd[1] * qd[1]
    out[0], out[1] = 0.0, 1.0
    out[2] = -(qa[0] * qd[0] + qa[1] * qd[1]) / radial2 if radial2 > 0 else 0.5
    out[3] = (half - qa[2]) / qd[2] if qd[2] != 0 else math.nan
    out[4] = (-half - qa[2]) / qd[2] if qd[2] != 0 else math.nan
    for k in (3, 4):
        if math.isnan(out[k]):
            out[k] = 0.0
    return 5


@kernel
def _golden_section(shape, dims, R, o, a, d0, d1, d2, out):
    """The minimiser over [0, 1] of the convex signed distance along the
    segment a + t d, by golden-section search (the closed forms' fallback:
    a segment closest to a cylinder's rim)."""
    lo, hi = 0.0, 1.0
    x1 = hi - _INV_PHI * (hi - lo)
    x2 = lo + _INV_PHI * (hi - lo)
    f1 = _distance_along(shape, dims, R, o, a, d0, d1, d2, x1, out)
    f2 = _distance_along(shape, dims, R, o, a, d0, d1, d2, x2, out)
    for _ in range(_GOLDEN_ITERATIONS):
        if f1 <= f2:  # the minimum lies in [lo, x2]
            hi, x2, f2 = x2, x1, f1
            x1 = hi - _INV_PHI * (hi - lo)
            f1 = _distance_along(shape, dims, R, o, a, d0, d1, d2, x1, out)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + _INV_PHI * (hi - lo)
            f2 = _distance_along(shape, dims, R, o, a, d0, d1, d2, x2, out)
    t = 0.5 * (lo + hi)
    best, f = t, _distance_along(shape, dims, R, o, a, d0, d1, d2, t, out)
    for end in (0.0, 1.0):
        value = _distance_along(shape, dims, R, o, a, d0, d1, d2, end, out)
        if value < f:
            best, f = end, value
    return best
