"""Solve time of the force-closure quality V* (ms): a 5-contact grasp of a
40 mm ball with a 4-synergy soft-synergy internal-force basis, cold start.

    python benchmarks/bench_vstar.py
"""

from __future__ import annotations

import time

import numpy as np

from drake_synergy.grasp import grasp_matrix, quality_index


def five_contact_grasp(seed: int = 0):
    """(G, E, normals, w): contacts spread on a 40 mm ball, a random but fixed
    20-joint hand Jacobian and a 4-column synergy matrix, SI stiffnesses."""
    rng = np.random.default_rng(seed)
    angles = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    points = 0.04 * np.column_stack(
        [np.cos(angles), np.sin(angles), 0.3 * np.cos(2 * angles)]
    )
    points /= np.linalg.norm(points, axis=1)[:, None] / 0.04
    center = np.zeros(3)
    G = grasp_matrix.grasp_matrix(points, center)
    J = 0.05 * rng.normal(size=(15, 20))
    S = np.linalg.qr(rng.normal(size=(20, 4)))[0]
    P = grasp_matrix.synergy_internal_forces(G, J, S, Ks=3e3, Kq=3.0, Kz=3.0)
    E = grasp_matrix.internal_force_basis(P)
    normals = grasp_matrix.default_normals(points, center)
    w = np.array([0.0, 0.0, -0.1 * 9.81, 0.0, 0.0, 0.0])
    return G, E, normals, w


def solve_ms(repeats: int = 200) -> tuple[float, float]:
    """(median solve time in ms, V*)."""
    G, E, normals, w = five_contact_grasp()
    times = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter()
        result = quality_index.force_closure_quality(G, E, normals, w)
        times[i] = time.perf_counter() - start
    return float(np.median(times) * 1e3), float(result.v_star)


if __name__ == "__main__":
    ms, v_star = solve_ms()
    print(f"V* = {v_star:.4g}, solved in {ms:.2f} ms")
