"""Motor programs of a protocol: the shorthand, segments, recorded trajectories and an
oscillation (``drainage_model.scenario.motor_program``), and the new ``[protocol]`` keys in
TOML files, the Python API, flat (sweep) maps and CSV headers."""

from __future__ import annotations

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
import pytest

from drainage_model.scenario.csv_io import read_scenario_header, write_timeseries
from drainage_model.scenario.errors import ParameterError, ScenarioFileError
from drainage_model.scenario.motor_program import (
    SLOPE_RTOL,
    MotorProgram,
    motor_program_for,
    program_from_toml,
    protocol_from_program_text,
    read_trajectory_csv,
)
from drainage_model.scenario.parameters import (
    DEFAULT_DRIVE_VELOCITY,
    Apparatus,
    Oscillation,
    Protocol,
    Scenario,
    segment_breakpoints,
)
from drainage_model.scenario.toml_io import (
    flatten_scenario,
    load_scenario,
    parameter_specs,
    scenario_from_dict,
    scenario_from_flat,
    scenario_to_dict,
    scenario_to_toml,
    tomllib,
)

V = 62e-9
TIMES = np.linspace(0.0, 120.0, 961)  # every 0.125 s, breakpoints included

#: approach 30 s at 62 nm/s, hold 10 s, retract at 100 nm/s to 0, hold 5 s
CYCLE = [{"velocity": "62 nm/s", "duration": "30 s"}, {"hold": "10 s"},
         {"to_position": "0 nm", "velocity": "100 nm/s"}, {"hold": "5 s"}]


def _write(tmp_path: Path, name: str, text: str, newline: str = "\n",
           encoding: str = "utf-8") -> Path:
    path = tmp_path / name
    with open(path, "w", encoding=encoding, newline=newline) as fh:
        fh.write(text)
    return path


# ------------------------------------------------------------------------------ shorthand
@pytest.mark.parametrize("stop", [None, 50.0, 0.0, 130.0])
def test_shorthand_is_todays_motion_exactly(stop):
    """X = V t, then V t_stop: the very floats the protocol run computes today
    (``protocol_run.xm``), one breakpoint at the stop time."""
    m = motor_program_for(Protocol(drive_velocity=V, motor_stop_time=stop))
    for t in TIMES:
        today = V * stop if stop is not None and t > stop else V * t
        if stop == 0.0:
            today = 0.0
        assert m.program_position(float(t)) == today
        assert m.position(float(t)) == today  # no oscillation: the same
        moving = stop is None or t < stop
        assert m.velocity(float(t)) == (V if moving else 0.0)
    if stop is None:
        assert m.times.tolist() == [0.0] and m.velocities.tolist() == [V]
    elif stop == 0.0:
        assert m.times.tolist() == [0.0] and m.velocities.tolist() == [0.0]
    else:
        assert m.times.tolist() == [0.0, stop]
        assert m.positions.tolist() == [0.0, V * stop]
        assert m.velocities.tolist() == [V, 0.0]
    expected = [] if stop in (None, 0.0, 130.0) else [stop]
    assert m.breakpoints(120.0).tolist() == expected


def test_shorthand_without_velocity_has_no_breakpoint():
    m = motor_program_for(Protocol(drive_velocity=0.0, motor_stop_time=50.0))
    assert m.times.tolist() == [0.0] and m.breakpoints(120.0).size == 0
    assert m.position(80.0) == 0.0


