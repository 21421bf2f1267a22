"""Closed loop against its physics alone, alternated: what every overhead
benchmark shares (this machine is noisy, so the pairs alternate and the
figures are medians with their min-max)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def alternate(
    scenario,
    closed_loop: Callable,
    replay: Callable,
    repeats: int,
    details: dict | None = None,
    error_name: str = "state_error",
) -> tuple[float, float]:
    """(median overhead ratio, median real-time factor) of ``repeats``
    alternating pairs over ``scenario.duration``: ``closed_loop(scenario)``
    → (wall s, record, final state) and ``replay(scenario, *record)`` →
    (wall s, final state). ``details`` (if given) gets the wall times, the
    ratio's and the real-time factor's min-max and the largest final-state
    difference under ``error_name``."""
    closed, replayed, errors = [], [], []
    for _ in range(repeats):
        wall, record, x_closed = closed_loop(scenario)
        closed.append(wall)
        wall_replay, x_replay = replay(scenario, *record)
        replayed.append(wall_replay)
        errors.append(float(np.abs(x_closed - x_replay).max()))
    ratios = np.array(closed) / np.array(replayed)
    rtfs = scenario.duration / np.array(closed)
    if details is not None:
        details.update(
            {
                "closed_s": closed,
                "replay_s": replayed,
                "ratio_min_max": [float(ratios.min()), float(ratios.max())],
                "rtf_min_max": [float(rtfs.min()), float(rtfs.max())],
                error_name: max(errors),
            }
        )
    return float(np.median(ratios)), float(np.median(rtfs))
