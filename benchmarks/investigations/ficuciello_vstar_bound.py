"""A reachable bound of Table II's V* per grasp: the best SynGrasp-style V*
the hand reaches with the object at its placed pose, over the 3-synergy
subspace and over all 9 motors, by a stated multistart. Quoted by
benchmarks/ficuciello_table2_results.md (each law's median against it).

Objective: V*(m) exactly as syngrasp_measure's "v_star" (w = 0; one
contact per employed finger at its closest point; S = S_m S_s;
GraspQualityModel(); max_iter 200), the object by placement.object_model at
grasp_start's p_PO. Constraint, every employed finger touching: its gap in
[gap_min, GAP_MAX_MM = +0.5 mm] (the table's touching rule), gap_min =
max(GAP_MIN_MM = -2.5 mm, -0.8 h), h the object's centre-to-surface distance
(lateral plate: h 1.15 mm, gap_min -0.92 mm; deeper than h a finger nears
the far face and the model's normal flips). -2.5, not -1 mm: the simulated
final grasps' touching fingers reach -2.33 mm (`table2 --trials 10 --seed
1`: 237 touching fingers' model gaps in [-2.33, 0.00] mm, 110 below -1).

Two searches per grasp: (a) m = clip(S_s sigma + m_bar, lower, upper) over
sigma in R^3; (b) m in the 9-motor box. RNG default_rng([seed, index in
scenario_names()]), seed 0; N starts per search (default STARTS): start 0
the pre-shape (entry.sigma, its clipped motors); (a) sigma + N(0, 0.5^2)
per coordinate; (b) start 1 the subspace search's best motors (its least
violating if none is feasible), others m_pre + lambda (u - m_pre), u ~ U(box),
lambda ~ U(0, 1). From each: scipy SLSQP on log10 V* with the gap band as
constraints (box bounds in (b)), then Nelder-Mead from its end on log10 V* +
10 (v + v^2), v the summed violation (mm) of the band shrunk by 0.05 mm
(settings below). Bound: the best V* among starts and ends whose gaps are in
the band, re-checked by syngrasp_measure; None if none is. The pre-shape and
(b)'s start 1 being candidates, bound <= V*(pre-shape) when the pre-shape is
in the band and bound(9 motors) <= bound(subspace). Measured: 96 starts,
all five grasps in 163-239 s on the shared 2-core machine.

    python benchmarks/investigations/ficuciello_vstar_bound.py [scenario ...]
        [--starts N] [--seed S] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

import numpy as np
from scipy.optimize import minimize

from drake_synergy.experiments.ficuciello import grasp_plant, placement, scenarios
from drake_synergy.experiments.ficuciello.grasp_setup import grasp_setup
from drake_synergy.experiments.ficuciello.syngrasp_measure import syngrasp_measure
from drake_synergy.s5fh import object_quality
from drake_synergy.s5fh.grasp_quality import GraspQualityModel
from drake_synergy.s5fh.synergy_clik import S5fhKinematics

STARTS = 96
GAP_MIN_MM, GAP_MAX_MM = -2.5, 0.5
DEPTH_FRACTION = 0.8  # gap_min >= -DEPTH_FRACTION h
PENALTY = 10.0  # log10 units per mm (L1) and per mm^2 of gap violation
PENALTY_MARGIN_MM = 0.05
SIGMA_SPREAD = 0.5  # rad
MIX = 1.0  # motor starts: m_pre + lambda (u - m_pre), lambda ~ U(0, MIX)
SLSQP = {"maxiter": 100, "ftol": 1e-6, "eps": 1e-5}
NELDER_MEAD = {"xatol": 1e-4, "fatol": 1e-4}
SIMPLEX_STEP = {"subspace": 0.1, "motors": 0.05}  # rad
MAXFEV = {"subspace": 400, "motors": 800}
QP_MAX_ITER = 200  # syngrasp_measure's default


class Grasp:
    """One scenario's objective: log10 V* and the gaps (mm) at motors m."""

    def __init__(self, name, kinematics, contact_model, model):
        self.scenario = scenarios.load_grasp_scenario(name)
        self.start = s = grasp_plant.grasp_start(self.scenario)
        self.obj = obj = placement.object_model(
            grasp_setup(self.scenario).object, s.p_PO
        )
        self.fingers = np.flatnonzero(np.asarray(s.employed, dtype=bool))
        self.S = kinematics.S_m @ np.asarray(s.S_s, dtype=float)
        self.k, self.contact_model, self.model = kinematics, contact_model, model
        self.sigma0 = np.asarray(s.entry.sigma, dtype=float)
        self.m0 = placement.preshape_motors(s.entry, s.S_s, s.m_bar)
        size = np.asarray(obj.size)  # h: centre to surface
        h = size[0] if obj.shape == "sphere" else min(size[0], *size[1:] / 2)
        h = min(size) / 2 if obj.shape == "box" else h
        self.gap_min = max(GAP_MIN_MM, -DEPTH_FRACTION * 1e3 * h)
        self._cache = {}

    def motors(self, sigma):
        m = self.start.S_s @ sigma + self.start.m_bar
        return np.clip(m, self.k.lower, self.k.upper)

    def evaluate(self, m):
        """(log10 V*, gaps mm), cached: SLSQP asks twice per point."""
        key = m.tobytes()
        if key not in self._cache:
            if len(self._cache) > 256:
                self._cache.clear()
            contacts = self.contact_model.contacts(m, self.obj, self.fingers)
            v = object_quality.grasp_quality(contacts, self.obj.p_PO, self.S,
                np.zeros(6), self.model, max_iter=QP_MAX_ITER).v_star  # fmt: skip
            log_v = math.log10(v) if v > 0 and math.isfinite(v) else 20.0
            self._cache[key] = log_v, 1e3 * np.array([c.distance for c in contacts])
        return self._cache[key]

    def violation(self, gaps_mm, margin=0.0):
        """Summed distance (mm) of the gaps outside the band shrunk by margin."""
        low = np.maximum(self.gap_min + margin - gaps_mm, 0.0)
        return float(np.sum(low + np.maximum(gaps_mm - (GAP_MAX_MM - margin), 0.0)))

    def penalised(self, m):
        log_v, gaps = self.evaluate(m)
        v = self.violation(gaps, PENALTY_MARGIN_MM)
        return log_v + PENALTY * (v + v * v)

    def band(self, m):
        gaps = self.evaluate(m)[1]
        return np.concatenate([gaps - self.gap_min, GAP_MAX_MM - gaps])

    def measure(self, m) -> dict:
        """syngrasp_measure's V*, gaps and branch at m, and the violation."""
        s, kind = self.start, self.scenario.grasp_type
        r = syngrasp_measure(m, self.obj, s.employed, s.S_s, kind, max_iter=QP_MAX_ITER)
        gaps = r["contact_gaps_mm"]
        v = self.violation(np.array(list(gaps.values())))
        return {"v_star": r["v_star"], "gaps_mm": gaps, "branch": r["branch"],
                "violation_mm": v}  # fmt: skip


