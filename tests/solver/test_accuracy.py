"""Accuracy on request: every run estimates its own error and meets the target.

The estimate (Richardson against the nested companion grid + the time-tolerance bound, see
drainage_model/solver/error_estimate.py) is checked against the *measured* error: the
difference to a reference that is itself Richardson-extrapolated from runs on the same grid
map with 2x and 4x the panels at rtol 1e-10 (its own error is ~1/16 of the run's). Honesty, as
the issue states it: measured <= 1.5 x estimate, and estimate <= 10 x measured where the
measured error exceeds 1e-3 nm.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from drainage_model.physics.radial_grid import refined_grid
from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.error_estimate import ZONE_DEPTH
from drainage_model.solver.numerics_plan import (
    plan_numerics,
    refined_plan,
    rtol_for,
)
from drainage_model.solver.protocol_run import run_protocol
from drainage_model.solver.simulation import simulate
from drainage_model.solver.stepper import DrainageSolver

# Fig. 4b to 90 s: the rim has formed (dimple from ~72 s, wimple from ~82 s)
BASE = Scenario.default()
CASE = dc.replace(BASE, protocol=dc.replace(BASE.protocol, end_time=90.0, output_interval=1.0,
                                            profile_times=(85.0,)))


def with_accuracy(s: Scenario, accuracy: float) -> Scenario:
    return s.replace({"numerics.accuracy": accuracy})


def _gaps(s, grid, rtol):
    sol = DrainageSolver(s, grid=grid, rtol=rtol)
    res = run_protocol(s, sol, wall0=0.0, setup_time=0.0, keep_gaps=True)
    return res.extra["gap_times"], res.extra["gaps"], res


@pytest.fixture(scope="module")
def runs():
    """Runs at two accuracies and the reference on their grid map."""
    out = {}
    for acc in (0.4e-9, 0.15e-9):
        s = with_accuracy(CASE, acc)
        out[acc] = (s, simulate(s))
    s = with_accuracy(CASE, 0.15e-9)
    plan = plan_numerics(s, DrainageSolver)
    out["plan"] = plan
    return out


def run_grid(plan, res):
    """The grid the run used: the plan's, refined once per refinement after a miss."""
    grid = plan.grid
    for _ in range(res.stats["accuracy_refinements"]):
        grid = refined_grid(grid)
    assert grid.n_nodes == res.stats["radial_nodes"]
    return grid


def measured_errors(s, grid):
    """Max errors of a run on ``grid`` (central gap, minimum gap, contact-zone profile)
    against the reference on 2x and 4x its panels (the same grid map)."""
    g2 = refined_grid(grid)
    g4 = refined_grid(g2)
    t2, H2, _ = _gaps(s, g2, 1e-10)
    t4, H4, _ = _gaps(s, g4, 1e-10)
    assert np.array_equal(t2, t4)
    ref = H4[:, ::2] + (H4[:, ::2] - H2) / 3.0  # on the 2n grid
    ref = ref[:, ::2]  # on the run's own nodes
    return ref, t2


def check_honest(measured: float, estimate: float, what: str):
    assert measured <= 1.5 * estimate, f"{what}: measured {measured:.3e} > 1.5 x {estimate:.3e}"
    if measured > 1e-12:
        assert estimate <= 10 * measured, f"{what}: estimate {estimate:.3e} > 10 x {measured:.3e}"


@pytest.mark.parametrize("acc", [0.4e-9, 0.15e-9])
def test_estimate_is_honest_and_the_accuracy_is_met(runs, acc):
    s, res = runs[acc]
    est = res.error_estimate
    assert est is not None and est.method == "richardson"
    assert est.met and est.profile <= acc
    # the reference needs the run's own grid map: rebuild it from the plan
    plan = plan_numerics(s, DrainageSolver)
    grid = run_grid(plan, res)
    ref, t_ref = measured_errors(s, grid)
    # the run's nodal gaps at the same times
    _, H, _ = _gaps(s, grid, res.stats["rtol"])
    zone = ref <= ref.min(axis=1, keepdims=True) + ZONE_DEPTH
    err = np.abs(H - ref)
    measured_profile = float(np.max(np.where(zone, err, 0.0)))
    measured_central = float(np.max(err[:, 0]))
    measured_min = float(np.max(np.abs(H.min(axis=1) - ref.min(axis=1))))
    assert measured_profile <= acc  # the target is met in fact, not only by the estimate
    check_honest(measured_profile, est.profile, "profile")
    check_honest(measured_central, est.central_gap, "central gap")
    check_honest(measured_min, est.minimum_gap, "minimum gap")


