"""Virtual-sphere mapping of hand motion between a human and a robot hand.

Implements Section II of G. Salvietti, T. Wimböck and D. Prattichizzo, "A
Static Intrinsically Passive Controller to Enhance Grasp Stability of
Object-based Mapping between Human and Robotic Hands": the reference points
of a hand (its fingertips) define a virtual sphere, the minimum enclosing
sphere of the points; a hand motion is summarised by the sphere's rigid
motion (centre velocity o_dot, angular velocity omega) and its strain (radius
rate), eqs. (1)-(3); the same sphere motion, scaled by K_c (eq. (4)), is
imposed on a robot hand, eq. (5).

Conventions:
    * The seventh sphere parameter is the *relative* radius rate
      rdot_rel = r_dot / r, so that every reference point moves as
      p_i_dot = o_dot + omega x (p_i - o) + rdot_rel (p_i - o) (eq. (1)).
      It is scale-free, which is why K_c leaves it unchanged.
    * All twists are expressed in the frame the points are given in (the
      hand's palm frame when the points are palm-frame positions).
    * Every pseudo-inverse is `damped_pinv`: the exact Moore-Penrose inverse
      for well-conditioned matrices, damped near singularity.
"""

import math

import numpy as np

from drake_synergy import checks, small_linalg

# A point counts as enclosed when its squared distance to the centre
# exceeds the squared radius by at most this fraction of the point set's
# squared extent: absorbs rounding, so that duplicates and cospherical
# points do not enter the support set.
_ENCLOSE_TOLERANCE = 1e-14
# det(Gram) / prod(diag(Gram)) below this marks an affinely dependent
# support set (collinear triple, coplanar quadruple).
_DEGENERATE_SUPPORT = 1e-20
# -S(d) = [[0, dz, -dy], [-dz, 0, dx], [dy, -dx, 0]] as d[index] * sign.
_MINUS_SKEW_INDEX = np.array([[0, 2, 1], [2, 0, 0], [1, 0, 0]])
_MINUS_SKEW_SIGN = np.array([[0.0, 1.0, -1.0], [-1.0, 0.0, 1.0], [1.0, -1.0, 0.0]])
_IDENTITY = np.eye(3)


def skew(v):
    """Returns the skew-symmetric matrix S(v) with S(v) w = v x w.

    Args:
        v: Vector of shape (3,).

    Returns:
        Array of shape (3, 3).
    """
    v = np.asarray(v, dtype=float)
    if v.shape != (3,):
        raise ValueError(f"v must have shape (3,), got {v.shape}")
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _ball_through(support):
    """Smallest sphere with every point of `support` (1-4 points) on it.

    The centre lies in the affine hull of the support. Returns (centre,
    squared radius), or None when the support is affinely dependent.
    """
    p0 = support[0]
    k = len(support)
    if k == 1:
        return p0, 0.0
    a = support[1]
    ax, ay, az = a[0] - p0[0], a[1] - p0[1], a[2] - p0[2]
    if k == 2:
        return (
            (p0[0] + 0.5 * ax, p0[1] + 0.5 * ay, p0[2] + 0.5 * az),
            0.25 * (ax * ax + ay * ay + az * az),
        )
    b = support[2]
    bx, by, bz = b[0] - p0[0], b[1] - p0[1], b[2] - p0[2]
    aa = ax * ax + ay * ay + az * az
    bb = bx * bx + by * by + bz * bz
    ab = ax * bx + ay * by + az * bz
    if k == 3:
        # Centre p0 + s a + t b with the Gram system G [s, t] = diag(G) / 2.
        det = aa * bb - ab * ab
        if det <= _DEGENERATE_SUPPORT * aa * bb:
            return None
        s = 0.5 * bb * (aa - ab) / det
        t = 0.5 * aa * (bb - ab) / det
        dx, dy, dz = s * ax + t * bx, s * ay + t * by, s * az + t * bz
        return (p0[0] + dx, p0[1] + dy, p0[2] + dz), dx * dx + dy * dy + dz * dz
    c = support[3]
    cx, cy, cz = c[0] - p0[0], c[1] - p0[1], c[2] - p0[2]
    cc = cx * cx + cy * cy + cz * cz
    # Centre offset d solves [a; b; c] d = [aa, bb, cc] / 2 (Cramer's rule).
    bxc = (by * cz - bz * cy, bz * cx - bx * cz, bx * cy - by * cx)
    cxa = (cy * az - cz * ay, cz * ax - cx * az, cx * ay - cy * ax)
    axb = (ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx)
    det = ax * bxc[0] + ay * bxc[1] + az * bxc[2]
    if det * det <= _DEGENERATE_SUPPORT * aa * bb * cc:
        return None
    f = 0.5 / det
    dx = f * (aa * bxc[0] + bb * cxa[0] + cc * axb[0])
    dy = f * (aa * bxc[1] + bb * cxa[1] + cc * axb[1])
    dz = f * (aa * bxc[2] + bb * cxa[2] + cc * axb[2])
    return (p0[0] + dx, p0[1] + dy, p0[2] + dz), dx * dx + dy * dy + dz * dz


