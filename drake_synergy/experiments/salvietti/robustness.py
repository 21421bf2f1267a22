"""Paper 1's thesis measured its way (Salvietti et al. §I, §IV): does the
s-IPC keep a grasp when a controlled finger loses contact, where the
joint-space mapping of eq. (5) does not?

Every rule here was fixed before any comparison was run:

* The task: ``sipc_ball_hold_and_swing`` and its joint-mapping twin (the
  ball grasped by synergy 1, released at 1.5 s, one swing of synergy 2 from
  2.0 s to 3.5 s, end at 4.0 s).
* The variants: the trials' object size, start offset, friction and sensor
  noise (trials.draw_variant), the same for both controllers and for every
  perturbation of one index.
* The perturbations (perturbations.PERTURBATIONS), struck at a time drawn
  in perturbations.PERTURBATION_START, on a finger drawn among all but the thumb; each
  trial records the evidence that its perturbation acted (``evidence``).
* The grip levels (GRIP_LEVELS): the s-IPC's grip from the synergy through
  eq. (11) at the scenario's alpha, and a firmer one at a larger alpha. The
  joint mapping's grip is matched to the s-IPC's in every variant by its
  contact preload (``match_grip``), measured over GRIP_WINDOW, before any
  perturbation.
* "Held" is the trials' a-priori criterion (metrics.held_verdict); "kept"
  drops its trajectory clause: at the end at least 3 fingers touch the
  object with a grip of at least 2 m g / mu (grasp maintenance, which the
  paper ranks above the accuracy of the trajectories).
* The verdict is the trials' rule: medians of the paired deviations apart by
  >= trials.CLAIM_RATIO and a Wilcoxon signed-rank p < trials.CLAIM_P.
"""

from __future__ import annotations

import copy
import dataclasses
import functools

import numpy as np

from drake_synergy.experiments import trial_runner
from drake_synergy.experiments.salvietti import metrics as run_metrics
from drake_synergy.experiments.salvietti import runs, scenarios, trials
from drake_synergy.experiments.salvietti.perturbations import (
    PERTURBATIONS,
    Perturbation,
    centroid_lag,
    draw_perturbation,
    evidence,
    perturbed,
)
from drake_synergy.experiments.salvietti.scenarios import scenario_hand

TASK = "sipc_ball_hold_and_swing"
BASELINE = "joint_mapping_ball_hold_and_swing"
# Eq. (11)'s alpha of each grip level: the scenario's own (the synergy's
# grip, ~2 N on the nominal ball), and three times it (~4.5 N, twice the
# grip).
GRIP_LEVELS = {"synergy": 0.2, "firm": 0.6}
# The grip before any perturbation: the mean total normal force over this
# window (s), after the release has settled and before the swing.
GRIP_WINDOW = (1.7, 2.0)
# The joint mapping's grip is matched in every variant to within this
# fraction (match_grip): the contact preloads (rad) of MATCH_GRID, then at
# most MATCH_REFINEMENTS runs between two of them.
MATCH_TOLERANCE = 0.05
MATCH_GRID = tuple(float(p) for p in np.round(np.arange(-0.30, 0.051, 0.05), 3))
MATCH_REFINEMENTS = 5


def grip_before(logs) -> float:
    """The total normal force of the fingers on the object (N), mean over
    GRIP_WINDOW."""
    t, normal = logs["finger_normal_forces"]
    window = (t >= GRIP_WINDOW[0]) & (t < GRIP_WINDOW[1])
    return float(normal[window].sum(axis=1).mean())


def _summary(p: Perturbation, result, control, passivity=None) -> dict:
    m = result.metrics
    acted, figure = evidence(p, result, control)
    kept = (
        m["fingers_in_contact"] >= run_metrics.MIN_FINGERS_IN_CONTACT
        and m["grip_force_n"] >= m["min_grip_force_n"]
        and m["nan_count"] == 0
    )
    return {
        "grip_before_n": grip_before(result.logs),
        "acted": acted,
        "evidence": figure,
        "held": bool(m["object_held"]),
        "kept": bool(kept),
        "max_deviation_m": m["max_deviation_m"],
        "max_contact_force_n": m["max_contact_force_n"],
        "grip_end_n": m["grip_force_n"],
        "fingers_in_contact": m["fingers_in_contact"],
        "passivity_violations": passivity,
        # How far the hand fell behind the intended motion from the
        # perturbation's start (the reach evidence, for every run).
        "centroid_lag_m": centroid_lag(result, p.start),
    }


