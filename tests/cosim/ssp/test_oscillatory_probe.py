"""The third SSP system, ``OscillatoryProbe`` (DriveMotor with an oscillation program +
SoftContactDrainage + CantileverSpring), and a motor cycle replayed through an SSP system.

What is checked and why:

* the motor's outputs are the program's floats at the communication points (libcosim applies
  the String binding ``motor.program``; fmpy.ssp cannot set Strings and is refused by name);
* the drainage FMU's outputs equal the direct solver driven by the velocities it received
  (zero-order hold per step), bit for bit: the solver is not the source of any difference.
  The drainage FMU builds its solver with the motor's *initial output* (libcosim propagates
  it during initialisation), V + a omega here, not the bound start value V;
* the oscillation is sampled at the communication points and held: a first-order coupling
  error. Measured by self-convergence (the runs at h and h/2 differ by ~ c h / 2; their
  pairwise ratios are asserted in [1.7, 2.3]); the error of a run is ~ 2 |y_h - y_{h/2}|;
* a cycle whose breakpoints are communication points is bit-identical with the direct solver
  with the velocity changed at the breakpoints.
"""

from __future__ import annotations

import dataclasses
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from ssp_helpers import contact_values, fit_order, max_rel_diff

from drainage_model.cosim.fmi_support import drainage_scenario
from drainage_model.cosim.ssp_build import (
    PARAMETER_SETS,
    PROBE_AMPLITUDE,
    PROBE_FREQUENCY,
    PROBE_PROGRAM,
    SYSTEMS,
    build_ssp,
    component_values,
)
from drainage_model.cosim.ssp_run import SystemInputError, available_engines, run_system
from drainage_model.scenario.motor_program import program_from_toml
from drainage_model.scenario.parameters import Oscillation

SYSTEM = "OscillatoryProbe"
STEPS = (1.0, 0.5, 0.25, 0.125)
STOP = 40.0  # s: 8 periods of the 0.2 Hz oscillation
COMPARED = ("central_gap", "hydrodynamic_force")

pytestmark = pytest.mark.skipif("libcosim" not in available_engines(),
                                reason="engine libcosim is not installed")


def _program(result):
    return program_from_toml(result.parameters["motor"]["program"],
                             drive_velocity=result.parameters["motor"]["velocity"])


def _replay(result):
    """The direct solver driven by the velocities the drainage FMU received, built (like the
    FMU) with the motor's initial output."""
    from drainage_model.solver.stepper import DrainageSolver

    values, _bound = contact_values(result)
    solver = DrainageSolver.planned(
        drainage_scenario(values, result.variables["motor.drive_velocity"][0]))
    v = result.applied["contact.drive_velocity"]
    rows = [solver.outputs()]
    for k in range(1, result.time.size):
        solver.set_drive_velocity(float(v[k]))
        solver.advance_to(float(result.time[k]))
        rows.append(solver.outputs())
    return {n: np.array([getattr(r, n) for r in rows]) for n in COMPARED}


@pytest.fixture(scope="module")
def probe_runs(archives):
    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = {h: pool.submit(run_system, archives[SYSTEM], "libcosim", h, "coarse",
                                  STOP, timeout=600) for h in STEPS}
        return {h: f.result() for h, f in futures.items()}


def test_the_probe_system_binds_the_program():
    assert SYSTEM in SYSTEMS
    assert PROBE_PROGRAM == "oscillation = {amplitude = 2e-09, frequency = 0.2}"
    for pset in PARAMETER_SETS:
        assert component_values(SYSTEM, pset)["motor"]["program"] == PROBE_PROGRAM
        for other in ("ConstantVelocityApproach", "ConstantForceDrainage"):
            assert component_values(other, pset)["motor"]["program"] == ""  # as before
    program = program_from_toml(PROBE_PROGRAM, drive_velocity=52e-9)
    assert program.oscillation == Oscillation(PROBE_AMPLITUDE, PROBE_FREQUENCY)


def test_fmpy_cannot_set_the_program(archives):
    if "fmpy" not in available_engines():
        pytest.skip("engine fmpy is not installed")
    with pytest.raises(SystemInputError, match="String parameter motor.program = .*use "
                                               "--engine libcosim"):
        run_system(archives[SYSTEM], "fmpy", 0.5, "coarse", 2.0)