# ------------------------------------------------------------------------------- segments
def test_approach_hold_retract_cycle():
    p = Protocol(segments=CYCLE, end_time=100.0)
    assert p.program_kind == "segments"
    assert p.segments == (("velocity", V, 30.0), ("hold", 10.0), ("to_position", 0.0, 1e-7),
                          ("hold", 5.0))
    m = motor_program_for(p)
    x30 = 0.0 + V * 30.0
    t_back = 40.0 + x30 / 1e-7  # 58.6 s
    assert m.times.tolist() == [0.0, 30.0, 40.0, t_back]  # the final hold merges
    assert m.velocities.tolist() == [V, 0.0, -1e-7, 0.0]
    assert m.positions[1] == x30 and m.positions[2] == x30
    assert abs(m.positions[3]) < 1e-20  # back at 0 to rounding
    assert m.breakpoints(100.0).tolist() == [30.0, 40.0, t_back]
    assert m.breakpoints(40.0).tolist() == [30.0]  # strictly inside (0, t_end)
    for t in (0.0, 12.5, 29.999):
        assert m.position(t) == V * t
    assert m.position(35.0) == x30
    assert m.position(45.0) == x30 + -1e-7 * (45.0 - 40.0)
    assert m.position(90.0) == m.positions[3]  # holds after the program
    # the right derivative: at a breakpoint the new segment's velocity
    assert m.velocity(30.0) == 0.0 and m.velocity(np.nextafter(30.0, 0.0)) == V
    assert m.velocity(40.0) == -1e-7 and m.segment_velocity(t_back) == 0.0
    # arrays evaluate element by element
    np.testing.assert_array_equal(m.position(np.array([12.5, 35.0])), [V * 12.5, x30])


def test_positions_accumulate_like_a_velocity_driven_motor():
    """x_{k+1} = x_k + v_k (t_{k+1} - t_k): what the stepper's set_drive_velocity chain
    computes, so a solver (or FMU) driven at the breakpoints moves bit for bit alike."""
    segs = [{"velocity": 3.3e-8, "duration": 0.7}, {"velocity": -1.1e-8, "duration": 1.3},
            {"velocity": 7.7e-9, "duration": 2.9}]
    m = motor_program_for(Protocol(segments=segs))
    x_seg, t_seg = 0.0, 0.0
    for k in range(1, m.times.size):
        x_seg = x_seg + m.velocities[k - 1] * (m.times[k] - t_seg)
        t_seg = m.times[k]
        assert m.positions[k] == x_seg


def test_breakpoints_without_a_velocity_change_are_dropped():
    p = Protocol(segments=[{"velocity": V, "duration": 10}, {"velocity": V, "duration": 20},
                           {"hold": 5}, {"velocity": 0.0, "duration": 5}])
    m = motor_program_for(p)
    assert m.times.tolist() == [0.0, 30.0] and m.velocities.tolist() == [V, 0.0]
    assert m.program_position(25.0) == V * 25.0  # one segment from 0: x = 0 + V t


def test_to_position_takes_the_sign_from_the_direction():
    for given in (50e-9, -50e-9):  # the magnitude is used
        p = Protocol(segments=[{"to_position": "-100 nm", "velocity": given},
                               {"to_position": "200 nm", "velocity": "25 nm/s"}])
        assert p.segments == (("to_position", -1e-7, 5e-8), ("to_position", 2e-7, 2.5e-8))
        m = motor_program_for(p)
        assert m.velocities.tolist() == [-5e-8, 2.5e-8, 0.0]
        assert m.times.tolist() == [0.0, 2.0, 14.0]
        assert m.positions[1] == pytest.approx(-1e-7, rel=1e-15)
        assert m.positions[2] == pytest.approx(2e-7, rel=1e-15)


@pytest.mark.parametrize(("segments", "name", "fragment"), [
    ([{"to_position": "10 nm", "velocity": 0}], "protocol.segments[0].velocity",
     "must not be 0 m/s"),
    ([{"to_position": 0.0, "velocity": 1e-8}], "protocol.segments[0].to_position",
     "must differ from the motor position X = 0.0 m"),
    ([{"velocity": V, "duration": 0}], "protocol.segments[0].duration", "must be > 0 s"),
    ([{"hold": "-1 s"}], "protocol.segments[0].hold", "must be > 0 s"),
    ([{"hold": 1}, {"velocity": V}], "protocol.segments[1].duration", "must be given"),
    ([{"hold": 1, "velocity": V}], "protocol.segments[0].velocity", "is not a key of a 'hold'"),
    ([{"speed": 1}], "protocol.segments[0]", "a segment is one of the valid forms"),
    ([{"velocity": "1 nm", "duration": 1}], "protocol.segments[0].velocity",
     "has dimension [length]"),
    ([{"velocity": math.nan, "duration": 1}], "protocol.segments[0].velocity", "not NaN"),
    ([{"hold": math.inf}], "protocol.segments[0].hold", "must be finite"),
    ("30 s", "protocol.segments", "must be a list of segments"),
])
def test_bad_segments_name_the_key(segments, name, fragment):
    with pytest.raises(ParameterError) as info:
        Protocol(segments=segments)
    assert info.value.name == name and fragment in str(info.value), str(info.value)


