"""The perturbations of the robustness table (Salvietti et al. §I, §IV: a
finger that loses contact), each a scenario field any scenario and hand can
carry, and the evidence that each acted on a run.

``perturbed(scenario, p)`` applies one; ``evidence(p, result, control)``
reads off a run (and the same variant's unperturbed ``control``) whether it
acted, with the figure behind it; every threshold was fixed before the
table was run.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np

from drake_synergy.experiments.salvietti import metrics as run_metrics
from drake_synergy.experiments.salvietti import runs, scenarios
from drake_synergy.hands import kinematics

# The perturbations, in table order ("none": the control case).
PERTURBATIONS = ("none", "block", "pull", "push", "cut", "reach")
PERTURBATION_START = (2.0, 2.5)  # s, drawn per trial (the swing starts at 2.0)
# A pull of 6 N on the fingertip, straight off the object, for 0.5 s: more
# than the whole grip of the firm level, so the finger comes off (3 N left
# the s-IPC's finger on the ball at the firm level).
PULL_FORCE_N = 6.0
PULL_DURATION_S = 0.5
# A push of 1 N (about 1.7 times the ball's weight) on the object's centre,
# in a direction drawn uniformly on the sphere, for 0.3 s: a slip.
PUSH_FORCE_N = 1.0
PUSH_DURATION_S = 0.3
# Synergy 2's swing amplitude beyond the DLR Hand II's reach (the task
# swings 0.3; at 1.0 the ring finger's abduction already meets its limit).
REACH_AMPLITUDE = 1.5
# Evidence thresholds: a jammed finger's joints travel at most this (rad);
# a pulled finger's normal force stays below metrics.CONTACT_THRESHOLD_N in
# the second half of the window; a push moves the object at least this (m)
# away from where the same variant's unperturbed run has it; a cut leaves
# zero actuation on the finger while the controller commands at least
# CUT_COMMAND_MIN (N m); beyond reach, the fingertips' centroid lags the
# intended motion by at least REACH_EXTRA_LAG_MIN (m) more than in the
# unperturbed run (centroid_lag; on the nominal ball the s-IPC lags 1.7 mm
# in the task's own swing and 7.0 mm in the reach's, the joint mapping 6.9
# and 23.3 mm).
BLOCK_TRAVEL_MAX = 1e-3
PUSH_DISPLACEMENT_MIN = 1e-3
CUT_COMMAND_MIN = 1e-4
REACH_EXTRA_LAG_MIN = 2e-3


@dataclasses.dataclass
class Perturbation:
    """One trial's perturbation, drawn from (seed, index)."""

    name: str
    finger: str
    start: float
    direction: list[float]


def draw_perturbation(spec, name: str, seed: int, index: int) -> Perturbation:
    rng = np.random.default_rng([seed, index, 2])
    fingers = spec.fingers[1:]  # never the opposing thumb (trials.draw_variant)
    finger = str(fingers[int(rng.integers(len(fingers)))])
    start = float(rng.uniform(*PERTURBATION_START))
    direction = rng.normal(size=3)
    direction = (direction / np.linalg.norm(direction)).tolist()
    if name == "reach":
        start = PERTURBATION_START[0]  # the swing's start
    return Perturbation(name, finger, start, direction)


def perturbed(scenario: scenarios.Scenario, p: Perturbation) -> scenarios.Scenario:
    """A copy of ``scenario`` with the perturbation ``p`` as scenario fields."""
    s = copy.deepcopy(scenario)
    if p.name == "block":
        s.finger_block = scenarios.FingerBlock(finger=p.finger, time=p.start)
    elif p.name == "pull":
        s.fingertip_pulls = [
            scenarios.FingertipPull(
                finger=p.finger,
                force=PULL_FORCE_N,
                start=p.start,
                end=p.start + PULL_DURATION_S,
            )
        ]
    elif p.name == "push":
        force = (PUSH_FORCE_N * np.asarray(p.direction)).tolist()
        s.disturbances = [
            *s.disturbances,
            scenarios.Disturbance(
                force=force, start=p.start, end=p.start + PUSH_DURATION_S
            ),
        ]
    elif p.name == "cut":
        s.contact_loss = scenarios.ContactLoss(finger=p.finger, time=p.start)
    elif p.name == "reach":
        profile = s.profile
        values = [list(v) for v in profile.values]
        for k, v in enumerate(values):
            if profile.times[k] > PERTURBATION_START[0] and v[1] != 0:
                v[1] = REACH_AMPLITUDE * np.sign(v[1])
        s.profile = dataclasses.replace(profile, values=values)
    elif p.name != "none":
        raise ValueError(
            f"unknown perturbation {p.name!r}; the perturbations are: "
            + ", ".join(PERTURBATIONS)
        )
    scenarios.validate(s)
    return s