def simplex(x0, step, upper=None):
    d = step * np.eye(len(x0))
    if upper is not None:
        d[x0 + step > upper] *= -1.0  # row i moves coordinate i only
    return np.vstack([x0, x0 + d])


def search(grasp, kind, starts) -> dict:
    """One multistart; ``starts`` (x), sigma in the subspace, m otherwise."""
    lo, hi = grasp.k.lower, grasp.k.upper
    if kind == "subspace":
        to_m, bounds, hi = grasp.motors, None, None
    else:
        to_m, bounds = (lambda x: np.clip(x, lo, hi)), list(zip(lo, hi, strict=True))
    band = {"type": "ineq", "fun": lambda x: grasp.band(to_m(x))}
    nm = NELDER_MEAD | {"maxfev": MAXFEV[kind]}
    t0, candidates, feasible_starts, nfev = time.perf_counter(), [], 0, 0
    for i, x0 in enumerate(starts):
        r1 = minimize(lambda x: grasp.evaluate(to_m(x))[0], x0, method="SLSQP",
                      bounds=bounds, constraints=[band], options=SLSQP)  # fmt: skip
        x1 = to_m(r1.x) if kind == "motors" else r1.x
        r2 = minimize(lambda x: grasp.penalised(to_m(x)), x1, method="Nelder-Mead",
            bounds=bounds, options=nm | {"initial_simplex": simplex(
                x1, SIMPLEX_STEP[kind], hi)})  # fmt: skip
        nfev += r1.nfev + r2.nfev
        feasible = False
        for x, stage in ((x0, "start"), (x1, "slsqp"), (r2.x, "nelder-mead")):
            rec = grasp.measure(to_m(x)) | {"x": x, "start": i, "stage": stage}
            ok = rec["violation_mm"] == 0.0
            feasible |= ok and stage != "start"
            candidates.append((not ok, rec["v_star" if ok else "violation_mm"], rec))
        feasible_starts += feasible
    bad, _, best = min(candidates, key=lambda c: c[:2])
    return {
        "v_star_bound": None if bad else best["v_star"],
        "best_start": best["start"], "best_stage": best["stage"],
        "x": best["x"].tolist(), "motors": to_m(best["x"]).tolist(),
        "gaps_mm": best["gaps_mm"], "branch": best["branch"],
        "feasible_starts": int(feasible_starts), "evaluations": int(nfev),
        "closest_violation_mm": best["violation_mm"], "closest_v_star": best["v_star"],
        "wall_time_s": time.perf_counter() - t0,
    }  # fmt: skip


