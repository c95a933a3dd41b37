"""Bracketed scalar root finding (Brent's method) without importing ``scipy.optimize``.

Cold start: every run solves one scalar equation for its stretched radial grid
(:func:`~drainage_model.physics.radial_grid.stretched_grid`) and, at contact, one for the
contact time (:mod:`drainage_model.solver.stepper`). ``scipy.optimize`` costs ~0.1 s to import
-- more than half the integration of the default scenario -- for one call of ``brentq``.

:func:`brentq` is R. P. Brent's algorithm (*Algorithms for Minimization without Derivatives*,
1973, ch. 4, procedure ``zero``): inverse quadratic interpolation or secant steps, accepted
only while they shrink the bracket fast enough, else bisection; so it never does worse than
about (bisection steps)^2 evaluations and usually converges superlinearly. Same contract as
``scipy.optimize.brentq`` for the arguments used here: ``f(a)`` and ``f(b)`` of opposite signs,
the returned ``x`` within ``xtol + rtol |x|`` of a sign change of ``f`` (tested against scipy on
the grid equation and the classic test functions).
"""

from __future__ import annotations

import math
from collections.abc import Callable

__all__ = ["brentq"]

_EPS = 2.220446049250313e-16  # float64 machine epsilon


def _value(f: Callable[[float], float], x: float) -> float:
    fx = float(f(x))
    if math.isnan(fx):
        raise ValueError(f"The function value at x={x} is NaN; solver cannot continue.")
    return fx


def brentq(f: Callable[[float], float], a: float, b: float, *, xtol: float = 2e-12,
           rtol: float = 4 * _EPS, maxiter: int = 100) -> float:
    """A root of ``f`` in ``[a, b]`` (``f(a)``, ``f(b)`` of opposite signs or one of them zero).

    Converged when the bracket around the returned point is at most ``xtol + rtol |x|`` long.
    Raises ``ValueError`` for equal signs at the ends, a non-positive ``xtol``, an ``rtol`` below
    ``4 eps`` or a NaN value, ``RuntimeError`` after ``maxiter`` iterations.
    """
    if not xtol > 0.0:
        raise ValueError(f"xtol too small ({xtol:g} <= 0)")
    if rtol < 4 * _EPS:
        raise ValueError(f"rtol too small ({rtol:g} < {4 * _EPS:g})")
    a, b = float(a), float(b)
    fa, fb = _value(f, a), _value(f, b)
    if fa == 0.0:
        return a
    if fb == 0.0:
        return b
    if (fa > 0.0) == (fb > 0.0):
        raise ValueError("f(a) and f(b) must have different signs")
    # b: best estimate, c: the other end of the bracket [b, c], a: previous b
    c, fc = a, fa
    d = e = b - a
    for _ in range(maxiter):
        if abs(fc) < abs(fb):  # keep b the end with the smaller |f|
            a, b, c = b, c, b
            fa, fb, fc = fb, fc, fb
        tol = 0.5 * (xtol + rtol * abs(b))
        m = 0.5 * (c - b)
        if abs(m) <= tol or fb == 0.0:
            return b
        if abs(e) < tol or abs(fa) <= abs(fb):
            d = e = m  # bisection: the last steps were too small or did not reduce |f|
        else:
            s = fb / fa
            if a == c:  # two points: secant
                p = 2.0 * m * s
                q = 1.0 - s
            else:  # three points: inverse quadratic interpolation
                q = fa / fc
                r = fb / fc
                p = s * (2.0 * m * q * (q - r) - (b - a) * (r - 1.0))
                q = (q - 1.0) * (r - 1.0) * (s - 1.0)
            if p > 0.0:
                q = -q
            else:
                p = -p
            e_prev, e = e, d
            if 2.0 * p < 3.0 * m * q - abs(tol * q) and p < abs(0.5 * e_prev * q):
                d = p / q  # accept the interpolation: inside the bracket, shrinking fast
            else:
                d = e = m
        a, fa = b, fb
        b += d if abs(d) > tol else math.copysign(tol, m)
        fb = _value(f, b)
        if (fb > 0.0) == (fc > 0.0):  # the sign change is now between a and b
            c, fc = a, fa
            d = e = b - a
    raise RuntimeError(f"brentq: no convergence after {maxiter} iterations (x = {b!r})")
