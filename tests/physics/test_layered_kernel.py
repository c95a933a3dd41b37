"""Tests of the layered-coating kernel X(x) (eq. 4 of Wang & Frechette 2018).

References used here are independent of the module's formulas: exact rational Taylor
coefficients from power-series division in ``fractions.Fraction``, and 60-400 digit
evaluations of eq. 4 with ``decimal`` (no mpmath, no sympy).
"""

from __future__ import annotations

from decimal import Decimal, localcontext
from fractions import Fraction
from math import factorial

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from drainage_model.physics import layered_kernel as lk
from drainage_model.physics.layered_kernel import (
    X_SERIES_SWITCH,
    layered_kernel,
    layered_kernel_minus_one,
    series_coefficients,
    thin_layer_coefficients,
)

NUS = [0.0, 0.1, 0.25, 0.3, 0.45, 0.49, 0.4999, 0.5]


# ----------------------------------------------------------------------------- references
def _exact_taylor(nu: Fraction, order: int = 13) -> list[Fraction]:
    """Taylor coefficients q_0..q_order of eq. 4 by exact power-series division."""
    g = 3 - 4 * nu
    K = order + 2
    e2 = [Fraction((-2) ** k, factorial(k)) for k in range(K)]  # e^{-2x}
    e4 = [Fraction((-4) ** k, factorial(k)) for k in range(K)]  # e^{-4x}
    num = [g * ((1 if k == 0 else 0) - e4[k]) - (4 * e2[k - 1] if k >= 1 else 0)
           for k in range(K)]
    den = [g * ((1 if k == 0 else 0) + e4[k]) + (g * g + 1) * e2[k]
           + (4 * e2[k - 2] if k >= 2 else 0) for k in range(K)]
    q: list[Fraction] = []
    for k in range(order + 1):
        q.append((num[k] - sum(q[j] * den[k - j] for j in range(k))) / den[0])
    return q


def _x_decimal(x: float, nu: float, prec: int = 60) -> Decimal:
    """Eq. 4 evaluated in ``prec``-digit decimal arithmetic (x, nu taken exactly)."""
    with localcontext() as ctx:
        ctx.prec = prec
        X = Decimal(x)
        n = Decimal(nu)
        g = 3 - 4 * n
        u = (-2 * X).exp()
        N = g * (1 - u * u) - 4 * X * u
        D = g * (1 + u * u) + (g * g + 1 + 4 * X * X) * u
        return N / D


def _xm1_decimal(x: float, nu: float, prec: int = 400) -> Decimal:
    """X - 1 = (N - D)/D in high precision (N - D ~ x^2 e^{-2x} needs many digits)."""
    with localcontext() as ctx:
        ctx.prec = prec
        X = Decimal(x)
        n = Decimal(nu)
        g = 3 - 4 * n
        u = (-2 * X).exp()
        N = g * (1 - u * u) - 4 * X * u
        D = g * (1 + u * u) + (g * g + 1 + 4 * X * X) * u
        return (N - D) / D


def _max_rel(values, refs) -> float:
    worst = 0.0
    for v, ref in zip(values, refs, strict=True):
        if ref != 0:
            worst = max(worst, abs(float((Decimal(float(v)) - ref) / ref)))
    return worst


# ----------------------------------------------------------------------------- coefficients
@pytest.mark.parametrize("nu", NUS)
def test_known_coefficients(nu):
    c1, c3, c5, c7, c9 = series_coefficients(nu)
    # closed forms quoted in VERIFICATION.md §3.4; float evaluation of the same rational
    # expressions in a different order -> a few ulps (1e-14 relative, absolute 1e-16 near 0)
    assert c1 == pytest.approx((1 - 2 * nu) / (2 * (1 - nu) ** 2), rel=1e-14, abs=1e-16)
    assert c3 == pytest.approx(nu * (4 * nu - 1) / (6 * (1 - nu) ** 3), rel=1e-14, abs=1e-16)
    assert c5 == pytest.approx(-(16 * nu**3 + 76 * nu**2 - 30 * nu + 3) / (120 * (1 - nu) ** 4),
                               rel=1e-14)
    assert thin_layer_coefficients(nu) == (c1, c3)


