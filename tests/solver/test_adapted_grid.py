"""The grid that puts nodes where the error is (drainage_model/solver/grid_adaptation.py).

The maps: equidistribution of a density, nested and smooth; the refinement after a miss keeps
the grid's nodes. The plan: on a film that flattens under a stiff spring (the error on the
edge of the contact zone, which travels outward), the adapted grid needs far fewer nodes than
the zone grid's prediction and meets the target in fact, measured against a finer run on
the same map.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from drainage_model.physics.radial_grid import density_grid, refined_grid, zone_grid
from drainage_model.scenario.parameters import Scenario
from drainage_model.solver import numerics_plan as plan_mod
from drainage_model.solver.error_estimate import nodes_for
from drainage_model.solver.numerics_plan import companion_grid
from drainage_model.solver.stepper import DrainageSolver


def roughness(g):
    """Largest relative change of the spacing from one panel to the next."""
    d = np.diff(g.r)
    return float(np.max(np.abs(d[1:] / d[:-1] - 1.0)))


def test_a_constant_density_gives_the_uniform_grid():
    knots = np.linspace(0.0, 2e-3, 7)
    g = density_grid(knots, np.full(7, 3.0), 40)
    assert np.allclose(g.r, np.linspace(0.0, 2e-3, 41), rtol=0, atol=1e-15)


def test_the_density_grid_equidistributes_nests_and_is_smooth():
    knots = np.linspace(0.0, 1e-3, 101)
    density = 1.0 + 9.0 * np.exp(-((knots - 6e-4) / 1e-4) ** 2)  # a rim at 600 um
    fine, half = density_grid(knots, density, 400), density_grid(knots, density, 200)
    assert np.array_equal(fine.r[::2], half.r)  # nested: the companion is every second node
    dr = np.diff(fine.r)
    # ten times the density, a tenth of the spacing (to the density's variation over a cell)
    assert dr.max() / dr.min() == pytest.approx(10.0, rel=0.02)
    # smooth map: neighbouring spacings differ by O(1/N) (what keeps the FV scheme second
    # order): half as much at twice the panels
    assert roughness(fine) < 0.1
    assert roughness(fine) == pytest.approx(0.5 * roughness(half), rel=0.1)
    # equidistribution: the density integrates to the same amount over every panel
    # (the exact integral of the piecewise-linear density, on a fine sampling)
    x = np.linspace(0.0, 1e-3, 200_001)
    rho = np.interp(x, knots, density)
    cum = np.interp(fine.r, x, np.concatenate(([0.0], np.cumsum(
        0.5 * (rho[1:] + rho[:-1]) * np.diff(x)))))
    assert np.allclose(np.diff(cum), cum[-1] / 400, rtol=1e-6)


def test_refined_grid_keeps_the_nodes_and_the_map():
    g = zone_grid(2e-3, 100, 3e-4)
    fine = refined_grid(g)
    assert fine.n_nodes - 1 == 200 and np.array_equal(fine.r[::2], g.r)
    # the zone grid's map is piecewise quadratic in s: the cubic midpoints are its own but
    # within two panels of the joint at s = 0.7 (where r'' jumps): there within 1 % of a cell
    exact = zone_grid(2e-3, 200, 3e-4).r
    off = np.abs(fine.r - exact)
    joint = np.abs(np.arange(201) - 140) <= 4
    assert np.all(off[~joint] <= 1e-12 * 2e-3)
    assert np.all(off[joint] <= 0.01 * np.diff(exact).max())


BASE = Scenario.default()
# Fig. 4b under a stiff spring to 50 s: the film flattens over ~200 um, the error sits on
# the edge of the contact zone as it grows (the principal failure of the zone grid)
STIFF = dc.replace(BASE, apparatus=dc.replace(BASE.apparatus, spring_constant=1e6),
                   protocol=dc.replace(BASE.protocol, end_time=50.0, profile_times=(),
                                       output_interval=1.0),
                   numerics=dc.replace(BASE.numerics, accuracy=0.3e-9))


def test_stiff_spring_plan_uses_fewer_nodes_and_meets_the_accuracy():
    from drainage_model.solver.error_estimate import richardson_estimate
    from drainage_model.solver.protocol_run import run_protocol

    s = STIFF
    pilot = plan_mod._pilot_scenario(s)
    depth, target = s.numerics.contact_zone_depth, plan_mod.AIM * s.numerics.accuracy
    zone0 = min(1.4 * np.sqrt(2.0 * s.geometry.sphere_radius * depth),
                plan_mod.ZONE_FRACTION * s.outer_radius)
    g0 = zone_grid(s.outer_radius, plan_mod.PILOT_PANELS, zone0, plan_mod.ZONE_FRACTION)
    est, runs = plan_mod._pilot_pair(pilot, DrainageSolver, g0, plan_mod.PILOT_RTOL, depth,
                                     target)
    zone_panels = nodes_for(est.profile, plan_mod.PILOT_PANELS, target, lo=40, hi=1600)
    adapted = plan_mod._adapted_plan(pilot, DrainageSolver, (g0, runs), plan_mod.PILOT_RTOL,
                                     depth, target)
    assert adapted is not None
    grid, factor = adapted
    assert grid.n_nodes - 1 <= 0.7 * zone_panels  # measured: 204 against 412
    # a map as smooth as the zone grid's (whose spacing grows fastest where it leaves the
    # zone) at the same panel count
    zone = zone_grid(s.outer_radius, grid.n_nodes - 1, 1.05 * zone0, plan_mod.ZONE_FRACTION)
    assert roughness(grid) <= 1.5 * roughness(zone)
    assert np.array_equal(companion_grid(grid).r, grid.r[::2])
    # the run on it, against the run on twice its panels (same map, a quarter of the
    # tolerance): the Richardson estimate of the measured error meets the accuracy
    rtol = plan_mod.PILOT_RTOL / factor
    pair = []
    for g, tol in ((refined_grid(grid), rtol / 4), (grid, rtol)):
        sol = DrainageSolver(pilot, grid=g, rtol=tol, max_step=s.protocol.end_time / 64)
        samples = pair[0].extra["gap_times"] if pair else None
        pair.append(run_protocol(pilot, sol, wall0=0.0, setup_time=0.0, keep_gaps=True,
                                 sample_times=samples, sample_steps=0 if pair else 100))
    fine_est = richardson_estimate(pair[0], pair[1], r_fine=refined_grid(grid).r,
                                   r_coarse=grid.r, atol=0.0, accuracy=s.numerics.accuracy,
                                   zone_depth=depth)
    measured = 4.0 * fine_est.profile  # the coarser run's error: 4 x the finer one's
    assert measured <= s.numerics.accuracy  # measured: 0.14 nm
