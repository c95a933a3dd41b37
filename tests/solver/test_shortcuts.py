"""Shortcuts that let a scene pay only for what it needs.

* elastic_cache: a cached influence matrix is bit-identical to a freshly built one, for any
  ``E`` (the cache stores ``K E*``), and the LRU memory bound holds.
* rigid_shortcut: the scalar ODE reproduces the full rigid PDE solver to within its own
  error bound, and the bound is sharp (it is the computed first-order difference, not a
  loose estimate); for a stiff soft coating the full elastic model is within the bound too.
"""

from __future__ import annotations

import dataclasses as dc
import math

import numpy as np
import pytest

from drainage_model.physics import elastic_cache as ec
from drainage_model.physics.elastic_matrix import build_influence_matrix
from drainage_model.physics.elastic_operator import elastic_matrix_for
from drainage_model.physics.radial_grid import stretched_grid, uniform_grid
from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.rigid_shortcut import (
    SAFETY,
    rigid_shortcut_error_bound,
    rigid_shortcut_error_terms,
    simulate_rigid_scalar,
)
from drainage_model.solver.simulation import simulate
from drainage_model.solver.stepper import default_grid

BASE = Scenario.default()


# ------------------------------------------------------------------ elastic matrix cache
@pytest.fixture
def fresh_cache():
    ec.clear_cache()
    old = ec.cache_info().max_bytes
    yield
    ec.set_cache_limit(old)
    ec.clear_cache()


@pytest.mark.parametrize("model,thickness", [("layered", 54e-6), ("half_space", None)])
def test_cached_matrix_is_bit_identical_for_any_modulus(fresh_cache, model, thickness):
    r = stretched_grid(1.91e-3, 80, 5e-4).r
    kw = dict(model=model, poisson_ratio=0.5, thickness=thickness)
    cold = ec.cached_influence_matrix(r, youngs_modulus=1.05e6, **kw)
    # second modulus: served from the same entry (K E* stored, scaled by 1/E*)
    warm = ec.cached_influence_matrix(r, youngs_modulus=3.3e7, **kw)
    info = ec.cache_info()
    assert (info.misses, info.hits, info.entries) == (1, 1, 1)
    # exact equality, not allclose: the cache must not change a single bit of the solver input
    assert np.array_equal(cold, build_influence_matrix(r, youngs_modulus=1.05e6, **kw))
    assert np.array_equal(warm, build_influence_matrix(r, youngs_modulus=3.3e7, **kw))
    assert not warm.flags.writeable
    with pytest.raises(ValueError):
        warm[0, 0] = 1.0


def test_cache_key_separates_grid_nu_and_thickness(fresh_cache):
    r = uniform_grid(1.91e-3, 40).r
    base = dict(model="layered", youngs_modulus=1e6, poisson_ratio=0.5, thickness=54e-6)
    K0 = ec.cached_influence_matrix(r, **base)
    K1 = ec.cached_influence_matrix(r, **{**base, "thickness": 147e-6})
    K2 = ec.cached_influence_matrix(r, **{**base, "poisson_ratio": 0.4})
    r2 = r.copy()
    r2[5] = np.nextafter(r2[5], 1.0)  # one ulp on one node is another grid
    K3 = ec.cached_influence_matrix(r2, **base)
    assert ec.cache_info().misses == 4 and ec.cache_info().hits == 0
    assert not np.array_equal(K0, K1) and not np.array_equal(K0, K2)
    assert np.array_equal(K3, build_influence_matrix(r2, **base))


def test_lru_memory_bound(fresh_cache):
    grids = [uniform_grid(1e-3 * (1 + i), 60).r for i in range(4)]
    one = 61 * 61 * 8 + 61 * 8  # matrix + stored grid
    ec.set_cache_limit(int(2.5 * one))
    for r in grids:
        ec.cached_influence_matrix(r, model="half_space", youngs_modulus=1e6, poisson_ratio=0.5)
    info = ec.cache_info()
    assert info.entries == 2 and info.bytes <= info.max_bytes
    # the two most recent grids stay; the oldest is rebuilt
    ec.cached_influence_matrix(grids[-1], model="half_space", youngs_modulus=1e6,
                               poisson_ratio=0.5)
    assert ec.cache_info().hits == 1
    ec.cached_influence_matrix(grids[0], model="half_space", youngs_modulus=1e6,
                               poisson_ratio=0.5)
    assert ec.cache_info().misses == 5


