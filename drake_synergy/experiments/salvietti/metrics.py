"""The metrics of a Salvietti et al. run and the a-priori "held" criterion.

Every boolean comes with the continuous figures behind it. The windows:

* "over the run": from t = 0 to the end, displacements from the start. The
  hand carries the (supported but free) ball while synergy 1 closes, so the
  intended motion of eq. (4) (the desired s-IPC frame's) is mostly there.
  ``tracking_rms_run_m`` and ``desired_motion_rms_m`` share this window:
  their ratio is the tracking relative to the intended motion.
* "after release": from the support's release to the end, displacements
  from the release position. ``tracking_rms_m`` and
  ``desired_motion_rms_after_release_m`` share this window (for a
  manipulation, the synergy-2 phase alone). Do not divide one window's
  error by the other window's motion.
* "at the end": the last GRIP_WINDOW_S (grip) or the last sample (fingers).
"""

from __future__ import annotations

import numpy as np

from drake_synergy.experiments.salvietti.diagram import (
    BuiltDiagram,
    object_positions_in_palm,
)
from drake_synergy.experiments.salvietti.physics import object_radius
from drake_synergy.experiments.salvietti.scenarios import Scenario, Sipc
from drake_synergy.hands.object_definitions import OBJECTS

# A finger counts as touching above this force (N).
CONTACT_THRESHOLD_N = 0.05
# The "held" criterion, fixed before any result was looked at:
# * the object centre stays within a quarter of the object's radius of its
#   grasped position (moved by the intended motion): then every contact
#   normal has turned by less than asin(1/4) = 14.5 deg, inside the friction
#   cone of the lowest trial friction (atan 0.6 = 31 deg), so the grasp is
#   still the one the hand closed;
# * at least three fingers touch it at the end (the fewest that hold a ball
#   against gravity in any direction with an opposing thumb);
# * the grip (total normal force over the last GRIP_WINDOW_S) carries the
#   weight by friction twice over: sum N >= GRIP_SAFETY m g / mu.
HELD_RADIUS_FRACTION = 0.25
MIN_FINGERS_IN_CONTACT = 3
GRIP_SAFETY = 2.0
GRIP_WINDOW_S = 0.5

_NO_SIPC = "; null without an s-IPC"
# Documented fields of the metrics JSON (name: meaning).
METRIC_FIELDS = {
    "scenario": "name of the scenario",
    "object_held": "the a-priori criterion (held_verdict): after release the "
    "object centre never strays more than held_tolerance_m from its grasped "
    "position moved by the intended motion (eq. (4)'s frame: the desired "
    "s-IPC frame's, or the joint mapping's observer's), palm frame; at "
    "least 3 fingers touch it at the end; grip_force_n >= min_grip_force_n; "
    "no NaN (bool)",
    "held_tolerance_m": "0.25 x the object's radius (m)",
    "max_deviation_m": "largest distance of the object centre from its grasped "
    "position moved by the intended motion, after release (m)",
    "max_object_displacement_m": "largest distance of the object centre from its "
    "release position, in the palm frame, after release (m)",
    "grip_force_n": "mean total normal contact force of the fingers on the "
    "object over the last 0.5 s (N)",
    "min_grip_force_n": "2 m g / mu: the object's weight carried by friction "
    "twice over (N)",
    "fingers_in_contact": "fingers touching the object at the end",
    "tracking_rms_m": "RMS distance between the desired s-IPC frame's and the "
    "object's displacements from their release positions, after release (m)" + _NO_SIPC,
    "desired_motion_rms_m": "RMS of the desired s-IPC frame's displacement from "
    "its start, over the run (m)" + _NO_SIPC,
    "tracking_rms_run_m": "RMS distance between the object's and the desired "
    "frame's displacements from their starts, over the run: the window of "
    "desired_motion_rms_m (m)" + _NO_SIPC,
    "desired_motion_rms_after_release_m": "RMS of the desired frame's "
    "displacement from its release position, after release: the window of "
    "tracking_rms_m (m)" + _NO_SIPC,
    "desired_displacement_palm_m": "[3] the desired frame's final displacement "
    "from its start, robot palm frame (m)" + _NO_SIPC,
    "object_displacement_palm_m": "[3] the object's final displacement from its "
    "start, robot palm frame (m)",
    "displacement_cosine": "cosine between object_displacement_palm_m and "
    "desired_displacement_palm_m" + _NO_SIPC,
    "human_sphere_displacement_m": "[3] the human sphere centre's motion that "
    "eq. (4) mapped: the integral of its velocity (eq. (3)) over the run, "
    "human palm frame (m)" + _NO_SIPC,
    "sphere_scale": "k = r_r / r_h of eq. (4)" + _NO_SIPC,
    "min_contacts": "fewest fingers touching the object at once after release",
    "max_contact_force_n": "largest contact force of one finger on the object "
    "(N), over the logged samples (scenario log_period)",
    "real_time_factor": "simulated time / wall time of the simulation",
    "sim_time_s": "simulated duration (s)",
    "nan_count": "non-finite values in the logged states",
}


