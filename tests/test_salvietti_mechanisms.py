"""The pipeline's mechanisms, checked on whole simulated runs (Salvietti et al.
§§II-IV): what each controller's references do is recomputed from the run's
own logs by an independent route, so a stage that silently stops working
(references frozen, a mirrored object frame, a dropped rotation) fails here
even when the run itself completes.

Short horizons (about 1 s each); the three runs take a few seconds.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis, Quaternion
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant

from drake_synergy.experiments.salvietti import runs, scenarios
from drake_synergy.hands import kinematics, models
from drake_synergy.object_mapping import virtual_sphere as mapping
from drake_synergy.object_mapping.sipc_frame import object_frame
from drake_synergy.synergies.profiles import Ramp

# The shipped profiles start moving the synergies here (s).
RAMP_START = 0.2


def _run(name: str, *, duration: float, log_period: float | None = None, profile=None):
    """A shipped scenario, shortened (and optionally re-sampled or with a
    profile of its own), simulated."""
    scenario = scenarios.load_scenario(name)
    scenario.duration = duration
    if log_period is not None:
        scenario.log_period = log_period
    if profile is not None:
        scenario.profile = profile
    return runs.run_scenario(scenario, name=name)


class _Hand:
    """A kinematic plant of the scenario's robot hand, palm at X_WP: the
    fingertips and their Jacobian at a logged [q; v], computed apart from
    any of the diagram's systems."""

    def __init__(self, spec: models.HandSpec, X_WP: RigidTransform):
        self.plant = MultibodyPlant(0.0)
        instance = models.add_hand(self.plant, spec, X_WP)
        self.plant.Finalize()
        self.context = self.plant.CreateDefaultContext()
        self.tips_kinematics = kinematics.FingertipKinematics(
            self.plant, spec, instance
        )
        self.n_q = self.plant.num_positions()
        self.C = kinematics.coupling_matrix(spec)
        joints = [
            self.plant.GetJointByName(name, instance)
            for name in spec.independent_joint_names
        ]
        self.lower = np.array([j.position_lower_limits()[0] for j in joints])
        self.upper = np.array([j.position_upper_limits()[0] for j in joints])

    def tips(self, hand_state) -> np.ndarray:
        self.plant.SetPositions(self.context, hand_state[: self.n_q])
        return self.tips_kinematics.positions(self.context)

    def independent_jacobian(self) -> np.ndarray:
        """J_r with respect to the independent joints, at the last tips()."""
        return self.tips_kinematics.jacobian(self.context) @ self.C


def _rotation(pose) -> np.ndarray:
    """The rotation of a logged [x, y, z, qw, qx, qy, qz]."""
    wxyz = np.asarray(pose[3:7], dtype=float)
    return RotationMatrix(Quaternion(wxyz / np.linalg.norm(wxyz))).matrix()


def _angle(R_a, R_b) -> float:
    """The angle (rad) of the rotation that takes R_a to R_b."""
    return RotationMatrix(R_a.T @ R_b).ToAngleAxis().angle()


def _twist_to_robot_palm(spec: models.HandSpec) -> np.ndarray:
    """Rotates [ȯ; ω; ṙ/r] from the human palm frame into the robot's."""
    R = spec.R_robot_human.matrix()
    out = np.eye(7)
    out[:3, :3] = R
    out[3:6, 3:6] = R
    return out


def _eq5_joint_velocities(hand: _Hand, hand_state, twist_robot, k) -> np.ndarray:
    """Eq. (5), q̇_r = J_r^# A_r K_c twist, at one robot hand state (the
    twist already in the robot palm frame)."""
    tips = hand.tips(hand_state)
    center, _ = mapping.minimum_enclosing_sphere(tips)
    A_r = mapping.sphere_motion_matrix(tips, center)
    return mapping.robot_joint_velocities(
        hand.independent_jacobian(), A_r, mapping.scaling_matrix(k), twist_robot
    )


