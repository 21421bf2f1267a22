"""Running many trials of either paper: a JSON-lines log that streams and
resumes them, and executors that survive a lost worker (local processes or
a Dask cluster; experiments.parallel.map_jobs runs on them).

The log (``--out FILE.jsonl``) holds one line per finished trial, each with
the arguments that define it (scenario, seed, overrides) and its index. A
rerun with the same arguments reads the log and runs only the missing
indices; a line cut short by a killed run is dropped. Every trial's result
depends on (seed, index) only, so a resumed or re-submitted run summarises
to exactly what an uninterrupted one does.
"""

from __future__ import annotations

import importlib.util
import json
import os
import signal
import sys
from collections.abc import Callable, Iterable
from pathlib import Path

from drake_synergy import outputs, progress

# A TCP connection to the scheduler's address must open within this long
# (s), and the Dask handshake complete within SCHEDULER_TIMEOUT_S: a wrong
# address fails fast (the command's own start-up takes ~2-3 s), with one
# line.
PROBE_TIMEOUT_S = 1.0
SCHEDULER_TIMEOUT_S = 3.0
# Local process pools that break this many times in a row without a
# finished trial in between mean a trial kills its worker: give up.
MAX_BROKEN_POOLS = 3


def normalized(trial: dict) -> dict:
    """The trial as it reads back from JSON (tuples become lists)."""
    return json.loads(json.dumps(trial))


class TrialLog:
    """The JSON-lines file of finished trials of one set of arguments.
    ``kept`` counts the finished trials in it, which an interrupted command
    reports as kept for resume (outputs.note_kept)."""

    def __init__(self, path, key: dict, unit: str | None = None):
        self.path = Path(path)
        self.key = normalized(key)
        # What a line is, for the interruption message: the robustness
        # table's lines are paired variants (its key names the command).
        if unit is None:
            unit = "variant" if self.key.get("command") == "robustness" else "trial"
        self.unit = unit
        self.kept = 0

    def load(self) -> dict[int, dict]:
        """The finished trials by index (the first of duplicates). Drops a
        last line cut short by a killed run; a line of other arguments is a
        ValueError (one file per set of arguments)."""
        if not self.path.exists():
            return {}
        data = self.path.read_bytes()
        end = data.rfind(b"\n") + 1
        if end < len(data):
            # A line cut short by a killed run: drop it, so that the next
            # line starts on its own.
            with open(self.path, "r+b") as file:
                file.truncate(end)
        trials = {}
        for number, line in enumerate(data[:end].decode().splitlines(), start=1):
            if not line.strip():
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                raise ValueError(
                    f"{self.path}:{number} is not a JSON line of a trial"
                ) from None
            key = {name: record.get(name) for name in self.key}
            if key != self.key:
                raise ValueError(
                    f"{self.path} holds trials of other arguments ({key} at "
                    f"line {number}, this run is {self.key}): use another --out"
                )
            trials.setdefault(int(record["trial"]["index"]), record["trial"])
        self.kept = len(trials)
        outputs.note_kept(self.path, self.kept, self.unit)
        return trials

    def append(self, trial: dict) -> None:
        """Appends one finished trial (one line, flushed to disk)."""
        line = json.dumps({**self.key, "trial": trial}) + "\n"
        # Whole line and count together: the interruption message counts
        # exactly the lines on disk.
        with outputs.shielded():
            with open(self.path, "a") as file:
                file.write(line)
                file.flush()
                os.fsync(file.fileno())
            self.kept += 1
            outputs.note_kept(self.path, self.kept, self.unit)


def progress_bar(total: int, initial: int, quiet: bool, desc: str | None = None):
    """A tqdm bar on stderr with an ETA; off with ``quiet`` or when stderr is
    not a terminal (progress.wanted)."""
    from tqdm import tqdm

    return tqdm(
        total=total,
        initial=initial,
        desc=desc,
        unit="job" if desc else "trial",
        file=sys.stderr,
        disable=not progress.wanted(quiet),
    )


def run_serially(job: Callable, indices: Iterable[int], finished: Callable) -> None:
    for index in indices:
        finished(job(index))


def _ignore_ctrl_c() -> None:
    """A worker's start: Ctrl-C (sent to the whole process group by a
    terminal) is the parent's to handle, which stops the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stop_workers(pool) -> None:
    """Ends a pool at once: the queued trials cancelled, the running ones'
    processes terminated (their trials are not kept)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=5)


