"""A command's output files, written whole and all together, and a Ctrl-C
that says exactly which of them exist.

Outside a command (library use, tests) ``write_atomically`` writes a
temporary file beside the path and renames it over at once. Inside
``collecting()`` (drake-synergy's main wraps every command in it) the
rename waits: every output stays a temporary file, and a new output folder
(``staged_folder``) a temporary folder, until ``commit()`` renames them all
into place together, with Ctrl-C held off. An interrupted command's
temporary files are removed; ``report()`` then names what exists: nothing,
the files committed, or the trials that a JSON-lines log (``--out``) keeps
for resume (``note_kept``).

Ctrl-C itself (``install_handler``): SIGINT raises KeyboardInterrupt while
the command runs, is held back inside ``shielded()`` blocks (a rename, a
log line) until their end, and is only recorded once the command stops, so
that the clean-up and the message are never cut short. Light on purpose
(no numpy, no pydrake): main imports it before anything heavy.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import shutil
import signal
import sys
import tempfile
import threading
from pathlib import Path


@dataclasses.dataclass
class _Session:
    # (temporary, final) paths of files and folders not renamed yet.
    staged: list = dataclasses.field(default_factory=list)
    # Final paths renamed into place (complete), in order.
    written: list = dataclasses.field(default_factory=list)
    # Folders made for this command's files: removed again if left empty.
    made: list = dataclasses.field(default_factory=list)
    # {log path: (finished runs in it, "trial" | "variant")}.
    kept: dict = dataclasses.field(default_factory=dict)


_session: _Session | None = None
# "off" (no handler of ours), "running" (Ctrl-C raises), "stopping" (Ctrl-C
# is recorded only: the command is cleaning up or reporting).
_state = "off"
_interrupted = False
_shield_depth = 0
_pending = False


# --- Ctrl-C ------------------------------------------------------------------


# Inside code that must not be cut (_called_back) Ctrl-C is retried this
# often (s) instead.
_RETRY_S = 0.05


def _on_sigint(signum, frame) -> None:
    global _interrupted, _pending
    del signum
    _interrupted = True
    if _state != "running":
        return
    if _shield_depth:
        _pending = True
        return
    if _called_back(frame):
        # C++ that called this Python code would turn the exception into a
        # logged stack (pydrake's module initialisation, Drake's log sink)
        # or an ImportError: interrupt once the call is over.
        _interrupt_later()
        return
    raise KeyboardInterrupt


def _called_back(frame) -> bool:
    """Whether ``frame`` runs inside Python code that C++ called and whose
    exceptions it swallows: an extension module's initialisation (pydrake's
    runs Python; the exception becomes a logged stack or an ImportError) or
    logging (Drake logs through Python's; the exception becomes a LOG
    ERROR). An import of Python modules alone may be cut."""
    from importlib.machinery import ExtensionFileLoader

    logging = sys.modules.get("logging")
    logging_folder = os.path.dirname(logging.__file__) + os.sep if logging else None
    while frame is not None:
        name = frame.f_code.co_filename
        if name.startswith("<frozen importlib") and isinstance(
            frame.f_locals.get("self"), ExtensionFileLoader
        ):
            return True
        if logging_folder and name.startswith(logging_folder):
            return True
        frame = frame.f_back
    return False


def _interrupt_main() -> None:
    import _thread

    _thread.interrupt_main()


def _interrupt_later() -> None:
    """Interrupts the main thread again in _RETRY_S, from a daemon timer."""
    timer = threading.Timer(_RETRY_S, _interrupt_main)
    timer.daemon = True
    timer.start()


def _unraisable(hook):
    """sys.unraisablehook that keeps quiet about a KeyboardInterrupt lost in
    a __del__ or a callback and raises it again in the main thread."""

    def quiet(unraisable) -> None:
        if isinstance(unraisable.exc_value, KeyboardInterrupt):
            if _state == "running":
                # After the hook returns: raised inside it, the interrupt
                # would itself be an unraisable exception (printed, lost).
                _interrupt_later()
            return
        hook(unraisable)

    return quiet


def install_handler():
    """Installs the Ctrl-C handler (main thread only); returns what to hand
    to ``restore_handler``."""
    global _state, _interrupted, _pending
    if threading.current_thread() is not threading.main_thread():
        return None
    previous = (signal.getsignal(signal.SIGINT), sys.unraisablehook)
    _state, _interrupted, _pending = "running", False, False
    sys.unraisablehook = _unraisable(sys.unraisablehook)
    signal.signal(signal.SIGINT, _on_sigint)
    return previous


def stop() -> None:
    """From now on Ctrl-C is recorded, never raised."""
    global _state
    if _state == "running":
        _state = "stopping"


def ignore_from_now() -> None:
    """Ctrl-C is ignored from now on, also while Python shuts down (whose
    clean-up puts a handler of Python's own back, but not an ignore)."""
    stop()
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def restore_handler(previous) -> None:
    global _state
    _state = "off"
    if previous is not None:
        signal.signal(signal.SIGINT, previous[0])
        sys.unraisablehook = previous[1]


def interrupted() -> bool:
    """Whether a Ctrl-C arrived since install_handler."""
    return _interrupted


@contextlib.contextmanager
def shielded():
    """A block that Ctrl-C does not cut: an interrupt inside it is raised
    at its end."""
    global _shield_depth, _pending
    _shield_depth += 1
    try:
        yield
    finally:
        _shield_depth -= 1
    if _shield_depth == 0 and _pending and _state == "running":
        _pending = False
        raise KeyboardInterrupt


# --- output files --------------------------------------------------------------


@contextlib.contextmanager
def collecting():
    """Holds back the renames of the outputs written inside it until
    ``commit()``; on the way out removes whatever was not committed."""
    global _session
    outer, _session = _session, _Session()
    try:
        yield _session
    finally:
        session, _session = _session, outer
        _discard(session)


def _discard(session: _Session) -> None:
    for temporary, _ in reversed(session.staged):
        if temporary.is_dir():
            shutil.rmtree(temporary, ignore_errors=True)
        else:
            temporary.unlink(missing_ok=True)
    session.staged.clear()
    for folder in reversed(session.made):
        with contextlib.suppress(OSError):
            folder.rmdir()  # only when empty


def commit() -> list[Path]:
    """Renames every staged output into place, together, Ctrl-C held off
    (a Ctrl-C that arrived before is raised instead: nothing is renamed).
    Returns the paths written in this command so far."""
    session = _session
    if session is None:
        return []
    if _interrupted and _state == "running":
        raise KeyboardInterrupt
    with shielded():
        while session.staged:
            temporary, final = session.staged[0]
            _rename_into_place(temporary, final)
            session.staged.pop(0)
            if final not in session.written:
                session.written.append(final)
        session.made.clear()
    return list(session.written)


def _rename_into_place(temporary: Path, final: Path) -> None:
    if temporary.is_dir() and final.is_dir():
        # The folder appeared meanwhile: move the files in one by one.
        for item in temporary.iterdir():
            os.replace(item, final / item.name)
        temporary.rmdir()
        return
    os.replace(temporary, final)


def _staging() -> bool:
    """Whether renames wait for commit() (inside collecting())."""
    return _session is not None


def _new_temporary(path: Path, folder: bool = False) -> Path:
    """A temporary file (or folder) beside ``path``, registered for removal
    before it can hold anything."""
    parent = path.parent if str(path.parent) else Path(".")
    with shielded():
        if folder:
            temporary = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=parent))
        else:
            fd, name = tempfile.mkstemp(prefix=f".{path.name}.", dir=parent)
            os.close(fd)
            temporary = Path(name)
        if _session is not None:
            _session.staged.append((temporary, path))
    umask = os.umask(0)
    os.umask(umask)
    # mkstemp makes 0600, mkdtemp 0700: give the usual permissions.
    os.chmod(temporary, (0o777 if folder else 0o666) & ~umask)
    return temporary


