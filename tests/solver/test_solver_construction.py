"""The stepping solver's constructor builds and runs nothing; the plan (and its pilots) is a
step of its own (:meth:`DrainageSolver.planned`), which gives the plan the pilot pair
computes and a solver that steps bit for bit like one built on that plan's numbers."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from drainage_model.scenario.parameters import Scenario
from drainage_model.solver import numerics_plan, plan_cache, stepper
from drainage_model.solver.ndf_integrator import NDFIntegrator
from drainage_model.solver.numerics_plan import NumericsPlan, _pilot_plan, plan_numerics
from drainage_model.solver.stepper import DrainageSolver, default_grid

BASE = dc.replace(Scenario.default(), protocol=dc.replace(Scenario.default().protocol,
                                                          end_time=60.0, profile_times=()))
#: accuracy-driven (automatic radial_nodes): its grid needs the pilot pair
AUTO = dc.replace(BASE, numerics=dc.replace(BASE.numerics, accuracy=0.5e-9))
#: explicit radial_nodes: the grid follows from the scenario alone
EXPLICIT = dc.replace(BASE, numerics=dc.replace(BASE.numerics, radial_nodes=60, rtol=1e-6))


@pytest.fixture
def no_cache(monkeypatch):
    """No plan from disk, none kept in memory from an earlier test."""
    monkeypatch.setenv("DRAINAGE_CACHE_DIR", "off")
    plan_cache.clear_memory()
    yield
    plan_cache.clear_memory()


def _forbid_simulation(monkeypatch) -> None:
    """Any pilot, protocol run or integrator step raises."""
    def refuse(*args, **kwargs):
        raise AssertionError("the constructor ran a simulation")

    monkeypatch.setattr(stepper, "plan_numerics", refuse)
    monkeypatch.setattr(numerics_plan, "run_protocol", refuse)
    monkeypatch.setattr(numerics_plan, "_pilot_plan", refuse)
    monkeypatch.setattr(NDFIntegrator, "step", refuse)


def test_constructing_a_solver_runs_no_simulation(monkeypatch, no_cache):
    plan = plan_numerics(AUTO, DrainageSolver)  # the pilots run here, before the solvers
    _forbid_simulation(monkeypatch)
    on_plan = DrainageSolver(AUTO, plan)
    assert on_plan.plan is plan and on_plan.grid is plan.grid
    assert (on_plan.rtol, on_plan.max_step) == (plan.rtol, plan.max_step)
    grid = default_grid(AUTO)
    own = DrainageSolver(AUTO, grid=grid, rtol=1e-6)
    assert own.plan is None and own.grid is grid and own.rtol == 1e-6
    explicit = DrainageSolver(EXPLICIT)
    assert explicit.plan.origin == "explicit" and explicit.grid.n_nodes == 60
    assert explicit.rtol == 1e-6 and explicit.max_step == np.inf


def test_an_automatic_grid_without_a_plan_is_refused_with_the_factory_named(monkeypatch):
    _forbid_simulation(monkeypatch)
    with pytest.raises(ValueError, match=r"numerics\.radial_nodes = None .*"
                                         r"DrainageSolver\.planned\(scenario\)"):
        DrainageSolver(AUTO)


@pytest.mark.parametrize(("kwargs", "error", "fragment"), [
    ({"grid": "grid"}, ValueError, "grid given with a plan"),
    ({"rtol": 1e-6, "max_step": 1.0}, ValueError, "rtol, max_step given with a plan"),
])
def test_a_plan_excludes_grid_rtol_and_max_step(kwargs, error, fragment):
    plan = numerics_plan.explicit_plan(EXPLICIT)
    kwargs = {k: plan.grid if v == "grid" else v for k, v in kwargs.items()}
    with pytest.raises(error, match=fragment):
        DrainageSolver(EXPLICIT, plan, **kwargs)


def test_rtol_without_a_grid_and_a_foreign_plan_are_refused():
    with pytest.raises(ValueError, match="rtol and max_step go with an explicit grid"):
        DrainageSolver(EXPLICIT, rtol=1e-6)
    with pytest.raises(TypeError, match="plan = 'fine' is invalid: must be a NumericsPlan"):
        DrainageSolver(EXPLICIT, "fine")


def test_the_factory_plans_as_the_pilot_pair_and_steps_like_its_numbers(no_cache):
    """``planned`` gives the plan the pilot pair computes, bit for bit, and a solver that
    integrates exactly like one built on the plan's grid, rtol and max_step."""
    fresh = _pilot_plan(AUTO, DrainageSolver, 0.0)
    sol = DrainageSolver.planned(AUTO)
    assert isinstance(sol.plan, NumericsPlan) and sol.plan.origin == "accuracy"
    assert sol.plan.grid.r.tobytes() == fresh.grid.r.tobytes()
    assert sol.plan.companion.r.tobytes() == fresh.companion.r.tobytes()
    for name in ("rtol", "companion_rtol", "zone_radius", "predicted_error",
                 "pilot_deformation", "max_step", "pilot_steps", "pilot_lu_share"):
        assert getattr(sol.plan, name) == getattr(fresh, name), name
    by_hand = DrainageSolver(AUTO, grid=fresh.grid, rtol=fresh.rtol, max_step=fresh.max_step)
    for s in (sol, by_hand):
        s.advance_to(30.0)
    np.testing.assert_array_equal(sol.state_vector, by_hand.state_vector)
    assert sol.stats == by_hand.stats
    explicit = DrainageSolver.planned(EXPLICIT)
    assert explicit.plan.origin == "explicit"
    assert explicit.grid.r.tobytes() == DrainageSolver(EXPLICIT).grid.r.tobytes()


def test_the_factory_reuses_a_cached_plan_without_pilots(monkeypatch, no_cache):
    """The pilots belong to the plan: a second ``planned`` of one scenario in a process runs
    none (the in-process level of the cache), and gets the same grid."""
    first = DrainageSolver.planned(AUTO)
    runs = []
    real = numerics_plan.run_protocol
    monkeypatch.setattr(numerics_plan, "run_protocol",
                        lambda *a, **k: runs.append(1) or real(*a, **k))
    again = DrainageSolver.planned(AUTO)
    assert runs == []
    assert again.grid.r.tobytes() == first.grid.r.tobytes() and again.rtol == first.rtol
