"""DriveMotor with a motor program (the String parameter ``program``), built with pythonfmu and
run with fmpy: its outputs at the communication points, its errors, its state, and a cycle
replayed through the drainage FMU against the direct solver.

Tolerance tiers: the motor's outputs are the program's own floats (``==``); the coupled cycle
stepped at the program's breakpoints is bit-identical with the direct solver driven by
``set_drive_velocity`` at the breakpoints (the same operations in the same order); with
breakpoints inside communication steps the drainage FMU sees each velocity change up to one
step late, a first-order coupling error (measured, printed)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import simulate_fmu
from fmu_helpers import COARSE, DirectDrainage, drainage_values, fit_order, max_rel_diff

from drainage_model.cosim.fmi_master import Component, JacobiMaster, communication_points
from drainage_model.scenario.motor_program import program_from_toml

#: approach 10 s at 62 nm/s, hold 5 s, retract at 62 nm/s to 0 (10 s): breakpoints 10, 15, 25
CYCLE = ("segments = [{velocity = 6.2e-08, duration = 10}, {hold = 5}, "
         "{to_position = 0, velocity = 6.2e-08}]")
OSCILLATION = "oscillation = {amplitude = 2e-09, frequency = 0.2, phase = 0.3}"


def _motor_rows(s, times):
    """drive_velocity, motor_position, motor_stop at each communication point."""
    rows = []
    for k in range(times.size):
        rows.append((s.get("drive_velocity"), s.get("motor_position"), s.get("motor_stop")))
        if k + 1 < times.size:
            s.fmu.doStep(float(times[k]), float(times[k + 1] - times[k]))
    return rows


@pytest.mark.parametrize("text", [CYCLE, OSCILLATION, CYCLE + "\n" + OSCILLATION])
def test_outputs_are_the_program_at_each_communication_point(slave, text):
    """drive_velocity(t_k) = the program's velocity at t_k (the new segment's at a
    breakpoint), motor_position(t_k) = X(t_k): the program's floats exactly."""
    program = program_from_toml(text, drive_velocity=5e-8)
    s = slave("DriveMotor").start({"program": text, "velocity": 5e-8})
    times = communication_points(0.0, 40.0, 0.5)
    for t, (v, x, stop) in zip(times, _motor_rows(s, times), strict=True):
        assert v == program.velocity(float(t)), t
        assert x == program.position(float(t)), t
        assert not stop
    if "segments" in text:
        assert program.breakpoints(40.0).tolist() == [10.0, 15.0, 25.0]
        assert program.velocity(10.0) == program.oscillation_velocity(10.0)  # hold from 10 s
    assert not s.errors()


def test_simulate_fmu_with_a_program(fmus):
    result = simulate_fmu(str(fmus["DriveMotor"]), stop_time=30.0, output_interval=2.5,
                          start_values={"program": CYCLE})
    program = program_from_toml(CYCLE)
    t = result["time"]
    np.testing.assert_array_equal(result["drive_velocity"], [program.velocity(x) for x in t])
    np.testing.assert_array_equal(result["motor_position"], [program.position(x) for x in t])
    assert result["drive_velocity"][t.tolist().index(25.0)] == 0.0  # back home, holding


def test_a_breakpoint_within_rounding_of_a_communication_point_counts(slave):
    """A master that accumulates its steps, t_{k+1} = t_k + h, misses a breakpoint by
    rounding (thirty steps of 0.1 s end at 3.0000000000000013, fifty-nine at
    5.899999999999995): the point still gets the new segment's velocity."""
    text = "segments = [{velocity = 1e-08, duration = 3}, {velocity = -2e-08, duration = 2.9}]"
    s = slave("DriveMotor").start({"program": text})
    times = np.cumsum([0.0] + [0.1] * 60)
    rows = _motor_rows(s, times)
    assert times[30] != 3.0 and times[59] < 5.9
    for k, (v, _x, _stop) in enumerate(rows):
        assert v == (1e-8 if k < 30 else -2e-8 if k < 59 else 0.0), (k, times[k])


