"""Small-amplitude oscillatory response (``drainage_model.solver.frequency_response``) against
the exact linear-response results of the sphere-on-coating film.

Normalisation: ``G* = i G''_0 f*(D/D_c)``, ``G''_0 = 6 pi eta R^2 w/D``,
``D_c = 8 R (eta w/E*)^{2/3}`` (the form of Leroy & Charlaix, JFM 674, 2011); the tests set the
distance through ``kappa_w = eta w R^{3/2}/(E* D^{3/2})``, ``eps = 16 sqrt(2) kappa_w =
(D_c/D)^{3/2}``, which does not depend on the prefactor convention. The reference values
(``TABLE_*``) are the exact solutions of the linearised Reynolds-elasticity problem on an
infinite film (uncertainty <= 2e-5 in f*); the first-order laws are in
:mod:`drainage_model.physics.oscillation_reference`.

The model's film ends at ``r_max`` with ``p = 0``: a rigid wall's response is then exactly
``G''_0 (Lambda/(D + Lambda))^2``, ``Lambda = r_max^2/2R``. The cases use ``r_max = R``
and ``D = 10 nm`` (factor 1 - 4e-6) or ``100 nm`` (1 - 4e-5, layered coatings: the full
kernel's cost grows with r_max/delta) and divide that factor out; what remains of the
truncation for soft walls is ~1e-5 of |f*|. Discretisation errors at the default 301 nodes
are ~8e-5 |f*| (measured below). Tolerances: ``1e-5 + 2e-4 |f*|`` on each part of f* (the
brief asked for 1e-3).
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest

from drainage_model.physics import oscillation_reference as ref
from drainage_model.physics.elastic_cache import cache_info
from drainage_model.physics.elastic_matrix import build_influence_matrix, half_space_matrix
from drainage_model.physics.elastic_operator import elastic_operator_kind
from drainage_model.physics.elastic_reference import oedometric_modulus
from drainage_model.physics.radial_grid import RadialGrid
from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.blas_threads import limit_blas_threads
from drainage_model.solver.frequency_response import (
    DEFAULT_RADIAL_NODES,
    LinearResponse,
    _coarse_hat_prolongation,
    elastic_gap,
    linear_response,
    response_grid,
)

limit_blas_threads()

R, ETA, E = 10e-3, 0.1, 1e6  # r_max = R below
D_HS = 10e-9  # half-space, rigid, thin layers
D_LAYER = 100e-9  # full bonded-layer kernel (xi quadrature ~ 29 r_max/delta nodes)

#: half-space f*(D/D_c): D/D_c -> (Re f*, -Im f*)
TABLE_HALF_SPACE = {
    0.01: (0.01172, 0.01998), 0.1: (0.12583, 0.18482), 0.2: (0.28049, 0.34697),
    0.3: (0.48789, 0.43529), 0.5: (0.79254, 0.37363), 1.0: (0.96711, 0.16692),
    2.0: (0.99575, 0.06104), 3.0: (0.99874, 0.03334), 10.0: (0.99997, 0.005486),
}
#: bonded layer, T = delta/sqrt(2 R D) = 1: nu -> {D/D_c: f*}
TABLE_LAYER_T1 = {
    0.5: {0.3: 0.95284 - 0.158015j, 1.0: 0.99861 - 0.028380j, 3.0: 0.99996 - 0.005476j},
    0.3: {0.3: 0.89175 - 0.252110j, 1.0: 0.99650 - 0.049239j, 3.0: 0.99988 - 0.009525j},
}
#: beta1(T, nu) of f* = 1 - i beta1 eps (T = 0.1, 0.3, 1, 3, 10)
TABLE_BETA1 = {
    0.5: (1.7975e-4, 3.0434e-3, 2.8454e-2, 8.7849e-2, 0.14181),
    0.3: (5.1100e-3, 1.5429e-2, 4.9502e-2, 0.10466, 0.14869),
}
#: Winkler layer f*(mu), thin incompressible layer f*(nu_I)
TABLE_WINKLER = {1.0: 0.99741 - 0.041494j, 10.0: 0.81996 - 0.29767j,
                 100.0: 0.28162 - 0.22389j}
TABLE_INCOMPRESSIBLE = {1.0: 0.97189 - 0.086699j, 10.0: 0.71262 - 0.21000j}


def scenario(model="half_space", *, thickness=None, nu=0.5, hs=0.0, outer_radius=R):
    s = Scenario.default()
    return dc.replace(
        s,
        geometry=dc.replace(s.geometry, sphere_radius=R),
        coating=dc.replace(s.coating, model=model, youngs_modulus=E, poisson_ratio=nu,
                           thickness=thickness),
        fluid=dc.replace(s.fluid, viscosity=ETA, shifted_plane=hs),
        apparatus=dc.replace(s.apparatus, initial_gap=D_HS),
        numerics=dc.replace(s.numerics, outer_radius=outer_radius),
    )


def omega_for(distance, ratio, e_star):
    """Angular frequency that puts ``distance`` at ``D/D_c = ratio``."""
    d_c = distance / ratio
    return (d_c / (8.0 * R)) ** 1.5 * e_star / ETA


def f_star(res: LinearResponse, *, outer_radius=R, hs=0.0) -> complex:
    """``G*/(i G''_0)`` with the rigid finite-disk factor divided out."""
    g0 = ref.viscous_loss(res.distance, R, ETA, res.frequency)
    fac = ref.finite_disk_factor(res.distance, outer_radius, R, hs)
    return res.complex_stiffness / (1j * g0 * fac)


def close(value: complex, expected: complex, rel=2e-4, floor=1e-5) -> bool:
    tol = floor + rel * abs(expected)
    return abs(value.real - expected.real) <= tol and abs(value.imag - expected.imag) <= tol


# ---------------------------------------------------------------------------------------------
# reference functions


def test_reference_first_order_coefficients():
    assert ref.HALF_SPACE_STORAGE_CONSTANT == pytest.approx(73.99603, rel=1e-6)
    assert ref.HALF_SPACE_FIRST_ORDER == pytest.approx(0.1734891, rel=1e-6)
    # C_HS = 6 pi beta1_HS 16 sqrt(2): the storage law is the first-order f*
    assert ref.HALF_SPACE_STORAGE_CONSTANT == pytest.approx(
        6 * math.pi * ref.HALF_SPACE_FIRST_ORDER * 16 * math.sqrt(2), rel=1e-14)
    for nu, row in TABLE_BETA1.items():
        for T, b in zip((0.1, 0.3, 1.0, 3.0, 10.0), row, strict=True):
            assert ref.bonded_layer_first_order(T, nu) == pytest.approx(b, rel=1e-4)
    for T in (1e3, 1e6):  # a thick layer approaches the half-space like 0.332/T
        assert ref.bonded_layer_first_order(T, 0.5) == pytest.approx(
            ref.HALF_SPACE_FIRST_ORDER - 0.3319 / T, rel=1e-6)
    assert ref.bonded_layer_first_order(math.inf, 0.5) == ref.HALF_SPACE_FIRST_ORDER
    for nu_i, expected in TABLE_INCOMPRESSIBLE.items():
        assert close(ref.thin_incompressible_response(nu_i), expected, rel=0, floor=6e-6)
    small = ref.thin_incompressible_response(1e-2)  # 1 - i nu/10 - nu^2/28
    assert small.real == pytest.approx(1 - 1e-4 / 28, abs=1e-8)
    assert small.imag == pytest.approx(-1e-3, rel=1e-3)


def test_reference_first_order_laws_match_the_f_star_series():
    D, w, delta, G, M, es = 50e-9, 30.0, 2e-6, 4e5, 3e6, 1.3e6
    g0 = ref.viscous_loss(D, R, ETA, w)
    eps = ref.compliance_parameter(D, R, ETA, w, es)
    assert eps == pytest.approx((ref.crossover_distance(R, ETA, w, es) / D) ** 1.5, rel=1e-12)
    assert ref.half_space_storage_first_order(D, R, ETA, w, es) == pytest.approx(
        g0 * ref.HALF_SPACE_FIRST_ORDER * eps, rel=1e-12)
    mu = ref.winkler_parameter(D, R, ETA, w, delta, M)
    assert ref.winkler_storage_first_order(D, R, ETA, w, delta, M) == pytest.approx(
        g0 * mu / 24, rel=1e-12)
    nu_i = ref.thin_incompressible_parameter(D, ETA, w, delta, G)
    assert ref.thin_incompressible_storage_first_order(D, R, ETA, w, delta, G) == pytest.approx(
        g0 * nu_i / 10, rel=1e-12)
    T = 1.0
    assert ref.bonded_layer_storage_first_order(
        D, R, ETA, w, es, T * math.sqrt(2 * R * D), 0.5) == pytest.approx(
        g0 * TABLE_BETA1[0.5][2] * eps, rel=1e-4)
    assert ref.complex_stiffness(1.0, D, R, ETA, w) == pytest.approx(1j * g0, rel=1e-14)


def test_rigid_finite_amplitude_loss_is_the_first_harmonic_of_the_exact_drag():
    D, w = 20e-9, 5.0
    assert ref.rigid_finite_amplitude_loss(D, 0.1 * D, R, ETA, w) == pytest.approx(
        1.002513 * ref.viscous_loss(D, R, ETA, w), rel=1e-6)
    n = 4096
    t = 2 * np.pi * np.arange(n) / n / w
    for beta in (1e-5, 0.3, 0.9):
        a = beta * D
        Dt = D + a * np.cos(w * t)
        F = 6 * math.pi * ETA * R**2 * (a * w * np.sin(w * t)) / Dt  # -dD/dt = a w sin wt
        c1 = 2 * np.mean(F * np.exp(-1j * w * t))  # F = -a G' cos + a G'' sin
        assert c1.real / a == pytest.approx(0.0, abs=1e-9 * abs(c1) / a)
        assert -c1.imag / a == pytest.approx(
            ref.rigid_finite_amplitude_loss(D, a, R, ETA, w), rel=1e-12)
    with pytest.raises(ValueError):
        ref.rigid_finite_amplitude_loss(D, D, R, ETA, w)


# ---------------------------------------------------------------------------------------------
# rigid wall


@pytest.mark.parametrize("D, hs", [(10e-9, 0.0), (100e-9, 0.0), (1e-6, 0.0), (10e-9, 5e-9)])
def test_rigid_wall_is_the_finite_disk_reynolds_drag(D, hs):
    w = 100.0
    res, = linear_response(scenario("rigid", hs=hs), D, w, radial_nodes=401, amplitude=0.1 * D)
    g0 = 6 * math.pi * ETA * R**2 * w / (D + hs) * ref.finite_disk_factor(D, R, R, hs)
    assert res.G_storage == 0.0
    err = res.G_loss / g0 - 1
    assert abs(err) < 1e-4
    # the Richardson estimate is the error (second order, nested grids)
    assert res.G_loss_error / g0 == pytest.approx(abs(err), rel=0.05)
    assert res.phase == pytest.approx(math.pi / 2, abs=1e-15)
    assert res.force_amplitude == pytest.approx(res.G_loss * 0.1 * D, rel=1e-15)
    assert res.elastic_gap == 0.0 and res.radial_nodes == 401


# ---------------------------------------------------------------------------------------------
# elastic half-space


def test_half_space_f_star_table():
    s = scenario("half_space")
    es = s.coating.reduced_modulus
    for x, (re, mim) in TABLE_HALF_SPACE.items():
        res, = linear_response(s, [D_HS], omega_for(D_HS, x, es))
        assert res.radial_nodes == DEFAULT_RADIAL_NODES
        f = f_star(res)
        assert close(f, complex(re, -mim)), (x, f)
        # the estimate bounds the discretisation error at the level the table resolves
        g0 = ref.viscous_loss(D_HS, R, ETA, res.frequency)
        assert res.G_loss_error / g0 < 1e-4 and res.G_storage_error / g0 < 1e-4


def test_half_space_first_and_second_order():
    s = scenario("half_space")
    es = s.coating.reduced_modulus
    # D >> D_c: G' = 73.996 eta^2 w^2 R^{7/2}/(E* D^{5/2}) (eps = 1e-3)
    w = omega_for(D_HS, 100.0, es)
    res, = linear_response(s, D_HS, w)
    assert res.G_storage / ref.half_space_storage_first_order(D_HS, R, ETA, w, es) == \
        pytest.approx(1.0, abs=1e-4)
    # G'' = G''_0 (1 - 0.034207 eps^2): against the rigid wall on the same grid, which
    # cancels the discretisation error of the rigid part (eps = 0.05)
    eps = 0.05
    w = omega_for(D_HS, eps ** (-2 / 3), es)
    res, = linear_response(s, D_HS, w, radial_nodes=401)
    grid = response_grid(D_HS, outer_radius=R, sphere_radius=R, radial_nodes=401,
                         elastic_gap=res.elastic_gap)
    rigid, = linear_response(scenario("rigid"), D_HS, w, grid=grid)
    assert (res.G_loss / rigid.G_loss - 1) / eps**2 == pytest.approx(-0.034207, rel=3e-3)


def test_half_space_crossover_and_loss_maximum():
    """G' = G'' at D = 0.26733 D_c; G'' peaks at 1.6815 (6 pi eta R^2 w/D_c), D = 0.3756 D_c.
    At one frequency every D < D_c shares one grid (and one elastic matrix)."""
    s = scenario("half_space")
    es = s.coating.reduced_modulus
    w = 3e-3  # D_c = 30 nm
    d_c = ref.crossover_distance(R, ETA, w, es)
    assert elastic_gap(s, w) == pytest.approx(d_c, rel=1e-14)

    def resp(x):
        return linear_response(s, x * d_c, w)[0]

    x = np.linspace(0.24, 0.30, 7)
    r = [resp(v) for v in x]
    gap = np.array([a.G_storage - a.G_loss for a in r])
    k = int(np.nonzero(np.diff(np.sign(gap)))[0][0])
    # secant on the fine table (the crossing is smooth): to ~1e-4 of D_c
    x_cross = x[k] - gap[k] * (x[k + 1] - x[k]) / (gap[k + 1] - gap[k])
    assert x_cross == pytest.approx(0.26733, rel=1e-2)
    assert x_cross == pytest.approx(0.26733, rel=2e-3)  # measured: 0.2674
    # loss maximum: parabola through the three best points of a fine scan
    x = np.linspace(0.33, 0.42, 10)
    g = np.array([resp(v).G_loss for v in x])
    i = int(np.argmax(g))
    a, b, c = np.polyfit(x[i - 1:i + 2], g[i - 1:i + 2], 2)
    x_max = -b / (2 * a)
    g_max = c - b * b / (4 * a)
    assert x_max == pytest.approx(0.3756, rel=1e-2)
    assert g_max / (6 * math.pi * ETA * R**2 * w / d_c) == pytest.approx(1.6815, rel=5e-4)
    # the soft limit's phase is 30 degrees (G'/G'' -> sqrt 3)
    soft = resp(0.01)
    assert math.degrees(soft.phase) == pytest.approx(30.0, abs=1.5)


def test_grid_convergence_is_second_order_and_the_estimate_is_the_error():
    s = scenario("half_space")
    w = omega_for(D_HS, 0.3, s.coating.reduced_modulus)
    G = {n: linear_response(s, D_HS, w, radial_nodes=n)[0] for n in (101, 201, 401, 801)}
    z = {n: r.complex_stiffness for n, r in G.items()}
    d1, d2, d3 = abs(z[101] - z[201]), abs(z[201] - z[401]), abs(z[401] - z[801])
    order1, order2 = math.log2(d1 / d2), math.log2(d2 / d3)
    assert order1 == pytest.approx(2.0, abs=0.05) and order2 == pytest.approx(2.0, abs=0.05)
    best = z[801] + (z[801] - z[401]) / 3  # Richardson
    for n in (201, 401):
        err = z[n] - best
        assert G[n].G_loss_error == pytest.approx(abs(err.imag), rel=0.05)
        assert G[n].G_storage_error == pytest.approx(abs(err.real), rel=0.1)
    g0 = ref.viscous_loss(D_HS, R, ETA, w)
    assert abs(best / (1j * g0) - complex(0.48789, -0.43529)) < 1e-5


def test_coarse_elastic_matrix_is_the_restriction_of_the_fine_one():
    grid = response_grid(D_HS, outer_radius=R, sphere_radius=R, radial_nodes=61,
                         elastic_gap=5 * D_HS)
    coarse = grid.r[::2]
    P = _coarse_hat_prolongation(grid.r)
    K = half_space_matrix(grid.r)
    Kc = half_space_matrix(coarse)
    assert np.max(np.abs(K[::2] @ P - Kc)) <= 1e-12 * np.max(np.abs(Kc))
    # layered (a small domain keeps the xi quadrature cheap)
    r = grid.r * (2e-4 / R)
    kw = dict(model="layered", youngs_modulus=E, poisson_ratio=0.3, thickness=2e-5)
    K = build_influence_matrix(r, **kw)
    Kc = build_influence_matrix(r[::2], **kw)
    assert np.max(np.abs(K[::2] @ P - Kc)) <= 1e-10 * np.max(np.abs(Kc))


# ---------------------------------------------------------------------------------------------
# thin layers


def test_winkler_layer():
    """w = delta p/M (no such coating model in the project: a local diagonal matrix)."""
    delta, M = 10e-6, oedometric_modulus(E, 0.3)
    K = lambda g: np.eye(g.n_nodes) * (delta / M)  # noqa: E731
    for mu, expected in TABLE_WINKLER.items():
        w = mu * M * D_HS**2 / (24 * ETA * R * delta)
        d_w = math.sqrt(24 * ETA * w * R * delta / M)  # mu = 1 there: the elastic gap
        grid = response_grid(D_HS, outer_radius=R, sphere_radius=R, elastic_gap=d_w)
        res, = linear_response(scenario("rigid"), D_HS, w, grid=grid, elastic_matrix=K)
        assert close(f_star(res), expected), (mu, f_star(res))
        if mu == 1.0:
            assert res.G_storage == pytest.approx(
                ref.winkler_storage_first_order(D_HS, R, ETA, w, delta, M), rel=0.01)


def test_thin_incompressible_layer_through_the_project_thin_layer_operator():
    """nu = 1/2, delta = 80 nm << sqrt(2 R D) = 14 um: the scenario's layered coating is
    served by the two-term operator w = -delta^3 lap p/(3G) (the full kernel's xi quadrature
    would exceed its cost bound, and delta/sqrt(R D) = 0.008 <= THIN_LAYER_MAX_T)."""
    delta = 80e-9
    s = scenario("layered", thickness=delta)  # its initial_gap is D_HS
    grid = response_grid(D_HS, outer_radius=R, sphere_radius=R)
    assert elastic_operator_kind(s, grid) == "thin_layer"
    G = E / 3
    for nu_i, expected in TABLE_INCOMPRESSIBLE.items():
        w = nu_i * G * D_HS**3 / (4 * ETA * delta**3)
        res, = linear_response(s, D_HS, w)
        assert close(f_star(res), expected), (nu_i, f_star(res))
        assert close(f_star(res), ref.thin_incompressible_response(nu_i))
    w = 0.01 * G * D_HS**3 / (4 * ETA * delta**3)
    res, = linear_response(s, D_HS, w)
    assert res.G_storage == pytest.approx(
        ref.thin_incompressible_storage_first_order(D_HS, R, ETA, w, delta, G), rel=2e-3)


# ---------------------------------------------------------------------------------------------
# bonded layer, full kernel


@pytest.mark.parametrize("nu", [0.5, 0.3])
def test_bonded_layer_T1(nu):
    """T = delta/sqrt(2 R D) = 1: first order and f* at D/D_c = 0.3, 1, 3 (one distance, so
    one grid and one elastic matrix for all frequencies)."""
    delta = math.sqrt(2 * R * D_LAYER)
    s = scenario("layered", thickness=delta, nu=nu)
    es = s.coating.reduced_modulus
    before = cache_info()
    for x, expected in TABLE_LAYER_T1[nu].items():
        res, = linear_response(s, D_LAYER, omega_for(D_LAYER, x, es))
        assert close(f_star(res), expected), (x, f_star(res))
    eps = 0.01
    res, = linear_response(s, D_LAYER, omega_for(D_LAYER, eps ** (-2 / 3), es))
    g0 = ref.viscous_loss(D_LAYER, R, ETA, res.frequency)
    assert res.G_storage / (g0 * eps) == pytest.approx(TABLE_BETA1[nu][2], rel=1e-3)
    after = cache_info()
    # D >= D_e at D/D_c = 1, 3 and 100: one grid, one matrix (nu = 0.3 has D_e > D at 0.3)
    assert after.misses - before.misses <= 2


def test_bonded_layer_first_order_T3():
    delta = 3 * math.sqrt(2 * R * D_LAYER)
    s = scenario("layered", thickness=delta)
    eps = 0.01
    res, = linear_response(s, D_LAYER, omega_for(D_LAYER, eps ** (-2 / 3),
                                                 s.coating.reduced_modulus))
    g0 = ref.viscous_loss(D_LAYER, R, ETA, res.frequency)
    assert res.G_storage / (g0 * eps) == pytest.approx(TABLE_BETA1[0.5][3], rel=1e-3)


def test_elastic_gap_of_a_layer():
    """D_e <= D_c, and at D_e the layer's first-order storage equals the half-space's at D_c."""
    w = 20.0
    s = scenario("layered", thickness=20e-6)
    d_c = ref.crossover_distance(R, ETA, w, s.coating.reduced_modulus)
    d_e = elastic_gap(s, w)
    assert 0 < d_e < d_c
    beta1 = ref.bonded_layer_first_order(20e-6 / math.sqrt(2 * R * d_e), 0.5)
    assert beta1 * (d_c / d_e) ** 1.5 == pytest.approx(ref.HALF_SPACE_FIRST_ORDER, rel=0.03)
    assert elastic_gap(scenario("rigid"), w) == 0.0
    assert elastic_gap(scenario("half_space"), w) == pytest.approx(d_c, rel=1e-14)


# ---------------------------------------------------------------------------------------------
# API


def test_api_order_options_and_validation():
    s = scenario("half_space")
    w = 1e-3  # D_c = 14 nm
    ds = [30e-9, 10e-9, 100e-9]
    rs = linear_response(s, ds, w, amplitude=1e-9)
    assert [r.distance for r in rs] == ds and all(r.frequency == w for r in rs)
    for r in rs:
        assert r.force_amplitude == pytest.approx(abs(r.complex_stiffness) * 1e-9, rel=1e-15)
        assert r.phase == math.atan2(r.G_loss, r.G_storage)
        assert 0 < r.phase < math.pi / 2 and r.amplitude == 1e-9
    # the gap closes faster at smaller D: stiffer and more elastic
    assert rs[1].G_loss > rs[0].G_loss > rs[2].G_loss
    assert rs[1].phase < rs[0].phase < rs[2].phase
    no_amp, = linear_response(s, 10e-9, w, estimate_error=False)
    assert math.isnan(no_amp.amplitude) and math.isnan(no_amp.force_amplitude)
    assert math.isnan(no_amp.G_loss_error) and no_amp.G_loss == rs[1].G_loss
    even, = linear_response(s, 10e-9, w, radial_nodes=200)  # odd panel count: no estimate
    assert even.radial_nodes == 200 and math.isnan(even.G_storage_error)
    own = RadialGrid(np.linspace(0.0, 2e-3, 101))
    r_own, = linear_response(s, 10e-9, w, grid=own)
    assert r_own.radial_nodes == 101
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError):
            linear_response(s, 10e-9, bad)
    for bad_d in (0.0, -1e-9):
        with pytest.raises(ValueError):
            linear_response(s, bad_d, w)
    with pytest.raises(ValueError):
        linear_response(s, 10e-9, w, amplitude=10e-9)
    with pytest.raises(ValueError):
        linear_response(s, 10e-9, w, amplitude=-1e-9)


def test_phase_limits_of_the_thin_layers_as_the_coating_softens():
    """D -> 0 (the compliance parameter -> inf): G'/G'' -> 1 for a Winkler layer (phase 45 deg,
    f* -> 4 (i mu)^(-1/2)) and -> 1/sqrt(3) for the thin incompressible layer (phase 60 deg);
    at nu_I = 1e4 the exact closed form is at 61.3 deg and the solver's phase equals it."""
    delta, M = 10e-6, oedometric_modulus(E, 0.3)
    K = lambda g: np.eye(g.n_nodes) * (delta / M)  # noqa: E731
    mu = 1e4
    w = mu * M * D_HS**2 / (24 * ETA * R * delta)
    d_w = math.sqrt(24 * ETA * w * R * delta / M)
    grid = response_grid(D_HS, outer_radius=R, sphere_radius=R, elastic_gap=d_w)
    res, = linear_response(scenario("rigid"), D_HS, w, grid=grid, elastic_matrix=K)
    assert math.degrees(res.phase) == pytest.approx(45.0, abs=1.0)
    delta = 80e-9
    s = scenario("layered", thickness=delta)
    nu_i = 1e4
    w = nu_i * (E / 3) * D_HS**3 / (4 * ETA * delta**3)
    res, = linear_response(s, D_HS, w)
    exact = ref.thin_incompressible_response(nu_i)
    assert math.degrees(res.phase) == pytest.approx(
        math.degrees(math.atan2(exact.real, -exact.imag)), abs=0.2)
    assert math.degrees(res.phase) == pytest.approx(60.0, abs=2.0)
