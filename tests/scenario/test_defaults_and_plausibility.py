"""Defaults that fit any run, plausibility warnings, plain numbers in messages, a
sweep file given as a scenario.

* Defaults never make a valid file invalid: no profile times unless asked (the built-in Fig. 4b
  scenario keeps its 71.2 s), an output interval never longer than the run, and an error on a
  defaulted key says it is a default.
* Legal but suspicious input warns (:class:`PlausibilityWarning`), never errors: bare numbers
  far outside their parameter's band, keys the coating model ignores, a motor stop at or after
  the end. The shipped examples and the defaults never warn.
* NumPy scalars and arrays appear in messages as plain numbers and lists.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from drainage_model.scenario.errors import (
    DrainageWarning,
    ParameterError,
    PlausibilityWarning,
    ScenarioFileError,
    format_value,
    plain_numbers,
)
from drainage_model.scenario.parameters import (
    FIG4B_PROFILE_TIMES,
    Coating,
    Geometry,
    Numerics,
    Protocol,
    Scenario,
)
from drainage_model.scenario.toml_io import (
    load_scenario,
    plausibility_messages,
    scenario_from_dict,
    scenario_to_dict,
)

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def write(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def load_quietly(path: Path) -> Scenario:
    """Load ``path``; any DrainageWarning fails the test."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", DrainageWarning)
        return load_scenario(path)


def load_warnings(path: Path) -> list[str]:
    """The PlausibilityWarning messages of loading ``path``."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_scenario(path)
    return [str(w.message) for w in caught if issubclass(w.category, PlausibilityWarning)]


# ------------------------------------------------------------------------------------ defaults
@pytest.mark.parametrize("end", ["30 s", "0.2 s", "1 ms", "71.1 s"])
def test_a_file_without_profile_times_is_valid_for_any_end_time(tmp_path, end):
    """A file without profile times is valid for any end time: the built-in scenario's 71.2 s
    profile does not become every file's (no 'profile_times[0] = 71.2 s ... must be <= 30 s'),
    and the output interval shrinks to a short run's end time."""
    s = load_quietly(write(tmp_path, f'[protocol]\nend_time = "{end}"\n'))
    assert s.protocol.profile_times == ()
    assert s.protocol.output_interval == min(0.5, s.protocol.end_time)


def test_dataclass_defaults_fit_any_end_time():
    assert Protocol(end_time=30.0).profile_times == ()
    assert Protocol(end_time=0.1).output_interval == 0.1
    assert Protocol(end_time=0.1, output_interval=None).output_interval == 0.1
    assert Protocol().output_interval == 0.5
    with pytest.raises(ParameterError, match=r"^protocol\.output_interval = 20\.0 s"):
        Protocol(end_time=10.0, output_interval=20.0)  # an explicit value is still checked


def test_the_built_in_scenario_keeps_its_profile_time():
    assert Scenario.default().protocol.profile_times == FIG4B_PROFILE_TIMES == (71.2,)
    assert Scenario() == Scenario.default()
    assert load_scenario(EXAMPLES / "fig4b.toml").protocol.profile_times == (71.2,)


def test_an_invalid_default_says_it_is_a_default(tmp_path):
    """A 10 um sphere makes the default h0 = 1974 nm exceed 0.1 R: the message must say
    that the key was not in the file (the fix is to set it)."""
    with pytest.raises(ParameterError) as info:
        load_scenario(write(tmp_path, '[geometry]\nsphere_radius = "10 um"\n'))
    msg = str(info.value)
    assert info.value.name == "apparatus.initial_gap"
    assert "apparatus.initial_gap is not set in the file: this is its default value" in msg
    with pytest.raises(ParameterError) as info:  # a value the user wrote: no such note
        load_scenario(write(tmp_path, '[geometry]\nsphere_radius = "10 um"\n'
                                      '[apparatus]\ninitial_gap = "1974 nm"\n'))
    assert "is not set in the file" not in str(info.value)


