"""Built FMUs (pythonfmu) simulated by fmpy: validity, agreement with the direct solver,
coupling lag of the Jacobi master, state rollback, independence, and error handling.

Tolerance tiers:

* FMU vs direct solver driven the same way (same scenario, same ``advance_to`` sequence):
  the same floating-point operations in the same order, so the results agree to the last bit;
  asserted at <= 1e-9 relative (``max |a - b| / max |b|``) as the brief requires.
* State save/restore: bit-identical continuation (``==`` on float64 values).
* Coupled constant-force run vs the direct solver stopping the motor exactly at the force
  crossing: the difference is the coupling lag (see ``test_coupled_constant_force_lag``).
"""

from __future__ import annotations

import io
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from fmu_helpers import (
    COARSE,
    DRAINAGE_OUTPUTS,
    DirectDrainage,
    drainage_values,
    fit_order,
    max_rel_diff,
)

from drainage_model.cosim.direct_reference import constant_force_reference
from drainage_model.cosim.fmi_master import Component, JacobiMaster, communication_points
from drainage_model.cosim.fmi_support import DRAINAGE_PARAMETER_SECTIONS, NEVER
from drainage_model.cosim.fmu_build import FMU_NAMES
from drainage_model.scenario.parameters import Scenario
from drainage_model.scenario.toml_io import flatten_scenario

STOP_FORCE = 150e-6  # N, constant-force protocol (b)
COUPLING_STEPS = (1.0, 0.5, 0.25, 0.125)  # s
EXACT = 1e-9  # FMU vs the same solver driven the same way


def _simulate(path, **kwargs):
    messages = []

    def logger(env, instance, status, category, message):
        messages.append((int(status), message.decode("utf-8", "replace")))

    result = simulate_fmu(str(path), debug_logging=True, logger=logger, **kwargs)
    return result, messages


# ------------------------------------------------------------------------------ model description
@pytest.mark.parametrize("name", FMU_NAMES)
def test_validate_fmu(fmus, name):
    assert validate_fmu(str(fmus[name])) == []


@pytest.mark.parametrize("name", FMU_NAMES)
def test_model_description_style(fmus, name):
    md = read_model_description(str(fmus[name]))
    assert md.coSimulation.modelIdentifier == name == md.modelName
    cs = md.coSimulation
    assert cs.canHandleVariableCommunicationStepSize
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    de = md.defaultExperiment
    assert tuple(map(float, (de.startTime, de.stopTime, de.stepSize))) == (0.0, 120.0, 0.5)
    units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables:
        assert v.description, v.name
        if v.type == "Real":
            assert v.unit in units, v.name
        if v.causality == "parameter":
            assert v.variability == "fixed", v.name
        if v.type != "Real":
            assert v.variability in ("fixed", "discrete"), v.name
    outputs = [v for v in md.modelVariables if v.causality == "output"]
    assert {u.variable.name for u in md.outputs} == {v.name for v in outputs}
    assert all(u.dependencies is not None for u in md.outputs)
    assert {u.variable.name for u in md.initialUnknowns} == {v.name for v in outputs}


def test_drainage_parameters_are_the_scenario_keys(fmus):
    md = read_model_description(str(fmus["SoftContactDrainage"]))
    params = {v.name: v for v in md.modelVariables if v.causality == "parameter"}
    flat = flatten_scenario(Scenario.default())
    # a list parameter is FMI array elements name[1], name[2] (all 0: the empty list)
    lists = {"surface_forces.surface_potentials": 2}
    for key, n in lists.items():
        values = list(flat.pop(key) or ()) + [0.0] * n
        flat.update({f"{key}[{i + 1}]": values[i] for i in range(n)})
    expected = {k for k in flat if k.split(".")[0] in DRAINAGE_PARAMETER_SECTIONS}
    assert set(params) == expected
    for key in expected:
        default = 0.0 if flat[key] is None else flat[key]  # outer_radius: 0 = 0.1 R
        start = params[key].start
        if isinstance(default, str):
            assert start == default, key
        else:
            assert float(start) == float(default), key
    # the paper's Fig. 4b case
    fig4b = {"geometry.sphere_radius": 19.1e-3, "coating.thickness": 54e-6,
             "coating.youngs_modulus": 1.05e6, "coating.poisson_ratio": 0.5,
             "fluid.viscosity": 0.2, "fluid.shifted_plane": 35e-9,
             "apparatus.spring_constant": 165.3, "apparatus.initial_gap": 1974e-9,
             "numerics.accuracy": 1e-10, "numerics.atol": 1e-12,
             "numerics.rtol": 0.0, "numerics.radial_nodes": 0}  # 0: chosen from the accuracy
    for key, value in fig4b.items():
        assert float(params[key].start) == value, key
    assert params["coating.model"].start == "layered"
    assert int(params["numerics.radial_nodes"].start) == 0  # automatic
    assert params["numerics.radial_nodes"].type == "Integer"
    assert float(params["coating.poisson_ratio"].max) == 0.5
    variables = {v.name: v for v in md.modelVariables}
    assert variables["drive_velocity"].causality == "input"
    assert float(variables["drive_velocity"].start) == 62e-9
    assert variables["motor_stop"].type == "Boolean"