def test_stop_request_and_stop_time_freeze_the_program(slave):
    s = slave("DriveMotor").start({"program": OSCILLATION, "velocity": 5e-8,
                                   "stop_time": 7.0})
    program = program_from_toml(OSCILLATION, drive_velocity=5e-8)
    times = communication_points(0.0, 10.0, 0.5)
    rows = _motor_rows(s, times)
    for t, (v, x, stop) in zip(times, rows, strict=True):
        if t < 7.0:
            assert (v, x, stop) == (program.velocity(t), program.position(t), False)
        else:  # stopped at the first communication point >= stop_time
            assert (v, x, stop) == (0.0, program.position(7.0), True)
    # state: the frozen position and the latch come back
    s2 = slave("DriveMotor", "second").start({"program": CYCLE})
    s2.fmu.doStep(0.0, 4.0)
    state = s2.fmu.serializeFMUstate(s2.fmu.getFMUstate())
    s2.set(stop_request=True)
    s2.fmu.doStep(4.0, 2.0)
    s2.set(stop_request=False)
    frozen = program_from_toml(CYCLE).position(4.0)
    assert s2.get("motor_position") == frozen and s2.get("drive_velocity") == 0.0
    s2.fmu.setFMUstate(s2.fmu.deSerializeFMUstate(state))
    assert s2.get("motor_position") == frozen and s2.get("drive_velocity") == 6.2e-8
    s2.fmu.doStep(4.0, 2.0)
    assert s2.get("motor_position") == program_from_toml(CYCLE).position(6.0)
    assert not s.errors() and not s2.errors()


@pytest.mark.parametrize("params", [
    {"program": CYCLE + "\n" + OSCILLATION, "stop_time": 27.3},
    {"velocity": 50e-9, "ramp_time": 4.0, "stop_time": 9.25},
], ids=["program", "ramp"])
def test_averaged_velocity_integrates_to_the_motor_position(slave, params):
    """velocity_averaging = h: the held outputs integrate to X(t) - X(0) at every
    communication point (a stop_time inside a step included: the last mean stops there, and
    motor_position freezes at X(stop_time)), then 0."""
    h = 0.75
    s = slave("DriveMotor").start({**params, "velocity_averaging": h})
    times = communication_points(0.0, 30.0, h)
    rows = _motor_rows(s, times)
    v = np.array([r[0] for r in rows])
    x_held = np.concatenate(([0.0], np.cumsum(v[:-1] * np.diff(times))))
    x_motor = np.array([r[1] for r in rows])  # X(0) = a sin(phase) with the oscillation
    np.testing.assert_allclose(x_held, x_motor - x_motor[0], rtol=0, atol=1e-18)
    stop = params["stop_time"]
    assert np.all(v[times >= stop] == 0.0) and np.all(v[times < stop - h] != 0.0)
    assert not s.errors()


def test_without_a_program_motor_position_is_the_integral_of_the_law(slave):
    s = slave("DriveMotor").start({"velocity": 50e-9, "ramp_time": 4.0, "stop_time": 9.0})
    times = communication_points(0.0, 12.0, 1.0)
    rows = _motor_rows(s, times)
    for t, (v, x, _stop) in zip(times, rows, strict=True):
        tau = min(t, 9.0)
        want = 50e-9 * tau**2 / 8.0 if tau < 4.0 else 50e-9 * (tau - 2.0)
        assert x == pytest.approx(want, rel=1e-15, abs=0), t
        assert v == (0.0 if t >= 9.0 else 50e-9 * min(1.0, t / 4.0))


