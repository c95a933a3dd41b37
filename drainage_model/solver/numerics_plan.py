"""How a run's grid and time tolerance are chosen from ``numerics.accuracy`` (issue 12).

The target is the largest error of h(r, t) over the contact zone (h <= min h + 500 nm) at
every output and profile time. It is split between space (``SPACE_SHARE``) and time:

* time: ``rtol`` such that the time-error bound
  ``TIME_ERROR_FACTOR (rtol (h + h_s) + atol)`` (:mod:`.error_estimate`) stays within the time
  share for the thickest film of the zone, ``h0 + h_s + 500 nm``;
* space: a :func:`~drainage_model.physics.radial_grid.zone_grid` (near-uniform over the
  contact zone, geometric beyond) whose node count comes from a *pilot pair*: the scenario run
  on 40 and 20 panels at a loose tolerance, which gives the zone's radius (the largest over the
  run) and a Richardson estimate of the space error; the error of a second-order scheme then
  scales as ``(panels)^-2``.

Explicit ``numerics.radial_nodes`` / ``numerics.rtol`` override the choice (the grid is then
the classic :func:`default_grid`). The plan depends only on the scenario, so that a solver
rebuilt from the same scenario (an FMU, a sweep worker) gets the same grid bit for bit.
"""

from __future__ import annotations

import dataclasses as dc
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..physics.radial_grid import RadialGrid, stretched_grid, zone_grid
from .error_estimate import (
    TIME_ERROR_FACTOR,
    ZONE_DEPTH,
    nodes_for,
    richardson_estimate,
)
from .protocol_run import run_protocol

__all__ = ["NumericsPlan", "companion_grid", "default_grid", "plan_numerics", "rtol_for"]

#: Share of the accuracy budget given to the space error (the rest goes to time).
SPACE_SHARE = 0.75
#: The node count is aimed at this fraction of the space share (Richardson's estimate of a
#: pre-asymptotic pilot is +-20 %; a miss costs a refinement run).
AIM = 0.85
#: Pilot pair: panels of the finer pilot grid (its companion has half) and its tolerance.
PILOT_PANELS = 40
PILOT_RTOL = 1e-3
#: Bounds of the automatic panel count (nodes = panels + 1).
MIN_AUTO_PANELS, MAX_AUTO_PANELS = 40, 1600
#: Fraction of the panels inside the zone radius, and the zone radius over the largest
#: contact-zone radius the pilot saw.
ZONE_FRACTION = 0.7
ZONE_MARGIN = 1.05
#: Bounds of the automatic rtol.
MIN_AUTO_RTOL, MAX_AUTO_RTOL = 1e-9, 1e-3


@dataclass(frozen=True, eq=False)
class NumericsPlan:
    """The grid and time tolerance a run uses, and why (SI)."""

    grid: RadialGrid
    rtol: float
    #: the nested grid of every second node, for the Richardson estimate
    companion: RadialGrid
    #: how the grid was chosen: "accuracy" (pilot pair) or "explicit" (radial_nodes given)
    origin: str
    zone_radius: float | None = None
    #: the space error the pilot pair predicts on ``grid`` (m), None for explicit grids
    predicted_space_error: float | None = None
    pilot_wall_time: float = 0.0


#: Nodes of :func:`default_grid` when ``numerics.radial_nodes`` is automatic (profiles of the
#: rigid shortcut, which are exact and need no accuracy-driven grid).
DEFAULT_GRID_NODES = 201


def default_grid(scenario) -> RadialGrid:
    """Stretched grid: ~60 % of the panels within 2.5 sqrt(R h0) (the contact/dimple zone);
    the grid of an explicit ``numerics.radial_nodes`` (else of ``DEFAULT_GRID_NODES``)."""
    R = scenario.geometry.sphere_radius
    h0 = scenario.apparatus.initial_gap
    r_max = scenario.outer_radius
    fine = 2.5 * math.sqrt(R * h0)
    n = scenario.numerics.radial_nodes or DEFAULT_GRID_NODES
    return stretched_grid(r_max, n - 1, min(fine, r_max))


def companion_grid(grid: RadialGrid) -> RadialGrid:
    """Every second node of ``grid`` (and ``r_max``): nested, for the Richardson estimate.

    With an even panel count this is the same smooth map at half the resolution; with an odd
    one the last companion panel is 1.5 fine panels wide (next to ``r_max``, where p -> 0)."""
    r = grid.r[::2]
    if r[-1] != grid.r[-1]:
        r = np.append(r, grid.r[-1])
    return RadialGrid(r)


