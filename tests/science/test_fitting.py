"""``drainage fit``: data files, the model at data times, and parameter recovery on synthetic
curves where the truth is known.

Synthetic data are made by the same model on the fit's own numerics (100 radial nodes,
rtol 1e-6), so that without noise the truth is an exact zero of the residual: the estimate must
then match to far better than 1e-3 (we ask 1e-5; measured ~1e-13). With Gaussian noise of 1 nm
(fixed seed) the truth must lie within 3 standard errors and inside the 95 % interval, and the
residual rms must estimate the noise. The bias from fitting at 100 nodes data made on a
converged grid was measured at 1.5e-3 relative (README), far below the noise-limited stderr.
"""

from __future__ import annotations

import dataclasses as dc
import json

import numpy as np
import pytest

from drainage_model import cli
from drainage_model.scenario.csv_io import write_timeseries
from drainage_model.scenario.parameters import Scenario
from drainage_model.scenario.toml_io import save_scenario
from drainage_model.science.fitting import (
    FitError,
    MeasuredCurve,
    fit_curves,
    fit_numerics,
    model_curve,
    parse_initial,
    read_curve,
)
from drainage_model.solver.simulation import simulate

NODES = 100
HS_TRUE = 35e-9
E_TRUE = 1.05e6


def short(end=80.0, V=62e-9, hs=HS_TRUE, E=E_TRUE, **protocol):
    s = Scenario.default()
    s = dc.replace(s, coating=dc.replace(s.coating, youngs_modulus=E),
                   fluid=dc.replace(s.fluid, shifted_plane=hs),
                   protocol=dc.replace(s.protocol, end_time=end, drive_velocity=V,
                                       profile_times=(), **protocol))
    return fit_numerics(s, NODES, 1e-6)


@pytest.fixture(scope="module")
def synthetic():
    """A noise-free central-gap curve (0.5 ... 80 s every 0.5 s) and its force."""
    t = np.arange(0.5, 80.01, 0.5)
    gap, force, _ = model_curve(short(), t)
    return t, gap, force


