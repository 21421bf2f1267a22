"""Randomized trials of a scenario: robustness under object, pose, friction,
sensor-noise and contact-loss variations.

Every trial's variant is drawn from ``numpy.random.default_rng([seed,
index])``, so the results depend on (seed, index) only: the same for any
number of workers, local processes or a Dask cluster. The runs stream,
resume and survive lost workers through `trial_runner`.
"""

from __future__ import annotations

import copy
import dataclasses
import functools

import numpy as np
from scipy.optimize import least_squares

from drake_synergy.experiments import trial_runner
from drake_synergy.experiments.salvietti import runs, scenarios
from drake_synergy.experiments.salvietti.energy_balance import run_energy_balance
from drake_synergy.experiments.salvietti.scenarios import Sipc, scenario_hand
from drake_synergy.hands import kinematics, models

# The ranges of the variants.
SCALE_RANGE = (0.8, 1.2)  # object size factor
OFFSET_RANGE = 0.005  # m, each axis, object start position
FRICTION_RANGE = (0.6, 1.2)
NOISE_RANGE = (0.0, 0.002)  # rad, joint position sensor noise std
LOSS_TIME_RANGE = (1.8, 2.5)  # s, for scenarios with a contact loss
# The claim "controller A beats controller B" needs both, fixed before any
# comparison was run: medians of the paired displacements apart by at least
# CLAIM_RATIO, and a Wilcoxon signed-rank p-value below CLAIM_P.
CLAIM_RATIO = 1.5
CLAIM_P = 0.01
# The experimenter's rule: start with every fingertip this far (m) from the
# object's surface, their centroid at the object centre.
START_GAP = 0.008


@dataclasses.dataclass
class Variant:
    index: int
    scale: float
    offset: list[float]
    friction: float
    noise_std: float
    loss_finger: str | None
    loss_time: float | None


def draw_variant(scenario: scenarios.Scenario, seed: int, index: int) -> Variant:
    rng = np.random.default_rng([seed, index])
    scale = float(rng.uniform(*SCALE_RANGE))
    offset = rng.uniform(-OFFSET_RANGE, OFFSET_RANGE, 3).tolist()
    friction = float(rng.uniform(*FRICTION_RANGE))
    noise = float(rng.uniform(*NOISE_RANGE))
    finger = time = None
    if scenario.contact_loss is not None:
        # Any finger but the thumb: without the opposing thumb no hand keeps
        # a ball between fingers that are all on one side of it.
        fingers = scenario_hand(scenario).fingers[1:]
        finger = str(fingers[int(rng.integers(len(fingers)))])
        time = float(rng.uniform(*LOSS_TIME_RANGE))
    return Variant(index, scale, offset, friction, noise, finger, time)


def opening_posture(spec, q_start, center_P, radius, gap=START_GAP) -> np.ndarray:
    """Independent joints near ``q_start`` with every fingertip ``gap`` from
    a sphere of ``radius`` at ``center_P`` (palm frame) and their centroid
    at its centre: where an experimenter puts the hand around the object."""
    from pydrake.multibody.plant import MultibodyPlant

    plant = MultibodyPlant(0.0)
    instance = models.add_hand(plant, spec)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    tips = kinematics.FingertipKinematics(plant, spec, instance)
    joints = [plant.GetJointByName(n, instance) for n in spec.independent_joint_names]
    lower = np.array([j.position_lower_limits()[0] for j in joints])
    upper = np.array([j.position_upper_limits()[0] for j in joints])

    def residual(q):
        kinematics.set_hand_positions(plant, context, spec, instance, q)
        p = tips.positions(context)
        distance = np.linalg.norm(p - center_P, axis=1) - (
            radius + spec.tip_radii + gap
        )
        return np.concatenate(
            [distance, 3 * (p.mean(axis=0) - center_P), 0.01 * (q - q_start)]
        )

    start = np.clip(q_start, lower, upper)
    return least_squares(residual, start, bounds=(lower, upper)).x


