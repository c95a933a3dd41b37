"""Surface forces inside the drainage solver: Derjaguin forces, constant-force drainage with
van der Waals, snap-in with the spring, adhesive contact, and no cost when off.

References: :mod:`drainage_model.physics.surface_force_reference` (closed forms: Derjaguin
1934; Israelachvili 2011; the constant-force vdW drainage of a rigid sphere).
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest

from drainage_model import Scenario, simulate
from drainage_model.physics import surface_force_reference as sfr
from drainage_model.scenario.parameters import (
    Apparatus,
    Coating,
    Fluid,
    Geometry,
    Numerics,
    Protocol,
    SurfaceForces,
)
from drainage_model.solver.stepper import VDW_CONTACT_GAP, DrainageSolver, default_grid

R, ETA, A = 19.1e-3, 0.2, 4e-19
F0, D_STOP, K = 0.19e-3, 150e-9, 165.3


def _prescribed(sf: SurfaceForces, nodes: int | None = 200) -> Scenario:
    """Rigid sphere driven at 1 nm/s from 100 nm (k = inf): the gap is prescribed, so the
    surface force is a pure quadrature of Pi(h) over the grid."""
    return Scenario(geometry=Geometry(sphere_radius=R), coating=Coating(model="rigid"),
                    fluid=Fluid(viscosity=ETA),
                    apparatus=Apparatus(spring_constant=math.inf, initial_gap=100e-9),
                    surface_forces=sf,
                    protocol=Protocol(drive_velocity=1e-9, end_time=99.5, output_interval=0.5),
                    numerics=Numerics(radial_nodes=nodes, on_contact="continue"))


@pytest.mark.parametrize("nodes", [200, None])
def test_rigid_sphere_vdw_force_is_derjaguin_with_the_papers_3_uN_at_20_nm(nodes):
    sc = _prescribed(SurfaceForces(hamaker_constant=A), nodes)
    res = simulate(sc, error_estimate=False)
    D = res.separation
    ref = sfr.derjaguin_vdw_force(D, R, A, r_max=sc.outer_radius)
    sel = D >= 1e-9
    # the control-volume quadrature is second order: 200 sinh-stretched nodes give 6e-4 at
    # 1 nm (measured), the automatic grid (8 cells per Derjaguin radius) 1.3e-3
    np.testing.assert_allclose(res.surface_force[sel], ref[sel], rtol=2e-3)
    i = int(np.argmin(abs(D - 20e-9)))
    assert D[i] == pytest.approx(20e-9, rel=1e-12)
    # the paper: the attraction "cannot exceed 3 uN at a separation of 20 nm"; 3.18 uN exactly
    assert res.surface_force[i] == pytest.approx(-3.1833e-6, rel=1e-3)
    # the spring balances the total: the hydrodynamic part is what remains
    assert np.all(res.hydrodynamic_force > 0)


def test_surface_force_quadrature_converges_at_second_order():
    errs = []
    for nodes in (100, 200, 400):
        sc = _prescribed(SurfaceForces(hamaker_constant=A), nodes)
        res = simulate(sc, error_estimate=False)
        ref = sfr.derjaguin_vdw_force(res.separation, R, A, r_max=sc.outer_radius)
        sel = res.separation >= 1e-9
        errs.append(float(np.max(np.abs(res.surface_force[sel] / ref[sel] - 1))))
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(order > 1.7), (errs, order)


def test_dmt_pull_off_of_the_9_3_law_in_the_rigid_limit():
    z0 = 0.5e-9
    sc = _prescribed(SurfaceForces(hamaker_constant=A, equilibrium_gap=z0))
    sc = dc.replace(sc, protocol=dc.replace(sc.protocol, end_time=99.6, output_interval=0.01))
    res = simulate(sc, error_estimate=False)
    pull_off = sfr.dmt_pull_off_force(R, A, z0)  # -2 pi R dgamma, dgamma = A/(16 pi z0^2)
    assert pull_off == pytest.approx(-2 * math.pi * R * A / (16 * math.pi * z0**2), rel=1e-12)
    # the most attractive surface force along the approach is the pull-off, reached at D = z0
    i = int(np.argmin(res.surface_force))
    assert res.separation[i] == pytest.approx(z0, abs=0.011e-9)
    assert res.surface_force[i] == pytest.approx(pull_off, rel=2e-3)
    # the film reached the adhesive wall: an adhesive contact event at h = 3^(1/6) z0
    assert res.contact is not None and res.contact.kind == "adhesive"
    assert 100e-9 - 1e-9 * res.contact.time == pytest.approx(3 ** (1 / 6) * z0, rel=1e-9)


def test_double_layer_force_is_derjaguin():
    sf = SurfaceForces(salt_concentration=1.0, surface_potentials=(-0.05, -0.05))
    sc = _prescribed(sf)
    res = simulate(sc, error_estimate=False)
    D = res.separation
    ref = sfr.derjaguin_double_layer_force(D, R, 9.614e-9, -0.05, -0.05, r_max=sc.outer_radius)
    np.testing.assert_allclose(res.surface_force, ref, rtol=2e-3)
    i5 = int(np.argmin(abs(D - 5e-9)))
    assert res.surface_force[i5] == pytest.approx(2.2177e-5, rel=2e-3)


def _constant_force(hs: float, spring: bool, A_: float = A) -> Scenario:
    """Rigid sphere at D = 150 nm under F0 = 0.19 mN: held by the spring with the motor
    stopped (the applied force preloads it), or on no spring as an overdamped free sphere
    (m = 1 mg: inertial time m (D + hs)/(6 pi eta R^2) ~ 1e-10 s)."""
    if spring:
        ap = Apparatus(spring_constant=K, initial_gap=D_STOP, applied_force=F0)
    else:
        u0 = F0 * (D_STOP + hs) / (6 * math.pi * ETA * R**2)  # the settling speed
        ap = Apparatus(spring_constant=None, initial_gap=D_STOP, applied_force=F0, mass=1e-6,
                       initial_velocity=u0)
    return Scenario(geometry=Geometry(sphere_radius=R), coating=Coating(model="rigid"),
                    fluid=Fluid(viscosity=ETA, shifted_plane=hs), apparatus=ap,
                    surface_forces=SurfaceForces(hamaker_constant=A_),
                    protocol=Protocol(drive_velocity=0.0, end_time=29, output_interval=1.0),
                    numerics=Numerics(outer_radius=0.5 * R, radial_nodes=200, rtol=1e-8))


# D (nm) at 2, 5, 10 s after the stop (R = 19.1 mm, eta = 0.2 Pa s, F0 = 0.19 mN,
# h_stop = 150 nm, A = 4e-19 J, k = 165.3 N/m), from the closed forms and an ODE at rtol 1e-12
TABLE = {(0.0, False): (113.774943, 75.146040, 37.596226),
         (0.0, True): (114.289135, 77.017041, 40.757777),
         (35e-9, False): (105.321134, 57.666077, 11.046775),
         (35e-9, True): (106.101899, 60.508476, 15.987133)}


@pytest.mark.parametrize("hs,spring", list(TABLE))
def test_constant_force_drainage_with_vdw_matches_the_closed_forms(hs, spring):
    res = simulate(_constant_force(hs, spring), error_estimate=False)
    t = res.time
    got = np.interp([2.0, 5.0, 10.0], t, res.central_gap) * 1e9
    # The drainage rate goes as 1/(D + hs), so the film D + hs is compared. 200 nodes: the
    # space error of the drag and of the vdW quadrature, ~1e-3 (measured 9e-4 at N = 200,
    # 3e-4 at 400); the finite domain r_max = R/2 adds 1e-4.
    np.testing.assert_allclose(got + hs * 1e9, np.add(TABLE[(hs, spring)], hs * 1e9),
                               rtol=1.5e-3)
    ref = sfr.rigid_constant_force_gap(t, D_STOP, R, ETA, F0, A=A, hs=hs,
                                       k=K if spring else None)
    ok = np.isfinite(ref) & (ref > 5e-9)
    np.testing.assert_allclose(res.central_gap[ok] + hs, ref[ok] + hs, rtol=3e-3)


def test_vdw_closes_the_film_in_finite_time_where_no_vdw_never_touches():
    res = simulate(_constant_force(35e-9, False), error_estimate=False)
    assert res.contact is not None and res.contact.kind == "closed"
    t_ref = float(sfr.rigid_constant_force_time(VDW_CONTACT_GAP, D_STOP, R, ETA, F0, A=A,
                                                hs=35e-9))
    assert res.contact.time == pytest.approx(t_ref, rel=1e-3)  # 11.32 s
    no_vdw = simulate(_constant_force(35e-9, False, A_=0.0), error_estimate=False)
    # without vdW the shifted plane drains as D + hs = (D0 + hs) e^(-t/T): contact at
    # t = T ln(1 + D0/hs) = 12.9 s, later than with vdW
    T = 6 * math.pi * ETA * R**2 / F0
    assert no_vdw.contact.time == pytest.approx(T * math.log(1 + D_STOP / 35e-9), rel=2e-3)
    assert no_vdw.contact.time > res.contact.time + 0.5


def test_snap_in_with_the_spring_at_the_jump_in_distance():
    """Rigid sphere on the spring, slow approach in a thin fluid: it follows the quasi-static
    branch D(X) until k = AR/(3 D^3), then jumps; the jump is where -dD/dt exceeds 10x the
    motor speed, D = D_J/0.9^(1/3) on the quasi-static branch."""
    d_j = sfr.spring_jump_in_distance(A, R, K)
    assert d_j == pytest.approx(24.88e-9, rel=1e-3)
    # the spring relaxes the gap at the rate D k_eff/(6 pi eta R^2), k_eff = k - AR/(3 D^3):
    # eta = 1e-5 Pa s, v = 0.01 nm/s keep the viscous lag behind the quasi-static branch at
    # ~0.01 nm where -dD/dt = 10 v (it is ~3 nm for 1 mPa s at 0.02 nm/s)
    v = 1e-11
    sc = Scenario(geometry=Geometry(sphere_radius=R), coating=Coating(model="rigid"),
                  fluid=Fluid(viscosity=1e-5, shifted_plane=0.0),
                  apparatus=Apparatus(spring_constant=K, initial_gap=60e-9),
                  surface_forces=SurfaceForces(hamaker_constant=A),
                  protocol=Protocol(drive_velocity=v, end_time=4000, output_interval=1.0),
                  numerics=Numerics(radial_nodes=200, on_contact="stop"))
    res = simulate(sc, error_estimate=False)
    D = res.central_gap
    speed = -np.gradient(D, res.time)
    # past the start, where the relaxed spring lets vdW pull until the spring takes the load
    settled = int(np.argmax(speed < 2 * v))
    i = settled + int(np.argmax(speed[settled:] > 10 * v))
    assert speed[i] > 10 * v
    assert D[i] == pytest.approx(d_j / 0.9 ** (1 / 3), rel=0.01)
    assert res.contact is not None  # then the film closes (pure vdW: at 0.165 nm)


def test_soft_contact_with_vdw_snaps_at_the_rim_and_stops_with_an_event():
    """Fig. 4b with A = 4e-19 J: the rim of the dimple is pulled into contact (no hang)."""
    base = Scenario()
    sc = dc.replace(base, surface_forces=SurfaceForces(hamaker_constant=A, equilibrium_gap=0.5e-9),
                    numerics=dc.replace(base.numerics, radial_nodes=200))
    res = simulate(sc, error_estimate=False)
    assert res.contact is not None and res.contact.kind == "adhesive"
    assert 100e-6 < res.contact.radius < 130e-6  # at the rim, not the centre
    assert 20e-9 < res.central_gap[-1] < 30e-9  # fluid trapped in the dimple


def test_no_surface_forces_no_cost():
    """Surface forces off (inactive table) is today's model: no Pi evaluated, the same steps."""
    base = Scenario()
    inactive = dc.replace(base, surface_forces=SurfaceForces(debye_length=10e-9))
    assert not inactive.surface_forces.active
    assert DrainageSolver(inactive, grid=default_grid(inactive)).surface is None
    a, b = simulate(base), simulate(inactive)
    assert a.stats["steps"] == b.stats["steps"]
    np.testing.assert_array_equal(a.central_gap, b.central_gap)
    np.testing.assert_array_equal(a.surface_force, 0.0)


def test_picard_refuses_surface_forces():
    sc = _prescribed(SurfaceForces(hamaker_constant=A))
    with pytest.raises(ValueError, match="surface forces"):
        simulate(sc, method="picard")