def rtol_for(scenario) -> float:
    """The time tolerance: explicit ``numerics.rtol``, or the one whose time-error bound on
    the thickest film of the contact zone is the time share of the accuracy."""
    nm = scenario.numerics
    if nm.rtol is not None:
        return nm.rtol
    budget = (1.0 - SPACE_SHARE) * nm.accuracy / TIME_ERROR_FACTOR - nm.atol
    thickest = scenario.apparatus.initial_gap + scenario.fluid.shifted_plane + ZONE_DEPTH
    rtol = budget / thickest if budget > 0 else MIN_AUTO_RTOL
    return float(min(MAX_AUTO_RTOL, max(MIN_AUTO_RTOL, rtol)))


#: Output times of a pilot run (its zone radius is the largest over them).
PILOT_OUTPUTS = 48


def _pilot_scenario(scenario):
    pr = scenario.protocol
    interval = max(pr.output_interval, pr.end_time / PILOT_OUTPUTS)
    return dc.replace(scenario, protocol=dc.replace(pr, profile_times=(),
                                                    output_interval=interval))


def _zone_radius(result, r: np.ndarray) -> float:
    """Largest radius of the contact zone (h <= min h + ZONE_DEPTH) over the run's times."""
    gaps = result.extra["gaps"]
    if gaps.size == 0:
        return 0.0
    zone = gaps <= gaps.min(axis=1, keepdims=True) + ZONE_DEPTH
    return float(np.max(np.where(zone, r[None, :], 0.0)))


def plan_numerics(scenario, make_solver: Callable[..., object]) -> NumericsPlan:
    """Choose the grid and the time tolerance for ``scenario`` (module doc).

    ``make_solver(scenario, grid=..., rtol=...)`` builds a stepping solver (the
    :class:`~drainage_model.solver.stepper.DrainageSolver` class): the planner runs the pilot
    pair with it and never builds one itself, which keeps this module below the stepper.
    """
    import time as _time

    nm = scenario.numerics
    rtol = rtol_for(scenario)
    if nm.radial_nodes is not None:
        grid = default_grid(scenario)
        return NumericsPlan(grid=grid, rtol=rtol, companion=companion_grid(grid),
                            origin="explicit")
    r_max = scenario.outer_radius
    R = scenario.geometry.sphere_radius
    # first guess of the zone: the undeformed paraboloid's, widened by the flattening
    zone0 = min(1.4 * math.sqrt(2.0 * R * ZONE_DEPTH), ZONE_FRACTION * r_max)
    wall0 = _time.perf_counter()
    pilot = _pilot_scenario(scenario)
    zone = zone0
    space = None
    try:
        grids = [zone_grid(r_max, n, zone0, ZONE_FRACTION)
                 for n in (PILOT_PANELS, PILOT_PANELS // 2)]
        runs = []
        for g in grids:
            t0 = _time.perf_counter()
            sol = make_solver(pilot, grid=g, rtol=PILOT_RTOL)
            runs.append(run_protocol(pilot, sol, wall0=t0, setup_time=0.0, keep_gaps=True))
        est = richardson_estimate(runs[0], runs[1], r_fine=grids[0].r, r_coarse=grids[1].r,
                                  rtol=0.0, atol=0.0, shifted_plane=scenario.fluid.shifted_plane,
                                  accuracy=nm.accuracy)
        space = est.space if est.space > 0 else est.profile
        zone = max(_zone_radius(runs[0], grids[0].r), 0.5 * zone0)
        zone = min(ZONE_MARGIN * zone, ZONE_FRACTION * r_max)
    except Exception:  # noqa: BLE001  a pilot that fails (contact at once, ...) plans blind
        space = None
    target = AIM * SPACE_SHARE * nm.accuracy
    if space is None:
        panels = 200
        predicted = None
    else:
        panels = nodes_for(space, PILOT_PANELS, target, lo=MIN_AUTO_PANELS, hi=MAX_AUTO_PANELS)
        predicted = space * (PILOT_PANELS / panels) ** 2
    grid = zone_grid(r_max, panels, zone, ZONE_FRACTION)
    return NumericsPlan(grid=grid, rtol=rtol, companion=companion_grid(grid), origin="accuracy",
                        zone_radius=zone, predicted_space_error=predicted,
                        pilot_wall_time=_time.perf_counter() - wall0)


def refined_plan(plan: NumericsPlan, space_error: float, accuracy: float) -> NumericsPlan:
    """The next grid after a run whose measured space error missed the target: at least
    twice the panels, so that the run just made becomes the new companion (nested)."""
    panels = plan.grid.n_nodes - 1
    want = nodes_for(space_error, panels, AIM * SPACE_SHARE * accuracy,
                     lo=2 * panels, hi=max(2 * panels, MAX_AUTO_PANELS))
    # keep the grids nested: a multiple of the old panel count
    want = panels * max(2, int(math.ceil(want / panels)))
    r_max = plan.grid.outer_radius
    grid = zone_grid(r_max, want, plan.zone_radius, ZONE_FRACTION)
    comp = plan.grid if want == 2 * panels else companion_grid(grid)
    return dc.replace(plan, grid=grid, companion=comp, predicted_space_error=None)
