"""A free sphere with inertia (apparatus.mass > 0): the Davis-Serayssol-Hinch limits of a
rigid wall, overdamped settling, an elastohydrodynamic bounce with its energy budget, and the
bit-identical state save/restore with the sphere's position and velocity in the state.

References: :mod:`drainage_model.physics.surface_force_reference` (Davis, Serayssol & Hinch,
J. Fluid Mech. 163, 479 (1986); Reynolds 1886).
"""

from __future__ import annotations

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
)
from drainage_model.solver.film_model import DrainageModel
from drainage_model.solver.stepper import DrainageSolver, default_grid

# a 1 mm steel ball in water-like oil: 6 pi eta R^2 = 1.885e-8 kg/s
R, ETA, D0, U0 = 1e-3, 1e-3, 5e-6, 1e-3
RHO_STEEL = 7800.0


def _rigid_free(st: float, hs: float = 0.0, applied: float = 0.0, u0: float = U0,
                end: float = 0.03, nodes: int = 200) -> Scenario:
    m = st * 6 * math.pi * ETA * R**2 / U0
    return Scenario(geometry=Geometry(sphere_radius=R), coating=Coating(model="rigid"),
                    fluid=Fluid(viscosity=ETA, shifted_plane=hs),
                    apparatus=Apparatus(spring_constant=None, initial_gap=D0, mass=m,
                                        initial_velocity=u0, applied_force=applied),
                    protocol=Protocol(drive_velocity=0.0, end_time=end, output_interval=end / 300),
                    numerics=Numerics(outer_radius=0.5 * R, radial_nodes=nodes, rtol=1e-8))


@pytest.mark.parametrize("hs", [0.0, 35e-9])
def test_free_rigid_sphere_stops_at_d0_exp_minus_st(hs):
    st = 2.0
    sc = _rigid_free(st, hs)
    res = simulate(sc, error_estimate=False)
    m = sc.apparatus.mass
    # (D_stop + hs) = (D0 + hs) e^(-St) for an infinite film; the film ends at r_max = R/2,
    # where p = 0, so the drag is (Lambda/(D + hs + Lambda))^2 of Reynolds' (Lambda =
    # r_max^2/2R = 125 um: 7.5 % at D0) and the sphere goes 7 % further
    stop = sfr.free_rigid_sphere_stop_gap(D0, U0, m, R, ETA, hs=hs, r_max=sc.outer_radius)
    infinite = sfr.free_rigid_sphere_stop_gap(D0, U0, m, R, ETA, hs=hs)
    assert infinite + hs == pytest.approx((D0 + hs) * math.exp(-st), rel=1e-12)
    assert 0.9 < (stop + hs) / (infinite + hs) < 0.95
    # the sphere creeps to D_stop (never turns: the film's drag vanishes with U)
    assert res.separation[-1] == pytest.approx(stop, rel=2e-3)
    assert res.rebound is not None and not res.rebound.rebounded
    # and the whole trajectory follows the quadrature of U(D)
    ref = sfr.free_rigid_sphere_trajectory(res.time, D0, U0, m, R, ETA, hs=hs,
                                           r_max=sc.outer_radius)
    np.testing.assert_allclose(res.separation + hs, ref + hs, rtol=2e-3)
    np.testing.assert_allclose(res.series["sphere_velocity"][0], U0, rtol=1e-12)


def test_overdamped_settling_is_reynolds_exponential():
    W = 1e-7  # N: a light sphere's buoyant weight; inertial time m D0/(6 pi eta R^2) = 5e-5 s
    sc = _rigid_free(1e-2, applied=W, u0=W * D0 / (6 * math.pi * ETA * R**2), end=0.5)
    res = simulate(sc, error_estimate=False)
    m = sc.apparatus.mass
    ref = sfr.free_rigid_sphere_trajectory(res.time, D0, sc.apparatus.initial_velocity, m, R,
                                           ETA, W=W, r_max=sc.outer_radius)
    np.testing.assert_allclose(res.separation, ref, rtol=2e-3)
    # the finite film (p = 0 at r_max) only makes the drag smaller than Reynolds' (1/(1 + D/L))^2:
    # the m -> 0 law D = D0 exp(-W t/(6 pi eta R^2)) with the drag corrected at D0 bounds it
    lam = sc.outer_radius**2 / (2 * R)
    slow = sfr.overdamped_settling_gap(res.time, D0, W, R, ETA)
    fast = sfr.overdamped_settling_gap(res.time * (1 + D0 / lam) ** 2, D0, W, R, ETA)
    assert np.all(res.separation[1:] <= slow[1:] * (1 + 1e-3))
    assert np.all(res.separation[1:] >= fast[1:] * (1 - 1e-3))


