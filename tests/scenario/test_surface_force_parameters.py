"""The [surface_forces] table and the free sphere (mass, initial velocity, applied force, no
spring): defaults, units, every rejection, the loader's fills and the TOML/flat round trips."""

from __future__ import annotations

import dataclasses
import math
import textwrap
import warnings
from pathlib import Path

import pytest

from drainage_model.scenario.errors import ParameterError, PlausibilityWarning
from drainage_model.scenario.parameters import (
    SECTIONS,
    Apparatus,
    Protocol,
    Scenario,
    SurfaceForces,
)
from drainage_model.scenario.toml_io import (
    flatten_scenario,
    load_scenario,
    parameter_specs,
    plausibility_messages,
    scenario_from_dict,
    scenario_from_flat,
    scenario_to_dict,
    scenario_to_toml,
    tomllib,
)
from drainage_model.scenario.units import format_quantity, to_si

NM = 1e-9


def write(tmp_path: Path, text: str, name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def load_quietly(path: Path) -> Scenario:
    with warnings.catch_warnings():
        warnings.simplefilter("error", PlausibilityWarning)
        return load_scenario(path)


FREE = Apparatus(spring_constant=None, mass=0.073, initial_velocity=1e-3, applied_force=0.5)
DLVO = SurfaceForces(hamaker_constant=4e-19, retardation_length=100 * NM,
                     equilibrium_gap=0.3 * NM, salt_concentration=1.0,
                     surface_potentials=(-0.05, -0.03), double_layer="constant_charge",
                     valence=2, temperature=310.0, relative_permittivity=70.0)


# ------------------------------------------------------------------------------ defaults
def test_the_default_scenario_is_unchanged():
    s = Scenario()
    assert s == Scenario.default()
    assert list(SECTIONS) == ["geometry", "coating", "fluid", "apparatus", "surface_forces",
                              "protocol", "numerics"]
    assert s.surface_forces == SurfaceForces() and not s.surface_forces.active
    f = s.surface_forces
    assert (f.hamaker_constant, f.retardation_length, f.equilibrium_gap) == (0.0, None, None)
    assert (f.debye_length, f.salt_concentration, f.surface_potentials) == (None, None, ())
    assert (f.valence, f.temperature, f.relative_permittivity, f.double_layer) == (
        1, 298.15, 78.4, "superposition")
    a = s.apparatus
    assert (a.spring_constant, a.mass, a.initial_velocity, a.applied_force) == (
        165.3, 0.0, 0.0, 0.0)
    assert not a.free_sphere and not a.prescribed_motion
    assert s.protocol.drive_velocity == 62e-9
    d = s.dimensionless()
    assert d.beta == pytest.approx(165.3 * 1974e-9**2 / (6 * math.pi * 0.2 * 19.1e-3**2 * 62e-9),
                                   rel=1e-14)


def test_active_and_the_switches():
    assert SurfaceForces(hamaker_constant=4e-19).active
    assert SurfaceForces(hamaker_constant=-1e-20).van_der_waals
    edl = SurfaceForces(debye_length=5 * NM, surface_potentials=(0.01, 0.02))
    assert edl.active and edl.electric_double_layer and not edl.van_der_waals
    # a screening length without potentials is legal and gives no force
    for quiet in (SurfaceForces(debye_length=5 * NM), SurfaceForces(salt_concentration=1.0),
                  SurfaceForces(equilibrium_gap=0.3 * NM)):
        assert not quiet.active


def test_free_sphere_and_no_spring():
    assert FREE.free_sphere and not FREE.prescribed_motion
    assert Apparatus(spring_constant=math.inf).prescribed_motion
    s = Scenario(apparatus=FREE, protocol=Protocol(drive_velocity=0.0))
    # no spring: no beta; the time scale is the free sphere's own h0/U0
    d = s.dimensionless()
    assert d.beta is None
    assert d.time_scale == FREE.initial_gap / FREE.initial_velocity
    with_spring = Scenario(apparatus=dataclasses.replace(FREE, spring_constant=100.0))
    assert with_spring.apparatus.free_sphere and with_spring.dimensionless().beta is not None


# ------------------------------------------------------------------------------- units
@pytest.mark.parametrize(("text", "dimension", "si"), [
    ("4e-19 J", "energy", 4e-19),
    ("40 zJ", "energy", 4e-20),
    ("0.3 nm", "length", 3e-10),
    ("1 mM", "concentration", 1.0),
    ("0.1 M", "concentration", 100.0),
    ("1 mol/L", "concentration", 1000.0),
    ("-50 mV", "potential", -0.05),
    ("25 degC", "temperature", 298.15),
    ("-5 degC", "temperature", 268.15),
    ("77 degF", "temperature", 298.15),
    ("310 K", "temperature", 310.0),
    ("73 g", "mass", 0.073),
    ("1 mm/s", "velocity", 1e-3),
])
def test_new_units_parse(text, dimension, si):
    assert to_si(text, dimension, "x") == si


def test_a_wrong_dimension_names_the_parameter():
    with pytest.raises(ParameterError) as err:
        to_si("25 degC", "length", "surface_forces.equilibrium_gap")
    assert err.value.name == "surface_forces.equilibrium_gap"
    assert "[temperature]" in str(err.value) and "SI unit m" in str(err.value)


def test_print_factors():
    assert format_quantity(-0.05, "mV") == "-50.00 mV"
    assert format_quantity(4e-19, "zJ") == "400.0 zJ"
    assert format_quantity(1.0, "mM") == "1.000 mM"
    assert format_quantity(1e-3, "uM") == "1.000 µM"
    assert format_quantity(0.073, "g") == "73.00 g"
    assert format_quantity(0.0884, "mJ/m^2") == "88.40 mJ/m^2"


def test_specs_of_the_new_keys():
    specs = {s.name: s for s in parameter_specs()}
    units = {"surface_forces.hamaker_constant": "J", "surface_forces.retardation_length": "m",
             "surface_forces.equilibrium_gap": "m", "surface_forces.debye_length": "m",
             "surface_forces.salt_concentration": "mol/m^3", "surface_forces.temperature": "K",
             "surface_forces.relative_permittivity": "", "surface_forces.surface_potentials": "V",
             "apparatus.mass": "kg", "apparatus.initial_velocity": "m/s",
             "apparatus.applied_force": "N", "surface_forces.valence": ""}
    for name, unit in units.items():
        assert specs[name].unit == unit, name
        assert specs[name].description
    assert specs["surface_forces.surface_potentials"].kind == "quantity_list"
    assert specs["surface_forces.double_layer"].choices == (
        "superposition", "constant_potential", "constant_charge")
    assert specs["apparatus.spring_constant"].optional
    assert specs["surface_forces.debye_length"].optional


# ------------------------------------------------------------------------------ errors
def _error(build) -> ParameterError:
    with pytest.raises(ParameterError) as err:
        build()
    message = str(err.value)
    assert "\n" not in message and err.value.name in message
    return err.value


@pytest.mark.parametrize(("build", "name", "fragments"), [
    (lambda: SurfaceForces(equilibrium_gap=0.0), "surface_forces.equilibrium_gap",
     ["0.0 m", "must be > 0 m", "(0, inf) or none"]),
    (lambda: SurfaceForces(equilibrium_gap=-0.3e-9), "surface_forces.equilibrium_gap",
     ["-3e-10 m", "must be > 0 m"]),
    (lambda: SurfaceForces(hamaker_constant=-1e-20, equilibrium_gap=0.3e-9),
     "surface_forces.equilibrium_gap", ["must be none", "-1e-20 J < 0", "attraction"]),
    (lambda: SurfaceForces(debye_length=0.0), "surface_forces.debye_length",
     ["0.0 m", "must be > 0 m"]),
    (lambda: SurfaceForces(debye_length=-1e-9), "surface_forces.debye_length", ["-1e-09 m"]),
    (lambda: SurfaceForces(salt_concentration=0.0), "surface_forces.salt_concentration",
     ["0.0 mol/m^3", "must be > 0 mol/m^3"]),
    (lambda: SurfaceForces(debye_length=1e-8, salt_concentration=1.0),
     "surface_forces.debye_length", ["salt_concentration = 1.0 mol/m^3", "give one of the two"]),
    (lambda: SurfaceForces(debye_length=1e-8, surface_potentials=(1.5, 0.0)),
     "surface_forces.surface_potentials[0]", ["1.5 V", "must be <= 1 V", "[-1, 1]", "mV"]),
    (lambda: SurfaceForces(debye_length=1e-8, surface_potentials=(0.0, -50.0)),
     "surface_forces.surface_potentials[1]", ["-50.0 V", "must be >= -1 V"]),
    (lambda: SurfaceForces(debye_length=1e-8, surface_potentials=(-0.05,)),
     "surface_forces.surface_potentials", ["exactly 2 values", "got 1"]),
    (lambda: SurfaceForces(debye_length=1e-8, surface_potentials=(0.1, 0.1, 0.1)),
     "surface_forces.surface_potentials", ["exactly 2 values", "got 3"]),
    (lambda: SurfaceForces(surface_potentials=(-0.05, -0.05)),
     "surface_forces.surface_potentials",
     ["need a screening length", "surface_forces.debye_length",
      "surface_forces.salt_concentration"]),
    (lambda: SurfaceForces(valence=0), "surface_forces.valence", ["must be >= 1", "[1, 4]"]),
    (lambda: SurfaceForces(valence=5), "surface_forces.valence", ["must be <= 4"]),
    (lambda: SurfaceForces(valence=1.5), "surface_forces.valence", ["must be an integer"]),
    (lambda: SurfaceForces(temperature=0.0), "surface_forces.temperature",
     ["0.0 K", "must be > 0 K"]),
    (lambda: SurfaceForces(relative_permittivity=-1.0), "surface_forces.relative_permittivity",
     ["-1.0", "must be > 0"]),
    (lambda: SurfaceForces(hamaker_constant=math.nan), "surface_forces.hamaker_constant",
     ["nan", "not NaN"]),
    (lambda: SurfaceForces(hamaker_constant=math.inf), "surface_forces.hamaker_constant",
     ["must be finite"]),
    (lambda: SurfaceForces(double_layer="dlvo"), "surface_forces.double_layer",
     ["'dlvo'", "'constant_charge'"]),
    (lambda: Apparatus(mass=-1.0), "apparatus.mass", ["-1.0 kg", "must be >= 0 kg"]),
    (lambda: Apparatus(spring_constant=None), "apparatus.mass",
     ["a sphere on no spring needs a mass > 0", "0.0 kg"]),
    (lambda: Apparatus(spring_constant=math.inf, mass=0.1), "apparatus.mass",
     ["must be 0 kg", "prescribed motion"]),
    (lambda: Apparatus(initial_velocity=1e-3), "apparatus.initial_velocity",
     ["0.001 m/s", "massless sphere"]),
    (lambda: Apparatus(mass=0.1, initial_velocity=math.inf), "apparatus.initial_velocity",
     ["must be finite"]),
    (lambda: Apparatus(applied_force=math.nan), "apparatus.applied_force", ["not NaN"]),
    (lambda: Scenario(apparatus=FREE), "protocol.drive_velocity",
     ["6.2e-08 m/s", "must be 0 m/s", "a sphere on no spring has no motor"]),
    (lambda: Scenario(apparatus=FREE, protocol=Protocol(drive_velocity=0.0,
                                                        motor_stop_time=50.0)),
     "protocol.motor_stop_time", ["must be none", "a sphere on no spring has no motor"]),
])
def test_invalid_values_name_the_parameter(build, name, fragments):
    err = _error(build)
    assert err.name == name
    for fragment in fragments:
        assert fragment in str(err), (fragment, str(err))


# --------------------------------------------------------------------------- TOML files
def test_a_surface_forces_table_with_units(tmp_path):
    s = load_quietly(write(tmp_path, """
        [surface_forces]
        hamaker_constant = "4e-19 J"
        retardation_length = "100 nm"
        equilibrium_gap = "0.3 nm"
        salt_concentration = "1 mM"
        temperature = "25 degC"
        surface_potentials = ["-50 mV", "-30 mV"]
        double_layer = "constant_potential"
    """))
    f = s.surface_forces
    assert (f.hamaker_constant, f.retardation_length, f.equilibrium_gap) == (4e-19, 1e-7, 3e-10)
    assert (f.salt_concentration, f.temperature, f.surface_potentials) == (
        1.0, 298.15, (-0.05, -0.03))
    assert f.double_layer == "constant_potential" and f.active
    assert s.apparatus == Apparatus() and s.protocol.drive_velocity == 62e-9


def test_no_spring_in_a_file_needs_no_protocol(tmp_path):
    """Defaults never make a valid input invalid: with spring "none" an omitted drive
    velocity is 0, not the 62 nm/s default."""
    s = load_quietly(write(tmp_path, """
        [apparatus]
        spring_constant = "none"
        mass = "73 g"
        initial_velocity = "1 mm/s"
        applied_force = "0.5 N"
    """))
    assert s.apparatus.spring_constant is None and s.apparatus.free_sphere
    assert (s.apparatus.mass, s.apparatus.initial_velocity) == (0.073, 1e-3)
    assert s.protocol.drive_velocity == 0.0 and s.protocol.motor_stop_time is None
    # an explicit 0 is fine too; a motor that moves is not
    ok = load_quietly(write(tmp_path, '[apparatus]\nspring_constant = "none"\nmass = 0.1\n'
                                      '[protocol]\ndrive_velocity = 0\n'))
    assert ok.protocol.drive_velocity == 0.0
    for protocol, name in (('drive_velocity = "62 nm/s"', "protocol.drive_velocity"),
                           ('motor_stop_time = "50 s"', "protocol.motor_stop_time")):
        path = write(tmp_path, f'[apparatus]\nspring_constant = "none"\nmass = 0.1\n'
                               f'[protocol]\n{protocol}\n')
        with pytest.raises(ParameterError) as err:
            load_scenario(path)
        assert err.value.name == name and "a sphere on no spring has no motor" in str(err.value)
        assert str(path) in str(err.value)
    with pytest.raises(ParameterError) as err:
        load_scenario(write(tmp_path, '[apparatus]\nspring_constant = "none"\n'))
    assert err.value.name == "apparatus.mass"
    assert "a sphere on no spring needs a mass > 0" in str(err.value)
    assert "not set in the file" in str(err.value)  # mass was left at its default


def test_auto_is_not_a_spring(tmp_path):
    """"auto" stands for the none of a parameter chosen automatically (its default is none);
    for the spring it would silently mean no spring."""
    with pytest.raises(ParameterError) as err:
        load_scenario(write(tmp_path, '[apparatus]\nspring_constant = "auto"\nmass = 0.1\n'))
    assert err.value.name == "apparatus.spring_constant"
    assert load_quietly(write(tmp_path, '[numerics]\nrtol = "auto"\n')).numerics.rtol is None


def test_a_potential_list_error_shows_an_example(tmp_path):
    with pytest.raises(ParameterError) as err:
        load_scenario(write(tmp_path, '[surface_forces]\ndebye_length = "9 nm"\n'
                                      'surface_potentials = {a = 1}\n'))
    assert err.value.name == "surface_forces.surface_potentials"
    assert '["-50 mV", "-30 mV"]' in str(err.value)


def test_flat_no_spring_turns_the_motor_off():
    base = Scenario(protocol=Protocol(motor_stop_time=50.0))
    s = scenario_from_flat({"apparatus.spring_constant": "none", "apparatus.mass": "73 g"},
                           base=base)
    assert s.protocol.drive_velocity == 0.0 and s.protocol.motor_stop_time is None
    assert s.protocol.end_time == base.protocol.end_time
    with pytest.raises(ParameterError) as err:
        scenario_from_flat({"apparatus.spring_constant": None, "apparatus.mass": 0.1,
                            "protocol.drive_velocity": 1e-9})
    assert err.value.name == "protocol.drive_velocity"


@pytest.mark.parametrize("scenario", [
    Scenario(),
    Scenario(surface_forces=DLVO),
    Scenario(apparatus=FREE, protocol=Protocol(drive_velocity=0.0), surface_forces=DLVO),
    Scenario(surface_forces=SurfaceForces(hamaker_constant=-2e-20, debye_length=5 * NM,
                                          surface_potentials=(0.02, 0.02))),
    Scenario(apparatus=Apparatus(mass=0.2, initial_velocity=-1e-4, applied_force=-0.1)),
], ids=["default", "dlvo", "free-sphere", "repulsive-vdw", "mass-on-spring"])
def test_round_trips(scenario, tmp_path):
    d = scenario_to_dict(scenario)
    assert scenario_from_dict(d) == scenario
    text = scenario_to_toml(scenario)
    assert scenario_from_dict(tomllib.loads(text)) == scenario
    assert scenario_from_flat(flatten_scenario(scenario)) == scenario
    assert scenario_from_flat(flatten_scenario(scenario), base=Scenario(name="x")) == scenario
    (tmp_path / "again.toml").write_text(text, encoding="utf-8")
    assert load_scenario(tmp_path / "again.toml") == dataclasses.replace(scenario,
                                                                         name="fig4b")
    if scenario.apparatus.spring_constant is None:
        assert d["apparatus"]["spring_constant"] == "none"
        assert 'spring_constant = "none"' in text
    # optional keys whose default is none are omitted when none
    for key in ("retardation_length", "equilibrium_gap", "debye_length", "salt_concentration"):
        if getattr(scenario.surface_forces, key) is None:
            assert key not in d["surface_forces"]


def test_written_defaults_never_warn():
    for s in (Scenario(surface_forces=DLVO),
              Scenario(apparatus=FREE, protocol=Protocol(drive_velocity=0.0))):
        d = scenario_to_dict(s)
        given = {f"{sec}.{k}": v for sec, table in d.items() if isinstance(table, dict)
                 for k, v in table.items()}
        assert plausibility_messages(s, given) == []


# ------------------------------------------------------------------------- plausibility
def _messages(tmp_path, text):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        load_scenario(write(tmp_path, text))
    return [str(w.message) for w in caught if issubclass(w.category, PlausibilityWarning)]


def test_bare_numbers_out_of_band_warn(tmp_path):
    (msg,) = _messages(tmp_path, "[surface_forces]\nhamaker_constant = 40\n")
    assert "surface_forces.hamaker_constant = 40" in msg and 'did you mean "40 zJ"' in msg
    (msg,) = _messages(tmp_path, "[surface_forces]\ntemperature = 25\n")
    assert "150 to 600 K" in msg
    (msg,) = _messages(tmp_path, "[apparatus]\nmass = 73\n")
    assert 'did you mean "73 g"' in msg
    assert _messages(tmp_path, '[surface_forces]\nhamaker_constant = 4e-19\n'
                               'temperature = 298.15\nequilibrium_gap = 3e-10\n') == []


def test_keys_without_effect_warn(tmp_path):
    (msg,) = _messages(tmp_path, '[surface_forces]\nequilibrium_gap = "0.3 nm"\n')
    assert "surface_forces.equilibrium_gap" in msg and "hamaker_constant = 0" in msg
    (msg,) = _messages(tmp_path, '[apparatus]\nspring_constant = "inf"\n'
                                 'applied_force = "1 mN"\n')
    assert "apparatus.applied_force" in msg and "prescribed motion" in msg
    # a screening length without potentials is legal and quiet
    assert _messages(tmp_path, '[surface_forces]\nsalt_concentration = "1 mM"\n') == []