# ------------------------------------------------------------------------ FMU vs direct solver
def test_drainage_fmu_matches_direct_solver_constant_velocity(fmus):
    """Fig. 4b parameters (default grid and tolerances), 0..120 s, communication step 0.5 s."""
    result, messages = _simulate(fmus["SoftContactDrainage"], stop_time=120.0,
                                 output_interval=0.5)
    times = result["time"]
    np.testing.assert_array_equal(times, communication_points(0.0, 120.0, 0.5))
    ref = DirectDrainage(drainage_values()).run(times)
    diffs = {name: max_rel_diff(result[name], ref[name]) for name in DRAINAGE_OUTPUTS}
    print("constant velocity, max relative difference FMU vs solver:", diffs)
    assert diffs["central_gap"] <= EXACT
    assert diffs["hydrodynamic_force"] <= EXACT
    assert max(diffs.values()) <= EXACT
    assert not [m for s, m in messages if s >= 3]
    assert result["hydrodynamic_force"][-1] > 0.0


def test_drainage_fmu_matches_direct_solver_motor_stop(fmus):
    """``motor_stop`` switches to true at 50 s (an input event at a communication point)."""
    v = 62e-9
    signal = np.array([(0.0, v, False), (50.0, v, False), (50.0, v, True), (120.0, v, True)],
                      dtype=[("time", float), ("drive_velocity", float),
                             ("motor_stop", np.bool_)])
    result, messages = _simulate(fmus["SoftContactDrainage"], stop_time=120.0,
                                 output_interval=0.5, input=signal, start_values=COARSE)
    times = result["time"]
    np.testing.assert_array_equal(times, communication_points(0.0, 120.0, 0.5))
    ref = DirectDrainage(drainage_values(COARSE)).run(times, motor_stop_at=50.0)
    diffs = {name: max_rel_diff(result[name], ref[name]) for name in DRAINAGE_OUTPUTS}
    print("motor stop at 50 s, max relative difference FMU vs solver:", diffs)
    assert diffs["central_gap"] <= EXACT
    assert diffs["hydrodynamic_force"] <= EXACT
    assert max(diffs.values()) <= EXACT
    # the stop really happened: the separation is constant up to the spring's relaxation
    after = times >= 50.0
    sep = result["separation"][after] - result["spring_deflection"][after]
    assert np.ptp(sep) < 1e-15
    assert not [m for s, m in messages if s >= 3]


# --------------------------------------------------------------------------- coupled runs
CONNECTIONS = [
    ("motor.drive_velocity", "drainage.drive_velocity"),
    ("motor.motor_stop", "drainage.motor_stop"),
    ("drainage.hydrodynamic_force", "spring.hydrodynamic_force"),
    ("spring.stop_request", "motor.stop_request"),
]


def _coupled(fmus, step: float, stop_force: float = NEVER) -> dict[str, np.ndarray]:
    components = [
        Component("motor", fmus["DriveMotor"], {"velocity": 62e-9}),
        Component("drainage", fmus["SoftContactDrainage"], COARSE),
        Component("spring", fmus["CantileverSpring"],
                  {"spring_constant": 165.3, "stop_force": stop_force}),
    ]
    with JacobiMaster(components, CONNECTIONS) as master:
        return master.run(120.0, step)


def test_coupled_constant_velocity(fmus):
    """Constant velocity: the coupled run equals the direct solver at every step size (a
    constant input has no coupling lag); the spring sees the force one step late (Jacobi)."""
    for step in COUPLING_STEPS:
        res = _coupled(fmus, step)
        ref = DirectDrainage(drainage_values(COARSE)).run(res["time"])
        diff = max(max_rel_diff(res["drainage." + n], ref[n])
                   for n in ("central_gap", "hydrodynamic_force"))
        print(f"coupled constant velocity, h = {step} s: max rel. difference {diff:.3g}")
        assert diff <= EXACT
        assert not res["motor.motor_stop"].any() and not res["spring.stop_request"].any()
        np.testing.assert_array_equal(res["motor.drive_velocity"], 62e-9)
        F = res["drainage.hydrodynamic_force"]
        np.testing.assert_allclose(res["spring.deflection"][1:], F[:-1] / 165.3,
                                   rtol=1e-15, atol=0)


