"""A grid that puts nodes where the error is: equidistribution of the pilot pair's own
per-node error.

The pilot pair (a run and its companion on every second node) gives, at each shared node,
the Richardson estimate ``E(r)`` of the run's error, largest over the sample times inside the
contact zone of each time (:mod:`.error_estimate`). A second-order error behaves locally as
``E = C(r) dr(r)^2``, so the spacing that brings it to ``target`` everywhere is
``dr = sqrt(target / C)``: a grid of density ``rho = sqrt(E / target) / dr_pilot`` (panels
per metre) equidistributes the error (de Boor 1973; Huang & Russell, *Adaptive Moving Mesh
Methods*, 2011, ch. 2) and its integral is the panel count the target needs. On a film that
flattens, the error sits on the edge of the contact zone, which travels outward over the run;
the largest error over the times makes one fixed grid fine along the whole path. The
density is floored by the pilot grid's own density (the film outside the zone and the
pressure's far field, whose resistance sets the pressure level, stay as resolved as in the
pilot) and smoothed over a few pilot cells, so that the map is smooth (the Richardson
estimate of the run assumes a smooth map).
"""

from __future__ import annotations

import numpy as np

from ..physics.radial_grid import RadialGrid, density_grid

__all__ = ["SMOOTHING_PASSES", "adapted_grid", "density_panels", "error_density"]

#: The density's floor: this share of the pilot grid's own density.
FLOOR_SHARE = 1.0
#: Smoothing passes of the [1, 2, 1] / 4 filter over the pilot's shared nodes.
SMOOTHING_PASSES = 2


def _smooth(y: np.ndarray) -> np.ndarray:
    """Running maximum over neighbours, then SMOOTHING_PASSES [1, 2, 1] / 4 passes (ends
    reflected): a density that varies over a few pilot cells."""
    y = np.maximum(y, np.maximum(np.roll(y, 1), np.roll(y, -1)))
    y[0], y[-1] = max(y[0], y[1]), max(y[-1], y[-2])
    for _ in range(SMOOTHING_PASSES):
        p = np.concatenate(([y[1]], y, [y[-2]]))
        y = 0.25 * p[:-2] + 0.5 * p[1:-1] + 0.25 * p[2:]
    return y


def error_density(errors: np.ndarray, pilot: RadialGrid, target: float,
                  ) -> tuple[np.ndarray, np.ndarray]:
    """``(knots, density)``: the panels per metre that bring the pilot's per-node ``errors``
    (at every second node of ``pilot``) to ``target``, at least the pilot's own density
    times FLOOR_SHARE."""
    knots = pilot.r[::2]
    if knots[-1] != pilot.r[-1]:
        knots = np.append(knots, pilot.r[-1])
    errs = np.zeros(knots.size)
    errs[:errors.size] = errors
    own = FLOOR_SHARE / np.gradient(pilot.r)  # a share of the pilot's panels per metre
    own_k = np.interp(knots, pilot.r, own)
    need = np.sqrt(np.maximum(errs, 0.0) / target) * own_k / FLOOR_SHARE
    return knots, _smooth(np.hypot(need, own_k))


def density_panels(knots: np.ndarray, density: np.ndarray) -> float:
    """The panel count of a density: its integral over the radius."""
    return float(np.sum(0.5 * (density[:-1] + density[1:]) * np.diff(knots)))


def adapted_grid(knots: np.ndarray, density: np.ndarray, n_panels: int) -> RadialGrid:
    """The grid of ``n_panels`` panels that equidistributes ``density``."""
    return density_grid(knots, density, n_panels)