# ---------------------------------------------------------------------------------- warnings
WARNING_CASES = [
    ("thickness_54", "[coating]\nthickness = 54\n",
     ["coating.thickness = 54 is a bare number, read in SI as 54.0 m", "1 nm to 1 m",
      'did you mean "54 um"?']),
    ("thickness_string_54", '[coating]\nthickness = "54"\n',
     ["coating.thickness = '54' is a bare number", 'did you mean "54 um"?']),
    ("thickness_above_radius", "[coating]\nthickness = 0.05\n",
     ["coating.thickness = 50.00 mm is larger than geometry.sphere_radius = 19.10 mm"]),
    ("modulus_1.05", "[coating]\nyoungs_modulus = 1.05\n",
     ["coating.youngs_modulus = 1.05", "1 kPa to 1 TPa", 'did you mean "1.05 MPa"?']),
    ("modulus_huge", "[coating]\nyoungs_modulus = 1e15\n", ["1 kPa to 1 TPa"]),
    ("viscosity_low", "[fluid]\nviscosity = 1e-7\n", ["fluid.viscosity = 1e-07", "1e-5 to 1000"]),
    ("viscosity_high", "[fluid]\nviscosity = 1e5\n", ["fluid.viscosity = 100000.0"]),
    ("radius_19.1", "[geometry]\nsphere_radius = 19.1\n[numerics]\nouter_radius = 0.00191\n",
     ["geometry.sphere_radius = 19.1", "1 µm to 1 m", 'did you mean "19.1 mm"?']),
    ("shifted_plane_35", "[fluid]\nshifted_plane = 35\n",
     ["fluid.shifted_plane = 35", 'did you mean "35 nm"?']),
    ("velocity_62", "[protocol]\ndrive_velocity = 62\n",
     ["protocol.drive_velocity = 62", 'did you mean "62 nm/s"?']),
    ("spring_tiny", "[apparatus]\nspring_constant = 1e-6\n", ["apparatus.spring_constant"]),
    ("half_space_thickness", '[coating]\nmodel = "half_space"\nthickness = "54 um"\n',
     ["coating.thickness = '54 um' is ignored by coating.model = 'half_space'"]),
    ("rigid_modulus", '[coating]\nmodel = "rigid"\nyoungs_modulus = "1.05 MPa"\n',
     ["coating.youngs_modulus = '1.05 MPa' is ignored by coating.model = 'rigid'"]),
    ("rigid_poisson", '[coating]\nmodel = "rigid"\npoisson_ratio = 0.5\n',
     ["coating.poisson_ratio = 0.5 is ignored by coating.model = 'rigid'"]),
    ("stop_after_end", '[protocol]\nmotor_stop_time = "150 s"\n',
     ["protocol.motor_stop_time = 150.0 s is not before protocol.end_time = 120.0 s",
      "never stops within the run"]),
    ("short_end_after_stop", '[protocol]\nmotor_stop_time = "50 s"\nend_time = "50 s"\n',
     ["protocol.motor_stop_time = 50.0 s is not before protocol.end_time = 50.0 s"]),
]


@pytest.mark.parametrize(("text", "fragments"), [c[1:] for c in WARNING_CASES],
                         ids=[c[0] for c in WARNING_CASES])
def test_a_legal_slip_warns_once_naming_parameter_value_and_range(tmp_path, text, fragments):
    path = write(tmp_path, text)
    messages = load_warnings(path)
    assert len(messages) == 1, messages
    assert messages[0].startswith(f"{path}: ")
    assert "\n" not in messages[0]
    for fragment in fragments:
        assert fragment in messages[0], messages[0]


@pytest.mark.parametrize("text", [
    '[coating]\nthickness = "54 m"\n[geometry]\nsphere_radius = "100 m"\n',  # units: meant
    "[coating]\nthickness = 54e-6\n",  # SI, plausible
    "[fluid]\nshifted_plane = 0\nslip_length = 0\n",  # 0 is never implausible
    '[apparatus]\nspring_constant = "inf"\n',
    "[apparatus]\nspring_constant = inf\n",
    '[protocol]\nmotor_stop_time = "50 s"\n',
    '[coating]\nmodel = "half_space"\n',
    '[coating]\nmodel = "rigid"\n',
    '[coating]\nmodel = "half_space"\nthickness = "none"\n',
], ids=["units", "si", "zero", "inf_string", "inf", "stop_in_run", "half_space", "rigid",
        "none"])