def match_grip(baseline: scenarios.Scenario, target: float) -> dict:
    """The joint mapping's contact preload (rad, on every flexion joint past
    the contact offsets) whose grip over GRIP_WINDOW is ``target``.

    The rule: the grip at every preload of MATCH_GRID; then, between the
    first two neighbouring grid preloads whose grips bracket the target
    with the upper one holding the ball (>= 3 fingers touch it over the
    window), at most MATCH_REFINEMENTS runs of regula falsi (bisection where
    the lower end drops the ball); the result is the preload whose grip is
    closest to the target among those that hold. The grip does not grow smoothly with
    the preload: at some preloads the squeeze pushes the ball out of the
    hand before the release (zero grip), hence the grid. Runs truncated at
    GRIP_WINDOW's end. Returns {preload, grip, runs, matched (within
    MATCH_TOLERANCE)}.
    """
    short = copy.deepcopy(baseline)
    short.duration = GRIP_WINDOW[1]
    evaluations = []  # (preload, grip, holds)

    def evaluate(preload: float):
        short.controller.contact_preload = float(preload)
        logs = runs.run_scenario(short, name="match_grip").logs
        t, normal = logs["finger_normal_forces"]
        window = (t >= GRIP_WINDOW[0]) & (t < GRIP_WINDOW[1])
        touching = normal[window].mean(axis=0) > run_metrics.CONTACT_THRESHOLD_N
        holds = int(touching.sum()) >= run_metrics.MIN_FINGERS_IN_CONTACT
        evaluations.append((float(preload), grip_before(logs), holds))
        return evaluations[-1]

    grid = [evaluate(p) for p in MATCH_GRID]
    # The bracket of the least squeeze: a grid step from below the target
    # (held or not) to a preload that holds at or above it.
    pairs = [
        (lo, hi)
        for lo, hi in zip(grid, grid[1:], strict=False)
        if hi[2] and lo[1] < target <= hi[1]
    ]
    if pairs:
        lo, hi = pairs[0]
        for _ in range(MATCH_REFINEMENTS):
            if abs(hi[1] - target) <= MATCH_TOLERANCE * target:
                break
            if lo[2] and hi[1] != lo[1]:  # both hold: regula falsi
                c = lo[0] + (target - lo[1]) * (hi[0] - lo[0]) / (hi[1] - lo[1])
            else:  # the low end drops the ball: bisect
                c = 0.5 * (lo[0] + hi[0])
            found = evaluate(c)
            if found[2] and found[1] >= target:
                hi = found
            else:
                lo = found
                if found[2] and abs(found[1] - target) <= MATCH_TOLERANCE * target:
                    break
    holding = [e for e in evaluations if e[2]] or evaluations
    preload, grip, _ = min(holding, key=lambda e: abs(e[1] - target))
    return {
        "preload": preload,
        "grip": float(grip),
        "runs": len(evaluations),
        "matched": bool(abs(grip - target) <= MATCH_TOLERANCE * target),
    }


def run_variant(
    seed: int, index: int, level: str, perturbations=PERTURBATIONS, n: int = 1
) -> dict:
    """One variant (``index`` within the grip level) of every perturbation,
    for both controllers: a picklable job. The s-IPC runs first; its grip
    (the same in every perturbation's run: they differ only from the
    perturbation's start on) is the target the joint mapping's preload is
    matched to."""
    from drake_synergy.experiments.salvietti import energy_balance

    task = scenarios.load_scenario(TASK)
    task.controller.alpha = GRIP_LEVELS[level]
    baseline = scenarios.load_scenario(BASELINE)
    variant = trials.draw_variant(task, seed, index)
    task = trials.apply_variant(task, variant)
    baseline = trials.apply_variant(baseline, variant)
    spec = scenario_hand(task)
    drawn = {
        name: draw_perturbation(spec, name, seed, index)
        for name in ("none", *perturbations)
    }
    record = {
        "index": _flat_index(level, index, n),
        "grip_level": level,
        "variant": dataclasses.asdict(variant),
        "perturbations": {},
    }
    # The unperturbed run of each controller comes first: the control of
    # every perturbation's evidence (and a row of its own when asked for).
    names = ["none", *(name for name in perturbations if name != "none")]
    sipc, control = {}, None
    for name in names:
        p = drawn[name]
        result = runs.run_scenario(perturbed(task, p), name=TASK, record_energy=True)
        control = result if name == "none" else control
        balance = energy_balance.run_energy_balance(result)
        energy = {
            "closed_loop": balance.closed_loop_violations,
            "controller": balance.controller_violations,
            "steps": balance.steps,
        }
        sipc[name] = _summary(p, result, control, energy)
    # The s-IPC's grip over GRIP_WINDOW is the same in every perturbation's
    # run (they differ only from the perturbation's start on).
    target = sipc["none"]["grip_before_n"]
    match = match_grip(baseline, target)
    baseline.controller.contact_preload = match["preload"]
    for name in names:
        p = drawn[name]
        result = runs.run_scenario(perturbed(baseline, p), name=BASELINE)
        control = result if name == "none" else control
        if name in perturbations:
            record["perturbations"][name] = {
                "perturbation": dataclasses.asdict(p),
                "sipc": sipc[name],
                "jm": _summary(p, result, control),
            }
    record["match"] = match
    return record


def _flat_index(level: str, index: int, n: int) -> int:
    return list(GRIP_LEVELS).index(level) * n + index