def _bounce(rtol: float = 1e-6, nodes: int = 200) -> Scenario:
    """The lab's inertia case: R = 5 cm, rho = 980 kg/m3, eta = 1 mPa s, E = 1 MPa half
    space, nu = 0.5, h0 = 10.8994 um, V0 = 3.673469 mm/s: St = 40, epsilon = 0.1."""
    r = 0.05
    m = 4 / 3 * math.pi * r**3 * 980.0
    return Scenario(geometry=Geometry(sphere_radius=r),
                    coating=Coating(model="half_space", youngs_modulus=1e6, poisson_ratio=0.5),
                    fluid=Fluid(viscosity=1e-3, shifted_plane=0.0),
                    apparatus=Apparatus(spring_constant=None, initial_gap=10.8994e-6, mass=m,
                                        initial_velocity=3.673469e-3),
                    protocol=Protocol(drive_velocity=0.0, end_time=0.06, output_interval=2e-4),
                    numerics=Numerics(radial_nodes=nodes, rtol=rtol, on_contact="continue"))


def test_elastohydrodynamic_bounce_rebounds_and_closes_its_energy_budget():
    sc = _bounce()
    st = sfr.stokes_number(sc.apparatus.mass, 3.673469e-3, 0.05, 1e-3)
    assert st == pytest.approx(40.0, rel=1e-5)
    res = simulate(sc, error_estimate=False)
    rb = res.rebound
    assert rb.rebounded and 0.5 < rb.restitution < 0.95
    assert rb.least_separation < 0  # the sphere's rigid position goes into the coating
    assert rb.minimum_gap > 0.5e-6  # but the film never closes: the fluid is trapped
    # the apparent contact lasts about as long as a dry Hertz impact (lubrication delays it)
    hz = sfr.hertz_impact(sc.apparatus.mass, 3.673469e-3, 0.05, 1e6 / 0.75)
    assert 0.8 * hz.contact_time < rb.contact_time < 1.3 * hz.contact_time
    s = res.series
    e0 = s["kinetic_energy"][0]
    stored = s["kinetic_energy"] + s["elastic_energy"] + s["spring_energy"] + s["surface_energy"]
    residual = stored + s["dissipated_energy"] - s["external_work"] - e0
    # the energy budget closes to the integrator's tolerance (measured 1.6e-5 at rtol 1e-6,
    # the rest is the discrete elastic energy's asymmetry, O(dr^2))
    assert np.max(np.abs(residual)) < 1e-4 * e0
    assert np.all(np.diff(s["dissipated_energy"]) >= -1e-12 * e0)  # dissipation >= 0
    # all the kinetic energy not given back is dissipated in the film
    i = int(np.argmin(abs(res.time - rb.exit_time)))
    assert s["kinetic_energy"][i] / e0 == pytest.approx(rb.restitution**2, rel=0.05)


def test_bounce_restitution_is_converged_in_time():
    coarse = simulate(_bounce(rtol=1e-5), error_estimate=False).rebound
    fine = simulate(_bounce(rtol=1e-7), error_estimate=False).rebound
    assert coarse.restitution == pytest.approx(fine.restitution, rel=1e-3)
    assert coarse.contact_time == pytest.approx(fine.contact_time, rel=1e-3)


