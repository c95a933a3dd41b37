"""The rigid wall's exact scalar ODE with surface forces: the exact surface force on the
paraboloid, the closed forms of the constant-force drainage, and the grid model as the
cross-check (agreement within the two estimates, the same contact kind).

Derivation of the exact force (docs/performance/scene_costs.md): for a rigid paraboloid the
film is ``h = D + r^2/2R``, so ``2 pi r dr = 2 pi R dh`` and ``int_0^r_max 2 pi r Pi(h) dr =
2 pi R [W(D) - W(D + Lambda)]``, ``Lambda = r_max^2/2R``, ``W(h) = int_h^inf Pi`` (Derjaguin's
approximation is exact here). Reference values (Israelachvili 2011; derived in
:mod:`drainage_model.physics.surface_force_reference`): ``F_vdW = -AR/(6 D^2)`` on an infinite
domain, 3.18 uN at 20 nm for A = 4e-19 J, R = 19.1 mm; the double layer ``F = kappa R Z
exp(-kappa D)``, 2.2177e-5 N at 5 nm (1 mM 1:1 salt, -50 mV, water at 25 degC).
"""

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
from drainage_model.solver.error_estimate import CONTACT_WINDOW, RICHARDSON_DIVISOR

R, ETA, A, K = 19.1e-3, 0.2, 4e-19, 165.3
LAWS = {
    "vdw": SurfaceForces(hamaker_constant=A),
    "vdw_9_3": SurfaceForces(hamaker_constant=A, equilibrium_gap=0.5e-9),
    "retarded": SurfaceForces(hamaker_constant=A, retardation_length=100e-9),
    "superposition": SurfaceForces(salt_concentration=1.0, surface_potentials=(-0.05, -0.03)),
    "constant_potential": SurfaceForces(salt_concentration=1.0, surface_potentials=(-0.05, -0.03),
                                        double_layer="constant_potential"),
    "constant_charge": SurfaceForces(salt_concentration=1.0, surface_potentials=(-0.05, -0.03),
                                     double_layer="constant_charge"),
}


def _quadrature(law: DisjoiningPressure, D: float, r_max: float) -> float:
    """``int_0^r_max 2 pi r Pi(D + r^2/2R) dr`` by 64-point Gauss-Legendre on 200 panels
    geometric in ``r^2/2R`` (the integrand varies on the scale of ``D``)."""
    x, w = np.polynomial.legendre.leggauss(64)
    edges = np.concatenate(([0.0], np.geomspace(1e-3 * D, r_max**2 / (2 * R), 200)))
    total = 0.0
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        u = 0.5 * (b - a) * x + 0.5 * (a + b)  # u = r^2/2R, 2 pi r dr = 2 pi R du
        total += 0.5 * (b - a) * float(np.sum(w * law(D + u)[0])) * 2 * math.pi * R
    return total


@pytest.mark.parametrize("name", list(LAWS))
@pytest.mark.parametrize("D", [0.7e-9, 5e-9, 40e-9])
def test_sphere_force_is_the_integral_of_pi_over_the_paraboloid(name, D):
    law = DisjoiningPressure(LAWS[name])
    r_max = 0.3 * R
    F, dF = law.sphere_force(D, R, r_max)
    # the closed form against an independent quadrature of Pi (1e-9: the quadrature's own
    # error on 200 x 64 points is ~1e-12 relative)
    assert F == pytest.approx(_quadrature(law, D, r_max), rel=1e-9, abs=1e-30)
    eps = 1e-6 * D
    fd = (law.sphere_force(D + eps, R, r_max)[0] - law.sphere_force(D - eps, R, r_max)[0]) / (
        2 * eps)
    assert dF == pytest.approx(fd, rel=1e-6, abs=1e-30)  # central difference: O(eps^2)


