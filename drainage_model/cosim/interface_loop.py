"""Consistent interface values at one communication point: ``u = y(u)``.

With direct feedthrough (an output that depends on an input at the same instant: the spring's
``stop_request`` on the force, the motor's ``motor_stop`` on ``stop_request``, a sensor in an
algebraic loop), the inputs set at a communication point change outputs that feed other
inputs. :func:`solve_interface` finds values ``u`` of all connected inputs with
``evaluate(u) = u``, where ``evaluate`` sets ``u`` and reads every connected source:

1. fixed-point (Jacobi) sweeps, which settle a chain of feedthroughs exactly in as many sweeps
   as the chain is long, and a loop whose gain is below one;
2. if Real values still move after ``NEWTON_AFTER`` sweeps (a loop with gain near or above
   one), Newton on the Real values, ``(J - I) du = -(y(u) - u)``, with the interface Jacobian
   ``J = dy/du`` from forward differences (one extra evaluation per Real input; Booleans held);
   a Newton step that does not reduce the residual falls back to fixed-point sweeps.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = ["NEWTON_AFTER", "InterfaceNotConverged", "solve_interface"]

#: fixed-point sweeps before Newton is tried on the Real values
NEWTON_AFTER = 3

Key = tuple[str, str]


class InterfaceNotConverged(RuntimeError):
    """The interface values did not settle within the iteration budget."""


def _moved(a: Mapping[Key, Any], b: Mapping[Key, Any], reals: Sequence[Key],
           scale: Mapping[Key, float], tol: float) -> float:
    """Largest scaled change of a Real (inf if a non-Real value differs)."""
    for key in a:
        if key not in scale and a[key] != b[key]:
            return math.inf
    worst = 0.0
    for key in reals:
        d = abs(float(b[key]) - float(a[key]))
        if d == 0.0:
            continue
        ref = max(scale[key], abs(float(a[key])), abs(float(b[key])))
        worst = max(worst, d / (tol * ref) if ref > 0.0 else math.inf)
    return worst


def solve_interface(evaluate: Callable[[dict[Key, Any]], dict[Key, Any]],
                    start: Mapping[Key, Any], reals: Sequence[Key],
                    scale: Mapping[Key, float], tol: float = 1e-10,
                    max_iterations: int = 30) -> tuple[dict[Key, Any], int, str]:
    """Values ``u`` with ``evaluate(u)`` equal to ``u`` (Booleans exactly, Reals within
    ``tol`` times their scale); returns ``(u, evaluations, method)`` with method
    ``"fixed-point"`` or ``"newton"``. ``scale[key]`` is a magnitude of each Real (the
    largest seen so far) so that a signal near zero is compared on its own scale."""
    u = dict(start)
    y = evaluate(u)
    count, method = 1, "fixed-point"
    newton_ok = True
    while count < max_iterations:
        if _moved(u, y, reals, scale, tol) <= 1.0:
            return y, count, method
        if newton_ok and reals and count >= NEWTON_AFTER:
            step = _newton_step(evaluate, u, y, reals, scale)
            count += len(reals) + 1
            if step is not None:
                u, y = step
                method = "newton"
                continue
            newton_ok = False
        u = y
        y = evaluate(u)
        count += 1
    if _moved(u, y, reals, scale, tol) <= 1.0:
        return y, count, method
    raise InterfaceNotConverged(
        f"interface values did not settle in {max_iterations} evaluations (largest change "
        f"{_moved(u, y, reals, scale, tol):.3g} x tolerance)")


def _newton_step(evaluate, u, y, reals, scale):
    """One Newton step on the Real values, or None when it does not reduce ``|y(u) - u|``."""
    x = np.array([float(u[k]) for k in reals])
    r = np.array([float(y[k]) for k in reals]) - x
    weights = np.array([1.0 / max(scale[k], abs(x[i]), 1e-300) for i, k in enumerate(reals)])
    jac = np.empty((len(reals), len(reals)))
    for j, key in enumerate(reals):
        delta = 1e-7 * max(scale[key], abs(x[j])) or 1e-12
        probe = dict(u)
        probe[key] = x[j] + delta
        yp = evaluate(probe)
        jac[:, j] = (np.array([float(yp[k]) for k in reals]) - (x + r)) / delta
    try:
        dx = np.linalg.solve(jac - np.eye(len(reals)), -r)
    except np.linalg.LinAlgError:
        return None
    trial = dict(u)
    for i, key in enumerate(reals):
        trial[key] = float(x[i] + dx[i])
    yt = evaluate(trial)
    rt = np.array([float(yt[k]) for k in reals]) - (x + dx)
    if not np.all(np.isfinite(rt)) or np.max(np.abs(rt * weights)) >= np.max(np.abs(r * weights)):
        return None
    return trial, yt