@pytest.mark.parametrize(("kwargs", "name"), [
    ({"segments": CYCLE, "drive_velocity": 50e-9}, "protocol.drive_velocity"),
    ({"segments": CYCLE, "motor_stop_time": 10.0}, "protocol.motor_stop_time"),
    ({"segments": CYCLE, "trajectory": "motor.csv"}, "protocol.trajectory"),
    ({"trajectory": "motor.csv", "drive_velocity": 0.0}, "protocol.drive_velocity"),
    ({"trajectory": "motor.csv", "motor_stop_time": 0.0}, "protocol.motor_stop_time"),
])
def test_programs_are_mutually_exclusive(kwargs, name):
    with pytest.raises(ParameterError) as info:
        Protocol(**kwargs)
    assert info.value.name == name and "cannot be combined with" in str(info.value)


def test_protocol_stays_frozen_hashable_and_replace_revalidates():
    p = Protocol(segments=CYCLE, oscillation={"amplitude": "1 nm", "frequency": "10 Hz"})
    assert hash(p) == hash(dataclasses.replace(p))
    assert dataclasses.replace(p, end_time=200.0).segments == p.segments
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.segments = ()  # type: ignore[misc]
    with pytest.raises(ParameterError, match="protocol.drive_velocity"):
        dataclasses.replace(p, drive_velocity=1e-8)
    assert dataclasses.replace(p, segments=()).program_kind == "constant"
    # the stored form (tuples) and lists of it (a CSV header) are accepted back
    assert Protocol(segments=[list(s) for s in p.segments]).segments == p.segments


def test_a_free_sphere_has_no_motor_program():
    free = Apparatus(spring_constant=None, mass=1e-3)
    for key, value in (("segments", CYCLE), ("trajectory", "m.csv"),
                       ("oscillation", Oscillation(1e-9, 1.0))):
        with pytest.raises(ParameterError) as info:
            v = 0.0 if key == "oscillation" else DEFAULT_DRIVE_VELOCITY
            Scenario(apparatus=free, protocol=Protocol(drive_velocity=v, **{key: value}))
        assert info.value.name == f"protocol.{key}" and "no motor" in str(info.value)
    with pytest.raises(ParameterError, match="protocol.segments = .* no motor"):
        scenario_from_dict({"apparatus": {"spring_constant": "none", "mass": "1 g"},
                            "protocol": {"segments": CYCLE}})


# ---------------------------------------------------------------------------- oscillation
def test_oscillation_position_and_velocity_are_the_formula_bit_for_bit():
    osc = Oscillation(amplitude="1 nm", frequency="10 Hz", phase="30 deg")
    assert (osc.amplitude, osc.frequency) == (1e-9, 10.0)
    assert osc.phase == float(f"{math.pi / 6:.15g}")  # converted units: 15 digits
    p = Protocol(segments=CYCLE, oscillation=osc)
    m = motor_program_for(p)
    base = motor_program_for(dataclasses.replace(p, oscillation=None))
    assert m.breakpoints(120.0).tolist() == base.breakpoints(120.0).tolist()  # smooth
    omega = 2.0 * math.pi * 10.0
    assert osc.angular_frequency == omega
    for t in TIMES:
        t = float(t)
        osc_x = 1e-9 * math.sin(omega * t + osc.phase)
        osc_v = 1e-9 * omega * math.cos(omega * t + osc.phase)
        assert m.oscillation_position(t) == osc_x
        assert m.oscillation_velocity(t) == osc_v
        assert m.position(t) == base.program_position(t) + osc_x
        assert m.velocity(t) == base.segment_velocity(t) + osc_v
        assert m.program_position(t) == base.program_position(t)
    assert m.position(0.0) == 1e-9 * math.sin(osc.phase)  # X(0) = a sin(phase)
    # the velocity is the derivative of the position (central differences, smooth part)
    t, dt = 12.3, 1e-6
    fd = (m.position(t + dt) - m.position(t - dt)) / (2 * dt)
    assert fd == pytest.approx(m.velocity(t), rel=1e-6)
    assert m.speed_scale == pytest.approx(1e-7 + 1e-9 * omega)


