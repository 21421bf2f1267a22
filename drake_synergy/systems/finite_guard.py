"""Stops a simulation before a non-finite command reaches the plant."""

from __future__ import annotations

import numpy as np


class NonFiniteCommandError(RuntimeError):
    """A controller produced NaN or Inf."""


def check_finite(values, *, system, port: str, context) -> None:
    """Raises NonFiniteCommandError naming ``system``, ``port`` and the
    simulated time when ``values`` holds NaN or Inf (controllers call it on
    their command before it can reach a plant)."""
    if not np.all(np.isfinite(values)):
        bad = np.flatnonzero(~np.isfinite(values)).tolist()
        raise NonFiniteCommandError(
            f"{system.get_name() or type(system).__name__}.{port} holds a "
            f"non-finite value at t = {context.get_time():.4f} s (entries {bad}); "
            "stopping before any command reaches the plant"
        )