def _reference_constant_force(grid: np.ndarray) -> tuple[float, dict[str, np.ndarray]]:
    """Direct solver: motor stops exactly when F crosses ``STOP_FORCE`` (time by bisection on
    the saved solver state); outputs at the communication points ``grid``."""
    return constant_force_reference(drainage_values(COARSE), grid, STOP_FORCE, DRAINAGE_OUTPUTS)


def test_coupled_constant_force_lag(fmus):
    """Constant force (motor stopped once F reaches 150 uN): the coupled run lags the exact
    stop by ``2h <= lag < 3h`` (F(t_j) reaches the spring at t_j, its stop_request the motor at
    t_{j+1}, the motor's stop the drainage FMU at t_{j+2}); the error is proportional to the
    lag, so it is first order in h.

    Bands: with ``lag = (2 + theta) h``, ``theta in [0, 1)`` depending on where the crossing
    falls in a step, the error ratio between h = 1 s and h = 0.125 s lies in
    ``8 * (2/3, 3/2)``, i.e. an observed order in ``(0.80, 1.20)`` over the three halvings;
    asserted (end to end and least-squares fit) in [0.75, 1.25], the margin covering the
    solver's own error (rtol 1e-5, two orders below the smallest coupling error). Against the
    lag itself the error must be linear (slope 1 +- 0.1): a small shift of the stop time
    shifts the trajectory proportionally.
    """
    fine = communication_points(0.0, 120.0, min(COUPLING_STEPS))
    t_star, ref = _reference_constant_force(fine)
    errors, lags = [], []
    for step in COUPLING_STEPS:
        res = _coupled(fmus, step, STOP_FORCE)
        times = res["time"]
        idx = np.round(times / fine[1]).astype(int)
        assert np.array_equal(fine[idx], times)
        j = int(np.argmax(res["drainage.hydrodynamic_force"] >= STOP_FORCE))
        t_stop = times[j + 2]
        # the motor reports the stop at t_{j+2}, and it is applied from there on
        assert not res["motor.motor_stop"][j + 1] and res["motor.motor_stop"][j + 2]
        lag = t_stop - t_star
        assert 2 * step <= lag + 1e-9 < 3 * step + 1e-9
        err = max(max_rel_diff(res["drainage." + n], ref[n][idx])
                  for n in ("central_gap", "hydrodynamic_force"))
        errors.append(err)
        lags.append(lag)
        print(f"constant force: h = {step} s, lag = {lag:.4f} s, max rel. error {err:.4g}, "
              f"error/lag = {err / lag:.4g} 1/s")
    order = fit_order(COUPLING_STEPS, errors)
    end_to_end = math.log(errors[0] / errors[-1]) / math.log(COUPLING_STEPS[0]
                                                            / COUPLING_STEPS[-1])
    vs_lag = fit_order(lags, errors)
    print(f"constant force: t* = {t_star:.6f} s, observed order: fit {order:.3f}, "
          f"end to end {end_to_end:.3f}, pairwise "
          f"{np.round(np.log2(np.array(errors[:-1]) / np.array(errors[1:])), 3)}; "
          f"error vs lag slope {vs_lag:.3f}")
    assert 0.75 <= order <= 1.25
    assert 0.75 <= end_to_end <= 1.25
    assert 0.9 <= vs_lag <= 1.1
    assert all(a > b for a, b in zip(errors, errors[1:], strict=False))


# ------------------------------------------------------------------------- state and instances
def _run_steps(s, t0: float, h: float, n: int, stop_at: float | None = None):
    out = []
    for k in range(n):
        t = t0 + k * h
        if stop_at is not None and t >= stop_at:
            s.set(motor_stop=True)
        s.fmu.doStep(t, h)
        out.append(s.reals(DRAINAGE_OUTPUTS) + [s.get("contact")])
    return out