def test_joint_mapping_references_follow_the_mapped_synergy():
    """The baseline's joint references are the running integral of eq. (5)'s
    joint velocities: still while the synergies are, then moving the hand
    by hundreds of mrad as synergy 1 closes it.

    Eq. (5) is recomputed here on the logged hand states and sphere twists
    (a palm-at-origin plant, like the mapper's), then integrated with the
    integrator's own step and clipping. Sampling at the reference period
    makes every logged twist the one the integrator used; the hand state is
    not quite: a log sample sees the state before the plant's step at that
    time and the integrator the state after it (the plant's step runs
    first), so the state is interpolated one plant step into the next
    10 ms. What is left is the interpolation's curvature error, 17 µrad
    over the run (without the interpolation 0.8 mrad); the tolerance is
    0.2 mrad against a travel of up to 750 mrad.
    """
    name = "joint_mapping_ball_grasp"
    reference_period = scenarios.load_scenario(name).controller.reference_period
    result = _run(name, duration=1.3, log_period=reference_period)
    scenario = result.scenario
    spec = scenarios.scenario_hand(scenario)
    # The mapper's robot calculator has the palm at the origin: its tips and
    # twists are in the palm frame.
    hand = _Hand(spec, RigidTransform())
    times, hand_states = result.logs["hand_state"]
    _, twists = result.logs["sphere_twist"]
    _, spheres = result.logs["sphere"]
    _, references = result.logs["joint_references"]
    # k = r_r / r_h at the start of the motion (eq. (4)).
    _, r_r = mapping.minimum_enclosing_sphere(hand.tips(hand_states[0]))
    k = mapping.scale_factor(r_r, spheres[0, 3])
    to_robot = _twist_to_robot_palm(spec)
    lag = scenario.plant_config.time_step / reference_period

    expected = [references[0]]
    for j in range(len(times) - 1):
        state = hand_states[j] + lag * (hand_states[j + 1] - hand_states[j])
        qdot = _eq5_joint_velocities(hand, state, to_robot @ twists[j], k)
        step = expected[-1] + reference_period * qdot
        expected.append(np.clip(step, hand.lower, hand.upper))
    expected = np.array(expected)

    travel = references - references[0]
    before_ramp = times <= RAMP_START + 1e-9
    np.testing.assert_array_equal(
        travel[before_ramp], 0.0, err_msg="references moved before the synergies"
    )
    largest = np.abs(travel[-1]).max()
    assert largest > 0.1, (
        f"the references moved at most {1e3 * largest:.1f} mrad while synergy 1 "
        "closed the hand"
    )
    error = np.abs(references - expected).max(axis=1)
    worst = int(np.argmax(error))
    assert error[worst] < 2e-4, (
        f"joint references depart from the integral of eq. (5) by "
        f"{1e3 * error[worst]:.3f} mrad at t = {times[worst]:.2f} s: logged "
        f"{references[worst].round(4).tolist()}, eq. (5) "
        f"{expected[worst].round(4).tolist()}"
    )