def run_in_processes(
    job: Callable, indices: list[int], workers: int, finished: Callable
) -> None:
    """Runs ``job(index)`` in ``workers`` local processes; when a worker dies
    (the pool breaks), the trials not finished yet run again in a new pool.
    On Ctrl-C (or any error) the workers stop at once.
    """
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    pending = set(indices)
    broken_in_a_row = 0
    while pending:
        progressed = False
        try:
            pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_ctrl_c)
            try:
                futures = {pool.submit(job, index): index for index in sorted(pending)}
                for future in as_completed(futures):
                    trial = future.result()
                    pending.discard(futures[future])
                    progressed = True
                    finished(trial)
            except BaseException:
                _stop_workers(pool)
                raise
            pool.shutdown()
        except BrokenProcessPool:
            broken_in_a_row = 0 if progressed else broken_in_a_row + 1
            if broken_in_a_row >= MAX_BROKEN_POOLS:
                raise RuntimeError(
                    f"worker processes died {MAX_BROKEN_POOLS} times without "
                    f"finishing a trial; unfinished trials: {sorted(pending)}"
                ) from None


def _unreachable(scheduler: str, reason: str) -> ValueError:
    return ValueError(f"cannot reach the Dask scheduler at {scheduler!r}: {reason}")


# What --scheduler needs and where it comes from (pyproject.toml's extra).
DASK_MISSING = (
    "--scheduler needs dask.distributed: install the cluster extra: "
    "pip install 'drake_synergy[cluster]'"
)


def require_dask() -> None:
    """A one-line ValueError unless dask.distributed can be imported (found,
    not imported: that takes seconds)."""
    for name in ("dask", "distributed"):
        try:
            found = importlib.util.find_spec(name) is not None
        except (ImportError, ValueError):  # a None in sys.modules, a bad parent
            found = False
        if not found:
            raise ValueError(DASK_MISSING)


def probe_scheduler(scheduler: str) -> None:
    """A one-line ValueError unless dask.distributed is installed and,
    within PROBE_TIMEOUT_S, a TCP connection to ``scheduler``
    ([tcp://]host:port) opens."""
    import socket

    require_dask()
    from urllib.parse import urlsplit

    text = scheduler if "://" in scheduler else f"tcp://{scheduler}"
    try:
        parts = urlsplit(text)
        host, port = parts.hostname, parts.port
    except ValueError as error:
        raise _unreachable(scheduler, f"not an address ({error})") from None
    if parts.scheme not in ("tcp", "tls") or not host or port is None:
        raise _unreachable(scheduler, "not a [tcp://]host:port address")
    try:
        socket.create_connection((host, port), timeout=PROBE_TIMEOUT_S).close()
    except OSError as error:
        reason = error.strerror or type(error).__name__
        if isinstance(error, TimeoutError):
            reason = f"no answer within {PROBE_TIMEOUT_S:.0f} s"
        raise _unreachable(scheduler, reason) from None


def connect(scheduler: str):
    """A dask.distributed Client of ``scheduler``, or a one-line ValueError
    within PROBE_TIMEOUT_S + SCHEDULER_TIMEOUT_S."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise ValueError(DASK_MISSING) from None
    probe_scheduler(scheduler)
    try:
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
    except Exception as error:  # anything that is not a Dask scheduler
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise _unreachable(
            scheduler, f"no Dask scheduler answers ({reason[:200]})"
        ) from None


def run_on_dask(
    job: Callable, indices: list[int], scheduler: str, finished: Callable
) -> None:
    """Runs ``job(index)`` on a Dask cluster. A task on a worker that dies is
    run again on another (the scheduler's own rescheduling; and up to 2
    retries of a task that raised), and each result is taken once."""
    from dask.distributed import as_completed

    with connect(scheduler) as client:
        futures = client.map(job, indices, pure=True, retries=2)
        for future in as_completed(futures):
            finished(future.result())


def run_logged(
    job: Callable,
    todo: list[int],
    done: dict[int, dict],
    *,
    total: int,
    log: TrialLog | None = None,
    workers: int = 1,
    scheduler: str | None = None,
    quiet: bool = True,
) -> None:
    """Runs ``job(index)`` for every index of ``todo``: serially, in
    ``workers`` local processes, or on the Dask ``scheduler``. Each finished
    result (a dict with its "index") is kept in ``done`` (the first of a
    re-run's duplicates), appended to ``log`` and counted on a progress bar
    of ``total`` (unless ``quiet``)."""
    bar = progress_bar(total, total - len(todo), quiet)

    def finished(result):
        result = normalized(result)
        if result["index"] in done:
            return  # a re-run of a job taken already
        done[result["index"]] = result
        if log is not None:
            log.append(result)
        bar.update()

    try:
        if not todo:
            pass
        elif scheduler is not None:
            run_on_dask(job, todo, scheduler, finished)
        elif workers > 1:
            run_in_processes(job, todo, workers, finished)
        else:
            run_serially(job, todo, finished)
    finally:
        bar.close()
