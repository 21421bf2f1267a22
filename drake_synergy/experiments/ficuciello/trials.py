"""Table II over perturbed trials, in parallel, and its statistics.

Trial 0 is the nominal grasp. Every other trial perturbs the object's
position by U(±2 mm) per palm axis, its size by U(0.95, 1.05) and its
friction to U(0.7, 1.0), drawn from ``numpy.random.default_rng([seed,
trial])``: both laws see the same perturbations, and the rows depend on
(seed, trial) only, whatever the number of workers. Jobs run through
experiments.parallel (local processes or a Dask cluster).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from drake_synergy import replay
from drake_synergy.experiments import parallel
from drake_synergy.experiments.ficuciello import (
    grasp_run,
    grasp_setup,
    placement,
    scenarios,
    v_trace,
)

OFFSET_RANGE = 0.002  # m, each palm axis
SCALE_RANGE = (0.95, 1.05)
FRICTION_RANGE = (0.7, 1.0)
# Where a replay's camera looks from, in the palm frame: the thumb side,
# towards the fingertips, from the flexion side (below a palm facing down).
CAMERA_DIRECTION_P = (1.0, 0.45, 0.7)
# Fig. 12: the cylinder grasp's pre-shape on four objects of different shape
# and size: the can of the scenario (R 22.9 mm, the library size), a can
# 15 % wider, a square box and a ball of the library size's half-width and
# radius. (label, object name, scale, rpy_deg.)
ONE_PRESHAPE_SCENARIO = "cylinder_five_finger"
ONE_PRESHAPE_OBJECTS = (
    ("can R22.9", "cylinder", 0.7645),
    ("can R26.4", "cylinder", 0.8792),
    ("box 45.9 mm", "box", 0.9172),
    ("ball R22.9", "ball", 0.6552),
)


@dataclasses.dataclass(frozen=True)
class Perturbation:
    """One trial's perturbation of the object (trial 0: none)."""

    trial: int
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: float = 1.0
    # 0: the object model's own friction.
    friction: float = 0.0


def draw_perturbation(seed: int, trial: int) -> Perturbation:
    if trial == 0:
        return Perturbation(0)
    rng = np.random.default_rng([seed, trial])
    offset = tuple(float(v) for v in rng.uniform(-OFFSET_RANGE, OFFSET_RANGE, 3))
    scale = float(rng.uniform(*SCALE_RANGE))
    friction = float(rng.uniform(*FRICTION_RANGE))
    return Perturbation(trial, offset, scale, friction)


def perturbed_scenario(
    name: str, law: str, perturbation: Perturbation, path=None, overrides=()
):
    """The scenario ``name`` (of the file ``path``, default the shipped one)
    under ``law`` with the ``key=value`` overrides and then the perturbation
    applied (on top of an overridden object), validated.

    The stand stays where the nominal grasp puts it (§V: the objects are
    "always disposed in the same position"): the pre-shape and the stand
    pose are those of the unperturbed object, and the perturbation moves
    and resizes the object from there."""
    scenario = scenarios.load_grasp_scenario(name, law, path=path, overrides=overrides)
    setup = grasp_setup.grasp_setup(scenario)
    entry = placement.preshape_for(setup)
    scenario.preshape_task = scenario.preshape_task or entry.task
    obj = scenario.object
    if not obj.position_in_palm:
        pose = placement.stand_pose(setup, entry)
        obj.position_in_palm = [float(v) for v in pose.p_PO]
        obj.rpy_deg = placement.rpy_deg(pose.R_PO)
    scenario.object.position_offset = list(perturbation.offset)
    scenario.object.scale *= perturbation.scale
    scenario.object.friction = perturbation.friction
    scenarios.validate(scenario)
    return scenario


def _camera_on_contacts(meshcat, scenario, result) -> None:
    """Frames the final contacts and the object's centre."""
    X_WP = scenario.X_WP.GetDeterministicValue()
    p_PO = np.asarray(result.metrics["stand_position_in_palm_m"])
    points = [p_PO] + [c.point for c in result.contacts]
    world = np.array([X_WP @ np.asarray(p) for p in points])
    direction = X_WP.rotation() @ np.asarray(CAMERA_DIRECTION_P)
    replay.set_camera_to_fit(meshcat, world, direction=direction)


def run_job(
    name: str,
    law: str,
    seed: int,
    trial: int,
    record: bool = False,
    path=None,
    overrides=(),
):
    """One run (a picklable job): {"row": the JSON row, and with ``record``
    "sigma", "frozen" (t, values) logs and "html" (the replay, camera on
    the contacts)}."""
    perturbation = draw_perturbation(seed, trial)
    scenario = perturbed_scenario(name, law, perturbation, path, overrides)
    meshcat = replay.make_meshcat() if record else None
    result = grasp_run.run_grasp(scenario, meshcat)
    row = dict(
        result.metrics,
        scenario=name,
        trial=trial,
        seed=seed,
        perturbation=dataclasses.asdict(perturbation),
        wall_time_s=result.wall_time_s,
    )
    out = {"row": row}
    if record:
        _camera_on_contacts(meshcat, scenario, result)
        out["html"] = meshcat.StaticHtml()
        out["sigma"] = result.logs["sigma"]
        out["frozen"] = result.logs["frozen"]
        out["v"] = v_trace.v_traces(scenario, result.start, result.logs)
    return out