def test_state_save_restore_is_bit_identical(slave):
    s = slave("SoftContactDrainage", "original").start(COARSE)
    _run_steps(s, 0.0, 0.5, 40)  # to t = 20 s
    state = s.fmu.getFMUstate()
    blob = s.fmu.serializeFMUstate(state)
    first = _run_steps(s, 20.0, 0.5, 60, stop_at=35.0)  # to 50 s, motor stops at 35 s
    s.set(motor_stop=False)
    s.fmu.setFMUstate(state)
    again = _run_steps(s, 20.0, 0.5, 60, stop_at=35.0)
    assert again == first  # bit-identical (float == float)
    s.fmu.freeFMUstate(state)

    fresh = slave("SoftContactDrainage", "restored").start(COARSE)
    restored = fresh.fmu.deSerializeFMUstate(blob)
    fresh.fmu.setFMUstate(restored)
    third = _run_steps(fresh, 20.0, 0.5, 60, stop_at=35.0)
    assert third == first
    assert not s.errors() and not fresh.errors()


@pytest.mark.parametrize("name", ["DriveMotor", "CantileverSpring"])
def test_small_fmu_state_roundtrip(slave, name):
    s = slave(name)
    if name == "DriveMotor":
        s.start({"ramp_time": 10.0})
        s.fmu.doStep(0.0, 2.0)
        state = s.fmu.serializeFMUstate(s.fmu.getFMUstate())
        s.set(stop_request=True)
        s.fmu.doStep(2.0, 1.0)
        assert s.get("motor_stop") and s.get("drive_velocity") == 0.0
        s.fmu.setFMUstate(s.fmu.deSerializeFMUstate(state))
        assert not s.get("motor_stop") and s.get("drive_velocity") == pytest.approx(1.24e-8)
    else:
        s.start({"stop_force": 1e-4})
        s.fmu.doStep(0.0, 1.0)
        state = s.fmu.serializeFMUstate(s.fmu.getFMUstate())
        s.set(hydrodynamic_force=2e-4)
        s.fmu.doStep(1.0, 1.0)
        s.set(hydrodynamic_force=0.0)
        assert s.get("stop_request")  # latched
        s.fmu.setFMUstate(s.fmu.deSerializeFMUstate(state))
        assert not s.get("stop_request")
    assert not s.errors()


def _pickled_npz() -> bytes:
    buffer = io.BytesIO()
    np.savez(buffer, __format__=np.array("drainage-model/fmu-state"),
             payload=np.array([{"a": 1}], dtype=object))
    return buffer.getvalue()


@pytest.mark.parametrize("blob", [b"", b"not a state", "pickle", "other-model"])
def test_foreign_state_is_refused(slave, blob):
    s = slave("SoftContactDrainage").start(COARSE)
    if blob == "pickle":
        blob = _pickled_npz()
    elif blob == "other-model":
        m = slave("DriveMotor", "motor").start()
        blob = m.fmu.serializeFMUstate(m.fmu.getFMUstate())
    state = s.fmu.deSerializeFMUstate(blob)
    s.fmu.setFMUstate(state)
    errors = s.errors()
    assert errors and "fmi2SetFMUstate failed" in errors[0]
    if isinstance(blob, bytes) and blob.startswith(b"PK"):
        assert "pickle" in errors[0].lower() or "DriveMotor" in errors[0]
    # the refused state leaves the instance failed: fmi2Fatal at the next step (was 2, see
    # "errors" below), no crash
    assert s.step_status(0.0, 0.5) == 4


def test_two_drainage_instances_are_independent(slave):
    pa = {**COARSE, "fluid.viscosity": 0.2}
    pb = {**COARSE, "fluid.viscosity": 0.4, "apparatus.spring_constant": 100.0}
    a = slave("SoftContactDrainage", "a").start(pa)
    b = slave("SoftContactDrainage", "b").start(pb, {"drive_velocity": 80e-9})
    ra = DirectDrainage(drainage_values(pa))
    rb = DirectDrainage(drainage_values(pb), drive_velocity=80e-9)
    for k in range(60):  # interleaved, to 30 s
        t = 0.5 * k
        a.fmu.doStep(t, 0.5)
        b.fmu.doStep(t, 0.5)
        ra.do_step(t, 0.5)
        rb.do_step(t, 0.5)
        assert a.reals(DRAINAGE_OUTPUTS) == list(ra.outputs().values())
        assert b.reals(DRAINAGE_OUTPUTS) == list(rb.outputs().values())
    assert a.get("hydrodynamic_force") != b.get("hydrodynamic_force")


# --------------------------------------------------------------------------------- errors
# The error contract (drainage_model/cosim/fmi_support.py): pythonfmu 0.7.0 cannot return
# fmi2Error, and its fmi2Discard from doStep also sets fmi2Terminated, which fmpy.simulate_fmu
# takes for a normal end (a duplicate t = 0 row of NaN, no exception). Errors of the instance
# are therefore fmi2Fatal (status 4) from fmi2ExitInitializationMode or the next fmi2DoStep,
# announced on stderr; only invalid doStep calls that leave the instance usable are refused
# with fmi2Discard (status 2).
FATAL, DISCARD = 4, 2