def min_grip_force(scenario: Scenario, built: BuiltDiagram) -> float:
    """GRIP_SAFETY m g / mu (N) of the scenario's object."""
    mass = built.object_body.default_mass()
    mu = scenario.object.friction
    if mu is None:
        mu = OBJECTS[scenario.object.name].friction
    gravity = float(np.linalg.norm(built.plant.gravity_field().gravity_vector()))
    return float(GRIP_SAFETY * mass * gravity / max(mu, 1e-9))


def held_verdict(deviation, fingers_in_contact, grip, radius, min_grip) -> bool:
    """The a-priori criterion of "held" (HELD_RADIUS_FRACTION ff.)."""
    return bool(
        float(np.max(deviation)) <= HELD_RADIUS_FRACTION * radius
        and int(fingers_in_contact) >= MIN_FINGERS_IN_CONTACT
        and grip >= min_grip
    )


def _rms(vectors) -> float:
    return float(np.sqrt(np.mean(np.sum(np.square(vectors), axis=1))))


def compute_metrics(
    name: str, scenario: Scenario, built: BuiltDiagram, logs: dict, wall_time: float
) -> dict:
    """The metrics of METRIC_FIELDS from a run's logs."""
    times, p_P = object_positions_in_palm(built, logs)
    release = max(scenario.support_release_time, 0.0)
    after = times >= release
    if not after.any():
        after = times >= times[-1]
    i0 = int(np.argmax(after))
    displacement = np.linalg.norm(p_P[after] - p_P[i0], axis=1)
    # The object's motion the scenario intends after release: the desired
    # s-IPC frame's (a manipulation), none for the other controllers.
    intended = np.zeros_like(p_P[after])
    sipc = dict.fromkeys(
        (
            "tracking_rms_m",
            "desired_motion_rms_m",
            "tracking_rms_run_m",
            "desired_motion_rms_after_release_m",
            "desired_displacement_palm_m",
            "displacement_cosine",
            "human_sphere_displacement_m",
            "sphere_scale",
        )
    )
    moved = p_P[-1] - p_P[0]
    has_sipc = isinstance(scenario.controller, Sipc) and "X_WO_desired" in logs
    if not has_sipc and "mapped_X_WO" in logs:
        # The joint mapping: the same eq. (4) frame, from its observer.
        _, mapped = logs["mapped_X_WO"]
        m_P = (built.X_WP.rotation().matrix().T @ mapped[:, :3].T).T
        intended = m_P[after] - m_P[i0]
    if has_sipc:
        _, desired = logs["X_WO_desired"]
        d_P = (built.X_WP.rotation().matrix().T @ desired[:, :3].T).T
        intended = d_P[after] - d_P[i0]
        from_start = d_P - d_P[0]
        final = from_start[-1]
        norms = np.linalg.norm(final) * np.linalg.norm(moved)
        sipc.update(
            desired_motion_rms_m=_rms(from_start),
            tracking_rms_run_m=_rms((p_P - p_P[0]) - from_start),
            desired_motion_rms_after_release_m=_rms(intended),
            desired_displacement_palm_m=final.tolist(),
            displacement_cosine=float(final @ moved / norms) if norms > 0 else None,
        )
        if "sphere_integrals" in logs:
            _, integrals = logs["sphere_integrals"]
            sipc["human_sphere_displacement_m"] = integrals[-1, :3].tolist()
            sipc["sphere_scale"] = float(integrals[-1, 4])
    deviation = np.linalg.norm((p_P[after] - p_P[i0]) - intended, axis=1)
    if has_sipc:
        sipc["tracking_rms_m"] = float(np.sqrt(np.mean(deviation**2)))
    _, forces = logs["finger_forces"]
    touching = (forces[after] > CONTACT_THRESHOLD_N).sum(axis=1)
    t_normal, normal = logs["finger_normal_forces"]
    window = t_normal >= t_normal[-1] - GRIP_WINDOW_S
    grip = float(normal[window].sum(axis=1).mean())
    radius = object_radius(scenario)
    min_grip = min_grip_force(scenario, built)
    nan_count = int(sum(np.count_nonzero(~np.isfinite(d)) for _, d in logs.values()))
    held = held_verdict(deviation, touching[-1], grip, radius, min_grip)
    metrics = {
        "scenario": name,
        "object_held": held and nan_count == 0,
        "held_tolerance_m": HELD_RADIUS_FRACTION * radius,
        "max_deviation_m": float(deviation.max()),
        "max_object_displacement_m": float(displacement.max()),
        "grip_force_n": grip,
        "min_grip_force_n": min_grip,
        "fingers_in_contact": int(touching[-1]),
        **sipc,
        "object_displacement_palm_m": moved.tolist(),
        "min_contacts": int(touching.min()),
        "max_contact_force_n": float(forces.max()),
        "real_time_factor": float(scenario.duration / wall_time),
        "sim_time_s": float(scenario.duration),
        "nan_count": nan_count,
    }
    return {key: metrics[key] for key in METRIC_FIELDS}
