"""Validated parameter dataclasses: defaults, every rejection message, dimensionless groups."""

from __future__ import annotations

import dataclasses
import math
import pickle

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from drainage_model.scenario.errors import ParameterError, ScenarioFileError
from drainage_model.scenario.parameters import (
    MAX_RADIAL_NODES,
    Apparatus,
    Coating,
    Fluid,
    Geometry,
    Numerics,
    Protocol,
    Scenario,
)

NAN = math.nan
INF = math.inf


# ------------------------------------------------------------------------------ defaults
def test_default_is_the_papers_fig4b_case():
    s = Scenario.default()
    assert s == Scenario()
    assert s.name == "fig4b"
    assert s.geometry.sphere_radius == 19.1e-3
    assert (s.coating.model, s.coating.thickness) == ("layered", 54e-6)
    assert (s.coating.youngs_modulus, s.coating.poisson_ratio) == (1.05e6, 0.5)
    assert (s.fluid.viscosity, s.fluid.shifted_plane, s.fluid.slip_length) == (0.2, 35e-9, 0.0)
    assert (s.apparatus.spring_constant, s.apparatus.initial_gap) == (165.3, 1974e-9)
    p = s.protocol
    assert (p.drive_velocity, p.motor_stop_time, p.end_time) == (62e-9, None, 120.0)
    assert (p.output_interval, p.profile_times) == (0.5, (71.2,))
    assert s.numerics.outer_radius is None
    assert s.outer_radius == pytest.approx(0.1 * 19.1e-3, rel=1e-15)


def test_reduced_modulus():
    assert Coating().reduced_modulus == pytest.approx(1.05e6 / 0.75, rel=1e-15)
    assert Coating(poisson_ratio=0.0).reduced_modulus == 1.05e6
    assert Coating(model="rigid").reduced_modulus == INF


def test_dimensionless_groups_of_fig4b():
    d = Scenario.default().dimensionless()
    R, h0, delta, eta, V, k = 19.1e-3, 1974e-9, 54e-6, 0.2, 62e-9, 165.3
    e_star = 1.05e6 / 0.75
    assert d.T == pytest.approx(delta / math.sqrt(R * h0), rel=1e-14)
    assert d.T == pytest.approx(0.278, abs=1e-3)  # the paper's "T = 0.3"
    assert d.kappa == pytest.approx(eta * V * R**1.5 / (e_star * h0**2.5), rel=1e-14)
    assert d.beta == pytest.approx(k * h0**2 / (6 * math.pi * eta * R**2 * V), rel=1e-14)
    assert d.hs_hat == pytest.approx(35e-9 / h0, rel=1e-14)
    assert d.length_scale == pytest.approx(math.sqrt(R * h0), rel=1e-14)
    assert d.time_scale == pytest.approx(h0 / V, rel=1e-14)
    assert set(d.as_dict()) >= {"T", "kappa", "beta", "hs_hat"}


def test_dimensionless_groups_undefined_cases_are_none():
    s = Scenario.default()
    rigid = dataclasses.replace(s, coating=Coating(model="rigid"))
    assert rigid.dimensionless().T is None and rigid.dimensionless().kappa is None
    half = dataclasses.replace(s, coating=Coating(model="half_space", thickness=None))
    assert half.dimensionless().T is None and half.dimensionless().kappa is not None
    stiff = dataclasses.replace(s, apparatus=Apparatus(spring_constant=INF))
    assert stiff.dimensionless().beta is None
    still = dataclasses.replace(s, protocol=Protocol(drive_velocity=0.0))
    d = still.dimensionless()
    assert d.beta is None and d.time_scale is None and d.kappa == 0.0
    retract = dataclasses.replace(s, protocol=Protocol(drive_velocity=-62e-9))
    assert retract.dimensionless().beta == pytest.approx(s.dimensionless().beta)


@given(
    lam=st.floats(1e-3, 1e3),
    R=st.floats(1e-4, 0.1),
    h0_over_R=st.floats(1e-6, 1e-3),
    T=st.floats(0.01, 10.0),
    E=st.floats(1e3, 1e9),
    nu=st.floats(0.0, 0.5),
    eta=st.floats(1e-3, 10.0),
    V=st.floats(1e-10, 1e-5),
    k=st.floats(1.0, 1e4),
)
def test_dimensionless_groups_invariant_under_similarity(lam, R, h0_over_R, T, E, nu, eta, V,
                                                         k):
    """Scaling all lengths by lam at fixed pressures and times (so k -> lam k, V -> lam V)
    leaves T, kappa, beta, hs/h0 unchanged."""
    def scenario(s):
        h0 = h0_over_R * R * s
        return Scenario(
            geometry=Geometry(R * s),
            coating=Coating(thickness=T * math.sqrt(R * h0_over_R * R) * s,
                            youngs_modulus=E, poisson_ratio=nu),
            fluid=Fluid(viscosity=eta, shifted_plane=0.01 * h0),
            apparatus=Apparatus(spring_constant=k * s, initial_gap=h0),
            protocol=Protocol(drive_velocity=V * s),
        )

    a, b = scenario(1.0).dimensionless(), scenario(lam).dimensionless()
    for name in ("T", "kappa", "beta", "hs_hat"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-9)
    assert a.T == pytest.approx(T, rel=1e-12)


