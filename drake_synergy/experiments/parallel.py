"""Runs independent jobs in parallel: local processes or a Dask cluster.

Shared by the papers' trial runners (experiments.salvietti.trials and
experiments.ficuciello.trials). A job is a picklable function of plain
arguments; results come back in the order of the arguments, whatever order
the workers finish in, so a seeded run gives the same rows for any number
of workers. ``progress`` names a tqdm progress bar written to stderr.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence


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
    bar = None
    if progress is not None:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc=progress, file=sys.stderr, leave=True)
    try:
        if scheduler is not None:
            from dask.distributed import Client, as_completed

            with Client(scheduler) as client:
                lists = [list(a) for a in argument_lists]
                futures = client.map(function, *lists, pure=True)
                for _ in as_completed(futures):
                    if bar is not None:
                        bar.update()
                return client.gather(futures)
        if workers > 1 and len(jobs) > 1:
            from concurrent.futures import ProcessPoolExecutor, as_completed

            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = [pool.submit(function, *job) for job in jobs]
                for _ in as_completed(futures):
                    if bar is not None:
                        bar.update()
                return [future.result() for future in futures]
        results = []
        for job in jobs:
            results.append(function(*job))
            if bar is not None:
                bar.update()
        return results
    finally:
        if bar is not None:
            bar.close()
