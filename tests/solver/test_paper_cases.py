"""The paper's cases: an independent converged reference (Fig. 4a) and the qualitative results.

Reference: tests/data/fig4a_noslip_reference.npz (copied from shared/reference), an independent
solver of the same model (p = 0 at r_max = 0.1 R, layered X kernel, spring eq. 6), Radau IIA
at rtol 1e-8 on 800 panels, Richardson-extrapolated; its own error: h(0) <= 0.008 nm,
h_min <= 0.03 nm, F <= 6e-6 relative.
"""

from __future__ import annotations

import dataclasses as dc
import json
from pathlib import Path

import numpy as np
import pytest

from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.simulation import simulate

DATA = Path(__file__).parents[1] / "data" / "fig4a_noslip_reference.npz"


def fig4a(nodes=200, rtol=1e-6, hs=0.0, model="layered", profile_times=(95.2,), end=150.0):
    s = Scenario.default()
    return dc.replace(
        s, name="fig4a",
        geometry=dc.replace(s.geometry, sphere_radius=0.0155),
        coating=dc.replace(s.coating, model=model, thickness=147e-6, youngs_modulus=1.05e6,
                           poisson_ratio=0.5),
        fluid=dc.replace(s.fluid, shifted_plane=hs),
        apparatus=dc.replace(s.apparatus, initial_gap=2558e-9),
        protocol=dc.replace(s.protocol, drive_velocity=52e-9, end_time=end,
                            profile_times=profile_times),
        numerics=dc.replace(s.numerics, radial_nodes=nodes, rtol=rtol))


def fig4b(model="layered", hs=35e-9, profile_times=(71.2,), nodes=200, end=120.0):
    s = Scenario.default()
    return dc.replace(
        s, coating=dc.replace(s.coating, model=model),
        fluid=dc.replace(s.fluid, shifted_plane=hs),
        protocol=dc.replace(s.protocol, profile_times=profile_times, end_time=end),
        numerics=dc.replace(s.numerics, radial_nodes=nodes))


@pytest.fixture(scope="module")
def reference():
    z = np.load(DATA)
    meta = json.loads(str(z["meta"]))
    assert meta["params"]["R"] == 0.0155
    return z


@pytest.fixture(scope="module")
def fig4a_fine():
    return simulate(fig4a(nodes=400, rtol=1e-8))


def on_grid(ref, res, key):
    t = ref["t"]
    sel = np.isin(t, res.time)
    sel_res = np.isin(res.time, t)
    return ref[key][sel], sel_res


def test_fig4a_matches_independent_reference(reference, fig4a_fine):
    res = fig4a_fine
    h_ref, sel = on_grid(reference, res, "h_center_rich")
    F_ref, _ = on_grid(reference, res, "F_rich")
    hmin_ref, _ = on_grid(reference, res, "h_min_rich")
    err_h = np.max(np.abs(res.central_gap[sel] - h_ref))
    err_F = np.max(np.abs(res.hydrodynamic_force[sel] - F_ref)) / np.max(F_ref)
    err_hmin = np.max(np.abs(res.minimum_gap[sel] - hmin_ref))
    # 400 nodes, rtol 1e-8, second order in space: measured 0.0163 nm, 0.068 nm and 6.1e-6
    # (0.063, 0.27 nm, 2.5e-5 at 200 nodes; 0.0045, 0.017 nm, 1.5e-6 at 800: order ~1.9);
    # bounds = 3x the measured 400-node discretisation error, well above the reference's own
    # error (0.008 nm, 0.03 nm, 6e-6).
    assert err_h < 0.05e-9, err_h
    assert err_hmin < 0.2e-9, err_hmin
    assert err_F < 2e-5, err_F


def test_fig4a_default_grid_error(reference):
    res = simulate(fig4a())
    h_ref, sel = on_grid(reference, res, "h_center_rich")
    err = np.max(np.abs(res.central_gap[sel] - h_ref))
    # the default (200 nodes, rtol 1e-6) run: measured 0.063 nm; bound 2x
    assert err < 0.13e-9, err