# A point within this fraction of the points' squared extent of the sphere
# counts as on it (the support reported for the next call's hint), and the
# rounding allowed on the barycentric weights of a certified support.
_SUPPORT_TOLERANCE = 1e-9
_WEIGHT_TOLERANCE = 1e-12


def _squared_distance(p, c):
    dx, dy, dz = p[0] - c[0], p[1] - c[1], p[2] - c[2]
    return dx * dx + dy * dy + dz * dz


def _ball_through_dependent(support, tolerance):
    """Fallback for an affinely dependent support (only reached by rounding):
    the smallest ball through a sub-support that encloses the whole support.
    """
    best, best_excess = None, math.inf
    for drop in range(len(support)):
        sub = support[:drop] + support[drop + 1 :]
        ball = _ball_through(sub) or _ball_through_dependent(sub, tolerance)
        excess = max(_squared_distance(p, ball[0]) for p in support) - ball[1]
        # Prefer enclosing balls, then the smaller one.
        key = (max(excess - tolerance, 0.0), ball[1])
        if best is None or key < best_excess:
            best, best_excess = ball, key
    return best


def _move_to_front_welzl(points, end, support, tolerance):
    """Welzl's minimum enclosing ball with the move-to-front heuristic.

    Returns the smallest ball enclosing points[:end] with `support` on its
    boundary; reorders points[:end] (most important points first).
    """
    if support:
        ball = _ball_through(support) or _ball_through_dependent(support, tolerance)
        if len(support) == 4:
            return ball
    else:
        ball = None
    for i in range(end):
        p = points[i]
        if ball is None or _squared_distance(p, ball[0]) > ball[1] + tolerance:
            ball = _move_to_front_welzl(points, i, support + [p], tolerance)
            del points[i]
            points.insert(0, p)
    return ball


def minimum_enclosing_sphere(points):
    """Returns the exact minimum enclosing sphere of a set of points.

    The virtual sphere of the paper (the minimum-volume sphere containing the
    reference points). Deterministic (Welzl's algorithm with move-to-front,
    no randomisation); handles duplicate, collinear and coplanar points.
    Meant for the handful of reference points of a hand (fast for n <= 8;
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
    the problem), and Welzl's algorithm is skipped. The result does not
    depend on the hint, only the cost does.

    Returns:
        (center (3,), radius, support: tuple of indices or None).
    """
    absolute = checks.points(points).tolist()
    # Work relative to the first point (less cancellation far from the origin).
    ox, oy, oz = absolute[0]
    work = [(x - ox, y - oy, z - oz) for x, y, z in absolute]
    extent2 = sum((max(coord) - min(coord)) ** 2 for coord in zip(*work, strict=True))
    tolerance = _ENCLOSE_TOLERANCE * extent2
    ball = None
    if support_hint is not None and all(0 <= i < len(work) for i in support_hint):
        ball = _certified_ball([work[i] for i in support_hint], work, tolerance)
    if ball is None:
        ball = _move_to_front_welzl(
            list(work), len(work), [], _ENCLOSE_TOLERANCE * extent2
        )
    center = (ball[0][0] + ox, ball[0][1] + oy, ball[0][2] + oz)
    radius2 = max(_squared_distance(p, center) for p in absolute)
    touching = tuple(
        i
        for i, p in enumerate(absolute)
        if _squared_distance(p, center) >= radius2 - _SUPPORT_TOLERANCE * extent2
    )
    support = touching if 2 <= len(touching) <= 4 else None
    return np.array(center), math.sqrt(radius2), support