# ----------------------------------------------------------------------- accepted edges
@pytest.mark.parametrize(
    "make",
    [
        lambda: Coating(poisson_ratio=0.0),
        lambda: Coating(poisson_ratio=0.5),
        lambda: Coating(model="half_space", thickness=None),
        lambda: Coating(model="half_space", thickness=INF),
        lambda: Coating(model="rigid", thickness=None, youngs_modulus=None, poisson_ratio=None),
        lambda: Coating(model="rigid", youngs_modulus=INF),
        lambda: Fluid(shifted_plane=0.0, slip_length=10e-9, slip_walls="one"),
        lambda: Apparatus(spring_constant=INF),
        lambda: Protocol(drive_velocity=-62e-9),
        lambda: Protocol(drive_velocity=0.0),
        lambda: Protocol(motor_stop_time=0.0),
        lambda: Protocol(motor_stop_time=500.0),
        lambda: Protocol(profile_times=()),
        lambda: Protocol(profile_times=[0.0, 50, 120.0]),
        lambda: Protocol(end_time=1.0, output_interval=1.0, profile_times=()),
        lambda: Numerics(radial_nodes=20),
        lambda: Numerics(radial_nodes=MAX_RADIAL_NODES),
        lambda: Numerics(radial_nodes=300.0),
        lambda: Numerics(radial_nodes=np.int64(300)),
        lambda: Numerics(rtol=1e-12),
        lambda: Numerics(rtol=0.1),
        lambda: Numerics(on_contact="continue", outer_radius=5e-3),
    ],
)
def test_valid_edge_values_are_accepted(make):
    make()


def test_values_are_normalised_to_python_floats_and_ints():
    g = Geometry(np.float64(0.02))
    assert type(g.sphere_radius) is float
    assert type(Geometry(1).sphere_radius) is float
    n = Numerics(radial_nodes=300.0, max_steps=np.int32(10))
    assert type(n.radial_nodes) is int and type(n.max_steps) is int
    p = Protocol(profile_times=[np.float32(1.5), 2])
    assert p.profile_times == (1.5, 2.0) and isinstance(p.profile_times, tuple)


def test_frozen_and_replace_revalidates():
    s = Scenario.default()
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.geometry.sphere_radius = 1.0  # type: ignore[misc]
    with pytest.raises(ParameterError, match="coating.thickness"):
        dataclasses.replace(s.coating, thickness=-1.0)
    t = dataclasses.replace(s, coating=dataclasses.replace(s.coating, thickness=147e-6))
    assert t.coating.thickness == 147e-6 and s.coating.thickness == 54e-6
    assert hash(t) != hash(s) and t != s


def test_outer_radius_for():
    g = Geometry(0.02)
    assert Numerics().outer_radius_for(g) == pytest.approx(2e-3, rel=1e-15)
    assert Numerics(outer_radius=5e-3).outer_radius_for(g) == 5e-3