def test_sphere_force_closed_forms_of_the_verification_table():
    vdw = DisjoiningPressure(LAWS["vdw"])
    lam = R**2 / (2 * R)
    D = 20e-9
    # -AR/6 [1/D^2 - 1/(D + Lambda)^2] on the domain r <= R, 3.18 uN at 20 nm (the paper:
    # "cannot exceed 3 uN")
    exact = -A * R / 6 * (1 / D**2 - 1 / (D + lam) ** 2)
    assert vdw.sphere_force(D, R, R)[0] == pytest.approx(exact, rel=1e-13)
    assert vdw.sphere_force(D, R, R)[0] == pytest.approx(-3.1833e-6, rel=1e-4)
    edl = DisjoiningPressure(SurfaceForces(salt_concentration=1.0,
                                           surface_potentials=(-0.05, -0.05)))
    ref = sfr.derjaguin_double_layer_force(5e-9, R, edl.debye_length, -0.05, -0.05)
    assert edl.sphere_force(5e-9, R, R)[0] == pytest.approx(float(ref), rel=1e-10)
    assert edl.sphere_force(5e-9, R, R)[0] == pytest.approx(2.2177e-5, rel=1e-4)


def _constant_force(hs: float) -> Scenario:
    """Rigid sphere at 150 nm preloaded by F0 = 0.19 mN on the spring, motor stopped; r_max = R
    (the table is for an infinite domain)."""
    return Scenario(geometry=Geometry(sphere_radius=R), coating=Coating(model="rigid"),
                    fluid=Fluid(viscosity=ETA, shifted_plane=hs),
                    apparatus=Apparatus(spring_constant=K, initial_gap=150e-9,
                                        applied_force=0.19e-3),
                    surface_forces=SurfaceForces(hamaker_constant=A),
                    protocol=Protocol(drive_velocity=0.0, end_time=10.0, output_interval=1.0),
                    numerics=Numerics(accuracy=1e-11, outer_radius=R))


# D (nm) at 2, 5, 10 s (VERIFICATION-derived table of surface_force_reference: the closed forms
# and an independent ODE at rtol 1e-12; infinite domain)
TABLE = {0.0: (114.289135, 77.017041, 40.757777), 35e-9: (106.101899, 60.508476, 15.987133)}


@pytest.mark.parametrize("hs", list(TABLE))
def test_shortcut_meets_the_constant_force_closed_forms(hs):
    res = simulate(_constant_force(hs))
    assert res.error_estimate.method == "exact_rigid_ode"
    got = np.interp([2.0, 5.0, 10.0], res.time, res.central_gap) * 1e9
    # the only difference from the table is its infinite domain: the drag factor
    # (Lambda/(H + Lambda))^2 = 1 - 3e-5 at 150 nm and the vdW tail W(D + Lambda) ~ 1e-12 of F
    np.testing.assert_allclose(got + hs * 1e9, np.add(TABLE[hs], hs * 1e9), rtol=6e-5)
    # the applied force is carried by the film at t = 0 (the spring relaxed)
    assert res.total_force[0] == pytest.approx(0.19e-3, rel=1e-12)


def _approach(sf: SurfaceForces, *, hs=10e-9, k=K, program=None, on_contact="stop",
              accuracy=0.01e-9) -> Scenario:
    pr = (Protocol(drive_velocity=100e-9, end_time=5.0, output_interval=0.05)
          if program is None else program)
    # a thin fluid (2 mPa s: beta = k h0^2/(6 pi eta R^2 V) = 11) so that the sphere follows
    # the motor and reaches contact within the run
    return Scenario(geometry=Geometry(sphere_radius=R), coating=Coating(model="rigid"),
                    fluid=Fluid(viscosity=2e-3, shifted_plane=hs),
                    apparatus=Apparatus(spring_constant=k, initial_gap=300e-9),
                    surface_forces=sf, protocol=pr,
                    numerics=Numerics(accuracy=accuracy, on_contact=on_contact))


def _agree(sc: Scenario):
    """The shortcut and the grid model (shortcuts=False) on ``sc``: returns both."""
    fast = simulate(sc)
    grid = simulate(sc, shortcuts=False)
    assert fast.error_estimate.method == "exact_rigid_ode"
    assert grid.error_estimate.method == "richardson"
    t_end = min((r.contact.time for r in (fast, grid) if r.contact is not None),
                default=math.inf)
    if grid.error_estimate.contact_time is not None:
        # the grid's gap estimate covers the times before its contact window (the film's
        # final collapse is covered by the contact-time estimate): compare there
        t_end -= CONTACT_WINDOW * RICHARDSON_DIVISOR * grid.error_estimate.contact_time
    common, ia, ib = np.intersect1d(fast.time, grid.time, return_indices=True)
    keep = common < t_end
    gap = np.abs(fast.central_gap[ia][keep] - grid.central_gap[ib][keep])
    allowed = fast.error_estimate.central_gap + grid.error_estimate.central_gap
    assert float(gap.max()) <= allowed, (float(gap.max()), allowed)
    f_scale = float(np.max(np.abs(grid.total_force)))
    force = np.abs(fast.total_force[ia][keep] - grid.total_force[ib][keep]) / f_scale
    assert float(force.max()) <= fast.error_estimate.force + grid.error_estimate.force + 2e-3
    assert (fast.contact is None) == (grid.contact is None)
    if fast.contact is not None:
        assert fast.contact.kind == grid.contact.kind
    return fast, grid