def test_incompressible_coefficients():
    # nu = 1/2: X = 2x^3/3 - 6x^5/5 + 46x^7/21 - 1624x^9/405; exact in rationals, so the
    # float coefficients must agree to rounding (2 ulps)
    c = series_coefficients(0.5)
    for got, want in zip(c, (0.0, 2 / 3, -6 / 5, 46 / 21, -1624 / 405), strict=True):
        assert got == pytest.approx(want, rel=5e-16, abs=0.0)
    # the paper-quoted checks of VERIFICATION.md §3.4
    c1, c3 = thin_layer_coefficients(0.3)
    assert 2 * c1 * 0.01 == pytest.approx(8.163265e-3, rel=1e-6)  # quoted to 7 digits
    c1, c3 = thin_layer_coefficients(0.5)
    assert 16 * c3 * 0.01**3 == pytest.approx(1.0667e-5, rel=1e-4)  # quoted to 5 digits


@pytest.mark.parametrize("nu", [Fraction(0), Fraction(1, 10), Fraction(1, 4), Fraction(3, 10),
                                Fraction(9, 20), Fraction(49, 100), Fraction(1, 2)])
def test_series_coefficients_against_exact_division(nu):
    """c1..c9 (sympy-derived, hard-coded) vs exact rational series division."""
    q = _exact_taylor(nu)
    assert all(q[k] == 0 for k in range(0, 13, 2))  # X is odd
    got = series_coefficients(float(nu))
    for k, c in zip((1, 3, 5, 7, 9), got, strict=True):
        # float evaluation of a degree <= 5 polynomial over (1-nu)^6: <= ~10 ulps
        assert c == pytest.approx(float(q[k]), rel=2e-15, abs=1e-17), k


# ----------------------------------------------------------------------------- values
@pytest.mark.parametrize("nu", NUS)
def test_kernel_against_high_precision(nu):
    xs = np.concatenate([np.logspace(-12, 2.5, 160),
                         X_SERIES_SWITCH * np.array([1 - 1e-15, 1.0, 1 + 1e-15]),
                         [0.5, 0.5 * (1 + 1e-15)]])
    err = _max_rel(layered_kernel(xs, nu), [_x_decimal(x, nu) for x in xs])
    # all branches are cancellation-free: a few ulps expected (measured <= 1.3e-15 over all nu)
    assert err <= 4e-15


@pytest.mark.parametrize("nu", [0.0, 0.3, 0.49, 0.5])
def test_minus_one_against_high_precision(nu):
    xs = np.logspace(-12, np.log10(150.0), 120)
    err = _max_rel(layered_kernel_minus_one(xs, nu), [_xm1_decimal(x, nu) for x in xs])
    # terms of one sign only: a few ulps (measured <= 4.3e-16)
    assert err <= 3e-15


@pytest.mark.parametrize("nu", NUS)
def test_series_direct_continuity_at_switch(nu):
    """Both branches evaluated on the same points around the switch agree."""
    x = X_SERIES_SWITCH * np.linspace(0.5, 2.0, 31)
    s = lk._series(x, nu)
    d = lk._direct(x, nu)
    # Series truncation |c11/c3| x^8 <= 11 x^8 < 3e-13 at x = 2e-2 (nu = 1/2, the worst case);
    # the direct branch has no cancellation, so the bound 1e-12 asked for nu < 0.5 also holds
    # at nu = 0.5 (measured 3e-16 .. 2e-13 at 2x the switch).
    assert np.max(np.abs(s - d) / np.abs(d)) <= 1e-12
    # exactly at the switch the gap is truncation only: 11 x^8 = 1.1e-15, plus rounding
    xs = np.array([X_SERIES_SWITCH])
    assert abs(lk._series(xs, nu)[0] / lk._direct(xs, nu)[0] - 1) <= 4e-15


def test_naive_formula_would_fail_at_small_x():
    """Documents why the rewrite is needed: eq. 4 as printed loses ~1.5 eps/x^2 at nu = 1/2."""
    x = 1e-6
    g = 1.0
    u = np.exp(-2 * x)
    naive = (g * (1 - u * u) - 4 * x * u) / (g * (1 + u * u) + (g * g + 1 + 4 * x * x) * u)
    exact = float(_x_decimal(x, 0.5))
    assert abs(naive / exact - 1) > 1e-6  # the cancellation is real (about 1e-4 here)
    assert abs(float(layered_kernel(x, 0.5)) / exact - 1) < 1e-15


