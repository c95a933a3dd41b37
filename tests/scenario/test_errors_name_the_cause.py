"""Errors and warnings that name their cause: a value with a unit far outside its parameter's
plausible range, bare numbers on the command line, a ``--distances`` value beyond the
lubrication range, the FMU's ``drive_velocity`` input, a viscoelastic fit parameter on an
elastic coating."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_start_preconditions import caught, write  # the same helpers (this folder)

from drainage_model import cli
from drainage_model.scenario.errors import ParameterError
from drainage_model.scenario.parameters import Scenario
from drainage_model.scenario.toml_io import load_scenario

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def test_a_value_with_a_unit_far_outside_its_band_warns_naming_the_parameter(tmp_path):
    """A value with a unit far outside its band (hamaker_constant = "4e10 J") warns naming the
    parameter, as a bare number does, instead of leaving the run to fail on its step size."""
    _, messages = caught(load_scenario, write(
        tmp_path, '[surface_forces]\nhamaker_constant = "4e10 J"\n'))
    assert len(messages) == 1, messages
    assert messages[0].endswith(
        "surface_forces.hamaker_constant = '4e10 J' (40000000000.0 J) is more than 1000 "
        "times outside the plausible range for the Hamaker constant A (plausible: 1e-22 to "
        "1e-17 J): check the value and its unit")
    # a unit near the band (a deliberate extreme) stays silent: 1 m/s is 1000 x 1 mm/s
    for quiet in ('[surface_forces]\nhamaker_constant = "1e-16 J"\n',
                  '[protocol]\ndrive_velocity = "1 m/s"\n'):
        assert caught(load_scenario, write(tmp_path, quiet))[1] == [], quiet


def test_indent_warns_about_a_bare_radius_as_a_scenario_file_does(tmp_path, capsys):
    """`drainage indent --radius 3.175` (3.175 m, giving E* 0.365 instead of 1.39 MPa) warns as
    a scenario file does."""
    from drainage_model.science.indentation import shull_forward

    a = np.linspace(0.2, 1.8, 20) * 54e-6  # the 54 um PDMS coating, E* = 1.39 MPa
    force, depth = shull_forward(a, reduced_modulus=1.39e6, radius=3.175e-3, thickness=54e-6,
                                 adhesion_energy=0.02)
    data = tmp_path / "indent.csv"
    data.write_text("force [N],indentation [m],contact_radius [m]\n" + "".join(
        f"{f:.12g},{x:.12g},{r:.12g}\n" for f, x, r in zip(force, depth, a, strict=True)),
        encoding="utf-8")
    assert cli.main(["indent", str(data), "--radius", "3.175", "--thickness", "54 um",
                     "-q"]) == 0
    err = capsys.readouterr().err
    assert "--radius = '3.175' is a bare number, read in SI as 3.175 m" in err
    assert 'did you mean "3.175 mm"?' in err
    assert cli.main(["indent", str(data), "--radius", "3.175 mm", "--thickness", "54e-6",
                     "-q"]) == 0
    assert capsys.readouterr().err == ""  # 54e-6 m is a plausible thickness: silent


def test_dynamic_distances_beyond_the_range_blame_the_option(capsys, monkeypatch):
    """--distances "50" out of range is blamed on --distances, not on apparatus.initial_gap
    (which the user never set)."""
    monkeypatch.chdir(EXAMPLES.parent)
    assert cli.main(["dynamic", "examples/fig4b.toml", "--distances", "50", "--frequency",
                     "10 Hz", "--amplitude", "1 nm", "-q"]) == 2
    err = capsys.readouterr().err
    assert "--distances = '50' is a bare number, read in SI as 50.0 m" in err
    assert "error: --distances = '50' is invalid: the distance 50.00 m is the start gap" in err
    assert 'a bare number is metres: write the unit, e.g. "50 nm"' in err
    assert "apparatus.initial_gap = 50" not in err
    # a distance above 0.01 R runs, with the lubrication warning a scenario file gets
    assert cli.main(["dynamic", "examples/fig4b.toml", "--distances", "1 um, 250 um",
                     "--frequency", "10 Hz", "--amplitude", "1 nm", "--method", "frequency",
                     "-q"]) == 0
    err = capsys.readouterr().err
    assert "warning: --distances: apparatus.initial_gap = 250.0 µm is 0.0131 geometry." in err
    assert "force error is about 2.4 %" in err


def test_the_fmu_names_its_drive_velocity_input():
    """A free sphere FMU (mass, no spring) with a nonzero input names its input
    "drive_velocity", not "protocol.drive_velocity", a name the FMU does not have."""
    from drainage_model.cosim.fmi_support import drainage_parameters, drainage_scenario

    values = {p["name"]: p["start"] for p in drainage_parameters()}
    values.update({"apparatus.mass": 1e-3, "apparatus.spring_constant": 0.0})
    with pytest.raises(ParameterError) as info:
        drainage_scenario(values, 62e-9)
    assert info.value.name == "drive_velocity"
    assert str(info.value).startswith("drive_velocity = 6.2e-08 m/s is invalid: must be 0 m/s")
    assert "protocol.drive_velocity" not in str(info.value)
    # a scenario built directly keeps its own name
    with pytest.raises(ParameterError, match=r"^protocol\.drive_velocity = "):
        load_scenario_text = '[apparatus]\nmass = "1 g"\nspring_constant = "none"\n' \
                             '[protocol]\ndrive_velocity = "62 nm/s"\n'
        from drainage_model.scenario.toml_io import scenario_from_dict, tomllib

        scenario_from_dict(tomllib.loads(load_scenario_text))


@pytest.mark.parametrize(("name", "rheology"), [("retardation_time", "kelvin_voigt"),
                                                ("relaxation_time", "standard_linear_solid")])
def test_fitting_a_viscoelastic_time_on_an_elastic_coating_blames_the_rheology(name, rheology):
    """Fitting a viscoelastic time on an elastic coating blames the missing rheology, not the
    start value ("initial retardation_time = ... is outside the plausible range")."""
    from drainage_model.science.fitting import FitError, MeasuredCurve, fit_curves

    curve = MeasuredCurve(np.array([0.0, 1.0]), np.array([1974e-9, 1900e-9]))
    with pytest.raises(FitError) as info:
        fit_curves([curve], [Scenario.default()], [name])
    assert str(info.value) == (
        f"cannot fit {name}: the scenario's coating.rheology = 'elastic' has no coating."
        f"{name} (it is the input of coating.rheology = {rheology!r}; set that rheology, and "
        "a start value, in the scenario)")