def _certified_ball(support, points, tolerance):
    """The ball through ``support`` if it is the minimum enclosing ball of
    ``points``: its centre in the support's convex hull (barycentric weights
    >= 0) and every point inside. Else None."""
    ball = _ball_through(support)
    if ball is None:
        return None
    (cx, cy, cz), r2 = ball
    p0 = support[0]
    d = (cx - p0[0], cy - p0[1], cz - p0[2])
    edges = [(p[0] - p0[0], p[1] - p0[1], p[2] - p0[2]) for p in support[1:]]
    if len(edges) == 1:
        weights = (0.5,)
    elif len(edges) == 2:
        (ax, ay, az), (bx, by, bz) = edges
        aa = ax * ax + ay * ay + az * az
        bb = bx * bx + by * by + bz * bz
        ab = ax * bx + ay * by + az * bz
        da = d[0] * ax + d[1] * ay + d[2] * az
        db = d[0] * bx + d[1] * by + d[2] * bz
        det = aa * bb - ab * ab
        weights = ((bb * da - ab * db) / det, (aa * db - ab * da) / det)
    else:
        (ax, ay, az), (bx, by, bz), (qx, qy, qz) = edges
        bxc = (by * qz - bz * qy, bz * qx - bx * qz, bx * qy - by * qx)
        cxa = (qy * az - qz * ay, qz * ax - qx * az, qx * ay - qy * ax)
        axb = (ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx)
        det = ax * bxc[0] + ay * bxc[1] + az * bxc[2]
        weights = tuple(
            (d[0] * v[0] + d[1] * v[1] + d[2] * v[2]) / det for v in (bxc, cxa, axb)
        )
    if min(weights) < -_WEIGHT_TOLERANCE or sum(weights) > 1.0 + _WEIGHT_TOLERANCE:
        return None
    for p in points:
        if _squared_distance(p, ball[0]) > r2 + tolerance:
            return None
    return ball


def sphere_motion_matrix(points, center, out=None):
    """Returns A, the map from sphere motion to reference-point velocities.

    Eqs. (1)-(2): p_dot = A [o_dot; omega; rdot_rel], one block row
    [I3, -S(p_i - o), (p_i - o)] per point.

    Args:
        points: Reference points p_i, shape (n, 3).
        center: Sphere centre o, shape (3,).
        out: Optional array of shape (3n, 7) to write into (avoids an
            allocation per control step).

    Returns:
        A of shape (3n, 7).
    """
    points = checks.points(points)
    center = np.asarray(center, dtype=float)
    if center.shape != (3,):
        raise ValueError(f"center must have shape (3,), got {center.shape}")
    n = points.shape[0]
    if out is None:
        out = np.empty((3 * n, 7))
    elif out.shape != (3 * n, 7):
        raise ValueError(f"out must have shape ({3 * n}, 7), got {out.shape}")
    return _fill_sphere_motion_matrix(points, center, out)


def _fill_sphere_motion_matrix(points, center, out):
    """sphere_motion_matrix without its checks (float arrays of the checked
    shapes; for a system's per-step use)."""
    n = points.shape[0]
    d = points - center
    blocks = out.reshape(n, 3, 7)
    blocks[:, :, :3] = _IDENTITY
    blocks[:, :, 3:6] = d[:, _MINUS_SKEW_INDEX] * _MINUS_SKEW_SIGN
    blocks[:, :, 6] = d
    return out


def damped_pinv(A, damping=1e-6):
    """Returns the damped pseudo-inverse A^# used for every mapping equation.

    Damping rule, on the singular values sigma_i of A with the threshold
    eps = damping * sigma_max:

        sigma_i >= eps:  1 / sigma_i       (exact Moore-Penrose)
        sigma_i <  eps:  sigma_i / eps^2   (damped)

    The damped branch is damped least squares sigma / (sigma^2 + lambda^2)
    with lambda^2 = eps^2 - sigma^2, so the inverse gain is continuous at
    eps, bounded by 1 / eps and zero on the null space. Singular values
    below the numerical-rank tolerance max(m, n) * machine_eps * sigma_max
    count as zero (as in numpy.linalg.pinv). A matrix whose non-zero
    singular values are all >= eps gets its exact Moore-Penrose inverse.

    Args:
        A: Matrix of shape (m, n).
        damping: Relative threshold eps / sigma_max, >= 0. With 0 every
            non-zero singular value is inverted exactly.

    Returns:
        A^# of shape (n, m).
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2:
        raise ValueError(f"A must be a 2-D matrix, got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError("A must be finite")
    if not (math.isfinite(damping) and damping >= 0.0):
        raise ValueError(f"damping must be finite and >= 0, got {damping}")
    if A.size == 0:
        return np.zeros((A.shape[1], A.shape[0]))
    U, sigma, Vt = np.linalg.svd(A, full_matrices=False)
    eps = damping * sigma[0]
    zero = max(A.shape) * np.finfo(float).eps * sigma[0]
    gain = np.zeros_like(sigma)
    exact = (sigma >= eps) & (sigma > zero)
    gain[exact] = 1.0 / sigma[exact]
    damped = ~exact & (sigma > zero)
    gain[damped] = sigma[damped] / (eps * eps)
    return (Vt.T * gain) @ U.T


# Cholesky pivots of the Gram matrix above this fraction of the largest mean
# a condition number far below 1 / damping^2: the normal equations are then
# as accurate as the SVD, at a fraction of its cost.
_FAST_PIVOT_RATIO = 1e-4


def pinv_solve(A, b, damping=1e-6):
    """Returns A^# b with A^# = damped_pinv(A, damping), without forming A^#.

    Well-conditioned A (the usual case on a control step) is solved by
    Cholesky on the normal equations: (AᵀA) x = Aᵀb for a tall or square A,
    x = Aᵀ (AAᵀ)⁻¹ b (minimum norm) for a wide one. Otherwise it falls back
    to `damped_pinv`, so the result is always the damped pseudo-inverse's.
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(b, dtype=float)
    tall = A.shape[0] >= A.shape[1]
    gram = A.T @ A if tall else A @ A.T
    try:
        factor = small_linalg.cholesky(gram)
    except small_linalg.LinAlgError:
        factor = None
    if factor is not None:
        pivots = factor.diagonal().tolist()
        if min(pivots) > _FAST_PIVOT_RATIO * max(pivots) and all(
            map(math.isfinite, pivots)
        ):
            x = small_linalg.cholesky_solve(factor, A.T @ b if tall else b)
            return x if tall else A.T @ x
    return damped_pinv(A, damping) @ b


