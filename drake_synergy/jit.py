"""The one place the package compiles its per-tick maths (numba).

Every kernel is decorated with `kernel`: ``numba.njit(cache=True)``, so the
first run after install compiles what it calls, each kernel once
(``drake-synergy run sipc_ball_grasp``: 21-50 s from an empty cache against
3-6 s warm, the README; numba's cost is per kernel, benchmarks/README.md) and
later runs load the machine code from the cache (~0.35 s).
``NUMBA_DISABLE_JIT=1`` runs the very same functions as plain Python (for
debugging and coverage).

numba writes its cache next to the source (``__pycache__``). A read-only
install (a system site-packages, a container image) cannot, so before numba
is configured this module points ``NUMBA_CACHE_DIR`` at a writable per-user
directory: ``$XDG_CACHE_HOME/drake_synergy/numba`` (default ``~/.cache``),
else one under the system's temporary directory. A ``NUMBA_CACHE_DIR`` set
by the user is left alone.

numba checks a cached kernel against its own source file only: a kernel
that calls one from another module keeps its cached code after that other
module is edited. So the cache this module manages (``__pycache__``, or the
per-user directory) carries a stamp, the SHA-256 of every module that
defines kernels; when the sources differ from the stamp (an edited checkout,
an upgrade in place) the package's cached kernels are deleted before any of
them loads, and everything compiles afresh. A cache under a
``NUMBA_CACHE_DIR`` of the user's is the user's to clear.

Kernels are plain, stateless functions on contiguous float64 arrays (and
ints/floats); the public functions that call them check their arguments
once.
"""

from __future__ import annotations

import hashlib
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


STAMP_NAME = "kernel-sources.sha256"


def kernel_sources_digest(package_dir: Path = _PACKAGE_DIR) -> str:
    """SHA-256 of the package's modules that define kernels (path and text)."""
    digest = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        text = path.read_bytes()
        if b"@kernel" in text:
            digest.update(path.relative_to(package_dir).as_posix().encode())
            digest.update(b"\0")
            digest.update(text)
    return digest.hexdigest()


def _drop_stale_cache(cache_root: Path, stamp: Path) -> None:
    """Deletes the numba cache files below ``cache_root`` unless ``stamp``
    holds the current kernel_sources_digest, then writes it."""
    current = kernel_sources_digest()
    try:
        if stamp.read_text().strip() == current:
            return
    except OSError:
        pass
    for pattern in ("*.nbi", "*.nbc"):
        for path in cache_root.rglob(pattern):
            path.unlink(missing_ok=True)
    temporary = stamp.with_name(f"{stamp.name}.{os.getpid()}.tmp")
    try:
        temporary.write_text(current + "\n")
        temporary.replace(stamp)  # atomic: no half-written stamp
    except OSError:
        temporary.unlink(missing_ok=True)


def _configure_cache() -> None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    pycache = _PACKAGE_DIR / "__pycache__"
    if _writable(pycache):
        _drop_stale_cache(_PACKAGE_DIR, pycache / STAMP_NAME)
        return
    directory = user_cache_dir()
    directory.mkdir(parents=True, exist_ok=True)
    _drop_stale_cache(directory, directory / STAMP_NAME)
    os.environ["NUMBA_CACHE_DIR"] = str(directory)
    if "numba" in sys.modules:
        # numba read its environment at import: read it again.
        from numba.core import config

        config.reload_config()


if os.environ.get("NUMBA_DISABLE_JIT", "0") in ("", "0"):
    _configure_cache()

import numba  # noqa: E402  (after the cache directory is set)

# numba's own switch (NUMBA_DISABLE_JIT=1): the kernels then run as Python.
JIT_DISABLED = bool(numba.config.DISABLE_JIT)


def kernel(function):
    """Compiles ``function`` in nopython mode with an on-disk cache."""
    return numba.njit(cache=True, nogil=True)(function)


def readonly(array):
    """``array`` as a read-only view (itself if already read-only).

    numba compiles a kernel once per argument type, and a read-only array
    (a Drake state's value) is another type than a writable one: inputs
    that may come either way are passed read-only, so that each kernel has
    one specialisation to compile."""
    if array.flags.writeable:
        array = array.view()
        array.flags.writeable = False
    return array
