"""The minimum enclosing sphere of a hand's reference points: the virtual
sphere of Salvietti et al. §II (a compiled kernel)."""

import math

import numpy as np

from drake_synergy import checks
from drake_synergy.jit import kernel

# A point counts as enclosed when its squared distance to the centre
# exceeds the squared radius by at most this fraction of the point set's
# squared extent: absorbs rounding, so that duplicates and cospherical
# points do not enter the support set.
_ENCLOSE_TOLERANCE = 1e-14
# det(Gram) / prod(diag(Gram)) below this marks an affinely dependent
# support set (collinear triple, coplanar quadruple).
_DEGENERATE_SUPPORT = 1e-20
# A point within this fraction of the points' squared extent of the sphere
# counts as on it (the support reported for the next call's hint), and the
# rounding allowed on the barycentric weights of a certified support.
_SUPPORT_TOLERANCE = 1e-9
_WEIGHT_TOLERANCE = 1e-12
_NO_HINT = np.zeros(0, dtype=np.int64)


@kernel
def _ball_through_kernel(work, support, k, center):
    """Smallest sphere with the k points work[support[:k]] (1-4) on it.

    The centre (written into ``center``) lies in the points' affine hull.
    Returns the squared radius, or -1.0 when the points are affinely
    dependent.
    """
    p0 = work[support[0]]
    if k == 1:
        for c in range(3):
            center[c] = p0[c]
        return 0.0
    a = work[support[1]]
    ax, ay, az = a[0] - p0[0], a[1] - p0[1], a[2] - p0[2]
    if k == 2:
        center[0] = p0[0] + 0.5 * ax
        center[1] = p0[1] + 0.5 * ay
        center[2] = p0[2] + 0.5 * az
        return 0.25 * (ax * ax + ay * ay + az * az)
    b = work[support[2]]
    bx, by, bz = b[0] - p0[0], b[1] - p0[1], b[2] - p0[2]
    aa = ax * ax + ay * ay + az * az
    bb = bx * bx + by * by + bz * bz
    ab = ax * bx + ay * by + az * bz
    if k == 3:
        # Centre p0 + s a + t b with the Gram system G [s, t] = diag(G) / 2.
        det = aa * bb - ab * ab
        if det <= _DEGENERATE_SUPPORT * aa * bb:
            return -1.0
        s = 0.5 * bb * (aa - ab) / det
        t = 0.5 * aa * (bb - ab) / det
        dx, dy, dz = s * ax + t * bx, s * ay + t * by, s * az + t * bz
    else:
        q = work[support[3]]
        cx, cy, cz = q[0] - p0[0], q[1] - p0[1], q[2] - p0[2]
        cc = cx * cx + cy * cy + cz * cz
        # Centre offset d solves [a; b; c] d = [aa, bb, cc] / 2 (Cramer).
        bxc0, bxc1, bxc2 = by * cz - bz * cy, bz * cx - bx * cz, bx * cy - by * cx
        cxa0, cxa1, cxa2 = cy * az - cz * ay, cz * ax - cx * az, cx * ay - cy * ax
        axb0, axb1, axb2 = ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx
        det = ax * bxc0 + ay * bxc1 + az * bxc2
        if det * det <= _DEGENERATE_SUPPORT * aa * bb * cc:
            return -1.0
        f = 0.5 / det
        dx = f * (aa * bxc0 + bb * cxa0 + cc * axb0)
        dy = f * (aa * bxc1 + bb * cxa1 + cc * axb1)
        dz = f * (aa * bxc2 + bb * cxa2 + cc * axb2)
    center[0] = p0[0] + dx
    center[1] = p0[1] + dy
    center[2] = p0[2] + dz
    return dx * dx + dy * dy + dz * dz


@kernel
def _encloses_kernel(work, center, r2, tolerance):
    for i in range(work.shape[0]):
        d2 = 0.0
        for c in range(3):
            d2 += (work[i, c] - center[c]) ** 2
        if d2 > r2 + tolerance:
            return False
    return True


@kernel
def _certified_kernel(work, support, k, tolerance, center):
    """The ball through work[support[:k]] (2-4 points) into ``center`` if it
    is the minimum enclosing ball of ``work``: its centre in the support's
    convex hull (barycentric weights >= 0) and every point inside. Returns
    its squared radius, else -1.0."""
    r2 = _ball_through_kernel(work, support, k, center)
    if r2 < 0.0:
        return -1.0
    p0 = work[support[0]]
    d0, d1, d2 = center[0] - p0[0], center[1] - p0[1], center[2] - p0[2]
    e = np.empty((3, 3))
    for j in range(k - 1):
        for c in range(3):
            e[j, c] = work[support[j + 1], c] - p0[c]
    w = np.zeros(3)
    if k == 2:
        w[0] = 0.5
    elif k == 3:
        aa = e[0, 0] ** 2 + e[0, 1] ** 2 + e[0, 2] ** 2
        bb = e[1, 0] ** 2 + e[1, 1] ** 2 + e[1, 2] ** 2
        ab = e[0, 0] * e[1, 0] + e[0, 1] * e[1, 1] + e[0, 2] * e[1, 2]
        da = d0 * e[0, 0] + d1 * e[0, 1] + d2 * e[0, 2]
        db = d0 * e[1, 0] + d1 * e[1, 1] + d2 * e[1, 2]
        det = aa * bb - ab * ab
        w[0] = (bb * da - ab * db) / det
        w[1] = (aa * db - ab * da) / det
    else:
        # Weights d . (e_j+1 x e_j+2) / det (Cramer's rule).
        det = (
            e[0, 0] * (e[1, 1] * e[2, 2] - e[1, 2] * e[2, 1])
            + e[0, 1] * (e[1, 2] * e[2, 0] - e[1, 0] * e[2, 2])
            + e[0, 2] * (e[1, 0] * e[2, 1] - e[1, 1] * e[2, 0])
        )
        for j in range(3):
            u, v = (j + 1) % 3, (j + 2) % 3
            n0 = e[u, 1] * e[v, 2] - e[u, 2] * e[v, 1]
            n1 = e[u, 2] * e[v, 0] - e[u, 0] * e[v, 2]
            n2 = e[u, 0] * e[v, 1] - e[u, 1] * e[v, 0]
            w[j] = (d0 * n0 + d1 * n1 + d2 * n2) / det
    total = 0.0
    for j in range(k - 1):
        if w[j] < -_WEIGHT_TOLERANCE:
            return -1.0
        total += w[j]
    if total > 1.0 + _WEIGHT_TOLERANCE:
        return -1.0
    if not _encloses_kernel(work, center, r2, tolerance):
        return -1.0
    return r2


