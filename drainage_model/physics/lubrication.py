"""Reynolds lubrication (paper eq. 1-2) in conservative finite-volume form.

.. math::  \\frac{\\partial h}{\\partial t} = \\frac{1}{r}\\frac{\\partial}{\\partial r}
           \\left( r\\, m(h) \\frac{\\partial p}{\\partial r} \\right),
           \\qquad m(h) = \\frac{(h + h_s)^3}{12\\eta}\\,\\phi

``h_s`` is the shifted no-slip plane of eq. 2 (Vinogradova & Yakubov 2006). The optional
Navier slip factor ``phi`` (slip length ``b``; Vinogradova, Langmuir 11, 2213 (1995))
multiplies the flux:
two slipping walls ``phi = 1 + 6b/H``, one wall ``phi = (H + 4b)/(H + b)``, ``H = h + h_s``.

Discretely (radial_grid.py), with the face gap
``h_{i+1/2} = (h_i + h_{i+1})/2 - (r_{i+1}-r_i)^2/8R`` (the mean of the nodal gaps, with the
paraboloid's part made exact; second order),

.. math::  (L(h) p)_i = G_{i+1/2} m(h_{i+1/2}) (p_{i+1} - p_i)
                       - G_{i-1/2} m(h_{i-1/2}) (p_i - p_{i-1}),

``G = f/(r_{i+1}-r_i)``, zero flux at ``r = 0`` and ``p_N = 0`` at ``r_max``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .radial_grid import RadialGrid


@dataclass(frozen=True)
class Mobility:
    """Film mobility ``m(h)`` and its derivative for the shifted plane and Navier slip."""

    viscosity: float
    shifted_plane: float = 0.0
    slip_length: float = 0.0
    slip_walls: str = "both"

    def __call__(self, h: np.ndarray, derivative: bool = True
                 ) -> tuple[np.ndarray, np.ndarray | None]:
        """Return ``(m, dm/dh)`` (``dm/dh`` None unless ``derivative``); NaN where
        ``h + h_s <= 0`` (outside the model)."""
        H = h + self.shifted_plane
        H = np.where(H > 0.0, H, np.nan)
        c = 1.0 / (12.0 * self.viscosity)
        b = self.slip_length
        if b == 0.0:
            return c * H**3, (3.0 * c * H**2 if derivative else None)
        if self.slip_walls == "both":
            # m = c (H^3 + 6 b H^2)
            return c * (H**3 + 6.0 * b * H**2), c * (3.0 * H**2 + 12.0 * b * H)
        # one wall: m = c H^3 (H + 4b)/(H + b)
        q = (H + 4.0 * b) / (H + b)
        dq = -3.0 * b / (H + b) ** 2
        return c * H**3 * q, c * (3.0 * H**2 * q + H**3 * dq)


def _face_differences(p: np.ndarray) -> np.ndarray:
    """``p_{i+1} - p_i`` over the faces i+1/2, i = 0..N-1, with ``p_N = 0`` at r_max."""
    dp = np.empty_like(p)
    np.subtract(p[1:], p[:-1], out=dp[:-1])
    dp[-1] = -p[-1]
    return dp


class LubricationOperator:
    """The discrete Reynolds operator on a fixed grid, built once (geometry precomputed)."""

    def __init__(self, grid: RadialGrid, mobility: Mobility, sphere_radius: float):
        self.grid = grid
        self.mobility = mobility
        self.G = grid.face_conductance_geometry  # length N (faces 0..N-1)
        self.n = grid.n_nodes - 1  # number of pressure unknowns
        # The undeformed gap is the paraboloid r^2/2R: the mean of the two nodal values
        # overshoots its face value by (r_{i+1} - r_i)^2/(8R); remove that part exactly.
        self.face_shift = np.diff(grid.r) ** 2 / (8.0 * sphere_radius)

    def face_coefficients(self, h: np.ndarray, derivative: bool = True
                          ) -> tuple[np.ndarray, np.ndarray | None]:
        """Face conductances ``G m(h_f)`` and ``G m'(h_f)/2`` (= d/dh_i = d/dh_{i+1}; None
        unless ``derivative``)."""
        hf = 0.5 * (h[:-1] + h[1:]) - self.face_shift
        m, dm = self.mobility(hf, derivative)
        return self.G * m, (0.5 * self.G * dm if derivative else None)

    def apply(self, h: np.ndarray, p: np.ndarray) -> np.ndarray:
        """``L(h) p`` at the unknown nodes; ``h`` has N+1 entries, ``p`` N (p_N = 0)."""
        cond, _ = self.face_coefficients(h, derivative=False)
        flux = cond * _face_differences(p)  # outward flux through face i+1/2 (per radian)
        out = flux.copy()
        out[1:] -= flux[:-1]
        return out

    def outer_flux(self, h: np.ndarray, p: np.ndarray) -> float:
        """Volume flux per radian into the domain through the last face (next to r_max)."""
        cond, _ = self.face_coefficients(h, derivative=False)
        return float(cond[-1] * (0.0 - p[-1]))

    def jacobian_parts(self, h: np.ndarray, p: np.ndarray):
        """Tridiagonal ``L(h)`` (lower, diag, upper) and the rows of ``dL/dh . p``.

        ``(L p)_i`` depends on ``h_{i-1}, h_i, h_{i+1}`` through the two face mobilities; with
        ``q_f = G m'(h_f)/2 (p_{i+1}-p_i)``: ``d/dh_{i-1} = -q_{i-1/2}``,
        ``d/dh_i = q_{i+1/2} - q_{i-1/2}``, ``d/dh_{i+1} = q_{i+1/2}``.
        """
        cond, dcond = self.face_coefficients(h)
        dp = _face_differences(p)
        q = dcond * dp  # per face
        n = self.n
        diag = -cond.copy()
        diag[1:] -= cond[:-1]
        upper = cond[:-1]  # d(Lp)_i/dp_{i+1}, i = 0..n-2
        lower = cond[:-1]  # d(Lp)_{i+1}/dp_i
        q_plus = q  # q_{i+1/2} for i = 0..n-1
        q_minus = np.concatenate(([0.0], q[:-1]))  # q_{i-1/2}
        return (lower, diag, upper), (q_minus, q_plus - q_minus, q_plus, n)
