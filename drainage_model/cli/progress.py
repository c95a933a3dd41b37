"""Progress of a long run on stderr: a bar on a terminal, a line every few seconds in a log."""

from __future__ import annotations

import time
from typing import Any, TextIO

from ..scenario.parameters import Scenario
from .common import PROG


class ProgressBar:
    """Progress callback ``f(t_current, t_end)`` drawing a bar on a TTY stream.

    Nothing is drawn during the first ``delay`` seconds (short runs stay silent); redraws are
    throttled to ``interval`` seconds. ``total`` (the protocol's end time) is used instead of the
    per-segment ``t_end`` the solver passes, so that the bar runs once from 0 to 100 %.
    """

    def __init__(self, stream: TextIO, total: float, *, delay: float = 1.0,
                 interval: float = 0.1, width: int = 30) -> None:
        self.stream = stream
        self.total = float(total)
        self.delay = delay
        self.interval = interval
        self.width = width
        self._start = time.monotonic()
        self._last = -float("inf")
        self._drawn = 0
        self.scenario: Scenario | None = None

    def forecast(self, forecast: Any) -> None:
        """A run forecast to be long: its one-line note, before the bar is drawn."""
        _forecast_note(self.stream, forecast, self.scenario)

    def __call__(self, t_current: float, t_end: float) -> None:
        now = time.monotonic()
        elapsed = now - self._start
        if elapsed < self.delay or now - self._last < self.interval:
            return
        self._last = now
        total = max(self.total, float(t_end)) or 1.0
        frac = min(max(float(t_current) / total, 0.0), 1.0)
        filled = int(round(frac * self.width))
        line = (f"[{'#' * filled}{'.' * (self.width - filled)}] {100 * frac:5.1f} %  "
                f"t = {t_current:.4g} / {total:.4g} s  ({elapsed:.0f} s)")
        self.stream.write("\r" + line.ljust(self._drawn))
        self.stream.flush()
        self._drawn = len(line)

    def close(self) -> None:
        """Erase the bar (if one was drawn)."""
        if self._drawn:
            self.stream.write("\r" + " " * self._drawn + "\r")
            self.stream.flush()
            self._drawn = 0


def _forecast_note(stream: TextIO, forecast: Any, scenario: Scenario | None) -> None:
    """Print the one-line note of a run forecast to last long, take much memory or write
    many rows (:class:`~drainage_model.solver.forecast.Forecast`), before it starts."""
    if scenario is not None and forecast.is_long():
        stream.write(f"{PROG}: note: {forecast.message(scenario)}\n")
        stream.flush()


class ProgressLog:
    """Progress callback ``f(t_current, t_end)`` for a stream that is not a terminal (a log
    file, a CI job): one line ``drainage: progress: ...`` every ``interval`` seconds, the first
    after ``interval`` (short runs stay silent); ``clock`` is the time source (tests)."""

    def __init__(self, stream: TextIO, total: float, *, interval: float = 10.0,
                 clock=time.monotonic, scenario: Scenario | None = None) -> None:
        self.stream, self.total, self.interval, self.clock = stream, float(total), interval, clock
        self.scenario = scenario
        self._start = clock()
        self._last = self._start

    def forecast(self, forecast: Any) -> None:
        _forecast_note(self.stream, forecast, self.scenario)

    def __call__(self, t_current: float, t_end: float) -> None:
        now = self.clock()
        if now - self._last < self.interval:
            return
        self._last = now
        total = max(self.total, float(t_end)) or 1.0
        frac = min(max(float(t_current) / total, 0.0), 1.0)
        elapsed = now - self._start
        self.stream.write(f"{PROG}: progress: {100 * frac:.1f} %, t = {t_current:.4g} / "
                          f"{total:.4g} s ({elapsed:.0f} s elapsed)\n")
        self.stream.flush()

    def close(self) -> None:
        """Nothing to erase (the lines stay in the log)."""
