"""Rigid sphere on a spring (Reynolds 1886 + eq. 6): the discrete solver against exact results.

These tests exercise the N-node finite-volume solver (``shortcuts=False``); by default
``simulate`` runs a rigid wall as the exact scalar ODE (tested in tests/solver/test_shortcuts.py).

References: drainage_model.physics.rigid_reference (VERIFICATION.md §3.1), whose finite-disk law is
the exact solution of the continuous model with p = 0 at r_max, integrated to 1e-12.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest

from drainage_model.physics.rigid_reference import (
    finite_disk_factor,
    navier_slip_factor,
    rigid_spring_dimensionless,
    rigid_spring_finite_disk,
    spring_beta,
)
from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.simulation import simulate
from drainage_model.solver.stepper import DrainageSolver

BASE = Scenario.default()
R, ETA, H0, V = 19.1e-3, 0.2, 1974e-9, 62e-9


def rigid(*, nodes=200, rtol=1e-8, atol=1e-15, hs=0.0, k=165.3, end=50.0, r_max=None,
          on_contact="stop", slip=0.0, walls="both", V=V):
    s = BASE
    return dc.replace(
        s, coating=dc.replace(s.coating, model="rigid"),
        fluid=dc.replace(s.fluid, shifted_plane=hs, slip_length=slip, slip_walls=walls),
        apparatus=dc.replace(s.apparatus, spring_constant=k),
        protocol=dc.replace(s.protocol, end_time=end, drive_velocity=V, profile_times=()),
        numerics=dc.replace(s.numerics, radial_nodes=nodes, rtol=rtol, atol=atol,
                            outer_radius=r_max, on_contact=on_contact))


def separation_error(s):
    res = simulate(s, shortcuts=False)
    k = s.apparatus.spring_constant
    D_ref, F_ref = rigid_spring_finite_disk(res.time, R=R, viscosity=ETA, k=k, h0=H0, V=V,
                                            hs=s.fluid.shifted_plane)
    return np.max(np.abs(res.separation / D_ref - 1.0)), res


@pytest.mark.parametrize("hs", [0.0, 35e-9])
def test_rigid_spring_default_grid_error_below_1e_4(hs):
    # Fig. 4b apparatus (beta = 7.55), rigid wall, to 50 s (D down to ~90 nm, 17 nm with hs).
    # Second-order finite volumes on the default 200-node grid: measured 5.6e-5 (hs = 0);
    # the bound is 1e-4 relative. rtol = 1e-8 keeps the time error < 1e-6.
    err, res = separation_error(rigid(hs=hs))
    assert err <= 1e-4, err
    # the force is tied to D by the spring: F = k (D - h0 + V t), checked independently
    assert np.allclose(res.hydrodynamic_force,
                       165.3 * (res.separation - H0 + V * res.time), rtol=1e-9, atol=1e-15)


def test_rigid_spring_grid_convergence_is_second_order():
    errs = [separation_error(rigid(nodes=n))[0] for n in (101, 201, 401)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # face-centred finite volumes with smooth stretching: order 2 (measured 2.003, 2.005)
    assert np.all((orders > 1.9) & (orders < 2.1)), orders


def test_rigid_spring_time_error_follows_rtol():
    # At a fixed grid the difference between rtol = 1e-5 and 1e-9 runs is the time error;
    # it must shrink with rtol (adaptive error control works) and stay near the tolerance.
    ref = simulate(rigid(rtol=1e-10), shortcuts=False).separation
    e = {}
    for rtol in (1e-4, 1e-6, 1e-8):
        e[rtol] = np.max(np.abs(simulate(rigid(rtol=rtol), shortcuts=False).separation / ref - 1))
    assert e[1e-4] > e[1e-6] > e[1e-8]
    # local-error control is not global: allow a factor 30 between rtol and the global error
    for rtol, err in e.items():
        assert err < 30 * rtol, (rtol, err)


def test_prescribed_motion_force_is_exact_finite_disk_law():
    # k = inf: D = h0 - V t, F = 6 pi eta R^2 V g(D) (a purely algebraic problem)
    s = rigid(k=math.inf, end=25.0, nodes=400)
    res = simulate(s, shortcuts=False)
    D = H0 - V * res.time
    F_ref = 6 * math.pi * ETA * R**2 * V * finite_disk_factor(D, R=R, r_max=0.1 * R)
    assert np.allclose(res.separation, D, rtol=1e-13)
    # O(dr^2) on 400 nodes: measured 6e-6 at D = 420 nm
    assert np.max(np.abs(res.hydrodynamic_force / F_ref - 1)) < 2e-5


def test_closed_form_infinite_film_reference_values():
    # VERIFICATION.md §3.1 reference values of the erf closed form
    assert rigid_spring_dimensionless(1.0, 0.5) == pytest.approx(0.806398, abs=1e-6)
    assert rigid_spring_dimensionless(3.0, 0.5) == pytest.approx(0.1851519, abs=1e-7)
    assert rigid_spring_dimensionless(2.0, 5.0) == pytest.approx(0.014803, abs=1e-6)
    assert rigid_spring_dimensionless(3.0, 5.0) == pytest.approx(8.084006e-6, rel=1e-6)
    assert rigid_spring_dimensionless(1.0, 5.0, 0.05) == pytest.approx(0.338099, abs=1e-6)


def test_large_domain_matches_infinite_film_closed_form():
    # With r_max = R the truncation correction D/(D + r_max^2/2R) is ~4e-4 at most.
    k = spring_beta(1.0, H0, ETA, R, V)
    k = 0.5 / k  # beta = 0.5
    s = rigid(k=k, r_max=R, end=3 * H0 / V, nodes=300)
    res = simulate(s, shortcuts=False)
    D_hat = rigid_spring_dimensionless(res.time * V / H0, 0.5)
    assert np.max(np.abs(res.separation / H0 - D_hat)) < 1e-3


@pytest.mark.parametrize("walls", ["both", "one"])
def test_navier_slip_force_factor(walls):
    # Prescribed motion at D = 200 nm, b = 20 nm: F/F_no-slip = f*(D/b) of Vinogradova (1995),
    # on a large domain (r_max = R) so that the finite-disk correction cancels to < 1e-4.
    b = 20e-9
    t = (H0 - 200e-9) / V
    out = []
    for slip in (0.0, b):
        sol = DrainageSolver(rigid(k=math.inf, slip=slip, walls=walls, r_max=R, nodes=600))
        sol.advance_to(t)
        out.append(sol.outputs().hydrodynamic_force)
    ratio = out[1] / out[0]
    assert ratio == pytest.approx(float(navier_slip_factor(200e-9, b, walls)), rel=2e-3)


def test_contact_in_finite_time_with_shifted_plane():
    # beta = 5, hs/h0 = 0.05: the gap closes before t^ = 2 (VERIFICATION.md §3.1)
    k = 5.0 / spring_beta(1.0, H0, ETA, R, V)
    hs = 0.05 * H0
    s = rigid(k=k, hs=hs, end=2.0 * H0 / V)
    res = simulate(s, shortcuts=False)
    assert res.contact is not None
    assert res.contact.radius == 0.0
    # reference: the finite-disk ODE crosses D = 0
    tt = np.linspace(0.0, 2 * H0 / V, 4001)
    D_ref, _ = rigid_spring_finite_disk(tt, R=R, viscosity=ETA, k=k, h0=H0, V=V, hs=hs)
    i = np.argmax(D_ref <= 0)
    t_ref = np.interp(0.0, [D_ref[i], D_ref[i - 1]], [tt[i], tt[i - 1]])
    assert res.contact.time == pytest.approx(t_ref, rel=2e-4)
    assert res.time[-1] == pytest.approx(res.contact.time)
    assert np.all(np.isfinite(res.central_gap))
    assert res.minimum_gap[-1] == pytest.approx(0.0, abs=1e-12)


def test_contact_continue_keeps_gap_above_minus_hs():
    k = 5.0 / spring_beta(1.0, H0, ETA, R, V)
    hs = 0.05 * H0
    res = simulate(rigid(k=k, hs=hs, end=2.0 * H0 / V, on_contact="continue"), shortcuts=False)
    assert res.contact is not None
    assert res.time[-1] == pytest.approx(2.0 * H0 / V)
    assert np.all(res.minimum_gap > -hs)
    assert res.minimum_gap[-1] < 0.0
