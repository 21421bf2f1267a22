"""The α_q sweep of Table II (Ficuciello et al.'s gain "chosen
experimentally"), by a stated rule on one grasp.

Quoted by benchmarks/ficuciello_table2_results.md (α_q).

Rule: on the tripodal grasp (the grasp whose claim, a better finger
distribution, the gradient is meant to produce), trials 0..N-1 of seed 1
(experiments.ficuciello.trials perturbations), the gradient law with each
α_q of ALPHAS; among the values that keep every employed finger in
contact at the end of every trial, the one with the lowest median
SynGrasp-style V* (w = 0) is the one every grasp uses
(diagrams/s5fh.scenarios.yaml, clik.alpha_q).

Measured (N = 3, seed 1, the locked stand): α_q = -2.5 / -5 / -10 / -20 /
-40 mm gave median V* 0.421 / 0.374 / 0.271 / 0.255 / 0.227, every finger
in contact in 0 / 0 / 1 / 3 / 0 of 3 trials: -20 mm. (With the SAP weld
stand: 0.268 / 0.266 / 0.258 / 0.248 / 0.230, in contact 2 / 3 / 3 / 3 / 0:
-20 mm too.)

    python benchmarks/investigations/ficuciello_alpha_q_sweep.py [N] [workers]
"""

from __future__ import annotations

import sys

import numpy as np

from drake_synergy.experiments import parallel
from drake_synergy.experiments.ficuciello import grasp_run, trials

ALPHAS = (-0.0025, -0.005, -0.01, -0.02, -0.04)
GRASP = "tripodal"


def run(alpha_q: float, trial: int, seed: int = 1) -> dict:
    scenario = trials.perturbed_scenario(
        GRASP, "centroid_quality", trials.draw_perturbation(seed, trial)
    )
    scenario.clik.alpha_q = alpha_q
    m = grasp_run.run_grasp(scenario).metrics
    return {
        "alpha_q": alpha_q,
        "trial": trial,
        "v_star": m["v_star"],
        "area_mm2": m["area_mm2"],
        "all_in_contact": set(m["employed_in_contact"]) == set(m["employed"]),
        "held": m["held"],
    }


def main(n: int = 3, workers: int = 1) -> None:
    jobs = [(alpha, trial) for alpha in ALPHAS for trial in range(n)]
    rows = parallel.map_jobs(
        run, *zip(*jobs, strict=True), workers=workers, progress="alpha_q"
    )
    best = None
    for alpha in ALPHAS:
        mine = [r for r in rows if r["alpha_q"] == alpha]
        median = float(np.median([r["v_star"] for r in mine]))
        area = float(np.median([r["area_mm2"] for r in mine]))
        contact = sum(r["all_in_contact"] for r in mine)
        held = sum(r["held"] for r in mine)
        print(
            f"alpha_q {alpha:+.4f} m: median V* {median:.4g}, median area "
            f"{area:.1f} mm2, all in contact {contact}/{n}, held {held}/{n}"
        )
        if contact == n and (best is None or median < best[1]):
            best = (alpha, median)
    print(f"chosen alpha_q = {best[0] if best else None} m")


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