def test_fig4a_profile_at_95s(reference, fig4a_fine):
    prof = fig4a_fine.profiles[0]
    assert prof.time == 95.2
    i = list(reference["profile_t"]).index(95.2)
    h_ref = np.interp(prof.r, reference["r"], reference["h_prof"][i])
    assert np.max(np.abs(prof.gap - h_ref)[prof.r < 400e-6]) < 0.1e-9
    # a simple dimple (T = 0.8): centre is a local maximum, one rim minimum near 82 um
    assert prof.shape_class == "dimple"
    assert prof.dimple_radii[0] == pytest.approx(82.14e-6, abs=5e-6)


def test_fig4b_layered_forms_wimple():
    # T = 0.28 (delta = 54 um): the paper observes a wimple from 65 s in the experiment
    times = tuple(np.arange(40.0, 120.01, 1.0))
    res = simulate(fig4b(profile_times=times))
    shapes = [p.shape_class for p in res.profiles]
    assert "wimple" in shapes
    onset = next(p.time for p in res.profiles if p.shape_class == "wimple")
    assert 40.0 < onset < 120.0
    assert shapes[-1] == "wimple"
    prof = res.profiles[-1]
    assert len(prof.dimple_radii) >= 1


def test_half_space_gives_single_dimple_fig4b():
    # "The theory for half-space predicts a single dimple at the center" (Fig. 5b). In our
    # converged model the half-space dimple appears at ~71.5 s (depth > 1 pm), the layered wimple
    # at ~82 s; before that both profiles are convex.
    res = simulate(fig4b(model="half_space", profile_times=(60.0, 90.0, 120.0)))
    assert [p.shape_class for p in res.profiles] == ["convex", "dimple", "dimple"]
    assert all(len(p.dimple_radii) == 1 for p in res.profiles[1:])


def test_morphology_barely_changes_with_shifted_plane():
    # Fig. 5 / S4: profiles with hs = 0 and 35 nm differ mainly by a shift
    a = simulate(fig4b(hs=0.0)).profiles[0]
    b = simulate(fig4b(hs=35e-9)).profiles[0]
    d = a.gap - b.gap
    inner = a.r < 200e-6
    shift = np.mean(d[inner])
    assert shift > 0  # no slip traps more fluid
    assert np.max(np.abs(d[inner] - shift)) < 0.25 * shift


def test_rigid_and_half_space_bracket_layered():
    # Fig. 4: at every time the layered (no-slip) central gap lies between rigid and half-space
    runs = {m: simulate(fig4b(model=m, hs=0.0, profile_times=())) for m in
            ("rigid", "layered", "half_space")}
    n = min(r.time.size for r in runs.values())  # the rigid film closes first (contact)
    t = runs["layered"].time[:n]
    late = t > 20.0
    lo, mid, hi = (runs[m].central_gap[:n][late] for m in ("rigid", "layered", "half_space"))
    assert np.all(lo < mid) and np.all(mid < hi)


def test_fig4a_grid_convergence_order(reference):
    # against the reference (accurate to 0.008 nm): measured 0.063 / 0.0163 nm -> order 1.95
    errs = []
    for n in (200, 400):
        res = simulate(fig4a(nodes=n, rtol=1e-8, profile_times=()))
        h_ref, sel = on_grid(reference, res, "h_center_rich")
        errs.append(np.max(np.abs(res.central_gap[sel] - h_ref)))
    order = np.log2(errs[0] / errs[1])
    assert 1.7 < order < 2.3, (errs, order)


def test_time_error_is_proportional_to_rtol():
    # Adaptive variable-order NDF: at a fixed grid the global error of h(0) relative to a
    # rtol = 1e-11 run scales like rtol (measured 2.8e-4, 2.4e-5, 2.9e-6, 3.5e-7 relative at
    # rtol 1e-4..1e-7: slope 0.97 per decade, error <= 3 rtol), while the steps grow slowly
    # (71 -> 190): the effective order is high.
    def run(rtol):
        s = fig4b(nodes=100, profile_times=())
        return simulate(dc.replace(s, numerics=dc.replace(s.numerics, rtol=rtol, atol=1e-16)))

    ref = run(1e-11).central_gap
    rtols = np.array([1e-4, 1e-5, 1e-6, 1e-7])
    errs = np.array([np.max(np.abs(run(r).central_gap / ref - 1)) for r in rtols])
    slope = np.polyfit(np.log10(rtols), np.log10(errs), 1)[0]
    assert 0.8 < slope < 1.2, (errs, slope)
    assert np.all(errs < 10 * rtols), errs