def test_free_sphere_state_restores_bit_identically():
    sc = _bounce(rtol=1e-5, nodes=80)
    a = DrainageSolver(sc)
    a.advance_to(0.02)
    state = a.get_state()
    a.advance_to(0.04)
    b = DrainageSolver(sc)
    b.set_state(state)
    b.advance_to(0.04)
    np.testing.assert_array_equal(a.state_vector, b.state_vector)
    np.testing.assert_array_equal(a.energy, b.energy)
    np.testing.assert_array_equal(a.rebound.as_array(), b.rebound.as_array())


def test_mass_zero_is_todays_massless_sphere():
    base = Scenario()
    sol = DrainageSolver(base, grid=default_grid(base))
    assert not sol.free and sol.n_y == sol.n


class _DryHertzModel(DrainageModel):
    """The free sphere's equation of motion with the film force replaced by the dry Hertz
    force ``(4/3) E* R^(1/2) d^(3/2)``, ``d = Y - h0 > 0`` the indentation (the film rows stay,
    at a negligible viscosity and a shifted plane that keeps them open): a test of the
    integrator's own numerical dissipation on the sphere's (Y, U) oscillator."""

    E_STAR = 1e6 / 0.75

    def sphere_force(self, t, y):
        d = max(float(y[self.n]) - self.h0, 0.0)
        return -4.0 / 3.0 * self.E_STAR * math.sqrt(self.scenario.geometry.sphere_radius) * d**1.5

    def jacobian(self, t, p, out=None):
        J = super().jacobian(t, p, out)
        n = self.n
        d = max(float(p[n]) - self.h0, 0.0)
        J[n + 1, :n] = 0.0
        J[n + 1, n] = -2.0 * self.E_STAR * math.sqrt(self.scenario.geometry.sphere_radius) * d**0.5
        return J


def test_dry_hertz_impact_constants_and_the_integrators_own_dissipation():
    r, v0 = 0.05, 3.673469e-3
    m = 4 / 3 * math.pi * r**3 * 980.0
    hz = sfr.hertz_impact(m, v0, r, _DryHertzModel.E_STAR)
    assert sfr.HERTZ_CONTACT_TIME_CONSTANT == pytest.approx(2.943275, abs=5e-7)
    h0 = 2e-6
    e = []
    tolerances = (1e-4, 1e-6, 1e-8)
    for rtol in tolerances:
        sc = Scenario(geometry=Geometry(sphere_radius=r), coating=Coating(model="rigid"),
                      fluid=Fluid(viscosity=1e-12, shifted_plane=3 * hz.d_max),
                      apparatus=Apparatus(spring_constant=None, initial_gap=h0, mass=m,
                                          initial_velocity=v0),
                      protocol=Protocol(drive_velocity=0.0, end_time=0.06, output_interval=1e-3),
                      numerics=Numerics(radial_nodes=40, rtol=rtol, on_contact="continue"))
        sol = DrainageSolver(sc, model_type=_DryHertzModel)
        sol.advance_to(0.06)
        rb = sol.rebound.result()
        # apparent contact (D < 0) is the Hertz contact; the start at h0 adds h0/v0 each way
        assert rb.contact_time == pytest.approx(hz.contact_time, rel=10 * rtol + 1e-6)
        assert -rb.least_separation == pytest.approx(hz.d_max, rel=10 * rtol + 1e-6)
        e.append(rb.restitution)
    # the dry impact is elastic: e_dry = 1 up to the integrator's own dissipation (or gain:
    # a variable-order BDF is not strictly dissipative), which falls with the tolerance
    # (measured |1 - e| = 1.3e-4, 5.9e-7, 9.1e-9)
    gaps = [abs(1 - x) for x in e]
    assert gaps[0] > gaps[1] > gaps[2]
    assert all(g < 3 * rtol for g, rtol in zip(gaps, tolerances, strict=True))


