"""How a run's grid and time tolerance are chosen from ``numerics.accuracy``.

The target is the largest error of h(r, t) over the contact zone (h <= min h + 500 nm) at
every output and profile time, space and time together. The error behaves as
``a dr^2 + b rtol`` (:mod:`.error_estimate`), so a *pilot pair* -- the scenario run on 40
panels at rtol 1e-3 and on 20 panels at 4e-3, ~30 ms -- measures the error ``e_p`` of the
first by Richardson extrapolation, and reducing both terms by the same factor
``f = e_p / target`` (panels x sqrt(f), rtol / f) aims the run at the target with the pilot's
own balance of space and time. The pilot also gives the largest radius of the contact zone
over the run, the region that a :func:`~drainage_model.physics.radial_grid.zone_grid` keeps
uniform.

Where the zone grid would need more than ADAPT_ABOVE panels, the error is usually not spread
over the zone: on a film that flattens under a stiff spring it sits on the edge of the zone,
which travels outward. There ADAPT_PASSES more pilot pairs of ~ADAPT_PILOT_PANELS panels run,
each on the grid that equidistributes the per-node error of the pair before
(:mod:`.grid_adaptation`), and the run takes the last pair's equidistributing grid when it
needs fewer nodes than the zone grid (its panels: the larger of the equidistribution's count
and the last pair's own map scaled by sqrt(f)). A first pilot pair that fails (a film that
closes where 40 coarse panels cannot follow it) is repeated on twice the panels.

The companion of the error estimate is the nested grid of every second node at four times the
tolerance; a run that misses the target is repeated with twice the panels at a quarter of the
tolerance on the same map (:func:`~drainage_model.physics.radial_grid.refined_grid`), so that
it and the run before form the next pair (:func:`refined_plan`).

Explicit ``numerics.radial_nodes`` / ``numerics.rtol`` override the choice (the grid is then
the classic :func:`default_grid`, and an automatic rtol comes from :func:`rtol_for`). The plan
depends only on the scenario, so that a solver rebuilt from the same scenario (an FMU, a sweep
worker) gets the same grid bit for bit; :mod:`.plan_cache` keeps it (in the process and on
disk), so the pilot pair runs once per scenario and machine.
"""

from __future__ import annotations

import dataclasses as dc
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..physics.radial_grid import RadialGrid, refined_grid, stretched_grid, zone_grid
from .error_estimate import (
    COMPANION_RTOL_FACTOR,
    STEP_SAMPLES,
    node_errors,
    nodes_for,
    richardson_estimate,
)
from .grid_adaptation import adapted_grid, density_panels, error_density
from .protocol_run import run_protocol

__all__ = ["NumericsPlan", "companion_grid", "default_grid", "explicit_plan", "plan_numerics",
           "refined_plan", "rtol_for"]

