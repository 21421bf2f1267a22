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

Everything is in the palm frame and SI units.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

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
    edge); inside, the normal of the face projected on.

    Args:
        obj: The object.
        points: (n, 3) palm-frame points, m.

    Returns:
        (c (n, 3), n_out (n, 3), d (n,)): palm frame, d < 0 inside.
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    q = (p - obj.p_PO) @ obj.R_PO
    if obj.shape == "sphere":
        c, n, d = _sphere_points(obj.size[0], q)
    elif obj.shape == "cylinder":
        c, n, d = _cylinder_points(obj.size[0], obj.size[1] / 2, q)
    else:
        c, n, d = _box_points(np.asarray(obj.size) / 2, q)
    return c @ obj.R_PO.T + obj.p_PO, n @ obj.R_PO.T, d


def object_signed_distances(obj: ObjectModel, points) -> np.ndarray:
    """The signed distances of ``object_closest_points`` alone (n,)."""
    return object_closest_points(obj, points)[2]


def _unit_rows(v):
    norm = np.linalg.norm(v, axis=1)
    return np.where(norm[:, None] > 0, v / np.where(norm > 0, norm, 1.0)[:, None], 0.0)


def _sphere_points(radius, q):
    rho = np.linalg.norm(q, axis=1)
    n = np.where(rho[:, None] > 0, _unit_rows(q), [0.0, 0.0, 1.0])
    return radius * n, n, rho - radius


def _cylinder_points(radius, half, q):
    rho = np.linalg.norm(q[:, :2], axis=1)
    radial = np.where(rho[:, None] > 0, _unit_rows(q[:, :2]), [1.0, 0.0])
    d_side, d_end = rho - radius, np.abs(q[:, 2]) - half
    sign_z = np.where(q[:, 2] >= 0, 1.0, -1.0)
    inside = (d_side <= 0) & (d_end <= 0)
    c = np.column_stack(
        [radial * np.minimum(rho, radius)[:, None], np.clip(q[:, 2], -half, half)]
    )
    to_side = inside & (d_side >= d_end)
    to_end = inside & ~to_side
    c[to_side, :2] = radial[to_side] * radius
    c[to_end, 2] = sign_z[to_end] * half
    offset = q - c
    dist = np.linalg.norm(offset, axis=1)
    n = _unit_rows(offset)
    n[to_side] = np.column_stack([radial[to_side], np.zeros(to_side.sum())])
    n[to_end] = np.column_stack([np.zeros((to_end.sum(), 2)), sign_z[to_end]])
    return c, n, np.where(inside, np.maximum(d_side, d_end), dist)


def _box_points(half, q):
    excess = np.abs(q) - half
    inside = np.all(excess <= 0, axis=1)
    c = np.clip(q, -half, half)
    offset = q - c
    dist = np.linalg.norm(offset, axis=1)
    n = _unit_rows(offset)
    face = np.argmax(excess, axis=1)
    rows = np.flatnonzero(inside)
    sign = np.where(q[rows, face[rows]] >= 0, 1.0, -1.0)
    c[rows, face[rows]] = sign * half[face[rows]]
    n[rows] = 0.0
    n[rows, face[rows]] = sign
    return c, n, np.where(inside, excess.max(axis=1), dist)


# --- segments -----------------------------------------------------------------


