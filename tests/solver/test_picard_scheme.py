"""The paper's algorithm (drainage_model.solver.picard_scheme) against our NDF solver.

Both discretise space identically here (the same uniform grid, elastic matrix, finite-volume
Reynolds operator and spring balance), so their difference is the time integration: backward
Euler at the fixed ``dt_hat`` (first order) versus the adaptive NDF run at rtol = 1e-10
(time error ~1e-7 nm, negligible). Short Fig. 4b runs (to 30-40 s) on 100 nodes keep the
file under ~5 s.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from drainage_model.physics.elastic_operator import elastic_matrix_for
from drainage_model.physics.radial_grid import uniform_grid
from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.picard_scheme import (
    PAPER_DT_HAT,
    PAPER_TOL,
    PicardSolver,
    simulate_picard,
)
from drainage_model.solver.simulation import simulate
from drainage_model.solver.stepper import DrainageSolver, DrainageSolverError

NODES = 100


def fig4b(end=30.0, stop=None, profile=(15.0,)):
    s = Scenario.default()
    return dc.replace(s, protocol=dc.replace(s.protocol, end_time=end, motor_stop_time=stop,
                                             profile_times=profile))


def ndf_same_grid(s):
    """Our solver on the picard grid (uniform, NODES nodes), converged in time."""
    s = dc.replace(s, numerics=dc.replace(s.numerics, rtol=1e-10, atol=1e-16))
    g = uniform_grid(s.outer_radius, NODES - 1)
    return simulate(s, solver=DrainageSolver(s, grid=g,
                                             elastic_matrix=elastic_matrix_for(s, g)))


def max_abs(a):
    return float(np.max(np.abs(a)))


@pytest.fixture(scope="module", params=[None, 15.0], ids=["drive", "motor_stop_15s"])
def runs(request):
    s = fig4b(stop=request.param)
    ref = ndf_same_grid(s)
    pic = {dh: simulate_picard(s, n_nodes=NODES, dt_hat=dh, relaxation="coupled")
           for dh in (PAPER_DT_HAT, PAPER_DT_HAT / 2)}
    return s, ref, pic


def test_backward_euler_error_is_first_order_and_explains_the_difference(runs):
    s, ref, pic = runs
    a, b = pic[PAPER_DT_HAT], pic[PAPER_DT_HAT / 2]
    assert np.array_equal(a.time, ref.time) and np.array_equal(b.time, ref.time)
    e1 = max_abs(a.central_gap - ref.central_gap)
    e2 = max_abs(b.central_gap - ref.central_gap)
    # Measured: e(dt_hat = 0.00667) = 2.265 nm at 100 nodes (the paper's own step costs
    # ~2 nm in the first 30 s of Fig. 4b), e(dt/2) = 1.132 nm: order 1.0004.
    # Backward Euler must show order 1 (0.9..1.1 leaves room for the O(dt^2) remainder).
    order = np.log2(e1 / e2)
    assert 0.9 < order < 1.1, order
    # The picard-vs-NDF difference is the picard's own time error: Richardson-correcting it
    # with the dt/2 run (2 h_{dt/2} - h_dt) removes it to the O(dt^2) remainder plus the
    # iteration tolerance. Measured 0.026 nm (1.2 % of e1) without the stop, 0.043 nm with
    # it; 5 % of e1 (0.11 nm) fails if the schemes solved different equations (a spatial or
    # spring mismatch would survive the extrapolation) or if the error were not O(dt).
    rich = 2.0 * b.central_gap - a.central_gap
    assert max_abs(rich - ref.central_gap) < 0.05 * e1
    # and the force: measured 4.4e-3 (7.5e-3 with the stop) relative at dt_hat, 5e-5
    # (1.4e-4) after extrapolation
    fmax = max_abs(ref.hydrodynamic_force)
    ef = max_abs(a.hydrodynamic_force - ref.hydrodynamic_force) / fmax
    rich_f = 2.0 * b.hydrodynamic_force - a.hydrodynamic_force
    assert max_abs(rich_f - ref.hydrodynamic_force) / fmax < 0.05 * ef


def test_result_has_the_simulate_layout(runs):
    s, ref, pic = runs
    a = pic[PAPER_DT_HAT]
    # the motor program is the scenario's (held after the stop)
    assert max_abs(a.motor_position - ref.motor_position) == 0.0
    assert [p.time for p in a.profiles] == [p.time for p in ref.profiles] == [15.0]
    assert a.profiles[0].gap.shape == (NODES,)
    st = a.stats
    assert st["method"] == "picard" and st["radial_nodes"] == NODES
    # fixed step: ceil(30/dt) steps, + 1 when the stop time splits a step
    n_steps = int(np.ceil(30.0 / st["dt"])) + (s.protocol.motor_stop_time is not None)
    assert st["steps"] == n_steps
    assert st["unconverged_steps"] == 0 and st["iterations"] >= st["steps"]
    # with the spring in the Reynolds solve the mobility Picard converges in 2-3 iterations
    assert st["max_step_iterations"] <= 4


def test_paper_iteration_converges_to_the_same_solution():
    # The lab's adaptive under-relaxed fixed point and the coupled solve reach the same
    # backward-Euler solution, each to within the 0.01 nm iteration tolerance per step;
    # the per-step residuals accumulate over the 142 steps but the film dynamics damp them:
    # measured 0.017 nm max difference. 5 tol = 0.05 nm (vs the 2.3 nm time error).
    s = fig4b(profile=())
    a = simulate_picard(s, n_nodes=NODES, relaxation="adaptive")
    c = simulate_picard(s, n_nodes=NODES, relaxation="coupled")
    assert max_abs(a.central_gap - c.central_gap) < 5 * PAPER_TOL
    assert a.stats["unconverged_steps"] == 0
    # the adaptive iteration really iterates (the coupled one needs 2 per step)
    assert a.stats["max_step_iterations"] > c.stats["max_step_iterations"]


def _iteration_spectral_radius(sol):
    """Spectral radius of the elastic fixed-point map dw -> K L(h)^-1 A/dt dw at the state."""
    h = sol.gap(sol.t, sol.pressure)
    ab = sol._tridiagonal(h)
    L = np.diag(ab[1]) + np.diag(ab[0, 1:], 1) + np.diag(ab[2, :-1], -1)
    G = sol.Kf[:sol.n] @ np.linalg.solve(L, np.diag(sol.A / sol.dt))
    return float(np.max(np.abs(np.linalg.eigvals(G))))


def test_plain_iteration_diverges_once_the_coupling_exceeds_one():
    # Why the paper's iteration needs under-relaxation: without it (mix 1), the elastic
    # fixed-point map has spectral radius rho = |eig(K L^-1 A/dt)| that grows as the film
    # thins (measured 0.85 at 29.9 s, 1.13 at 31.9 s, 4.5 at 39.9 s on this grid); the plain
    # iteration must work while rho < 1 and fail after rho > 1 (it failed at 32.7 s).
    s = fig4b(end=40.0, profile=())
    sol = PicardSolver(s, n_nodes=NODES, relaxation=1.0)
    sol.integrate(141 * sol.dt)
    assert _iteration_spectral_radius(sol) < 1.0
    with pytest.raises(DrainageSolverError, match="left the model"):
        sol.integrate(40.0)
    assert _iteration_spectral_radius(sol) > 1.0
    # the adaptive relaxation carries the same run through
    res = simulate_picard(s, n_nodes=NODES, relaxation="adaptive")
    assert res.stats["unconverged_steps"] == 0 and res.time[-1] == 40.0