def test_sipc_object_frame_is_a_rotation_and_the_controllers():
    """Along a grasp, the virtual object frame of eqs. (6)-(7) at the logged
    hand states is a proper rotation (det R = +1, RᵀR = I), and it is the
    frame the s-IPC reports in its telemetry (X_WO).

    The telemetry is held: the value logged at t was computed at the
    control tick 4 ms earlier from the state after that tick's plant step,
    i.e. at t − 3 ms (test_salvietti_telemetry), while the logged hand
    state is the one at t. That state is interpolated between the log's
    samples (left alone, the lag shows as up to 2.4 mrad and 0.20 mm); the
    contact dynamics are not linear over 20 ms, so the tolerances are a
    tenth of the frame's largest turn and shift over a log period
    (1.6 mrad, 0.14 mm), of which the interpolated states leave 0.6 mrad
    and 0.05 mm. A frame built differently (axes swapped or flipped) is
    off by ~90° or more.
    """
    result = _run("sipc_ball_grasp", duration=1.0)
    scenario = result.scenario
    spec = scenarios.scenario_hand(scenario)
    hand = _Hand(spec, scenario.X_WP.GetDeterministicValue())
    times, hand_states = result.logs["hand_state"]
    _, telemetry = result.logs["X_WO"]
    frames = [object_frame(hand.tips(x)) for x in hand_states]

    for t, frame in zip(times, frames, strict=True):
        assert not frame.singular, f"singular frame at t = {t:.2f} s"
        det = np.linalg.det(frame.R)
        assert abs(det - 1.0) < 1e-12, f"det R_O = {det:.15f} at t = {t:.2f} s"
        orthogonality = np.abs(frame.R.T @ frame.R - np.eye(3)).max()
        assert orthogonality < 1e-12, f"|RᵀR − I| = {orthogonality:.1e} at t = {t:.2f}"

    pairs = list(zip(frames, frames[1:], strict=False))
    angle_tolerance = 0.1 * max(_angle(a.R, b.R) for a, b in pairs)
    offset_tolerance = 0.1 * max(np.linalg.norm(b.x - a.x) for a, b in pairs)
    # The state the held value was computed from, as a fraction of the way
    # from the previous log sample to this one.
    lag = scenario.control_period - scenario.plant_config.time_step
    fraction = 1.0 - lag / scenario.log_period
    # Sample 0 is the hold's initial zero (the log samples at t = 0 before
    # run_scenario initializes the holds).
    assert not telemetry[0].any()
    for k in range(1, len(times)):
        state = hand_states[k - 1] + fraction * (hand_states[k] - hand_states[k - 1])
        frame = object_frame(hand.tips(state))
        angle = _angle(frame.R, _rotation(telemetry[k]))
        assert angle < angle_tolerance, (
            f"the controller's X_WO is {1e3 * angle:.3f} mrad from R_O of the "
            f"logged state at t = {times[k]:.2f} s (tolerance "
            f"{1e3 * angle_tolerance:.3f} mrad)"
        )
        offset = np.linalg.norm(telemetry[k, :3] - frame.x)
        assert offset < offset_tolerance, (
            f"the controller's x_O is {1e3 * offset:.3f} mm from the tips' centroid "
            f"at t = {times[k]:.2f} s (tolerance {1e3 * offset_tolerance:.3f} mm)"
        )


def test_sipc_reference_turns_with_the_virtual_sphere():
    """While synergy 2 swings, the s-IPC's desired object frame turns with
    the human virtual sphere: R_des(t) = Π exp(S(R_WH ω_h) T) R_des(0) over
    the reference ticks, R_WH = R_WP R_robot_human (eq. (4) orientation).

    Logging at the reference period, every logged ω_h is the one a tick
    used (the twist depends on z and ż only) and each logged R_des is the
    state after the ticks before it, so the product, built here from axis
    and angle, matches to rounding (tolerance 1e-9 rad).
    """
    name = "sipc_ball_grasp"
    reference_period = scenarios.load_scenario(name).controller.reference_period
    swing = Ramp(start_time=RAMP_START, duration=0.6, start=[0, 0], end=[0, 0.3])
    result = _run(name, duration=0.9, log_period=reference_period, profile=swing)
    scenario = result.scenario
    spec = scenarios.scenario_hand(scenario)
    X_WP = scenario.X_WP.GetDeterministicValue()
    R_WH = X_WP.rotation().matrix() @ spec.R_robot_human.matrix()
    times, twists = result.logs["sphere_twist"]
    _, desired = result.logs["X_WO_desired"]

    R = _rotation(desired[0])
    swept = 0.0
    for j in range(len(times) - 1):
        omega_W = R_WH @ twists[j, 3:6]
        angle = float(np.linalg.norm(omega_W)) * reference_period
        if angle > 0:
            R = AngleAxis(angle, omega_W / np.linalg.norm(omega_W)).rotation() @ R
        swept += angle
        logged = _rotation(desired[j + 1])
        error = _angle(R, logged)
        assert error < 1e-9, (
            f"X_WO_desired is {np.degrees(error):.3f}° from the integrated sphere "
            f"rotation at t = {times[j + 1]:.2f} s"
        )
    turned = np.degrees(_angle(_rotation(desired[0]), _rotation(desired[-1])))
    # Synergy 2's swing turns the sphere by ~11°.
    assert turned > 5.0, f"the desired frame turned only {turned:.2f}°"
    assert np.degrees(swept) > 5.0