@pytest.mark.parametrize(("params", "fragment"), [
    ({"program": "segments = [{velocity = 6.2e-08}]"},
     "program: protocol.segments[0].duration = None is invalid: must be given"),
    ({"program": "oscilation = {amplitude = 1e-09, frequency = 1}"},
     "program: unknown key 'oscilation'; did you mean 'oscillation'?"),
    ({"program": "oscillation = {amplitude = 1e-09, frequency = -1}"},
     "program: protocol.oscillation.frequency = -1.0 Hz is invalid"),
    ({"program": "segments = ["}, "program: malformed TOML"),
    ({"program": "trajectory = '/no/such/motor.csv'"},
     "program: protocol.trajectory: /no/such/motor.csv: cannot read the file"),
    ({"program": OSCILLATION, "ramp_time": 2.0}, "ramp_time = 2.0 s is invalid: must be 0 s "
                                                 "with a program"),
    ({"velocity_averaging": -0.5}, "velocity_averaging = -0.5 s is invalid: must be >= 0 s"),
])
def test_bad_program_is_fatal_and_named(slave, capfd, params, fragment):
    """fmi2ExitInitializationMode returns fmi2Fatal (4); the message names the key, in the
    log and on stderr."""
    s = slave("DriveMotor", "bad")
    assert s.start_status(params) == 4
    assert any(fragment in m for m in s.errors()), s.errors()
    assert fragment in capfd.readouterr().err
    assert s.step_status(0.0, 1.0) == 4


def test_trajectory_program(slave, tmp_path):
    path = tmp_path / "motor.csv"
    path.write_text("time [s],position [m]\n0,0\n5,1e-07\n8,1e-07\n10,0\n")
    text = f"trajectory = {str(path)!r}"
    program = program_from_toml(text)
    s = slave("DriveMotor").start({"program": text})
    times = communication_points(0.0, 12.0, 1.0)
    for t, (v, x, _stop) in zip(times, _motor_rows(s, times), strict=True):
        assert (v, x) == (program.velocity(t), program.position(t))
    assert program.times.tolist() == [0.0, 5.0, 8.0, 10.0]


# ------------------------------------------------------------------ the cycle, coupled
def _coupled_cycle(fmus, text: str, t_end: float, step: float, numerics=COARSE, **motor):
    components = [Component("motor", fmus["DriveMotor"], {"program": text, **motor}),
                  Component("drainage", fmus["SoftContactDrainage"], numerics)]
    connections = [("motor.drive_velocity", "drainage.drive_velocity"),
                   ("motor.motor_stop", "drainage.motor_stop")]
    with JacobiMaster(components, connections) as master:
        return master.run(t_end, step, record=["drainage.central_gap",
                                               "drainage.hydrodynamic_force",
                                               "motor.drive_velocity"])


def _direct_at_breakpoints(program, times, numerics=COARSE):
    """The direct solver with the motor program: velocity changed exactly at each
    breakpoint, outputs at ``times``."""
    ref = DirectDrainage(drainage_values(numerics), float(program.velocity(0.0)))
    solver = ref.solver
    rows = [ref.outputs()]
    breaks = list(program.breakpoints(float(times[-1])))
    for k in range(times.size - 1):
        t_next = float(times[k] + (times[k + 1] - times[k]))
        while breaks and breaks[0] < t_next:
            solver.advance_to(float(breaks[0]))
            solver.set_drive_velocity(float(program.segment_velocity(breaks.pop(0))))
        solver.advance_to(t_next)
        rows.append(ref.outputs())
    return {n: np.array([r[n] for r in rows]) for n in ("central_gap", "hydrodynamic_force")}


def test_cycle_stepped_at_its_breakpoints_is_bit_identical(fmus):
    """DriveMotor -> SoftContactDrainage (JacobiMaster, 0.5 s): the drainage FMU receives the
    program's segment velocity on every step and reproduces the direct solver with the
    velocity changed at the breakpoints bit for bit."""
    program = program_from_toml(CYCLE)
    result = _coupled_cycle(fmus, CYCLE, 30.0, 0.5)
    times = result["time"]
    assert set(program.breakpoints(30.0)) <= set(times.tolist())
    np.testing.assert_array_equal(result["motor.drive_velocity"],
                                  [program.segment_velocity(t) for t in times])
    ref = _direct_at_breakpoints(program, times)
    for name in ("central_gap", "hydrodynamic_force"):
        np.testing.assert_array_equal(result[f"drainage.{name}"], ref[name])
    # and it did a cycle: approach, hold, retraction back to zero force
    force = result["drainage.hydrodynamic_force"]
    assert force[times.tolist().index(10.0)] > 0 > force[times.tolist().index(20.0)]