# --------------------------------------------------------------------------- rejections
# (constructor, dotted name, value text in the message, valid-range text in the message)
INVALID = [
    *[(lambda v=v: Geometry(sphere_radius=v), "geometry.sphere_radius", txt, "(0, inf)")
      for v, txt in [(0.0, "0.0 m"), (-0.01, "-0.01 m"), (NAN, "nan m"), (INF, "inf m")]],
    *[(lambda v=v: Coating(thickness=v), "coating.thickness", txt, "(0, inf)")
      for v, txt in [(0.0, "0.0 m"), (-5e-05, "-5e-05 m"), (NAN, "nan m"), (INF, "inf m")]],
    *[(lambda v=v: Coating(youngs_modulus=v), "coating.youngs_modulus", txt, "(0, inf)")
      for v, txt in [(0.0, "0.0 Pa"), (-1e6, "-1000000.0 Pa"), (NAN, "nan Pa"),
                     (INF, "inf Pa")]],
    *[(lambda v=v: Coating(poisson_ratio=v), "coating.poisson_ratio", txt, "[0, 0.5]")
      for v, txt in [(-0.1, "-0.1"), (0.5000001, "0.5000001"), (NAN, "nan"), (1.0, "1.0")]],
    *[(lambda v=v: Fluid(viscosity=v), "fluid.viscosity", txt, "(0, inf)")
      for v, txt in [(0.0, "0.0 Pa*s"), (-0.2, "-0.2 Pa*s"), (NAN, "nan Pa*s"),
                     (INF, "inf Pa*s")]],
    *[(lambda v=v: Fluid(shifted_plane=v), "fluid.shifted_plane", txt, "[0, inf)")
      for v, txt in [(-1e-9, "-1e-09 m"), (NAN, "nan m"), (INF, "inf m")]],
    (lambda: Fluid(slip_length=-1e-9), "fluid.slip_length", "-1e-09 m", "[0, inf)"),
    *[(lambda v=v: Apparatus(spring_constant=v), "apparatus.spring_constant", txt,
       "(0, inf] or none")
      for v, txt in [(0.0, "0.0 N/m"), (-165.3, "-165.3 N/m"), (NAN, "nan N/m"),
                     (-INF, "-inf N/m")]],
    *[(lambda v=v: Apparatus(initial_gap=v), "apparatus.initial_gap", txt, "(0, inf)")
      for v, txt in [(0.0, "0.0 m"), (-1974e-9, "-1.974e-06 m"), (NAN, "nan m"),
                     (INF, "inf m")]],
    *[(lambda v=v: Protocol(end_time=v, profile_times=()), "protocol.end_time", txt, "(0, inf)")
      for v, txt in [(0.0, "0.0 s"), (-120.0, "-120.0 s"), (NAN, "nan s"), (INF, "inf s")]],
    (lambda: Protocol(output_interval=0.0), "protocol.output_interval", "0.0 s", "(0, 120]"),
    (lambda: Protocol(output_interval=-0.5), "protocol.output_interval", "-0.5 s", "(0, 120]"),
    (lambda: Protocol(output_interval=121.0), "protocol.output_interval", "121.0 s", "(0, 120]"),
    (lambda: Protocol(motor_stop_time=-1.0), "protocol.motor_stop_time", "-1.0 s",
     "[0, inf) or none"),
    (lambda: Protocol(motor_stop_time=NAN), "protocol.motor_stop_time", "nan s",
     "[0, inf) or none"),
    (lambda: Protocol(drive_velocity=NAN), "protocol.drive_velocity", "nan m/s", "(-inf, inf)"),
    (lambda: Protocol(drive_velocity=INF), "protocol.drive_velocity", "inf m/s", "(-inf, inf)"),
    (lambda: Protocol(profile_times=(80.0, 70.0)), "protocol.profile_times[1]", "70.0 s",
     "increasing times in [0, 120] s"),
    (lambda: Protocol(profile_times=(80.0, 80.0)), "protocol.profile_times[1]", "80.0 s",
     "increasing times in [0, 120] s"),
    (lambda: Protocol(profile_times=(-1.0,)), "protocol.profile_times[0]", "-1.0 s", "[0, 120]"),
    (lambda: Protocol(profile_times=(121.0,)), "protocol.profile_times[0]", "121.0 s",
     "[0, 120]"),
    (lambda: Protocol(profile_times="71.2"), "protocol.profile_times", "'71.2'",
     "increasing times in [0, 120] s"),
    *[(lambda v=v: Numerics(rtol=v), "numerics.rtol", txt, "[1e-12, 0.1] or none")
      for v, txt in [(0.0, "0.0"), (1e-13, "1e-13"), (0.5, "0.5"), (NAN, "nan")]],
    *[(lambda v=v: Numerics(atol=v), "numerics.atol", txt, "(0, inf)")
      for v, txt in [(0.0, "0.0 m"), (-1e-12, "-1e-12 m"), (NAN, "nan m")]],
    *[(lambda v=v: Numerics(radial_nodes=v), "numerics.radial_nodes", txt, "integers [20, 4000]")
      for v, txt in [(19, "19"), (0, "0"), (-200, "-200"), (4001, "4001"), (20.5, "20.5"),
                     (True, "True"), ("200", "'200'"), (NAN, "nan")]],
    (lambda: Numerics(outer_radius=0.0), "numerics.outer_radius", "0.0 m", "(0, inf) or none"),
    (lambda: Numerics(outer_radius=NAN), "numerics.outer_radius", "nan m", "(0, inf) or none"),
    (lambda: Numerics(on_contact="ignore"), "numerics.on_contact", "'ignore'",
     "'stop' | 'continue'"),
    (lambda: Numerics(max_steps=0), "numerics.max_steps", "0", "integers [1, inf)"),
    (lambda: Coating(model="elastic"), "coating.model", "'elastic'",
     "'layered' | 'half_space' | 'rigid'"),
    (lambda: Coating(thickness=None), "coating.thickness", "None", "(0, inf)"),
    (lambda: Coating(model="half_space", thickness=-1.0), "coating.thickness", "-1.0 m",
     "(0, inf] or none"),
    (lambda: Coating(model="rigid", youngs_modulus=0.0), "coating.youngs_modulus", "0.0 Pa",
     "(0, inf] or none"),
    (lambda: Fluid(slip_walls="none"), "fluid.slip_walls", "'none'", "'one' | 'both'"),
    (lambda: Geometry(sphere_radius="19.1 mm"), "geometry.sphere_radius", "'19.1 mm'",
     "(0, inf)"),
    (lambda: Geometry(sphere_radius=True), "geometry.sphere_radius", "True", "(0, inf)"),
    (lambda: Scenario(apparatus=Apparatus(initial_gap=1974e-6)), "apparatus.initial_gap",
     "0.001974 m", "(0, 0.00191] m"),
    (lambda: Scenario(numerics=Numerics(outer_radius=0.05)), "numerics.outer_radius", "0.05 m",
     "(0, 0.0191] m"),
    (lambda: Scenario(name=""), "name", "''", "a non-empty one-line string"),
    (lambda: Scenario(geometry=19.1e-3), "geometry", "0.0191", "a Geometry instance"),
]


