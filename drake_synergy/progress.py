"""Progress bars on stderr (tqdm) for the long commands: on only when stderr
is a terminal and the user did not ask for --quiet."""

from __future__ import annotations

import sys


def wanted(quiet: bool = False, stream=None) -> bool:
    """Whether to draw a bar: not ``quiet`` and ``stream`` (default stderr)
    is a terminal."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return not quiet and bool(isatty and isatty())


def counter(total: int, *, desc: str, unit: str, enabled: bool, file=None):
    """A tqdm bar counting ``total`` items (runs, trials, benchmarks), or a
    no-op stand-in when not ``enabled``."""
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, file=file or sys.stderr)


class SimulationBar:
    """A bar of simulated seconds: ``advance_to(t)`` sets it to time t,
    clamped to [0, duration] (floating-point steps that sum past the
    duration neither clamp the bar's fraction nor make its ETA negative)."""

    def __init__(self, duration: float, *, enabled: bool, desc=None, file=None):
        self._duration = float(duration)
        self._bar = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(
                total=self._duration,
                desc=desc,
                file=file or sys.stderr,
                bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} sim s "
                "[{elapsed}<{remaining}]",
            )

    def advance_to(self, t: float) -> None:
        if self._bar is None:
            return
        self._bar.n = min(max(float(t), 0.0), self._duration)
        self._bar.refresh()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()

    @property
    def n(self) -> float:
        return 0.0 if self._bar is None else self._bar.n


class _NoBar:
    def update(self, n=1):
        del n

    def set_postfix_str(self, text):
        del text

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


class StageBar:
    """A bar over named stages: calling it with a stage's name completes the
    previous stage and shows the new one (a ``progress(message)`` callback);
    more calls than ``total`` stages do not overrun the bar."""

    def __init__(self, total: int, *, desc: str, enabled: bool, file=None):
        self._total = total
        self._started = 0
        self._bar = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(
                total=total, desc=desc, unit="stage", file=file or sys.stderr
            )

    def __call__(self, message: str) -> None:
        if self._bar is None:
            return
        if self._started:
            self._bar.n = min(self._started, self._total)
        self._started += 1
        self._bar.set_postfix_str(message.strip(" ."))

    def close(self) -> None:
        if self._bar is not None:
            self._bar.n = self._total
            self._bar.close()
