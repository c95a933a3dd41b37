"""In-process tests of the FMU-side helpers (no FMU is built or loaded here).

The slave scripts are imported under *private* module names, because pythonfmu module names
are global per process: importing ``fmu_src/DriveMotor.py`` as ``DriveMotor`` would shadow the
copy inside the built FMU for the rest of the session.
"""

from __future__ import annotations

import importlib.util
import io
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from pythonfmu.enums import Fmi2Status

from drainage_model.cosim import fmi_support
from drainage_model.cosim.fmi_support import (
    STATE_FORMAT,
    FmuFatalError,
    GuardedSlave,
    decode_state,
    drainage_parameters,
    drainage_scenario,
    encode_state,
    guard_pythonfmu_exit,
)
from drainage_model.cosim.fmu_build import fmu_source_dir
from drainage_model.scenario.errors import ParameterError


def _load_slave(name: str):
    spec = importlib.util.spec_from_file_location(f"_inprocess_{name}",
                                                  fmu_source_dir() / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    dont_write, sys.dont_write_bytecode = sys.dont_write_bytecode, True  # keep fmu_src clean
    try:
        spec.loader.exec_module(module)
    finally:
        sys.dont_write_bytecode = dont_write
    return getattr(module, name)(instance_name="test")


def _vr(slave: GuardedSlave, name: str) -> int:
    return next(vr for vr, v in slave.vars.items() if v.name == name)


# ------------------------------------------------------------------------------ serialisation
def test_state_roundtrip_exact():
    state = {"x/a": np.linspace(0.0, 1.0, 7) ** 3, "flag": np.array(True),
             "name": np.array("layered"), "piv": np.arange(4, dtype=np.int32)}
    back = decode_state(encode_state("M", 1, state), "M", 1)
    assert set(back) == set(state)
    for key, value in state.items():
        assert back[key].dtype == value.dtype
        np.testing.assert_array_equal(back[key], value)


@pytest.mark.parametrize("mutate,message", [
    (lambda b: b[:20], "not a serialised"),
    (lambda b: b"", "not a serialised"),
])
def test_decode_refuses_damaged_bytes(mutate, message):
    blob = encode_state("M", 1, {"a": np.zeros(3)})
    with pytest.raises(ValueError, match=message):
        decode_state(mutate(blob), "M", 1)


def test_decode_refuses_wrong_model_version_and_tag():
    blob = encode_state("M", 1, {"a": np.zeros(3)})
    with pytest.raises(ValueError, match="belongs to model 'M'"):
        decode_state(blob, "Other", 1)
    with pytest.raises(ValueError, match="version"):
        decode_state(blob, "M", 2)
    buffer = io.BytesIO()
    np.savez(buffer, a=np.zeros(3))
    with pytest.raises(ValueError, match="format tag"):
        decode_state(buffer.getvalue(), "M", 1)


def test_decode_never_unpickles():
    buffer = io.BytesIO()
    np.savez(buffer, __format__=np.array(STATE_FORMAT), __model__=np.array("M"),
             __version__=np.array(1), evil=np.array([object()], dtype=object))
    with pytest.raises(ValueError, match="allow_pickle"):
        decode_state(buffer.getvalue(), "M", 1)


def test_encode_refuses_object_arrays():
    with pytest.raises(TypeError):
        encode_state("M", 1, {"a": np.array([{}], dtype=object)})


# ------------------------------------------------------------------------------ drainage table
def test_drainage_scenario_conventions():
    values = {p["name"]: p["start"] for p in drainage_parameters()}
    s = drainage_scenario(values, 50e-9)
    assert s.numerics.outer_radius is None  # 0 -> default 0.1 R
    assert s.protocol.drive_velocity == 50e-9
    values["coating.thickness"] = -1.0
    with pytest.raises(ParameterError, match="coating.thickness"):
        drainage_scenario(values, 50e-9)


# ------------------------------------------------------------------------------ slaves in-process
@pytest.fixture
def no_donation(monkeypatch):
    """In-process there is no pythonfmu error path to compensate: don't leak references."""
    monkeypatch.setattr(fmi_support, "_donate_references", lambda objects: None)


def test_guarded_callbacks_raise_only_to_report_fatal(no_donation, capsys):
    """Getters and setters never raise (an error is logged and the instance fails); the next
    do_step raises FmuFatalError, which pythonfmu turns into fmi2Fatal (the old contract
    returned False = fmi2Discard here, which fmpy.simulate_fmu took for a normal end)."""
    m = _load_slave("DriveMotor")
    # unknown value reference, wrong type, output set: logged, no exception
    assert m.get_real([999]) == [math.nan] or math.isnan(m.get_real([999])[0])
    assert m.set_boolean([_vr(m, "velocity")], [True]) is False
    assert m.failure is not None
    assert capsys.readouterr().err == ""  # reported when the master next asks for progress
    with pytest.raises(FmuFatalError, match="doStep refused: the instance is in the error"):
        m.do_step(0.0, 1.0)
    err = capsys.readouterr().err
    assert err.startswith("[ERROR] DriveMotor instance 'test': doStep refused: ")
    assert err.count("\n") == 1
    errors = [msg for msg in m.log_queue if msg.status == Fmi2Status.error]
    assert errors


def test_bad_parameter_raises_at_exit_initialization_mode(no_donation, capsys):
    m = _load_slave("CantileverSpring")
    m.set_real([_vr(m, "spring_constant")], [-3.0])
    m.setup_experiment(0.0)
    m.enter_initialization_mode()
    with pytest.raises(FmuFatalError, match="spring_constant = -3.0 N/m is invalid"):
        m.exit_initialization_mode()
    err = capsys.readouterr().err
    assert err.startswith("[ERROR] CantileverSpring instance 'test': "
                          "fmi2ExitInitializationMode failed: ParameterError: "
                          "spring_constant = -3.0 N/m is invalid")
    assert "Traceback" not in err  # the traceback is logged, not printed
    with pytest.raises(FmuFatalError):  # stays failed
        m.do_step(0.0, 1.0)


def test_refused_step_returns_false_and_prints(capsys):
    m = _load_slave("DriveMotor")
    assert m.do_step(0.0, 1.0) is False  # before initialisation: fmi2Discard, unchanged
    assert "call fmi2ExitInitializationMode first" in capsys.readouterr().err
    m.setup_experiment(0.0)
    m.enter_initialization_mode()
    assert m.exit_initialization_mode() is True
    assert m.do_step(0.0, -1.0) is False
    assert m.do_step(0.0, 1.0) is True


def test_zero_means_none_is_explained_in_the_error():
    values = {p["name"]: p["start"] for p in drainage_parameters()}
    values["numerics.radial_nodes"] = 10
    with pytest.raises(ParameterError) as info:
        drainage_scenario(values, 62e-9)
    assert str(info.value) == (
        "numerics.radial_nodes = 10 is invalid: must be >= 20 (valid range integers "
        "[20, 4000] or 0); 0 means chosen from numerics.accuracy")
    assert info.value.name == "numerics.radial_nodes" and info.value.value == 10
    values["numerics.radial_nodes"] = 0  # 0 = chosen from numerics.accuracy: valid
    assert drainage_scenario(values, 62e-9).numerics.radial_nodes is None


# ------------------------------------------------------------------------------ exit guard
def test_exit_guard_never_loads_a_library(tmp_path):
    """A pythonfmu library that is not loaded in this process is not found (RTLD_NOLOAD), so
    nothing is loaded or registered; odd resources values are refused without raising."""
    import pythonfmu

    binaries = tmp_path / "binaries" / "linux64"
    binaries.mkdir(parents=True)
    (tmp_path / "resources").mkdir()
    native = Path(pythonfmu.__file__).parent / "resources/binaries/linux64/libpythonfmu-export.so"
    shutil.copy(native, binaries / "Model.so")
    before = dict(fmi_support._EXIT_GUARDED)
    assert guard_pythonfmu_exit(str(tmp_path / "resources"), "Model") is False
    assert guard_pythonfmu_exit((tmp_path / "resources").as_uri(), "Model") is False
    maps = Path("/proc/self/maps")
    if maps.exists():
        assert str(binaries) not in maps.read_text()
    for resources in (None, "", "file:///no/such%20dir/resources", str(tmp_path), 123):
        assert guard_pythonfmu_exit(resources, "Model") is False
    assert fmi_support._EXIT_GUARDED == before


def test_exit_guard_is_a_no_op_off_linux(monkeypatch, tmp_path):
    monkeypatch.setattr(sys, "platform", "win32")
    assert guard_pythonfmu_exit(str(tmp_path / "resources"), "Model") is False


def test_exit_hook_only_in_the_main_thread():
    """The hook calls finalizePythonInterpreter only in the thread whose id is the process id
    (a Python host's main thread), never from another thread, and never raises."""
    import threading

    calls = []
    fmi_support._release_pythonfmu_state("x.so", lambda: calls.append("main"))
    thread = threading.Thread(target=fmi_support._release_pythonfmu_state,
                              args=("y.so", lambda: calls.append("thread")))
    thread.start()
    thread.join()

    def boom():
        raise OSError("gone")

    fmi_support._release_pythonfmu_state("z.so", boom)
    assert calls == ["main"]
    assert fmi_support._EXIT_RELEASED[-1:] == ["x.so"]
    fmi_support._EXIT_RELEASED.remove("x.so")


def test_log_escapes_percent():
    m = _load_slave("CantileverSpring")
    m.log("100% done")
    assert m.log_queue[-1].msg == "100%% done"


def test_drive_motor_in_process():
    m = _load_slave("DriveMotor")
    m.set_real([_vr(m, "ramp_time")], [4.0])
    m.setup_experiment(10.0)
    m.enter_initialization_mode()
    assert m.exit_initialization_mode() is True
    v = _vr(m, "drive_velocity")
    assert m.get_real([v]) == [0.0]
    assert m.do_step(10.0, 1.0)
    assert m.get_real([v]) == [pytest.approx(62e-9 / 4)]
    state = m._get_fmu_state()
    blob = type(m)._fmu_state_to_bytes(state)
    assert m.do_step(11.0, 5.0)
    assert m.get_real([v]) == [62e-9]
    assert m._set_fmu_state(type(m)._fmu_state_from_bytes(blob))
    assert m.time == 11.0 and m.get_real([v]) == [pytest.approx(62e-9 / 4)]


# ------------------------------------------------------ what an instantiation leaves behind
def test_repeated_resources_entries_leave_sys_path(monkeypatch, tmp_path):
    from drainage_model.cosim.fmu_process import drop_repeated_resources_path

    res = str(tmp_path / "resources")
    monkeypatch.setattr(sys, "path", [res, "/a", res, "/b", res])
    assert drop_repeated_resources_path(tmp_path.joinpath("resources").as_uri()) == 2
    assert sys.path == [res, "/a", "/b"]
    monkeypatch.setattr(sys, "path", ["/a", res, res])  # not the entry just inserted
    assert drop_repeated_resources_path(res) == 0
    assert sys.path == ["/a", res, res]
    assert drop_repeated_resources_path(None) == 0


def test_slave_script_is_forgotten_by_the_name_pythonfmu_imported(monkeypatch, tmp_path):
    from drainage_model.cosim.fmu_process import forget_slave_script

    res = tmp_path / "resources"
    res.mkdir()
    (res / "slavemodule.txt").write_text("_h24_script")
    (res / "_h24_script.py").write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(res))
    monkeypatch.setattr(sys, "dont_write_bytecode", True)
    import _h24_script  # noqa: F401

    assert forget_slave_script(str(tmp_path / "other")) is False  # no slavemodule.txt there
    assert "_h24_script" in sys.modules
    assert forget_slave_script(res.as_uri()) is True
    assert "_h24_script" not in sys.modules
    assert forget_slave_script(str(res)) is False  # nothing left to drop


def test_script_globals_get_a_reference_only_in_pythonfmus_second_execution():
    from drainage_model.cosim import fmu_process

    namespace: dict = {}
    before = sys.getrefcount(namespace)
    assert fmu_process.balance_script_globals(namespace, namespace) is False  # an import
    assert sys.getrefcount(namespace) == before
    assert fmu_process.balance_script_globals(namespace, {}) is True  # findClass's exec
    assert sys.getrefcount(namespace) == before + 1


@pytest.mark.parametrize("name", ["SoftContactDrainage", "DriveMotor", "CantileverSpring",
                                  "SphereInertia"])
def test_a_released_instance_is_freed_without_the_garbage_collector(name):
    """pythonfmu's fmi2FreeInstance only drops its reference: the instance (and its solver)
    must not be kept by reference cycles through its variables' getters and setters."""
    import gc
    import weakref

    slave = _load_slave(name)
    slave.get_real(list(slave.vars))  # every getter once
    gone = weakref.ref(slave)
    gc.disable()
    try:
        del slave
        assert gone() is None
    finally:
        gc.enable()
