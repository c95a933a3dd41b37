"""The integrator's step contract (solver/ndf_integrator.py), through its public pieces.

``step(t_bound)`` makes one accepted step that never passes ``t_bound`` and lands on it
exactly when it gets there; ``dense`` is the step's interpolating polynomial (the new state
at the step's end, the old one at its start, to the step's local error); ``restart`` drops
the history; ``get_state``/``set_state`` continue bit for bit. All on the default model at a
fixed grid (exact identities, except the polynomial's start, checked against the step's
own error tolerance).
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

from drainage_model import Scenario
from drainage_model.solver.ndf_integrator import NDFIntegrator
from drainage_model.solver.stepper import DrainageSolver


def _solver() -> DrainageSolver:
    s = Scenario.default()
    return DrainageSolver(dc.replace(s, numerics=dc.replace(s.numerics, radial_nodes=60,
                                                            rtol=1e-6)))


def test_steps_never_pass_the_bound_and_land_on_it():
    sol = _solver()
    ig = sol.integrator
    assert isinstance(ig, NDFIntegrator) and ig.model is sol.model
    t_bound = 7.25
    times = []
    while ig.t < t_bound:
        ig.step(t_bound)
        times.append(ig.t)
    assert times[-1] == t_bound and all(np.diff(times) > 0) and len(times) > 3
    assert ig.stats["steps"] == len(times)


def test_dense_output_is_the_last_steps_polynomial():
    sol = _solver()
    ig = sol.integrator
    for _ in range(12):
        y_old, t_old = ig.D[0].copy(), ig.t
        ig.step(100.0)
    t_a, t_b = ig.last[0], ig.last[1]
    assert t_a == t_old and t_b == ig.t
    np.testing.assert_array_equal(ig.dense(t_b), ig.D[0])
    # at the step's start the polynomial returns the previous state to the local error
    # (the corrector converges to the Newton tolerance, a fraction of the error test's)
    h = sol.gap(t_a, ig.dense(t_a))
    assert np.max(np.abs(h - sol.gap(t_a, y_old)) / (ig.atol + ig.rtol * (h + sol.hs))) < 1.0


def test_restart_drops_the_history():
    sol = _solver()
    ig = sol.integrator
    for _ in range(20):
        ig.step(100.0)
    assert ig.order > 1
    y = ig.D[0].copy()
    ig.restart()
    assert ig.order == 1 and ig.last is None and not np.any(ig.D[1:])
    np.testing.assert_array_equal(ig.D[0], y)


def test_integrator_state_round_trip_is_bit_identical():
    a, b = _solver(), _solver()
    for _ in range(15):
        a.integrator.step(100.0)
    b.integrator.set_state({k: v.copy() for k, v in a.integrator.get_state().items()})
    for _ in range(15):
        a.integrator.step(100.0)
        b.integrator.step(100.0)
    np.testing.assert_array_equal(a.integrator.D, b.integrator.D)
    assert a.integrator.t == b.integrator.t


def test_tridiagonal_jacobian_mode_runs_and_rolls_back_bit_identically():
    """A large grid keeps only the Jacobian's tridiagonal parts (``C - c J`` assembled from
    them at each factorisation, the same numbers): forced on a small grid, the run equals the
    dense-Jacobian run bit for bit, and its state (the parts under "J") rolls back exactly."""
    dense, parts = _solver(), _solver()
    parts.model.dense_newton_jacobian = False
    assert dense.model.dense_newton_jacobian
    dense.advance_to(30.0)
    parts.advance_to(30.0)
    saved = parts.get_state()
    assert saved["J"].shape in ((0, 0), (6, parts.n))
    dense.advance_to(60.0)
    parts.advance_to(60.0)
    assert np.array_equal(dense.state_vector, parts.state_vector)
    assert dense.stats == parts.stats
    end = parts.state_vector
    parts.set_state(saved)
    parts.advance_to(60.0)
    assert np.array_equal(parts.state_vector, end)
