"""The benchmark suite behind ``drake-synergy bench``: per-step costs of every
system, closed-loop overhead and real-time factor, V* solve time, with a
description of the machine."""

from __future__ import annotations

import os
import platform
import subprocess

# The targets: per-step costs (µs; the s-IPC's with its damping redesign
# amortised), closed-loop overhead over the physics alone, real-time factor
# of every experiment, V* solve (ms).
TARGETS_US = {
    "VirtualSphereMapper": 30.0,
    "SipcController": 40.0,
    "S5fhSynergyClik": 20.0,
    "S5fhSynergyClik (quality centre tick)": 120.0,
}
TARGET_OVERHEAD = 1.3
TARGET_REAL_TIME_FACTOR = 3.0
TARGET_VSTAR_MS = 0.15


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
        # 1, 5 and 15 min load averages when the suite started (others'
        # work on a shared machine skews every figure).
        "load_average": list(os.getloadavg()),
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
    from drake_synergy.experiments.salvietti import scenarios

    at_start = machine()
    n = 300 if quick else 3000
    step = {}
    progress("per-step costs ...")
    step["VirtualSphereMapper"] = bench_mapper.step_cost_us(n)
    step["SphereToSipcReference"] = bench_reference.step_cost_us(n)
    # The s-IPC as the experiments run it (their gains and damping period):
    # a tick plus its share of the damping redesign.
    scenario = scenarios.load_scenario("sipc_ball_manipulation")
    params = scenario.controller.params
    sipc = bench_sipc.step_costs_us(n, params, scenario.control_period)
    step["SipcController"] = sipc["amortised"]
    step["SipcController (tick, D held)"] = sipc["tick"]
    step["SipcController (damping redesign)"] = sipc["redesign"]
    step["SipcController at 1 kHz (amortised)"] = bench_sipc.step_cost_us(
        n, params, 0.001
    )
    step["S5fhSynergyClik"] = bench_s5fh.clik_step_cost_us(False, n)["all"]
    clik = bench_s5fh.clik_step_cost_us(True, n)
    # A refresh of the gradient spreads its 2 n_s + 1 V* evaluations over
    # ticks; the slowest is the one that solves V* at the centre.
    step["S5fhSynergyClik (quality tick)"] = clik["quality_tick"]
    step["S5fhSynergyClik (quality centre tick)"] = clik["centre_tick"]
    # The mean: each tick with its share of the refresh.
    step["S5fhSynergyClik (quality on, mean tick)"] = clik["mean"]
    step["S5fhMotorServo"] = bench_s5fh.servo_step_cost_us(n)
    step["S5fhLinearMotorServo"] = bench_s5fh.servo_step_cost_us(n, linear=True)
    progress("closed loop ...")
    repeats = 1 if quick else 5
    duration = 1.0 if quick else None
    ratios, rtfs, ratio_ranges, rtf_ranges = {}, {}, {}, {}

    def record(name, result, details):
        ratios[name], rtfs[name] = result
        ratio_ranges[name] = details["ratio_min_max"]
        rtf_ranges[name] = details["rtf_min_max"]

    for name, overrides in (
        ("sipc_ball_manipulation", ()),
        ("sipc_ball_manipulation at 1 kHz", ("control_period=0.001",)),
    ):
        details = {}
        result = bench_closed_loop.overhead(
            "sipc_ball_manipulation",
            repeats=repeats,
            duration=duration,
            overrides=overrides,
            details=details,
        )
        record(name, result, details)
    # One S5FH grasp of Table II under each control law.
    for law in ("centroid", "centroid_quality"):
        details = {}
        result = bench_s5fh_closed_loop.overhead(
            "tripodal", law, repeats=repeats, duration=duration, details=details
        )
        record(f"s5fh_tripodal_{law}", result, details)
    progress("V* ...")
    vstar_ms, v_star = bench_vstar.solve_ms(20 if quick else 200)
    at_start["load_average_at_end"] = list(os.getloadavg())
    return {
        "step_cost_us": step,
        "overhead_ratio": ratios,
        "overhead_ratio_min_max": ratio_ranges,
        "real_time_factor": rtfs,
        "real_time_factor_min_max": rtf_ranges,
        "repeats": repeats,
        "vstar_solve_ms": vstar_ms,
        "vstar_value": v_star,
        "targets_us": TARGETS_US,
        "machine": at_start,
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
        low, high = results["overhead_ratio_min_max"][name]
        label = "overhead ratio " + name
        lines.append(
            f"{label:{width}s} {value:9.2f} {TARGET_OVERHEAD:8.1f}  "
            f"({low:.2f}-{high:.2f})"
        )
    for name, value in results["real_time_factor"].items():
        low, high = results["real_time_factor_min_max"][name]
        label = "real-time factor " + name
        lines.append(
            f"{label:{width}s} {value:9.2f} {TARGET_REAL_TIME_FACTOR:8.1f}  "
            f"({low:.2f}-{high:.2f})"
        )
    label = "V* solve (ms), 5 contacts, 4 synergies"
    lines.append(
        f"{label:{width}s} {results['vstar_solve_ms']:9.2f} {TARGET_VSTAR_MS:8.2f}"
    )
    lines.append(
        f"medians of {results['repeats']} alternating closed-loop / replay "
        "pairs, (min-max)"
    )
    lines.append(f"machine: {results['machine']}")
    return "\n".join(lines)