# ---------------------------------------------------------------------------- data files
def test_plain_csv_units_are_converted_with_pint(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("time [ms],central_gap [nm],hydrodynamic_force [mN],note\n"
                 "500,1960.5,0.01,a\n" "1000,1950,0.02,b\n".replace(",a", ",1")
                 .replace(",b", ",2"))
    c = read_curve(p)
    np.testing.assert_allclose(c.time, [0.5, 1.0], rtol=1e-15)
    np.testing.assert_allclose(c.central_gap, [1960.5e-9, 1950e-9], rtol=1e-14)
    np.testing.assert_allclose(c.hydrodynamic_force, [1e-5, 2e-5], rtol=1e-14)
    assert c.scenario is None


def test_units_from_a_comment_line(tmp_path):
    p = tmp_path / "m.csv"
    p.write_text("# units: time [min], central_gap [um]\ntime,central_gap\n1,2\n2,1.5\n")
    c = read_curve(p)
    np.testing.assert_allclose(c.time, [60.0, 120.0])
    np.testing.assert_allclose(c.central_gap, [2e-6, 1.5e-6])
    assert c.hydrodynamic_force is None


def test_own_timeseries_format_with_its_scenario(tmp_path):
    s = short(end=5.0)
    res = simulate(s)
    p = tmp_path / "timeseries.csv"
    write_timeseries(res, p)
    c = read_curve(p)
    np.testing.assert_array_equal(c.time, res.time)
    np.testing.assert_array_equal(c.central_gap, res.central_gap)
    np.testing.assert_array_equal(c.hydrodynamic_force, res.hydrodynamic_force)
    assert c.scenario == s


@pytest.mark.parametrize("text, message", [
    ("time,central_gap\n1,2\n2,3\n", "no unit for column 'time'"),
    ("time [s],central_gap [Pa]\n1,2\n2,3\n", "expected a length"),
    ("time [s],gap [nm]\n1,2\n2,3\n", "missing column 'central_gap'"),
    ("time [s],central_gap [nm]\n2,2\n1,3\n", "strictly increasing"),
    ("time [s],central_gap [nm]\n1,nan\n2,3\n", "non-finite"),
    ("time [s],central_gap [nm]\n1,2\n", "at least 2 data rows"),
    ("time [s],central_gap [nm]\n1,2\n2,x\n", "cannot read the numbers"),
])
def test_bad_data_files_are_rejected(tmp_path, text, message):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(ValueError, match=message):
        read_curve(p)


def test_parse_initial_converts_units():
    assert parse_initial(["shifted_plane=12 nm", "youngs_modulus = 1.2 MPa"]) == {
        "shifted_plane": pytest.approx(12e-9, rel=1e-15),
        "youngs_modulus": pytest.approx(1.2e6, rel=1e-15)}
    with pytest.raises(FitError, match="NAME=VALUE"):
        parse_initial(["viscosity=1"])


# ------------------------------------------------------------------------------- the model
def test_model_curve_equals_the_simulated_time_series():
    """The fit's model values (profiles at the data times) are the run's own outputs."""
    s = dc.replace(short(end=60.0), protocol=dc.replace(short(end=60.0).protocol,
                                                        output_interval=2.0))
    res = simulate(s)
    gap, force, _ = model_curve(s, res.time[1:])
    np.testing.assert_allclose(gap, res.central_gap[1:], rtol=1e-12)
    np.testing.assert_allclose(force, res.hydrodynamic_force[1:], rtol=1e-12)


def test_model_curve_after_contact_is_closed():
    s = short(end=200.0, hs=150e-9)  # a large shifted plane reaches contact
    t = np.arange(10.0, 200.0, 10.0)
    gap, force, run = model_curve(s, t)
    assert run.contact is not None
    after = t > run.contact.time
    assert after.any() and np.all(gap[after] == 0.0)
    assert np.all(gap[~after] > 0.0)
    assert np.all(force[after] == force[after][0])


# ---------------------------------------------------------------------------- recovery
def test_noise_free_recovery_of_the_shifted_plane(synthetic):
    t, gap, _ = synthetic
    start = short(hs=10e-9)
    r = fit_curves([MeasuredCurve(t, gap)], [start], radial_nodes=NODES)
    (hs,), (err,) = r.values, r.stderr
    assert r.success
    assert r.initial[0] == 10e-9
    assert abs(hs - HS_TRUE) / HS_TRUE < 1e-5
    assert err < 1e-3 * 1e-9  # the residual is ~0: the interval collapses
    assert r.nfev < 25


def test_noisy_recovery_truth_within_the_interval(synthetic):
    t, gap, _ = synthetic
    rng = np.random.default_rng(20180830)
    sigma = 1e-9
    data = gap + sigma * rng.standard_normal(t.size)
    r = fit_curves([MeasuredCurve(t, data)], [short(hs=10e-9)], radial_nodes=NODES)
    (hs,), (err,) = r.values, r.stderr
    assert abs(hs - HS_TRUE) < 3 * err
    assert r.ci95[0, 0] < HS_TRUE < r.ci95[0, 1]
    assert r.residual_rms == pytest.approx(1.0, abs=0.15)  # in units of sigma = 1 nm
    # calibration: linear theory with the true sigma, sigma / |dh/dhs|, the sensitivity from
    # central differences of +-0.5 nm (independent of the fit's own Jacobian)
    up, _, _ = model_curve(short(hs=HS_TRUE + 0.5e-9), t)
    down, _, _ = model_curve(short(hs=HS_TRUE - 0.5e-9), t)
    expected = sigma / np.linalg.norm((up - down) / 1e-9)
    assert err == pytest.approx(expected, rel=0.15)


def test_shared_shifted_plane_and_modulus_from_two_experiments():
    """Two drive velocities, one h_s and one E for both (the paper's multi-experiment fit)."""
    t1 = np.arange(1.0, 60.01, 1.0)
    t2 = np.arange(1.0, 40.01, 1.0)
    s1, s2 = short(end=60.0), short(end=40.0, V=93e-9)
    g1, _, _ = model_curve(s1, t1)
    g2, _, _ = model_curve(s2, t2)
    starts = [dc.replace(s, fluid=dc.replace(s.fluid, shifted_plane=15e-9),
                         coating=dc.replace(s.coating, youngs_modulus=1.4e6)) for s in (s1, s2)]
    r = fit_curves([MeasuredCurve(t1, g1), MeasuredCurve(t2, g2)], starts,
                   ["shifted_plane", "youngs_modulus"], radial_nodes=NODES)
    np.testing.assert_allclose(r.values, [HS_TRUE, E_TRUE], rtol=1e-4)
    assert r.n_points == t1.size + t2.size
    assert [s.protocol.drive_velocity for s in r.scenarios] == [62e-9, 93e-9]
    assert all(s.fluid.shifted_plane == r.values[0] for s in r.scenarios)


def test_fit_input_errors(synthetic):
    t, gap, force = synthetic
    c = MeasuredCurve(t, gap)
    s = short()
    with pytest.raises(FitError, match="cannot fit 'viscosity'"):
        fit_curves([c], [s], ["viscosity"])
    with pytest.raises(FitError, match="2 scenarios for 1 data files"):
        fit_curves([c], [s, s])
    with pytest.raises(FitError, match="no data file has a hydrodynamic_force"):
        fit_curves([c], [s], use_force=True)
    with pytest.raises(FitError, match="not fitted"):
        fit_curves([c], [s], initial={"youngs_modulus": 1e6})


# ------------------------------------------------------------------------------------ CLI
def test_cli_fit_two_formats_writes_json_and_plot(tmp_path, capsys):
    t = np.arange(1.0, 50.01, 1.0)
    gap, force, _ = model_curve(short(end=50.0), t)
    rng = np.random.default_rng(5)
    plain = tmp_path / "plain.csv"
    with open(plain, "w") as fh:
        fh.write("time [s],central_gap [nm],hydrodynamic_force [mN]\n")
        for row in zip(t, (gap + 1e-9 * rng.standard_normal(t.size)) * 1e9, force * 1e3,
                       strict=True):
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    own = tmp_path / "timeseries.csv"
    write_timeseries(simulate(dc.replace(short(end=50.0), protocol=dc.replace(
        short(end=50.0).protocol, output_interval=2.0))), own)
    scen = tmp_path / "start.toml"
    save_scenario(short(hs=10e-9), scen)
    out = tmp_path / "fit"
    status = cli.main(["fit", str(plain), str(own), "-s", str(scen), "--fit",
                       "shifted_plane", "--radial-nodes", str(NODES), "-o", str(out)])
    text = capsys.readouterr().out
    assert status == 0
    assert "shifted_plane = " in text and "95 % interval" in text
    doc = json.loads((out / "fit.json").read_text())
    assert set(doc) == {"shifted_plane"}
    entry = doc["shifted_plane"]
    assert entry["unit"] == "m" and entry["initial"] == pytest.approx(10e-9)
    assert abs(entry["value"] - HS_TRUE) < 3 * entry["stderr"] + 1e-12
    assert entry["ci95_low"] < entry["value"] < entry["ci95_high"]
    png = (out / "fit.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) < 150_000


@pytest.mark.parametrize("args, message", [
    (["nofile.csv", "-s", "x.toml"], "No such file or directory"),
    (["{plain}"], "no scenario for"),
    (["{plain}", "{plain}", "{plain}", "-s", "{scen}", "-s", "{scen}"], "2 --scenario"),
    (["{plain}", "-s", "{scen}", "--sigma-gap", "2 s"], "expected a length"),
    (["{plain}", "-s", "{scen}", "--initial", "shifted_plane"], "NAME=VALUE"),
])
def test_cli_fit_bad_input_is_one_line_exit_2(tmp_path, capsys, args, message):
    plain = tmp_path / "plain.csv"
    plain.write_text("time [s],central_gap [nm]\n1,1900\n2,1800\n")
    scen = tmp_path / "s.toml"
    save_scenario(short(), scen)
    argv = ["fit", *(a.format(plain=plain, scen=scen) for a in args)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("drainage: error: ") and err.count("\n") == 1
    assert message in err
