"""``drainage figures``: the profile analysis behind Figs. 3 and 6, and the PNGs themselves.

Tiers: exact identities on synthetic profiles (parabola vertex, Stefan-Reynolds law); the
feature definitions on constructed wimple/dimple profiles; the model runs on a coarse grid for
the paper's qualitative facts (ordering of the Fig. 4 curves, wimple after the half-space
dimple, the Hertz law of the Fig. 3b check line); and the committed PNGs in docs/figures.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from drainage_model import cli
from drainage_model.science.figures import (
    FIGURES,
    OBSERVABLE_DEPTH,
    Runs,
    _dense_times,
    _radii_series,
    _vertex,
    fig4b_scenario,
    onset_time,
    profile_features,
    stefan_reynolds_fit,
    variant,
)

ROOT = Path(__file__).resolve().parents[2]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
MAX_PNG_BYTES = 150_000


# ----------------------------------------------------------------------- exact identities
def test_vertex_of_a_parabola_is_exact_on_a_nonuniform_grid():
    r = np.array([0.0, 1.0, 2.5, 3.1, 5.0])
    h = 3.0 * (r - 2.2) ** 2 + 1.0
    assert _vertex(r, h, 2) == pytest.approx(2.2, rel=1e-13)
    h = -(r - 2.9) ** 2
    assert _vertex(r, h, 3) == pytest.approx(2.9, rel=1e-13)
    assert _vertex(r, h, 0) == 0.0  # ends are not refined


def test_stefan_reynolds_fit_recovers_tau_exactly():
    hs, h_stop, tau = 35e-9, 150e-9, 22.4
    t = np.linspace(0.0, 200.0, 301)
    h = (h_stop + hs) * (1.0 + 2.0 * t / tau) ** -0.5 - hs
    fit_tau, rms = stefan_reynolds_fit(t, h, hs)
    assert fit_tau == pytest.approx(tau, rel=1e-8)
    assert rms < 1e-10


# ------------------------------------------------------------------- feature definitions
R_GRID = np.linspace(0.0, 200e-6, 401)


def _wimple(r, amplitude=200e-9):
    """Paraboloid + a flat-topped deformation that falls off steeply near 90 um: a central
    minimum, a ridge near 68 um and a trough near 107 um (the model's T ~ 0.3 wimple). The
    fold where ridge and trough are born is at amplitude ~117.5 nm."""
    w = amplitude * (1 - np.tanh((r**2 - 90e-6**2) / (2 * 90e-6 * 25e-6)))
    return 40e-9 + r**2 / (2 * 0.0191) + w


def test_features_of_a_convex_profile_are_absent():
    f = profile_features(R_GRID, 50e-9 + R_GRID**2 / (2 * 0.0191))
    assert f.shape_class == "convex"
    assert f.primary_radius is None and f.secondary_radius is None


def test_features_of_a_wimple_trough_and_ridge():
    h = _wimple(R_GRID)
    f = profile_features(R_GRID, h)
    assert f.shape_class == "wimple"
    inner = (R_GRID > 10e-6) & (R_GRID < 100e-6)
    outer = (R_GRID > 80e-6) & (R_GRID < 150e-6)
    i_ridge = np.nonzero(inner)[0][np.argmax(h[inner])]
    i_trough = np.nonzero(outer)[0][np.argmin(h[outer])]
    assert 60e-6 < R_GRID[i_ridge] < 75e-6 and 100e-6 < R_GRID[i_trough] < 115e-6
    dr = R_GRID[1]
    assert f.secondary_radius == pytest.approx(R_GRID[i_ridge], abs=dr)
    assert f.primary_radius == pytest.approx(R_GRID[i_trough], abs=dr)
    assert f.central_depth == pytest.approx(h[i_ridge] - h[0], rel=1e-12)
    assert f.primary_depth == pytest.approx(h[i_ridge] - h[i_trough], rel=1e-12)


def test_features_of_a_dimple_have_no_ridge():
    r = R_GRID
    h = 100e-9 + r**2 / (2 * 0.0191) + 150e-9 * np.exp(-((r / 50e-6) ** 2))  # > 65 nm: dimple
    f = profile_features(r, h)
    assert f.shape_class == "dimple"
    assert f.secondary_radius is None
    i = int(np.argmin(h))
    assert f.primary_radius == pytest.approx(r[i], abs=r[1])


def test_observable_depth_hides_subresolution_features():
    r = R_GRID
    h = _wimple(r, amplitude=118e-9)  # just past the fold: trough 0.01 nm deep
    assert 0.0 < profile_features(r, h, 1e-13).primary_depth < OBSERVABLE_DEPTH
    assert profile_features(r, h, 1e-13).shape_class == "wimple"
    assert profile_features(r, h, OBSERVABLE_DEPTH).shape_class == "convex"


def test_onset_time_is_the_first_non_convex_profile():
    conv = 50e-9 + R_GRID**2 / (2 * 0.0191)
    profs = [SimpleNamespace(time=t, r=R_GRID, gap=g)
             for t, g in ((1.0, conv), (2.0, conv), (3.0, _wimple(R_GRID)), (4.0, conv))]
    assert onset_time(profs) == 3.0
    assert onset_time(profs[:2]) is None


# --------------------------------------------------------------------------- model runs
NODES = 80


def test_wimple_appears_after_the_half_space_dimple_and_grows_slower():
    """Fig. 3b facts on a coarse grid: onsets within a few s of the converged 83.5 s (layered,
    hs = 35 nm) and 73 s (half-space); the half-space rim grows faster than the wimple."""
    runs = Runs(NODES)
    base = fig4b_scenario()
    times = _dense_times(60.0, 120.0, 0.5)
    lay = runs(variant(base, profile_times=times))
    hsp = runs(variant(base, model="half_space", profile_times=times))
    t_w, t_d = onset_time(lay.profiles), onset_time(hsp.profiles)
    assert t_w is not None and t_d is not None
    assert 78.0 < t_w < 89.0
    assert 68.0 < t_d < 78.0
    assert t_d < t_w
    assert profile_features(lay.profiles[-1].r, lay.profiles[-1].gap).shape_class == "wimple"
    L = math.sqrt(base.geometry.sphere_radius * base.apparatus.initial_gap)
    td_w, r1_w, r2_w = _radii_series(lay, t_w)
    td_d, r1_d, _ = _radii_series(hsp, t_d)
    assert np.all(np.isfinite(r1_w)) and np.all(np.isfinite(r2_w))
    assert np.all(r2_w < r1_w)  # the ridge lies inside the trough
    growth_w = (r1_w[-1] - r1_w[0]) / L / td_w[-1]
    growth_d = (r1_d[-1] - r1_d[0]) / L / td_d[-1]
    assert growth_d > 1.5 * growth_w


def test_half_space_rim_follows_hertz_under_prescribed_motion():
    """The check line of Fig. 3b: with k = inf, r_d^2/(R h0) grows like t_d (Hertz, a^2 = R d,
    d = V t_d), i.e. sqrt(t_d/2) in units of sqrt(2 R h0). Measured 0.92 at 200 nodes."""
    runs = Runs(NODES)
    res = runs(variant(fig4b_scenario(), model="half_space", hs=0.0,
                       profile_times=_dense_times(40.0, 120.0, 1.0),
                       apparatus={"spring_constant": math.inf}))
    s = res.scenario
    L = math.sqrt(s.geometry.sphere_radius * s.apparatus.initial_gap)
    td, r1, _ = _radii_series(res, onset_time(res.profiles))
    sel = td > 0.2
    slope = np.polyfit(td[sel], (r1[sel] / L) ** 2, 1)[0]
    assert 0.8 < slope < 1.05


def test_cli_figures_writes_readable_pngs_and_facts(tmp_path, capsys):
    facts_path = tmp_path / "facts.json"
    status = cli.main(["figures", "-o", str(tmp_path / "figs"), "--only", "fig4b", "--only",
                       "fig5b", "--radial-nodes", str(NODES), "--facts", str(facts_path)])
    out = capsys.readouterr().out
    assert status == 0
    assert "2 figure(s)" in out
    for name in ("fig4b", "fig5b"):
        png = tmp_path / "figs" / f"{name}.png"
        data = png.read_bytes()
        assert data.startswith(PNG_MAGIC)
        assert 10_000 < len(data) < MAX_PNG_BYTES
    facts = json.loads(facts_path.read_text())
    g = {k: facts[f"fig4b_final_central_gap_nm_{k}"] for k in
         ("half_space", "noslip", "hs35", "rigid")}
    # the paper's Fig. 4b ordering: half-space > layered no slip > layered + hs > rigid
    assert g["half_space"] > g["noslip"] > g["hs35"] > g["rigid"]
    assert "fig4b_contact_time_s_rigid" in facts  # rigid surfaces reach contact (paper)
    assert facts["fig5b_half_space"]["shape"] == "dimple"


def test_cli_figures_rejects_unknown_figure(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["figures", "-o", "x", "--only", "fig9"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


def test_committed_figures_exist_and_are_small():
    """docs/figures holds one PNG per figure, each below 150 kB (commit-ready)."""
    for name in FIGURES:
        png = ROOT / "docs" / "figures" / f"{name}.png"
        assert png.is_file(), f"missing {png}: run drainage figures --output docs/figures"
        data = png.read_bytes()
        assert data.startswith(PNG_MAGIC)
        assert len(data) < MAX_PNG_BYTES


def test_the_fig6a_time_axis_has_no_kink():
    """The fig6a time axis is smooth (slope ratio across any point -> 1): a symlog axis
    (linthresh 10 s) would have its slope jump by ln 10 at 10 s and kink every curve of
    fig6a_vdw.png there."""
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from drainage_model.science.figures import TIME_AXIS_LINEAR_WIDTH, decades_time_axis

    fig, ax = plt.subplots()
    try:
        decades_time_axis(ax)
        transform = ax.xaxis.get_transform()
        for t in (TIME_AXIS_LINEAR_WIDTH, 1.0, 100.0):
            d = 1e-4 * t
            y = transform.transform(np.array([t - d, t, t + d]))
            left, right = (y[1] - y[0]) / d, (y[2] - y[1]) / d
            assert right / left == pytest.approx(1.0, abs=1e-3), t
        # linear near 0, logarithmic over decades: 100 s to 1000 s is about one decade of
        # 10 s to 100 s
        y = transform.transform(np.array([0.0, 10.0, 100.0, 1000.0]))
        assert y[0] == 0.0
        assert (y[3] - y[2]) / (y[2] - y[1]) == pytest.approx(1.0, abs=0.1)
    finally:
        plt.close(fig)