def test_cycle_off_its_breakpoints_is_first_order_in_the_step(fmus):
    """Breakpoints at 10.33, 15.77 and 25.67 s fall inside the communication steps: the
    drainage FMU sees each velocity change at the next communication point, up to one step
    late, so the difference from the direct solver (velocity changed at the exact
    breakpoints) shrinks like the step."""
    text = ("segments = [{velocity = 6.2e-08, duration = 10.33}, {hold = 5.44}, "
            "{velocity = -6.2e-08, duration = 9.9}]")
    program = program_from_toml(text)
    steps, diffs = (0.4, 0.2, 0.1), []
    for h in steps:
        result = _coupled_cycle(fmus, text, 30.0, h)
        ref = _direct_at_breakpoints(program, result["time"])
        diffs.append(max(max_rel_diff(result[f"drainage.{n}"], ref[n])
                         for n in ("central_gap", "hydrodynamic_force")))
    order = fit_order(steps, diffs)
    print(f"cycle off the breakpoints: max rel. difference {diffs} at h = {steps}, "
          f"observed order {order:.2f}")
    assert all(d > 1e-6 for d in diffs)  # a real coupling error, not rounding
    assert diffs[0] > diffs[1] > diffs[2]
    assert 0.5 <= order <= 1.5
    assert not math.isnan(order)


#: the drainage FMU's time error well below the coupling error being measured
TIGHT = {"numerics.radial_nodes": 80, "numerics.rtol": 1e-9}


def test_averaged_velocity_makes_the_coupling_second_order(fmus):
    """The same cycle (breakpoints inside the steps) with velocity_averaging = the step: the
    drainage FMU gets the motor's mean velocity over each step, so its motor position is
    exact at every communication point and the coupling error falls like the step squared,
    far below the sampled velocity's. Measured: 1.0e-3, 2.2e-4, 6.7e-5 at h = 0.4, 0.2, 0.1 s
    (order 1.95; sampled 7.5e-2 at 0.4 s)."""
    text = ("segments = [{velocity = 6.2e-08, duration = 10.33}, {hold = 5.44}, "
            "{velocity = -6.2e-08, duration = 9.9}]")
    program = program_from_toml(text)
    steps, diffs, sampled = (0.4, 0.2, 0.1), [], []
    for h in steps:
        result = _coupled_cycle(fmus, text, 30.0, h, TIGHT, velocity_averaging=h)
        times = result["time"]
        ref = _direct_at_breakpoints(program, times, TIGHT)
        diffs.append(max(max_rel_diff(result[f"drainage.{n}"], ref[n])
                         for n in ("central_gap", "hydrodynamic_force")))
        # the motor's mean velocity integrates to the program's position at every point
        x = np.concatenate(([0.0], np.cumsum(result["motor.drive_velocity"][:-1]
                                             * np.diff(times))))
        np.testing.assert_allclose(x, [program.position(t) for t in times], rtol=0,
                                   atol=1e-18)
        if h == steps[0]:
            plain = _coupled_cycle(fmus, text, 30.0, h, TIGHT)
            sampled.append(max(max_rel_diff(plain[f"drainage.{n}"], ref[n])
                               for n in ("central_gap", "hydrodynamic_force")))
    order = fit_order(steps, diffs)
    print(f"cycle off the breakpoints, averaged velocity: max rel. difference {diffs} at "
          f"h = {steps} (sampled: {sampled[0]:.3g} at h = {steps[0]}), observed order "
          f"{order:.2f}")
    assert diffs[0] < 0.2 * sampled[0]
    assert diffs[0] > diffs[1] > diffs[2]
    assert order >= 1.6
