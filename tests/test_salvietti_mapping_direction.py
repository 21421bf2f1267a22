"""Eq. (4) checked independently of the mapper: the direction and size of the
desired s-IPC frame's motion in the Fig. 6 grasp.

The human sphere's motion is computed here from the paradigmatic hand's own
DH kinematics (DESIGN.md numbers, not the package's model), a brute-force
minimum enclosing sphere, a finite-difference Jacobian and a least-squares
A_h, integrated over the reference's sample times; the diagram's desired
s-IPC frame must have moved by k R_rh Δo_h (to 1e-6 m), towards the palm.
"""

import itertools

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_synergy.experiments.salvietti import scenarios
from drake_synergy.experiments.salvietti.diagram import make_diagram
from drake_synergy.synergies import basis as synergies

# DESIGN.md, paradigmatic_hand: a (mm) and alpha per finger, base (mm).
_A = {
    "thumb": (0, 25, 15, 10),
    "index": (0, 37, 30, 15),
    "middle": (0, 40, 35, 17),
    "ring": (0, 37, 30, 15),
    "little": (0, 27, 25, 10),
}
_ALPHA = {"thumb": (-90, 0, 90, 0)}
_BASE = {
    "thumb": (-37, 45, 0),
    "index": (-24, 73, 0),
    "middle": (-8, 73, 0),
    "ring": (8, 73, 0),
    "little": (24, 73, 0),
}
_FINGERS = ("thumb", "index", "middle", "ring", "little")


def _rz(q):
    c, s = np.cos(q), np.sin(q)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def _dh(q, a, alpha):
    Tx = np.eye(4)
    Tx[0, 3] = a
    ca, sa = np.cos(alpha), np.sin(alpha)
    Rx = np.eye(4)
    Rx[1:3, 1:3] = [[ca, -sa], [sa, ca]]
    return _rz(q) @ Tx @ Rx


def human_tips(q):
    """(5, 3) fingertip positions (m) in the human palm frame, q (20,)."""
    tips = []
    for f, finger in enumerate(_FINGERS):
        T = np.eye(4)
        T[:3, 3] = np.array(_BASE[finger]) * 1e-3
        T = T @ _rz(np.pi / 2)
        alphas = _ALPHA.get(finger, (-90, 0, 0, 0))
        for j in range(4):
            T = T @ _dh(q[4 * f + j], 1e-3 * _A[finger][j], np.radians(alphas[j]))
        tips.append(T[:3, 3])
    return np.array(tips)


def min_sphere(points):
    """Brute force over every 1-4 point support (5 points: 30 subsets)."""
    best = (None, np.inf)
    for n in range(1, 5):
        for support in itertools.combinations(points, n):
            P = np.array(support)
            if n == 1:
                c = P[0]
            else:
                # Centre in the affine hull of the support, equidistant.
                D = P[1:] - P[0]
                G = D @ D.T
                if abs(np.linalg.det(G)) < 1e-18:
                    continue
                lam = np.linalg.solve(2 * G, np.sum(D * D, axis=1))
                c = P[0] + lam @ D
            r = np.linalg.norm(P[0] - c)
            if r < best[1] and np.all(np.linalg.norm(points - c, axis=1) <= r + 1e-12):
                best = (c, r)
    return best


def sphere_velocity(q, qdot):
    """[o_h dot; omega_h; r dot / r] of eq. (3) by least squares."""
    tips = human_tips(q)
    c, _ = min_sphere(tips)
    eps = 1e-7
    J = np.zeros((15, 20))
    for j in range(20):
        dq = np.zeros(20)
        dq[j] = eps
        J[:, j] = (human_tips(q + dq) - human_tips(q - dq)).reshape(-1) / (2 * eps)
    A = np.zeros((15, 7))
    for i, p in enumerate(tips):
        d = p - c
        A[3 * i : 3 * i + 3, :3] = np.eye(3)
        A[3 * i : 3 * i + 3, 3:6] = -np.array(
            [[0, -d[2], d[1]], [d[2], 0, -d[0]], [-d[1], d[0], 0]]
        )
        A[3 * i : 3 * i + 3, 6] = d
    return np.linalg.lstsq(A, J @ qdot, rcond=None)[0]


def _ramp(t, start, duration):
    tau = (t - start) / duration
    if tau < 0 or tau >= 1:
        return (0.0 if tau < 0 else 1.0), 0.0
    return tau**3 * (10 - 15 * tau + 6 * tau**2), 30 * (tau * (1 - tau)) ** 2 / duration


def test_desired_frame_moves_by_k_R_delta_o_h_towards_the_palm():
    scenario = scenarios.load_scenario("sipc_ball_grasp")
    ramp = scenario.profile
    scenario.duration = ramp.start_time + ramp.duration + 0.1
    basis = synergies.default_paradigmatic(scenario.num_synergies)
    period = scenario.controller.reference_period
    # Δo_h: the reference's explicit Euler sum of o_h dot at its sample times.
    delta_o_h = np.zeros(3)
    for k in range(int(round(scenario.duration / period)) + 1):
        s, rate = _ramp(k * period, ramp.start_time, ramp.duration)
        z = np.array(ramp.start) + s * (np.array(ramp.end) - np.array(ramp.start))
        zdot = rate * (np.array(ramp.end) - np.array(ramp.start))
        if rate > 0:
            delta_o_h += (
                period * sphere_velocity(basis.mean + basis.S @ z, basis.S @ zdot)[:3]
            )
    # k = r_r / r_h at t = 0 (robot tips from the simulation plant).
    built = make_diagram(scenario)
    simulator = Simulator(built.diagram)
    simulator.Initialize()
    plant_context = built.plant.GetMyContextFromRoot(simulator.get_context())
    tips_r = np.array(
        [
            built.plant.GetFrameByName(f, built.hand_instance)
            .CalcPoseInWorld(plant_context)
            .translation()
            for f in built.spec.tip_frames
        ]
    )
    _, r_r = min_sphere(tips_r)
    _, r_h = min_sphere(human_tips(basis.mean + basis.S @ np.array(ramp.start)))
    reference = built.diagram.GetSubsystemByName("sipc_reference")
    ref_context = reference.GetMyContextFromRoot(simulator.get_context())
    x0 = np.array(
        reference.GetOutputPort("X_WO_desired").Eval(ref_context).translation()
    )
    simulator.AdvanceTo(scenario.duration)
    x1 = np.array(
        reference.GetOutputPort("X_WO_desired").Eval(ref_context).translation()
    )
    R_WP = built.X_WP.rotation().matrix()
    R_rh = built.spec.R_robot_human.matrix()
    moved_P = R_WP.T @ (x1 - x0)
    expected_P = (r_r / r_h) * R_rh @ delta_o_h
    np.testing.assert_allclose(moved_P, expected_P, atol=1e-6)
    # Fig. 6-b: towards the palm (palm frame -z, the fingers point along +z),
    # the largest component, by centimetres.
    assert moved_P[2] < -0.02
    assert abs(moved_P[2]) > 2 * np.abs(moved_P[:2]).max()
