"""Radial grid and the finite-volume geometry of the axisymmetric film.

Nodes ``r_0 = 0 < r_1 < ... < r_N = r_max``; the pressure is an unknown at nodes ``0..N-1``
and ``p(r_max) = 0`` (the paper's outer condition, "the pressure past r < 0.1R is set at 0").
Node ``i`` owns the control volume ``[f_{i-1/2}, f_{i+1/2}]`` with faces at the midpoints
(``f_{-1/2} = 0``) and weight ``A_i = (f_{i+1/2}^2 - f_{i-1/2}^2)/2`` (area per radian), so that
the conservative form of eq. 1-2 reads ``A_i dh_i/dt = [r m(h) dp/dr]_{i-1/2}^{i+1/2}``.

The spacing follows a smooth sinh map: nearly uniform over the
contact/dimple region ``r < r_fine`` and stretched geometrically out to ``r_max``; a smooth map
keeps the finite-volume scheme second order.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .root_finding import brentq  # not scipy.optimize: 0.1 s of import


@dataclass(frozen=True, eq=False)
class RadialGrid:
    """Nodes, faces, control volumes and force weights of a radial grid (SI, metres)."""

    r: np.ndarray
    faces: np.ndarray = field(init=False)
    volumes: np.ndarray = field(init=False)
    force_weights: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        r = np.asarray(self.r, dtype=float)
        if r.ndim != 1 or r.size < 3 or r[0] != 0.0 or np.any(np.diff(r) <= 0):
            raise ValueError("radial grid must be strictly increasing, start at 0, >= 3 nodes")
        faces = 0.5 * (r[:-1] + r[1:])
        f_lo = np.concatenate(([0.0], faces[:-1]))
        volumes = 0.5 * (faces**2 - f_lo**2)
        # F = 2 pi int_0^rmax r p dr as the control-volume sum 2 pi sum A_i p_i: the quadrature
        # consistent with the finite-volume Reynolds operator (its error on the rigid drainage
        # force was 4x smaller than that of the piecewise-linear (hat) rule; both O(dr^2)).
        w = volumes.copy()
        # The last unknown's volume reaches the face next to r_max, where p -> 0: its share is
        # dropped (an O(dr^2) quadrature choice, consistent with p = 0 at r_max). Changing it
        # moves F by ~1e-7 relative but makes contact runs round-off sensitive at that level.
        w[-1] = 0.0
        object.__setattr__(self, "r", r)
        object.__setattr__(self, "faces", faces)
        object.__setattr__(self, "volumes", volumes)
        object.__setattr__(self, "force_weights", 2.0 * np.pi * w)

    @property
    def n_nodes(self) -> int:
        return self.r.size

    @property
    def outer_radius(self) -> float:
        return float(self.r[-1])

    @property
    def face_conductance_geometry(self) -> np.ndarray:
        """``f_{i+1/2} / (r_{i+1} - r_i)``: the geometric factor of each face flux."""
        return self.faces / np.diff(self.r)


def stretched_grid(outer_radius: float, n_panels: int, fine_radius: float,
                   fine_fraction: float = 0.6) -> RadialGrid:
    """Grid ``r(s) = r_max sinh(lam s)/sinh(lam)``, ``s = k/n_panels``, with ``lam`` chosen so
    that a fraction ``fine_fraction`` of the panels lies inside ``fine_radius``.

    When ``fine_radius/outer_radius >= fine_fraction`` the grid is uniform.
    """
    if n_panels < 2:
        raise ValueError("n_panels must be >= 2")
    ratio = fine_radius / outer_radius
    s = np.arange(n_panels + 1) / n_panels
    if ratio >= fine_fraction:
        r = outer_radius * s
    else:
        # sinh(lam*phi)/sinh(lam) decreases from phi (lam -> 0) towards 0: one root in lam.
        def g(lam: float) -> float:
            return np.sinh(lam * fine_fraction) / np.sinh(lam) - ratio

        lam = brentq(g, 1e-9, 700.0 / max(1.0, 1.0 / fine_fraction), xtol=1e-14)
        r = outer_radius * np.sinh(lam * s) / np.sinh(lam)
    r[0] = 0.0
    r[-1] = outer_radius
    return RadialGrid(r)


def zone_grid(outer_radius: float, n_panels: int, zone_radius: float,
              zone_fraction: float = 0.7) -> RadialGrid:
    """Grid that is uniform over the contact zone and widens linearly beyond it:

    .. math::  r(s) = A \\left(s + \\tfrac{\\beta}{2}\\,(s - s_z)_+^2\\right),
               \\qquad s = k / n_{panels},

    with ``s_z = zone_fraction`` of the panels inside ``r(s_z) = zone_radius`` (spacing
    ``A / n_panels`` there) and ``beta`` such that ``r(1) = outer_radius``: the spacing
    ``r'(s) = A (1 + beta (s - s_z)_+)`` is continuous and grows by a constant amount per panel
    outside, so the cells next to ``r_max`` -- whose resistance sets the pressure level
    everywhere (p(r) is an integral of the flux out to r_max) -- stay moderately fine. The grid
    with ``n_panels / 2`` panels is every second node of this one (nested grids for Richardson
    error estimates); the finite-volume scheme stays second order on it (measured,
    tests/solver/test_accuracy.py).

    Against :func:`stretched_grid` at the same node count (whose sinh map refines the centre),
    the rim of a dimple or wimple gets a 2-4 times finer spacing: on the paper's Fig. 4b the
    largest contact-zone error at 201 nodes drops from 0.35 nm to 0.08 nm, on an 11 um coating
    from 2.1 nm to 0.34 nm (benchmarks/accuracy.py).
    """
    if n_panels < 2:
        raise ValueError("n_panels must be >= 2")
    if not 0.0 < zone_fraction < 1.0:
        raise ValueError(f"zone_fraction = {zone_fraction} is invalid: must be in (0, 1)")
    s_z = zone_fraction
    s = np.arange(n_panels + 1) / n_panels
    if zone_radius >= outer_radius * s_z:  # the zone fills the domain: uniform grid
        r = outer_radius * s
    else:
        a = zone_radius / s_z
        beta = 2.0 * (outer_radius / a - 1.0) / (1.0 - s_z) ** 2
        r = a * (s + 0.5 * beta * np.clip(s - s_z, 0.0, None) ** 2)
    r[0] = 0.0
    r[-1] = outer_radius
    return RadialGrid(r)


def uniform_grid(outer_radius: float, n_panels: int) -> RadialGrid:
    """The paper's grid: evenly spaced nodes on ``[0, r_max]``."""
    return RadialGrid(outer_radius * np.arange(n_panels + 1) / n_panels)