def segment_closest_parameters(obj: ObjectModel, a, b) -> np.ndarray:
    """t in [0, 1] of the point a + t (b - a) of each segment of least
    signed distance to the object, shapes (n, 3) -> (n,) (closed forms, see
    the module docstring; t = 0 for a zero-length segment)."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.atleast_2d(np.asarray(b, dtype=float))
    ab = b - a
    length2 = np.einsum("ij,ij->i", ab, ab)
    positive = length2 > 0
    if obj.shape == "sphere":
        t = np.einsum("ij,ij->i", obj.p_PO - a, ab) / np.where(positive, length2, 1.0)
        return np.clip(np.where(positive, t, 0.0), 0.0, 1.0)
    # The object frame: q(t) = qa + t qd.
    qa = (a - obj.p_PO) @ obj.R_PO
    qd = ab @ obj.R_PO
    if obj.shape == "box":
        candidates = _box_candidates(np.asarray(obj.size) / 2, qa, qd)
    else:
        candidates = _cylinder_candidates(obj.size[0], obj.size[1] / 2, qa, qd)
    candidates = np.clip(candidates, 0.0, 1.0)
    n, k = candidates.shape
    points = a[:, None, :] + candidates[:, :, None] * ab[:, None, :]
    values = object_signed_distances(obj, points.reshape(-1, 3)).reshape(n, k)
    best = values.argmin(axis=1)
    t = candidates[np.arange(n), best]
    f = values[np.arange(n), best]
    # A local minimum of a convex function is its minimum; check it.
    neighbours = np.stack(
        [np.clip(t - _LOCAL_STEP, 0, 1), np.clip(t + _LOCAL_STEP, 0, 1)], axis=1
    )
    near = a[:, None, :] + neighbours[:, :, None] * ab[:, None, :]
    f_near = object_signed_distances(obj, near.reshape(-1, 3)).reshape(n, 2)
    failed = positive & (f_near.min(axis=1) < f - _LOCAL_TOLERANCE)
    if failed.any():
        if obj.shape == "cylinder":
            for i in np.flatnonzero(failed):
                t[i] = _cylinder_golden_section(obj, qa[i], qd[i])
        else:
            t[failed] = _golden_section(obj, a[failed], ab[failed])
    return np.where(positive, t, 0.0)


def _box_candidates(half, qa, qd):
    """Every interval's stationary point of the outside squared distance,
    the face-plane crossings, the crossings of two face excesses and the
    zeros of each coordinate (the kinks of the inside distance), the ends."""
    n = len(qa)
    with np.errstate(divide="ignore", invalid="ignore"):
        safe = np.where(qd != 0, qd, np.nan)
        # q_k(t) = +-e_k.
        planes = np.concatenate([(half - qa) / safe, (-half - qa) / safe], axis=1)
        # q_k(t) = 0: the kinks of |q_k|.
        zeros = -qa / safe
        # Inside: |q_i| - e_i = |q_j| - e_j, with each sign of q_i and q_j.
        crossings = []
        for i, j in ((0, 1), (0, 2), (1, 2)):
            for si in (1.0, -1.0):
                for sj in (1.0, -1.0):
                    # si (qa_i + t qd_i) - e_i = sj (qa_j + t qd_j) - e_j
                    den = si * qd[:, i] - sj * qd[:, j]
                    num = sj * qa[:, j] - half[j] - si * qa[:, i] + half[i]
                    crossings.append(num / np.where(den != 0, den, np.nan))
        crossings = np.column_stack(crossings)
    breaks = np.sort(
        np.concatenate([np.zeros((n, 1)), np.ones((n, 1)), np.clip(planes, 0, 1)], 1),
        axis=1,
    )
    breaks = np.where(np.isnan(breaks), 0.0, breaks)
    # The stationary point of the squared distance in each interval: there,
    # the excess of coordinate k is s_k (qa_k + t qd_k) - e_k for the
    # coordinates outside their slab (s_k its sign), 0 for the others.
    middle = 0.5 * (breaks[:, 1:] + breaks[:, :-1])
    q_mid = qa[:, None, :] + middle[:, :, None] * qd[:, None, :]
    outside = np.abs(q_mid) > half
    s = np.sign(q_mid) * outside
    # d²(t) = sum_k (s_k qa_k - e_k |s_k| + t s_k qd_k)^2
    alpha = s * qd[:, None, :]
    beta = s * qa[:, None, :] - np.abs(s) * half
    den = np.einsum("nik,nik->ni", alpha, alpha)
    stationary = -np.einsum("nik,nik->ni", alpha, beta) / np.where(den > 0, den, 1.0)
    stationary = np.where(den > 0, stationary, middle)
    stationary = np.clip(stationary, breaks[:, :-1], breaks[:, 1:])
    crossings = np.concatenate([crossings, zeros], axis=1)
    crossings = np.where(np.isfinite(crossings), crossings, 0.0)
    return np.concatenate([breaks, stationary, crossings], axis=1)


def _cylinder_candidates(radius, half, qa, qd):
    """The closest point to the axis line (the side), the end-plane
    crossings and the ends."""
    n = len(qa)
    radial2 = np.einsum("ij,ij->i", qd[:, :2], qd[:, :2])
    t_axis = -np.einsum("ij,ij->i", qa[:, :2], qd[:, :2]) / np.where(
        radial2 > 0, radial2, 1.0
    )
    t_axis = np.where(radial2 > 0, t_axis, 0.5)
    with np.errstate(divide="ignore", invalid="ignore"):
        safe = np.where(qd[:, 2] != 0, qd[:, 2], np.nan)
        planes = np.column_stack([(half - qa[:, 2]) / safe, (-half - qa[:, 2]) / safe])
    planes = np.where(np.isnan(planes), 0.0, planes)
    return np.column_stack([np.zeros(n), np.ones(n), t_axis, planes])


def _golden_section(obj, a, ab):
    """The minimiser over [0, 1] of the convex signed distance along each
    segment, by golden-section search (the closed forms' fallback)."""
    lo, hi = np.zeros(len(a)), np.ones(len(a))

    def f(t):
        return object_signed_distances(obj, a + t[:, None] * ab)

    x1 = hi - _INV_PHI * (hi - lo)
    x2 = lo + _INV_PHI * (hi - lo)
    f1, f2 = f(x1), f(x2)
    for _ in range(_GOLDEN_ITERATIONS):
        left = f1 <= f2  # the minimum lies in [lo, x2]
        hi = np.where(left, x2, hi)
        lo = np.where(left, lo, x1)
        point = np.where(left, hi - _INV_PHI * (hi - lo), lo + _INV_PHI * (hi - lo))
        value = f(point)
        x1, x2 = np.where(left, point, x2), np.where(left, x1, point)
        f1, f2 = np.where(left, value, f2), np.where(left, f1, value)
    t = 0.5 * (lo + hi)
    ends = np.stack([t, np.zeros_like(t), np.ones_like(t)], axis=1)
    values = np.stack([f(ends[:, k]) for k in range(3)], axis=1)
    return ends[np.arange(len(t)), values.argmin(axis=1)]


def _cylinder_golden_section(obj, qa, qd):
    """_golden_section for one segment and a cylinder, in Python floats (the
    rim case, a segment or two per call: cheaper than array calls)."""
    radius, half = obj.size[0], obj.size[1] / 2
    ax, ay, az = (float(v) for v in qa)
    dx, dy, dz = (float(v) for v in qd)

    def f(t):
        x, y, z = ax + t * dx, ay + t * dy, az + t * dz
        d_side = math.hypot(x, y) - radius
        d_end = abs(z) - half
        if d_side <= 0 and d_end <= 0:
            return max(d_side, d_end)
        return math.hypot(max(d_side, 0.0), max(d_end, 0.0))

    lo, hi = 0.0, 1.0
    x1, x2 = hi - _INV_PHI, _INV_PHI
    f1, f2 = f(x1), f(x2)
    for _ in range(_GOLDEN_ITERATIONS):
        if f1 <= f2:
            hi, x2, f2 = x2, x1, f1
            x1 = hi - _INV_PHI * (hi - lo)
            f1 = f(x1)
        else:
            lo, x1, f1 = x1, x2, f2
            x2 = lo + _INV_PHI * (hi - lo)
            f2 = f(x2)
    t = 0.5 * (lo + hi)
    return min((t, 0.0, 1.0), key=f)
