"""Scenario files, unit parsing, flat dotted maps and CSV output."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from drainage_model.scenario.csv_io import (
    PROFILE_COLUMNS,
    TIMESERIES_COLUMNS,
    read_profiles,
    read_scenario_header,
    read_timeseries,
    write_profiles,
    write_timeseries,
)
from drainage_model.scenario.errors import ParameterError, ScenarioFileError
from drainage_model.scenario.parameters import (
    Apparatus,
    Coating,
    Fluid,
    Geometry,
    Numerics,
    Protocol,
    Scenario,
)
from drainage_model.scenario.toml_io import (
    flatten_scenario,
    load_scenario,
    parameter_specs,
    save_scenario,
    scenario_from_dict,
    scenario_from_flat,
    scenario_to_dict,
    scenario_to_toml,
    tomllib,
)
from drainage_model.scenario.units import format_quantity, to_si

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
# scenario files only (sweep_*.toml are sweep definitions, see drainage_model.science.sweep)
EXAMPLE_FILES = sorted(p for p in EXAMPLES.glob("*.toml") if not p.name.startswith("sweep_"))


def write(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# ------------------------------------------------------------------------------- units
@pytest.mark.parametrize(
    ("text", "dimension", "si"),
    [
        ("54 um", "length", 54e-6),
        ("54 µm", "length", 54e-6),
        ("19.1 mm", "length", 0.0191),
        ("1974 nm", "length", 1974e-9),
        ("35 nm", "length", 35e-9),
        ("1.05 MPa", "pressure", 1.05e6),
        ("0.2 Pa*s", "viscosity", 0.2),
        ("200 mPa*s", "viscosity", 0.2),
        ("62 nm/s", "velocity", 62e-9),
        ("-62 nm/s", "velocity", -62e-9),
        ("165.3 N/m", "stiffness", 165.3),
        ("50 s", "time", 50.0),
        ("2 min", "time", 120.0),
        ("1 mN", "force", 1e-3),
        ("inf", "stiffness", math.inf),
        ("inf N/m", "stiffness", math.inf),
        ("5.4e-5", "length", 5.4e-5),
        (5.4e-5, "length", 5.4e-5),
        (200, "dimensionless", 200.0),
        ("54 um", "m", 54e-6),
    ],
)
def test_to_si(text, dimension, si):
    value = to_si(text, dimension, "x.y")
    assert value == si and type(value) is float


@pytest.mark.parametrize(
    ("text", "dimension", "fragment"),
    [
        ("54 Pa", "length", "has dimension [mass] / [length] / [time] ** 2, expected a length"),
        ("54 um", "time", "expected a time [time]"),
        ("62 nm", "velocity", "expected a velocity"),
        ("3 nm", "dimensionless", "expected a dimensionless number"),
        ("54 parsecs2", "length", "cannot be parsed as a quantity"),
        ("", "length", "cannot be parsed as a quantity"),
        ("54 ((um", "length", "cannot be parsed as a quantity"),
        (True, "length", "must be a number or a quantity string"),
        ([54], "length", "must be a number or a quantity string"),
    ],
)
def test_to_si_rejects_with_name_value_and_expected_dimension(text, dimension, fragment):
    with pytest.raises(ParameterError) as info:
        to_si(text, dimension, "coating.thickness")
    message = str(info.value)
    assert message.startswith(f"coating.thickness = {text!r} is invalid: ")
    assert fragment in message
    assert info.value.name == "coating.thickness" and info.value.value == text


@pytest.mark.parametrize(
    ("si", "unit", "text"),
    [
        (1.2345e-7, "nm", "123.5 nm"),
        (1974e-9, "nm", "1974 nm"),
        (8.214e-5, "um", "82.14 µm"),
        (3.2192e-4, "mN", "0.3219 mN"),
        (2.5e-6, "uN", "2.500 µN"),
        (1.05e6, "MPa", "1.050 MPa"),
        (62e-9, "nm/s", "62.00 nm/s"),
        (0.0, "nm", "0.000 nm"),
        (math.inf, "N/m", "inf N/m"),
        (None, "nm", "none"),
        (1e-2, "cm", "1.000 cm"),  # via pint
    ],
)
def test_format_quantity(si, unit, text):
    assert format_quantity(si, unit) == text


# ---------------------------------------------------------------------------- examples
def test_examples_exist():
    assert {p.name for p in EXAMPLE_FILES} >= {"fig4a.toml", "fig4b.toml", "constant_force.toml"}


def test_fig4b_example_is_the_default():
    assert load_scenario(EXAMPLES / "fig4b.toml") == Scenario.default()


def test_fig4a_example():
    s = load_scenario(EXAMPLES / "fig4a.toml")
    assert s.name == "fig4a"
    assert (s.coating.thickness, s.coating.youngs_modulus, s.coating.poisson_ratio) == (
        147e-6, 1.05e6, 0.5)
    assert (s.geometry.sphere_radius, s.apparatus.initial_gap) == (15.5e-3, 2558e-9)
    assert (s.protocol.drive_velocity, s.fluid.shifted_plane) == (52e-9, 0.0)
    assert (s.protocol.end_time, s.protocol.profile_times) == (150.0, (95.2,))
    assert s.dimensionless().T == pytest.approx(0.738, abs=1e-3)  # the paper's "T = 0.8"


def test_constant_force_example():
    s = load_scenario(EXAMPLES / "constant_force.toml")
    d = Scenario.default()
    assert s.protocol.motor_stop_time == 50.0
    assert dataclasses.replace(s, name=d.name,
                               protocol=dataclasses.replace(s.protocol,
                                                            motor_stop_time=None)) == d


@pytest.mark.parametrize("path", EXAMPLE_FILES, ids=lambda p: p.name)
def test_round_trip_toml_scenario_dict_scenario(path, tmp_path):
    s = load_scenario(path)
    d = scenario_to_dict(s)
    assert scenario_from_dict(d) == s
    assert scenario_from_dict(tomllib.loads(scenario_to_toml(s))) == s
    save_scenario(s, tmp_path / "again.toml")
    assert load_scenario(tmp_path / "again.toml") == s
    assert scenario_from_flat(flatten_scenario(s)) == s
    assert scenario_from_flat(flatten_scenario(s), base=Scenario(name="other")) == s


# --------------------------------------------------------------------------- file format
def test_empty_file_is_the_default_named_after_the_file(tmp_path):
    """The Fig. 4b values, but no profile times: those are the built-in scenario's, and as a
    default they would make any file with end_time < 71.2 s invalid."""
    s = load_scenario(write(tmp_path, "", "my_case.toml"))
    d = Scenario.default()
    assert s == dataclasses.replace(d, name="my_case",
                                    protocol=dataclasses.replace(d.protocol, profile_times=()))


def test_numbers_are_si_and_toml_inf_is_prescribed_motion(tmp_path):
    s = load_scenario(write(tmp_path, """
        name = "stiff"
        [geometry]
        sphere_radius = 0.0191
        [apparatus]
        spring_constant = inf
        initial_gap = 1.974e-6
    """))
    assert s.apparatus.spring_constant == math.inf and s.apparatus.prescribed_motion
    assert s.geometry == Geometry() and s.apparatus.initial_gap == 1974e-9
    assert load_scenario(write(tmp_path, '[apparatus]\nspring_constant = "inf"\n')
                         ).apparatus.spring_constant == math.inf


def test_rigid_and_half_space_omitted_keys_are_none(tmp_path):
    rigid = load_scenario(write(tmp_path, '[coating]\nmodel = "rigid"\n'))
    assert rigid.coating == Coating(model="rigid", thickness=None, youngs_modulus=None,
                                    poisson_ratio=None)
    half = load_scenario(write(tmp_path, '[coating]\nmodel = "half_space"\n'))
    assert half.coating.thickness is None and half.coating.youngs_modulus == 1.05e6
    for s in (rigid, half):
        assert scenario_from_dict(scenario_to_dict(s)) == s
        assert scenario_from_flat(flatten_scenario(s)) == s


def test_optional_keys_and_lists(tmp_path):
    s = load_scenario(write(tmp_path, """
        [fluid]
        slip_length = "10 nm"
        slip_walls = "one"
        [protocol]
        motor_stop_time = "none"
        profile_times = "30 s"
        [numerics]
        atol = "1e-3 nm"
        outer_radius = "3 mm"
        radial_nodes = 300
        on_contact = "continue"
        max_steps = 1000
    """))
    assert s.fluid == Fluid(slip_length=10e-9, slip_walls="one")
    assert s.protocol.motor_stop_time is None and s.protocol.profile_times == (30.0,)
    assert s.numerics == Numerics(atol=1e-12, outer_radius=3e-3, radial_nodes=300,
                                  on_contact="continue", max_steps=1000)


@pytest.mark.parametrize(
    ("text", "name", "fragments"),
    [
        ('[coating]\nthicknes = "54 um"\n', "coating.thicknes",
         ["unknown key 'coating.thicknes'", "did you mean 'thickness'?",
          "valid: model, thickness, youngs_modulus, poisson_ratio"]),
        ("[geometri]\nsphere_radius = 0.01\n", "geometri",
         ["unknown table or key 'geometri'", "did you mean 'geometry'?"]),
        ("sphere_radius = 0.01\n", "sphere_radius", ["unknown table or key 'sphere_radius'"]),
        ("geometry = 0.01\n", "geometry", ["'geometry' must be a table"]),
        ("name = 5\n", "name", ["name = 5 is invalid: must be a string"]),
        ('[protocol]\nprofile_times = {a = 1}\n', "protocol.profile_times", ["must be a list"]),
    ],
)
def test_unknown_or_misplaced_keys(tmp_path, text, name, fragments):
    path = write(tmp_path, text)
    with pytest.raises(ParameterError) as info:
        load_scenario(path)
    assert info.value.name == name
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    for fragment in fragments:
        assert fragment in message
    if "unknown" in fragments[0] or "table" in fragments[0]:
        assert isinstance(info.value, ScenarioFileError)


@pytest.mark.parametrize(
    "text",
    [
        '[coating]\nthickness = "54 um"\nthickness = "55 um"\n',
        "[coating\nthickness = 1\n",
        'name = "unterminated\n',
        "[geometry]\nsphere_radius = \n",
    ],
)
def test_malformed_toml_names_file_and_line(tmp_path, text):
    path = write(tmp_path, text)
    with pytest.raises(ScenarioFileError) as info:
        load_scenario(path)
    message = str(info.value)
    assert info.value.name == str(path)
    assert message.startswith(f"{path}: malformed TOML: ")
    assert "line " in message and "\n" not in message


def test_non_utf8_file(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "d\xe9faut"\n'.encode("latin-1"))
    with pytest.raises(ScenarioFileError, match="not UTF-8"):
        load_scenario(path)


def test_missing_file_is_oserror(tmp_path):
    with pytest.raises(OSError):
        load_scenario(tmp_path / "absent.toml")


@pytest.mark.parametrize(
    ("text", "name", "value_text", "fragment"),
    [
        ('[coating]\nthickness = "54 Pa"\n', "coating.thickness", "'54 Pa'", "expected a length"),
        ('[coating]\nyoungs_modulus = "1.05 mm"\n', "coating.youngs_modulus", "'1.05 mm'",
         "expected a pressure"),
        ('[fluid]\nviscosity = "0.2 Pa"\n', "fluid.viscosity", "'0.2 Pa'",
         "expected a viscosity"),
        ('[protocol]\nend_time = "120 m"\n', "protocol.end_time", "'120 m'", "expected a time"),
        ('[protocol]\nprofile_times = ["71.2 nm"]\n', "protocol.profile_times[0]",
         "'71.2 nm'", "expected a time"),
        ('[coating]\nthickness = "-54 um"\n', "coating.thickness", "-5.4e-05 m",
         "must be > 0 m (valid range (0, inf))"),
        ('[coating]\nthickness = "nan"\n', "coating.thickness", "nan m", "not NaN"),
        ("[coating]\npoisson_ratio = 0.6\n", "coating.poisson_ratio", "0.6",
         "must be <= 0.5 (valid range [0, 0.5])"),
        ('[geometry]\nsphere_radius = "0 mm"\n', "geometry.sphere_radius", "0.0 m",
         "valid range (0, inf)"),
        ('[apparatus]\nspring_constant = "0 N/m"\n', "apparatus.spring_constant", "0.0 N/m",
         "valid range (0, inf]"),
        ('[apparatus]\ninitial_gap = "-1 nm"\n', "apparatus.initial_gap", "-1e-09 m",
         "must be > 0 m"),
        ('[protocol]\nprofile_times = ["80 s", "70 s"]\n', "protocol.profile_times[1]",
         "70.0 s", "strictly increasing"),
        ('[protocol]\nprofile_times = ["-1 s"]\n', "protocol.profile_times[0]", "-1.0 s",
         "must be >= 0 s"),
        ('[protocol]\nend_time = "-5 s"\n', "protocol.end_time", "-5.0 s", "must be > 0 s"),
        ('[protocol]\nmotor_stop_time = "-5 s"\n', "protocol.motor_stop_time", "-5.0 s",
         "must be >= 0 s"),
        ('[numerics]\nradial_nodes = 10000\n', "numerics.radial_nodes", "10000", "dense"),
        ('[numerics]\nradial_nodes = "200"\n', "numerics.radial_nodes", "'200'",
         "must be an integer"),
        ('[coating]\nmodel = "elastic"\n', "coating.model", "'elastic'",
         "(valid values 'layered' | 'half_space' | 'rigid')"),
    ],
)
def test_invalid_values_in_a_file(tmp_path, text, name, value_text, fragment):
    path = write(tmp_path, text)
    with pytest.raises(ParameterError) as info:
        load_scenario(path)
    message = str(info.value)
    assert info.value.name == name
    assert message.startswith(f"{path}: {name} = {value_text} is invalid: ")
    assert fragment in message and "\n" not in message


# ----------------------------------------------------------------------------- flat form
def test_flat_names():
    flat = flatten_scenario(Scenario.default())
    expected = ["name"] + [
        f"{section}.{key}"
        for section, keys in [
            ("geometry", ["sphere_radius"]),
            ("coating", ["model", "thickness", "youngs_modulus", "poisson_ratio", "rheology",
                         "retardation_time", "solid_viscosity", "instantaneous_modulus",
                         "relaxation_time"]
             + [f"prony_{m}_{k}" for k in range(1, 6) for m in ("modulus", "relaxation_time")]),
            ("fluid", ["viscosity", "shifted_plane", "slip_length", "slip_walls"]),
            ("apparatus", ["spring_constant", "initial_gap", "mass", "initial_velocity",
                           "applied_force"]),
            ("surface_forces", ["hamaker_constant", "retardation_length", "equilibrium_gap",
                                "debye_length", "salt_concentration", "valence", "temperature",
                                "relative_permittivity", "surface_potentials",
                                "double_layer"]),
            ("protocol", ["drive_velocity", "motor_stop_time", "end_time", "output_interval",
                          "profile_times", "segments", "trajectory", "trajectory_interpolation",
                          "oscillation.amplitude", "oscillation.frequency",
                          "oscillation.phase"]),
            ("numerics", ["accuracy", "contact_zone_depth", "rtol", "atol", "radial_nodes",
                          "outer_radius", "on_contact", "on_accuracy_miss",
                          "max_steps"]),
        ]
        for key in keys
    ]
    assert list(flat) == expected
    assert [spec.name for spec in parameter_specs()] == expected
    assert flat["coating.thickness"] == 54e-6 and flat["protocol.motor_stop_time"] is None


def test_parameter_specs_carry_units_and_descriptions():
    specs = {s.name: s for s in parameter_specs()}
    assert specs["coating.thickness"].unit == "m"
    assert specs["coating.youngs_modulus"].unit == "Pa"
    assert specs["fluid.viscosity"].unit == "Pa*s"
    assert specs["apparatus.spring_constant"].unit == "N/m"
    assert specs["protocol.drive_velocity"].unit == "m/s"
    assert specs["protocol.end_time"].unit == "s"
    assert specs["coating.poisson_ratio"].unit == ""
    assert specs["coating.model"].choices == ("layered", "half_space", "rigid")
    assert specs["numerics.outer_radius"].optional
    assert all(s.description for s in specs.values())
    assert specs["apparatus.initial_gap"].default == 1974e-9


def test_scenario_from_flat_updates_base_and_accepts_unit_strings():
    s = scenario_from_flat({"coating.thickness": "147 um", "protocol.drive_velocity": 52e-9,
                            "name": "x"})
    assert s.coating.thickness == 147e-6 and s.protocol.drive_velocity == 52e-9
    assert s.name == "x" and s.geometry == Geometry()
    base = dataclasses.replace(Scenario.default(), geometry=Geometry(0.0155))
    assert scenario_from_flat({}, base=base) == base
    assert scenario_from_flat({"numerics.outer_radius": None},
                              base=Scenario(numerics=Numerics(outer_radius=1e-3))
                              ).numerics.outer_radius is None


def test_scenario_from_flat_errors():
    with pytest.raises(ScenarioFileError) as info:
        scenario_from_flat({"coating.thicknes": 1e-5})
    assert info.value.name == "coating.thicknes"
    assert "did you mean 'coating.thickness'?" in str(info.value)
    with pytest.raises(ParameterError, match=r"^fluid\.viscosity = -0\.2 Pa\*s is invalid"):
        scenario_from_flat({"fluid.viscosity": -0.2})
    with pytest.raises(ParameterError, match=r"^apparatus\.initial_gap = '1974 Pa'"):
        scenario_from_flat({"apparatus.initial_gap": "1974 Pa"})


positive = st.floats(min_value=1e-3, max_value=1e3, allow_nan=False)
scenarios = st.builds(
    lambda R, model, t, E, nu, eta, hs, b, walls, k, g, V, stop, end, frac, prof, rtol, n, rout,
    contact, name: Scenario(
        geometry=Geometry(R * 1e-2),
        coating=Coating(model=model, thickness=t * 1e-5, youngs_modulus=E * 1e6,
                        poisson_ratio=nu),
        fluid=Fluid(viscosity=eta, shifted_plane=hs * 1e-8, slip_length=b * 1e-8,
                    slip_walls=walls),
        apparatus=Apparatus(spring_constant=k, initial_gap=g * 1e-7),
        protocol=Protocol(drive_velocity=V * 1e-9, motor_stop_time=stop,
                          end_time=end, output_interval=end * frac,
                          profile_times=tuple(sorted({min(round(p * end, 6), end) for p in prof}))),
        numerics=Numerics(rtol=rtol, radial_nodes=n, outer_radius=rout, on_contact=contact),
        name=name,
    ),
    R=st.floats(0.1, 10.0), model=st.sampled_from(["layered", "half_space", "rigid"]),
    t=positive, E=positive, nu=st.floats(0.0, 0.5), eta=positive,
    hs=st.floats(0.0, 10.0), b=st.floats(0.0, 10.0), walls=st.sampled_from(["one", "both"]),
    k=st.one_of(positive, st.just(math.inf)), g=st.floats(0.1, 10.0),
    V=st.floats(-1e3, 1e3), stop=st.one_of(st.none(), st.floats(0.0, 1e3)),
    end=st.floats(1.0, 1e3), frac=st.floats(1e-3, 1.0),
    prof=st.lists(st.floats(0.0, 1.0), max_size=4), rtol=st.floats(1e-12, 0.1),
    n=st.integers(20, 4000), rout=st.one_of(st.none(), st.floats(1e-5, 1e-3)),
    contact=st.sampled_from(["stop", "continue"]),
    name=st.text(st.characters(codec="utf-8", exclude_categories=["Cs", "Cc", "Zl", "Zp"]),
                 min_size=1, max_size=12).filter(lambda s: s.strip()),
)


@given(scenarios)
def test_round_trips_of_generated_scenarios(s):
    assert scenario_from_flat(flatten_scenario(s)) == s
    assert scenario_from_dict(scenario_to_dict(s)) == s
    assert scenario_from_dict(tomllib.loads(scenario_to_toml(s))) == s


# ----------------------------------------------------------------------------- CSV output
def _data_lines(path: Path) -> list[str]:
    return [line for line in path.read_text().splitlines() if not line.startswith("#")]


def test_timeseries_csv(tmp_path, fake_result):
    result = fake_result(contact=True)
    path = tmp_path / "timeseries.csv"
    write_timeseries(result, path)
    lines = path.read_text().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    data = _data_lines(path)
    assert lines[: len(comments)] == comments  # comments first
    assert data[0] == ("time,central_gap,hydrodynamic_force,separation,spring_deflection,"
                       "motor_position,minimum_gap,minimum_gap_radius")
    assert len(data) == 1 + result.time.size
    assert "# coating.thickness = 5.4e-05" in comments
    assert '# coating.model = "layered"' in comments
    assert "# protocol.profile_times = [71.2]" in comments
    assert '# result.shape_class = "wimple"' in comments
    assert "# result.contact_time = 2.75" in comments
    cols = read_timeseries(path)
    assert tuple(cols) == TIMESERIES_COLUMNS
    for name in TIMESERIES_COLUMNS:
        np.testing.assert_array_equal(cols[name], getattr(result, name))  # %.17g: exact
    assert read_scenario_header(path) == result.scenario


def test_profiles_csv(tmp_path, fake_result):
    result = fake_result()
    path = tmp_path / "profiles.csv"
    write_profiles(result, path)
    assert _data_lines(path)[0] == "time,r,gap,pressure,deformation"
    cols = read_profiles(path)
    assert tuple(cols) == PROFILE_COLUMNS
    for prof in result.profiles:
        mask = cols["time"] == prof.time
        for name in ("r", "gap", "pressure", "deformation"):
            np.testing.assert_array_equal(cols[name][mask], getattr(prof, name))
    assert cols["time"].size == sum(p.r.size for p in result.profiles)


def test_csv_of_other_scenarios_and_empty_results(tmp_path, fake_result):
    s = Scenario(coating=Coating(model="rigid", thickness=None, youngs_modulus=None,
                                 poisson_ratio=None),
                 apparatus=Apparatus(spring_constant=math.inf),
                 protocol=Protocol(motor_stop_time=50.0, profile_times=()), name="rigid test")
    result = fake_result(s, n=1)
    result.profiles = []
    write_timeseries(result, tmp_path / "t.csv")
    write_profiles(result, tmp_path / "p.csv")
    assert read_scenario_header(tmp_path / "t.csv") == s
    assert read_timeseries(tmp_path / "t.csv")["time"].shape == (1,)
    assert read_profiles(tmp_path / "p.csv")["r"].shape == (0,)


def test_csv_rejects_ragged_arrays(tmp_path, fake_result):
    result = fake_result()
    result.central_gap = result.central_gap[:-1]
    with pytest.raises(ValueError, match="different lengths"):
        write_timeseries(result, tmp_path / "t.csv")


def test_read_timeseries_needs_the_columns(tmp_path):
    path = write(tmp_path, "# x\ntime,gap\n0,1\n", "bad.csv")
    with pytest.raises(ValueError, match="missing columns"):
        read_timeseries(path)


def test_read_timeseries_from_a_spreadsheet_export(tmp_path, fake_result):
    """Our timeseries.csv opened and saved by a spreadsheet: a UTF-8 BOM, quoted names, ';'
    delimiter, CRLF, an added text column, blank lines and an empty row. The numbers and the
    header's scenario survive exactly (before the csv-module reader: "could not convert
    string to float" for the text column, a column name '\\ufefftime' for the BOM)."""
    result = fake_result()
    own = tmp_path / "timeseries.csv"
    write_timeseries(result, own)
    lines = own.read_text().splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    header, *rows = [ln for ln in lines if not ln.startswith("#")]
    out = comments + [";".join(f'"{n}"' for n in header.split(",")) + ';"note"', ""]
    for k, row in enumerate(rows):
        out.append(row.replace(",", ";") + f';"run {k}, ok"')
        if k == 1:
            out += ["", ";" * 8]
    path = tmp_path / "export.csv"
    path.write_bytes(("\ufeff" + "\r\n".join(out) + "\r\n").encode("utf-8"))
    cols = read_timeseries(path)
    assert tuple(cols) == TIMESERIES_COLUMNS  # the text column is left out
    for name in TIMESERIES_COLUMNS:
        np.testing.assert_array_equal(cols[name], getattr(result, name))
    assert read_scenario_header(path) == result.scenario