def density_grid(knots: np.ndarray, density: np.ndarray, n_panels: int) -> RadialGrid:
    """Grid that equidistributes ``density`` (nodes per metre, up to a factor; piecewise
    linear between ``knots``, which run from 0 to ``r_max``): node ``k`` sits where the
    integral of the density from 0 reaches ``k / n_panels`` of its total.

    The map ``r(s)`` has a continuous derivative ``1 / density`` (a smooth density gives a
    smooth map, which keeps the finite-volume scheme second order), and the grid with
    ``n_panels / 2`` panels is every second node of this one.
    """
    x = np.asarray(knots, dtype=float)
    rho = np.asarray(density, dtype=float)
    if n_panels < 2:
        raise ValueError("n_panels must be >= 2")
    if x.ndim != 1 or x.shape != rho.shape or x.size < 2 or x[0] != 0.0 \
            or np.any(np.diff(x) <= 0) or not np.all(rho > 0) or not np.isfinite(rho).all():
        raise ValueError("density grid: knots must increase from 0, density must be > 0")
    dx = np.diff(x)
    cum = np.concatenate(([0.0], np.cumsum(0.5 * (rho[:-1] + rho[1:]) * dx)))
    target = cum[-1] * np.arange(n_panels + 1) / n_panels
    j = np.clip(np.searchsorted(cum, target, side="right") - 1, 0, x.size - 2)
    # within knot interval j: rho_j u + (rho_{j+1} - rho_j) u^2 / (2 dx_j) = target - cum_j
    a = 0.5 * (rho[j + 1] - rho[j]) / dx[j]
    b = rho[j]
    c = target - cum[j]
    disc = np.sqrt(np.maximum(b * b + 4.0 * a * c, 0.0))
    u = 2.0 * c / (b + disc)  # the root in [0, dx_j], free of cancellation for a -> 0
    r = x[j] + np.minimum(u, dx[j])
    r[0] = 0.0
    r[-1] = x[-1]
    return RadialGrid(r)


def refined_grid(grid: RadialGrid) -> RadialGrid:
    """Twice the panels of ``grid`` on (nearly) its own map: the nodes kept, a node inserted
    in every panel by the four-point (cubic) interpolation of ``r(s)`` at the panel's middle,
    one-sided at the ends. Exact for a map that is cubic in ``s`` over four nodes, so the
    refined grid is as smooth as the grid; ``grid`` is its every second node."""
    r = grid.r
    if r.size < 4:
        mid = 0.5 * (r[:-1] + r[1:])
    else:
        mid = np.empty(r.size - 1)
        mid[1:-1] = (9.0 * (r[1:-2] + r[2:-1]) - (r[:-3] + r[3:])) / 16.0
        mid[0] = (3.0 * r[0] + 6.0 * r[1] - r[2]) / 8.0
        mid[-1] = (3.0 * r[-1] + 6.0 * r[-2] - r[-3]) / 8.0
        bad = (mid <= r[:-1]) | (mid >= r[1:])
        mid[bad] = 0.5 * (r[:-1] + r[1:])[bad]  # a grid too rough for the cubic: midpoints
    out = np.empty(2 * r.size - 1)
    out[::2] = r
    out[1::2] = mid
    return RadialGrid(out)
