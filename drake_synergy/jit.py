"""The one place the package compiles its per-tick maths (numba).

Every kernel is decorated with `kernel`: ``numba.njit(cache=True)``, so the
first run after install compiles (a few seconds in all) and later runs load
the machine code from the cache. ``NUMBA_DISABLE_JIT=1`` runs the very same
functions as plain Python (for debugging and coverage).

numba writes its cache next to the source (``__pycache__``). A read-only
install (a system site-packages, a container image) cannot, so before numba
is configured this module points ``NUMBA_CACHE_DIR`` at a writable per-user
directory: ``$XDG_CACHE_HOME/drake_synergy/numba`` (default ``~/.cache``),
else one under the system's temporary directory. A ``NUMBA_CACHE_DIR`` set
by the user is left alone.

Kernels are plain, stateless functions on contiguous float64 arrays (and
ints/floats); the public functions that call them check their arguments
once.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

_PACKAGE_DIR = Path(__file__).resolve().parent


def _writable(directory: Path) -> bool:
    """True when a file can be created in ``directory`` (created if needed)."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError:
        return False
    return True


def user_cache_dir() -> Path:
    """The writable per-user numba cache used when the package is read-only."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(
        os.path.expanduser("~"), ".cache"
    )
    candidate = Path(base) / "drake_synergy" / "numba"
    if _writable(candidate):
        return candidate
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"drake_synergy-numba-{uid}"


def _configure_cache() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    if _writable(_PACKAGE_DIR / "__pycache__"):
        return
    os.environ["NUMBA_CACHE_DIR"] = str(user_cache_dir())
    if "numba" in sys.modules:
        # numba read its environment at import: read it again.
        from numba.core import config

        config.reload_config()


_configure_cache()

import numba  # noqa: E402  (after the cache directory is set)

# numba's own switch (NUMBA_DISABLE_JIT=1): the kernels then run as Python.
JIT_DISABLED = bool(numba.config.DISABLE_JIT)


def kernel(function):
    """Compiles ``function`` in nopython mode with an on-disk cache."""
    return numba.njit(cache=True, nogil=True)(function)
