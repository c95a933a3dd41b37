"""Locating an event inside a communication step from trial steps of the rolled-back system.

Both functions work on the step offset ``s`` in ``(0, h]`` from the start of the step: a
trial restores the saved FMU states, steps by ``s`` and reports the indicator. They return
the upper end ``b`` of a bracket ``[a, b]`` of width ``<= tol`` in which the event lies, with
the event present at ``b`` (so that the system continued from ``b`` has seen it).

* :func:`locate_crossing`: a continuous indicator ``g(s)`` (a connected output minus its
  threshold) with ``g(0) < 0 <= g(h)``; the Illinois variant of regula falsi (Dowell &
  Jarratt 1971) keeps the bracket and converges superlinearly on a smooth ``g``; a trial
  that does not halve the bracket twice in a row is followed by a bisection, and trial points
  are kept ``tol/2`` inside the bracket, so it always closes.
* :func:`locate_flip`: a discrete indicator (a connected Boolean changed), by bisection.
"""

from __future__ import annotations

import math
from collections.abc import Callable

__all__ = ["locate_crossing", "locate_flip"]


def _check(h: float, tol: float) -> None:
    if not (h > 0.0 and math.isfinite(h)):
        raise ValueError(f"step h = {h!r} must be > 0 and finite")
    if not (tol > 0.0 and math.isfinite(tol)):
        raise ValueError(f"event tolerance = {tol!r} must be > 0 and finite")


def locate_crossing(g: Callable[[float], float], h: float, g0: float, gh: float, tol: float,
                    max_trials: int = 60) -> tuple[float, int]:
    """Offset ``b`` with ``g(b) >= 0`` and a point ``a >= b - tol`` with ``g(a) < 0`` (or
    ``a = 0``), and the number of trials of ``g``; needs ``g0 < 0 <= gh``."""
    _check(h, tol)
    if not (g0 < 0.0 <= gh):
        raise ValueError(f"no crossing to locate: g(0) = {g0!r}, g(h) = {gh!r}")
    a, b, ga, gb = 0.0, float(h), float(g0), float(gh)
    trials, side, slow = 0, 0, 0
    while b - a > tol and trials < max_trials:
        width = b - a
        if slow >= 2:
            s = 0.5 * (a + b)
            slow = 0
        else:
            s = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
        s = min(max(s, a + 0.5 * tol), b - 0.5 * tol)
        gs = float(g(s))
        trials += 1
        if not math.isfinite(gs):
            raise ValueError(f"event indicator is {gs!r} at offset {s!r} s")
        if gs >= 0.0:
            b, gb = s, gs
            if side == +1:
                ga *= 0.5  # Illinois: halve the stale end's value
            side = +1
        else:
            a, ga = s, gs
            if side == -1:
                gb *= 0.5
            side = -1
        slow = slow + 1 if (b - a) > 0.5 * width else 0
    return b, trials


def locate_flip(flipped: Callable[[float], bool], h: float, tol: float,
                max_trials: int = 80) -> tuple[float, int]:
    """Offset ``b`` at which ``flipped`` is true with ``flipped(b - tol)`` false (or 0), by
    bisection, and the number of trials; ``flipped(h)`` is assumed true."""
    _check(h, tol)
    a, b, trials = 0.0, float(h), 0
    while b - a > tol and trials < max_trials:
        s = 0.5 * (a + b)
        trials += 1
        if flipped(s):
            b = s
        else:
            a = s
    return b, trials
