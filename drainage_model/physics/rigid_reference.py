"""Analytic references for a rigid sphere (Reynolds 1886) approaching on a spring (eq. 6).

Shared by the tests, the benchmarks and users (cf. ContactMechanics ``ReferenceSolutions``).

* Infinite film, shifted plane ``h_s``: drag
  ``F = 6 pi eta R^2 (-dD/dt)/(D + h_s)`` and ``D = h0 - V t + F/k`` give a Bernoulli equation,
  linear in ``y = 1/(D^ + h^_s)``, solved in closed form with ``erf``.
* Finite disk with ``p = 0`` at ``r_max`` (the paper's outer condition): integrating eq. 2 for a
  rigid paraboloid, ``p(r) = -3 eta R Ddot (1/H(r)^2 - 1/H_m^2)``, ``H = D + h_s + r^2/2R``, so

  .. math:: F = 6\\pi\\eta R^2 (-\\dot D)\\, g(D), \\qquad
            g = \\frac{\\Lambda^2}{(D+h_s)(D+h_s+\\Lambda)^2}, \\quad \\Lambda = r_{max}^2/2R,

  integrated to 1e-12 with an adaptive Runge-Kutta method.
* Navier slip factors (Vinogradova 1995): ``F = F_0 f^*(D/b)``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.special import erf


def spring_beta(k: float, h0: float, viscosity: float, R: float, V: float) -> float:
    """``beta = k h0^2/(6 pi eta R^2 V)``."""
    return k * h0**2 / (6 * math.pi * viscosity * R**2 * V)


def rigid_spring_dimensionless(t_hat, beta: float, hs_hat: float = 0.0) -> np.ndarray:
    """``D^(t^)`` of ``dD^/dt^ = -beta (D^ + h^_s)(D^ - 1 + t^)``, ``D^(0) = 1`` (closed form)."""
    t_hat = np.asarray(t_hat, dtype=float)
    c = 1.0 + hs_hat
    y0 = 1.0 / (1.0 + hs_hat)
    a = math.sqrt(beta / 2.0)
    # 1/(D+hs) = e^{b(t-c)^2/2}[y0 e^{-b c^2/2} + sqrt(pi b/2)(erf(a(t-c)) + erf(a c))]
    y = np.exp(beta * (t_hat - c) ** 2 / 2.0) * (
        y0 * np.exp(-beta * c**2 / 2.0)
        + math.sqrt(math.pi * beta / 2.0) * (erf(a * (t_hat - c)) + erf(a * c)))
    return 1.0 / y - hs_hat


def rigid_spring_infinite(t, *, R, viscosity, k, h0, V, hs=0.0):
    """Undeformed gap ``D(t)`` and force ``F(t)`` for the infinite film (SI)."""
    beta = spring_beta(k, h0, viscosity, R, V)
    t_hat = np.asarray(t, dtype=float) * V / h0
    D = h0 * rigid_spring_dimensionless(t_hat, beta, hs / h0)
    return D, k * (D - h0 + V * np.asarray(t, dtype=float))


def finite_disk_factor(D, *, R, r_max, hs=0.0):
    """``g(D)`` with ``F = 6 pi eta R^2 (-dD/dt) g(D)`` for ``p(r_max) = 0``."""
    lam = r_max**2 / (2 * R)
    H0 = np.asarray(D, dtype=float) + hs
    return lam**2 / (H0 * (H0 + lam) ** 2)


def rigid_spring_finite_disk(t, *, R, viscosity, k, h0, V, hs=0.0, r_max=None,
                             rtol=1e-12, atol=1e-24):
    """``D(t)`` and ``F(t)`` for a rigid sphere with ``p = 0`` at ``r_max`` (default 0.1 R).

    ``k = inf`` gives prescribed motion ``D = h0 - V t``.
    """
    t = np.asarray(t, dtype=float)
    r_max = 0.1 * R if r_max is None else r_max
    drag = 6 * math.pi * viscosity * R**2
    if math.isinf(k):
        D = h0 - V * t
        return D, drag * V * finite_disk_factor(D, R=R, r_max=r_max, hs=hs)

    def rhs(tt, y):
        F = k * (y[0] - h0 + V * tt)
        return [-F / (drag * finite_disk_factor(y[0], R=R, r_max=r_max, hs=hs))]

    sol = solve_ivp(rhs, (0.0, float(t.max())), [h0], method="DOP853", t_eval=t,
                    rtol=rtol, atol=atol)
    if not sol.success:
        raise RuntimeError(sol.message)
    D = sol.y[0]
    return D, k * (D - h0 + V * t)


def navier_slip_factor(D, b: float, walls: str = "both"):
    """``f* = F/F_0`` for Navier slip length ``b`` on one or both walls (Vinogradova 1995)."""
    x = np.asarray(D, dtype=float) / b
    if walls == "both":
        return (x / 3.0) * ((1.0 + x / 6.0) * np.log1p(6.0 / x) - 1.0)
    return 0.25 * (1.0 + 1.5 * x * ((1.0 + x / 4.0) * np.log1p(4.0 / x) - 1.0))