def test_probe_on_libcosim(probe_runs):
    runs = [probe_runs[h] for h in STEPS]
    for res in runs:
        t = res.time
        program = _program(res)
        # the motor's outputs are the program's floats at the communication points
        np.testing.assert_array_equal(res.variables["motor.drive_velocity"],
                                      [program.velocity(x) for x in t])
        np.testing.assert_array_equal(res.variables["motor.motor_position"],
                                      [program.position(x) for x in t])
        # the drainage FMU received them one step later (Jacobi), held over the step
        np.testing.assert_array_equal(res.applied["contact.drive_velocity"][1:],
                                      res.variables["motor.drive_velocity"][:-1])
        # and is the direct solver driven by them, bit for bit
        rep = _replay(res)
        for name in COMPARED:
            np.testing.assert_array_equal(res.variables[f"contact.{name}"], rep[name])
        assert res.scenario.protocol.oscillation == Oscillation(PROBE_AMPLITUDE,
                                                                 PROBE_FREQUENCY)
    # first order in the communication step (self-convergence on the common points)
    common = runs[0].time
    pairs = []
    for a, b in zip(runs[:-1], runs[1:], strict=True):
        ia = np.searchsorted(a.time, common)
        ib = np.searchsorted(b.time, common)
        assert np.array_equal(a.time[ia], common) and np.array_equal(b.time[ib], common)
        pairs.append(max(max_rel_diff(a.variables[f"contact.{n}"][ia],
                                      b.variables[f"contact.{n}"][ib]) for n in COMPARED))
    ratios = [pairs[i] / pairs[i + 1] for i in range(len(pairs) - 1)]
    order = fit_order(STEPS[:-1], pairs)
    print(f"OscillatoryProbe/coarse on libcosim to {STOP} s: |y_h - y_h/2| = "
          f"{[f'{p:.3g}' for p in pairs]} for h = {STEPS[:-1]} (error ~ 2x), ratios "
          f"{[f'{r:.2f}' for r in ratios]}, observed order {order:.2f}")
    assert all(1.7 <= r <= 2.3 for r in ratios)
    assert 0.85 <= order <= 1.15
    # the oscillation is resolved: its effect on the force (against the plain approach at V)
    # is far above the coupling error
    from drainage_model.solver.stepper import DrainageSolver

    res = runs[-1]
    values, bound = contact_values(res)
    solver = DrainageSolver.planned(drainage_scenario(values, bound))
    force = [solver.outputs().hydrodynamic_force]
    for x in res.time[1:]:
        solver.advance_to(float(x))
        force.append(solver.outputs().hydrodynamic_force)
    effect = max_rel_diff(res.variables["contact.hydrodynamic_force"], force)
    print(f"effect of the oscillation on the force: {effect:.3g} of max |F|")
    assert effect > 3 * 2 * pairs[-1]


def test_a_cycle_stepped_at_its_breakpoints_is_bit_identical(ssp_fmu_dir, tmp_path):
    """The probe system with an approach-hold-retract program instead of the oscillation,
    on libcosim at 0.5 s: the drainage outputs equal the direct solver with the velocity
    changed at the breakpoints (10, 15, 25 s), bit for bit."""
    from drainage_model.solver.stepper import DrainageSolver

    cycle = ("segments = [{velocity = 5.2e-08, duration = 10}, {hold = 5}, "
             "{to_position = 0, velocity = 5.2e-08}]")
    spec = dataclasses.replace(SYSTEMS[SYSTEM], description="approach-hold-retract cycle",
                               values={**SYSTEMS[SYSTEM].values, "motor_program": cycle})
    (archive,) = build_ssp(tmp_path, ssp_fmu_dir, systems=[spec], parameter_sets=["coarse"],
                           source_dir=None)
    res = run_system(archive, "libcosim", 0.5, "coarse", 30.0, timeout=600)
    program = _program(res)
    assert program.breakpoints(30.0).tolist() == [10.0, 15.0, 25.0]
    np.testing.assert_array_equal(res.applied["contact.drive_velocity"][1:],
                                  [program.segment_velocity(x) for x in res.time[:-1]])
    values, _bound = contact_values(res)
    solver = DrainageSolver.planned(drainage_scenario(values, program.velocity(0.0)))
    rows = [solver.outputs()]
    breaks = list(program.breakpoints(30.0))
    for x in res.time[1:]:
        while breaks and breaks[0] < x:
            solver.advance_to(float(breaks[0]))
            solver.set_drive_velocity(program.segment_velocity(breaks.pop(0)))
        solver.advance_to(float(x))
        rows.append(solver.outputs())
    for name in COMPARED:
        np.testing.assert_array_equal(res.variables[f"contact.{name}"],
                                      [getattr(r, name) for r in rows])
    force = res.variables["contact.hydrodynamic_force"]
    assert force[20] > 0 > force[40]  # approach at 10 s, retraction at 20 s