def test_oscillation_on_the_shorthand():
    p = Protocol(oscillation={"amplitude": 2e-9, "frequency": 0.2})
    m = motor_program_for(p)
    w = 2.0 * math.pi * 0.2
    assert m.position(3.0) == V * 3.0 + 2e-9 * math.sin(w * 3.0 + 0.0)
    assert m.velocity(3.0) == V + 2e-9 * w * math.cos(w * 3.0 + 0.0)


@pytest.mark.parametrize(("value", "name", "fragment"), [
    ({"amplitude": 0.0, "frequency": 1.0}, "protocol.oscillation.amplitude", "must be > 0 m"),
    ({"amplitude": 1e-9, "frequency": -1.0}, "protocol.oscillation.frequency", "> 0 Hz"),
    ({"amplitude": 1e-9}, "protocol.oscillation.frequency", "must be given"),
    ({"amplitude": "1 nm", "frequency": "1 nm"}, "protocol.oscillation.frequency",
     "has dimension [length]"),
    ({"amplitude": 1e-9, "frequency": 1.0, "phase": math.inf}, "protocol.oscillation.phase",
     "finite"),
    ({"amplitude": 1e-9, "frequency": 1.0, "fase": 0}, "protocol.oscillation.fase",
     "is not a key"),
    ("1 nm", "protocol.oscillation", "must be a table"),
])
def test_bad_oscillation_names_the_key(value, name, fragment):
    with pytest.raises(ParameterError) as info:
        Protocol(oscillation=value)
    assert info.value.name == name and fragment in str(info.value), str(info.value)


# ---------------------------------------------------------------------------- trajectories
def test_position_trajectory_with_units(tmp_path):
    path = _write(tmp_path, "motor.csv", "time [s],position [nm],note\n0,0,start\n"
                  "10,620,a\n20,620,b\n30,0,c\n")
    t, x = read_trajectory_csv(path)
    np.testing.assert_array_equal(t, [0.0, 10.0, 20.0, 30.0])
    np.testing.assert_allclose(x, [0.0, 6.2e-7, 6.2e-7, 0.0], rtol=1e-15)
    m = motor_program_for(Protocol(trajectory=str(path)))
    assert m.times.tolist() == [0.0, 10.0, 20.0, 30.0]
    np.testing.assert_allclose(m.velocities, [6.2e-8, 0.0, -6.2e-8, 0.0], rtol=1e-14)
    assert m.position(5.0) == pytest.approx(3.1e-7, rel=1e-14)
    assert m.position(40.0) == m.positions[-1]  # holds after the last row


def test_velocity_trajectory_is_held_row_to_row(tmp_path):
    path = _write(tmp_path, "v.csv", "time [min],velocity [nm/s]\n0,62\n0.5,62\n1,-31\n"
                  "1.5,0\n2,99\n")
    p = Protocol(trajectory=str(path), trajectory_interpolation="previous")
    m = motor_program_for(p)
    # equal rows merge; the last row ends the record (the motor holds after it)
    assert m.times.tolist() == [0.0, 60.0, 90.0]
    assert m.velocities.tolist() == [6.2e-8, -3.1e-8, 0.0]
    assert m.positions.tolist() == [0.0, 6.2e-8 * 60.0, 6.2e-8 * 60.0 + -3.1e-8 * 30.0]
    t, x = read_trajectory_csv(path, "previous")
    np.testing.assert_array_equal(t, [0.0, 30.0, 60.0, 90.0, 120.0])
    np.testing.assert_allclose(x, [0.0, 1.86e-6, 3.72e-6, 2.79e-6, 2.79e-6], rtol=1e-15)