def _row(name: str, level: str, pairs: list[dict]) -> dict:
    from scipy.stats import wilcoxon

    s = [p["sipc"] for p in pairs]
    j = [p["jm"] for p in pairs]
    ds = np.array([t["max_deviation_m"] for t in s])
    dj = np.array([t["max_deviation_m"] for t in j])
    p_value = 1.0 if np.allclose(ds, dj) else float(wilcoxon(ds, dj).pvalue)
    ms, mj = float(np.median(ds)), float(np.median(dj))
    verdict = "no difference shown"
    if p_value < trials.CLAIM_P and mj >= trials.CLAIM_RATIO * ms:
        verdict = "s-IPC better"
    elif p_value < trials.CLAIM_P and ms >= trials.CLAIM_RATIO * mj:
        verdict = "joint mapping better"
    acted = [t["acted"] for t in s + j if t["acted"] is not None]
    checked = [t["passivity_violations"] for t in s if t["passivity_violations"]]
    return {
        "perturbation": name,
        "grip_level": level,
        "n": len(pairs),
        "sipc_grip_n": float(np.median([t["grip_before_n"] for t in s])),
        "jm_grip_n": float(np.median([t["grip_before_n"] for t in j])),
        "perturbation_acted": float(np.mean(acted)) if acted else None,
        "sipc_held": float(np.mean([t["held"] for t in s])),
        "jm_held": float(np.mean([t["held"] for t in j])),
        "sipc_kept": float(np.mean([t["kept"] for t in s])),
        "jm_kept": float(np.mean([t["kept"] for t in j])),
        "sipc_median_deviation_m": ms,
        "jm_median_deviation_m": mj,
        "sipc_max_contact_force_n": float(max(t["max_contact_force_n"] for t in s)),
        "jm_max_contact_force_n": float(max(t["max_contact_force_n"] for t in j)),
        "p_value": p_value,
        "verdict": verdict,
        # s-IPC trials whose own run breaks an energy balance
        # (energy_balance.run_energy_balance): either, the closed loop's, the
        # controller's.
        "passivity_violations": int(
            sum(v["closed_loop"] + v["controller"] > 0 for v in checked)
        ),
        "passivity_closed_loop_violations": int(
            sum(v["closed_loop"] > 0 for v in checked)
        ),
        "passivity_controller_violations": int(
            sum(v["controller"] > 0 for v in checked)
        ),
        "passivity_checked": len(checked),
    }


def summarize(records: list[dict], perturbations, n: int, seed: int) -> dict:
    rows = []
    for level in GRIP_LEVELS:
        mine = sorted(
            (r for r in records if r["grip_level"] == level), key=lambda r: r["index"]
        )
        for name in perturbations:
            rows.append(_row(name, level, [r["perturbations"][name] for r in mine]))
    matches = [r["match"] for r in records]
    return {
        "task": TASK,
        "baseline": BASELINE,
        "n": n,
        "seed": seed,
        "grip_levels": dict(GRIP_LEVELS),
        "grips_matched": float(np.mean([m["matched"] for m in matches])),
        "rows": rows,
        "trials": sorted(records, key=lambda r: r["index"]),
    }


def run_robustness(
    n: int = 20,
    seed: int = 0,
    *,
    perturbations=PERTURBATIONS,
    workers: int = 1,
    scheduler: str | None = None,
    out: str | None = None,
    quiet: bool = True,
) -> dict:
    """The table: for every grip level, n variants of every perturbation,
    paired across the two controllers; the trials' runner (``out`` resumes,
    lost workers rerun their jobs, a progress bar unless ``quiet``)."""
    perturbations = tuple(perturbations)
    for name in perturbations:
        if name not in PERTURBATIONS:
            raise ValueError(
                f"--perturbations: unknown {name!r}; the perturbations are: "
                + ", ".join(PERTURBATIONS)
            )
    if n < 1:
        raise ValueError(f"--trials must be >= 1, got {n}")
    if scheduler is not None:
        trial_runner.probe_scheduler(scheduler)
    jobs = {
        _flat_index(level, i, n): (level, i) for level in GRIP_LEVELS for i in range(n)
    }
    done: dict[int, dict] = {}
    log = None
    if out is not None:
        key = {
            "command": "robustness",
            "seed": seed,
            "n": n,
            "perturbations": list(perturbations),
        }
        log = trial_runner.TrialLog(out, key)
        done = {i: t for i, t in log.load().items() if i in jobs}
    todo = [i for i in jobs if i not in done]
    job = functools.partial(_job, seed, n, perturbations)
    trial_runner.run_logged(
        job,
        todo,
        done,
        total=len(jobs),
        log=log,
        workers=workers,
        scheduler=scheduler,
        quiet=quiet,
    )
    return summarize(list(done.values()), perturbations, n, seed)


def _job(seed: int, n: int, perturbations, flat: int) -> dict:
    level = list(GRIP_LEVELS)[flat // n]
    return run_variant(seed, flat % n, level, perturbations, n)
