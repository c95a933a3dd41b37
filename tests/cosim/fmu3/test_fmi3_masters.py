"""JacobiMaster and AdaptiveMaster over FMI 3.0 FMUs (DriveMotor -> SoftContactDrainage ->
CantileverSpring -> DriveMotor), over FMI 2.0 ones and over a mix of both.

The constant-force tolerance is the one of the FMI 2.0 adaptive-master test (its derivation is in
tests/cosim/fmu/test_adaptive_master_fmus.py): the event bracket of ``1e-6 h`` shifts the
trajectory by about 1e-8 relative, 1e-6 leaves a factor 100 for the solver's restart. The FMI 3.0
FMUs run the same model cores as the FMI 2.0 ones, so the same bound applies. Jacobi over the two
FMI versions is compared bit for bit: same solver code, same calls, same process."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("fmpy")

from drainage_model.cosim.direct_reference import constant_force_reference  # noqa: E402
from drainage_model.cosim.event_master import AdaptiveMaster, Threshold  # noqa: E402
from drainage_model.cosim.fmi_master import (  # noqa: E402
    Component,
    JacobiMaster,
    MasterError,
    communication_points,
)
from drainage_model.cosim.fmi_support import NEVER  # noqa: E402
from drainage_model.cosim.fmu_parameters import drainage_parameters  # noqa: E402

COARSE = {"numerics.radial_nodes": 80, "numerics.rtol": 1e-5}
OUTPUTS = ("central_gap", "hydrodynamic_force", "surface_force", "spring_deflection",
           "separation", "minimum_gap", "minimum_gap_radius", "central_deformation")
STOP_FORCE = 150e-6  # N
CONNECTIONS = [
    ("motor.drive_velocity", "drainage.drive_velocity"),
    ("motor.motor_stop", "drainage.motor_stop"),
    ("drainage.hydrodynamic_force", "spring.hydrodynamic_force"),
    ("spring.stop_request", "motor.stop_request"),
]


def _components(motor, drainage, spring, stop_force, drainage_parameters=COARSE):
    return [Component("motor", motor, {"velocity": 62e-9}),
            Component("drainage", drainage, drainage_parameters),
            Component("spring", spring, {"spring_constant": 165.3, "stop_force": stop_force})]


def _units(fmus, stop_force=STOP_FORCE, **kw):
    return _components(fmus["DriveMotor"], fmus["SoftContactDrainage"],
                       fmus["CantileverSpring"], stop_force, **kw)


def _max_rel_diff(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def test_adaptive_master_over_fmi3_meets_the_constant_force_tolerance(fmus3):
    h, stop = 0.1, 60.0
    values = {p["name"]: p["start"] for p in drainage_parameters()} | COARSE
    t_stop, ref = constant_force_reference(values, communication_points(0.0, stop, h),
                                           STOP_FORCE, OUTPUTS)
    with AdaptiveMaster(_units(fmus3), CONNECTIONS,
                        events=[Threshold("drainage.hydrodynamic_force", STOP_FORCE)]) as m:
        res = m.run(stop, h)
        events = list(m.events)
    err = max(_max_rel_diff(res["drainage." + n], ref[n])
              for n in ("central_gap", "hydrodynamic_force"))
    print(f"adaptive master over FMI 3.0, h = {h} s: error {err:.3g}, event {events}")
    assert len(events) == 1 and abs(events[0] - t_stop) <= 1e-6 * h + 1e-9
    assert err <= 1e-6
    j = int(np.searchsorted(res["time"], events[0]))
    assert not res["motor.motor_stop"][j - 1] and res["motor.motor_stop"][j:].all()


def test_jacobi_over_fmi3_equals_jacobi_over_fmi2_bit_for_bit(fmus3, fmus2):
    record = [f"drainage.{n}" for n in OUTPUTS] + ["motor.drive_velocity",
                                                   "motor.motor_stop", "spring.stop_request"]
    runs = []
    for fmus in (fmus3, fmus2):
        with JacobiMaster(_units(fmus), CONNECTIONS) as m:
            runs.append(m.run(50.0, 0.5, record=record))
    r3, r2 = runs
    assert r3.keys() == r2.keys()
    for key in r2:
        np.testing.assert_array_equal(r3[key], r2[key], err_msg=key)
    assert r3["motor.motor_stop"][-1] and not r3["motor.motor_stop"][0]  # the stop happened


def test_mixed_fmi2_motor_and_fmi3_drainage_run_and_arrays_read_by_name(fmus3, fmus2):
    mixed = _components(fmus2["DriveMotor"], fmus3["SoftContactDrainage"],
                        fmus2["CantileverSpring"], NEVER,
                        drainage_parameters=COARSE | {"profile_points": 5})
    with JacobiMaster(mixed, CONNECTIONS) as m:
        res = m.run(2.0, 0.5)  # every scalar output; the arrays are not recorded
        drainage = m.instance("drainage")
        gap, radius = drainage.get(["gap_profile", "profile_radius"])
        apis = (m.instance("motor").api, drainage.api)
    with JacobiMaster(_units(fmus2, NEVER), CONNECTIONS) as m:
        ref = m.run(2.0, 0.5)
    assert apis == ("fmi2", "fmi3")
    assert "drainage.gap_profile" not in res and res.keys() == ref.keys()
    for key in ref:
        np.testing.assert_array_equal(res[key], ref[key], err_msg=key)
    assert gap.shape == radius.shape == (5,) and radius[0] == 0.0
    assert gap[0] == res["drainage.central_gap"][-1]  # r = 0 is a grid node


def test_fmi3_bad_parameter_names_the_component_and_the_log(fmus3):
    with pytest.raises(MasterError) as info:
        with JacobiMaster(_units(fmus3, drainage_parameters={"fluid.viscosity": -1.0}),
                          CONNECTIONS) as m:
            m.run(1.0, 0.5)
    text = str(info.value)
    assert text.startswith("drainage: fmi3ExitInitializationMode")
    assert "fluid.viscosity" in text and "-1.0" in text


def test_fmi3_units_declare_their_feedthrough(fmus3):
    """The adaptive master reads the direct dependencies: the spring's outputs depend on the
    force, the motor's on the stop request, the drainage outputs on no input."""
    from drainage_model.cosim.fmi3_instance import Fmi3Instance

    expected = {"CantileverSpring": {"deflection": ("hydrodynamic_force",)},
                "DriveMotor": {"drive_velocity": ("stop_request",), "motor_position": ()},
                "SoftContactDrainage": {"central_gap": (), "hydrodynamic_force": ()}}
    for name, deps in expected.items():
        inst = Fmi3Instance(Component(name, fmus3[name]), debug_logging=False)
        try:
            for output, inputs in deps.items():
                assert inst.dependencies[output] == inputs, (name, output)
            assert inst.kind(inst.outputs[0]) in ("Real", "Boolean")
        finally:
            inst.close()


def test_terminate_request_is_a_master_error_naming_the_component():
    """``fmi3DoStep`` returning ``terminateSimulation`` = true stops the master with the
    component, the call, the time and the log (a stand-in slave: our FMUs never ask)."""
    from drainage_model.cosim.fmi3_instance import Fmi3Instance

    class Slave:
        def doStep(self, t, h):
            return (False, True, False, t)

    unit = Fmi3Instance.__new__(Fmi3Instance)
    unit.name, unit.api, unit.messages, unit.fmu = "plant", "fmi3", ["limit reached"], Slave()
    master = JacobiMaster([], [])
    master.time = 2.5
    with pytest.raises(MasterError) as info:
        master._call(unit, "fmi2DoStep", unit.do_step, 2.5, 0.5)
    text = str(info.value)
    assert text.startswith("plant: fmi3DoStep at t = 2.5 s failed: fmi3DoStep asked to "
                           "terminate the simulation")
    assert "limit reached" in text
