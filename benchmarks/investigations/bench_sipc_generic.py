"""Cost of one s-IPC tick on a hand of your own (the plant path) beside the
shipped hands' compiled closed form.

Quoted by benchmarks/README.md (the s-IPC tick on a hand of your own).

The same DLR Hand II runs twice: as shipped (its closed-form kernels) and
as a copy of its hand description under another name, so that every term
comes from the plant (CalcPoseInWorld, CalcJacobianTranslationalVelocity,
CalcGravityGeneralizedForces): the same states, the same maths, only the
kinematics' source differs. With ``--hand FILE.yaml`` (repeatable) an
imported hand is timed too, on states around its generic grasp start for
the shipped ball. The two paths alternate, each ``--repeats`` times, and
the figures are medians with their min-max (this machine is noisy).

Run as ``python benchmarks/investigations/bench_sipc_generic.py
[--hand FILE.yaml ...]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import platform

import numpy as np

from drake_synergy.experiments.salvietti import grasp_start
from drake_synergy.hands import models
from drake_synergy.object_mapping.sipc_params import SipcParams

try:  # as a module of the installed package, or as a script
    from drake_synergy.benchmarks import bench_sipc
except ImportError:  # pragma: no cover
    import bench_sipc


def _cases(hands) -> dict:
    """{label: (hand, grasp posture)}."""
    dlr = models.hand_spec("dlr_hand_ii")
    cases = {
        "dlr_hand_ii, closed form": (dlr, bench_sipc.GRASP_Q),
        "dlr_hand_ii, plant path": (
            dataclasses.replace(dlr, name="dlr_hand_ii_copy"),
            bench_sipc.GRASP_Q,
        ),
    }
    for path in hands:
        spec = models.load_hand(path)
        start = grasp_start.grasp_start(spec, 0.035)
        cases[f"{spec.name}, plant path"] = (spec, start.q_independent)
    return cases


def run(n_calls: int = 1000, repeats: int = 5, hands=()) -> dict:
    """{label: {"tick_us": median, "tick_min_max_us": [min, max]}}: the s-IPC
    tick (actuation with D held) at 250 Hz, D refreshed every 0.02 s."""
    cases = _cases(hands)
    ticks = {label: [] for label in cases}
    params = SipcParams(damping_period=0.02)
    for _ in range(repeats):
        for label, (hand, q) in cases.items():  # alternated, not in blocks
            result = bench_sipc.step_costs_us(n_calls, params, 0.004, hand, q)
            ticks[label].append(result["tick"])
    return {
        label: {
            "tick_us": float(np.median(values)),
            "tick_min_max_us": [float(min(values)), float(max(values))],
        }
        for label, values in ticks.items()
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n_calls", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--hand", action="append", default=[], metavar="FILE.yaml")
    args = parser.parse_args()
    results = run(args.n_calls, args.repeats, args.hand)
    print(
        f"s-IPC tick (µs, median of {args.repeats} alternated runs of "
        f"{args.n_calls} calls; {platform.processor() or platform.machine()}):"
    )
    for label, figures in results.items():
        low, high = figures["tick_min_max_us"]
        print(f"  {label:40s} {figures['tick_us']:7.1f}  [{low:.1f}-{high:.1f}]")


if __name__ == "__main__":
    main()