@kernel
def _try_support(work, support, k, tolerance, ball, best, best_r2):
    """best_r2, or the ball through work[support[:k]] (copied into best) when
    it is smaller and encloses every point."""
    r2 = _ball_through_kernel(work, support, k, ball)
    if 0.0 <= r2 < best_r2 and _encloses_kernel(work, ball, r2, tolerance):
        for c in range(3):
            best[c] = ball[c]
        return r2
    return best_r2


@kernel
def minimum_sphere_kernel(points, hint, center, on_sphere):
    """The minimum enclosing sphere of ``points`` (see
    `minimum_enclosing_sphere_and_support`; ``hint`` an int64 array of 0 or
    2-4 indices): centre into ``center``, the indices of the points on it
    into ``on_sphere[:count]``; returns (radius, count)."""
    n = points.shape[0]
    # Work relative to the first point (less cancellation far from the origin).
    work = np.empty((n, 3))
    extent2 = 0.0
    for c in range(3):
        low, high = 0.0, 0.0
        for i in range(n):
            work[i, c] = points[i, c] - points[0, c]
            low, high = min(low, work[i, c]), max(high, work[i, c])
        extent2 += (high - low) ** 2
    tolerance = _ENCLOSE_TOLERANCE * extent2
    ball = np.empty(3)
    best = np.empty(3)
    best_r2 = -1.0
    k = hint.shape[0]
    valid = 2 <= k <= 4
    for j in range(k):
        valid = valid and 0 <= hint[j] < n
    if valid:
        best_r2 = _certified_kernel(work, hint, k, tolerance, best)
    if best_r2 < 0.0:
        # The optimum is the smallest enclosing ball through 1-4 points (its
        # support): search them all, in a fixed order.
        # Subsets of 1, 2, 3 then 4 points in lexicographic order (one call
        # site, so that the subset size is not compiled as four constants).
        support = np.zeros(4, dtype=np.int64)
        best_r2 = np.inf
        for size in range(1, min(4, n) + 1):
            for j in range(size):
                support[j] = j
            while True:
                best_r2 = _try_support(
                    work, support, size, tolerance, ball, best, best_r2
                )
                # The next subset: raise the last index that can still move.
                i = size - 1
                while i >= 0 and support[i] == n - size + i:
                    i -= 1
                if i < 0:
                    break
                support[i] += 1
                for j in range(i + 1, size):
                    support[j] = support[j - 1] + 1
    radius2 = 0.0
    distances2 = np.empty(n)
    for c in range(3):
        center[c] = best[c] + points[0, c]
    for i in range(n):
        d2 = 0.0
        for c in range(3):
            d2 += (points[i, c] - center[c]) ** 2
        distances2[i] = d2
        radius2 = max(radius2, d2)
    count = 0
    for i in range(n):
        if distances2[i] >= radius2 - _SUPPORT_TOLERANCE * extent2:
            on_sphere[count] = i
            count += 1
    return math.sqrt(radius2), count


def minimum_enclosing_sphere(points):
    """Returns the exact minimum enclosing sphere of a set of points.

    The virtual sphere of the paper (the minimum-volume sphere containing the
    reference points). Deterministic and exact: the smallest of the
    enclosing spheres through 1-4 of the points (the optimum's support is
    such a set); handles duplicate, collinear and coplanar points. Meant for
    the handful of reference points of a hand (~O(n^5): fast for n <= 8,
    correct but slower for large n).

    Args:
        points: Array of shape (n, 3), n >= 1.

    Returns:
        (center, radius): centre of shape (3,) and radius (float). The radius
        is the largest distance from the centre to a point, so every point
        lies in the closed ball.
    """
    center, radius, _ = minimum_enclosing_sphere_and_support(points)
    return center, radius


def minimum_enclosing_sphere_and_support(points, support_hint=None):
    """minimum_enclosing_sphere, also returning its support, from a hint.

    The support is the indices of the points on the sphere (2-4 of them, or
    None when more or fewer touch it). Given the support of a nearby earlier
    call as ``support_hint``, the sphere through those points is tried
    first: when its centre lies in their convex hull and it encloses every
    point it is the minimum enclosing sphere (the optimality condition of
    the problem), and the search is skipped. The result does not depend on
    the hint, only the cost does.

    Returns:
        (center (3,), radius, support: tuple of indices or None).
    """
    points = np.ascontiguousarray(checks.points(points))
    hint = (
        _NO_HINT
        if support_hint is None
        else np.asarray(support_hint, dtype=np.int64).reshape(-1)
    )
    center = np.empty(3)
    on_sphere = np.empty(points.shape[0], dtype=np.int64)
    radius, count = minimum_sphere_kernel(points, hint, center, on_sphere)
    support = tuple(on_sphere[:count].tolist()) if 2 <= count <= 4 else None
    return center, float(radius), support