def _inside_staged_folder(path: Path) -> bool:
    if _session is None:
        return False
    folders = [t for t, _ in _session.staged if t.is_dir()]
    parent = path.parent.resolve()
    return any(parent == f.resolve() or f.resolve() in parent.parents for f in folders)


def write_atomically(path: str | os.PathLike, data: str | bytes) -> Path:
    """Writes ``data`` to a temporary file beside ``path`` and renames it
    over: at once, or inside collecting() at commit() (a file inside a
    staged folder: at once, the folder's rename publishes it)."""
    path = Path(path)
    staged = _staging() and not _inside_staged_folder(path)
    temporary = _new_temporary(path)
    try:
        mode = "wb" if isinstance(data, bytes) else "w"
        with open(temporary, mode) as file:
            file.write(data)
        if not staged:
            with shielded():
                os.replace(temporary, path)
                _forget(temporary)
    except BaseException:
        if not staged:
            temporary.unlink(missing_ok=True)
            _forget(temporary)
        raise
    return path


def _forget(temporary: Path) -> None:
    if _session is not None:
        _session.staged[:] = [(t, f) for t, f in _session.staged if t != temporary]


def staged_folder(path: str | os.PathLike) -> Path:
    """The folder to write a folder output ``path``'s files into: ``path``
    itself if it exists (its files are staged one by one), else ``path``
    made now, or inside collecting() a temporary folder beside it that
    commit() renames to ``path``."""
    path = Path(path)
    if path.is_dir():
        return path
    if not _staging():
        path.mkdir(parents=True, exist_ok=True)
        return path
    return _new_temporary(path, folder=True)