def apply_variant(scenario: scenarios.Scenario, variant: Variant) -> scenarios.Scenario:
    """A copy of ``scenario`` with the variant applied."""
    varied = copy.deepcopy(scenario)  # nothing shared with the base scenario
    varied.object.scale = scenario.object.scale * variant.scale
    varied.object.position_in_palm = list(
        np.asarray(scenario.object.position_in_palm) + variant.offset
    )
    varied.object.friction = variant.friction
    varied.joint_noise_std = variant.noise_std
    varied.noise_seed = variant.index
    if variant.loss_finger is not None:
        varied.contact_loss = scenarios.ContactLoss(
            finger=variant.loss_finger, time=variant.loss_time
        )
    spec = scenario_hand(scenario)
    if varied.object.name in ("ball", "small_sphere") and not spec.shipped:
        # A hand of your own: the generic grasp start for the varied ball,
        # offset by the variant (the rule the scenario itself started by).
        from drake_synergy.experiments.salvietti.grasp_start import grasp_start

        start = grasp_start(spec, scenarios.object_radius(varied))
        varied.initial_positions = start.q_independent.tolist()
        varied.object.position_in_palm = list(start.position_in_palm + variant.offset)
    elif varied.object.name in ("ball", "small_sphere") and scenario.initial_positions:
        from drake_synergy.hands.object_definitions import scaled_size

        (radius,) = scaled_size(varied.object.name, varied.object.scale)
        varied.initial_positions = opening_posture(
            spec,
            np.asarray(scenario.initial_positions),
            np.asarray(varied.object.position_in_palm),
            radius,
        ).tolist()
    scenarios.validate(varied)
    return varied


def run_trial(name: str, seed: int, index: int, overrides=()) -> dict:
    """One randomized trial of a named scenario (a picklable job);
    ``overrides`` are ``key=value`` assignments applied first."""
    scenario = scenarios.load_scenario(name)
    for assignment in overrides:
        scenarios.apply_override(scenario, assignment)
    variant = draw_variant(scenario, seed, index)
    varied = apply_variant(scenario, variant)
    is_sipc = isinstance(scenario.controller, Sipc)
    result = runs.run_scenario(varied, name=name, record_energy=is_sipc)
    passive = energy = None
    if is_sipc:
        # The energy balance of this trial's own run, at every plant step
        # (energy_balance.run_energy_balance): the closed loop's and the
        # controller's.
        balance = run_energy_balance(result)
        energy = {
            "closed_loop": balance.closed_loop_violations,
            "controller": balance.controller_violations,
            "steps": balance.steps,
        }
        passive = balance.violations == 0
    return {
        "index": index,
        "variant": dataclasses.asdict(variant),
        "held": result.metrics["object_held"],
        "max_displacement_m": result.metrics["max_object_displacement_m"],
        "max_deviation_m": result.metrics["max_deviation_m"],
        "grip_force_n": result.metrics["grip_force_n"],
        "fingers_in_contact": result.metrics["fingers_in_contact"],
        "nan_count": result.metrics["nan_count"],
        "passive": passive,
        "energy_violations": energy,
    }


def _violating(trials: list[dict], balance: str) -> int:
    energies = [t.get("energy_violations") for t in trials]
    return int(sum(e[balance] > 0 for e in energies if e is not None))


def summarize(name: str, n: int, seed: int, trials: list[dict]) -> dict:
    trials = sorted(trials, key=lambda t: t["index"])
    checked = [t["passive"] for t in trials if t["passive"] is not None]
    return {
        "scenario": name,
        "n": n,
        "seed": seed,
        "held_rate": float(np.mean([t["held"] for t in trials])),
        "max_displacement_m": [t["max_displacement_m"] for t in trials],
        # Trials whose own run breaks an energy balance
        # (energy_balance.run_energy_balance): either, the closed loop's, the
        # s-IPC's own at the joints.
        "passivity_violations": int(sum(not p for p in checked)),
        "passivity_closed_loop_violations": _violating(trials, "closed_loop"),
        "passivity_controller_violations": _violating(trials, "controller"),
        "passivity_checked": len(checked),
        "nan_count": int(sum(t["nan_count"] for t in trials)),
        "trials": trials,
    }


