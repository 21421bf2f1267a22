"""Shape measures of a grasp's contacts: the contact-polygon area, the
distance of a point to a line (Ficuciello et al., Figs. 9-11) and the
offset of a two-finger pinch.
"""

import math

import numpy as np

from drake_synergy import checks


def _convex_hull_2d(points):
    """Counter-clockwise hull vertices of 2-D points (Andrew's monotone chain)."""
    order = np.lexsort((points[:, 1], points[:, 0]))
    sorted_points = [tuple(p) for p in points[order]]

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    def chain(sequence):
        hull = []
        for p in sequence:
            while len(hull) >= 2 and cross(hull[-2], hull[-1], p) <= 0.0:
                hull.pop()
            hull.append(p)
        return hull

    lower = chain(sorted_points)
    upper = chain(reversed(sorted_points))
    return np.array(lower[:-1] + upper[:-1])


def contact_polygon_area(points):
    """Area of the contact polygon (grasp quality measure of Table II).

    The contacts are projected onto their best-fit (least-squares) plane and
    the area of their convex hull is returned; for three contacts it is the
    triangle area.

    Args:
        points: Contact points, shape (n_c, 3), m.

    Returns:
        Area (m^2); 0 for fewer than three or collinear contacts.
    """
    points = checks.points(points, "points")
    if points.shape[0] < 3:
        return 0.0
    centered = points - points.mean(axis=0)
    _, _, Vt = np.linalg.svd(centered, full_matrices=False)
    planar = centered @ Vt[:2].T
    hull = _convex_hull_2d(planar)
    if hull.shape[0] < 3:
        return 0.0
    x, y = hull[:, 0], hull[:, 1]
    return float(0.5 * abs(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


def distance_point_to_line(p, a, b):
    """Distance from p to the (infinite) line through a and b.

    Used for the bipodal grasp of Table II: distance from the object centroid
    to the line through the thumb and index contacts.

    Args:
        p: Point, shape (3,), m.
        a: First point on the line, shape (3,), m.
        b: Second point on the line, shape (3,), m; must differ from a.

    Returns:
        Distance |(p - a) x (b - a)| / |b - a| (m).
    """
    p = checks.vector(p, "p", 3)
    a = checks.vector(a, "a", 3)
    b = checks.vector(b, "b", 3)
    direction = b - a
    length = np.linalg.norm(direction)
    if length == 0.0:
        raise ValueError("a and b must be distinct points to define a line")
    return float(np.linalg.norm(np.cross(p - a, direction)) / length)


def pinch_offset(a, normal, b):
    """Offset of a two-contact pinch: the distance between contacts a and b
    measured perpendicular to the contact normal at a.

    Two point contacts with friction coefficient mu on the opposite faces
    of a plate of thickness t (normals anti-parallel) can squeeze it in
    equilibrium only if the line between them lies inside both friction
    cones, i.e. offset <= mu t (without gravity). Used for the lateral grasp
    of Table II (thumb pad against the index's side).

    Args:
        a: The first contact point, shape (3,), m.
        normal: The contact normal at a, shape (3,), non-zero (normalised
            here).
        b: The second contact point, shape (3,), m.

    Returns:
        |(b - a) - ((b - a) . n) n| with n = normal / |normal| (m).
    """
    a = checks.vector(a, "a", 3)
    normal = checks.vector(normal, "normal", 3)
    b = checks.vector(b, "b", 3)
    length = np.linalg.norm(normal)
    if length == 0.0:
        raise ValueError("normal must be a non-zero vector")
    n = normal / length
    line = b - a
    return float(np.linalg.norm(line - (line @ n) * n))


def polygon_in_plane(points) -> np.ndarray:
    """The points projected on their best-fit plane (2-D), in angular order
    about their centroid."""
    points = np.asarray(points, dtype=float)
    centered = points - points.mean(axis=0)
    _, _, Vt = np.linalg.svd(centered)
    uv = centered @ Vt[:2].T
    order = np.argsort(np.arctan2(uv[:, 1], uv[:, 0]))
    return uv[order]


def polygon_area_and_min_angle(points) -> tuple[float, float]:
    """(area m², smallest interior angle rad) of the polygon of the points
    in angular order in their best-fit plane (shoelace formula)."""
    uv = polygon_in_plane(points)
    x, y = uv[:, 0], uv[:, 1]
    area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
    angles = []
    n = len(uv)
    for i in range(n):
        a, b = uv[i - 1] - uv[i], uv[(i + 1) % n] - uv[i]
        cos = a @ b / (np.linalg.norm(a) * np.linalg.norm(b))
        angles.append(math.acos(float(np.clip(cos, -1.0, 1.0))))
    return float(area), float(min(angles))