def made_folder(path: str | os.PathLike) -> None:
    """Notes a folder made up front for this command's files: removed again,
    if empty, when the command ends without committing."""
    if _session is not None:
        _session.made.append(Path(path))


def note_written(paths) -> None:
    """Notes outputs that a command put into place itself (complete)."""
    if _session is not None:
        _session.written.extend(Path(p) for p in paths)


def note_kept(path: str | os.PathLike, count: int, unit: str = "trial") -> None:
    """Notes that the JSON-lines log ``path`` holds ``count`` finished runs
    (kept for a resume, whatever happens next)."""
    if _session is not None:
        _session.kept[Path(path)] = (count, unit)


def check_writable(path: str | os.PathLike, field: str = "path") -> Path:
    """The output path, after checking that its folder exists and that a
    file can be made in it (a temporary file is created and removed)."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise ValueError(f"{field} must be a file path, got the folder {path}")
    if not folder.is_dir():
        raise ValueError(f"{field}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK):
        raise ValueError(f"{field}: folder {folder} is not writable")
    try:
        with shielded():
            fd, probe = tempfile.mkstemp(prefix=f".{path.name}.", dir=folder)
            os.close(fd)
            os.unlink(probe)
    except OSError as error:
        reason = error.strerror or type(error).__name__
        raise ValueError(
            f"{field}: cannot write {path} (folder {folder}: {reason})"
        ) from None
    return path


def check_writable_folder(path: str | os.PathLike, field: str = "path") -> Path:
    """The output folder, after checking that it is one (or can be made: its
    parent folder exists) and that files can be made in it."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{field} must be a folder, got the file {path}")
    # An existing folder must be writable; a new one needs its parent.
    check_writable(path / ".probe" if path.exists() else path, field)
    return path


def report() -> str:
    """What exists after an interruption: "nothing written", the outputs
    written in full, the finished runs a log keeps for resume."""
    session = _session
    if session is None:
        return "nothing written"
    parts = []
    if session.written:
        names = [f"{p}/" if p.is_dir() else str(p) for p in session.written]
        parts.append("written in full: " + ", ".join(names))
    for path, (count, unit) in session.kept.items():
        if count:
            plural = "" if count == 1 else "s"
            parts.append(
                f"{count} finished {unit}{plural} kept in {path} for resume "
                "(run the same command again to go on)"
            )
    if not parts:
        return "nothing written"
    if not session.written:
        parts.append("nothing else written")
    return "; ".join(parts)