_P = "time,r,gap,pressure,deformation\n"


@pytest.mark.parametrize("text, fragment", [
    (_P + "0,0,1,2,3\n0,1e-6,x,2,3\n", "bad.csv: line 3, column 'gap': cannot read 'x'"),
    (_P + "0,0,1,2,3\n\n# note\n0,1e-6,1,,3\n", "bad.csv: line 5, column 'pressure': empty"),
    (_P.replace(",", ";") + "0;0;1;2;3\n0;1e-6;1;2,5;3\n",
     "line 3, column 'pressure': cannot read '2,5' as a number (a decimal comma?"),
    (_P + "0,0,1,2,3\n0,1e-6,1,2,5,3\n",
     "line 3 has 6 fields, the header (line 1) has 5 (decimal commas?"),
    (_P + "0,0,1,2,3\n0,1e-6\n", "line 3 has 2 fields, the header (line 1) has 5"),
    ("time,time,r,gap,pressure,deformation\n0,0,0,1,2,3\n", "column 'time' appears 2 times"),
    ("# only a comment\n\n", "bad.csv: no header row"),
])
def test_csv_errors_name_file_line_and_column(tmp_path, text, fragment):
    """Errors name the file, the line (1-based, as an editor shows it) and the column; a
    decimal comma is an error, never a different number."""
    path = write(tmp_path, text, "bad.csv")
    with pytest.raises(ValueError) as info:
        read_profiles(path)
    assert fragment in str(info.value)