@pytest.mark.parametrize("coating", [
    dict(model="layered", thickness=54e-6),
    dict(model="layered", thickness=1e-6),  # thin-layer operator (r_max/delta ~ 1900)
    dict(model="half_space"),
    dict(model="rigid"),
])
def test_elastic_matrix_for_cached_equals_uncached(fresh_cache, coating):
    s = dc.replace(BASE, coating=dc.replace(BASE.coating, **coating),
                   numerics=dc.replace(BASE.numerics, radial_nodes=60))
    g = default_grid(s)
    ec.set_cache_limit(0)
    uncached = elastic_matrix_for(s, g)
    ec.set_cache_limit(2**28)
    for _ in range(2):  # cold, then warm
        assert np.array_equal(elastic_matrix_for(s, g), uncached)


# ------------------------------------------------------------------ rigid scalar shortcut
def scenario(*, model="rigid", E=1.05e6, hs=35e-9, k=165.3, end=120.0, stop=None):
    s = BASE
    return dc.replace(
        s, coating=dc.replace(s.coating, model=model, youngs_modulus=E),
        fluid=dc.replace(s.fluid, shifted_plane=hs),
        apparatus=dc.replace(s.apparatus, spring_constant=k),
        protocol=dc.replace(s.protocol, end_time=end, motor_stop_time=stop,
                            profile_times=(20.0,)),
        # time error of the full run ~1e-15 m << the O(dr^2) difference (~1e-11 m); the
        # finite-volume model on the classic 200-node grid that rigid_shortcut_error_terms
        # measures its bound on (explicit radial_nodes)
        numerics=dc.replace(s.numerics, rtol=1e-10, atol=1e-16, radial_nodes=200))


def common(a, b, name):
    t, ia, ib = np.intersect1d(a.time, b.time, return_indices=True)
    return t, getattr(a, name)[ia], getattr(b, name)[ib]


@pytest.mark.parametrize("kw", [dict(hs=35e-9), dict(hs=0.0, stop=50.0)],
                         ids=["hs35_to_contact", "hs0_constant_force"])
def test_rigid_shortcut_matches_full_rigid_model_within_its_bound(kw):
    s = scenario(**kw)
    full = simulate(s, shortcuts=False)  # the N-node finite-volume model
    short = simulate_rigid_scalar(s)
    terms = rigid_shortcut_error_terms(s)
    t, hs_, hf = common(short, full, "central_gap")
    assert t.size > 100
    diff = float(np.max(np.abs(hs_ - hf)))
    assert diff <= terms["bound"]
    # the bound is the computed first-order FV perturbation (x SAFETY): measured
    # diff / (bound / SAFETY) = 0.9999 (hs = 35 nm) and 0.9989 (hs = 0, stop) -- so the
    # estimate is sharp, not merely an upper bound; [0.8, 1.2] fails if either drifts
    assert 0.8 < diff / (terms["bound"] / SAFETY) < 1.2
    # the O(dr^2) film-factor difference on the default 200-node grid: 6.7e-5 relative
    # at D = 0 (hs = 35 nm), i.e. the ~5e-5 of the FV second-order error
    if kw["hs"] > 0:
        assert 3e-5 < terms["fv_relative_drag"] < 1e-4
        # both stop at contact (D = 0 in finite time with a shifted plane), within the
        # O(dr^2) shift: measured 0.43 ms
        assert abs(short.contact.time - full.contact.time) < 5e-3
    _, fs, ff = common(short, full, "hydrodynamic_force")
    assert np.allclose(fs, ff, rtol=0, atol=s.apparatus.spring_constant * terms["bound"])
    assert short.stats["wall_time"] < full.stats["wall_time"]


def test_fv_film_factor_error_is_second_order():
    # the shortcut's reference quantity: g_FV/g - 1 on the default grid must fall as N^-2
    e = [rigid_shortcut_error_terms(dc.replace(
        scenario(end=40.0), numerics=dc.replace(BASE.numerics, radial_nodes=n)))
        ["fv_relative_drag"] for n in (101, 201, 401)]
    orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
    assert np.all((orders > 1.8) & (orders < 2.2)), orders


def test_prescribed_motion_is_exact():
    # k = inf: D = h0 - V t exactly in both; the force differs by g_FV/g - 1 only
    s = scenario(k=math.inf, end=30.0)
    full, short = simulate(s, shortcuts=False), simulate_rigid_scalar(s)
    _, a, b = common(short, full, "central_gap")
    assert np.allclose(a, b, rtol=1e-14, atol=1e-20)
    terms = rigid_shortcut_error_terms(s)
    _, fs, ff = common(short, full, "hydrodynamic_force")
    rel = np.abs(ff[1:] / fs[1:] - 1.0)
    assert np.max(rel) <= 1.05 * terms["fv_relative_drag"]