def test_bad_parameter_is_fatal_and_named_in_the_log(slave):
    s = slave("SoftContactDrainage")
    assert s.start_status({"coating.thickness": -5e-5}) == FATAL
    errors = s.errors()
    assert errors, s.messages
    assert "coating.thickness = -5e-05 m is invalid: must be > 0 m" in errors[0]
    assert math.isnan(s.get("central_gap"))  # calling on after fmi2Fatal is memory-safe
    n = len(s.errors())
    assert s.step_status(0.0, 0.5) == FATAL
    # ours, then pythonfmu's own "Fatal py exception encountered: [doStep] ..."
    assert "error state after: fmi2ExitInitializationMode failed: ParameterError: " \
           "coating.thickness" in s.errors()[n]


# A child process: simulate_fmu as a user runs it (no debug logging, no logger), with the
# exception uncaught, so that stderr, the exit code and the exit path are the user's.
_SIMULATE_SCRIPT = """
import math, sys, fmpy
start = {sys.argv[2]: float(sys.argv[3]) if "." in sys.argv[3] else int(sys.argv[3])}
result = fmpy.simulate_fmu(sys.argv[1], stop_time=10.0, output_interval=1.0,
                           start_values=start)
rows = [tuple(row) for row in result.tolist()]
finite = all(math.isfinite(x) for row in rows for x in row if isinstance(x, float))
increasing = all(b[0] > a[0] for a, b in zip(rows, rows[1:]))
print("RESULT", len(rows), f"finite={finite}", f"increasing={increasing}")
"""