@pytest.mark.parametrize("form", ["bom_crlf_semicolon", "tab_quoted", "comment_units"])
def test_spreadsheet_quirks(tmp_path, form):
    if form == "bom_crlf_semicolon":
        path = _write(tmp_path, "m.csv", "time [s];position [nm]\n# exported\n0;0\n\n10;620\n"
                      ";\n", newline="\r\n", encoding="utf-8-sig")
    elif form == "tab_quoted":
        path = _write(tmp_path, "m.csv", '"time [s]"\t"position [um]"\n0\t0\n10\t0.62\n')
    else:  # bare names with a units comment, as this package's timeseries.csv has
        path = _write(tmp_path, "m.csv", "# units: time [s], motor_position [m]\n"
                      "time,motor_position\n0,0\n10,6.2e-07\n")
    t, x = read_trajectory_csv(path)
    np.testing.assert_array_equal(t, [0.0, 10.0])
    assert x[1] == pytest.approx(6.2e-7, rel=1e-15)


def test_a_constant_velocity_trajectory_is_the_constant_velocity_program(tmp_path):
    """V t written row by row (%.17g, in nm) merges into one segment: the same program as
    the shorthand stopped at the last row, positions equal to rounding."""
    times = np.arange(0.0, 120.5, 0.5)
    text = "time [s],position [nm]\n" + "".join(
        f"{t:.17g},{V * t * 1e9:.17g}\n" for t in times)
    path = _write(tmp_path, "cv.csv", text)
    got = motor_program_for(Protocol(trajectory=str(path)))
    want = motor_program_for(Protocol(drive_velocity=V, motor_stop_time=120.0))
    assert got.times.tolist() == want.times.tolist() == [0.0, 120.0]
    np.testing.assert_allclose(got.velocities, want.velocities, rtol=1e-14, atol=0)
    np.testing.assert_allclose(got.positions, want.positions, rtol=1e-14, atol=0)
    for t in (0.0, 33.3, 119.9):
        assert got.position(t) == pytest.approx(want.position(t), rel=1e-14, abs=1e-30)
    # noise just above SLOPE_RTOL keeps a breakpoint
    bent = text.replace(f"60,{V * 60e9:.17g}", f"60,{V * 60e9 * (1 + 1e-6):.17g}")
    assert motor_program_for(Protocol(trajectory=_write(tmp_path, "b.csv", bent))
                             ).times.tolist() == [0.0, 59.5, 60.0, 60.5, 120.0]
    assert SLOPE_RTOL == 1e-9


