"""The dynamic-response tool (drainage dynamic): G' and G'' from the time-domain run with a
superposed oscillation against the exact rigid-wall law and the frequency-domain solve, the
CSV and the CLI.

References: :mod:`drainage_model.physics.oscillation_reference` (the rigid finite-amplitude
law; Leroy & Charlaix, J. Fluid Mech. 674, 389 (2011)).
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from drainage_model import Scenario
from drainage_model.physics import oscillation_reference as orf
from drainage_model.scenario.parameters import Apparatus, Coating, Fluid, Geometry, Numerics
from drainage_model.science.dynamic import (
    DYNAMIC_COLUMNS,
    dynamic_response,
    parse_distances,
    write_dynamic_csv,
)

R, ETA, F = 10e-3, 1e-3, 10.0
W = 2 * math.pi * F


def _scenario(model: str, nodes: int, spring: float = math.inf) -> Scenario:
    coating = (Coating(model="rigid") if model == "rigid" else
               Coating(model="half_space", youngs_modulus=1e6, poisson_ratio=0.5))
    return Scenario(geometry=Geometry(sphere_radius=R), coating=coating,
                    fluid=Fluid(viscosity=ETA, shifted_plane=0.0),
                    apparatus=Apparatus(spring_constant=spring, initial_gap=100e-9),
                    numerics=Numerics(outer_radius=R, radial_nodes=nodes))


@pytest.mark.parametrize("amplitude", [1e-9, 30e-9])
def test_rigid_wall_finite_amplitude_loss_is_exact(amplitude):
    """G'' = (6 pi eta R^2 w/D) 2(1 - sqrt(1 - beta^2))/beta^2 x the finite-disk factor,
    G' = 0: the prescribed rigid film is algebraic, so only the quadrature errs (2.6e-6 at
    1601 nodes, second order)."""
    res = dynamic_response(_scenario("rigid", 1601), frequency=F, amplitude=amplitude,
                           distances=[100e-9])
    p = res.points[0]
    ref = (orf.rigid_finite_amplitude_loss(100e-9, amplitude, R, ETA, W)
           * orf.finite_disk_factor(100e-9, R, R))
    assert p.G_loss == pytest.approx(ref, rel=1e-4)
    assert abs(p.G_storage) < 1e-9 * p.G_loss
    assert p.phase == pytest.approx(math.pi / 2, abs=1e-9)
    assert p.amplitude == pytest.approx(amplitude, rel=1e-12)


def test_half_space_time_domain_equals_the_frequency_domain_at_small_amplitude():
    """The full model stepped through the oscillation (amplitude 1e-3 D_c: nonlinear terms
    ~1e-6) and the linearised frequency-domain solve agree, and both give the exact f*(D/D_c)
    of the half-space once the finite disk is divided out."""
    e_star = 1e6 / 0.75
    d_c = orf.crossover_distance(R, ETA, W, e_star)
    sc = _scenario("half_space", 301)
    dist = [0.3 * d_c, d_c, 3 * d_c]
    td = dynamic_response(sc, frequency=F, amplitude=1e-3 * d_c, distances=dist)
    fd = dynamic_response(sc, frequency=F, amplitude=1e-3 * d_c, distances=dist,
                          method="frequency")
    table = {0.3: (0.48789, 0.43529), 1.0: (0.96711, 0.16692), 3.0: (0.99874, 0.03334)}
    for p, q, x in zip(td.points, fd.points, table, strict=True):
        g0 = orf.viscous_loss(p.distance, R, ETA, W) * orf.finite_disk_factor(p.distance, R, R)
        # time vs frequency domain: the time stepper's tolerance (measured <= 1.8e-4 of |G*|)
        scale = math.hypot(q.G_storage, q.G_loss)
        assert abs(p.G_loss - q.G_loss) < 5e-4 * scale
        assert abs(p.G_storage - q.G_storage) < 5e-4 * scale
        assert p.transient < 1e-3
        re, im = table[x]
        assert p.G_loss / g0 == pytest.approx(re, abs=1e-3)
        assert p.G_storage / g0 == pytest.approx(im, abs=1e-3)


def test_g_star_is_the_contacts_whatever_the_spring():
    """A spring as stiff as the film (k = 1000 N/m vs |G*| = 1184 N/m) changes the separation's
    amplitude and phase, not G*."""
    stiff = dynamic_response(_scenario("rigid", 201), frequency=F, amplitude=2e-9,
                             distances=[100e-9]).points[0]
    soft = dynamic_response(_scenario("rigid", 201, spring=1000.0), frequency=F, amplitude=2e-9,
                            distances=[100e-9]).points[0]
    assert soft.amplitude < 0.9 * stiff.amplitude
    assert soft.G_loss == pytest.approx(stiff.G_loss, rel=2e-3)


def test_distances_parse_and_bad_input():
    assert parse_distances("20 nm, 50 nm") == pytest.approx([20e-9, 50e-9])
    d = parse_distances("20 nm..2 um:12")
    assert len(d) == 12 and d[0] == pytest.approx(20e-9) and d[-1] == pytest.approx(2e-6)
    assert np.allclose(np.diff(np.log(d)), np.log(100) / 11)
    for bad in ("20 nm..2 um", "2 um..20 nm:5", "-5 nm", "20 s"):
        with pytest.raises(Exception, match="distances"):
            parse_distances(bad)
    with pytest.raises(Exception, match="amplitude"):
        dynamic_response(_scenario("rigid", 101), frequency=F, amplitude=200e-9,
                         distances=[100e-9])


def test_csv_columns(tmp_path):
    res = dynamic_response(_scenario("rigid", 101), frequency=F, amplitude=1e-9,
                           distances=[100e-9, 200e-9])
    path = tmp_path / "dynamic.csv"
    write_dynamic_csv(res, path)
    lines = [ln for ln in path.read_text().splitlines() if not ln.startswith("#")]
    assert lines[0].split(",") == list(DYNAMIC_COLUMNS)
    rows = np.array([[float(x) for x in ln.split(",")] for ln in lines[1:]])
    assert rows.shape == (2, 7)  # with the error estimates G_storage_error, G_loss_error
    assert np.all(rows[:, 6] > 0) and np.all(rows[:, 6] < 1e-3 * rows[:, 2])
    np.testing.assert_array_equal(rows[:, 0], [100e-9, 200e-9])
    assert rows[0, 2] == pytest.approx(2 * rows[1, 2], rel=0.01)  # G'' ~ 1/D


def test_cli_dynamic_writes_csv_and_plot(tmp_path):
    toml = tmp_path / "rigid.toml"
    toml.write_text('[geometry]\nsphere_radius = "10 mm"\n[coating]\nmodel = "rigid"\n'
                    '[fluid]\nviscosity = "1 mPa*s"\nshifted_plane = "0 nm"\n'
                    '[apparatus]\nspring_constant = "inf"\n[numerics]\nradial_nodes = 101\n')
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "drainage_model.cli", "dynamic", str(toml),
                           "--frequency", "10 Hz", "--amplitude", "0.5 nm", "--distances",
                           "50 nm..500 nm:3", "--output", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (out / "dynamic.csv").is_file() and (out / "dynamic.png").is_file()
    assert "G_loss" in proc.stdout
    bad = subprocess.run([sys.executable, "-m", "drainage_model.cli", "dynamic", str(toml),
                          "--frequency", "10 m", "--amplitude", "0.5 nm", "--distances",
                          "50 nm"], capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.startswith("drainage: error: ")


def test_cli_dynamic_runs_several_frequencies_on_dask(tmp_path):
    toml = tmp_path / "rigid.toml"
    toml.write_text('[geometry]\nsphere_radius = "10 mm"\n[coating]\nmodel = "rigid"\n'
                    '[fluid]\nviscosity = "1 mPa*s"\nshifted_plane = "0 nm"\n'
                    '[apparatus]\nspring_constant = "inf"\n[numerics]\nradial_nodes = 101\n')
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "drainage_model.cli", "dynamic", str(toml),
                           "--frequency", "1 Hz, 10 Hz", "--amplitude", "0.5 nm",
                           "--distances", "100 nm", "--method", "frequency", "--workers", "2",
                           "--no-plot", "--output", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    loss = []
    for f in ("1", "10"):
        lines = [ln for ln in (out / f"dynamic_{f}Hz.csv").read_text().splitlines()
                 if not ln.startswith("#")]
        loss.append(float(lines[1].split(",")[2]))
    assert loss[1] == pytest.approx(10 * loss[0], rel=1e-9)  # a rigid wall: G'' ~ w


def test_a_spring_far_softer_than_the_contact_is_refused_with_a_reason():
    """k = 0.05 N/m against |G*| = 1184 N/m: the sphere moves 4e-5 of the motor amplitude."""
    with pytest.raises(RuntimeError, match="far softer than the contact"):
        dynamic_response(_scenario("rigid", 101, spring=0.05), frequency=F, amplitude=2e-9,
                         distances=[100e-9])


@pytest.mark.parametrize("model", ["layered", "half_space"])
def test_the_plot_draws_half_space_references_only_for_a_half_space(model, tmp_path,
                                                                    monkeypatch):
    """The half-space asymptotes belong to a half-space; a layered coating's plot shows its
    data and the rigid-wall law only, with axes set by the data."""
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from drainage_model.science.dynamic import plot_dynamic

    axes = []
    subplots = plt.subplots

    def spy(*args, **kwargs):
        fig, ax = subplots(*args, **kwargs)
        axes.append(ax)
        return fig, ax

    monkeypatch.setattr(plt, "subplots", spy)
    coating = (Coating(model="half_space", youngs_modulus=1e6, poisson_ratio=0.5)
               if model == "half_space" else
               Coating(model="layered", thickness=20e-6, youngs_modulus=1e6,
                       poisson_ratio=0.5))
    sc = Scenario(geometry=Geometry(sphere_radius=R), coating=coating,
                  fluid=Fluid(viscosity=ETA, shifted_plane=0.0),
                  apparatus=Apparatus(spring_constant=math.inf, initial_gap=100e-9),
                  numerics=Numerics(outer_radius=R, radial_nodes=60))
    resp = dynamic_response(sc, frequency=F, amplitude=0.1e-9, distances=[50e-9, 200e-9],
                            method="frequency", error_estimate=False)
    plot_dynamic(resp, tmp_path / "dynamic.png")
    assert (tmp_path / "dynamic.png").is_file()
    labels = [line.get_label() for line in axes[-1].get_lines()]
    assert any("half-space" in s for s in labels) is (model == "half_space"), labels
    data = np.concatenate((resp.column("G_loss"), resp.column("G_storage")))
    data = data[data > 0]
    low, high = axes[-1].get_ylim()
    assert low <= data.min() and data.max() <= high and high / low < 1e4 * data.max() / data.min()