@pytest.mark.parametrize("name", ["vdw", "vdw_9_3", "constant_charge"])
def test_shortcut_agrees_with_the_grid_model_on_the_spring(name):
    fast, grid = _agree(_approach(LAWS[name]))
    if name == "vdw":
        assert fast.contact.kind == "closed"
    if name == "vdw_9_3":
        assert fast.contact.kind == "adhesive"
    if fast.contact is not None:
        # contact times within the estimates (the ODE's is ~1e-9 s) at the project's honesty
        # margin, true <= 1.5 x estimate (the grid's Richardson estimate of the contact time
        # measured 0.97x of the true difference here)
        tol = (grid.error_estimate.contact_time or 0.0) + (fast.error_estimate.contact_time
                                                           or 0.0)
        assert abs(fast.contact.time - grid.contact.time) <= 1.5 * tol


def test_shortcut_agrees_with_the_grid_model_under_prescribed_motion():
    sc = _approach(LAWS["retarded"], k=math.inf)
    fast, grid = _agree(sc)
    # D is the motor's: the surface force is the closed form on the domain, exactly
    D = fast.central_gap
    law = DisjoiningPressure(LAWS["retarded"])
    ref = [law.sphere_force(d, R, sc.outer_radius)[0] for d in D]
    np.testing.assert_allclose(fast.surface_force, ref, rtol=1e-14)


def test_shortcut_follows_a_motor_program_with_a_double_layer():
    program = Protocol(segments=({"velocity": "100 nm/s", "duration": "2.5 s"},
                                 {"hold": "0.5 s"}, {"velocity": "-100 nm/s", "duration": "1 s"}),
                       end_time=4.0, output_interval=0.05)
    fast, _ = _agree(_approach(LAWS["constant_potential"], program=program, hs=0.0))
    assert fast.contact is None  # the repulsion holds the film open


def test_continuing_through_a_bare_attraction_keeps_the_grid_model():
    from drainage_model.solver.rigid_shortcut import scalar_shortcut_applies

    sc = _approach(LAWS["vdw"], on_contact="continue")
    assert not scalar_shortcut_applies(sc)
    assert scalar_shortcut_applies(_approach(LAWS["vdw_9_3"], on_contact="continue"))
    soft = dc.replace(_approach(LAWS["vdw"]), coating=Coating())
    assert not scalar_shortcut_applies(soft)


def test_a_snap_the_ode_cannot_classify_runs_the_grid_model():
    """A rigid sphere on the spring in a 1e-5 Pa s fluid, jumping in under a bare vdW law
    (the instability D_J = (AR/3k)^(1/3) = 24.9 nm): the film closes at D/|Ddot| ~ 7e-10 t at
    1 nm, where the grid's steps collapse and it reports a "snap"; the ODE leaves the kind to
    the grid model (SNAP_SCREEN), so the kinds agree."""
    from drainage_model.solver.rigid_shortcut import simulate_rigid_estimated

    sc = Scenario(geometry=Geometry(sphere_radius=R), coating=Coating(model="rigid"),
                  fluid=Fluid(viscosity=1e-5, shifted_plane=35e-9),
                  apparatus=Apparatus(spring_constant=K, initial_gap=60e-9),
                  surface_forces=LAWS["vdw"],
                  protocol=Protocol(drive_velocity=1e-11, end_time=2500, output_interval=10.0),
                  numerics=Numerics(accuracy=0.05e-9))
    assert simulate_rigid_estimated(sc) is None
    res = simulate(sc)
    assert res.error_estimate.method == "richardson"
    assert res.contact is not None and res.contact.kind == "snap"