def test_stiff_soft_coating_is_within_the_elastic_bound():
    # half-space E = 1 GPa (kappa ~ 1e-5): the full elastic run differs from the rigid
    # shortcut by the neglected deformation. Measured 1.2 nm vs bound 7.5 nm (half-space
    # first-order estimate x SAFETY; the ratio 0.33 shows the estimate is not vacuous).
    s = scenario(model="half_space", E=1e9)
    full, short = simulate(s, shortcuts=False), simulate_rigid_scalar(s)
    bound = rigid_shortcut_error_bound(s)
    _, a, b = common(short, full, "central_gap")
    diff = float(np.max(np.abs(a - b)))
    assert diff <= bound
    assert diff > 0.1 * bound
    terms = rigid_shortcut_error_terms(s)
    assert terms["elastic"] > 100 * terms["discretization"]


# ------------------------------------------------------------------ automatic rigid shortcut
def _stiff(model, E, thickness, accuracy):
    return dc.replace(BASE, coating=dc.replace(BASE.coating, model=model, youngs_modulus=E,
                                               thickness=thickness),
                      numerics=dc.replace(BASE.numerics, accuracy=accuracy))


#: the full model on 801 nodes at rtol 1e-9: its own error ~0.001 nm (401 vs 201 nodes differ
#: by 0.0096 nm in h(0)), below the shortcut's errors (0.006-0.012 nm) that it measures
def _reference(s):
    return simulate(dc.replace(s, numerics=dc.replace(s.numerics, radial_nodes=801, rtol=1e-9,
                                                      atol=1e-16)),
                    shortcuts=False, error_estimate=False)


@pytest.mark.parametrize(("model", "E", "thickness", "accuracy"), [
    ("layered", 7e10, 54e-6, 0.05e-9),   # a glass-stiff coating
    ("half_space", 2e11, None, 0.05e-9),
    ("layered", 1e10, 10e-6, 0.05e-9),   # a thin stiff film
], ids=["layered_70GPa", "half_space_200GPa", "thin_layer_10GPa"])
def test_stiff_coating_takes_the_rigid_shortcut_with_an_honest_estimate(model, E, thickness,
                                                                         accuracy):
    """Under an accuracy target that would need a large grid (>= RIGID_MIN_NODES) a coating
    whose deformation is below the target runs as the rigid ODE: its estimate is the larger of
    the first-order bound (x SAFETY, scaled by the pilot's layer stiffening) and SAFETY x the
    measured model difference. Measured: estimate / error 4.1, 6.1, 3.5 (h(0), against the
    801-node full model)."""
    s = _stiff(model, E, thickness, accuracy)
    res = simulate(s)
    est = res.error_estimate
    assert est.method == "rigid_first_order" and est.met
    assert res.stats["shortcut"] == "effectively_rigid"
    ref = _reference(s)
    t, a, b = common(res, ref, "central_gap")
    assert t.size > 100
    measured = float(np.max(np.abs(a - b)))
    assert measured <= 1.5 * est.central_gap
    assert est.central_gap <= 10 * measured
    _, fa, fb = common(res, ref, "hydrodynamic_force")
    assert float(np.max(np.abs(fa - fb))) / float(np.max(np.abs(fb))) <= 1.5 * est.force


def test_rigid_shortcut_is_not_taken_where_its_bound_exceeds_the_accuracy():
    # the half-space at 70 GPa: bound 0.107 nm, so at 0.1 nm the full model runs
    res = simulate(_stiff("half_space", 7e10, None, 0.1e-9))
    assert res.error_estimate.method == "richardson" and "shortcut" not in res.stats
    # nor where the full model is cheaper than the shortcut (219 planned nodes < 300): the
    # 70 GPa layer at 0.1 nm, whose bound (0.049 nm) would allow it
    from drainage_model.solver.simulation import RIGID_MIN_NODES

    res = simulate(_stiff("layered", 7e10, 54e-6, 0.1e-9))
    assert res.error_estimate.method == "richardson"
    assert res.stats["radial_nodes"] < RIGID_MIN_NODES
    # the default soft coating: the pilot's deformation (~100 nm) screens it out at once
    assert simulate(BASE).error_estimate.method == "richardson"
    # explicit numerics, or shortcuts=False: never
    s = _stiff("layered", 7e10, 54e-6, 0.1e-9)
    assert simulate(s, shortcuts=False).error_estimate.method == "richardson"


# ------------------------------------------------------------------ programs in the rigid ODE
def _rigid_program(tmp_path, protocol_toml):
    from drainage_model.scenario.toml_io import load_scenario

    path = tmp_path / "s.toml"
    path.write_text('[coating]\nmodel = "rigid"\n[protocol]\n' + protocol_toml)
    return load_scenario(path)


