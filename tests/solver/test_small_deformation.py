"""First-order-in-compliance force laws (VERIFICATION.md §3.2), from full nonlinear runs.

At prescribed constant approach speed (k = inf), ``F/F_rigid = 1 - c kappa D^{-n}`` with
``kappa = eta V R^{3/2}/(E* h^{5/2})`` and D in units of h:

* half-space: ``c = 1305 sqrt(2) pi^2/2048 = 8.894``, n = 5/2;
* thin compressible (Winkler) layer: ``(12/5) eta R delta V/(M D^3)``;
* thin incompressible bonded layer (nu = 1/2): ``(32/35) eta delta^3 V/(G D^4)``.

F_rigid is the rigid run on the same grid and outer radius, so that discretisation errors of the
rigid force cancel in the ratio. The two thin-layer laws are asymptotics of the two-term
thin-layer operator w = delta p/M - B delta^3 lap p (VERIFICATION.md §3.4), so those runs use that
operator explicitly (the full X kernel differs from it by ~43 (delta/c)^2 at nu = 1/2; its thin
limits are tested statically in tests/physics/test_elastic_matrix.py). Each coefficient is
extrapolated to zero compliance from runs at compliance kappa and 2 kappa
(c = 2 c(kappa) - c(2 kappa), removing the O(kappa^2) term, as in VERIFICATION.md §3.2). The
outer radius is large (r_max = 120 sqrt(R h)), since O(kappa) corrections are sensitive to
truncation (NUMERICS.md §2.3). Each constant is asserted within 1 %.
"""

from __future__ import annotations

import dataclasses as dc
import math

import pytest

from drainage_model.physics.elastic_matrix import thin_layer_operator
from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.stepper import DrainageSolver, default_grid

R, ETA, V = 50e-3, 0.1, 1e-6  # r_max = 120 sqrt(R h) = 27 mm < R
H_REF = 1e-6  # gap unit
L_REF = math.sqrt(R * H_REF)


def run_force(model, *, E, nu=0.5, thickness=None, D_hat=(4.0, 2.0), nodes=300, start=8.0,
              thin_layer=False):
    s = Scenario.default()
    s = dc.replace(
        s,
        geometry=dc.replace(s.geometry, sphere_radius=R),
        coating=dc.replace(s.coating, model=model, youngs_modulus=E, poisson_ratio=nu,
                           thickness=thickness),
        fluid=dc.replace(s.fluid, viscosity=ETA, shifted_plane=0.0),
        apparatus=dc.replace(s.apparatus, spring_constant=math.inf,
                             initial_gap=start * H_REF),
        protocol=dc.replace(s.protocol, drive_velocity=V, end_time=10.0, output_interval=1.0,
                            profile_times=()),
        numerics=dc.replace(s.numerics, radial_nodes=nodes, rtol=1e-9, atol=1e-16,
                            outer_radius=120 * L_REF),
    )
    K = None
    if thin_layer:
        grid = default_grid(s)
        K = thin_layer_operator(grid.r, youngs_modulus=E, poisson_ratio=nu, thickness=thickness)
        sol = DrainageSolver(s, grid=grid, elastic_matrix=K)
    else:
        sol = DrainageSolver(s)
    out = []
    for d in D_hat:
        sol.advance_to((start - d) * H_REF / V)
        out.append(sol.outputs().hydrodynamic_force)
    return out


def extrapolated(coefficient, run):
    """``2 c(kappa) - c(2 kappa)`` per D: ``run(E)`` returns forces; E/2 doubles kappa."""
    return [2 * a - b for a, b in zip(coefficient(run(1.0)), coefficient(run(0.5)),
                                      strict=True)]


def kappa_of(E, nu):
    return ETA * V * R**1.5 / (E / (1 - nu**2) * H_REF**2.5)


@pytest.fixture(scope="module")
def rigid_force():
    return run_force("rigid", E=1e6)


def test_half_space_constant_8_894(rigid_force):
    E, nu = 1e9, 0.5
    # kappa = 8.4e-4, eps = kappa D^-5/2 <= 2e-4: second order (~2e2 eps^2) is <= 0.5 % of
    # the first-order correction
    def coefficient(runs):
        scale, F = runs
        kappa = kappa_of(E * scale, nu)
        return [(1 - f / f0) * d**2.5 / kappa
                for f, f0, d in zip(F, rigid_force, (4.0, 2.0), strict=True)]

    cs = extrapolated(coefficient,
                      lambda sc: (sc, run_force("half_space", E=E * sc, nu=nu)))
    for c in cs:
        assert c == pytest.approx(1305 * math.sqrt(2) * math.pi**2 / 2048, rel=0.01), cs


def test_winkler_constant_12_5(rigid_force):
    # nu = 0.3, delta = 0.02 sqrt(R h): the nabla^2 term is (c3/c1) T^2 ~ 3e-5 of the Winkler one
    E, nu = 5e5, 0.3  # correction 0.12 % (D = 4) and 1 % (D = 2)
    delta = 0.02 * L_REF
    def coefficient(runs):
        scale, F = runs
        M = scale * E * (1 - nu) / ((1 + nu) * (1 - 2 * nu))
        return [(1 - f / f0) * M * (d * H_REF) ** 3 / (ETA * R * delta * V)
                for f, f0, d in zip(F, rigid_force, (4.0, 2.0), strict=True)]

    cs = extrapolated(coefficient, lambda sc: (sc, run_force("layered", E=E * sc, nu=nu,
                                                              thickness=delta, thin_layer=True)))
    for c in cs:
        assert c == pytest.approx(12 / 5, rel=0.01), cs


def test_thin_incompressible_constant_32_35(rigid_force):
    E, nu = 1.6e5, 0.5  # correction 0.007 % (D = 4) and 0.11 % (D = 2): O(kappa^2) is large here
    delta = 0.1 * L_REF

    def coefficient(runs):
        scale, F = runs
        G = scale * E / (2 * (1 + nu))
        return [(1 - f / f0) * G * (d * H_REF) ** 4 / (ETA * delta**3 * V)
                for f, f0, d in zip(F, rigid_force, (4.0, 2.0), strict=True)]

    cs = extrapolated(coefficient, lambda sc: (sc, run_force("layered", E=E * sc, nu=nu,
                                                              thickness=delta, thin_layer=True)))
    for c in cs:
        assert c == pytest.approx(32 / 35, rel=0.01), cs
