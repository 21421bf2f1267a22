"""Argument checks shared by the math modules: clear errors that name the
argument and the shape it must have."""

from __future__ import annotations

import numpy as np


def points(value, name="points") -> np.ndarray:
    """``value`` as a finite (n, 3) array, n >= 1."""
    value = np.asarray(value, dtype=float)
    if value.ndim != 2 or value.shape[1] != 3 or value.shape[0] < 1:
        raise ValueError(
            f"{name} must have shape (n, 3) with n >= 1, got {value.shape}"
        )
    if not np.all(np.isfinite(value)):
        raise ValueError(f"{name} must be finite")
    return value


def vector(value, name, size) -> np.ndarray:
    """``value`` as a finite (size,) array."""
    value = np.asarray(value, dtype=float)
    if value.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), got {value.shape}")
    if not np.all(np.isfinite(value)):
        raise ValueError(f"{name} must be finite")
    return value


def matrix(value, name, rows=None, cols=None) -> np.ndarray:
    """``value`` as a finite 2-D array with the given rows/cols (None: any)."""
    value = np.asarray(value, dtype=float)
    if (
        value.ndim != 2
        or (rows is not None and value.shape[0] != rows)
        or (cols is not None and value.shape[1] != cols)
    ):
        expected = f"({'m' if rows is None else rows}, {'n' if cols is None else cols})"
        raise ValueError(f"{name} must have shape {expected}, got {value.shape}")
    if not np.all(np.isfinite(value)):
        raise ValueError(f"{name} must be finite")
    return value


def nonempty_matrix(value, name, shape, min_rows=1) -> np.ndarray:
    """``value`` as a finite 2-D array of at least ``min_rows`` rows and one
    column; ``shape`` words that rule for the error, e.g. "(m, n) with
    m >= 2"."""
    value = np.asarray(value, dtype=float)
    if value.ndim != 2 or value.shape[0] < min_rows or value.shape[1] < 1:
        raise ValueError(f"{name} must have shape {shape}, got {value.shape}")
    if not np.all(np.isfinite(value)):
        raise ValueError(f"{name} must be finite")
    return value