@pytest.mark.parametrize(
    ("make", "name", "value_text", "valid_text"),
    INVALID,
    ids=[f"{name}={txt}" for _, name, txt, _ in INVALID],
)
def test_invalid_value_names_parameter_value_and_range(make, name, value_text, valid_text):
    with pytest.raises(ParameterError) as info:
        make()
    err = info.value
    message = str(err)
    assert err.name == name
    assert message.startswith(f"{name} = {value_text} is invalid: ")
    label = "values" if valid_text.startswith("'") else "range"
    assert message.endswith(f"(valid {label} {valid_text})")
    assert err.valid == valid_text
    assert "\n" not in message
    assert not isinstance(err, ScenarioFileError)


def test_message_format_of_the_brief():
    with pytest.raises(ParameterError) as info:
        Coating(thickness=-5e-05)
    assert str(info.value) == (
        "coating.thickness = -5e-05 m is invalid: must be > 0 m (valid range (0, inf))"
    )
    assert info.value.value == -5e-05


def test_radial_node_limit_gives_the_memory_reason():
    with pytest.raises(ParameterError) as info:
        Numerics(radial_nodes=5000)
    assert "dense" in str(info.value) and "128 MB" in str(info.value)


def test_profile_time_errors_refer_to_end_time():
    with pytest.raises(ParameterError, match=r"protocol\.end_time"):
        Protocol(end_time=50.0, profile_times=(71.2,))  # a profile time after the end


def test_parameter_error_is_value_error_and_pickles():
    with pytest.raises(ValueError):
        Fluid(viscosity=-1.0)
    err = ParameterError("fluid.viscosity", -1.0, "(0, inf)", requirement="must be > 0 Pa*s",
                         unit="Pa*s")
    back = pickle.loads(pickle.dumps(err))
    assert (back.name, back.value, back.valid, str(back)) == (
        err.name, err.value, err.valid, str(err))
    src = err.with_source("x.toml")
    assert str(src) == "x.toml: " + str(err) and src.name == err.name
    sfe = pickle.loads(pickle.dumps(ScenarioFileError("a.b", "unknown key 'a.b'")))
    assert isinstance(sfe, ScenarioFileError) and str(sfe) == "unknown key 'a.b'"


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_any_float_radius_is_accepted_iff_positive_and_finite(x):
    if x > 0 and math.isfinite(x):
        assert Geometry(x).sphere_radius == x
    else:
        with pytest.raises(ParameterError, match=r"^geometry\.sphere_radius = "):
            Geometry(x)


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_any_float_poisson_ratio_is_accepted_iff_in_0_to_half(x):
    if 0.0 <= x <= 0.5:
        assert Coating(poisson_ratio=x).poisson_ratio == x
    else:
        with pytest.raises(ParameterError, match=r"valid range \[0, 0\.5\]"):
            Coating(poisson_ratio=x)
