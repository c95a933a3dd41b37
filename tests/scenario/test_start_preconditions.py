"""Physical preconditions checked before a run: an open gap at t = 0 for every motor program,
the lubrication range of the start gap (a warning with the estimated error, a refusal only
where the model no longer serves), and slips in the motor keys (a bare phase, a drive velocity
beside a program)."""

from __future__ import annotations

import dataclasses as dc
import math
import warnings

import numpy as np
import pytest

from drainage_model import cli
from drainage_model.scenario.errors import ParameterError, PlausibilityWarning
from drainage_model.scenario.lubrication_range import (
    LUBRICATION_GAP_TO_RADIUS,
    MAX_GAP_TO_RADIUS,
    gap_range_message,
    lubrication_error,
)
from drainage_model.scenario.parameters import (
    Apparatus,
    Geometry,
    Oscillation,
    Protocol,
    Scenario,
)
from drainage_model.scenario.toml_io import load_scenario


def write(tmp_path, text: str, name: str = "case.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def caught(func, *args):
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        value = func(*args)
    return value, [str(w.message) for w in seen if issubclass(w.category, PlausibilityWarning)]


# ------------------------------------------------------------------------ the gap at t = 0
PHASED = ('[protocol]\ndrive_velocity = "0 nm/s"\n'
          'oscillation = {amplitude = "2 um", frequency = "1 Hz", phase = "90 deg"}\n')


def test_an_oscillation_that_starts_the_gap_closed_is_refused(tmp_path, capsys):
    """An oscillation whose phase puts X(0) = 2 um beyond h0 = 1974 nm (the gap closed at the
    start) is refused naming protocol.oscillation.phase, not run to a negative gap."""
    with pytest.raises(ParameterError) as info:
        load_scenario(write(tmp_path, PHASED))
    err = info.value
    assert err.name == "protocol.oscillation.phase"
    msg = str(err)
    assert "X(0) = amplitude * sin(phase) = 2000 nm" in msg
    assert "the gap at t = 0 would be h0 - X(0) = -26 nm" in msg
    assert "apparatus.initial_gap = 1974 nm" in msg
    # drainage show refuses it too (exit 2, one line)
    assert cli.main(["show", str(write(tmp_path, PHASED))]) == 2
    assert "protocol.oscillation.phase" in capsys.readouterr().err
    # the same programmatically, and for a gap exactly closed at t = 0
    base = Scenario.default()
    with pytest.raises(ParameterError, match="h0 - X[(]0[)] = 0 nm"):
        dc.replace(base, protocol=dc.replace(base.protocol, oscillation=Oscillation(
            1974e-9, 1.0, math.pi / 2)))


@pytest.mark.parametrize("phase", [0.0, -math.pi / 2, math.pi / 2])
def test_an_oscillation_that_leaves_the_gap_open_is_accepted(phase):
    base = Scenario.default()
    osc = Oscillation(1e-6, 1.0, phase)  # X(0) <= 1 um < h0 = 1974 nm
    s = dc.replace(base, protocol=dc.replace(base.protocol, oscillation=osc))
    assert s.protocol.oscillation == osc


def test_every_other_program_starts_at_x_zero(tmp_path):
    """Segments start at X(0) = 0 by construction, a trajectory's first position must be 0:
    only a phased oscillation can move X(0) (the check above)."""
    traj = tmp_path / "t.csv"
    traj.write_text("time [s],position [nm]\n0,5\n1,10\n", encoding="utf-8")
    from drainage_model.scenario.motor_program import motor_program_for

    with pytest.raises(ParameterError, match="X[(]0[)] = 0"):
        motor_program_for(Protocol(trajectory=str(traj)))


# ------------------------------------------------------------------------ lubrication range
def brenner_drag_factor(gap_to_radius: float, terms: int = 400) -> float:
    """Brenner's (1961) exact Stokes drag on a sphere approaching a plane, F / (6 pi eta a V),
    in bispherical coordinates (cosh alpha = 1 + h/a): the reference of lubrication_error."""
    a = math.acosh(1.0 + gap_to_radius)
    n = np.arange(1, terms + 1, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        num = 2.0 * np.sinh((2 * n + 1) * a) + (2 * n + 1) * np.sinh(2 * a)
        den = 4.0 * np.sinh((n + 0.5) * a) ** 2 - (2 * n + 1) ** 2 * np.sinh(a) ** 2
        t = n * (n + 1) / ((2 * n - 1) * (2 * n + 3)) * (num / den - 1.0)
    return 4.0 / 3.0 * math.sinh(a) * float(np.sum(t[np.isfinite(t)]))


@pytest.mark.parametrize(("ratio", "exact_error"), [(0.01, 0.0190), (0.05, 0.0793),
                                                    (0.1, 0.1459)])
def test_the_lubrication_error_estimate_matches_brenners_exact_drag(ratio, exact_error):
    """The O(h/R) estimate (Cox & Brenner 1967) against the exact series: the lubrication
    drag R/h is low by the printed fraction; the estimate is within 0.3 % of it to 0.1 R."""
    exact = brenner_drag_factor(ratio) * ratio - 1.0
    assert exact == pytest.approx(exact_error, abs=5e-4)
    assert lubrication_error(ratio) == pytest.approx(exact, abs=3e-3)


AFM = '[geometry]\nsphere_radius = "10 um"\n[apparatus]\ninitial_gap = "500 nm"\n'


def test_a_colloidal_probe_start_runs_with_a_warning_of_its_error(tmp_path):
    """R = 10 um, h0 = 500 nm (h0/R = 0.05) runs, with one warning that states its force error."""
    s, messages = caught(load_scenario, write(tmp_path, AFM))
    assert s.apparatus.initial_gap == pytest.approx(500e-9)
    assert len(messages) == 1, messages
    assert "apparatus.initial_gap = 500.0 nm is 0.05 geometry.sphere_radius" in messages[0]
    assert "force error is about 7.9 %" in messages[0]
    # within 0.01 R: no warning (the paper's scene is h0/R = 1e-4)
    _, quiet = caught(load_scenario, write(tmp_path, '[geometry]\nsphere_radius = "1 mm"\n'
                                           '[apparatus]\ninitial_gap = "10 um"\n'))
    assert quiet == []


def test_a_start_gap_beyond_the_model_is_refused_with_the_reason():
    R = 19.1e-3
    Scenario(geometry=Geometry(sphere_radius=R),
             apparatus=Apparatus(initial_gap=MAX_GAP_TO_RADIUS * R))  # the bound itself runs
    with pytest.raises(ParameterError) as info:  # "1974 um" for "1974 nm": 0.103 R
        Scenario(apparatus=Apparatus(initial_gap=1974e-6))
    assert info.value.name == "apparatus.initial_gap"
    assert "must be <= 0.1 * geometry.sphere_radius = 0.00191 m" in str(info.value)
    assert "force error is 14% there; check the unit" in str(info.value)


def test_a_gap_that_leaves_the_range_during_a_run_is_reported():
    s = Scenario(geometry=Geometry(sphere_radius=100e-6), apparatus=Apparatus(
        initial_gap=500e-9))
    t = np.linspace(0.0, 1.0, 5)
    inside = np.linspace(500e-9, 900e-9, 5)
    assert gap_range_message(s, t, inside) is None
    out = gap_range_message(s, t, np.linspace(500e-9, 2.5e-6, 5))
    assert out.startswith("the central gap left the lubrication range (h <= 0.01 R = 1.000 µm)"
                          " by t = 0.5 s and reached 2.500 µm = 0.025 R")
    assert "error there is about 4.3 %" in out and "no longer serves" not in out
    far = gap_range_message(s, t, np.linspace(500e-9, 0.72, 5))  # a free sphere pulled away
    assert "above 0.1 R the model no longer serves" in far
    # a start above the 1 % bound was warned about before the run: only a growth past it
    start = 3e-6
    assert gap_range_message(s, t, np.full(5, start)) is None
    assert LUBRICATION_GAP_TO_RADIUS * 100e-6 < start


def test_drainage_run_warns_when_the_gap_leaves_the_range(tmp_path, capsys):
    path = write(tmp_path, '[geometry]\nsphere_radius = "100 um"\n[apparatus]\n'
                 'initial_gap = "500 nm"\n[protocol]\ndrive_velocity = "-2 um/s"\n'
                 'end_time = "1 s"\n[numerics]\nradial_nodes = 40\n')
    with warnings.catch_warnings():
        warnings.simplefilter("default")
        assert cli.main(["run", str(path)]) == 0
    err = capsys.readouterr().err
    assert "the central gap left the lubrication range" in err and "0.025 R" in err


# ------------------------------------------------------------------------------ motor keys
def test_a_bare_phase_beyond_a_turn_warns_and_names_degrees(tmp_path):
    """A bare phase = 90 is read as 90 rad with a warning that names degrees."""
    text = '[protocol]\noscillation = {amplitude = "1 nm", frequency = "1 Hz", phase = %s}\n'
    _, messages = caught(load_scenario, write(tmp_path, text % "90"))
    assert len(messages) == 1, messages
    assert "protocol.oscillation.phase = 90 is a bare number, read in SI as 90.0 rad" in \
        messages[0]
    assert 'did you mean "90 deg"?' in messages[0]
    for quiet in ('"90 deg"', "1.5", "0", "-3.0"):
        assert caught(load_scenario, write(tmp_path, text % quiet))[1] == [], quiet


@pytest.mark.parametrize("value", ['"62 nm/s"', "6.2e-08", '"10 nm/s"'])
@pytest.mark.parametrize("program", ['segments = [{hold = "10 s"}]', 'trajectory = "t.csv"'])
def test_any_drive_velocity_beside_a_program_is_refused(tmp_path, value, program):
    """Any drive_velocity beside a motor program is refused, the default's value ("62 nm/s")
    included."""
    (tmp_path / "t.csv").write_text("time [s],position [nm]\n0,0\n1,10\n", encoding="utf-8")
    path = write(tmp_path, f"[protocol]\ndrive_velocity = {value}\n{program}\n")
    with pytest.raises(ParameterError) as info:
        load_scenario(path)
    assert info.value.name == "protocol.drive_velocity"
    which = "segments" if program.startswith("segments") else "trajectory"
    assert f"cannot be combined with protocol.{which}" in str(info.value)
    # without drive_velocity the program loads; programmatically the default stays accepted
    path.write_text(f"[protocol]\n{program}\n", encoding="utf-8")
    assert load_scenario(path).protocol.program_kind == which
    assert Protocol(segments=(("hold", 10.0),)).drive_velocity == 62e-9
