"""The benchmark suite behind ``drake-synergy bench``: per-step costs of every
system, closed-loop overhead and real-time factor, V* solve time, with a
description of the machine."""

from __future__ import annotations

import os
import platform
import subprocess
import textwrap

# The targets: per-step costs (µs; the s-IPC's with its damping redesign
# amortised), closed-loop overhead over the physics alone, real-time factor
# of every experiment, V* solve (ms). They are the project's goals for its
# 2-core reference machine (set in its issue 15, "Compiled control
# kernels"); benchmarks/README.md, "What the missed targets run into",
# measures what keeps the missed ones from them.
TARGETS_FROM = (
    "targets: the project's goals on its 2-core reference machine; what keeps "
    'the missed ones from them: benchmarks/README.md, "What the missed targets '
    "run into\" (figures move up to 2x with the machine's load)"
)
TARGETS_US = {
    "VirtualSphereMapper": 30.0,
    "SipcController": 40.0,
    "S5fhSynergyClik": 20.0,
    "S5fhSynergyClik (quality centre tick)": 120.0,
}
TARGET_OVERHEAD = 1.3
TARGET_REAL_TIME_FACTOR = 3.0
TARGET_VSTAR_MS = 0.15
# drake-synergy --help, median wall time (s): issue 24's "answers in <= 0.5 s".
TARGET_STARTUP_S = 0.5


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
        bench_startup,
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
    progress("start-up ...")
    startup = bench_startup.help_seconds(3 if quick else 7)
    at_start["load_average_at_end"] = list(os.getloadavg())
    results = {
        "step_cost_us": step,
        "overhead_ratio": ratios,
        "overhead_ratio_min_max": ratio_ranges,
        "real_time_factor": rtfs,
        "real_time_factor_min_max": rtf_ranges,
        "repeats": repeats,
        "vstar_solve_ms": vstar_ms,
        "vstar_value": v_star,
        "cli_startup_s": startup,
        "targets_us": TARGETS_US,
        "machine": at_start,
    }
    results["targets"] = target_checks(results)
    return results


def target_checks(results: dict) -> list[dict]:
    """Every figure that has a target, in the table's order: {figure, value,
    target, better ("<=" or ">="), met}."""
    checks = []

    def check(figure, value, target, better):
        met = value <= target if better == "<=" else value >= target
        checks.append(
            {
                "figure": figure,
                "value": value,
                "target": target,
                "better": better,
                "met": bool(met),
            }
        )

    for name, value in results["step_cost_us"].items():
        if name in TARGETS_US:
            check(f"{name} (µs/step)", value, TARGETS_US[name], "<=")
    for name, value in results["overhead_ratio"].items():
        check(f"overhead ratio {name}", value, TARGET_OVERHEAD, "<=")
    for name, value in results["real_time_factor"].items():
        check(f"real-time factor {name}", value, TARGET_REAL_TIME_FACTOR, ">=")
    check(VSTAR_LABEL, results["vstar_solve_ms"], TARGET_VSTAR_MS, "<=")
    startup = results.get("cli_startup_s")
    if startup is not None:
        check(STARTUP_LABEL, startup["median"], TARGET_STARTUP_S, "<=")
    return checks


VSTAR_LABEL = "V* solve (ms), 5 contacts, 4 synergies"
STARTUP_LABEL = "drake-synergy --help (s), median"
# How the table shows the side of a target that meets it.
_SIDE = {"<=": "≤", ">=": "≥"}


def format_table(results: dict) -> str:
    """The figures, one a line: value, target (with the side that meets it)
    and met / missed, the closed loops' (min-max); then how many targets
    were met, where the targets come from, and the machine."""
    checks = {c["figure"]: c for c in target_checks(results)}
    width = 48
    lines = [f"{'figure':{width}s} {'value':>9s} {'target':>8s}  result"]

    def line(label, value, fmt, extra=""):
        c = checks.get(label)
        target = f"{_SIDE[c['better']]} {c['target']:g}" if c else ""
        verdict = ("met" if c["met"] else "missed") if c else ""
        text = f"{label:{width}s} {value:9{fmt}} {target:>8s}  {verdict:6s}{extra}"
        lines.append(text.rstrip())

    for name, value in results["step_cost_us"].items():
        line(f"{name} (µs/step)", value, ".1f")
    for kind, key in (
        ("overhead ratio", "overhead_ratio"),
        ("real-time factor", "real_time_factor"),
    ):
        for name, value in results[key].items():
            low, high = results[f"{key}_min_max"][name]
            line(f"{kind} {name}", value, ".2f", f"  ({low:.2f}-{high:.2f})")
    line(VSTAR_LABEL, results["vstar_solve_ms"], ".2f")
    startup = results.get("cli_startup_s")
    if startup is not None:
        low, high, runs = startup["min"], startup["max"], startup["runs"]
        spread = f"  ({low:.2f}-{high:.2f}, {runs} runs)"
        line(STARTUP_LABEL, startup["median"], ".2f", spread)
    met = sum(c["met"] for c in checks.values())
    lines.append(f"{met} of {len(checks)} targets met ({len(checks) - met} missed)")
    lines.extend(textwrap.wrap(TARGETS_FROM, width=100))
    lines.append(
        f"medians of {results['repeats']} alternating closed-loop / replay "
        "pairs, (min-max)"
    )
    lines.append(f"machine: {results['machine']}")
    return "\n".join(lines)
