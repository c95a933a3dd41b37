"""Shortcuts that let a scene pay only for what it needs (issue 5).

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
