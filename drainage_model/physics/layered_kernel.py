"""Surface compliance kernel X(x) of an elastic coating bonded to a rigid substrate.

Wang & Frechette (2018), eq. 3-5: with the Hankel-transform convention

    Z(xi) = xi * int_0^inf r p(r) J0(xi r) dr                                   (eq. 5)
    w(r)  = int_0^inf 2/(E* xi) X(xi delta) Z(xi) J0(xi r) dxi                   (eq. 3)

the normal surface displacement of a coating of thickness ``delta`` (Poisson ratio ``nu``,
``E* = E/(1-nu^2)``) bonded to a rigid base, under a normal pressure ``p`` and no shear, is the
half-space response (``X = 1``) filtered by

    X(x) = [g(1 - e^{-4x}) - 4x e^{-2x}] / [g(1 + e^{-4x}) + (g^2 + 1 + 4x^2) e^{-2x}],
    g = 3 - 4 nu,  x = xi delta                                                 (eq. 4)

(``1/corr`` of ContactMechanics).  ``X -> 1`` for ``x -> inf``
(half-space) and ``X = c1 x + c3 x^3 + ...`` for ``x -> 0`` (thin layer; Winkler term
``c1 = (1-2nu)/(2(1-nu)^2)`` and bending-free incompressible term ``c3``; these thin-layer limits
are discussed by Chandler & Vella, Proc. R. Soc. A 476 (2020)).

Numerics:

* Only the ``e^{-2x}`` form is used (the cosh/sinh form overflows); ``x`` is clipped at 1000,
  where ``e^{-2x}`` underflows to 0 and X = 1 exactly in double precision.
* The numerator of eq. 4 suffers cancellation for small ``x`` (~ log10(1/x^2) digits at
  ``nu = 1/2``).  It is rewritten without cancellation as

      g(1 - u^2) - 4x u = (g - 1)(1 - u^2) + 2u (sinh 2x - 2x),   u = e^{-2x},

  where both terms are >= 0 for ``nu <= 1/2`` (``g - 1 = 2(1 - 2nu)``), ``1 - u^2 = -expm1(-4x)``
  and ``sinh y - y`` is summed from its Taylor series (``y = 2x <= 1``; 9 terms, truncation
  < 1e-19 relative).  For ``x > 1/2`` the original form has at most a factor ~7 of
  cancellation and is used as is.
* For ``x < X_SERIES_SWITCH = 1e-2`` the odd Taylor series ``X = c1 x + c3 x^3 + ... + c9 x^9``
  is used (cheaper, and independent of the exponential form).  Its truncation error is
  ``|c11| x^11``; relative to ``X`` this is at most ``|c11/c3| x^8 ~ 11 x^8 = 1.1e-15`` at the
  switch (``nu = 1/2``, the worst case: ``c1 = 0``; for ``nu < 1/2`` the leading term is
  ``c1 x`` and the relative truncation is smaller still).  Going up to ``x = 2e-2`` would cost
  ``~3e-13``; the naive eq.-4 numerator would have lost ``~1.5 eps/x^2 = 2e-12`` at the switch,
  which is why a switch at 1e-2 is also the classic choice.  The coefficients ``c7`` and ``c9``
  (and the check values ``c11``) were derived as exact rational functions of ``nu`` with sympy
  (power-series division of the numerator and denominator series of eq. 4); sympy is not a
  runtime dependency.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "X_SERIES_SWITCH",
    "layered_kernel",
    "layered_kernel_minus_one",
    "series_coefficients",
    "thin_layer_coefficients",
]

#: Below this ``x = xi delta`` the odd Taylor series (to ``x^9``) is used (see module doc).
X_SERIES_SWITCH = 1e-2

#: Above this the (exactly) computed X equals 1 in double precision; ``x`` is clipped here.
_X_CLIP = 1000.0

#: ``x <= _X_SINH`` uses the cancellation-free numerator (Taylor series of ``sinh y - y``).
_X_SINH = 0.5


def _check_nu(poisson_ratio: float) -> float:
    nu = float(poisson_ratio)
    if not (0.0 <= nu <= 0.5):
        raise ValueError(f"poisson_ratio = {poisson_ratio!r} is invalid: must be in [0, 0.5]")
    return nu


def thin_layer_coefficients(nu: float) -> tuple[float, float]:
    """``(c1, c3)`` of ``X(x) = c1 x + c3 x^3 + O(x^5)`` (the Taylor series of eq. 4; checked
    against exact series division in tests/physics/test_layered_kernel.py).

    ``c1 = (1-2nu)/(2(1-nu)^2)`` (Winkler: ``2 c1/E* = 1/M``, ``M`` the oedometric modulus) and
    ``c3 = nu(4nu-1)/(6(1-nu)^3)`` (``2 c3/E* = 1/(3G)`` at ``nu = 1/2``).
    """
    nu = _check_nu(nu)
    q = 1.0 - nu
    return (1.0 - 2.0 * nu) / (2.0 * q * q), nu * (4.0 * nu - 1.0) / (6.0 * q**3)


def series_coefficients(nu: float) -> tuple[float, float, float, float, float]:
    """``(c1, c3, c5, c7, c9)`` of the odd Taylor series of X (exact rational functions of nu).

    Derived with sympy (series division of the numerator and denominator of eq. 4)::

        c5 = -(16nu^3 + 76nu^2 - 30nu + 3) / (120 (1-nu)^4)
        c7 =  (32nu^4 + 888nu^3 + 952nu^2 - 447nu + 45) / (2520 (1-nu)^5)
        c9 = -(64nu^5 + 7856nu^4 + 42360nu^3 + 16112nu^2 - 10490nu + 1113) / (90720 (1-nu)^6)

    At ``nu = 1/2``: ``X = 2x^3/3 - 6x^5/5 + 46x^7/21 - 1624x^9/405 + ...``.
    """
    nu = _check_nu(nu)
    c1, c3 = thin_layer_coefficients(nu)
    q = 1.0 - nu
    c5 = -(((16.0 * nu + 76.0) * nu - 30.0) * nu + 3.0) / (120.0 * q**4)
    c7 = ((((32.0 * nu + 888.0) * nu + 952.0) * nu - 447.0) * nu + 45.0) / (2520.0 * q**5)
    c9 = -(((((64.0 * nu + 7856.0) * nu + 42360.0) * nu + 16112.0) * nu - 10490.0) * nu
           + 1113.0) / (90720.0 * q**6)
    return c1, c3, c5, c7, c9


def _as_x(x: ArrayLike) -> np.ndarray:
    xa = np.asarray(x, dtype=float)
    if np.any(xa < 0.0):
        raise ValueError("layered kernel: x = xi*delta must be >= 0")
    return xa


def _sinh_minus_identity(y: np.ndarray) -> np.ndarray:
    """``sinh(y) - y`` for ``0 <= y <= 1`` without cancellation (Taylor, 9 terms)."""
    z = y * y
    acc = np.ones_like(y)
    # sum_{k>=1} y^{2k+1}/(2k+1)! = (y^3/6) (1 + z/(4*5) (1 + z/(6*7) (1 + ...)))
    for k in range(9, 1, -1):
        acc = 1.0 + acc * z / ((2 * k) * (2 * k + 1))
    return (y * z / 6.0) * acc


def _series(xs: np.ndarray, nu: float) -> np.ndarray:
    c1, c3, c5, c7, c9 = series_coefficients(nu)
    y = xs * xs
    return xs * (c1 + y * (c3 + y * (c5 + y * (c7 + y * c9))))


def _direct(xd: np.ndarray, nu: float) -> np.ndarray:
    g = 3.0 - 4.0 * nu
    xc = np.minimum(xd, _X_CLIP)
    u = np.exp(-2.0 * xc)
    one_minus_u2 = -np.expm1(-4.0 * xc)
    small = xc <= _X_SINH
    num = np.empty_like(xc)
    xs = xc[small]
    us = u[small]
    num[small] = (2.0 - 4.0 * nu) * one_minus_u2[small] + 2.0 * us * _sinh_minus_identity(2 * xs)
    big = ~small
    num[big] = g * one_minus_u2[big] - 4.0 * xc[big] * u[big]
    den = g * (1.0 + u * u) + (g * g + 1.0 + 4.0 * xc * xc) * u
    return num / den


def layered_kernel(x: ArrayLike, poisson_ratio: float) -> np.ndarray:
    """X(x) of eq. 4 (Wang & Frechette 2018) for ``x = xi*delta >= 0``, ``0 <= nu <= 1/2``.

    Accurate to a few ulps for all ``x`` (series for ``x < 1e-2``, cancellation-free
    exponential form above; never overflows).  Returns an array of the shape of ``x``.
    """
    nu = _check_nu(poisson_ratio)
    xa = _as_x(x)
    out = np.empty_like(xa)
    s = xa < X_SERIES_SWITCH
    out[s] = _series(xa[s], nu)
    d = ~s
    with np.errstate(under="ignore"):  # e^{-2x} -> 0 for large x is intended
        out[d] = _direct(xa[d], nu)
    return out[()] if out.ndim == 0 else out


def layered_kernel_minus_one(x: ArrayLike, poisson_ratio: float) -> np.ndarray:
    """``X(x) - 1`` computed without cancellation (all terms of one sign):

        X - 1 = -[2g e^{-4x} + (g^2 + 1 + 4x + 4x^2) e^{-2x}]
                / [g(1 + e^{-4x}) + (g^2 + 1 + 4x^2) e^{-2x}]

    ``-> -1`` for ``x -> 0`` and ``~ -(4x^2 + 4x + g^2 + 1) e^{-2x}/g`` for large ``x``; exactly 0
    once ``e^{-2x}`` underflows (``x > ~372``).  This is the integrand factor of the layer
    correction of the influence matrix (:mod:`drainage_model.physics.elastic_matrix`).
    """
    nu = _check_nu(poisson_ratio)
    xa = _as_x(x)
    g = 3.0 - 4.0 * nu
    xc = np.minimum(xa, _X_CLIP)
    with np.errstate(under="ignore"):  # e^{-2x} -> 0 for large x is intended
        u = np.exp(-2.0 * xc)
        b = g * g + 1.0
        num = 2.0 * g * u * u + (b + 4.0 * xc * (1.0 + xc)) * u
        den = g * (1.0 + u * u) + (b + 4.0 * xc * xc) * u
        out = -num / den
    return out[()] if out.ndim == 0 else out