@pytest.mark.parametrize("nu", NUS)
def test_no_overflow_or_nan_and_bounds(nu):
    x = np.concatenate([[0.0], np.logspace(-12, 4, 400), [1e30, 1e300]])
    with np.errstate(all="raise"):  # any overflow / invalid operation fails the test
        X = layered_kernel(x, nu)
        Xm1 = layered_kernel_minus_one(x, nu)
    assert np.all(np.isfinite(X)) and np.all(np.isfinite(Xm1))
    # numerator >= 0 and X - 1 = -(positive)/(positive) <= 0 (exact properties of eq. 4)
    assert np.all(X >= 0.0) and np.all(X <= 1.0)
    # (|X - 1| <= 1 exactly; the quotient may round one ulp below -1)
    assert np.all(Xm1 <= 0.0) and np.all(Xm1 >= -1.0 - 2.3e-16)
    assert X[0] == 0.0 and Xm1[0] == -1.0


@pytest.mark.parametrize("nu", [0.0, 0.3, 0.5])
def test_large_x_limit(nu):
    g = 3 - 4 * nu
    x = np.array([25.0, 40.0, 100.0, 1e4])
    assert np.all(np.abs(layered_kernel(x, nu) - 1.0) <= 1e-15)  # |X-1| < 2e-19 at x = 25
    xa = np.array([30.0, 60.0, 100.0])
    asym = -(4 * xa**2 + 4 * xa + g * g + 1) * np.exp(-2 * xa) / g
    # the asymptotic form drops O(e^{-2x}) relative terms (< 1e-25 here): rounding only
    np.testing.assert_allclose(layered_kernel_minus_one(xa, nu), asym, rtol=1e-14)


@pytest.mark.parametrize("nu", NUS)
def test_minus_one_matches_kernel_where_both_accurate(nu):
    x = np.logspace(-3, np.log10(5.0), 200)  # |X - 1| >= 1e-3: subtraction loses <= 3 digits
    X = layered_kernel(x, nu)
    Xm1 = layered_kernel_minus_one(x, nu)
    # absolute error of X - 1 is <= 2 ulps of 1 -> relative <= 4.4e-16/|X-1| <= 4.4e-13
    assert np.max(np.abs((X - 1.0) - Xm1) / np.abs(Xm1)) <= 1e-12


@pytest.mark.parametrize("nu", NUS)
def test_small_x_coefficients(nu):
    c1, c3, c5, c7, _ = series_coefficients(nu)
    x = np.array([3e-3, 8e-3])
    X = layered_kernel(x, nu)
    # X - c1 x - c3 x^3 = c5 x^5 (1 + (c7/c5) x^2 + ...): allow twice the c7 term plus the
    # rounding of the subtraction, 4 eps |X| / |c5 x^5| (c5 has no root in [0, 1/2])
    eps = np.finfo(float).eps
    rtol = 2 * abs(c7 / c5) * x**2 + 4 * eps * np.abs(X) / abs(c5 * x**5)
    np.testing.assert_array_less(np.abs((X - c1 * x - c3 * x**3) / (c5 * x**5) - 1), rtol)


@given(nu=st.floats(0.0, 0.5), x=st.floats(0.0, 60.0))
def test_property_consistency(nu, x):
    X = float(layered_kernel(x, nu))
    Xm1 = float(layered_kernel_minus_one(x, nu))
    assert 0.0 <= X <= 1.0
    # both are accurate to a few ulps of their own size: |X - 1 - Xm1| <= a few ulps of 1
    assert abs((X - 1.0) - Xm1) <= 1e-15


def test_input_validation():
    with pytest.raises(ValueError):
        layered_kernel(1.0, 0.6)
    with pytest.raises(ValueError):
        layered_kernel_minus_one(1.0, -0.1)
    with pytest.raises(ValueError):
        layered_kernel(-1.0, 0.3)
    assert np.ndim(layered_kernel(0.3, 0.3)) == 0
    assert layered_kernel(np.ones((2, 3)), 0.3).shape == (2, 3)