def sphere_twist(A_h, J_h, S_h, zdot, damping=1e-6):
    """Returns the human sphere's motion [o_dot_h; omega_h; rdot_rel_h].

    Eq. (3): A_h^# J_h S_h zdot.

    Args:
        A_h: Sphere motion matrix of the human reference points, (3n, 7).
        J_h: Stacked translational Jacobian of the reference points,
            (3n, n_q), with the points' velocity in the frame of A_h.
        S_h: Synergy matrix, (n_q, n_z).
        zdot: Synergy velocities, (n_z,).
        damping: See `damped_pinv`.

    Returns:
        Twist of shape (7,).
    """
    A_h = checks.matrix(A_h, "A_h", cols=7)
    J_h = checks.matrix(J_h, "J_h", rows=A_h.shape[0])
    S_h = checks.matrix(S_h, "S_h", rows=J_h.shape[1])
    zdot = checks.vector(zdot, "zdot", S_h.shape[1])
    return _sphere_twist(A_h, J_h, S_h, zdot, damping)


def _sphere_twist(A_h, J_h, S_h, zdot, damping):
    """sphere_twist without its checks (float arrays of the checked shapes;
    for a system's per-step use)."""
    return pinv_solve(A_h, J_h @ (S_h @ zdot), damping)


def scale_factor(r_robot, r_human):
    """Returns k = r_r / r_h, the ratio of the spheres' radii at start.

    Args:
        r_robot: Robot sphere radius r_r > 0 (m).
        r_human: Human sphere radius r_h > 0 (m).
    """
    for name, value in (("r_robot", r_robot), ("r_human", r_human)):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"{name} must be finite and > 0, got {value}")
    return r_robot / r_human


def scaling_matrix(k):
    """Returns K_c = blkdiag(k I3, I3, 1), eq. (4).

    The centre velocity scales with the hands' size ratio k; the angular
    velocity and the relative radius rate are scale-free.

    Args:
        k: Scale factor > 0 (see `scale_factor`).

    Returns:
        K_c of shape (7, 7).
    """
    if not (math.isfinite(k) and k > 0.0):
        raise ValueError(f"k must be finite and > 0, got {k}")
    return np.diag([k, k, k, 1.0, 1.0, 1.0, 1.0])


def robot_joint_velocities(J_r, A_r, K_c, twist_h, damping=1e-6):
    """Returns the mapped robot joint velocities, eq. (5).

    qdot_r = J_r^# A_r K_c twist_h. When J_r has full row rank the robot
    reference points follow the scaled sphere motion exactly; otherwise
    they follow its least-squares projection.

    Args:
        J_r: Stacked translational Jacobian of the robot reference points
            with respect to its independent joints, (3n_r, n_qr).
        A_r: Sphere motion matrix of the robot reference points about the
            robot's own sphere centre, (3n_r, 7).
        K_c: Scaling matrix, (7, 7).
        twist_h: Human sphere motion [o_dot_h; omega_h; rdot_rel_h], (7,).
        damping: See `damped_pinv`.

    Returns:
        qdot_r of shape (n_qr,).
    """
    A_r = checks.matrix(A_r, "A_r", cols=7)
    J_r = checks.matrix(J_r, "J_r", rows=A_r.shape[0])
    K_c = checks.matrix(K_c, "K_c", rows=7, cols=7)
    twist_h = checks.vector(twist_h, "twist_h", 7)
    return pinv_solve(J_r, A_r @ (K_c @ twist_h), damping)