#: Bertin's code (J. Fluid Mech. 2024), converged: started stress-free (D = z*, V = -V0,
#: p = w = 0) and extrapolated to dr, dt -> 0, pressure zero at r = 6 sqrt(R z*); uncertainty
#: 0.1-0.2 % (min h_min at St = 100, an axial pinch: ~1 %). Derivation and the model's own
#: values: docs/verification/free_sphere_bounce.md. Per St: D_min/z*, its time t/tau,
#: F_max/(m V0^2/z*), min h_min/z*, max outward V/V0, and the exit speed at D = z* (e; for
#: St = 1, no rebound: D/z* at t = 10 tau instead).
BERTIN_CONVERGED = {
    1.0: (0.1995, 1.557, 0.7904, 0.3190, 0.1729, 0.3790),
    10.0: (-0.5803, 2.338, 0.8086, 0.03429, 0.5350, 0.1720),
    100.0: (-0.8838, 2.411, 1.1587, 0.01232, 0.8828, 0.8345),
}
#: Tolerance of min h_min: the reference's 0.2 % (1 % at St = 100) plus this model's own
#: under-resolution of the thinnest film at 300 nodes (measured 0.06 %, 0.5 %, 4.1 %).
H_MIN_RTOL = {1.0: 0.01, 10.0: 0.02, 100.0: 0.06}


@pytest.mark.parametrize("st", sorted(BERTIN_CONVERGED))
def test_cross_run_against_bertins_converged_bouncing_values(st):
    """Bertin's setup: D0 = z* = (m V0^2/(E* R^(1/2)))^(2/5), so that epsilon St = 2/(3 pi^2),
    on his domain (p = 0 at r = 6 sqrt(R z*); 12 sqrt(R z*) moves e at St = 10 from 0.172 to
    0.151, 3 sqrt(R z*) to 0.244: another domain compares nothing). Measured at 300 nodes,
    rtol 1e-6: within 0.15 % of the converged values (h_min: see H_MIN_RTOL); the tolerance
    0.5 % is the reference's 0.2 % plus the model's discretisation."""
    r, v0 = 0.01, 0.01
    m = 4 / 3 * math.pi * r**3 * 1000.0
    e_star = 1e6 / 0.75
    z = (m * v0**2 / (e_star * math.sqrt(r))) ** 0.4
    eta = m * v0 / (6 * math.pi * r**2 * st)
    eps = sfr.dsh_elasticity_parameter(eta, v0, r, e_star, z)
    assert eps * st == pytest.approx(2 / (3 * math.pi**2), rel=1e-12)
    end = 10.0 if st == 1.0 else 8.0  # St = 1 does not rebound: D at 10 tau instead
    sc = Scenario(geometry=Geometry(sphere_radius=r),
                  coating=Coating(model="half_space", youngs_modulus=1e6, poisson_ratio=0.5),
                  fluid=Fluid(viscosity=eta, shifted_plane=0.0),
                  apparatus=Apparatus(spring_constant=None, initial_gap=z, mass=m,
                                      initial_velocity=v0),
                  protocol=Protocol(drive_velocity=0.0, end_time=end * z / v0,
                                    output_interval=0.005 * z / v0),
                  numerics=Numerics(radial_nodes=300, rtol=1e-6, on_contact="continue",
                                    outer_radius=6.0 * math.sqrt(r * z)))
    res = simulate(sc, error_estimate=False)
    rb = res.rebound
    d_min, t_min, f_max, h_min, v_out, last = BERTIN_CONVERGED[st]
    f_scale = m * v0**2 / z
    assert rb.least_separation / z == pytest.approx(d_min, rel=5e-3)
    assert rb.turning_time * v0 / z == pytest.approx(t_min, rel=5e-3)
    assert res.hydrodynamic_force.max() / f_scale == pytest.approx(f_max, rel=5e-3)
    assert rb.minimum_gap / z == pytest.approx(h_min, rel=H_MIN_RTOL[st])
    assert -res.series["sphere_velocity"].min() / v0 == pytest.approx(v_out, rel=5e-3)
    if st == 1.0:
        assert not math.isfinite(rb.exit_velocity)  # no exit within 10 tau
        assert res.separation[-1] / z == pytest.approx(last, rel=5e-3)
    else:
        assert rb.restitution == pytest.approx(last, rel=5e-3)