def test_tighter_accuracy_gives_smaller_error_and_more_nodes(runs):
    (_, loose), (_, tight) = runs[0.4e-9], runs[0.15e-9]
    assert tight.stats["radial_nodes"] > loose.stats["radial_nodes"]
    assert tight.stats["rtol"] < loose.stats["rtol"]
    assert tight.error_estimate.profile < loose.error_estimate.profile


def test_plan_is_deterministic_and_nested(runs):
    plan = runs["plan"]
    again = plan_numerics(with_accuracy(CASE, 0.15e-9), DrainageSolver)
    assert np.array_equal(plan.grid.r, again.grid.r) and plan.rtol == again.rtol
    assert np.array_equal(plan.companion.r, plan.grid.r[::2])
    assert plan.companion_rtol == 4 * plan.rtol
    finer = refined_plan(plan)
    assert finer.grid.n_nodes - 1 == 2 * (plan.grid.n_nodes - 1)
    assert finer.rtol == plan.rtol / 4
    # the run just made is the new companion: every second node, four times the tolerance
    assert finer.companion is plan.grid and finer.companion_rtol == plan.rtol
    assert np.array_equal(finer.grid.r[::2], plan.grid.r)


def test_rtol_of_an_explicit_grid_balances_the_time_share():
    s = dc.replace(CASE, numerics=dc.replace(CASE.numerics, radial_nodes=101, accuracy=1e-10))
    h_thick = s.apparatus.initial_gap + s.fluid.shifted_plane + ZONE_DEPTH
    # 0.3 rtol h_thick = 0.25 accuracy
    assert 0.3 * rtol_for(s) * h_thick == pytest.approx(0.25e-10, rel=1e-12)
    explicit = dc.replace(s, numerics=dc.replace(s.numerics, rtol=3e-7))
    assert rtol_for(explicit) == 3e-7


def test_explicit_numerics_keep_the_classic_grid_and_still_report_an_estimate():
    s = dc.replace(CASE, numerics=dc.replace(CASE.numerics, radial_nodes=81, rtol=1e-5),
                   protocol=dc.replace(CASE.protocol, end_time=40.0, profile_times=()))
    res = simulate(s)
    assert res.stats["radial_nodes"] == 81 and res.stats["grid_origin"] == "explicit"
    assert res.stats["companion_nodes"] == 41 and res.stats["accuracy_refinements"] == 0
    est = res.error_estimate
    assert est is not None and est.profile > 0 and np.isfinite(est.force)


def test_the_estimate_does_not_change_the_result():
    # explicit numerics: never refined, so the companion must leave the run as it is
    s = dc.replace(CASE, protocol=dc.replace(CASE.protocol, end_time=40.0, profile_times=()),
                   numerics=dc.replace(CASE.numerics, radial_nodes=81))
    with_est, without = simulate(s), simulate(s, error_estimate=False)
    assert without.error_estimate is None
    assert np.array_equal(with_est.central_gap, without.central_gap)
    assert np.array_equal(with_est.hydrodynamic_force, without.hydrodynamic_force)


def test_rigid_wall_runs_the_exact_ode_under_an_accuracy_target():
    s = dc.replace(CASE, coating=dc.replace(CASE.coating, model="rigid", thickness=None,
                                            youngs_modulus=None, poisson_ratio=None))
    res = simulate(s)
    assert res.stats["method"] == "rigid_scalar"
    assert res.error_estimate.method == "exact_rigid_ode" and res.error_estimate.met
    forced = simulate(s, shortcuts=False)  # the finite-volume model, with its estimate
    assert forced.error_estimate.method == "richardson"
    # the exact ODE is the reference of the finite-volume run: its estimate is honest
    measured = float(np.max(np.abs(forced.central_gap - res.central_gap)))
    check_honest(measured, forced.error_estimate.central_gap, "rigid central gap")