def test_non_utf8_csv_names_file_and_line(tmp_path):
    path = tmp_path / "latin1.csv"
    path.write_bytes(b"time,gap\n0,1\n# \xb5m\n")
    with pytest.raises(ValueError, match=r"latin1.csv: line 3: not UTF-8 text \(byte 0xb5\)"):
        read_timeseries(path)


def test_examples_of_the_new_physics_load():
    """The shipped examples beyond the paper's film model are valid files."""
    sf = load_scenario(EXAMPLES / "surface_forces.toml")
    assert sf.surface_forces.hamaker_constant == 4e-19
    assert sf.surface_forces.equilibrium_gap == 5e-10
    bounce = load_scenario(EXAMPLES / "bounce.toml")
    assert bounce.apparatus.spring_constant is None and bounce.apparatus.free_sphere
    assert bounce.protocol.drive_velocity == 0.0
    cycle = load_scenario(EXAMPLES / "cycle.toml")
    assert len(cycle.protocol.segments) == 4 and cycle.protocol.oscillation.frequency == 0.5
    visco = load_scenario(EXAMPLES / "viscoelastic.toml")
    assert visco.coating.rheology == "kelvin_voigt" and visco.coating.retardation_time == 10.0


def test_scenario_replace_edits_dotted_keys():
    s = Scenario.default()
    got = s.replace({"numerics.accuracy": 1e-10, "coating.thickness": 11e-6})
    want = dataclasses.replace(s, numerics=dataclasses.replace(s.numerics, accuracy=1e-10),
                               coating=dataclasses.replace(s.coating, thickness=11e-6))
    assert got == want and s == Scenario.default()
    for bad in ("numerics.acuracy", "numeric.accuracy", "accuracy"):
        with pytest.raises(ParameterError, match=bad):
            s.replace({bad: 1e-10})
    with pytest.raises(ParameterError, match="numerics.accuracy"):
        s.replace({"numerics.accuracy": -1.0})
