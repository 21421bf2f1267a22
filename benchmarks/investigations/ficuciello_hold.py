"""Where Table II's contacts go during the hold: the hand's own motion or
the object's settling.

Quoted by benchmarks/ficuciello_table2_results.md ("The hold").

Every grasp closes with every employed finger pressing (``allC@rel``), yet
after the 1 s hold some fingers no longer touch. Two causes can do that:
the CLIK goes on moving the motors that have not frozen (they follow
sigma), or the object, released with the fingers' forces unbalanced,
settles away from the weaker fingers. The control case tells them apart:
the same runs with ``hold: references`` (every motor's reference and set
point held from the release on, sigma included), where only the object
and the servos' compliance move. Per grasp and law: trials with every
employed finger pressing at the release and at the end, held, the object's
motion and the motors' largest travel during the hold (medians, min-max),
and which fingers were lost how often.

    python benchmarks/investigations/ficuciello_hold.py [--trials N] [--workers W]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from benchmarks.investigations.trial_arguments import trial_arguments  # noqa: E402
from drake_synergy.experiments import parallel  # noqa: E402
from drake_synergy.experiments.ficuciello import grasp_run, scenarios, trials  # noqa: E402
from drake_synergy.experiments.ficuciello.scenarios import HOLDS  # noqa: E402

LAWS = ("centroid", "centroid_quality")


def run(name: str, law: str, hold: str, trial: int, seed: int = 1) -> dict:
    scenario = trials.perturbed_scenario(
        name, law, trials.draw_perturbation(seed, trial)
    )
    scenario.hold = hold
    m = grasp_run.run_grasp(scenario).metrics
    employed = set(m["employed"])
    return {
        "grasp": name,
        "law": law,
        "hold": hold,
        "trial": trial,
        "at_release": set(m["employed_in_contact_at_release"]) == employed,
        "at_end": set(m["employed_in_contact"]) == employed,
        "held": m["held"],
        "lost": sorted(
            set(m["employed_in_contact_at_release"]) - set(m["employed_in_contact"])
        ),
        "motion_mm": 1e3 * m["max_object_displacement_m"],
        "travel_mrad": 1e3 * m["hold_motor_travel_rad"],
    }


def _spread(values) -> str:
    return f"{np.median(values):7.2f} [{min(values):.2f}-{max(values):.2f}]"


def main() -> None:
    args = trial_arguments(__doc__)
    names = scenarios.scenario_names()
    jobs = [
        (name, law, hold, trial)
        for name in names
        for law in LAWS
        for hold in HOLDS
        for trial in range(args.trials)
    ]
    rows = parallel.map_jobs(
        run, *zip(*jobs, strict=True), workers=args.workers, progress="hold"
    )
    n = args.trials
    print(
        f"{'grasp':22s} {'law':17s} {'hold':10s} allC@rel  allC  held"
        "   object motion mm   motor travel mrad   lost"
    )
    for name in names:
        for law in LAWS:
            for hold in HOLDS:
                mine = [
                    r
                    for r in rows
                    if (r["grasp"], r["law"], r["hold"]) == (name, law, hold)
                ]
                lost = {}
                for r in mine:
                    for finger in r["lost"]:
                        lost[finger] = lost.get(finger, 0) + 1
                print(
                    f"{name:22s} {law:17s} {hold:10s} "
                    f"{sum(r['at_release'] for r in mine):>5d}/{n:<3d}"
                    f"{sum(r['at_end'] for r in mine):>3d}/{n:<3d}"
                    f"{sum(r['held'] for r in mine):>3d}/{n:<3d}"
                    f"{_spread([r['motion_mm'] for r in mine]):>20s}"
                    f"{_spread([r['travel_mrad'] for r in mine]):>20s}   {lost}"
                )


if __name__ == "__main__":
    main()
