"""Adaptive explicit Runge-Kutta for one scalar ODE ``y' = f(t, y)``, with a crossing event.

The rigid wall's scalar ODE (:mod:`.rigid_shortcut`) is smooth and, on the drainage time
scale, not stiff; this integrator keeps it free of ``scipy.integrate`` (whose import costs
more than the whole run). Method: Dormand & Prince's 5(4) pair (J. R. Dormand, P. J. Prince,
J. Comput. Appl. Math. 6, 19 (1980); coefficients as in Hairer, Nørsett & Wanner, *Solving
Ordinary Differential Equations I*, 2nd ed., Springer 1993, Table II.5.2), local
extrapolation (the 5th-order solution is kept), first-same-as-last, the standard controller
``h_new = h min(5, max(0.2, 0.9 err^(-1/5)))`` on ``err = |e|/(atol + rtol max(|y|, |y_new|))``.
The outputs are hit exactly (the step is clipped to the next output time). A down-crossing of
``y = level`` is located by Brent's method on ``s -> (one step of size s from the step's
start)``, i.e. to the step's own local accuracy. A step whose stages leave the domain of ``f``
(a non-finite value) is rejected and quartered.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..physics.root_finding import brentq

__all__ = ["ScalarSolution", "StepLimitReached", "integrate_scalar"]

_C = (0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0)
_A = ((),
      (1 / 5,),
      (3 / 40, 9 / 40),
      (44 / 45, -56 / 15, 32 / 9),
      (19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729),
      (9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656))
_B = (35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84)
#: 5th- minus 4th-order weights (the 7th stage, FSAL, has weight -1/40 in the difference)
_E = (71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525)
_E7 = -1 / 40


class StepLimitReached(RuntimeError):
    """More than ``max_steps`` steps: the problem is stiff for an explicit method."""


@dataclass(frozen=True)
class ScalarSolution:
    """Values at the output times reached, the first event (or None) and the work done."""

    t: np.ndarray
    y: np.ndarray
    t_event: float | None
    y_event: float | None
    nfev: int
    steps: int
    y_end: float


def _step(f, t: float, y: float, h: float, k1: float):
    """One Dormand-Prince step: ``(y_new, k7, error)``; NaN where a stage leaves the domain of
    ``f`` (a non-finite value, an overflow, a division by zero)."""
    k = [k1]
    try:
        with np.errstate(all="ignore"):
            for i in range(1, 6):
                yi = y + h * sum(a * kj for a, kj in zip(_A[i], k, strict=False))
                k.append(f(t + _C[i] * h, yi))
            y_new = y + h * sum(b * kj for b, kj in zip(_B, k, strict=True))
            k7 = f(t + h, y_new)
            err = h * (sum(e * kj for e, kj in zip(_E, k, strict=True)) + _E7 * k7)
    except (OverflowError, ZeroDivisionError, ValueError):
        return math.nan, math.nan, math.nan
    return float(y_new), float(k7), float(err)


def integrate_scalar(f: Callable[[float, float], float], t0: float, t1: float, y0: float,
                     t_eval: np.ndarray, *, rtol: float, atol: float,
                     level: float | None = None, terminal: bool = True,
                     max_steps: int = 5000) -> ScalarSolution:
    """Integrate ``y' = f(t, y)`` from ``(t0, y0)`` to ``t1``; values at the sorted ``t_eval``
    in ``[t0, t1]``; the first down-crossing of ``level`` (None: no event) ends the run if
    ``terminal``. Raises :class:`StepLimitReached` after ``max_steps`` steps."""
    stops = [float(t) for t in t_eval if t0 < t <= t1]
    if not stops or stops[-1] < t1:
        stops.append(t1)
    ts = [float(t0)] if (len(t_eval) and t_eval[0] == t0) else []
    ys = [float(y0)] if ts else []
    want = set(float(t) for t in t_eval)
    t, y = float(t0), float(y0)
    k1 = f(t, y)
    nfev, steps = 1, 0
    if not math.isfinite(k1):
        raise ValueError(f"the ODE's rate is not finite at t = {t:g}, y = {y:g}")
    # first step: a thousandth of the time y takes to change by itself (the controller
    # corrects it within a few steps)
    span = t1 - t0
    h = min(span, 1e-3 * (abs(y) + atol) / abs(k1)) if k1 else span
    h = max(h, 1e-9 * span)
    t_event = y_event = None
    j = 0
    while j < len(stops):
        target = stops[j]
        if steps >= max_steps:
            raise StepLimitReached(f"{steps} steps to t = {t:g} of {t1:g}")
        hh = min(h, target - t)
        last = hh == target - t
        y_new, k7, err = _step(f, t, y, hh, k1)
        nfev += 6
        steps += 1
        if not (math.isfinite(y_new) and math.isfinite(k7) and math.isfinite(err)):
            h = 0.25 * hh
            continue
        e = abs(err) / (atol + rtol * max(abs(y), abs(y_new)))
        if e > 1.0:
            h = hh * max(0.2, 0.9 * e ** -0.2)
            continue
        crossed = level is not None and t_event is None and y_new <= level < y
        if crossed:
            def gap(s: float, t=t, y=y, k1=k1) -> float:
                if s == 0.0:
                    return y - level
                value = _step(f, t, y, s, k1)[0] - level
                return value if math.isfinite(value) else -1.0

            s = brentq(gap, 0.0, hh, xtol=1e-15 * max(abs(t), hh), rtol=1e-15)
            t_event, y_event = t + s, level
            if terminal:
                return ScalarSolution(np.array(ts), np.array(ys), t_event, y_event, nfev,
                                      steps, y_event)
        t = target if last else t + hh
        y, k1 = y_new, k7
        if last:
            if target in want:
                ts.append(t)
                ys.append(y)
            j += 1
        h_new = hh * (min(5.0, 0.9 * e ** -0.2) if e > 0 else 5.0)
        # a step clipped to an output time says nothing against the step proposed before
        h = max(h, h_new) if (last and hh < h) else h_new
    return ScalarSolution(np.array(ts), np.array(ys), t_event, y_event, nfev, steps, y)