@pytest.mark.parametrize(("text", "fragments"), [
    ("time [s],position [nm]\n0,0\n2,1\n1,2\n",
     ["line 4", "time 1.0 s is before the time of line 3 (2.0 s)", "strictly increasing"]),
    ("time [s],position [nm]\n0,0\n2,1\n2,2\n",
     ["line 4", "time 2.0 s repeats the time of line 3", "duplicate"]),
    ("time [s],position [nm]\n0,0\n1,nan\n",
     ["line 3", "column 'position [nm]'", "'nan' is not a finite number"]),
    ("time [s],position [nm]\n0,0\n1,\n",
     ["line 3", "column 'position [nm]'", "empty cell"]),
    ("time [s],pos [nm]\n0,0\n1,1\n", ["missing column 'position'", "pos [nm]"]),
    ("t [s],position [nm]\n0,0\n1,1\n", ["missing column 'time'"]),
    ("time [s],position [nm/s]\n0,0\n1,1\n",
     ["column 'position [nm/s]'", "unit [nm/s]", "has dimension [length] / [time]",
      "a length column"]),
    ("time [m],position [nm]\n0,0\n1,1\n", ["column 'time [m]'", "unit [m]"]),
    ("time [s],position [furlongs_per_x]\n0,0\n1,1\n", ["cannot be parsed"]),
    ("time,position [nm]\n0,0\n1,1\n", ["no unit for column 'time'", "'time [s]'"]),
    ("time [s],position [nm]\n1,0\n2,1\n", ["line 2", "the first time is 1.0 s"]),
    ("time [s],position [nm]\n0,5\n2,1\n", ["line 2", "the first position is 5e-09 m",
                                            "subtract the first value"]),
    ("time [s],position [nm]\n0,0\n", ["1 data rows", "at least 2"]),
    ("time [s],velocity [nm/s]\n0,1\n1,1\n",
     ["missing column 'position'", "set protocol.trajectory_interpolation = 'previous'"]),
    ("time [s],position [nm],motor_position [nm]\n0,0,0\n1,1,1\n", ["both a position"]),
    ("time [s],position [nm]\n0,0\n1,2,5\n", ["line 3 has 3 fields"]),
    ("time [s],position [nm]\n0,0\n1,2,5\n", ["line 3 has 3 fields"]),
])
def test_trajectory_errors_name_file_line_and_value(tmp_path, text, fragments):
    path = _write(tmp_path, "bad.csv", text)
    with pytest.raises(ParameterError) as info:
        motor_program_for(Protocol(trajectory=str(path)))
    message = str(info.value)
    assert info.value.name == "protocol.trajectory" and str(path) in message, message
    for fragment in fragments:
        assert fragment in message, message
    assert "\n" not in message


def test_trajectory_errors_for_a_velocity_column_and_a_missing_file(tmp_path):
    path = _write(tmp_path, "p.csv", "time [s],position [nm]\n0,0\n1,1\n")
    with pytest.raises(ParameterError, match="missing column 'velocity'.*set protocol."
                       "trajectory_interpolation = 'linear'"):
        read_trajectory_csv(path, "previous")
    with pytest.raises(ParameterError, match=r"no_such\.csv: cannot read the file"):
        motor_program_for(Protocol(trajectory=str(tmp_path / "no_such.csv")))
    with pytest.raises(ParameterError, match="protocol.trajectory_interpolation"):
        read_trajectory_csv(path, "cubic")


# --------------------------------------------------------------------- files and flat maps
def test_toml_round_trip_and_relative_trajectory(tmp_path, monkeypatch):
    (tmp_path / "data").mkdir()
    _write(tmp_path / "data", "motor.csv", "time [s],position [nm]\n0,0\n10,100\n")
    scenario_file = _write(tmp_path, "case.toml", """
[protocol]
end_time = "60 s"
trajectory = "data/motor.csv"
oscillation = {amplitude = "1 nm", frequency = "2 Hz", phase = "0.5 rad"}
""")
    monkeypatch.chdir(tmp_path / "data")  # resolved against the file's folder, not the cwd
    s = load_scenario(scenario_file)
    assert s.protocol.trajectory == str(tmp_path / "data" / "motor.csv")
    assert s.protocol.oscillation == Oscillation(1e-9, 2.0, 0.5)
    assert motor_program_for(s.protocol).times.tolist() == [0.0, 10.0]
    text = scenario_to_toml(s)
    assert scenario_from_dict(tomllib.loads(text)) == s
    cycle = dataclasses.replace(s, protocol=Protocol(segments=CYCLE, end_time=60.0))
    table = scenario_to_dict(cycle)["protocol"]
    assert table["segments"] == [{"velocity": V, "duration": 30.0}, {"hold": 10.0},
                                 {"to_position": 0.0, "velocity": 1e-7}, {"hold": 5.0}]
    assert scenario_from_dict(tomllib.loads(scenario_to_toml(cycle))) == cycle
    # the Python API resolves against the working directory
    assert Protocol(trajectory="x.csv").trajectory == str(tmp_path / "data" / "x.csv")