#: The run is aimed at this fraction of the accuracy (the pilot's prediction is good to
#: ~+-20 %; a miss costs a refinement run).
AIM = 0.65
#: Pilot pair: panels and tolerance of the finer pilot run (the other has half the panels and
#: COMPANION_RTOL_FACTOR times the tolerance).
PILOT_PANELS = 40
PILOT_RTOL = 1e-3
#: Output times of a pilot run (its zone radius is the largest over them).
PILOT_OUTPUTS = 48
#: Bounds of the automatic panel count (nodes = panels + 1).
MIN_AUTO_PANELS, MAX_AUTO_PANELS = 40, 1600
#: Fraction of the panels inside the zone radius, and the zone radius over the largest
#: contact-zone radius the pilot saw.
ZONE_FRACTION = 0.7
ZONE_MARGIN = 1.05
#: Bounds of the automatic rtol (the companion runs at COMPANION_RTOL_FACTOR times it).
MIN_AUTO_RTOL, MAX_AUTO_RTOL = 1e-10, 1e-3
#: Time error per unit rtol relative to the thickest film of the contact zone: measured
#: 0.04-0.14 on the paper's scenes (benchmarks/work_precision.py), so 0.3 keeps a margin. Only
#: for an automatic rtol with an explicit grid; the pilot sets it otherwise.
TIME_ERROR_PER_RTOL = 0.3
#: Share of the accuracy that an automatic rtol of an explicit grid may spend.
TIME_SHARE = 0.25
#: Zone grid spacing per Derjaguin radius of the surface forces (:func:`_surface_force_panels`).
SURFACE_FORCE_RESOLUTION = 8.0
#: An accuracy-driven run and its companion take at least this many steps over the protocol
#: (the step is capped at end_time / MIN_STEPS_PER_RUN): with fewer, the time error of a
#: smooth, slow run is set by a handful of large steps and does not scale with the tolerance,
#: which the Richardson estimate assumes (benchmarks/estimate_honesty.py: a 32-step run at 2.3
#: rtol h, its 4 rtol companion's error smaller; measured / estimate 1.57 and 1.55 in 2 of 20
#: random scenes, 0.85 and 1.07 with the cap).
MIN_STEPS_PER_RUN = 64
#: Adapted pilot pairs (:func:`_adapted_plan`): their panels, how many run one after the
#: other (each on the grid the pair before it equidistributes), and the zone pilot's panel
#: count above which they run (below it the zone grid is already cheap).
ADAPT_PILOT_PANELS = 80
ADAPT_PASSES = 2
ADAPT_ABOVE = 400


@dataclass(frozen=True, eq=False)
class NumericsPlan:
    """The grid and time tolerance a run uses, its companion, and why (SI)."""

    grid: RadialGrid
    rtol: float
    #: the nested grid of every second node and its tolerance, for the Richardson estimate
    companion: RadialGrid
    companion_rtol: float
    #: how the grid was chosen: "accuracy" (pilot pair) or "explicit" (radial_nodes given)
    origin: str
    zone_radius: float | None = None
    #: the error the pilot pair predicts for the run (m), None for explicit grids
    predicted_error: float | None = None
    pilot_wall_time: float = 0.0
    #: largest |central deformation| of the finer pilot run (m; None without a pilot): the
    #: screen of the effectively-rigid shortcut (:mod:`.simulation`)
    pilot_deformation: float | None = None
    #: largest time step of the run and its companion (s; None: unlimited), MIN_STEPS_PER_RUN
    #: steps over the protocol at least (:data:`MIN_STEPS_PER_RUN`)
    max_step: float | None = None
    #: the finer pilot run's accepted steps, its share of steps that refactorised and its
    #: rtol (None without a pilot): what :mod:`.forecast` scales to the run
    pilot_steps: int | None = None
    pilot_lu_share: float | None = None
    pilot_rtol: float | None = None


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
    """The time tolerance of an explicit grid: explicit ``numerics.rtol``, or the one whose
    time error (``TIME_ERROR_PER_RTOL`` rtol times the thickest film of the contact zone,
    ``h0 + h_s + numerics.contact_zone_depth``) is ``TIME_SHARE`` of the accuracy."""
    nm = scenario.numerics
    if nm.rtol is not None:
        return nm.rtol
    thickest = (scenario.apparatus.initial_gap + scenario.fluid.shifted_plane
                + nm.contact_zone_depth)
    rtol = TIME_SHARE * nm.accuracy / (TIME_ERROR_PER_RTOL * thickest)
    return float(min(MAX_AUTO_RTOL, max(MIN_AUTO_RTOL, rtol)))


def _pilot_scenario(scenario):
    """The scenario the pilot pair runs: PILOT_OUTPUTS output times and no profiles, so that
    the plan does not depend on the user's output interval or profile times."""
    pr = scenario.protocol
    return dc.replace(scenario, protocol=dc.replace(pr, profile_times=(),
                                                    output_interval=pr.end_time / PILOT_OUTPUTS))