def _run_script(tmp_path, source: str, *args) -> subprocess.CompletedProcess:
    script = tmp_path / "script.py"
    script.write_text(textwrap.dedent(source))
    return subprocess.run([sys.executable, str(script), *map(str, args)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("name,value,expected", [
    ("coating.thickness", "-1.0",
     "coating.thickness = -1.0 m is invalid: must be > 0 m (valid range (0, inf))"),
    ("numerics.radial_nodes", "10",
     "numerics.radial_nodes = 10 is invalid: must be >= 20 (valid range integers [20, 4000] "
     "or 0); 0 means chosen from numerics.accuracy"),
])
def test_simulate_fmu_with_bad_start_value_raises(fmus, tmp_path, name, value, expected):
    """A bad start value makes simulate_fmu raise (no silent [(0, nan), (0, nan)]): the reason
    is on stderr by default, there are no rows at all, and the process exits normally (status
    1 of the uncaught exception, not an abort)."""
    proc = _run_script(tmp_path, _SIMULATE_SCRIPT, fmus["SoftContactDrainage"], name, value)
    assert proc.returncode == 1, (proc.returncode, proc.stderr)
    assert "RESULT" not in proc.stdout
    assert (f"[ERROR] SoftContactDrainage instance 'SoftContactDrainage': "
            f"fmi2ExitInitializationMode failed: ParameterError: {expected}\n") in proc.stderr
    assert ("FMICallException: fmi2ExitInitializationMode failed with status 4 (fatal)"
            in proc.stderr)


def test_simulate_fmu_good_run_exits_cleanly(fmus, tmp_path):
    """The same script with a valid value: finite rows at t = 0..10 s, nothing on stderr, exit
    code 0 (the FMU was extracted, freed and deleted by fmpy before the exit guard ran)."""
    proc = _run_script(tmp_path, _EXIT_REPORTER + _SIMULATE_SCRIPT,
                       fmus["SoftContactDrainage"], "numerics.radial_nodes", "80")
    assert proc.returncode == 0, (proc.returncode, proc.stderr)
    assert proc.stderr == ""
    assert "RESULT 11 finite=True increasing=True" in proc.stdout.splitlines()
    assert "exit guard: registered 1, released 1" in proc.stdout


@pytest.mark.parametrize("name,params,expected", [
    ("DriveMotor", {"ramp_time": -1.0}, "ramp_time = -1.0 s is invalid"),
    ("CantileverSpring", {"spring_constant": 0.0}, "spring_constant = 0.0 N/m is invalid"),
    ("SoftContactDrainage", {"coating.model": "gel"}, "coating.model = 'gel' is invalid"),
])
def test_bad_parameter_other(slave, name, params, expected):
    s = slave(name)
    assert s.start_status(params) == FATAL
    assert s.errors() and expected in s.errors()[0]
    assert s.step_status(0.0, 0.5) == FATAL


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_fatal_at_the_next_step(slave, value):
    s = slave("SoftContactDrainage").start(COARSE)
    assert s.step_status(0.0, 0.5) == 0
    s.set(drive_velocity=value)
    assert s.errors() and "drive_velocity" in s.errors()[0]
    assert s.step_status(0.5, 0.5) == FATAL
    assert s.step_status(0.5, 0.5) == FATAL  # stays failed; a second fatal is memory-safe


def test_rollback_before_the_next_step_clears_an_input_error(slave):
    """A failure recorded after initialisation (here a NaN input) is cleared by restoring a
    saved state before the next doStep. (Rollback after a failed doStep is gone with the
    fmi2Fatal contract: FMI 2.0 allows only fmi2FreeInstance after it.)"""
    s = slave("SoftContactDrainage").start(COARSE)
    s.fmu.doStep(0.0, 0.5)
    state = s.fmu.getFMUstate()
    s.fmu.doStep(0.5, 0.5)
    expected = s.reals(DRAINAGE_OUTPUTS)
    s.set(drive_velocity=math.nan)
    assert s.errors() and "drive_velocity" in s.errors()[0]
    s.fmu.setFMUstate(state)
    assert s.step_status(0.5, 0.5) == 0
    assert s.reals(DRAINAGE_OUTPUTS) == expected


@pytest.mark.parametrize("h", [0.0, -0.5, math.nan])
def test_non_positive_step_is_refused(slave, h):
    s = slave("SoftContactDrainage").start(COARSE)
    assert s.step_status(0.0, h) == DISCARD
    assert "doStep refused" in s.errors()[-1]
    assert s.step_status(0.0, 0.5) == 0  # refused call left the instance usable


def test_do_step_before_initialisation_is_refused(slave):
    s = slave("SoftContactDrainage")
    assert s.step_status(0.0, 0.5) == DISCARD
    assert "fmi2ExitInitializationMode first" in s.errors()[-1]


def test_wrong_communication_point_is_refused(slave):
    s = slave("DriveMotor").start()
    assert s.step_status(0.0, 0.5) == 0
    assert s.step_status(7.0, 0.5) == DISCARD
    assert "does not match the instance time" in s.errors()[-1]


def test_fixed_parameter_cannot_change_after_initialisation(slave):
    s = slave("SoftContactDrainage").start(COARSE)
    s.set(**{"numerics.radial_nodes": 80})  # same value: accepted
    assert not s.errors()
    s.set(**{"numerics.radial_nodes": 100})
    assert s.errors() and "'numerics.radial_nodes' has variability 'fixed'" in s.errors()[0]
    assert s.step_status(0.0, 0.5) == FATAL


def test_output_cannot_be_set(slave):
    s = slave("CantileverSpring").start()
    s.set(deflection=1.0)
    assert s.errors() and "is an output" in s.errors()[0]


# ------------------------------------------------------------------------- process exit
# Without a guard, processes that load the FMUs abort at exit now and then ("corrupted
# double-linked list", 134) because pythonfmu 0.7.0 frees a global shared_ptr twice; the FMUs
# register an atexit hook that releases it once (fmi_support.guard_pythonfmu_exit). The abort
# hit ~1 run in 200, so a handful of runs cannot show it: they check that the plain scripts
# exit 0 with all their output, and the reporter checks that the hook was registered for, and
# called once on, every loaded library.

#: Registered before any FMU is loaded, so it runs after the FMUs' own atexit hooks (LIFO).
_EXIT_REPORTER = """
import atexit, sys

def _report():
    m = sys.modules.get("drainage_model.cosim.fmi_support")
    guarded = len(m._EXIT_GUARDED) if m else 0
    released = len(m._EXIT_RELEASED) if m else 0
    print(f"exit guard: registered {guarded}, released {released}", flush=True)

atexit.register(_report)
"""

_JACOBI_SCRIPT = """
import shutil, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

slaves, vrs = {}, {}
for path in sys.argv[1:]:
    md = read_model_description(path)
    name = md.coSimulation.modelIdentifier
    d = extract(path)
    vrs[name] = {v.name: v.valueReference for v in md.modelVariables}
    s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier=name, instanceName=name)
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    slaves[name] = (s, d)
m, c, p = (slaves[n][0] for n in ("DriveMotor", "CantileverSpring", "SoftContactDrainage"))
M, C, P = (vrs[n] for n in ("DriveMotor", "CantileverSpring", "SoftContactDrainage"))
t, h = 0.0, 0.5
for k in range(20):
    v = m.getReal([M["drive_velocity"]])[0]
    stop = m.getBoolean([M["motor_stop"]])[0]
    defl = c.getReal([C["deflection"]])[0]
    p.setReal([P["drive_velocity"]], [v])
    p.setBoolean([P["motor_stop"]], [stop])
    f = p.getReal([P["hydrodynamic_force"]])[0]
    c.setReal([C["hydrodynamic_force"]], [f])
    m.setBoolean([M["stop_request"]], [c.getBoolean([C["stop_request"]])[0]])
    for s in (m, c, p):
        s.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    t += h
print("OK", t, v, defl, flush=True)
for s, d in slaves.values():
    s.terminate()
    s.freeInstance()
    shutil.rmtree(d, ignore_errors=True)
"""

JACOBI_RUNS = 5  # CI time; 200 runs were measured by hand (README, "Using the FMUs ...")


def test_jacobi_script_exits_cleanly(fmus, tmp_path):
    """Three FMU2Slave instances, 20 Jacobi steps, terminate + freeInstance, normal exit (no
    os._exit): exit code 0 and every line printed, run JACOBI_RUNS times."""
    paths = [fmus[n] for n in ("SoftContactDrainage", "DriveMotor", "CantileverSpring")]
    for run in range(JACOBI_RUNS):
        proc = _run_script(tmp_path, _EXIT_REPORTER + _JACOBI_SCRIPT, *paths)
        assert proc.returncode == 0, (run, proc.returncode, proc.stderr[-2000:])
        lines = proc.stdout.splitlines()
        assert len(lines) == 2 and lines[0].startswith("OK 10.0 "), proc.stdout
        assert lines[1] == "exit guard: registered 3, released 3", proc.stdout
        assert proc.stderr == ""


_FATAL_SCRIPT = """
import shutil, sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave

md = read_model_description(sys.argv[1])
d = extract(sys.argv[1])
vr = {v.name: v.valueReference for v in md.modelVariables}
s = FMU2Slave(guid=md.guid, unzipDirectory=d, modelIdentifier="SoftContactDrainage",
              instanceName="bad")
s.instantiate()
s.setupExperiment(startTime=0.0)
s.enterInitializationMode()
s.setReal([vr["coating.thickness"]], [-1.0])
try:
    s.exitInitializationMode()
except FMICallException as exc:
    print("status", exc.status, flush=True)
s.terminate()
s.freeInstance()
shutil.rmtree(d, ignore_errors=True)
"""


def test_exit_guard_after_a_fatal_error(fmus, tmp_path):
    """A bad parameter (fmi2Fatal), then terminate and freeInstance: exit code 0, and the
    guard still ran (pythonfmu's error path must not have freed what later calls use)."""
    proc = _run_script(tmp_path, _EXIT_REPORTER + _FATAL_SCRIPT, fmus["SoftContactDrainage"])
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert proc.stdout.splitlines() == ["status 4", "exit guard: registered 1, released 1"]
    assert "coating.thickness = -1.0 m is invalid" in proc.stderr


# ------------------------------------------------------------------------ motor and spring
def test_drive_motor_program(fmus):
    result, messages = _simulate(fmus["DriveMotor"], stop_time=60.0, output_interval=5.0,
                                 start_values={"velocity": 50e-9, "ramp_time": 20.0,
                                               "stop_time": 42.0})
    t, v, stop = result["time"], result["drive_velocity"], result["motor_stop"]
    expected = np.where(t >= 42.0, 0.0, 50e-9 * np.minimum(1.0, t / 20.0))
    np.testing.assert_allclose(v, expected, rtol=1e-15, atol=0)
    np.testing.assert_array_equal(stop, t >= 42.0)
    assert not [m for s, m in messages if s >= 3]


def test_drive_motor_stop_request_latches(slave):
    s = slave("DriveMotor").start()
    s.fmu.doStep(0.0, 1.0)
    assert s.get("drive_velocity") == 62e-9
    s.set(stop_request=True)
    assert s.get("motor_stop") and s.get("drive_velocity") == 0.0  # direct feedthrough
    s.fmu.doStep(1.0, 1.0)
    s.set(stop_request=False)
    s.fmu.doStep(2.0, 1.0)
    assert s.get("motor_stop") and s.get("drive_velocity") == 0.0  # latched


def test_cantilever_spring(slave):
    s = slave("CantileverSpring").start({"spring_constant": 200.0, "stop_force": 1e-4})
    s.set(hydrodynamic_force=5e-5)
    assert s.get("deflection") == 5e-5 / 200.0 and not s.get("stop_request")
    s.fmu.doStep(0.0, 1.0)
    s.set(hydrodynamic_force=1e-4)
    assert s.get("stop_request")
    s.fmu.doStep(1.0, 1.0)
    s.set(hydrodynamic_force=0.0)
    assert s.get("stop_request") and s.get("deflection") == 0.0


_TWO_FMUS_SCRIPT = """
import sys
import fmpy
motor = fmpy.simulate_fmu(sys.argv[1], stop_time=2.0, output_interval=1.0)
contact = fmpy.simulate_fmu(sys.argv[2], stop_time=2.0, output_interval=1.0,
                            start_values={"numerics.radial_nodes": 60})
print("ROWS", len(motor), len(contact), bool((contact["central_gap"] > 0).all()))
"""


def test_two_fmus_one_after_the_other_in_one_process(fmus, tmp_path):
    """fmpy deletes each FMU's folder after simulate_fmu: the second FMU must not use the
    drainage_model/pythonfmu packages the first loaded from there (it failed with "No module
    named drainage_model.scenario.toml_io" / "Failed to instantiate model")."""
    proc = _run_script(tmp_path, _TWO_FMUS_SCRIPT, fmus["DriveMotor"],
                       fmus["SoftContactDrainage"])
    assert proc.returncode == 0, (proc.returncode, proc.stderr)
    assert "ROWS 3 3 True" in proc.stdout.splitlines(), proc.stdout


def test_accuracy_driven_fmu_equals_the_direct_solver_and_rolls_back(slave):
    """numerics.accuracy (radial_nodes = rtol = 0: chosen from it): the FMU plans the same
    grid and tolerance as the direct solver (pilot pair at initialisation), integrates bit for
    bit like it, and a saved state restores bit-identically."""
    from drainage_model.cosim.fmi_support import drainage_scenario
    from drainage_model.solver.numerics_plan import plan_numerics
    from drainage_model.solver.stepper import DrainageSolver

    params = {"numerics.accuracy": 0.3e-9}
    plan = plan_numerics(drainage_scenario(drainage_values(params), 62e-9), DrainageSolver)
    s = slave("SoftContactDrainage", "accurate").start(params)
    times = communication_points(0.0, 30.0, 0.5)
    ref = DirectDrainage(drainage_values(params)).run(times)
    assert ref["central_gap"].size == times.size
    got = [_run_steps(s, 0.0, 0.5, 40)]  # to 20 s
    state = s.fmu.getFMUstate()
    first = _run_steps(s, 20.0, 0.5, 20)
    s.fmu.setFMUstate(state)
    again = _run_steps(s, 20.0, 0.5, 20)
    assert again == first
    gaps = [row[0] for row in got[0] + first]
    assert gaps == [float(g) for g in ref["central_gap"][1:]]  # bit for bit
    assert plan.grid.n_nodes < 200 and plan.origin == "accuracy"
    assert not s.errors()


_SEQUENCE_SCRIPT = """
import os, sys
import fmpy

paths = {os.path.splitext(os.path.basename(p))[0]: p for p in sys.argv[2:]}
start = {"SoftContactDrainage": {"numerics.radial_nodes": 40}}
for name in sys.argv[1].split(","):
    try:
        rows = fmpy.simulate_fmu(paths[name], stop_time=1.0, output_interval=0.5,
                                 start_values=start.get(name, {}))
        print(name, "rows", len(rows), flush=True)
    except Exception as exc:
        print(name, "FAILED", type(exc).__name__, exc, flush=True)
"""


@pytest.mark.parametrize("order", [
    "SoftContactDrainage,DriveMotor,SoftContactDrainage,CantileverSpring,SoftContactDrainage",
    "SoftContactDrainage,SoftContactDrainage,DriveMotor,DriveMotor,CantileverSpring,DriveMotor",
])
def test_any_sequence_of_fmus_in_one_process(fmus, tmp_path, order):
    """fmpy extracts each FMU anew and deletes the folder after simulate_fmu, and pythonfmu
    keeps the slave script of a model identifier imported: every instantiation must run the
    script of its own folder, not a cached one whose drainage_model copy is gone (which failed
    for a drainage FMU seen before another FMU: "Failed to instantiate model")."""
    proc = _run_script(tmp_path, _SEQUENCE_SCRIPT, order, *(fmus[n] for n in FMU_NAMES))
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert proc.stdout.splitlines() == [f"{name} rows 3" for name in order.split(",")], (
        proc.stdout, proc.stderr[-2000:])
