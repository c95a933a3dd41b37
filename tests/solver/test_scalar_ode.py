"""The scalar Dormand-Prince integrator of the rigid wall's ODE: accuracy at the requested
tolerance, exact output times, the crossing event, and the step limit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drainage_model.solver.scalar_ode import StepLimitReached, integrate_scalar


def test_logistic_decay_to_the_tolerance_at_exact_output_times():
    # y' = -y^2, y(0) = 1: y = 1/(1 + t)
    t = np.linspace(0.0, 5.0, 11)
    sol = integrate_scalar(lambda _t, y: -y * y, 0.0, 5.0, 1.0, t, rtol=1e-11, atol=1e-20)
    np.testing.assert_array_equal(sol.t, t)
    # global error of a 5th-order pair at rtol 1e-11 over ~3 decay times: ~1e-11 relative
    np.testing.assert_allclose(sol.y, 1.0 / (1.0 + t), rtol=2e-10)
    assert sol.t_event is None and sol.y_end == pytest.approx(1.0 / 6.0, rel=2e-10)


def test_a_finite_time_blow_up_is_located_by_the_event():
    # y' = -1/y^2, y(0) = 1: y^3 = 1 - 3t, y = 0.1 at t = (1 - 1e-3)/3
    sol = integrate_scalar(lambda _t, y: -1.0 / (y * y), 0.0, 1.0, 1.0, np.array([0.0]),
                           rtol=1e-11, atol=1e-20, level=0.1)
    assert sol.t_event == pytest.approx((1 - 1e-3) / 3, rel=1e-9)
    assert sol.y_event == 0.1


def test_a_non_terminal_event_keeps_integrating():
    sol = integrate_scalar(lambda _t, y: -1.0, 0.0, 2.0, 1.0, np.array([2.0]), rtol=1e-10,
                           atol=1e-14, level=0.0, terminal=False)
    assert sol.t_event == pytest.approx(1.0, rel=1e-12)
    assert sol.y[-1] == pytest.approx(-1.0, abs=1e-12)


def test_a_stiff_problem_stops_at_the_step_limit():
    with pytest.raises(StepLimitReached):
        integrate_scalar(lambda t, y: -1e6 * (y - math.cos(t)), 0.0, 100.0, 0.0,
                         np.array([100.0]), rtol=1e-8, atol=1e-12, max_steps=2000)