def test_segments_in_a_scenario_file(tmp_path):
    path = _write(tmp_path, "cycle.toml", """
[protocol]
end_time = "100 s"
segments = [
  {velocity = "62 nm/s", duration = "30 s"},
  {hold = "10 s"},
  {to_position = "0 nm", velocity = "100 nm/s"},
]
""")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = load_scenario(path)
    assert s.protocol.segments[0] == ("velocity", V, 30.0)
    bad = _write(tmp_path, "bad.toml", "[protocol]\nsegments = [{hold = \"-1 s\"}]\n")
    with pytest.raises(ParameterError, match=r"bad\.toml: protocol\.segments\[0\]\.hold"):
        load_scenario(bad)
    bad = _write(tmp_path, "bad2.toml", "[protocol]\ndrive_velocity = \"10 nm/s\"\n"
                 "segments = [{hold = \"1 s\"}]\n")
    with pytest.raises(ParameterError, match="protocol.drive_velocity .* cannot be combined"):
        load_scenario(bad)


def test_flat_keys_round_trip_and_sweep_members():
    s = dataclasses.replace(Scenario.default(), protocol=Protocol(
        segments=CYCLE, oscillation={"amplitude": "1 nm", "frequency": "10 Hz"}))
    flat = flatten_scenario(s)
    assert flat["protocol.segments"] == s.protocol.segments
    assert flat["protocol.trajectory"] is None
    assert flat["protocol.trajectory_interpolation"] == "linear"
    assert (flat["protocol.oscillation.amplitude"], flat["protocol.oscillation.frequency"],
            flat["protocol.oscillation.phase"]) == (1e-9, 10.0, 0.0)
    assert "protocol.oscillation" not in flat
    assert list(flat) == [spec.name for spec in parameter_specs()]
    specs = {spec.name: spec for spec in parameter_specs()}
    assert specs["protocol.oscillation.frequency"].unit == "Hz"
    assert specs["protocol.oscillation.amplitude"].unit == "m"
    assert scenario_from_flat(flat) == s
    assert scenario_from_flat(flat, base=Scenario(name="other")) == s
    plain = Scenario.default()
    assert scenario_from_flat(flatten_scenario(plain), base=s) == plain  # members all None
    # members one at a time (a sweep grid), unit strings accepted
    faster = scenario_from_flat({"protocol.oscillation.frequency": "20 Hz"}, base=s)
    assert faster.protocol.oscillation == Oscillation(1e-9, 20.0)
    new = scenario_from_flat({"protocol.oscillation.amplitude": "2 nm",
                              "protocol.oscillation.frequency": 1.0})
    assert new.protocol.oscillation == Oscillation(2e-9, 1.0)
    off = scenario_from_flat({"protocol.oscillation.amplitude": None}, base=s)
    assert off.protocol.oscillation is None
    whole = scenario_from_flat({"protocol.oscillation": {"amplitude": 3e-9, "frequency": 4}})
    assert whole.protocol.oscillation == Oscillation(3e-9, 4.0)
    with pytest.raises(ParameterError, match="protocol.oscillation.amplitude"):
        scenario_from_flat({"protocol.oscillation.frequency": 1.0})
    seg = scenario_from_flat({"protocol.segments": [{"hold": "1 min"}]})
    assert seg.protocol.segments == (("hold", 60.0),)
    with pytest.raises(ScenarioFileError, match="did you mean 'protocol.oscillation"):
        scenario_from_flat({"protocol.oscilation.frequency": 1.0})


def test_sweep_over_the_oscillation_frequency():
    from drainage_model.science.sweep import sweep_from_dict

    spec = sweep_from_dict({
        "fixed": {"protocol.oscillation": {"amplitude": "1 nm", "frequency": "1 Hz"},
                  "protocol.end_time": "10 s"},
        "grid": {"protocol.oscillation.frequency": ["1 Hz", "10 Hz"],
                 "protocol.segments": [[{"velocity": "62 nm/s", "duration": "5 s"}],
                                       [{"hold": "5 s"}]]},
    })
    oscs = [s.protocol.oscillation for s in spec.scenarios]
    assert [o.frequency for o in oscs] == [1.0, 1.0, 10.0, 10.0]
    assert {o.amplitude for o in oscs} == {1e-9}
    assert spec.scenarios[1].protocol.segments == (("hold", 5.0),)
    assert "protocol.oscillation.frequency" in spec.swept