@pytest.mark.parametrize("protocol", [
    'end_time = "60 s"\nsegments = [{velocity = "62 nm/s", duration = "20 s"}, '
    '{hold = "20 s"}, {velocity = "-62 nm/s", duration = "20 s"}]\n',
    'end_time = "30 s"\noscillation = {amplitude = "20 nm", frequency = "0.5 Hz"}\n',
    'end_time = "40 s"\ntrajectory = "motor.csv"\n',
], ids=["segments", "oscillation", "trajectory"])
def test_rigid_shortcut_follows_the_motor_program(tmp_path, protocol):
    """The rigid wall's scalar ODE drives the spring with the scenario's motor program (it
    used to take drive_velocity only: an approach-hold-retract program ran as a plain
    approach to contact). Against the full rigid model on 401 nodes: the O(dr^2) film-factor
    difference only (measured <= 2e-11 m)."""
    (tmp_path / "motor.csv").write_text("time [s],position [nm]\n0,0\n10,800\n25,600\n40,1400\n")
    s = _rigid_program(tmp_path, protocol)
    short = simulate(s)
    assert short.error_estimate.method == "exact_rigid_ode"
    full = simulate(dc.replace(s, numerics=dc.replace(s.numerics, radial_nodes=401, rtol=1e-10,
                                                      atol=1e-16)), shortcuts=False)
    t, a, b = common(short, full, "central_gap")
    assert t.size >= 30 and short.contact is None and full.contact is None
    assert float(np.max(np.abs(a - b))) < 5e-11
    _, xa, xb = common(short, full, "motor_position")
    np.testing.assert_allclose(xa, xb, rtol=0, atol=1e-18)


def test_prescribed_rigid_program_finds_its_contact(tmp_path):
    """k = inf with segments: D = h0 - X(t) exactly; contact where X reaches h0 (here in the
    second segment, after a hold), not where drive_velocity would put it."""
    s = _rigid_program(tmp_path, 'end_time = "100 s"\nsegments = [{velocity = "100 nm/s", '
                                 'duration = "10 s"}, {hold = "5 s"}, {velocity = "20 nm/s", '
                                 'duration = "90 s"}]\n[fluid]\nshifted_plane = "35 nm"\n')
    s = dc.replace(s, apparatus=dc.replace(s.apparatus, spring_constant=math.inf))
    res = simulate(s)
    # X = 1000 nm at 10 s, then 20 nm/s from 15 s: X = h0 = 1974 nm at 15 + 974/20 = 63.7 s
    assert res.contact is not None
    assert res.contact.time == pytest.approx(15.0 + 974.0 / 20.0, rel=1e-12)


def test_stiff_coating_under_prescribed_motion_starts_stress_free(monkeypatch):
    """k = inf: the rigid film has its pressure from t = 0, the coating starts stress-free;
    the shortcut reports the coating's F(0) = 0 (it reported the rigid film's pressure, 7 %
    of the largest force) and agrees after that within its estimate. (Prescribed motion
    plans 41 nodes, where the full model is cheaper than the shortcut: the cost rule is
    lifted here to test the start.)"""
    from drainage_model.solver import simulation

    monkeypatch.setattr(simulation, "RIGID_MIN_NODES", 0)
    s = _stiff("half_space", 2e11, None, 0.05e-9)
    s = dc.replace(s, apparatus=dc.replace(s.apparatus, spring_constant=math.inf),
                   protocol=dc.replace(s.protocol, end_time=30.0, profile_times=(0.0, 10.0)))
    res = simulate(s)
    assert res.error_estimate.method == "rigid_first_order"
    assert res.time[0] == 0.0 and res.hydrodynamic_force[0] == 0.0
    assert not res.profiles[0].pressure.any() and res.profiles[1].pressure.max() > 0
    ref = _reference(s)
    _, fa, fb = common(res, ref, "hydrodynamic_force")
    assert float(np.max(np.abs(fa - fb))) / float(np.max(np.abs(fb))) <= 1.5 * \
        res.error_estimate.force


def test_shortcut_results_keep_their_gaps_on_request():
    """keep_gaps=True holds for the shortcuts too (it raised KeyError on their results): the
    rigid profile D + r^2/2R at every output time on the profiles' grid."""
    rigid = dc.replace(BASE, coating=dc.replace(BASE.coating, model="rigid"),
                       protocol=dc.replace(BASE.protocol, end_time=30.0, profile_times=()))
    for s in (rigid, _stiff("half_space", 2e11, None, 0.05e-9)):
        res = simulate(s, keep_gaps=True)
        assert res.error_estimate.method in ("exact_rigid_ode", "rigid_first_order")
        gaps, r = res.extra["gaps"], res.extra["gap_r"]
        np.testing.assert_array_equal(res.extra["gap_times"], res.time)
        assert gaps.shape == (res.time.size, r.size)
        np.testing.assert_array_equal(gaps[:, 0], res.central_gap)
        np.testing.assert_allclose(gaps[-1], res.central_gap[-1] + r**2 / (2 * 19.1e-3),
                                   rtol=1e-15)