def bound(grasp, n, rng) -> dict:
    noise = rng.normal(0.0, SIGMA_SPREAD, (n, 3))
    noise[0] = 0.0  # start 0: the pre-shape
    sub = search(grasp, "subspace", grasp.sigma0 + noise)
    lo, hi, m0 = grasp.k.lower, grasp.k.upper, grasp.m0
    ms = [m0, np.asarray(sub["motors"])] + [
        m0 + rng.uniform(0.0, MIX) * (rng.uniform(lo, hi) - m0) for _ in range(n - 2)
    ]
    mot = search(grasp, "motors", ms)
    pre = grasp.measure(m0)
    found = mot["v_star_bound"] is not None
    return {
        "v_star_preshape": pre["v_star"], "preshape_gaps_mm": pre["gaps_mm"],
        "preshape_branch": pre["branch"], "preshape_feasible": pre["violation_mm"] == 0,
        "v_star_bound_subspace": sub["v_star_bound"],
        "v_star_bound_motors": mot["v_star_bound"],
        "sigma": sub["x"] if sub["v_star_bound"] is not None else None,
        "motors": mot["motors"] if found else None, "gaps_mm": mot["gaps_mm"],
        "branch": mot["branch"], "feasible_starts": mot["feasible_starts"],
        "subspace": sub, "all_motors": mot,
    }  # fmt: skip


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, no usage
        self.exit(2, f"{self.prog}: error: {message}\n")


def _int_in(lo, hi):
    def parse(text):
        if not (text.lstrip("-").isdigit() and lo <= int(text) <= hi):
            raise argparse.ArgumentTypeError(f"must be in [{lo}, {hi}], got {text!r}")
        return int(text)

    return parse


def parse(argv=None):
    names = scenarios.scenario_names()
    p = _Parser(description=__doc__.splitlines()[0])
    p.add_argument("scenario", nargs="*", help=f"default: all of {names}")
    p.add_argument("--starts", type=_int_in(2, 1000), default=STARTS)
    p.add_argument("--seed", type=_int_in(0, 2**32 - 1), default=0)
    p.add_argument("--json", help="write the results to this file")
    a = p.parse_args(argv)
    for name in a.scenario:
        if name not in names:
            p.error(f"scenario must be one of {names}, got {name!r}")
    a.scenario = a.scenario or names
    return a


def main(argv=None) -> None:
    a = parse(argv)
    settings = {
        "starts_per_search": a.starts, "seed": a.seed,
        "rng": "default_rng([seed, index in scenario_names()])",
        "gap_range_mm": [GAP_MIN_MM, GAP_MAX_MM], "depth_fraction": DEPTH_FRACTION,
        "slsqp": SLSQP, "nelder_mead": NELDER_MEAD | {"maxfev": MAXFEV,
            "simplex_step_rad": SIMPLEX_STEP, "penalty_weight": PENALTY,
            "penalty_margin_mm": PENALTY_MARGIN_MM},
        "sigma_spread_rad": SIGMA_SPREAD, "motor_start_mix_max": MIX,
        "qp_max_iter": QP_MAX_ITER, "wrench": [0.0] * 6,
    }  # fmt: skip
    kinematics = S5fhKinematics()
    contact_model = object_quality.ObjectContactModel(kinematics)
    model, names = GraspQualityModel(), scenarios.scenario_names()
    t_all, grasps = time.perf_counter(), {}
    print(f"{a.starts} starts per search, seed {a.seed}; gaps in [gap min, "
          f"{GAP_MAX_MM}] mm")  # fmt: skip
    head = f"{'grasp':21s} {'gap min':>7s} {'V* pre-shape':>12s} {'bound S_s':>10s}"
    print(f"{head} {'bound 9 m':>10s} {'feasible':>8s} {'wall s':>7s}")
    fmt = lambda v: "-" if v is None else f"{v:.4g}"  # noqa: E731
    for name in a.scenario:
        t0 = time.perf_counter()
        rng = np.random.default_rng([a.seed, names.index(name)])
        grasp = Grasp(name, kinematics, contact_model, model)
        grasps[name] = r = bound(grasp, a.starts, rng)
        r["gap_min_mm"], r["wall_time_s"] = grasp.gap_min, time.perf_counter() - t0
        pre = fmt(r["v_star_preshape"]) + ("" if r["preshape_feasible"] else "*")
        feas = f"{r['subspace']['feasible_starts']}+{r['feasible_starts']}"
        sub, mot = fmt(r["v_star_bound_subspace"]), fmt(r["v_star_bound_motors"])
        print(f"{name:21s} {grasp.gap_min:7.2f} {pre:>12s} {sub:>10s} {mot:>10s} "
              f"{feas:>8s} {r['wall_time_s']:7.1f}")  # fmt: skip
    wall = time.perf_counter() - t_all
    print("* the pre-shape's gaps are outside the range")
    print(f"feasible: starts with an end in range, subspace+motors; {wall:.1f} s")
    if a.json:
        settings["wall_time_s"] = wall
        with open(a.json + ".tmp", "w") as f:
            json.dump({"settings": settings, "grasps": grasps}, f, indent=1)
        os.replace(a.json + ".tmp", a.json)


if __name__ == "__main__":
    main()
