"""Which elastic operator serves a scenario, and its matrix ``w = K p`` on a grid.

The choice (rigid zeros, half-space ring kernel, full layered X kernel, or the two-term
thin-layer operator) is the one place both the stepping solver and the paper's Picard scheme
take their elastic operator from; full matrices come through the in-process cache
(:mod:`drainage_model.physics.elastic_cache`).
"""

from __future__ import annotations

import math

import numpy as np

from .elastic_cache import cached_influence_matrix
from .elastic_matrix import DEFAULT_MAX_XI_POINTS, thin_layer_operator, xi_point_count
from .radial_grid import RadialGrid

__all__ = ["THIN_LAYER_MAX_T", "elastic_matrix_for", "elastic_operator_kind"]

#: The two-term thin-layer operator (Wang & Frechette 2018 eq. 5 expanded for xi delta << 1)
#: replaces the full X kernel only when the full kernel's xi quadrature would exceed its cost
#: bound AND the layer is this thin compared with the hydrodynamic radius: its error on the
#: deformation under the drainage load is ~43 (delta/c)^2 at nu = 1/2 with c = sqrt(2 R D)
#: (measured, tests/physics/test_elastic_matrix.py), i.e. <= 0.2 % at D = h0 for
#: T = delta/sqrt(R h0) <= 0.01.
THIN_LAYER_MAX_T = 0.01


def elastic_operator_kind(scenario, grid: RadialGrid) -> str:
    """Which elastic operator serves the scenario: "rigid", "half_space", "layered" (full
    X kernel) or "thin_layer" (two-term operator, when the full kernel's xi quadrature would
    exceed its cost bound and T = delta/sqrt(R h0) <= THIN_LAYER_MAX_T). A layer too thin for
    the full kernel but too thick for the two-term operator raises a ParameterError."""
    c = scenario.coating
    if c.model != "layered":
        return c.model
    if xi_point_count(grid.outer_radius, c.thickness) <= DEFAULT_MAX_XI_POINTS:
        return "layered"
    T = c.thickness / math.sqrt(scenario.geometry.sphere_radius * scenario.apparatus.initial_gap)
    return "thin_layer" if T <= THIN_LAYER_MAX_T else "layered"


def elastic_matrix_for(scenario, grid: RadialGrid) -> np.ndarray:
    """Dense influence matrix ``w = K p`` on the grid nodes (zeros for a rigid wall), read-only
    where it comes from the cache (the full models)."""
    c = scenario.coating
    kind = elastic_operator_kind(scenario, grid)
    if kind == "rigid":
        return np.zeros((grid.n_nodes, grid.n_nodes))
    if kind == "thin_layer":  # tridiagonal: cheaper to rebuild than to cache
        return thin_layer_operator(grid.r, youngs_modulus=c.youngs_modulus,
                                   poisson_ratio=c.poisson_ratio, thickness=c.thickness)
    return cached_influence_matrix(grid.r, model=kind, youngs_modulus=c.youngs_modulus,
                                   poisson_ratio=c.poisson_ratio,
                                   thickness=c.thickness if kind == "layered" else None)
