"""The discrete Reynolds operator (physics/lubrication.py) against closed-form fluxes and pressures.

A rigid sphere of radius R approaches a rigid flat at speed V: ``h(r) = h0 + r^2/2R``,
``dh/dt = -V`` everywhere. Conservation of the volume inside radius r (eq. 1-2,
``dh/dt = (1/r) d/dr (r m dp/dr)``, no flux at r = 0) gives the closed-form flux per radian

.. math::  q(r) = r\\, m(h)\\, \\frac{dp}{dr} = -\\frac{V r^2}{2},

whatever the mobility. With ``H = h + h_s`` (``dH = r dr / R``) and
``m = H^3 \\phi(H) / (12 \\eta)``, ``dp = -6 \\eta V R\\, dH / (H^3 \\phi)``, so with
``p(r_max) = 0``

.. math::  p(r) = 6 \\eta V R\\, [\\Phi(H_{max}) - \\Phi(H(r))], \\qquad
           \\Phi'(H) = \\frac{1}{H^3 \\phi(H)} :

* no slip, ``phi = 1``: ``Phi = -1/(2 H^2)`` (Reynolds 1886: ``p = 3 eta V R (1/H^2 -
  1/H_max^2)``);
* Navier slip on both walls, ``H^3 phi = H^2 (H + 6b)``; with ``a = 6b`` the partial fractions
  ``1/(H^2 (H + a)) = 1/(a H^2) - 1/(a^2 H) + 1/(a^2 (H + a))`` give
  ``Phi = -1/(a H) + ln((H + a)/H)/a^2``;
* Navier slip on one wall, ``H^3 phi = H^3 (H + 4b)/(H + b)``: ``(H + b)/(H^3 (H + 4b)) =
  1/(4 H^3) + 3/(16 b H^2) - 3/(64 b^2 H) + 3/(64 b^2 (H + 4b))`` (the coefficients from
  ``H = 0``, ``H = -4b`` and the ``H^3``, ``H^2`` terms; the ``H^1`` term checks
  ``1/4 + 3/4 = 1``), so ``Phi = -1/(8 H^2) - 3/(16 b H) + 3 ln((H + 4b)/H)/(64 b^2)``.

``test_closed_form_antiderivatives`` checks each ``Phi'`` against ``1/(H^3 phi)`` of the
package's own :class:`Mobility`.

Tiers: the discrete operator is conservative, so the solution of ``L(h) p = -A V`` carries
the exact flux through every face to rounding (1e-12); its pressure converges to the closed
form at second order (``h_{i+1/2}`` is exact for the paraboloid and the face difference is a
midpoint rule): on 100, 200, 400 uniform panels (``dr = 3 um`` at 400, 1/20 of the contact
radius ``sqrt(2 R h0)``) measured max errors 6.8e-3, 1.7e-3, 4.2e-4 of the central pressure
(no slip; 2.4e-4 ... 3.6e-4 at 400 for the others), observed orders 2.00 ... 2.02; asserted:
orders in [1.9, 2.1] and the error at 400 panels below 1e-3.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import solve_banded

from drainage_model.physics.lubrication import LubricationOperator, Mobility
from drainage_model.physics.radial_grid import stretched_grid, uniform_grid

R, ETA, V = 19.1e-3, 0.2, 62e-9
H0 = 100e-9
R_MAX = 20 * math.sqrt(2 * R * H0)  # ~1.2 mm: p(r_max) ~ 1/400^2 of p(0)
B = 30e-9

CASES = {  # name -> (shifted plane, slip length, walls)
    "no_slip": (0.0, 0.0, "both"),
    "shifted_plane": (35e-9, 0.0, "both"),
    "slip_both": (0.0, B, "both"),
    "slip_one": (0.0, B, "one"),
    "slip_both_shifted": (35e-9, B, "both"),
}


def antiderivative(H: np.ndarray, b: float, walls: str) -> np.ndarray:
    """``Phi(H)`` with ``Phi' = 1/(H^3 phi)`` (module doc)."""
    if b == 0.0:
        return -1.0 / (2.0 * H**2)
    if walls == "both":
        a = 6.0 * b
        return -1.0 / (a * H) + np.log((H + a) / H) / a**2
    return (-1.0 / (8.0 * H**2) - 3.0 / (16.0 * b * H)
            + 3.0 * np.log((H + 4.0 * b) / H) / (64.0 * b**2))


