"""Runs independent jobs in parallel: local processes or a Dask cluster.

Shared by the papers' trial runners (experiments.salvietti.trials and
experiments.ficuciello.trials) and built on trial_runner's executors, so
that both survive a lost worker (its jobs run again elsewhere) and a bad
scheduler address fails within seconds with one line. A job is a picklable
function of plain arguments; results come back in the order of the
arguments, whatever order the workers finish in, so a seeded run gives the
same rows for any number of workers. ``progress`` labels a tqdm bar on
stderr (None: no bar; there is none either when stderr is no terminal).
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

from drake_synergy.experiments import trial_runner


def _indexed(function: Callable, jobs: list, index: int):
    """(index, function(*jobs[index])): a job that says which it was."""
    return index, function(*jobs[index])


def map_jobs(
    function: Callable,
    *argument_lists: Sequence,
    workers: int = 1,
    scheduler: str | None = None,
    progress: str | None = None,
) -> list:
    """[function(*args) for args in zip(*argument_lists)], run in ``workers``
    local processes (1: in this process), or on the Dask cluster at
    ``scheduler``; with a tqdm bar labelled ``progress`` on stderr."""
    jobs = list(zip(*argument_lists, strict=True))
    if scheduler is not None:
        trial_runner.probe_scheduler(scheduler)  # a bad address fails fast
    results: dict[int, object] = {}
    bar = trial_runner.progress_bar(len(jobs), 0, progress is None, desc=progress)

    def finished(indexed) -> None:
        index, result = indexed
        if index not in results:  # a re-run of a job taken already
            results[index] = result
            bar.update()

    job = functools.partial(_indexed, function, jobs)
    indices = list(range(len(jobs)))
    try:
        if scheduler is not None:
            trial_runner.run_on_dask(job, indices, scheduler, finished)
        elif workers > 1 and len(jobs) > 1:
            trial_runner.run_in_processes(job, indices, workers, finished)
        else:
            trial_runner.run_serially(job, indices, finished)
    finally:
        bar.close()
    return [results[index] for index in indices]
