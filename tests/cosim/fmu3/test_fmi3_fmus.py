"""FMI 3.0 FMUs (pythonfmu3) run by fmpy: validation, bit-identity of the scalar outputs with
the direct solver and with the FMI 2.0 FMU, FMU state round trip, the profile arrays, and a
fatal error reported through the FMI 3.0 status and log.

Bit-identity is exact by construction: the FMUs run the same solver code on the same
scenario, with the same communication points, in this process."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")

from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402

SCALARS = ("central_gap", "hydrodynamic_force", "surface_force", "spring_deflection",
           "separation", "minimum_gap", "minimum_gap_radius", "central_deformation")
STEP, STEPS = 0.5, 4


def _direct_solver():
    """The direct solver of the FMU's default scenario (Fig. 4b parameters, 62 nm/s)."""
    from drainage_model.cosim.fmu_parameters import drainage_parameters, drainage_scenario
    from drainage_model.solver.stepper import DrainageSolver

    values = {p["name"]: p["start"] for p in drainage_parameters()}
    return DrainageSolver.planned(drainage_scenario(values, 62e-9))


class _Slave:
    """A low-level fmpy FMI 3.0 instance with its log collected in ``messages``."""

    def __init__(self, path, name="instance"):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []

        def logger(env, status, category, message):
            self.messages.append((int(status), message.decode(errors="replace")))

        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=True, logMessage=logger)

    def floats(self, *names, n=None):
        return self.fmu.getFloat64([self.vr[k] for k in names], nValues=n)

    def close(self):
        try:
            self.fmu.terminate()
        finally:
            self.fmu.freeInstance()
            shutil.rmtree(self.dir, ignore_errors=True)


def test_fmi3_fmus_validate(fmus3):
    from fmpy.validation import validate_fmu

    assert set(fmus3) == {"SoftContactDrainage", "DriveMotor", "CantileverSpring"}
    for path in fmus3.values():
        assert validate_fmu(str(path)) == []
        assert read_model_description(str(path)).fmiVersion == "3.0"


def test_same_interface_as_fmi2(fmus3, drainage_fmu2):
    """Same parameter/input/output names, units and ranges as the FMI 2.0 FMU (FMI 3.0 adds
    the independent ``time``, the structural ``profile_points`` and the three arrays)."""
    def table(path):
        return {v.name: (v.causality, v.unit, v.min, v.max)
                for v in read_model_description(str(path)).modelVariables}

    t2, t3 = table(drainage_fmu2), table(fmus3["SoftContactDrainage"])
    extra = {"time", "profile_points", "profile_radius", "gap_profile", "pressure_profile"}
    assert set(t3) - set(t2) == extra
    for name, row in t2.items():
        assert t3[name] == row, name


def test_scalars_bit_identical_to_direct_solver_and_fmi2(fmus3, drainage_fmu2):
    out = ["time", *SCALARS]
    r3 = simulate_fmu(str(fmus3["SoftContactDrainage"]), stop_time=STEP * STEPS,
                      output_interval=STEP, output=out)
    r2 = simulate_fmu(str(drainage_fmu2), stop_time=STEP * STEPS, output_interval=STEP,
                      output=out)
    solver = _direct_solver()
    for row3, row2 in zip(r3, r2, strict=True):
        solver.advance_to(float(row3["time"]))
        direct = solver.outputs()
        for name in SCALARS:
            assert row3[name] == getattr(direct, name), name
            assert row3[name] == row2[name], name
    assert r3["hydrodynamic_force"][-1] > 0.0  # the film did build up a pressure


def test_profile_arrays_equal_direct_solver_profile(fmus3):
    n = 7
    s = _Slave(fmus3["SoftContactDrainage"])
    try:
        s.fmu.setUInt64([s.vr["profile_points"]], [n])
        s.fmu.enterInitializationMode(startTime=0.0)
        s.fmu.exitInitializationMode()
        solver = _direct_solver()
        for k in range(STEPS):  # the same communication points as the FMU
            s.fmu.doStep(k * STEP, STEP)
            solver.advance_to((k + 1) * STEP)
        r = np.array(s.floats("profile_radius", n=n))
        h = np.array(s.floats("gap_profile", n=n))
        p = np.array(s.floats("pressure_profile", n=n))
    finally:
        s.close()
    r_nodes, h_nodes, p_nodes, _ = solver.profile_at(solver.t, solver.state_vector)
    assert r[0] == 0.0 and r[-1] == r_nodes[-1] and r.size == n
    np.testing.assert_array_equal(h, np.interp(r, r_nodes, h_nodes))
    np.testing.assert_array_equal(p, np.interp(r, r_nodes, p_nodes))
    assert h[0] == solver.outputs().central_gap  # r = 0 is a grid node
    assert p[0] > p[-1] == 0.0  # pressure peaks at the centre, p(r_max) = 0


