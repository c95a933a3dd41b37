"""Motor programs in the solver: segments and recorded trajectories restart the integrator at
their breakpoints and reproduce the constant-velocity shorthand bit for bit; an
approach-hold-retract cycle closes; an oscillation is integrated smoothly."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import pytest

from drainage_model import Scenario, simulate
from drainage_model.scenario.csv_io import write_timeseries
from drainage_model.scenario.motor_program import motor_program_for
from drainage_model.scenario.parameters import Numerics, Oscillation, Protocol

BASE = dc.replace(Scenario(), numerics=Numerics(radial_nodes=80, rtol=1e-5))
SHORT = dc.replace(BASE, protocol=Protocol(drive_velocity=62e-9, motor_stop_time=50.0,
                                           end_time=80.0, output_interval=0.5))


def test_segments_and_a_recorded_trajectory_reproduce_the_shorthand_bit_for_bit(tmp_path):
    ref = simulate(SHORT, error_estimate=False)
    seg = dc.replace(BASE, protocol=Protocol(
        segments=({"velocity": "62 nm/s", "duration": "50 s"}, {"hold": "30 s"}),
        end_time=80.0, output_interval=0.5))
    got = simulate(seg, error_estimate=False)
    np.testing.assert_array_equal(got.central_gap, ref.central_gap)
    assert got.stats["steps"] == ref.stats["steps"]
    # replay our own time series as the recorded motor trajectory (linear in position)
    write_timeseries(ref, tmp_path / "ts.csv")
    traj = dc.replace(BASE, protocol=Protocol(trajectory=str(tmp_path / "ts.csv"),
                                              end_time=80.0, output_interval=0.5))
    rep = simulate(traj, error_estimate=False)
    np.testing.assert_array_equal(rep.central_gap, ref.central_gap)
    np.testing.assert_array_equal(rep.motor_position, ref.motor_position)


def test_a_fast_program_is_the_shorthand_at_its_speed_plan_included():
    """At a speed other than the default drive_velocity (10 um/s, 160x the 62 nm/s default
    that a program leaves unused), a one-segment program is the shorthand bit for bit, with
    the accuracy-driven plan (grid, rtol) and the estimate: the stepper starts at the
    program's velocity and takes its scales from it (it used to take them from the unused
    default: 141 instead of 253 nodes, 18 instead of 27 steps). The dimensionless groups use
    the program's speed too."""
    fast = dc.replace(Scenario(), protocol=Protocol(drive_velocity=10e-6, end_time=0.15,
                                                    output_interval=0.005))
    prog = dc.replace(fast, protocol=Protocol(
        segments=({"velocity": "10 um/s", "duration": "0.15 s"},), end_time=0.15,
        output_interval=0.005))
    ref, got = simulate(fast), simulate(prog)
    np.testing.assert_array_equal(got.central_gap, ref.central_gap)
    np.testing.assert_array_equal(got.hydrodynamic_force, ref.hydrodynamic_force)
    assert got.stats["steps"] == ref.stats["steps"]
    assert got.stats["radial_nodes"] == ref.stats["radial_nodes"]
    assert got.error_estimate == ref.error_estimate
    assert prog.dimensionless() == fast.dimensionless()


def test_approach_hold_retract_cycle_closes_with_a_dissipative_loop():
    cyc = dc.replace(BASE, protocol=Protocol(
        segments=({"velocity": "62 nm/s", "duration": "40 s"}, {"hold": "10 s"},
                  {"to_position": "0 nm", "velocity": "62 nm/s"}, {"hold": "300 s"}),
        end_time=400.0, output_interval=0.5))
    res = simulate(cyc, error_estimate=False)
    program = motor_program_for(cyc.protocol)
    np.testing.assert_array_equal(res.motor_position, program.position(res.time))
    # back at X = 0 the film refills to h0 and the force relaxes to zero (measured: 8e-15 m
    # and 1e-12 N, 1e-8 of the peak force)
    assert res.central_gap[-1] == pytest.approx(cyc.apparatus.initial_gap, rel=1e-6)
    assert abs(res.hydrodynamic_force[-1]) < 1e-6 * res.hydrodynamic_force.max()
    # repulsion on the way in, suction on the way out: the loop dissipates, W = oint F dX > 0
    out = (res.time > 50.0) & (res.time < 90.0)
    assert res.hydrodynamic_force[out].min() < 0.0
    work = np.trapezoid(res.hydrodynamic_force, res.motor_position)
    assert work > 0.0


def test_oscillation_is_smooth_and_follows_the_program():
    osc = Oscillation(amplitude=2e-9, frequency=0.5)
    sc = dc.replace(BASE, protocol=dc.replace(SHORT.protocol, oscillation=osc, end_time=20.0,
                                              output_interval=0.05))
    res = simulate(sc, error_estimate=False)
    program = motor_program_for(sc.protocol)
    np.testing.assert_array_equal(res.motor_position, program.position(res.time))
    plain = simulate(dc.replace(sc, protocol=dc.replace(sc.protocol, oscillation=None)),
                     error_estimate=False)
    # the force oscillates about the plain approach at the drive frequency
    d = res.hydrodynamic_force - plain.hydrodynamic_force
    spectrum = np.abs(np.fft.rfft(d[res.time >= 4.0][:-1]))
    freqs = np.fft.rfftfreq(int(np.sum(res.time >= 4.0)) - 1, 0.05)
    assert freqs[int(np.argmax(spectrum[1:])) + 1] == pytest.approx(0.5, abs=0.07)
    # no restarts: the steps resolve ~10 periods with far fewer steps than output rows
    assert res.stats["steps"] < res.time.size
