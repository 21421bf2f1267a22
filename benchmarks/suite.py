"""The benchmark suite behind ``drake-synergy bench``: per-step costs of every
system, closed-loop overhead and real-time factor, V* solve time, with a
description of the machine."""

from __future__ import annotations

import os
import platform
import subprocess

TARGETS_US = {
    "VirtualSphereMapper": 100.0,
    "SipcController": 150.0,
    "S5fhSynergyClik": 150.0,
    "S5fhSynergyClik (quality tick)": 400.0,
    "S5fhSynergyClik (quality centre tick)": 400.0,
}


def machine() -> dict:
    from importlib.metadata import version

    import numpy

    model = platform.processor()
    try:
        for line in subprocess.run(
            ["lscpu"], capture_output=True, text=True, timeout=10
        ).stdout.splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return {
        "cpu": model,
        "cores": os.cpu_count(),
        "machine": platform.machine(),
        "system": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "drake": version("drake"),
        "numpy": numpy.__version__,
    }


def run(quick: bool = False, progress=print) -> dict:
    """Runs every benchmark; ``quick`` shortens them (for a smoke check)."""
    from drake_synergy.benchmarks import (
        bench_closed_loop,
        bench_mapper,
        bench_reference,
        bench_s5fh,
        bench_s5fh_closed_loop,
        bench_sipc,
        bench_vstar,
    )

    n = 300 if quick else 3000
    step = {}
    progress("per-step costs ...")
    step["VirtualSphereMapper"] = bench_mapper.step_cost_us(n)
    step["SphereToSipcReference"] = bench_reference.step_cost_us(n)
    step["SipcController"] = bench_sipc.step_cost_us(n)
    step["S5fhSynergyClik"] = bench_s5fh.clik_step_cost_us(False, n)["all"]
    clik = bench_s5fh.clik_step_cost_us(True, n)
    # A refresh of the gradient spreads its 2 n_s + 1 V* evaluations over
    # ticks; the slowest is the one that solves V* at the centre.
    step["S5fhSynergyClik (quality tick)"] = clik["quality_tick"]
    step["S5fhSynergyClik (quality centre tick)"] = clik["centre_tick"]
    step["S5fhSynergyClik (quality on, mean tick)"] = clik["all"]
    step["S5fhMotorServo"] = bench_s5fh.servo_step_cost_us(n)
    step["S5fhLinearMotorServo"] = bench_s5fh.servo_step_cost_us(n, linear=True)
    progress("closed loop ...")
    repeats = 1 if quick else 3
    ratios, rtfs = {}, {}
    name = "sipc_ball_manipulation"
    ratios[name], rtfs[name] = bench_closed_loop.overhead(
        name, repeats=repeats, duration=1.0 if quick else None
    )
    # One S5FH grasp of Table II under each control law.
    for law in ("centroid", "centroid_quality"):
        name = f"s5fh_tripodal_{law}"
        ratios[name], rtfs[name] = bench_s5fh_closed_loop.overhead(
            "tripodal", law, repeats=repeats, duration=1.0 if quick else None
        )
    progress("V* ...")
    vstar_ms, v_star = bench_vstar.solve_ms(20 if quick else 200)
    return {
        "step_cost_us": step,
        "overhead_ratio": ratios,
        "real_time_factor": rtfs,
        "vstar_solve_ms": vstar_ms,
        "vstar_value": v_star,
        "targets_us": TARGETS_US,
        "machine": machine(),
    }


def format_table(results: dict) -> str:
    width = 48
    lines = [f"{'figure':{width}s} {'value':>9s} {'target':>8s}"]
    for name, value in results["step_cost_us"].items():
        target = TARGETS_US.get(name)
        label = f"{name} (µs/step)"
        lines.append(
            f"{label:{width}s} {value:9.1f} "
            f"{'' if target is None else f'{target:8.0f}'}"
        )
    for name, value in results["overhead_ratio"].items():
        lines.append(f"{'overhead ratio ' + name:{width}s} {value:9.2f} {1.3:8.1f}")
    for name, value in results["real_time_factor"].items():
        label = "real-time factor " + name
        lines.append(f"{label:{width}s} {value:9.2f} {2.0:8.1f}")
    label = "V* solve (ms), 5 contacts, 4 synergies"
    lines.append(f"{label:{width}s} {results['vstar_solve_ms']:9.2f} {2.0:8.1f}")
    lines.append(f"machine: {results['machine']}")
    return "\n".join(lines)