def test_state_round_trip_bit_identical_and_crafted_state_refused(fmus3):
    s = _Slave(fmus3["SoftContactDrainage"])
    try:
        s.fmu.enterInitializationMode(startTime=0.0)
        s.fmu.exitInitializationMode()
        s.fmu.doStep(0.0, STEP)
        blob = s.fmu.serializeFMUState(s.fmu.getFMUState())
        assert blob[:2] == b"PK"  # an .npz archive, not JSON or pickle
        first = []
        for k in (1, 2):
            s.fmu.doStep(k * STEP, STEP)
            first.append(s.floats(*SCALARS))
        s.fmu.setFMUState(s.fmu.deserializeFMUState(blob))
        again = []
        for k in (1, 2):
            s.fmu.doStep(k * STEP, STEP)
            again.append(s.floats(*SCALARS))
        assert again == first

        # a well-formed archive of this model with a foreign entry, and a non-archive
        from drainage_model.cosim.fmu_state import encode_state

        crafted = encode_state("SoftContactDrainage", 1, {"x/evil": np.zeros(3)})
        for bad in (crafted, b"PK" + bytes(200)):
            s.fmu.setFMUState(s.fmu.deserializeFMUState(bad))
            with pytest.raises(fmpy.fmi1.FMICallException):
                s.fmu.doStep(3 * STEP, STEP)  # the instance refused the state: failed
            # a valid saved state brings the instance back, bit for bit
            s.fmu.setFMUState(s.fmu.deserializeFMUState(blob))
            s.fmu.doStep(STEP, STEP)
            assert s.floats(*SCALARS) == first[0]
        logged = "\n".join(m for status, m in s.messages if status >= 3)
        assert "state keys do not match" in logged and "x/evil" in logged
    finally:
        s.close()


def test_bad_parameter_is_fatal_with_its_name_in_the_log(fmus3):
    s = _Slave(fmus3["SoftContactDrainage"], "bad")
    try:
        s.fmu.setFloat64([s.vr["fluid.viscosity"]], [-1.0])
        s.fmu.enterInitializationMode(startTime=0.0)
        with pytest.raises(fmpy.fmi1.FMICallException) as info:
            s.fmu.exitInitializationMode()
        assert info.value.status >= 3  # fmi3Error or fmi3Fatal
        logged = "\n".join(m for status, m in s.messages if status >= 3)
        assert "fluid.viscosity" in logged and "-1.0" in logged
    finally:
        s.fmu.freeInstance()
        shutil.rmtree(s.dir, ignore_errors=True)


def test_motor_and_spring_run(fmus3):
    r = simulate_fmu(str(fmus3["DriveMotor"]), stop_time=1.0, output_interval=0.5,
                     start_values={"velocity": 1e-7, "stop_time": 0.6})
    assert list(r["drive_velocity"]) == [1e-7, 1e-7, 0.0]
    r = simulate_fmu(str(fmus3["CantileverSpring"]), stop_time=1.0, output_interval=0.5,
                     start_values={"spring_constant": 100.0})
    assert list(r["deflection"]) == [0.0, 0.0, 0.0]


def test_failed_step_is_fmi3_error_with_the_reason_logged(fmus3):
    s = _Slave(fmus3["SoftContactDrainage"], "budget")
    try:
        s.fmu.setInt64([s.vr["numerics.max_steps"]], [2])
        s.fmu.enterInitializationMode(startTime=0.0)
        s.fmu.exitInitializationMode()
        for _ in range(2):  # the failure is sticky
            with pytest.raises(fmpy.fmi1.FMICallException) as info:
                s.fmu.doStep(0.0, 10.0)
            assert info.value.status == 3  # fmi3Error: the instance may still be freed
        assert s.floats("central_gap") == [pytest.approx(float("nan"), nan_ok=True)]
        assert any("numerics.max_steps = 2" in m for status, m in s.messages if status == 3)
    finally:
        s.close()
