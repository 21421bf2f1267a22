"""Compile and cache-load time of every compiled kernel (numba), not a test.

Quoted by benchmarks/README.md (the kernels' compile and load times).

Runs one workload that calls every kernel of the package (the s-IPC, the
mapper and its reference, the fingertip chains, the S5FH CLIK with both
quality models, the V* solve) twice in a fresh process: the first pass
minus the second is the kernels' compile time (empty cache) or their load
time (warm cache). Each in a subprocess with its own NUMBA_CACHE_DIR.

    python benchmarks/investigations/bench_compile.py [--repeats N]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(_ROOT))


def _workload(steps):
    import numpy as np

    sys.path.insert(0, str(_ROOT))
    from benchmarks import (
        bench_mapper,
        bench_reference,
        bench_s5fh,
        bench_sipc,
        bench_vstar,
    )
    from drake_synergy.grasp import force_closure
    from drake_synergy.hands import models
    from drake_synergy.s5fh import (
        clik_kernels,
        object_geometry,
        object_quality,
        synergy_clik,
    )

    def timed(name, function, *args, **kwargs):
        start = time.process_time()
        function(*args, **kwargs)
        steps[name] = steps.get(name, 0.0) + time.process_time() - start

    timed("sipc", bench_sipc.step_costs_us, n_calls=3)
    timed("mapper", bench_mapper.step_cost_us, n_calls=3)
    timed("reference", bench_reference.step_cost_us, n_calls=3)
    timed("clik quality", bench_s5fh.clik_step_cost_us, True, n=25)
    timed("clik plain", bench_s5fh.clik_step_cost_us, False, n=3)
    timed("vstar", bench_vstar.solve_ms, repeats=1)
    kinematics = synergy_clik.S5fhKinematics(models.hand_spec("schunk_s5fh"))
    m = np.full(9, 0.4)
    kinematics.set_motors(m)
    tips = kinematics.tips()
    obj = object_geometry.ObjectModel(
        "sphere", (0.03,), np.eye(3), tips[[0, 1, 2]].mean(axis=0)
    )
    S_s = np.linalg.qr(np.random.default_rng(0).normal(size=(9, 3)))[0]
    employed = np.array([True, True, True, False, False])
    model = object_quality.ObjectQualityModel(kinematics, S_s, employed, obj)
    timed(
        "object quality",
        model.gradient,
        m,
        np.ones(9, dtype=bool),
        perturbed_newton_steps=0,
    )
    synergy_clik.centroid_correction(tips, np.ones(5, dtype=bool), 0.01)
    synergy_clik.quality_correction(np.ones((15, 3)), np.ones(3), 0.01)
    synergy_clik.clik_sigma_rate(np.ones((15, 3)), 1.0, np.ones(15), np.zeros(15))
    clik_kernels.set_point_step_kernel(m, m, np.zeros(9), np.ones(9), np.empty(9))
    force_closure.force_closure_cost_derivatives(
        np.array([[0.0, 0.0, 2.0]]), np.array([[0.0, 0.0, 1.0]])
    )


def _child() -> None:
    import numba

    # Imports first (pydrake's alone is ~1 s): only the kernels are timed.
    import benchmarks.bench_s5fh  # noqa: F401
    import drake_synergy.s5fh.object_quality  # noqa: F401

    first_steps, second_steps = {}, {}
    start, cpu = time.perf_counter(), time.process_time()
    _workload(first_steps)
    first, first_cpu = time.perf_counter() - start, time.process_time() - cpu
    start, cpu = time.perf_counter(), time.process_time()
    _workload(second_steps)
    second, second_cpu = time.perf_counter() - start, time.process_time() - cpu
    dispatchers = [
        value
        for name, module in list(sys.modules.items())
        if name.startswith("drake_synergy")
        for value in vars(module).values()
        if isinstance(value, numba.core.registry.CPUDispatcher)
    ]
    unique = {id(d): d for d in dispatchers}.values()
    print(
        json.dumps(
            {
                "extra_wall_s": first - second,
                "extra_cpu_s": first_cpu - second_cpu,
                "kernels": len(unique),
                "specialisations": sum(len(d.signatures) for d in unique),
                "unused": sorted(d.__name__ for d in unique if not d.signatures),
                "steps_cpu_s": {
                    k: round(first_steps[k] - second_steps[k], 2) for k in first_steps
                },
            }
        )
    )


def _run(cache_dir: str) -> dict:
    environment = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    output = subprocess.run(
        [sys.executable, __file__, "--child"],
        env=environment,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    return json.loads(output.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--child", action="store_true")
    arguments = parser.parse_args()
    if arguments.child:
        _child()
        return
    compiles, loads = [], []
    for _ in range(arguments.repeats):
        with tempfile.TemporaryDirectory() as cache:
            compiles.append(_run(cache))
            loads.append(_run(cache))
    print(f"load average {os.getloadavg()}")
    print(
        f"kernels {compiles[0]['kernels']}, specialisations "
        f"{compiles[0]['specialisations']}, unused {compiles[0]['unused']}"
    )
    print("per step (CPU s, compile):", compiles[-1]["steps_cpu_s"])
    print("per step (CPU s, load):", loads[-1]["steps_cpu_s"])
    for label, runs in (
        ("compile (empty cache)", compiles),
        ("load (warm cache)", loads),
    ):
        wall = sorted(r["extra_wall_s"] for r in runs)
        cpu = sorted(r["extra_cpu_s"] for r in runs)
        print(
            f"{label}: wall {wall[len(wall) // 2]:.2f} s "
            f"({wall[0]:.2f}-{wall[-1]:.2f}),"
            f" CPU {cpu[len(cpu) // 2]:.2f} s ({cpu[0]:.2f}-{cpu[-1]:.2f})"
        )


if __name__ == "__main__":
    main()
