"""Why the lateral grasp of Table II often drops its plate: the thumb and
the index cannot oppose each other across the plate where it stands.

Quoted by benchmarks/ficuciello_table2_results.md ("The lateral grasp", "The targets").

Two point contacts on the opposite faces of a plate of thickness t hold it
only if the line between them lies inside both friction cones: its offset
along the faces (the distance between the two contact points, measured
parallel to the faces) must be at most mu t (without gravity; a plate's
weight needs more). This script measures that offset with the object model
the CLIK and V* use (s5fh.object_quality: each finger's closest point to
the plate):

* at the shipped stand (the plate's centre as the scenario places it): the
  smallest offset with both fingers touching (|gap| <= ~0.5 mm), over the
  3-synergy subspace (m = S_s sigma + m̄ clipped to the motor range) and
  over all 9 motors, from many starts;
* the same with the plate also free to move (any stand position): whether
  another placement would allow a pinch;
* with ``--runs N``: at the stand's release in the runs of ``table2
  --trials N --seed 1`` (both laws), from the measured motors and the
  plate's pose, next to whether the plate was held.

    python benchmarks/investigations/ficuciello_lateral_pinch.py [--runs N]
"""

from __future__ import annotations

import argparse

import numpy as np
import scipy.optimize
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform

from drake_synergy.experiments import parallel
from drake_synergy.experiments.ficuciello import (
    grasp_plant,
    grasp_run,
    placement,
    scenarios,
)
from drake_synergy.experiments.ficuciello import trials as table2_trials
from drake_synergy.experiments.ficuciello.grasp_setup import grasp_setup
from drake_synergy.grasp import shape_measures
from drake_synergy.s5fh import object_quality
from drake_synergy.s5fh.object_geometry import ObjectModel
from drake_synergy.s5fh.synergy_clik import S5fhKinematics

GRASP = "lateral"
THUMB, INDEX = 0, 1
# Gap scale of the "both touching" penalty (m) and the offset's (m).
GAP_SCALE = 5e-4
OFFSET_SCALE = 1e-3
STARTS = 30


def pinch(model, m, obj):
    """(offset (m), thumb gap, index gap, n_thumb . n_index, bodies) of the
    thumb's and the index's closest contacts with ``obj`` at motors m."""
    thumb, index = model.contacts(m, obj, [THUMB, INDEX])
    offset = shape_measures.pinch_offset(
        thumb.object_point, thumb.normal, index.object_point
    )
    return (
        offset,
        thumb.distance,
        index.distance,
        float(thumb.normal @ index.normal),
        (thumb.body, index.body),
    )


def _cost(model, m, obj):
    offset, gap_t, gap_i, facing, _ = pinch(model, m, obj)
    # Opposite faces: the normals anti-parallel.
    return (
        (offset / OFFSET_SCALE) ** 2
        + (gap_t / GAP_SCALE) ** 2
        + (gap_i / GAP_SCALE) ** 2
        + 1e6 * max(0.0, facing + 0.95) ** 2
    )


def smallest_offset(model, obj, to_motors, x0, scale, move_plate, rng):
    """The best pinch over the decision vector x (to_motors(x) the motors;
    with move_plate its last 3 entries shift the plate, m)."""

    def split(x):
        if not move_plate:
            return to_motors(x), obj
        shifted = ObjectModel(obj.shape, obj.size, obj.R_PO, obj.p_PO + x[-3:])
        return to_motors(x[:-3]), shifted

    x0 = np.r_[x0, np.zeros(3)] if move_plate else np.asarray(x0, dtype=float)
    spread = (
        np.r_[np.full(len(x0) - 3, scale), np.full(3, 0.01)] if move_plate else scale
    )
    best = None
    for k in range(STARTS):
        start = x0 if k == 0 else x0 + rng.normal(size=len(x0)) * spread
        result = scipy.optimize.minimize(
            lambda x: _cost(model, *split(x)),
            start,
            method="Nelder-Mead",
            options={"maxiter": 8000, "xatol": 1e-7, "fatol": 1e-10},
        )
        if best is None or result.fun < best.fun:
            best = result
    m, shifted = split(best.x)
    return pinch(model, m, shifted), shifted.p_PO - obj.p_PO