def run_table2(
    names,
    laws,
    trials: int,
    seed: int,
    *,
    workers=1,
    scheduler=None,
    record=False,
    path=None,
    progress="table2",
    overrides=(),
):
    """Every (grasp, trial, law) run of the scenarios ``names`` (of the file
    ``path``, default the shipped one; with the ``key=value`` ``overrides``
    applied to each); returns the jobs' outputs in that order (record:
    trial 0's runs also carry their logs and replays); ``progress`` labels a
    bar on stderr (None: no bar)."""
    overrides = tuple(overrides)
    jobs = [
        (name, law, seed, trial, record and trial == 0, path, overrides)
        for name in names
        for trial in range(trials)
        for law in laws
    ]
    return parallel.map_jobs(
        run_job,
        *zip(*jobs, strict=True),
        workers=workers,
        scheduler=scheduler,
        progress=progress,
    )


def _quartiles(values):
    values = [v for v in values if v is not None and np.isfinite(v)]
    if not values:
        return None
    q = np.percentile(values, [25, 50, 75])
    return {"median": float(q[1]), "q25": float(q[0]), "q75": float(q[2])}


def _ratios(pairs, key) -> list[float]:
    """V*(centroid) / V*(gradient) of ``key`` per pair where both are > 0."""
    return [
        a[key] / b[key]
        for a, b in pairs
        if a.get(key) is not None
        and b.get(key) is not None
        and a[key] > 0
        and b[key] > 0
        and np.isfinite(a[key] / b[key])
    ]


def summarize(rows: list[dict]) -> list[dict]:
    """Per grasp: per law the median and IQR of V*, held and all-employed-
    in-contact counts, release rules; the paired ratio V*(centroid) /
    V*(centroid_quality) (median, IQR); the paired win rates of the tripod
    area (larger with the gradient) and the bipodal line distance (smaller)."""
    summary = []
    for name in dict.fromkeys(r["scenario"] for r in rows):
        mine = [r for r in rows if r["scenario"] == name]
        entry = {"scenario": name, "grasp": mine[0]["grasp"], "laws": {}}
        for law in dict.fromkeys(r["law"] for r in mine):
            group = [r for r in mine if r["law"] == law]
            rules = {}
            for r in group:
                rules[r["release_rule"]] = rules.get(r["release_rule"], 0) + 1
            entry["laws"][law] = {
                "n": len(group),
                "v_star": _quartiles([r["v_star"] for r in group]),
                "held": sum(r["held"] for r in group),
                "all_employed_in_contact": sum(
                    set(r["employed_in_contact"]) == set(r["employed"]) for r in group
                ),
                "all_employed_in_contact_at_release": sum(
                    set(r.get("employed_in_contact_at_release", ()))
                    == set(r["employed"])
                    for r in group
                ),
                "all_employed_touching": sum(
                    r.get("fingers_touching_employed") == len(r["employed"])
                    for r in group
                ),
                "employed_touching": _quartiles(
                    [r.get("fingers_touching_employed") for r in group]
                ),
                "v_star_touching": _quartiles(
                    [r.get("v_star_touching") for r in group]
                ),
                "v_star_contacts": _quartiles(
                    [r.get("v_star_contacts") for r in group]
                ),
                "feasible": sum(r["branch"] == "feasible" for r in group),
                "release_rules": rules,
                "closing_displacement_mm_max": max(
                    r["closing_displacement_mm"] for r in group
                ),
            }
        by_trial = {}
        for r in mine:
            by_trial.setdefault(r["trial"], {})[r["law"]] = r
        pairs = [
            (p["centroid"], p["centroid_quality"])
            for p in by_trial.values()
            if "centroid" in p and "centroid_quality" in p
        ]
        entry["ratio"] = _quartiles(_ratios(pairs, "v_star"))
        entry["pairs"] = len(pairs)
        # The same comparison under the other measures: the paired ratio
        # and how many pairs the gradient law wins (its V* lower), over the
        # pairs where both laws have the measure.
        entry["measures"] = {}
        for key in ("v_star", "v_star_touching", "v_star_contacts"):
            ratios = _ratios(pairs, key)
            entry["measures"][key] = {
                "ratio": _quartiles(ratios),
                "gradient_wins": sum(r > 1.0 for r in ratios),
                "pairs": len(ratios),
            }
        entry["held_pairs"] = {
            "gradient_only": sum(b["held"] and not a["held"] for a, b in pairs),
            "centroid_only": sum(a["held"] and not b["held"] for a, b in pairs),
            "both": sum(a["held"] and b["held"] for a, b in pairs),
        }
        bounds = [r.get("v_star_bound_subspace") for r in mine]
        bounds = [b for b in bounds if b is not None]
        entry["v_star_bound_subspace"] = bounds[0] if bounds else None
        for key, better in (
            ("area_mm2", np.greater),
            ("line_distance_mm", np.less),
            ("pinch_offset_mm", np.less),
        ):
            valued = [
                (a[key], b[key])
                for a, b in pairs
                if a.get(key) is not None and b.get(key) is not None
            ]
            if valued:
                # Over the pairs where both laws have the measure.
                entry[f"{key}_gradient_wins"] = int(
                    sum(bool(better(b, a)) for a, b in valued)
                )
                entry[f"{key}_pairs"] = len(valued)
        summary.append(entry)
    return summary


def run_one_preshape_job(label, name, scale, law, overrides=()):
    """One Fig. 12 run (a picklable job): the cylinder pre-shape on an
    object (the ``key=value`` overrides applied first); returns the row."""
    scenario = scenarios.load_grasp_scenario(
        ONE_PRESHAPE_SCENARIO, law, overrides=overrides
    )
    task = placement.preshape_for(grasp_setup.grasp_setup(scenario)).task
    scenario.preshape_task = task
    scenario.object.name, scenario.object.scale = name, scale
    scenarios.validate(scenario)
    result = grasp_run.run_grasp(scenario)
    m = result.metrics
    return {"object": label, "law": law, "preshape": task, **m}
