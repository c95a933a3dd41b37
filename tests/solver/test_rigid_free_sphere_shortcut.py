"""The free rigid sphere as the exact two-state ODE (drainage_model.solver.rigid_free_sphere):
chosen automatically for a rigid wall with automatic numerics, against the closed forms of a
free rigid sphere (the stop gap and trajectory of surface_force_reference, Davis, Serayssol &
Hinch 1986 with the finite-disk drag), its own energy balance, and the grid model (explicit
radial_nodes, which keeps the grid model) on a sphere with a spring and van der Waals."""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest

from drainage_model import Scenario, simulate
from drainage_model.physics import surface_force_reference as sfr
from drainage_model.physics.surface_forces import DisjoiningPressure
from drainage_model.scenario.parameters import (
    Apparatus,
    Coating,
    Fluid,
    Geometry,
    Numerics,
    Protocol,
    SurfaceForces,
)
from drainage_model.solver.rigid_free_sphere import surface_energy

R, ETA, D0, U0 = 1e-3, 1e-3, 5e-6, 1e-3


def _free(st: float, hs: float = 0.0) -> Scenario:
    m = st * 6 * math.pi * ETA * R**2 / U0
    return Scenario(geometry=Geometry(sphere_radius=R), coating=Coating(model="rigid"),
                    fluid=Fluid(viscosity=ETA, shifted_plane=hs),
                    apparatus=Apparatus(spring_constant=None, initial_gap=D0, mass=m,
                                        initial_velocity=U0),
                    protocol=Protocol(drive_velocity=0.0, end_time=0.03, output_interval=1e-4),
                    numerics=Numerics(outer_radius=0.5 * R))


def _budget(res) -> np.ndarray:
    s = res.series
    stored = s["kinetic_energy"] + s["spring_energy"] + s["surface_energy"]
    return s["external_work"] - s["dissipated_energy"] - (stored - stored[0])


@pytest.mark.parametrize("hs", [0.0, 35e-9])
def test_free_rigid_sphere_runs_the_ode_and_meets_the_closed_forms(hs):
    sc = _free(2.0, hs)
    res = simulate(sc)
    assert res.stats["method"] == "rigid_free_sphere_ode"
    m = sc.apparatus.mass
    ref = sfr.free_rigid_sphere_trajectory(res.time, D0, U0, m, R, ETA, hs=hs,
                                           r_max=sc.outer_radius)
    # the quadrature of U(D) is exact to ~1e-10 relative: the ODE at rtol 1e-10 meets it far
    # inside the grid model's 2e-3 (tests/solver/test_free_sphere.py)
    np.testing.assert_allclose(res.separation + hs, ref + hs, rtol=1e-7)
    stop = sfr.free_rigid_sphere_stop_gap(D0, U0, m, R, ETA, hs=hs, r_max=sc.outer_radius)
    assert res.separation[-1] == pytest.approx(stop, rel=1e-4)  # still creeping at 30 ms
    assert not res.rebound.rebounded
    assert res.series["sphere_velocity"][0] == U0
    e0 = 0.5 * m * U0**2
    assert np.max(np.abs(_budget(res))) < 1e-7 * e0  # the ODE's tolerance, 1e-10 x steps
    assert res.error_estimate.met and res.error_estimate.central_gap < 1e-12


def test_surface_energy_is_the_integral_whose_derivative_is_the_force():
    law = DisjoiningPressure(SurfaceForces(hamaker_constant=4e-19, equilibrium_gap=0.5e-9))
    r_max = 0.3 * R
    for D in (0.7e-9, 5e-9, 40e-9):
        eps = 1e-5 * D
        fd = (surface_energy(law, D - eps, R, r_max) - surface_energy(law, D + eps, R, r_max)) \
            / (2 * eps)
        assert fd == pytest.approx(law.sphere_force(D, R, r_max)[0], rel=1e-7)


def _spring_vdw(**numerics) -> Scenario:
    base = Scenario()
    return dc.replace(base, coating=Coating(model="rigid"),
                      fluid=dc.replace(base.fluid, shifted_plane=35e-9),
                      surface_forces=SurfaceForces(hamaker_constant=4e-19,
                                                   equilibrium_gap=0.5e-9),
                      apparatus=dc.replace(base.apparatus, mass=1e-3),
                      numerics=dc.replace(base.numerics, accuracy=0.02e-9, **numerics))


def _series_differences(ode, grid) -> dict:
    """Largest difference of each series (relative to its largest value) at the output times
    with D > 2 nm (away from the final collapse, where a small shift of the contact time is a
    large change of U)."""
    _, ia, ib = np.intersect1d(ode.time, grid.time, return_indices=True)
    far = ode.central_gap[ia] > 2e-9
    out = {"central_gap": float(np.max(np.abs(ode.central_gap[ia] - grid.central_gap[ib])))}
    for key in ("sphere_velocity", "spring_energy", "dissipated_energy", "external_work"):
        a, b = ode.series[key][ia][far], grid.series[key][ib][far]
        out[key] = float(np.max(np.abs(a - b)) / np.max(np.abs(a)))
    return out


