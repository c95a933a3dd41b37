"""Coefficients and difference-array algebra of the variable-order NDF/BDF family.

The quasi-constant step-size formulation of Shampine & Reichelt, "The MATLAB ODE suite",
SIAM J. Sci. Comput. 18 (1997) (ode15s, orders 1-5, NDF with Klopfenstein's kappa), in the
backward-difference representation used by scipy's ``integrate._ivp.bdf``. The history is
kept as the modified divided differences ``D[j] = nabla^j y_n`` at a uniform spacing ``h``;
changing the step re-expresses the same interpolating polynomial at a new spacing.
"""

from __future__ import annotations

import numpy as np

MAX_ORDER = 5
# Numerical differentiation formulas: kappa per order (Shampine & Reichelt 1997, Table 1).
KAPPA = np.array([0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0])
GAMMA = np.hstack((0.0, np.cumsum(1.0 / np.arange(1, MAX_ORDER + 1))))
ALPHA = (1.0 - KAPPA) * GAMMA
ERROR_CONST = KAPPA * GAMMA + 1.0 / np.arange(1, MAX_ORDER + 2)


def _compute_r(order: int, factor: float) -> np.ndarray:
    """Matrix mapping differences at spacing h to spacing ``factor*h`` (ode15s eq. 2.6)."""
    i = np.arange(1, order + 1)[:, None]
    j = np.arange(1, order + 1)
    m = np.zeros((order + 1, order + 1))
    m[1:, 1:] = (i - 1 - factor * j) / i
    m[0] = 1.0
    return np.cumprod(m, axis=0)


#: ``_compute_r(order, 1)`` per order (a constant of the family)
_U = tuple(_compute_r(order, 1.0) for order in range(MAX_ORDER + 1))


def change_differences(d: np.ndarray, order: int, factor: float) -> None:
    """Rescale the difference array ``d`` in place for a step size multiplied by ``factor``."""
    ru = _compute_r(order, factor).dot(_U[order])
    d[: order + 1] = ru.T.dot(d[: order + 1])


def dense_weights(t: float, t_now: float, h: float, order: int) -> np.ndarray:
    """Weights ``w_j`` with ``y(t) = D[0] + sum_j w_j D[j]`` inside the last step."""
    t_shift = t_now - h * np.arange(order)
    denom = h * (1 + np.arange(order))
    return np.cumprod((t - t_shift) / denom)