def run_trials(
    name: str,
    n: int,
    seed: int,
    workers: int = 1,
    scheduler: str | None = None,
    overrides: tuple[str, ...] = (),
    out: str | None = None,
    quiet: bool = True,
) -> dict:
    """Runs n trials locally (``workers`` processes) or on a Dask cluster
    (``scheduler`` address); ``overrides`` are ``key=value`` assignments.

    With ``out`` (a .jsonl file) every finished trial is appended as one
    line, and the trials already there for the same (name, seed, overrides)
    are not run again (resume). A worker that dies mid-trial costs only a
    re-run of its trials. The summary is the same whichever way the trials
    ran. ``quiet=False`` shows a progress bar with an ETA on a terminal's
    stderr.
    """
    if scheduler is not None:
        trial_runner.probe_scheduler(scheduler)  # a bad address fails fast
    scenario = scenarios.load_scenario(name)  # a bad name fails before any work
    for assignment in overrides:
        scenarios.apply_override(scenario, assignment)
    scenarios.validate(scenario)
    overrides = tuple(overrides)
    log = None
    done: dict[int, dict] = {}
    if out is not None:
        key = {"scenario": name, "seed": seed, "overrides": list(overrides)}
        log = trial_runner.TrialLog(out, key)
        done = {i: t for i, t in log.load().items() if i < n}
    todo = [index for index in range(n) if index not in done]
    job = functools.partial(run_trial, name, seed, overrides=overrides)
    trial_runner.run_logged(
        job,
        todo,
        done,
        total=n,
        log=log,
        workers=workers,
        scheduler=scheduler,
        quiet=quiet,
    )
    return summarize(name, n, seed, [done[index] for index in range(n)])


def compare_paired(
    name_a: str,
    name_b: str,
    n: int = 20,
    seed: int = 0,
    overrides_a: tuple[str, ...] = (),
    overrides_b: tuple[str, ...] = (),
    workers: int = 1,
) -> dict:
    """Paired trials of two scenarios over the same n variants (same seed and
    index, hence the same object, offset, friction, noise and contact loss):
    the median displacements and a Wilcoxon signed-rank test on the pairs.

    ``verdict`` is "a beats b" / "b beats a" only where the medians differ
    by >= CLAIM_RATIO and p < CLAIM_P, else "no difference shown"."""
    from scipy.stats import wilcoxon

    a = run_trials(name_a, n, seed, workers=workers, overrides=overrides_a)["trials"]
    b = run_trials(name_b, n, seed, workers=workers, overrides=overrides_b)["trials"]
    for ta, tb in zip(a, b, strict=True):
        if ta["variant"] != tb["variant"]:
            raise ValueError(
                f"trial {ta['index']}: the variants differ: "
                f"{ta['variant']} vs {tb['variant']}"
            )
    da = np.array([t["max_displacement_m"] for t in a])
    db = np.array([t["max_displacement_m"] for t in b])
    p = float(wilcoxon(da, db).pvalue)
    ma, mb = float(np.median(da)), float(np.median(db))
    verdict = "no difference shown"
    if p < CLAIM_P and mb >= CLAIM_RATIO * ma:
        verdict = "a beats b"
    elif p < CLAIM_P and ma >= CLAIM_RATIO * mb:
        verdict = "b beats a"
    return {
        "a": name_a,
        "b": name_b,
        "n": n,
        "seed": seed,
        "median_displacement_a_m": ma,
        "median_displacement_b_m": mb,
        "held_rate_a": float(np.mean([t["held"] for t in a])),
        "held_rate_b": float(np.mean([t["held"] for t in b])),
        "wilcoxon_p": p,
        "verdict": verdict,
        "trials_a": a,
        "trials_b": b,
    }
