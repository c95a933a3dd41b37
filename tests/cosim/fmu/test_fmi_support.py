"""In-process tests of the FMU-side helpers (no FMU is built or loaded here).

The slave scripts are imported under *private* module names, because pythonfmu module names
are global per process: importing ``fmu_src/DriveMotor.py`` as ``DriveMotor`` would shadow the
copy inside the built FMU for the rest of the session.
"""

from __future__ import annotations

import importlib.util
import io
import math
import sys

import numpy as np
import pytest
from pythonfmu.enums import Fmi2Status

from drainage_model.cosim.fmi_support import (
    STATE_FORMAT,
    GuardedSlave,
    decode_state,
    drainage_parameters,
    drainage_scenario,
    encode_state,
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
def test_guarded_callbacks_never_raise():
    m = _load_slave("DriveMotor")
    # unknown value reference, wrong type, output set: logged, no exception
    assert m.get_real([999]) == [math.nan] or math.isnan(m.get_real([999])[0])
    assert m.set_boolean([_vr(m, "velocity")], [True]) is False
    assert m.failure is not None
    assert m.do_step(0.0, 1.0) is False
    errors = [msg for msg in m.log_queue if msg.status == Fmi2Status.error]
    assert errors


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