# --- the estimate's samples do not depend on the output interval -------------------------
# Fig. 4b with a thinner coating and a larger shifted plane: the film closes at ~57 s, before
# the first output time of a 60 s interval. The pilot pair and the companion used to be
# compared at shared output times only (here t = 0, where both runs start from the same
# state): the plan fell to the 41-node pilot grid and the run printed "met" at the atol floor.
CLOSING = dc.replace(
    BASE, coating=dc.replace(BASE.coating, thickness=30e-6),
    fluid=dc.replace(BASE.fluid, shifted_plane=110e-9))


def _with_interval(s: Scenario, interval: float) -> Scenario:
    return dc.replace(s, protocol=dc.replace(s.protocol, output_interval=interval))


@pytest.fixture(scope="module")
def closing_runs():
    return {dt: simulate(_with_interval(CLOSING, dt)) for dt in (60.0, 0.5)}


def test_the_output_interval_alone_does_not_move_the_contact_or_the_plan(closing_runs):
    """The output interval (60 s or 0.5 s) changes neither the plan's grid nor the contact
    time. The fine run's steps do not depend on its output times (dense output), so
    with the same plan the contact time is the same to the last bit in this process."""
    coarse, fine = closing_runs[60.0], closing_runs[0.5]
    assert coarse.contact is not None and fine.contact is not None
    assert coarse.stats["radial_nodes"] == fine.stats["radial_nodes"]
    assert coarse.stats["rtol"] == fine.stats["rtol"]
    assert coarse.contact.time == fine.contact.time


def test_a_film_closing_before_the_first_output_is_still_compared(closing_runs):
    """The pair is compared at the fine run's steps: many samples before the contact, and a
    profile estimate well above the atol floor (2 atol = 0.002 nm, what the estimate gave
    when it compared only t = 0); the gap estimates do not depend on the interval."""
    coarse, fine = closing_runs[60.0], closing_runs[0.5]
    est = coarse.error_estimate
    assert est.samples >= 20
    assert est.profile > 10 * 2 * CLOSING.numerics.atol
    assert est.contact_time is not None and est.contact_time > 0
    # the 0.5 s run has more output times to compare, so its estimate is at least as large;
    # the samples dominate: within 20 % (measured: equal)
    assert fine.error_estimate.profile >= est.profile
    assert fine.error_estimate.profile <= 1.2 * est.profile


def test_an_estimate_that_compared_nothing_is_not_met():
    """Two runs that share only t = 0 (the same initial state): nothing compared, so the
    estimate says so (samples = 0) and is not "met", however small its numbers."""
    from types import SimpleNamespace

    from drainage_model.solver.error_estimate import richardson_estimate

    r = np.linspace(0.0, 1e-3, 5)
    h0 = 1e-6 + r**2

    def run(t_last, nodes):
        gaps = np.vstack([h0, 0.5 * h0])[:, nodes]
        return SimpleNamespace(
            extra={"gap_times": np.array([0.0, t_last]), "gaps": gaps},
            contact=None, time=np.array([0.0]), hydrodynamic_force=np.array([0.0]))

    est = richardson_estimate(run(1.0, slice(None)), run(2.0, slice(None, None, 2)), r_fine=r,
                              r_coarse=r[::2], atol=1e-12, accuracy=1e-10)
    assert est.samples == 0 and not est.compared
    assert est.profile <= 1e-10 and not est.met


def test_the_step_sampler_keeps_a_bounded_even_share_of_the_steps():
    """At most 2 x keep states, every stride-th step (the stride doubling), the calls passed
    on to the progress callback."""
    from types import SimpleNamespace

    from drainage_model.solver.protocol_run import _StepSampler

    sol = SimpleNamespace(t=0.0, state_vector=np.zeros(1))
    calls = []
    sampler = _StepSampler(sol, 4, lambda t, t_end: calls.append(t))
    for k in range(100):
        sol.t = float(k)
        sampler(sol.t, 100.0)
    times = [t for t, _ in sampler.samples]
    assert len(calls) == 100
    assert 4 <= len(times) < 8
    steps = np.diff(times)
    assert np.all(steps == steps[0])  # evenly spread over the step sequence
    assert times[0] == 0.0 and times[-1] >= 100 - steps[0]