def test_plausible_input_does_not_warn(tmp_path, text):
    load_quietly(write(tmp_path, text))


def test_shipped_examples_and_defaults_never_warn():
    for path in sorted(EXAMPLES.glob("*.toml")):
        if path.name.startswith("sweep_"):
            from drainage_model.science.sweep import load_sweep

            with warnings.catch_warnings():
                warnings.simplefilter("error", DrainageWarning)
                load_sweep(path)
        else:
            load_quietly(path)
    # the defaults written out as bare SI numbers (what `drainage show` prints)
    for s in (Scenario.default(), load_scenario(EXAMPLES / "fig4a.toml")):
        given = {f"{sec}.{k}": v for sec, table in scenario_to_dict(s).items()
                 if isinstance(table, dict) for k, v in table.items()}
        assert plausibility_messages(s, given) == []
        with warnings.catch_warnings():
            warnings.simplefilter("error", DrainageWarning)
            scenario_from_dict(scenario_to_dict(s), warn=True)


def test_warnings_are_not_errors(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        s = load_scenario(write(tmp_path, '[coating]\nthickness = 54\nmodel = "layered"\n'))
    assert s.coating.thickness == 54.0


# ------------------------------------------------------------------------------ sweep file
def test_a_sweep_file_given_as_scenario_says_so():
    """A sweep file given as a scenario is named as a sweep file (not "unknown table or key
    'base'")."""
    path = EXAMPLES / "sweep_thickness.toml"
    with pytest.raises(ScenarioFileError) as info:
        load_scenario(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: this is a sweep file (top-level 'base', 'fixed', 'grid')")
    assert "use 'drainage sweep SWEEP.toml --output DIR'" in msg
    with pytest.raises(ScenarioFileError, match="unknown table or key 'geometri'"):
        scenario_from_dict({"geometri": {}})  # an ordinary typo is still a typo


# ---------------------------------------------------------------------------- plain numbers
@pytest.mark.parametrize(("value", "text"), [
    (np.float64(-5e-9), "-5e-09"),
    (np.float32(0.5), "0.5"),
    (np.int64(5), "5"),
    (np.bool_(True), "True"),
    (np.str_("x"), "'x'"),
    (np.array([1.0, 2.5]), "[1.0, 2.5]"),
    ([np.float64(1.5), np.int32(2)], "[1.5, 2]"),
])
def test_numpy_values_print_as_plain_numbers(value, text):
    assert format_value(value) == text


def test_parameter_error_messages_have_no_numpy_reprs():
    """Messages built from NumPy values print plain numbers (-5e-09, not 'np.float64(-5e-09)')."""
    cases = [
        lambda: Geometry(np.float64(-5e-9)),
        lambda: Numerics(on_contact=np.str_("x")),
        lambda: Geometry(np.array([1.0, 2.0])),
        lambda: Coating(thickness=np.float32(-1.0)),
        lambda: dataclasses.replace(Scenario.default(),
                                    numerics=Numerics(outer_radius=np.float64(1.0))),
    ]
    for make in cases:
        with pytest.raises(ParameterError) as info:
            make()
        assert "np." not in str(info.value) and "array(" not in str(info.value), info.value
    err = ParameterError("x", np.float64(-5e-9), "(0, inf)",
                         requirement=f"must be > {np.float64(2.5)!r} m", unit="m")
    assert str(err) == "x = -5e-09 m is invalid: must be > 2.5 m (valid range (0, inf))"
    assert "np." not in str(ScenarioFileError("a", f"bad {np.int64(3)!r}"))
    assert plain_numbers("t = np.float64(1.5) s, np.True_, np.str_('a')") == "t = 1.5 s, True, 'a'"
