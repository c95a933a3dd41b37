"""Brent's method of drainage_model.physics.root_finding against scipy.optimize.brentq.

The local root finder replaces ``scipy.optimize.brentq`` (0.1 s of import for one call per run)
in the stretched grid and the contact location. It must be as robust (bracket kept, bisection
fallback, same tolerance contract) and, on the grid equation, give the very same grids.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest
from scipy.optimize import brentq as scipy_brentq

from drainage_model.physics import radial_grid
from drainage_model.physics.root_finding import brentq
from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.stepper import default_grid

CLASSIC = [
    (lambda x: x**3 - 2 * x - 5, 2.0, 3.0),
    (lambda x: math.exp(x) - 2.0, 0.0, 2.0),
    (lambda x: math.cos(x) - x, 0.0, 1.0),
    (lambda x: x**20 - 1.0, 0.0, 5.0),
    (lambda x: math.atan(x), -1.0, 10.0),
    (lambda x: x * math.exp(-x) - 0.1, 0.0, 1.0),
    (lambda x: math.copysign(1.0, x - 0.3), 0.0, 1.0),  # discontinuous: a sign change only
    (lambda x: 1e-300 * (x - 0.5), 0.0, 1.0),  # tiny values
    (lambda x: (x - 1e-9) * 1e12, 0.0, 1e3),  # root near one end of a wide bracket
    (lambda x: math.tanh(50 * (x - 0.7)), -3.0, 2.0),  # nearly a step
]


@pytest.mark.parametrize("f,a,b", CLASSIC)
@pytest.mark.parametrize("xtol", [1e-14, 2e-12, 1e-6])
def test_agrees_with_scipy_within_tolerance(f, a, b, xtol):
    calls = 0

    def counted(x):
        nonlocal calls
        calls += 1
        return f(x)

    x = brentq(counted, a, b, xtol=xtol)
    ref = scipy_brentq(f, a, b, xtol=xtol)
    tol = xtol + 4 * np.finfo(float).eps * abs(ref)
    assert abs(x - ref) <= 2 * tol
    # a sign change within the tolerance of the returned point
    lo, hi = x - tol, x + tol
    assert f(x) == 0.0 or (f(lo) > 0) != (f(hi) > 0) or f(lo) == 0.0 or f(hi) == 0.0
    assert calls <= 3 + 2 * math.ceil(math.log2(max(abs(b - a) / xtol, 2.0)))


@pytest.mark.parametrize("fine_fraction", [0.3, 0.6, 0.8])
def test_grid_equation_matches_scipy(fine_fraction):
    """The equation of stretched_grid over its whole range of ratios."""
    hi = 700.0 / max(1.0, 1.0 / fine_fraction)
    for ratio in np.geomspace(1e-6, 0.999 * fine_fraction, 120):
        def g(lam, ratio=ratio):
            return np.sinh(lam * fine_fraction) / np.sinh(lam) - ratio

        x = brentq(g, 1e-9, hi, xtol=1e-14)
        ref = scipy_brentq(g, 1e-9, hi, xtol=1e-14)
        assert abs(x - ref) <= 1e-14 + 4 * np.finfo(float).eps * abs(ref)


@pytest.mark.parametrize("nodes", [60, 200, 201, 400, 801])
def test_default_grids_are_bit_identical_to_the_scipy_ones(monkeypatch, nodes):
    base = Scenario.default()
    s = dc.replace(base, numerics=dc.replace(base.numerics, radial_nodes=nodes))
    ours = default_grid(s).r
    monkeypatch.setattr(radial_grid, "brentq", scipy_brentq)
    assert ours.tobytes() == default_grid(s).r.tobytes()


def test_endpoints_and_errors():
    assert brentq(lambda x: x, 0.0, 1.0) == 0.0
    assert brentq(lambda x: x - 1.0, 0.0, 1.0) == 1.0
    with pytest.raises(ValueError, match="different signs"):
        brentq(lambda x: x * x + 1.0, -1.0, 1.0)
    with pytest.raises(ValueError, match="NaN"):
        brentq(lambda x: math.nan if x > 0.2 else -1.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="xtol"):
        brentq(lambda x: x, -1.0, 1.0, xtol=0.0)
    with pytest.raises(ValueError, match="rtol"):
        brentq(lambda x: x, -1.0, 1.0, rtol=1e-17)
    with pytest.raises(RuntimeError, match="no convergence"):
        brentq(lambda x: x**20 - 1.0, 0.0, 5.0, xtol=1e-14, maxiter=3)