def _report(label, result, shift=None):
    (offset, gap_t, gap_i, facing, bodies), moved = result, shift
    text = (
        f"{label:38s} offset {offset * 1e3:5.2f} mm, gaps {gap_t * 1e3:+.2f} / "
        f"{gap_i * 1e3:+.2f} mm, n_t.n_i {facing:+.2f}, {bodies[0]} / {bodies[1]}"
    )
    if moved is not None:
        text += f", plate moved {np.round(moved * 1e3, 1)} mm"
    print(text)


def _release_job(law, trial):
    """The pinch at the stand's release of one Table II run (picklable)."""
    perturbation = table2_trials.draw_perturbation(1, trial)
    scenario = table2_trials.perturbed_scenario(GRASP, law, perturbation)
    run = grasp_run.run_grasp(scenario)
    t_release = run.metrics["release_time_s"]
    times, motors = run.logs["motor_positions"]
    _, states = run.logs["object_state"]
    k = max(int(np.searchsorted(times, t_release)) - 1, 0)  # the last before
    state = states[k]
    X_WO = RigidTransform(Quaternion(state[:4] / np.linalg.norm(state[:4])), state[4:7])
    X_PO = scenario.X_WP.GetDeterministicValue().inverse() @ X_WO
    obj = placement.object_model(
        grasp_setup(scenario).object, X_PO.translation(), X_PO.rotation().matrix()
    )
    model = object_quality.ObjectContactModel(S5fhKinematics())
    offset, *_ = pinch(model, motors[k], obj)
    return {
        "law": law,
        "trial": trial,
        "offset_mm": offset * 1e3,
        "mu_t_mm": scenario.object.friction * obj.size[2] * 1e3
        if scenario.object.friction
        else None,
        "held": run.metrics["held"],
        "displacement_mm": run.metrics["max_object_displacement_m"] * 1e3,
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument(
        "--runs", type=int, default=0, help="trials of table2 to measure"
    )
    arguments = parser.parse_args()
    rng = np.random.default_rng(0)
    scenario = scenarios.load_grasp_scenario(GRASP, "centroid_quality")
    start = grasp_plant.grasp_start(scenario)
    obj = placement.object_model(grasp_setup(scenario).object, start.p_PO)
    kinematics = S5fhKinematics()
    model = object_quality.ObjectContactModel(kinematics)
    lower, upper = kinematics.lower, kinematics.upper
    S_s, m_bar = start.S_s, start.m_bar
    t = obj.size[2]
    print(
        f"plate {obj.size[0] * 1e3:.1f} x {obj.size[1] * 1e3:.1f} x {t * 1e3:.2f} mm;"
        f" a pinch needs offset <= mu t = {0.7 * t * 1e3:.2f}-{1.0 * t * 1e3:.2f} mm"
        " (mu 0.7-1.0)"
    )
    m_pre = placement.preshape_motors(start.entry, S_s, m_bar)
    _report("pre-shape, at the stand", pinch(model, m_pre, obj))

    def synergy_motors(sigma):
        return np.clip(S_s @ sigma + m_bar, lower, upper)

    def box_motors(m):
        return np.clip(m, lower, upper)

    sigma0 = np.asarray(start.entry.sigma, dtype=float)
    for move in (False, True):
        where = "any plate position" if move else "at the stand"
        result, shift = smallest_offset(
            model, obj, synergy_motors, sigma0, 0.7, move, rng
        )
        _report(f"3 synergies, {where}", result, shift if move else None)
        result, shift = smallest_offset(model, obj, box_motors, m_pre, 0.5, move, rng)
        _report(f"9 motors, {where}", result, shift if move else None)

    if arguments.runs:
        jobs = [
            (law, trial) for trial in range(arguments.runs) for law in scenarios.LAWS
        ]
        rows = parallel.map_jobs(
            _release_job,
            [law for law, _ in jobs],
            [trial for _, trial in jobs],
            workers=2,
        )
        print("at the release (model contacts at the measured motors and pose):")
        for row in rows:
            print(
                f"  {row['law']:17s} trial {row['trial']:2d}: offset "
                f"{row['offset_mm']:5.1f} mm, held {row['held']!s:5s} "
                f"(moved {row['displacement_mm']:.1f} mm)"
            )


if __name__ == "__main__":
    main()