def test_free_sphere_with_spring_and_van_der_waals_agrees_with_the_grid_model():
    ode = simulate(_spring_vdw())
    assert ode.stats["method"] == "rigid_free_sphere_ode"
    runs = {n: simulate(_spring_vdw(radial_nodes=n, rtol=1e-7), error_estimate=False)
            for n in (200, 400)}
    assert all(g.stats.get("method") != "rigid_free_sphere_ode" for g in runs.values())
    grid = runs[400]
    assert ode.contact.kind == grid.contact.kind == "adhesive"
    # the grid's O(dr^2) drag error (~1e-5 relative at 400 nodes) shifts its contact by
    # ~1e-5 of the time: agreement well inside the 0.02 nm target and 1e-4 of the time
    assert ode.contact.time == pytest.approx(grid.contact.time, rel=1e-4)
    coarse, fine = (_series_differences(ode, runs[n]) for n in (200, 400))
    assert fine["central_gap"] < 0.02e-9
    # the grid model converges to the ODE at second order: doubling the nodes divides each
    # difference by ~4 (measured 3.9-4.0; 0.35 leaves room for the grid's time error)
    for key, value in fine.items():
        assert value < 0.35 * coarse[key], key
        assert key == "central_gap" or value < 2e-4, key
    assert ode.rebound.minimum_gap == pytest.approx(grid.rebound.minimum_gap, rel=1e-6)
    assert np.max(np.abs(_budget(ode))) < 1e-6 * ode.series["external_work"].max()


@pytest.mark.parametrize("slip", [0.0, 50e-9])
def test_bounce_on_a_spring_rebound_agrees_with_the_grid_model(slip):
    # a sphere launched at 1 mm/s (St = 20) on a spring of 100 N/m (period 2 pi sqrt(m/k) =
    # 12 ms): the spring turns it in the film at ~3 um and it leaves through D0 with e < 1;
    # with Navier slip the drag is the ODE's quadrature (measured e differs by 1.7e-6)
    m = 20 * 6 * math.pi * ETA * R**2 / U0
    sc = dc.replace(_free(20.0), apparatus=Apparatus(spring_constant=100.0, initial_gap=D0,
                                                      mass=m, initial_velocity=U0),
                    protocol=Protocol(drive_velocity=0.0, end_time=0.01, output_interval=1e-4))
    sc = dc.replace(sc, fluid=dc.replace(sc.fluid, slip_length=slip))
    ode = simulate(sc)
    assert ode.stats["method"] == "rigid_free_sphere_ode"
    grid = simulate(dc.replace(sc, numerics=dc.replace(sc.numerics, radial_nodes=200,
                                                       rtol=1e-8)), error_estimate=False)
    a, b = ode.rebound, grid.rebound
    assert a.rebounded and b.rebounded and 0.9 < a.restitution < 1
    # the grid's O(dr^2) drag error: measured 6.7e-6 (100 nodes) and 1.6e-6 (200 nodes) of e
    for name in ("turning_time", "least_separation", "exit_time", "restitution"):
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-5), name
    # the exact least film of a rigid wall; the grid's samples its step ends (>= it)
    assert a.minimum_gap == a.least_separation
    assert a.minimum_gap * (1 - 1e-5) <= b.minimum_gap < 1.001 * a.minimum_gap
    errors = {k: v for k, v in ode.extra["rebound_error"].items() if math.isfinite(v)}
    assert set(errors) == {"turning_time", "least_separation", "minimum_gap", "exit_time",
                           "exit_velocity"}
    assert all(v < 1e-6 * abs(getattr(a, k)) for k, v in errors.items())
    assert np.max(np.abs(_budget(ode))) < 1e-7 * 0.5 * m * U0**2


#: D (nm) at 2, 5, 10 s of a free rigid sphere (R = 19.1 mm, eta = 0.2 Pa s, F0 = 0.19 mN, from
#: 150 nm, A = 4e-19 J, no spring): the table of tests/solver/test_surface_forces_solver.py
#: (closed forms and an ODE at rtol 1e-12, infinite film)
VDW_TABLE = {0.0: (113.774943, 75.146040, 37.596226), 35e-9: (105.321134, 57.666077, 11.046775)}


@pytest.mark.parametrize("hs", list(VDW_TABLE))
def test_overdamped_free_sphere_with_vdw_meets_the_constant_force_table(hs):
    # a light (1 mg, inertial time ~1e-10 s: stiff) free sphere launched at its settling
    # speed; the table is the infinite film, r_max = R/2 lowers the drag by ~2 (D + hs)/Lambda
    # = 1.2e-4 at 150 nm (Lambda = R/8), by which the film drains faster (measured 3e-5 to
    # 1.2e-4)
    r, eta, f0, d0 = 19.1e-3, 0.2, 0.19e-3, 150e-9
    u0 = f0 * (d0 + hs) / (6 * math.pi * eta * r**2)
    sc = Scenario(geometry=Geometry(sphere_radius=r), coating=Coating(model="rigid"),
                  fluid=Fluid(viscosity=eta, shifted_plane=hs),
                  apparatus=Apparatus(spring_constant=None, initial_gap=d0, applied_force=f0,
                                      mass=1e-6, initial_velocity=u0),
                  surface_forces=SurfaceForces(hamaker_constant=4e-19),
                  protocol=Protocol(drive_velocity=0.0, end_time=29, output_interval=1.0),
                  numerics=Numerics(outer_radius=0.5 * r))
    res = simulate(sc)
    assert res.stats["method"] == "rigid_free_sphere_ode"
    got = np.interp([2.0, 5.0, 10.0], res.time, res.central_gap)
    ref = np.array(VDW_TABLE[hs]) * 1e-9
    np.testing.assert_allclose(got + hs, ref + hs, rtol=2e-4)
    assert np.all(got + hs < ref + hs)  # the finite domain drains faster, never slower
