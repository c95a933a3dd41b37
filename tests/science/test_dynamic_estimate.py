"""`drainage dynamic`'s default and its error estimates against the exact small-amplitude
solution: the half-space scene of the dynamic SFA (E = 1.05 MPa, nu = 0.5, R = 19.1 mm,
eta = 0.2 Pa s, prescribed motion, p = 0 at r_max = R, 0.1 Hz, 1 nm) and a bonded layer.

Exact values: f*(D/D_c) of the linearised Reynolds + elasticity problem on an infinite film
(G''/G''0 = Re f*, G'/G''0 = -Im f*, G''0 = 6 pi eta R^2 w/D, D_c = 8 R (eta w/E*)^(2/3); an
independent solution, uncertainty <= 2e-5 in f*; the table of tests/solver/
test_frequency_response.py, which derives the half-space's first orders). The model's film ends
at r_max with p = 0: there the film is rigid, and a rigid finite disk gives G'' (Lambda/(D +
Lambda))^2 = G''(1 - 2D/Lambda + ...), Lambda = r_max^2/2R, i.e. 12 pi eta R^2 w/Lambda less
(DynamicResponse.domain_loss; its own error O((D/Lambda)^2) <= 4e-6 here): that is added back
before the comparison, the estimates cover the numerics only.
"""

from __future__ import annotations

import math

import pytest

from drainage_model import Scenario
from drainage_model.physics import oscillation_reference as orf
from drainage_model.scenario.parameters import Apparatus, Coating, Fluid, Geometry, Numerics
from drainage_model.science.dynamic import dynamic_response

R, ETA, E, NU, F, A = 19.1e-3, 0.2, 1.05e6, 0.5, 0.1, 1e-9
HALF_SPACE = {0.3: (0.48789, 0.43529), 1.0: (0.96711, 0.16692), 3.0: (0.99874, 0.03334)}
#: bonded layer, nu = 0.5, T = delta/sqrt(2 R D) = 1: f* = Re - i Im at D/D_c = 0.3, 1, 3
LAYER_T1 = {0.3: (0.95284, 0.158015), 1.0: (0.99861, 0.028380), 3.0: (0.99996, 0.005476)}
REFERENCE = 2e-5  # uncertainty of the exact values, in f*
HONESTY = 1.5  # true <= 1.5 x estimate


def _scenario(coating: Coating) -> Scenario:
    return Scenario(geometry=Geometry(sphere_radius=R), coating=coating,
                    fluid=Fluid(viscosity=ETA, shifted_plane=0.0),
                    apparatus=Apparatus(spring_constant=math.inf, initial_gap=1e-6),
                    numerics=Numerics(outer_radius=R))


def _check(resp, x: float, exact: tuple[float, float], honest: bool = True):
    """(G''/G''0, G'/G''0) against ``exact``; the true errors within the estimates."""
    (p,) = resp.points
    w = 2 * math.pi * resp.frequency
    g0 = 6 * math.pi * ETA * R**2 * w / p.distance
    loss, storage = (p.G_loss + resp.domain_loss) / g0, p.G_storage / g0
    if honest:
        assert abs(loss - exact[0]) <= HONESTY * p.G_loss_error / g0 + REFERENCE, (x, loss)
        assert abs(storage - exact[1]) <= HONESTY * p.G_storage_error / g0 + REFERENCE, (
            x, storage)
    return p.G_loss / g0, storage


@pytest.mark.parametrize("method", ["auto", "time"])
def test_half_space_default_meets_2e_3_with_honest_estimates(method):
    sc = _scenario(Coating(model="half_space", youngs_modulus=E, poisson_ratio=NU))
    d_c = orf.crossover_distance(R, ETA, 2 * math.pi * F, sc.coating.reduced_modulus)
    for x, exact in HALF_SPACE.items():
        resp = dynamic_response(sc, frequency=F, amplitude=A, distances=[x * d_c],
                                method=method)
        if method == "auto":
            # a 1 nm oscillation at micrometres is linear: the frequency method, and why
            assert resp.method == "frequency" and "linear" in resp.reason
        loss, storage = _check(resp, x, exact)
        if x <= 1.0:  # the scene as it is (finite domain included): +-2e-3
            assert abs(loss - exact[0]) <= 2e-3 and abs(storage - exact[1]) <= 2e-3


def test_bonded_layer_estimates_are_honest():
    D = 1e-6
    coating = Coating(model="layered", thickness=math.sqrt(2 * R * D), youngs_modulus=E,
                      poisson_ratio=NU)
    sc = _scenario(coating)
    e_star = coating.reduced_modulus
    for x, (re, im) in LAYER_T1.items():
        # the frequency at which D = x D_c: D_c = 8 R (eta w/E*)^(2/3)
        w = (D / (8 * R * x)) ** 1.5 * e_star / ETA
        resp = dynamic_response(sc, frequency=w / (2 * math.pi), amplitude=A, distances=[D],
                                method="auto")
        assert resp.method == "frequency"
        _check(resp, x, (re, im))


def test_the_time_method_is_chosen_for_a_finite_amplitude_and_says_why():
    sc = _scenario(Coating(model="rigid"))
    resp = dynamic_response(sc, frequency=10.0, amplitude=20e-9, distances=[100e-9],
                            method="auto")
    assert resp.method == "time" and "finite-amplitude" in resp.reason
    (p,) = resp.points
    # the rigid wall's exact finite-amplitude loss on the finite disk (beta = 0.2)
    ref = (orf.rigid_finite_amplitude_loss(100e-9, 20e-9, R, ETA, 2 * math.pi * 10.0)
           * orf.finite_disk_factor(100e-9, R, R))
    assert abs(p.G_loss - ref) <= HONESTY * p.G_loss_error


def test_cli_says_which_method_and_why_and_writes_the_estimates(tmp_path):
    import subprocess
    import sys

    toml = tmp_path / "hs.toml"
    toml.write_text('[geometry]\nsphere_radius = "19.1 mm"\n[coating]\nmodel = "half_space"\n'
                    'youngs_modulus = "1.05 MPa"\npoisson_ratio = 0.5\n[fluid]\n'
                    'viscosity = "0.2 Pa*s"\nshifted_plane = "0 nm"\n[apparatus]\n'
                    'spring_constant = "inf"\n[numerics]\nouter_radius = "19.1 mm"\n')
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "drainage_model.cli", "dynamic", str(toml),
                           "--frequency", "0.1 Hz", "--amplitude", "1 nm", "--distances",
                           "0.92 um, 3.06 um", "--no-plot", "--output", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "method: frequency domain" in proc.stdout and "linear" in proc.stdout
    text = (out / "dynamic.csv").read_text()
    assert "method = frequency (frequency domain" in text
    header = [ln for ln in text.splitlines() if not ln.startswith("#")][0].split(",")
    assert header[-2:] == ["G_storage_error", "G_loss_error"]
