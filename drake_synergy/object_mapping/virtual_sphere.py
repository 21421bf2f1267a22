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

from drake_synergy import checks
from drake_synergy.jit import kernel
from drake_synergy.linalg_kernels import cholesky_into, cholesky_solve, matvec
from drake_synergy.object_mapping.minimum_sphere import (  # noqa: F401 (re-exported)
    minimum_enclosing_sphere,
    minimum_enclosing_sphere_and_support,
)

# Cholesky pivots of the Gram matrix above this fraction of the largest mean
# a condition number far below 1 / damping^2: the normal equations are then
# as accurate as the SVD, at a fraction of its cost.
_FAST_PIVOT_RATIO = 1e-4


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


@kernel
def _sphere_motion_matrix_kernel(points, center, out):
    """A of eqs. (1)-(2) into ``out`` (3n, 7): block rows [I3, -S(d_i), d_i],
    d_i = p_i - o."""
    for i in range(points.shape[0]):
        d0 = points[i, 0] - center[0]
        d1 = points[i, 1] - center[1]
        d2 = points[i, 2] - center[2]
        r = 3 * i
        for a in range(3):
            for b in range(7):
                out[r + a, b] = 0.0
            out[r + a, a] = 1.0
        # -S(d) = [[0, d2, -d1], [-d2, 0, d0], [d1, -d0, 0]].
        out[r, 4], out[r, 5] = d2, -d1
        out[r + 1, 3], out[r + 1, 5] = -d2, d0
        out[r + 2, 3], out[r + 2, 4] = d1, -d0
        out[r, 6], out[r + 1, 6], out[r + 2, 6] = d0, d1, d2
    return out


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
    points = np.ascontiguousarray(checks.points(points))
    center = np.ascontiguousarray(center, dtype=float)
    if center.shape != (3,):
        raise ValueError(f"center must have shape (3,), got {center.shape}")
    n = points.shape[0]
    if out is None:
        out = np.empty((3 * n, 7))
    elif out.shape != (3 * n, 7):
        raise ValueError(f"out must have shape ({3 * n}, 7), got {out.shape}")
    return _sphere_motion_matrix_kernel(points, center, out)


@kernel
def _damped_pinv_kernel(A, damping):
    """A^# of `damped_pinv` for a non-empty finite A."""
    m, n = A.shape
    U, sigma, Vt = np.linalg.svd(A, full_matrices=False)
    eps = damping * sigma[0]
    zero = max(m, n) * 2.220446049250313e-16 * sigma[0]
    k = sigma.shape[0]
    out = np.zeros((n, m))
    for p in range(k):
        if sigma[p] > zero:
            gain = 1.0 / sigma[p] if sigma[p] >= eps else sigma[p] / (eps * eps)
            for i in range(n):
                vg = Vt[p, i] * gain
                for j in range(m):
                    out[i, j] += vg * U[j, p]
    return out


@kernel
def _pinv_solve_kernel(A, b, damping):
    """A^# b of `pinv_solve`."""
    m, n = A.shape
    tall = m >= n
    size = n if tall else m
    gram = np.zeros((size, size))
    for i in range(size):
        for j in range(size):
            total = 0.0
            if tall:
                for r in range(m):
                    total += A[r, i] * A[r, j]
            else:
                for c in range(n):
                    total += A[i, c] * A[j, c]
            gram[i, j] = total
    L = np.empty((size, size))
    if cholesky_into(gram, L):
        low, high = np.inf, 0.0
        for i in range(size):
            low, high = min(low, L[i, i]), max(high, L[i, i])
        if low > _FAST_PIVOT_RATIO * high and math.isfinite(high):
            if tall:
                rhs = np.zeros(n)
                for i in range(n):
                    for r in range(m):
                        rhs[i] += A[r, i] * b[r]
                return cholesky_solve(L, rhs)
            y = cholesky_solve(L, b)
            x = np.zeros(n)
            for c in range(n):
                for r in range(m):
                    x[c] += A[r, c] * y[r]
            return x
    return matvec(_damped_pinv_kernel(A, damping), b)


@kernel
def sphere_twist_kernel(points, center, J_h, S_h, zdot, damping, A_h):
    """Eq. (3) in one call: A_h of the points about the centre into A_h
    (eqs. (1)-(2)), then [o_dot_h; omega_h; rdot_rel_h] = A_h^# J_h S_h zdot.
    """
    _sphere_motion_matrix_kernel(points, center, A_h)
    return _pinv_solve_kernel(A_h, matvec(J_h, matvec(S_h, zdot)), damping)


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
    return _damped_pinv_kernel(np.ascontiguousarray(A), float(damping))


def pinv_solve(A, b, damping=1e-6):
    """Returns A^# b with A^# = damped_pinv(A, damping), without forming A^#.

    Well-conditioned A (the usual case on a control step) is solved by
    Cholesky on the normal equations: (AᵀA) x = Aᵀb for a tall or square A,
    x = Aᵀ (AAᵀ)⁻¹ b (minimum norm) for a wide one. Otherwise it falls back
    to `damped_pinv`, so the result is always the damped pseudo-inverse's.
    """
    A = np.ascontiguousarray(A, dtype=float)
    b = np.ascontiguousarray(b, dtype=float)
    if A.ndim != 2 or b.shape != (A.shape[0],):
        raise ValueError(
            f"A must be a 2-D matrix and b of shape (m,), got {A.shape} and {b.shape}"
        )
    return _pinv_solve_kernel(A, b, float(damping))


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
    return _pinv_solve_kernel(
        np.ascontiguousarray(A_h),
        matvec(np.ascontiguousarray(J_h), matvec(np.ascontiguousarray(S_h), zdot)),
        float(damping),
    )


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
