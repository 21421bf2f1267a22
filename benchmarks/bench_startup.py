"""The command line's start-up: the wall time of ``drake-synergy --help`` in
a fresh process, what every command pays before its own work (the
experiments, pydrake and scipy are imported only by the commands that use
them)."""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path


def command() -> list[str]:
    """The installed script beside this Python, else the module."""
    script = Path(sys.executable).with_name("drake-synergy")
    if script.is_file():
        return [str(script)]
    return [sys.executable, "-m", "drake_synergy.apps.main"]


def help_seconds(runs: int = 5) -> dict:
    """Median, min and max wall time (s) of ``runs`` ``--help`` runs, after
    one unmeasured run (that reads the files into the disk cache)."""
    argv = [*command(), "--help"]
    subprocess.run(argv, capture_output=True, check=True)
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        subprocess.run(argv, capture_output=True, check=True)
        times.append(time.perf_counter() - start)
    return {
        "median": statistics.median(times),
        "min": min(times),
        "max": max(times),
        "runs": runs,
    }


if __name__ == "__main__":
    print(help_seconds())