def test_csv_header_round_trip(tmp_path, fake_result):
    """The scenario in a result file's header (``# protocol.segments = [...]``, the
    oscillation by members) is read back equal."""
    traj = _write(tmp_path, "m.csv", "time [s],position [nm]\n0,0\n1,1\n")
    for protocol in (Protocol(segments=CYCLE, oscillation={"amplitude": 1e-9,
                                                             "frequency": 5.0, "phase": 1.0}),
                     Protocol(trajectory=str(traj), trajectory_interpolation="linear")):
        s = dataclasses.replace(Scenario.default(), protocol=protocol)
        path = tmp_path / "timeseries.csv"
        write_timeseries(fake_result(s), path)
        assert read_scenario_header(path) == s


# ------------------------------------------------------------------- program texts (FMU)
def test_program_text():
    m = program_from_toml('segments = [{velocity = 6.2e-08, duration = 30}, {hold = 10}]\n'
                          'oscillation = {amplitude = 1e-09, frequency = 2}')
    assert m.times.tolist() == [0.0, 30.0] and m.oscillation == Oscillation(1e-9, 2.0)
    # an oscillation alone rides on the given velocity
    m = program_from_toml("oscillation = {amplitude = 1e-09, frequency = 2}",
                          drive_velocity=5e-8)
    assert m.velocities.tolist() == [5e-8]
    # the same with a [protocol] table, and the shorthand keys
    p = protocol_from_program_text('[protocol]\ndrive_velocity = "10 nm/s"\n'
                                   'motor_stop_time = 5')
    assert (p.drive_velocity, p.motor_stop_time) == (1e-8, 5.0)
    assert protocol_from_program_text("", drive_velocity=3e-9).drive_velocity == 3e-9
    assert p.segments == () and DEFAULT_DRIVE_VELOCITY == 62e-9


@pytest.mark.parametrize(("text", "name", "fragment"), [
    ("segments = [{velocity = 6.2e-08}]", "protocol.segments[0].duration",
     "program: protocol.segments[0].duration"),
    ("oscilation = {amplitude = 1e-9, frequency = 1}", "program.oscilation",
     "did you mean 'oscillation'"),
    ("end_time = 5", "program.end_time", "unknown key 'end_time'"),
    ("segments = [", "program", "program: malformed TOML"),
    ("oscillation = {amplitude = -1e-9, frequency = 1}", "protocol.oscillation.amplitude",
     "program: protocol.oscillation.amplitude = -1e-09 m is invalid"),
    ("trajectory = '/no/such/file.csv'", "protocol.trajectory", "program: protocol.trajectory"),
])
def test_bad_program_text_names_the_key(text, name, fragment):
    with pytest.raises(ParameterError) as info:
        program_from_toml(text)
    assert info.value.name == name and fragment in str(info.value), str(info.value)


def test_motor_program_checks_its_arrays():
    MotorProgram([0.0, 1.0], [0.0, 1.0], [1.0, 0.0])
    for bad in (([1.0], [0.0], [0.0]), ([0.0, 0.0], [0.0, 0.0], [0.0, 0.0]),
                ([0.0, 1.0], [0.0], [0.0, 1.0]), ([0.0], [math.nan], [0.0])):
        with pytest.raises(ValueError):
            MotorProgram(*bad)
    m = MotorProgram([0.0, 1.0], [0.0, 1.0], [1.0, 0.0])
    assert m == MotorProgram(np.array([0.0, 1.0]), [0.0, 1.0], [1.0, 0.0])
    assert hash(m) == hash(MotorProgram(np.array([0.0, 1.0]), [0.0, 1.0], [1.0, 0.0]))
    assert m != MotorProgram([0.0, 1.0], [0.0, 1.0], [1.0, 0.0], Oscillation(1e-9, 1.0))
    with pytest.raises(ValueError):
        m.times[0] = 5.0  # read-only
    assert segment_breakpoints(()) == ([0.0], [0.0], [0.0])