def _zone_radius(result, r: np.ndarray, depth: float) -> float:
    """Largest radius of the contact zone (h <= min h + depth) over the run's times: where h
    crosses min h + depth beyond the zone's last node, interpolated linearly (the pilot's
    nodes are far apart where its grid widens)."""
    gaps = result.extra["gaps"]
    if gaps.size == 0:
        return 0.0
    level = gaps.min(axis=1, keepdims=True) + depth
    zone = gaps <= level
    last = np.max(np.where(zone, np.arange(r.size)[None, :], 0), axis=1)  # per time
    edge = r[last]
    inner = last < r.size - 1
    k = last[inner]
    rows = np.nonzero(inner)[0]
    h0, h1 = gaps[rows, k], gaps[rows, k + 1]
    frac = np.clip((level[rows, 0] - h0) / np.where(h1 > h0, h1 - h0, np.inf), 0.0, 1.0)
    edge[inner] = r[k] + frac * (r[k + 1] - r[k])
    return float(np.max(edge))


def _surface_force_panels(scenario, pilot, zone: float) -> int:
    """Panels that resolve the surface forces: a disjoining pressure acts over
    ``l = sqrt(2 R (h_min + lambda_D))`` around the closest approach (the Derjaguin radius;
    h_min: the pilot's least film, at least the contact gap; lambda_D: the Debye length of a
    double layer), so the zone spacing is kept at ``l / SURFACE_FORCE_RESOLUTION``. Measured
    on a rigid sphere at 1 nm: a spacing of l/8 gives the surface force to ~1e-3 (second
    order)."""
    sf = scenario.surface_forces
    gaps = pilot.extra["gaps"]
    h_min = float(gaps.min()) if gaps.size else scenario.apparatus.initial_gap
    floor = sf.equilibrium_gap if sf.equilibrium_gap is not None else 1.65e-10  # contact gap
    h_eff = max(h_min, floor)
    if sf.electric_double_layer:
        from ..physics.surface_forces import disjoining_pressure_for

        h_eff += disjoining_pressure_for(scenario).debye_length or 0.0
    ell = math.sqrt(2.0 * scenario.geometry.sphere_radius * h_eff)
    panels = math.ceil(zone * SURFACE_FORCE_RESOLUTION / (ZONE_FRACTION * ell))
    return int(min(MAX_AUTO_PANELS, max(MIN_AUTO_PANELS, panels)))


def explicit_plan(scenario) -> NumericsPlan:
    """The plan of an explicit ``numerics.radial_nodes``: :func:`default_grid` and
    :func:`rtol_for`, fixed by the scenario alone (no pilot run)."""
    grid = default_grid(scenario)
    rtol = rtol_for(scenario)
    return NumericsPlan(grid=grid, rtol=rtol, companion=companion_grid(grid),
                        companion_rtol=min(0.1, COMPANION_RTOL_FACTOR * rtol),
                        origin="explicit")


def plan_numerics(scenario, make_solver: Callable[..., object]) -> NumericsPlan:
    """Choose the grid and the time tolerance for ``scenario`` (module doc).

    ``make_solver(scenario, grid=..., rtol=...)`` builds a stepping solver (the
    :class:`~drainage_model.solver.stepper.DrainageSolver` class): the planner runs the pilot
    pair with it and never builds one itself, which keeps this module below the stepper.
    """
    import time as _time

    from .plan_cache import load_plan, plan_key, store_plan

    nm = scenario.numerics
    if nm.radial_nodes is not None:
        return explicit_plan(scenario)
    wall0 = _time.perf_counter()
    key = plan_key(scenario)
    cached = load_plan(key)
    if cached is not None:  # the pilot pair ran before, in this process or on this machine
        return NumericsPlan(**cached, pilot_wall_time=_time.perf_counter() - wall0)
    plan = _pilot_plan(scenario, make_solver, wall0)
    if plan.predicted_error is not None:  # a failed pilot (planned blind) is not kept
        store_plan(key, plan)
    return plan