def closed_form_pressure(r: np.ndarray, hs: float, b: float, walls: str) -> np.ndarray:
    H = H0 + r**2 / (2 * R) + hs
    H_max = H0 + R_MAX**2 / (2 * R) + hs
    return 6 * ETA * V * R * (antiderivative(np.array(H_max), b, walls)
                              - antiderivative(H, b, walls))


def discrete_pressure(grid, hs: float, b: float, walls: str):
    """Solve ``L(h) p = -A V`` (the rigid approach; tridiagonal) on ``grid``."""
    op = LubricationOperator(grid, Mobility(ETA, hs, b, walls), R)
    h = H0 + grid.r**2 / (2 * R)
    (lower, diag, upper), _ = op.jacobian_parts(h, np.zeros(op.n))
    ab = np.zeros((3, op.n))
    ab[0, 1:] = upper
    ab[1] = diag
    ab[2, :-1] = lower
    A = grid.volumes[:op.n]
    return op, h, solve_banded((1, 1), ab, -A * V)


@pytest.mark.parametrize("name", list(CASES))
def test_closed_form_antiderivatives(name):
    """``Phi'(H) = 1/(H^3 phi(H))``: central differences of Phi (step 1e-4 H, truncation
    ~1e-8 relative) against the package's mobility ``m = H^3 phi / (12 eta)``."""
    hs, b, walls = CASES[name]
    H = np.geomspace(1e-9, 1e-5, 25)
    d = 1e-4 * H
    dphi = (antiderivative(H + d, b, walls) - antiderivative(H - d, b, walls)) / (2 * d)
    m, _ = Mobility(ETA, 0.0, b, walls)(H)
    np.testing.assert_allclose(dphi, 1.0 / (12 * ETA * m), rtol=1e-6)


@pytest.mark.parametrize("name", list(CASES))
def test_every_face_carries_the_exact_flux(name):
    """Conservation: the face fluxes of the discrete solution telescope to ``-V f^2/2``
    exactly (the control volumes sum to ``f^2/2``), on a stretched grid: rounding only."""
    hs, b, walls = CASES[name]
    grid = stretched_grid(R_MAX, 120, 0.2 * R_MAX)
    op, h, p = discrete_pressure(grid, hs, b, walls)
    cond, _ = op.face_coefficients(h, derivative=False)
    dp = np.append(p[1:] - p[:-1], -p[-1])
    exact = -V * grid.faces**2 / 2
    np.testing.assert_allclose(cond * dp, exact, rtol=1e-10, atol=1e-12 * abs(exact[-1]))
    # and the operator applied to it returns the volume change -A V at every node
    np.testing.assert_allclose(op.apply(h, p), -grid.volumes[:op.n] * V, rtol=1e-9,
                               atol=1e-12 * V * grid.volumes.max())


@pytest.mark.parametrize("name", list(CASES))
def test_pressure_converges_to_the_closed_form_at_second_order(name):
    hs, b, walls = CASES[name]
    errors = []
    for panels in (100, 200, 400):
        grid = uniform_grid(R_MAX, panels)
        _, _, p = discrete_pressure(grid, hs, b, walls)
        exact = closed_form_pressure(grid.r[:-1], hs, b, walls)
        errors.append(float(np.abs(p - exact).max() / exact[0]))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 1.9) & (orders < 2.1)), (errors, orders)
    assert errors[-1] < 1e-3
