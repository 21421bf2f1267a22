"""Why the cylinder grasp's index never touches the can: where the CLIK
sends it.

Quoted by benchmarks/ficuciello_table2_results.md ("The cylinder's index").

The CLIK drives each fingertip towards x_r = x_d + dx_c (+ dx_q): the
pre-shape's fingertip and the centroid correction of eq. (3), alpha_c
towards the employed fingertips' centroid. Where x_r itself lies outside
the object, the CLIK's fixed point cannot touch it. Per trial of `table2
--trials N --seed 1` (both laws), at the last logged sample before the
stand's release, from the measured motors and the object model
(s5fh.object_geometry, the can at its stand): the signed distances (mm,
< 0 inside) of the index's fingertip point, of its pre-shape target x_d
and of its reference x_d + dx_c; the motors still free; and how much of
sigma's drive k J_hms^T (x_r - x) comes from the fingers whose own motors
are frozen (through a free motor they share: the thumb's opposition also
curls the ring and little fingers' palm joint).

    python benchmarks/investigations/ficuciello_cylinder_index.py
        [--trials N] [--workers W]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from benchmarks.investigations.trial_arguments import trial_arguments  # noqa: E402
from drake_synergy.experiments import parallel  # noqa: E402
from drake_synergy.experiments.ficuciello import grasp_plant, grasp_run, trials  # noqa: E402
from drake_synergy.experiments.ficuciello.grasp_setup import grasp_setup  # noqa: E402
from drake_synergy.experiments.ficuciello.placement import (  # noqa: E402
    FINGER_MOTORS,
    object_model,
)
from drake_synergy.hands import models  # noqa: E402
from drake_synergy.s5fh import object_geometry, synergy_clik  # noqa: E402

GRASP = "cylinder_five_finger"
LAWS = ("centroid", "centroid_quality")
INDEX = 1


def run(law: str, trial: int, seed: int = 1) -> dict:
    scenario = trials.perturbed_scenario(
        GRASP, law, trials.draw_perturbation(seed, trial)
    )
    result = grasp_run.run_grasp(scenario, log_period=1e-3)
    metrics, logs = result.metrics, result.logs
    t, frozen = logs["frozen"]
    _, motors = logs["motor_positions"]
    k = max(int(np.searchsorted(t, metrics["release_time_s"])) - 1, 0)
    start = grasp_plant.grasp_start(scenario)
    obj = object_model(
        grasp_setup(scenario).object, np.asarray(metrics["stand_position_in_palm_m"])
    )
    spec = models.hand_spec("schunk_s5fh")
    kinematics = synergy_clik.S5fhKinematics(spec)
    kinematics.set_motors(motors[k])
    x = kinematics.tips().copy()
    x_d = np.asarray(start.entry.x_d).reshape(-1, 3)
    dx_c = synergy_clik.centroid_correction(
        x, start.employed, scenario.clik.alpha_c
    ).reshape(-1, 3)
    x_r = x_d + dx_c

    def signed_mm(point):
        return 1e3 * float(object_geometry.object_signed_distances(obj, point[None])[0])

    # sigma's drive J_hms^T (x_r - x) (k left out), and the part of it from
    # the rows of the fingers whose own motors are all frozen.
    free = frozen[k] < 0.5
    J_hms = kinematics.motor_jacobian_buffer()[:, free] @ start.S_s[free]
    error = (x_r - x).reshape(-1)
    rows = [
        r
        for f, motors_of_f in enumerate(FINGER_MOTORS)
        if not free[list(motors_of_f)].any()
        for r in range(3 * f, 3 * f + 3)
    ]
    total = J_hms.T @ error
    from_frozen = J_hms[rows].T @ error[rows]
    return {
        "law": law,
        "trial": trial,
        "tip_mm": signed_mm(x[INDEX]),
        "x_d_mm": signed_mm(x_d[INDEX]),
        "x_r_mm": signed_mm(x_r[INDEX]),
        "free": [spec.motor_names[j] for j in np.flatnonzero(free)],
        "frozen_share": float(np.linalg.norm(from_frozen) / np.linalg.norm(total)),
        "index_in_contact": "index" in metrics["employed_in_contact"],
    }


def main() -> None:
    args = trial_arguments(__doc__)
    jobs = [(law, trial) for law in LAWS for trial in range(args.trials)]
    rows = parallel.map_jobs(
        run, *zip(*jobs, strict=True), workers=args.workers, progress="cylinder"
    )
    for law in LAWS:
        mine = [r for r in rows if r["law"] == law]
        print(
            f"{law}: the index at the release, signed distance to the can (mm), "
            "median [min-max]"
        )
        for key, label in (
            ("tip_mm", "fingertip point"),
            ("x_d_mm", "pre-shape target x_d"),
            ("x_r_mm", "reference x_d + dx_c"),
            ("frozen_share", "share of sigma's drive from fully frozen fingers"),
        ):
            values = [r[key] for r in mine]
            print(
                f"  {label:48s} {np.median(values):7.2f} "
                f"[{min(values):.2f}, {max(values):.2f}]"
            )
        free = {}
        for r in mine:
            key = ", ".join(r["free"])
            free[key] = free.get(key, 0) + 1
        print(f"  free motors: {free}")
        touching = sum(r["index_in_contact"] for r in mine)
        print(f"  index in contact at the end: {touching}/{len(mine)}")


if __name__ == "__main__":
    main()