def _pilot_plan(scenario, make_solver, wall0: float) -> NumericsPlan:
    """The plan from a pilot pair (module doc)."""
    import time as _time

    nm = scenario.numerics
    r_max = scenario.outer_radius
    R = scenario.geometry.sphere_radius
    # first guess of the zone: the undeformed paraboloid's, widened by the flattening
    depth = nm.contact_zone_depth
    zone0 = min(1.4 * math.sqrt(2.0 * R * depth), ZONE_FRACTION * r_max)
    pilot = _pilot_scenario(scenario)
    zone, error = zone0, None
    pilot_rtol = PILOT_RTOL if nm.rtol is None else max(nm.rtol, PILOT_RTOL)
    pilot_deformation = None
    pilot_steps = pilot_lu_share = None
    try:
        g0, est, runs = _first_pair(pilot, make_solver, zone_grid(
            r_max, PILOT_PANELS, zone0, ZONE_FRACTION), pilot_rtol, depth, nm.accuracy)
        error = est.profile if est.compared else None  # nothing compared: plan blind
        zone = max(_zone_radius(runs[0], g0.r, depth), 0.5 * zone0)
        deformation = runs[0].central_deformation
        pilot_steps = int(runs[0].stats.get("steps", 0)) or None
        if pilot_steps:
            pilot_lu_share = runs[0].stats.get("lu_decompositions", 0) / pilot_steps
        pilot_deformation = float(np.max(np.abs(deformation))) if deformation.size else 0.0
        zone = min(ZONE_MARGIN * zone, ZONE_FRACTION * r_max)
    except Exception:  # noqa: BLE001  a pilot that fails (contact at once, ...) plans blind
        error, pilot_deformation = None, None
    target = AIM * nm.accuracy
    if error is None:
        panels, rtol, predicted = 200, rtol_for(scenario), None
    else:
        n0 = g0.n_nodes - 1
        panels = nodes_for(error, n0, target, lo=MIN_AUTO_PANELS, hi=MAX_AUTO_PANELS)
        factor = (panels / n0) ** 2  # both error terms shrink by this factor
        rtol = nm.rtol if nm.rtol is not None else float(
            min(MAX_AUTO_RTOL, max(MIN_AUTO_RTOL, pilot_rtol / factor)))
        predicted = error / factor
    if error is not None and _surface_forces_on(scenario):
        panels = max(panels, _surface_force_panels(scenario, runs[0], zone))
    grid = zone_grid(r_max, panels, zone, ZONE_FRACTION)
    if error is not None and panels > ADAPT_ABOVE and not _surface_forces_on(scenario):
        adapted = _adapted_plan(pilot, make_solver, (g0, runs), pilot_rtol, depth, target)
        if adapted is not None and adapted[0].n_nodes < grid.n_nodes:
            grid, factor = adapted
            rtol = nm.rtol if nm.rtol is not None else float(
                min(MAX_AUTO_RTOL, max(MIN_AUTO_RTOL, pilot_rtol / factor)))
            predicted = target
    return NumericsPlan(grid=grid, rtol=rtol, companion=companion_grid(grid),
                        companion_rtol=min(0.1, COMPANION_RTOL_FACTOR * rtol),
                        origin="accuracy", zone_radius=zone, predicted_error=predicted,
                        pilot_wall_time=_time.perf_counter() - wall0,
                        pilot_deformation=pilot_deformation,
                        max_step=scenario.protocol.end_time / MIN_STEPS_PER_RUN,
                        pilot_steps=pilot_steps, pilot_lu_share=pilot_lu_share,
                        pilot_rtol=pilot_rtol if pilot_steps else None)


def _surface_forces_on(scenario) -> bool:
    sf = getattr(scenario, "surface_forces", None)
    return sf is not None and sf.active


def _pilot_pair(pilot, make_solver, grid: RadialGrid, rtol: float, depth: float,
                accuracy: float):
    """A pilot run on ``grid`` at ``rtol`` and its companion (every second node,
    COMPANION_RTOL_FACTOR times the tolerance, sampled at the first run's steps): the
    Richardson estimate and the two results (with their gaps)."""
    comp = companion_grid(grid)
    runs = []
    for g, tol in ((grid, rtol), (comp, COMPANION_RTOL_FACTOR * rtol)):
        sol = make_solver(pilot, grid=g, rtol=tol)
        samples = runs[0].extra["gap_times"] if runs else None
        runs.append(run_protocol(pilot, sol, wall0=0.0, setup_time=0.0, keep_gaps=True,
                                 sample_times=samples,
                                 sample_steps=0 if runs else STEP_SAMPLES))
    est = richardson_estimate(runs[0], runs[1], r_fine=grid.r, r_coarse=comp.r, atol=0.0,
                              accuracy=accuracy, zone_depth=depth)
    return est, runs


