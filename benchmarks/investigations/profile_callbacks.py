"""Where a closed loop's time goes, per system, in µs per simulated ms.

Quoted by benchmarks/README.md (where a closed loop's time goes).

Times (exclusive wall time, perf_counter) every Python callback of the
package's systems (the private methods of the LeafSystems in
drake_synergy.systems: updates, output and cache-entry calculators) during
one closed-loop run after a warm-up run, then runs the replay of the same
physics (bench_closed_loop / bench_s5fh_closed_loop) for comparison. What
is not in a callback is the physics, Drake's framework and the C++
systems; the replay shows what the physics alone costs. The timer adds
~0.5 µs per call.

    python benchmarks/investigations/profile_callbacks.py sipc [KEY=VALUE ...]
    python benchmarks/investigations/profile_callbacks.py s5fh
        [centroid | centroid_quality]

e.g. ``sipc control_period=0.001`` for the s-IPC at 1 kHz.
"""

from __future__ import annotations

import collections
import functools
import importlib
import inspect
import pkgutil
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from pydrake.systems.framework import LeafSystem  # noqa: E402

import drake_synergy.systems  # noqa: E402

_TOTALS: dict[str, float] = collections.defaultdict(float)
_CALLS: collections.Counter = collections.Counter()
_STACK: list[float] = []


def _timed(key, function):
    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        _STACK.append(0.0)
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            elapsed = time.perf_counter() - start
            inner = _STACK.pop()
            _TOTALS[key] += elapsed - inner
            _CALLS[key] += 1
            if _STACK:
                _STACK[-1] += elapsed

    return wrapper


def instrument() -> None:
    """Wraps the private methods of every LeafSystem of drake_synergy.systems
    (before any is built: Drake keeps the bound methods it is given) and any
    Simulator monitor (the S5FH grasp's release watch)."""
    from pydrake.systems.analysis import Simulator

    set_monitor = Simulator.set_monitor

    def timed_set_monitor(self, monitor):
        return set_monitor(self, _timed("Simulator monitor", monitor))

    Simulator.set_monitor = timed_set_monitor
    for info in pkgutil.iter_modules(drake_synergy.systems.__path__):
        module = importlib.import_module(f"drake_synergy.systems.{info.name}")
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if not (issubclass(cls, LeafSystem) and cls.__module__ == module.__name__):
                continue
            for name, function in list(vars(cls).items()):
                if (
                    inspect.isfunction(function)
                    and name.startswith("_")
                    and not name.startswith("__")
                ):
                    setattr(cls, name, _timed(f"{cls.__name__}.{name}", function))


def _measure(closed, replay):
    """(closed-loop wall, replay wall, {callback: (seconds, calls)}, simulated)."""
    closed()  # warm-up: caches, compiled kernels
    _TOTALS.clear()
    _CALLS.clear()
    wall, record, simulated = closed()
    totals = {key: (_TOTALS[key], _CALLS[key]) for key in _TOTALS}
    return wall, replay(record), totals, simulated


def sipc(overrides):
    from benchmarks import bench_closed_loop
    from drake_synergy.experiments.salvietti import scenarios

    scenario = scenarios.load_scenario("sipc_ball_manipulation")
    for assignment in overrides:
        scenarios.apply_override(scenario, assignment)
    scenarios.validate(scenario)

    def closed():
        wall, times, u, _ = bench_closed_loop.closed_loop(scenario)
        return wall, (times, u), scenario.duration

    return _measure(closed, lambda r: bench_closed_loop.replay(scenario, *r)[0])


def s5fh(law):
    from benchmarks import bench_s5fh_closed_loop
    from drake_synergy.experiments.ficuciello import scenarios

    scenario = scenarios.load_grasp_scenario("tripodal", law)

    def closed():
        wall, (times, u, metrics), _ = bench_s5fh_closed_loop._closed_loop(scenario)
        return wall, (times, u, metrics), metrics["simulated_s"]

    return _measure(closed, lambda r: bench_s5fh_closed_loop.replay(scenario, *r)[0])


def main(argv) -> None:
    if not argv or argv[0] not in ("sipc", "s5fh"):
        raise SystemExit(__doc__)
    instrument()
    if argv[0] == "sipc":
        label = " ".join(["sipc_ball_manipulation", *argv[1:]])
        wall, replay, totals, simulated = sipc(argv[1:])
    else:
        law = argv[1] if len(argv) > 1 else "centroid"
        label = f"S5FH tripodal, {law}"
        wall, replay, totals, simulated = s5fh(law)
    per_ms = 1e6 / (1e3 * simulated)  # s of wall -> µs per simulated ms
    python = sum(seconds for seconds, _ in totals.values())
    print(
        f"{label}: {wall:.3f} s for {simulated:.2f} s simulated, the replay "
        f"{replay:.3f} s (ratio {wall / replay:.2f})"
    )
    for key, (seconds, calls) in sorted(totals.items(), key=lambda kv: -kv[1][0]):
        if seconds * per_ms >= 0.1:
            print(
                f"  {key:48s} {seconds * per_ms:7.1f} µs/ms  ({calls} calls, "
                f"{1e6 * seconds / calls:.1f} µs each)"
            )
    rest = (wall - python) * per_ms
    print(f"  {'the rest (physics, framework, C++ systems)':48s} {rest:7.1f} µs/ms")
    print(f"  {'the replay (the physics alone)':48s} {replay * per_ms:7.1f} µs/ms")


if __name__ == "__main__":
    main(sys.argv[1:])