def evidence(p: Perturbation, result, control) -> tuple[bool | None, float | None]:
    """(acted, figure): whether the perturbation demonstrably acted on this
    run, and the figure behind it (rad, N, m, N m or m; see the thresholds
    above). ``control``: the same controller's run of the same variant
    without a perturbation (push and reach are measured against it).
    ``none``: (None, None)."""
    logs, spec = result.logs, result.built.spec
    finger = spec.fingers.index(p.finger)
    if p.name == "none":
        return None, None
    if p.name == "block":
        t, x = logs["hand_state"]
        joints = [
            spec.joint_names.index(n)
            for n in spec.independent_joint_names
            if spec.finger_of_joint(n) == finger
        ]
        after = t >= p.start
        q = x[after][:, joints]
        travel = float(np.abs(q - q[0]).max())
        return travel <= BLOCK_TRAVEL_MAX, travel
    if p.name == "pull":
        t, normal = logs["finger_normal_forces"]
        half = p.start + PULL_DURATION_S / 2
        window = (t >= half) & (t < p.start + PULL_DURATION_S)
        force = float(normal[window, finger].max())
        return force <= run_metrics.CONTACT_THRESHOLD_N, force
    if p.name == "push":
        t, p_P = runs.object_positions_in_palm(result.built, result.logs)
        _, c_P = runs.object_positions_in_palm(control.built, control.logs)
        window = (t >= p.start) & (t <= p.start + PUSH_DURATION_S + 0.2)
        moved = float(np.linalg.norm(p_P[window] - c_P[window], axis=1).max())
        return moved >= PUSH_DISPLACEMENT_MIN, moved
    if p.name == "cut":
        t, delivered = logs["actuation"]
        _, command = logs["actuation_command"]
        from drake_synergy.systems.actuation_cut import finger_actuator_mask

        mask = finger_actuator_mask(spec, p.finger)  # as make_diagram's cut
        after = t >= p.start + 1e-9
        commanded = float(np.abs(command[after][:, mask]).max())
        leaked = float(np.abs(delivered[after][:, mask]).max())
        return leaked == 0.0 and commanded >= CUT_COMMAND_MIN, commanded
    if p.name == "reach":
        extra = centroid_lag(result, p.start) - centroid_lag(control, p.start)
        return extra >= REACH_EXTRA_LAG_MIN, extra
    raise ValueError(f"unknown perturbation {p.name!r}")


def centroid_lag(result, start: float) -> float:
    """The largest distance (m) by which the fingertips' centroid fails to
    follow the intended frame's motion (eq. (4)) from ``start`` on: both
    displacements from their values at ``start``, world frame."""
    t, x = result.logs["hand_state"]
    key = "X_WO_desired" if "X_WO_desired" in result.logs else "mapped_X_WO"
    _, desired = result.logs[key]
    built = result.built
    plant, spec = built.plant, built.spec
    context = plant.CreateDefaultContext()
    tips = kinematics.FingertipKinematics(plant, spec, built.hand_instance)
    after = np.flatnonzero(t >= start)
    centroids = np.empty((after.size, 3))
    for row, k in enumerate(after):
        plant.SetPositionsAndVelocities(context, built.hand_instance, x[k])
        centroids[row] = tips.positions(context).mean(axis=0)
    moved = centroids - centroids[0]
    intended = desired[after, :3] - desired[after[0], :3]
    return float(np.linalg.norm(moved - intended, axis=1).max())