def _first_pair(pilot, make_solver, grid: RadialGrid, rtol: float, depth: float,
                accuracy: float):
    """``(grid, estimate, runs)`` of the first pilot pair: on ``grid``, or where that fails
    (a film that closes where the coarse grid cannot follow it, as in a fast bounce) on the
    refined grid of the same map."""
    try:
        return (grid, *_pilot_pair(pilot, make_solver, grid, rtol, depth, accuracy))
    except Exception:  # noqa: BLE001  (the refined pair's failure goes to the caller)
        grid = refined_grid(grid)
        return (grid, *_pilot_pair(pilot, make_solver, grid, rtol, depth, accuracy))


def _adapted_plan(pilot, make_solver, first, rtol: float, depth: float,
                  target: float) -> tuple[RadialGrid, float] | None:
    """``(grid, factor)``: the grid that equidistributes the pilot pairs' per-node error at
    ``target`` (:mod:`.grid_adaptation`) and the factor by which the last pair's error must
    drop (the tolerance drops by it too, as for the zone grid), or None if a pair fails.

    The zone pair ``first`` = (grid, runs) gives the first density; ADAPT_PASSES pairs of
    ADAPT_PILOT_PANELS panels on the grid the pair before equidistributes follow (on a film
    that flattens, the 40-panel zone pair cannot resolve the edge of the zone, and the
    density it gives is rough), and the last pair's density sets the run's grid."""
    grid, runs = first
    own = 1.0 / np.gradient(grid.r)  # the first pair's density: no pilot grid is coarser
    try:
        for _ in range(ADAPT_PASSES):
            knots, density = _pair_density(grid, runs, depth, target)
            scale = ADAPT_PILOT_PANELS / density_panels(knots, density)
            pilot_density = np.maximum(scale * density, np.interp(knots, first[0].r, own))
            panels = 2 * math.ceil(density_panels(knots, pilot_density) / 2.0)
            grid = adapted_grid(knots, pilot_density, panels)
            est, runs = _pilot_pair(pilot, make_solver, grid, rtol, depth, target)
            if not est.compared:
                return None
        knots, density = _pair_density(grid, runs, depth, target)
        # the equidistribution's count assumes the error is local; the count of the last
        # pair's own map scaled as a whole (the zone grid's rule) does not: the larger
        own_map = nodes_for(est.profile, grid.n_nodes - 1, target, lo=MIN_AUTO_PANELS,
                            hi=MAX_AUTO_PANELS)
        panels = int(min(MAX_AUTO_PANELS, max(own_map, 2 * math.ceil(
            density_panels(knots, density) / 2.0))))
        return adapted_grid(knots, density, panels), max(1.0, est.profile / target)
    except Exception:  # noqa: BLE001  a pair that fails: the zone grid's plan stands
        return None


def _pair_density(grid: RadialGrid, runs, depth: float, target: float):
    comp = companion_grid(grid)
    errors = node_errors(runs[0], runs[1], r_fine=grid.r, r_coarse=comp.r, zone_depth=depth)
    return error_density(errors, grid, target)


def refined_plan(plan: NumericsPlan, rtol_explicit: bool = False) -> NumericsPlan:
    """The next run after one that missed the target: twice the panels and a quarter of the
    tolerance (unless the user fixed it), so that the run just made is its companion (every
    second node, COMPANION_RTOL_FACTOR times the tolerance) and the error drops by ~4."""
    grid = refined_grid(plan.grid)
    rtol = plan.rtol if rtol_explicit else max(MIN_AUTO_RTOL, plan.rtol / COMPANION_RTOL_FACTOR)
    return dc.replace(plan, grid=grid, rtol=rtol, companion=plan.grid,
                      companion_rtol=plan.rtol, predicted_error=None)
