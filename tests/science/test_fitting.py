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
import re

import numpy as np
import pytest

from drainage_model import cli
from drainage_model.scenario.csv_io import write_timeseries
from drainage_model.scenario.parameters import Scenario
from drainage_model.scenario.toml_io import save_scenario
from drainage_model.science.fitting import (
    FitError,
    FitResult,
    MeasuredCurve,
    fit_curves,
    fit_numerics,
    model_curve,
    parse_initial,
    plot_fit,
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


@pytest.mark.parametrize("delimiter", [",", ";", "\t"])
def test_spreadsheet_export_is_read(tmp_path, delimiter):
    """What spreadsheet exports contain: a UTF-8 BOM, quoted names, CRLF line ends, a text
    column, an empty column name, comment and blank lines, an empty row, a ';' or tab
    delimiter. Before the csv-module reader each of these was an error."""
    d = delimiter
    rows = [f'"Sample"{d}"time [s]"{d}"central_gap [nm]"{d}"note, free text"{d}',
            "# exported by a spreadsheet", "",
            f'"PDMS-1"{d}0.5{d}1960.5{d}"ok"{d}', f"{d}{d}{d}{d}",
            f'"PDMS-1"{d}1.0{d}1950{d}"a, b"{d}', ""]
    p = tmp_path / "export.csv"
    p.write_bytes(("\ufeff" + "\r\n".join(rows)).encode("utf-8"))
    c = read_curve(p)
    np.testing.assert_array_equal(c.time, [0.5, 1.0])
    np.testing.assert_allclose(c.central_gap, [1960.5e-9, 1950e-9], rtol=1e-14)
    assert c.hydrodynamic_force is None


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
    ("time [s],central_gap [nm]\n1,2\n2,x\n",
     r"bad.csv: line 3, column 'central_gap \[nm\]': cannot read 'x' as a number"),
    ("time [s],central_gap [nm]\n1,2\n\n2,\n", r"line 4, column 'central_gap \[nm\]': empty"),
    ("time [s];central_gap [nm]\n1;2\n2;1,5\n", r"line 3, column .*'1,5'.*decimal comma"),
    ("time [s],central_gap [nm]\n1,2\n2,1,5\n", "line 3 has 3 fields, .* 2 .*decimal comma"),
    ("time [s],time [s],central_gap [nm]\n1,1,2\n2,2,3\n", "'time' appears twice"),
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


def test_bare_initial_numbers_are_si_and_checked():
    """A bare number is SI; one outside the plausible range (h_s in [0, 100 um], E in
    [100 Pa, 10 TPa]) is an error saying in which unit it was read: ``shifted_plane=10`` was
    taken as 10 m and fitted to 1e10 nm +- inf."""
    assert parse_initial(["shifted_plane=3.5e-8"]) == {"shifted_plane": 3.5e-8}
    assert parse_initial(["youngs_modulus=1.05e6"]) == {"youngs_modulus": 1.05e6}
    with pytest.raises(FitError, match=r"shifted_plane = 10 m is outside the plausible range "
                                       r"\[0 m, 0.0001 m\] \(a bare number is SI: 10 m; write the "
                                       r"unit, e.g. shifted_plane='10 nm'\)"):
        parse_initial(["shifted_plane=10"])
    with pytest.raises(FitError, match=r"youngs_modulus = 1.05 Pa .* bare number is SI"):
        parse_initial(["youngs_modulus=1.05"])
    with pytest.raises(FitError, match=r"shifted_plane = -1e-09 m is outside"):
        parse_initial(["shifted_plane=-1 nm"])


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


@pytest.mark.parametrize("start", [0.0, 10e-9, 100e-9])
def test_noisy_recovery_truth_within_the_interval(synthetic, start):
    """From the natural start h_s = 0 (no slip; used to stop there after 4 evaluations with
    rms 23 nm and report success), from 10 nm and from 100 nm: the scan brackets the minimum
    and the local fit converges to it. The evaluation budget (scan + local fit) is 20; the
    measured counts are 9-12 (README)."""
    t, gap, _ = synthetic
    rng = np.random.default_rng(20180830)
    sigma = 1e-9
    data = gap + sigma * rng.standard_normal(t.size)
    r = fit_curves([MeasuredCurve(t, data)], [short(hs=start)], radial_nodes=NODES)
    (hs,), (err,) = r.values, r.stderr
    assert abs(hs - HS_TRUE) < 3 * err
    assert r.initial[0] == start
    assert r.success and r.ok, r.warnings
    assert r.ci95[0, 0] < HS_TRUE < r.ci95[0, 1]
    assert r.interval == ["wald"]
    assert r.residual_rms == pytest.approx(1.0, abs=0.15)  # in units of sigma = 1 nm
    assert r.nfev <= 20
    # calibration: linear theory with the true sigma, sigma / |dh/dhs|, the sensitivity from
    # central differences of +-0.5 nm (independent of the fit's own Jacobian)
    up, _, _ = model_curve(short(hs=HS_TRUE + 0.5e-9), t)
    down, _, _ = model_curve(short(hs=HS_TRUE - 0.5e-9), t)
    expected = sigma / np.linalg.norm((up - down) / 1e-9)
    assert err == pytest.approx(expected, rel=0.15)


def test_interval_respects_the_bound_by_profile_likelihood():
    """Truth h_s = 0 with 2 nm noise (seed 0): the optimum is on the bound and the Wald
    interval (value +- t stderr) would reach below 0. The interval is then the profile
    likelihood one, [0, hi], and at hi the cost (recomputed here from independent model
    runs) exceeds the minimum by t^2 s^2 to within 2 %: the brentq tolerance is 1 % of the
    Wald half width, which moves the cost by ~2 % of t^2 s^2 at most."""
    from scipy.stats import t as student_t

    t = np.arange(1.0, 80.01, 1.0)
    sigma = 2e-9
    gap, _, _ = model_curve(short(hs=0.0), t)
    data = gap + sigma * np.random.default_rng(0).standard_normal(t.size)
    r = fit_curves([MeasuredCurve(t, data)], [short(hs=10e-9)], radial_nodes=NODES)
    (hs,), (err,) = r.values, r.stderr
    lo, hi = r.ci95[0]
    assert lo == 0.0 and hs < hi < 5e-9
    assert 0.0 <= hs < err
    assert r.interval == ["profile"]
    assert r.ok, r.warnings
    q = student_t.ppf(0.975, r.dof)

    def cost(h):
        g, _, _ = model_curve(short(hs=h), t)
        return float(np.sum(((g - data) / sigma) ** 2))

    s_min = cost(hs)
    delta = q * q * s_min / r.dof
    assert cost(hi) - s_min == pytest.approx(delta, rel=0.02)


def test_poor_fit_is_flagged():
    """Data made at another drive velocity (93 nm/s) than the scenario (62 nm/s): no h_s fits
    them (rms ~ 80 nm against 1 nm of noise). That is a warning, not a success."""
    t = np.arange(1.0, 40.01, 1.0)
    gap, _, _ = model_curve(short(end=40.0, V=93e-9), t)
    data = gap + 1e-9 * np.random.default_rng(1).standard_normal(t.size)
    r = fit_curves([MeasuredCurve(t, data)], [short(end=40.0)], radial_nodes=NODES)
    assert not r.ok
    assert any("central gap residual rms" in w and "the model does not describe the data" in w
               for w in r.warnings)


def test_fit_warnings_name_the_problem():
    """The checks behind FitResult.warnings on constructed numbers: a fit that did not
    converge, an infinite standard error, and a residual far above the data's scatter (the
    scatter estimate recovers the noise of a smooth curve to ~10 %: 200 points)."""
    from drainage_model.science.fitting import _fit_warnings, data_scatter

    t = np.linspace(1.0, 80.0, 200)
    smooth = 2e-6 / (1.0 + t / 20.0)
    noisy = smooth + 1e-9 * np.random.default_rng(3).standard_normal(t.size)
    assert data_scatter(noisy) == pytest.approx(1e-9, rel=0.15)
    assert data_scatter(smooth) < 1e-11
    c = MeasuredCurve(t, noisy)
    good = _fit_warnings([c], [smooth], [smooth * 0], False, 1e-9, 1e-6, ["shifted_plane"],
                         [1e-10], True, "ok")
    assert good == []
    bad = _fit_warnings([c], [smooth + 10e-9], [smooth * 0], False, 1e-9, 1e-6,
                        ["shifted_plane"], [np.inf], False, "max_nfev reached")
    assert len(bad) == 3
    assert "did not converge (max_nfev reached)" in bad[0]
    assert "shifted_plane is not determined" in bad[1]
    assert re.search(r"central gap residual rms 10.0 nm is 9\.\d+ times max\(the data's "
                     r"scatter 1\.\d+ nm, sigma 1.00 nm\) \(limit 5\)", bad[2]), bad[2]


def test_fit_rejects_implausible_starts_and_gap_units(synthetic):
    t, gap, _ = synthetic
    with pytest.raises(FitError, match=r"initial shifted_plane = 10.0 m \(given\) is outside "
                                       r"the plausible range \[0 m, 0.0001 m\]"):
        fit_curves([MeasuredCurve(t, gap)], [short()], initial={"shifted_plane": 10.0})
    # a gap column labelled [m] holding nm: was fitted to rms 8.9e11 nm and reported
    with pytest.raises(FitError, match=r"central_gap up to 1972 m is 9.99e\+08 times the "
                                       r"scenario's apparatus.initial_gap .* column's unit"):
        fit_curves([MeasuredCurve(t, gap * 1e9, source="m.csv")], [short()])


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


def _fit_result(curve, gap, force, use_force):
    return FitResult(names=["shifted_plane"], values=np.array([HS_TRUE]),
                     stderr=np.array([1e-10]), ci95=np.array([[34.8e-9, 35.2e-9]]),
                     covariance=np.array([[1e-20]]), initial=np.array([1e-8]),
                     residual_rms=1.0, n_points=2 * curve.time.size, dof=2 * curve.time.size - 1,
                     nfev=9, success=True, message="ok", curves=[curve], scenarios=[short()],
                     model_gap=[gap], model_force=[force], use_force=use_force)


@pytest.mark.parametrize("use_force", [True, False])
def test_fit_png_shows_the_force_when_the_fit_uses_it(synthetic, tmp_path, monkeypatch,
                                                      use_force):
    """With --use-force fit.png has a force panel with the data and the fitted model (mN);
    without it, the gap panels only (the force was not fitted)."""
    from matplotlib.figure import Figure

    t, gap, force = synthetic
    rng = np.random.default_rng(2)
    data_force = force + 1e-6 * rng.standard_normal(t.size)
    curve = MeasuredCurve(t, gap, data_force, source="d.csv")
    drawn = []
    real_savefig = Figure.savefig
    monkeypatch.setattr(Figure, "savefig",
                        lambda self, *a, **k: (drawn.append(self), real_savefig(self, *a, **k)))
    plot_fit(_fit_result(curve, gap, force, use_force), tmp_path / "fit.png")
    (fig,) = drawn
    force_axes = [ax for ax in fig.axes if "force" in ax.get_ylabel()]
    if not use_force:
        assert force_axes == [] and len(fig.axes) == 2
        return
    (ax,) = force_axes
    ys = [np.asarray(line.get_ydata()) for line in ax.get_lines()]
    every = max(1, t.size // 80)
    assert any(y.shape == data_force[::every].shape and np.allclose(y, data_force[::every] * 1e3)
               for y in ys)  # the data
    assert any(y.shape == force.shape and np.allclose(y, force * 1e3) for y in ys)  # the fit
    assert any("data - fit (mN)" == a.get_ylabel() for a in fig.axes)  # its residuals
    assert (tmp_path / "fit.png").read_bytes().startswith(b"\x89PNG")


def _plain_csv(path, t, gap, unit="nm", scale=1e9):
    with open(path, "w") as fh:
        fh.write(f"time [s],central_gap [{unit}]\n")
        for row in zip(t, gap * scale, strict=True):
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    return path


def test_cli_poor_fit_warns_and_exits_1(tmp_path, capsys):
    """A fit that does not describe the data prints its result, writes its files, and ends
    with 'drainage: warning: ...' on stderr and exit status 1 (it used to exit 0)."""
    t = np.arange(1.0, 40.01, 1.0)
    gap, _, _ = model_curve(short(end=40.0, V=93e-9), t)
    data = _plain_csv(tmp_path / "v93.csv", t,
                      gap + 1e-9 * np.random.default_rng(1).standard_normal(t.size))
    scen = tmp_path / "v62.toml"
    save_scenario(short(end=40.0), scen)
    out = tmp_path / "fit"
    status = cli.main(["fit", str(data), "-s", str(scen), "--radial-nodes", str(NODES), "-q",
                       "-o", str(out)])
    captured = capsys.readouterr()
    assert status == 1
    assert "shifted_plane = " in captured.out  # printed despite -q: not a success
    assert captured.err.startswith("drainage: warning: central gap residual rms")
    assert (out / "fit.json").exists() and (out / "fit.png").exists()


def test_cli_fit_from_hs_zero(tmp_path, capsys):
    """The natural start h_s = 0 (examples/fig4a.toml has it) on noise-free data, truth
    35 nm: recovered, exit 0 (it used to stop at 2e-10 nm, rms 23 nm, exit 0)."""
    t = np.arange(1.0, 40.01, 1.0)
    gap, _, _ = model_curve(short(end=40.0), t)
    data = _plain_csv(tmp_path / "d.csv", t, gap)
    scen = tmp_path / "hs0.toml"
    save_scenario(short(end=40.0, hs=0.0), scen)
    out = tmp_path / "fit"
    status = cli.main(["fit", str(data), "-s", str(scen), "--radial-nodes", str(NODES),
                       "-o", str(out)])
    assert status == 0, capsys.readouterr().err
    entry = json.loads((out / "fit.json").read_text())["shifted_plane"]
    assert entry["value"] == pytest.approx(HS_TRUE, rel=1e-6)  # measured ~1e-13
    assert entry["initial"] == 0.0 and entry["interval"] == "wald"


@pytest.mark.parametrize("args, message", [
    (["nofile.csv", "-s", "x.toml"], "No such file or directory"),
    (["{plain}"], "no scenario for"),
    (["{plain}", "{plain}", "{plain}", "-s", "{scen}", "-s", "{scen}"], "2 --scenario"),
    (["{plain}", "-s", "{scen}", "--sigma-gap", "2 s"], "expected a length"),
    (["{plain}", "-s", "{scen}", "--initial", "shifted_plane"], "NAME=VALUE"),
    (["{plain}", "-s", "{scen}", "--initial", "shifted_plane=10"],
     "shifted_plane = 10 m is outside the plausible range [0 m, 0.0001 m] (a bare number is SI"),
    (["{metres}", "-s", "{scen}"], "central_gap up to 1900 m is"),
    (["{semicolon}", "-s", "{scen}"], "line 3, column 'central_gap [nm]': cannot read '1800,5'"),
])
def test_cli_fit_bad_input_is_one_line_exit_2(tmp_path, capsys, args, message):
    plain = tmp_path / "plain.csv"
    plain.write_text("time [s],central_gap [nm]\n1,1900\n2,1800\n")
    metres = tmp_path / "metres.csv"  # nm values under an [m] label
    metres.write_text("time [s],central_gap [m]\n1,1900\n2,1800\n")
    semicolon = tmp_path / "semicolon.csv"  # decimal commas
    semicolon.write_text("time [s];central_gap [nm]\n1;1900\n2;1800,5\n")
    scen = tmp_path / "s.toml"
    save_scenario(short(), scen)
    argv = ["fit", *(a.format(plain=plain, scen=scen, metres=metres, semicolon=semicolon)
                     for a in args)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("drainage: error: ") and err.count("\n") == 1
    assert message in err
