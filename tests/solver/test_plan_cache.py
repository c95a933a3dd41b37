"""Cache of the accuracy-driven numerics plan: the pilot pair once per scenario.

* a plan from memory or from disk is the plan a recomputation gives, bit for bit, and so are
  the runs made with it (and the FMU-style solver rebuilt from the scenario);
* the key separates what changes a plan (any parameter, a trajectory file's bytes) and not
  the scenario's name;
* a damaged or foreign file is ignored and overwritten, ``DRAINAGE_CACHE_DIR=off`` writes
  nothing, concurrent writers leave a valid entry.
"""

from __future__ import annotations

import dataclasses as dc
import threading
from types import SimpleNamespace

import numpy as np
import pytest

from drainage_model.scenario.parameters import Protocol, Scenario
from drainage_model.solver import plan_cache as pc
from drainage_model.solver.numerics_plan import plan_numerics
from drainage_model.solver.simulation import simulate
from drainage_model.solver.stepper import DrainageSolver

BASE = dc.replace(Scenario.default(), protocol=dc.replace(Scenario.default().protocol,
                                                          end_time=60.0, profile_times=()))
S = dc.replace(BASE, numerics=dc.replace(BASE.numerics, accuracy=0.5e-9))


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("DRAINAGE_CACHE_DIR", str(tmp_path / "cache"))
    pc.clear_memory()
    yield tmp_path / "cache" / "plans"
    pc.clear_memory()


def _same_plan(a, b) -> None:
    assert a.grid.r.tobytes() == b.grid.r.tobytes()
    assert a.companion.r.tobytes() == b.companion.r.tobytes()
    for name in ("rtol", "companion_rtol", "origin", "zone_radius", "predicted_error",
                 "pilot_deformation"):
        assert getattr(a, name) == getattr(b, name), name


def _fresh(scenario):
    """The plan computed by the pilot pair (no cache at all)."""
    from drainage_model.solver.numerics_plan import _pilot_plan

    return _pilot_plan(scenario, DrainageSolver, 0.0)


def test_memory_and_disk_hits_are_the_computed_plan_bit_for_bit(cache):
    computed = _fresh(S)
    first = plan_numerics(S, DrainageSolver)  # computes and stores
    _same_plan(first, computed)
    assert len(list(cache.glob("*.npz"))) == 1
    memory = plan_numerics(S, DrainageSolver)
    _same_plan(memory, computed)
    pc.clear_memory()
    disk = plan_numerics(S, DrainageSolver)
    _same_plan(disk, computed)
    assert disk.pilot_wall_time < first.pilot_wall_time


def test_runs_with_a_cached_plan_are_bit_identical(cache):
    a = simulate(S)
    pc.clear_memory()
    b = simulate(S)  # from disk
    c = simulate(S)  # from memory
    for r in (b, c):
        np.testing.assert_array_equal(r.central_gap, a.central_gap)
        np.testing.assert_array_equal(r.hydrodynamic_force, a.hydrodynamic_force)
        assert r.error_estimate == a.error_estimate
        assert r.stats["steps"] == a.stats["steps"]
    # a solver rebuilt from the scenario (what an FMU instance does) gets the same plan
    _same_plan(DrainageSolver.planned(S).plan, _fresh(S))


def test_key_follows_the_parameters_and_the_trajectory_bytes_not_the_name(cache, tmp_path):
    k = pc.plan_key(S)
    assert k is not None and pc.plan_key(dc.replace(S, name="another name")) == k
    tighter = dc.replace(S, numerics=dc.replace(S.numerics, accuracy=0.4e-9))
    deeper = dc.replace(S, numerics=dc.replace(S.numerics, contact_zone_depth=600e-9))
    stiffer = dc.replace(S, coating=dc.replace(S.coating, youngs_modulus=1.06e6))
    assert len({k, pc.plan_key(tighter), pc.plan_key(deeper), pc.plan_key(stiffer)}) == 4
    motor = tmp_path / "motor.csv"
    motor.write_text("time [s],position [nm]\n0,0\n60,3000\n")
    traj = dc.replace(S, protocol=Protocol(trajectory=str(motor), end_time=60.0))
    k1 = pc.plan_key(traj)
    motor.write_text("time [s],position [nm]\n0,0\n60,3100\n")
    assert pc.plan_key(traj) != k1
    motor.unlink()
    assert pc.plan_key(traj) is None  # unreadable: not cached (the run reports the file)


@pytest.mark.parametrize("damage", ["truncate", "garbage", "foreign_key", "nan_grid"])
def test_a_damaged_entry_is_ignored_and_overwritten(cache, damage):
    computed = plan_numerics(S, DrainageSolver)
    (path,) = cache.glob("*.npz")
    if damage == "truncate":
        path.write_bytes(path.read_bytes()[:100])
    elif damage == "garbage":
        path.write_bytes(b"not a zip file at all")
    else:
        with np.load(path, allow_pickle=False) as z:
            members = {k: z[k] for k in z.files}
        if damage == "foreign_key":
            members["key"] = np.array(str(members["key"]) + "x")
        else:
            members["grid"] = members["grid"].copy()
            members["grid"][3] = np.nan
        with open(path, "wb") as f:
            np.savez(f, **members)
    pc.clear_memory()
    assert pc.load_plan(pc.plan_key(S)) is None
    again = plan_numerics(S, DrainageSolver)  # recomputed and rewritten
    _same_plan(again, computed)
    pc.clear_memory()
    _same_plan(SimpleNamespace(**pc.load_plan(pc.plan_key(S))), computed)


def test_cache_off_writes_nothing_and_concurrent_writers_leave_a_valid_entry(
        cache, monkeypatch, tmp_path):
    monkeypatch.setenv("DRAINAGE_CACHE_DIR", "off")
    plan = plan_numerics(S, DrainageSolver)
    assert not (tmp_path / "cache").exists()
    monkeypatch.setenv("DRAINAGE_CACHE_DIR", str(tmp_path / "cache"))
    key = pc.plan_key(S)
    ok = []
    threads = [threading.Thread(target=lambda: ok.append(pc.store_plan(key, plan)))
               for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert ok == [True] * 8
    assert [p.name for p in cache.iterdir()] == [p.name for p in cache.glob("*.npz")]  # no tmp
    pc.clear_memory()
    _same_plan(SimpleNamespace(**pc.load_plan(key)), plan)


def test_explicit_numerics_are_not_cached(cache):
    s = dc.replace(S, numerics=dc.replace(S.numerics, radial_nodes=80))
    assert plan_numerics(s, DrainageSolver).origin == "explicit"
    assert not cache.exists()


def test_the_output_interval_and_profile_times_share_one_plan(cache):
    """The pilot pair runs on its own output times without profiles, so the plan does not
    depend on the user's outputs: a scenario that differs only in them is a cache hit (the
    same plan bit for bit, one file), and it is the plan it would compute."""
    first = plan_numerics(S, DrainageSolver)
    other = dc.replace(S, protocol=dc.replace(S.protocol, output_interval=30.0,
                                              profile_times=(12.5,)))
    hit = plan_numerics(other, DrainageSolver)
    _same_plan(hit, first)
    _same_plan(_fresh(other), first)
    assert len(list(cache.glob("*.npz"))) == 1
