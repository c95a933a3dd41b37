"""The SSP systems on libcosim and fmpy against the direct solver running the same protocol.

Reference (``ssp_helpers.ideal_protocol``): :class:`DrainageSolver` with the bound parameter
values, constant velocity V from t = 0 and, at constant force, the motor stopped exactly when
F(t*) = 150 uN. Metric: ``max_k |y_k - y_ref(t_k)| / max |y_ref|`` over the central gap and the
force. Parameter set ``coarse`` (Fig. 4a physics, 80 nodes, rtol 1e-5), steps h = 1, 0.5,
0.25, 0.125 s.

Where the differences come from (and why the bands):

* Both engines are fixed-step Jacobi masters with zero-order hold. ``ssp_helpers.replay`` (the
  solver driven with the inputs the drainage FMU really received) reproduces every engine run
  to <= 1e-9 (measured: bit-identical), so the solver is not the source of any difference.
* libcosim, constant velocity: the initial outputs are propagated during initialisation, so the
  drainage FMU sees V from the first step; a constant input has no hold error -> identical to
  the reference (asserted <= 1e-9 at every h).
* fmpy, constant velocity: ``simulate_ssp`` starts every input at 0, so the first step runs
  with V = 0 and the film sits still: the run is the reference delayed by exactly one step,
  y(t) = y_ref(t - h). Hence the difference ~ h max|dy/dt| (first order; the h^2 term lowers the
  observed order slightly at h = 1 s: measured pairwise ratios 1.89, 1.89, 1.94); asserted:
  pairwise ratios in [1.75, 2.1], and comparing with y_ref(t - h) removes >= 98 % of it.
* Constant force, both engines: the spring sees F(t_j) during the step from t_j and raises
  stop_request at t_{j+1}; the motor sees it during the next step and reports the stop at
  t_{j+2}, from when the drainage FMU is halted; t_j = first communication point with
  F >= F_s (asserted exactly: the motor stops two communication steps after the first point
  past the set point). Against the exact stop t*: lag in [2h, 3h) on libcosim, in [3h, 4h) on
  fmpy (its one-step start delay added). The difference after the stop is proportional to the
  lag (asserted: log-log slope of difference vs lag in [0.9, 1.1]); with lag = (2 + theta) h,
  theta in [0, 1) depending on where t* falls in a step, the ratio between h = 1 s and
  0.125 s lies in 8 (2/3, 3/2), i.e. an observed order in (0.80, 1.20): asserted in
  [0.75, 1.25] (fit over the four steps).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ssp_helpers import (
    PROBE_CHANGES,
    STEPS,
    applied_stop_time,
    contact_values,
    difference,
    first_crossing,
    fit_order,
    ideal_protocol,
    max_rel_diff,
    replay,
)

from drainage_model.cosim.ssp_build import STOP_FORCE

ENGINES = ("libcosim", "fmpy")
EXACT = 1e-9
_IDEAL: dict = {}


def _ideal(result, stop_force=None):
    """``(t_star, ref, ref_delayed)`` at the run's rows: the reference and the reference one
    step late, ``y_ref(max(t - h, t_0))``. Computed once per system, set, step and protocol on
    the grid t_0..t_N (fmpy's rows are t_1..t_N)."""
    key = (result.system, result.parameter_set, result.step_size, stop_force)
    if key not in _IDEAL:
        values, velocity = contact_values(result)
        n = int(round((result.time[-1] - result.start_time) / result.step_size))
        grid = result.start_time + result.step_size * np.arange(n + 1)
        grid[-1] = result.time[-1]
        t_star, ref = ideal_protocol(values, velocity, grid, stop_force)
        _IDEAL[key] = (t_star, grid, ref)
    t_star, grid, ref = _IDEAL[key]
    idx = np.arange(grid.size - result.time.size, grid.size)
    np.testing.assert_allclose(result.time, grid[idx], rtol=0, atol=1e-9)
    late = np.maximum(idx - 1, 0)
    return (t_star, {k: v[idx] for k, v in ref.items()},
            {k: v[late] for k, v in ref.items()})


def _check_replay(result):
    rep = replay(result)
    diff = difference(result, rep)
    assert diff <= EXACT, f"{result.engine} h={result.step_size}: replay differs by {diff:.3g}"


def _check_motor_position(result):
    """motor_position (integral of the received drive velocity) = h0 + S - separation."""
    h0 = result.parameters["contact"]["apparatus.initial_gap"]
    implied = h0 + result.spring_deflection - result.separation
    assert max_rel_diff(result.motor_position, implied) <= 1e-12


@pytest.mark.parametrize("engine", ENGINES)
def test_constant_velocity_against_direct_solver(runs, archives, engine):
    errors, shifted = [], []
    for step in STEPS:
        res = runs.get(archives["ConstantVelocityApproach"], engine, step)
        assert res.motor_stop_time is None
        _check_replay(res)
        _check_motor_position(res)
        _, ref, ref_delayed = _ideal(res)
        errors.append(difference(res, ref))
        shifted.append(difference(res, ref_delayed))
        print(f"constant velocity {engine} h = {step} s: max rel. difference {errors[-1]:.4g}"
              f" (vs the reference one step late: {shifted[-1]:.3g})")
    if engine == "libcosim":
        assert max(errors) <= EXACT
        return
    ratios = [a / b for a, b in zip(errors, errors[1:], strict=False)]
    print(f"fmpy constant velocity: pairwise ratios {np.round(ratios, 3)}, order "
          f"{fit_order(STEPS, errors):.3f}")
    assert all(1.75 <= r <= 2.1 for r in ratios)
    assert 0.85 <= fit_order(STEPS, errors) <= 1.1
    assert all(s <= 0.02 * e for s, e in zip(shifted, errors, strict=True))


@pytest.mark.parametrize("engine", ENGINES)
def test_constant_force_against_direct_solver(runs, archives, engine):
    errors, lags = [], []
    extra = {"libcosim": 0, "fmpy": 1}[engine]    # steps of start-up delay
    for step in STEPS:
        res = runs.get(archives["ConstantForceDrainage"], engine, step)
        assert res.parameters["spring"]["stop_force"] == STOP_FORCE
        _check_replay(res)
        _check_motor_position(res)
        t_star, ref, _ = _ideal(res, STOP_FORCE)
        t_cross = first_crossing(res, STOP_FORCE)
        t_halt = applied_stop_time(res)
        # the spring sees F(t_j) >= F_s during t_j -> t_{j+1} and raises stop_request at
        # t_{j+1}; the motor gets it during the next step and reports the stop at t_{j+2};
        # the drainage FMU is halted from t_{j+2} on
        assert res.motor_stop_time == pytest.approx(t_cross + 2 * step, abs=1e-9)
        assert t_halt == pytest.approx(t_cross + 2 * step, abs=1e-9)
        lag = t_halt - t_star
        assert (2 + extra) * step - 1e-6 <= lag < (3 + extra) * step + 1e-6
        # after the halt the separation stays put (the spring only relaxes)
        after = res.time >= t_halt
        np.testing.assert_allclose(np.ptp(res.motor_position[after]), 0.0, atol=1e-18)
        errors.append(difference(res, ref))
        lags.append(lag)
        print(f"constant force {engine} h = {step} s: t* = {t_star:.4f} s, F >= F_s first at "
              f"{t_cross} s, motor halted from {t_halt} s (lag {lag / step:.3f} h), max rel. "
              f"difference {errors[-1]:.4g}")
    order = fit_order(STEPS, errors)
    vs_lag = fit_order(lags, errors)
    end_to_end = math.log(errors[0] / errors[-1]) / math.log(STEPS[0] / STEPS[-1])
    print(f"constant force {engine}: order {order:.3f} (end to end {end_to_end:.3f}), "
          f"difference vs lag slope {vs_lag:.3f}")
    assert all(a > b for a, b in zip(errors, errors[1:], strict=False))
    assert 0.75 <= order <= 1.25 and 0.75 <= end_to_end <= 1.25
    assert 0.9 <= vs_lag <= 1.1


@pytest.mark.parametrize("engine", ENGINES)
def test_parameter_set_reaches_every_component(runs, probe_archives, engine):
    """The ``probe`` set changes k (contact and spring), h0 (contact) and V (motor and the
    contact's start value). Each must arrive: the run equals the reference built with the
    probe values (libcosim: exactly; fmpy: one step late, see test above), differs from the
    ``coarse`` run by orders of magnitude more, and the spring's deflection is F/k with the
    probe's k. An ignored binding on any component breaks one of these."""
    archive = probe_archives["ConstantVelocityApproach"]
    probe = runs.get(archive, engine, 0.5, "probe")
    coarse = runs.get(archive, engine, 0.5, "coarse")
    assert probe.parameters["motor"]["velocity"] == PROBE_CHANGES["drive_velocity"]
    assert probe.parameters["spring"]["spring_constant"] == PROBE_CHANGES["spring_constant"]
    assert probe.parameters["contact"]["apparatus.initial_gap"] == PROBE_CHANGES["initial_gap"]
    _check_replay(probe)
    _, ref, ref_delayed = _ideal(probe)
    diff = difference(probe, ref if engine == "libcosim" else ref_delayed)
    between = difference(probe, {n: coarse.variables[f"contact.{n}"]
                                 for n in ("central_gap", "hydrodynamic_force")})
    print(f"{engine}: probe vs its reference {diff:.3g}, probe vs coarse {between:.3g}")
    assert diff <= (EXACT if engine == "libcosim" else 1e-4)
    assert between >= 0.05
    # the motor ran at the probe's V
    np.testing.assert_array_equal(probe.variables["motor.drive_velocity"],
                                  PROBE_CHANGES["drive_velocity"])
    # spring: deflection = F / k with k = 300 N/m for the force it received
    k = PROBE_CHANGES["spring_constant"]
    F = probe.variables["contact.hydrodynamic_force"]
    S = probe.variables["spring.deflection"]
    # (Jacobi: the spring's input during the step ending at row j is F of row j - 1)
    np.testing.assert_allclose(S[1:] * k, F[:-1], rtol=1e-14, atol=1e-20)
    # contact: its own spring balance uses the same k
    np.testing.assert_allclose(probe.spring_deflection * k, F, rtol=1e-12, atol=1e-20)
