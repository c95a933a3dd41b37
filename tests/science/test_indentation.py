"""Indentation modulus with Shull's finite-thickness corrections (Wang & Frechette 2018, eq.
S1-S6; K. R. Shull, Mater. Sci. Eng. R 36, 1 (2002)): factor table, exact round trips, noisy
round trips within the reported standard error, the Hertz and JKR limits, the printed-S4
(delta-form) comparison, the calibrated-range warning, input errors and the JSON/PNG output."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from drainage_model.science.indentation import (
    CALIBRATED_MAX_CONTACT_RATIO,
    FRICTION_BETA,
    IndentationFitError,
    fit_indentation,
    plot_indentation,
    read_indentation_csv,
    regression_variables,
    shull_factors,
    shull_forward,
    write_indentation_json,
)

# the paper's indenter and films (supplementary section 2.1): R = 3.175 mm, delta = 54 or 147 um,
# E* = 1.39 MPa
R = 3.175e-3
DELTA = 54e-6
E_STAR = 1.39e6


def synthetic(x_lo=0.1, x_hi=1.9, n=25, w=0.0, nu=0.5, friction="full", delta=DELTA):
    a = np.linspace(x_lo, x_hi, n) * delta
    F, s = shull_forward(a, reduced_modulus=E_STAR, radius=R, thickness=delta, poisson=nu,
                         friction=friction, adhesion_energy=w)
    return F, s, a


# ------------------------------------------------------------------------------ the factors
# a/delta: f_p (beta 0.33), f_sigma, f_c (nu 0.5), f_c (nu 0.3)
TABLE = [(0.1, 1.000330, 0.901162, 0.881316, 0.949047),
         (0.5, 1.041250, 0.643942, 0.545455, 0.774775),
         (1.0, 1.330000, 0.499179, 0.272727, 0.599198),
         (2.0, 3.640000, 0.416394, 0.069767, 0.388379)]


@pytest.mark.parametrize("x, f_p, f_sigma, f_c5, f_c3", TABLE)
def test_factor_table_to_six_digits(x, f_p, f_sigma, f_c5, f_c3):
    got = shull_factors(x, 0.5, "full")
    assert round(got.f_p, 6) == f_p
    assert round(got.f_sigma, 6) == f_sigma
    assert round(got.f_c, 6) == f_c5
    assert round(shull_factors(x, 0.3, "full").f_c, 6) == f_c3


def test_factors_are_eq_s1_s3_as_printed_and_vectorised():
    x = np.array([0.05, 0.3, 1.0, 2.5])
    for nu in (0.0, 0.3, 0.5):
        f = shull_factors(x, nu, "frictionless")
        printed_inv_fc = 1 + 1 / (0.75 / (x + x**3) + 2.8 * (1 - 2 * nu) / x)  # S3 as printed
        np.testing.assert_allclose(f.f_c, 1 / printed_inv_fc, rtol=1e-14)
        np.testing.assert_allclose(f.f_p, 1 + 0.15 * x**3, rtol=1e-15)
        np.testing.assert_allclose(f.f_sigma, 0.4 + 0.6 * np.exp(-1.8 * x), rtol=1e-15)
    assert shull_factors(0.0, 0.5) == (1.0, 1.0, 1.0)  # the half-space: no correction
    assert FRICTION_BETA == {"full": 0.33, "frictionless": 0.15}


def test_factor_inputs_are_checked():
    with pytest.raises(IndentationFitError, match="poisson ratio = 0.6"):
        shull_factors(1.0, 0.6)
    with pytest.raises(IndentationFitError, match="friction = 'partial'"):
        shull_factors(1.0, 0.5, "partial")
    with pytest.raises(IndentationFitError, match="a/delta"):
        shull_factors(-1.0)


# ---------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("w", [0.0, 0.02, 0.05])
@pytest.mark.parametrize("nu, friction", [(0.5, "full"), (0.3, "full"), (0.45, "frictionless")])
def test_exact_round_trip_including_adhesive_data(w, nu, friction):
    """Data from the a-form forward model, with and without adhesion (F is not the Hertz
    force of a when w > 0), give E* back to rounding: X E* = Y holds point by point."""
    F, s, a = synthetic(w=w, nu=nu, friction=friction)
    if w > 0:
        p_prime = 4 * E_STAR * a**3 * shull_factors(a / DELTA, nu, friction).f_p / (3 * R)
        assert np.all(F < p_prime - 1e-3 * np.abs(p_prime))  # really adhesive data
        assert F.min() < 0  # tensile points too
    fit = fit_indentation(F, s, a, radius=R, thickness=DELTA, poisson=nu, friction=friction)
    assert abs(fit.reduced_modulus / E_STAR - 1) < 1e-10
    assert fit.reduced_modulus_stderr < 1e-10 * E_STAR
    assert fit.youngs_modulus == pytest.approx(E_STAR * (1 - nu**2), rel=1e-10)
    assert fit.points == 25 and fit.warnings == ()
    assert fit.contact_ratio_min == pytest.approx(0.1)
    assert fit.contact_ratio_max == pytest.approx(1.9)


def test_noisy_round_trip_within_three_standard_errors():
    """Seeded Gaussian noise on the force (5 uN on forces of -340..+94 uN): E* within 3
    reported standard errors, and over 400 seeds the standardised error has mean ~0 and
    spread ~1 (the reported stderr is the real one)."""
    F, s, a = synthetic(x_lo=0.2, x_hi=1.8, n=30, w=0.02)
    rng = np.random.default_rng(20180830)
    fit = fit_indentation(F + rng.normal(0.0, 5e-6, F.size), s, a, radius=R, thickness=DELTA)
    assert fit.reduced_modulus_stderr > 0
    assert abs(fit.reduced_modulus - E_STAR) < 3 * fit.reduced_modulus_stderr
    assert fit.youngs_modulus_stderr == pytest.approx(0.75 * fit.reduced_modulus_stderr)
    z = []
    for _ in range(400):
        f = fit_indentation(F + rng.normal(0.0, 5e-6, F.size), s, a, radius=R, thickness=DELTA)
        z.append((f.reduced_modulus - E_STAR) / f.reduced_modulus_stderr)
    z = np.asarray(z)
    # mean of 400 ~N(0,1): sd 0.05; sd of the spread estimate ~0.035 (plus t(29) tails)
    assert abs(z.mean()) < 0.2
    assert 0.85 < z.std() < 1.15
    assert 0.92 < np.mean(np.abs(z) < 1.96) < 0.98


def test_noise_on_all_three_columns_at_realistic_levels():
    """1 % force noise (floor 1 uN), 5 nm on the indentation, 0.2 um on the contact radius:
    still within 3 standard errors (the errors in X, neglected by the stderr, are small here)."""
    F, s, a = synthetic(x_lo=0.2, x_hi=1.8, n=40, w=0.02)
    rng = np.random.default_rng(7)
    Fn = F + rng.normal(0.0, 1.0, F.size) * np.maximum(0.01 * np.abs(F), 1e-6)
    fit = fit_indentation(Fn, s + rng.normal(0.0, 5e-9, s.size),
                          a + rng.normal(0.0, 0.2e-6, a.size), radius=R, thickness=DELTA)
    assert abs(fit.reduced_modulus - E_STAR) < 3 * fit.reduced_modulus_stderr
    assert fit.reduced_modulus_stderr < 0.05 * E_STAR


# ------------------------------------------------------------------------------ limits
def test_hertz_data_at_small_a_over_delta_recover_e_star_within_a_linear_tolerance():
    """Pure Hertz data (F = 4E*a^3/(3R), sigma = a^2/R) analysed with the corrections. Per
    point Y/X = E*/(f_p + 1.5(1 - f_sigma)/f_c) (eq. S5 with sigma = a^2/R), and the fit is
    the X^2-weighted mean of these ratios. As x = a/delta -> 0: f_p = 1 + O(x^3), 1 - f_sigma =
    1.08 x + O(x^2) and f_c = 1 - x/(0.75 + 2.8(1 - 2 nu)) + O(x^2), so the relative error is
    -1.5 * 1.08 x = -1.62 x + O(x^2) (f_c enters at second order only): the tolerance is
    1.62 x_max (1 + x_max), and the error divided by x tends to -1.62 for any nu."""
    for x_max in (1e-4, 1e-3, 1e-2, 5e-2):
        a = np.linspace(0.5, 1.0, 11) * x_max * DELTA
        F, s = 4 * E_STAR * a**3 / (3 * R), a**2 / R
        for nu in (0.5, 0.3, 0.0):
            err = fit_indentation(F, s, a, radius=R, thickness=DELTA,
                                  poisson=nu).reduced_modulus / E_STAR - 1
            assert -1.62 * x_max * (1 + x_max) <= err < 0
    for nu in (0.5, 0.3, 0.0):  # the linear coefficient, at one a/delta
        x = 1e-4
        a = np.array([1.0, 1.0 + 1e-9]) * x * DELTA
        err = fit_indentation(4 * E_STAR * a**3 / (3 * R), a**2 / R, a, radius=R,
                              thickness=DELTA, poisson=nu).reduced_modulus / E_STAR - 1
        assert err / x == pytest.approx(-1.62, rel=1e-3)


def test_a_form_reduces_to_jkr_and_the_printed_delta_form_does_not():
    """delta -> infinity (a/delta = 5e-8): the a-form forward model is JKR, F = P_H -
    sqrt(8 pi w E* a^3), sigma = a^2/R - sqrt(2 pi w a/E*); the delta-form compliance
    f_c/(2 E* delta) loses the adhesive term (sigma -> a^2/R)."""
    w, big = 0.05, 1e3
    a = np.linspace(20e-6, 200e-6, 10)
    F, s = shull_forward(a, reduced_modulus=E_STAR, radius=R, thickness=big, adhesion_energy=w)
    p_h = 4 * E_STAR * a**3 / (3 * R)
    F_jkr = p_h - np.sqrt(8 * math.pi * w * E_STAR * a**3)
    s_jkr = a**2 / R - np.sqrt(2 * math.pi * w * a / E_STAR)
    np.testing.assert_allclose(F, F_jkr, rtol=1e-6, atol=1e-6 * np.abs(F_jkr).max())
    np.testing.assert_allclose(s, s_jkr, rtol=1e-6, atol=1e-6 * np.abs(s_jkr).max())
    f = shull_factors(a / big)
    s_delta_form = a**2 * f.f_sigma / R + f.f_c / (2 * E_STAR * big) * (F - p_h * f.f_p)
    np.testing.assert_allclose(s_delta_form, a**2 / R, rtol=1e-6)
    assert np.all(np.abs(s_jkr - a**2 / R) > 0.1 * np.abs(s_jkr))


def test_delta_form_analysis_of_a_form_data_gives_minus_30_percent():
    """Adhesive a-form data analysed with the printed S4's delta-form (X with 2 delta instead
    of 2a): the paper's 147 um film and indenter, E* = 1.39 MPa, w = 0.05 J/m^2, loading
    branch from zero load (a/delta = 1.087) to a/delta = 1.5: E* 30.4 % low. Without adhesion
    the two forms agree exactly (sigma - a^2 f_sigma/R = 0); the bias is an adhesion effect and
    its size depends on the data (it grows with w here)."""
    delta, w = 147e-6, 0.05

    def force(a):
        return shull_forward(a, reduced_modulus=E_STAR, radius=R, thickness=delta,
                             adhesion_energy=w)[0]

    a0 = brentq(force, 0.1 * delta, 5 * delta)
    assert a0 / delta == pytest.approx(1.0866, abs=1e-4)
    a = np.linspace(a0, 1.5 * delta, 41)
    F, s = shull_forward(a, reduced_modulus=E_STAR, radius=R, thickness=delta,
                         adhesion_energy=w)
    kw = dict(radius=R, thickness=delta)
    consistent = fit_indentation(F, s, a, **kw).reduced_modulus / E_STAR - 1
    printed = fit_indentation(F, s, a, compliance_length="thickness", **kw).reduced_modulus
    assert abs(consistent) < 1e-10
    assert printed / E_STAR - 1 == pytest.approx(-0.304, abs=0.002)
    # no adhesion: identical; more adhesion on the same radii: a larger bias
    F0, s0 = shull_forward(a, reduced_modulus=E_STAR, radius=R, thickness=delta)
    X_a, _ = regression_variables(F0, s0, a, **kw)
    X_d, _ = regression_variables(F0, s0, a, compliance_length="thickness", **kw)
    np.testing.assert_allclose(X_a, X_d, rtol=1e-12)
    biases = []
    for w2 in (0.01, 0.05, 0.1):
        F2, s2 = shull_forward(a, reduced_modulus=E_STAR, radius=R, thickness=delta,
                               adhesion_energy=w2)
        biases.append(fit_indentation(F2, s2, a, compliance_length="thickness",
                                      **kw).reduced_modulus / E_STAR - 1)
    assert biases[0] > biases[1] > biases[2]


def test_regression_variables_are_eq_s5():
    F, s, a = synthetic(w=0.03)
    f = shull_factors(a / DELTA)
    X, Y = regression_variables(F, s, a, radius=R, thickness=DELTA)
    np.testing.assert_allclose(X, 2 * a * (s - a**2 * f.f_sigma / R)
                               + f.f_c * 4 * a**3 * f.f_p / (3 * R), rtol=1e-13)
    np.testing.assert_allclose(Y, f.f_c * F, rtol=1e-15)
    np.testing.assert_allclose(Y, E_STAR * X, rtol=1e-9, atol=1e-12 * np.abs(Y).max())


# --------------------------------------------------------------------- calibrated range
def test_warning_beyond_the_calibrated_range():
    F, s, a = synthetic(x_lo=0.5, x_hi=3.0, n=26)
    fit = fit_indentation(F, s, a, radius=R, thickness=DELTA)
    assert fit.reduced_modulus == pytest.approx(E_STAR, rel=1e-10)  # used, not dropped
    assert CALIBRATED_MAX_CONTACT_RATIO == 2.0
    assert fit.points_beyond_calibration == 10
    (msg,) = fit.warnings
    assert "10 of 26 points have a/delta > 2" in msg and "largest 3" in msg
    assert "extrapolation" in msg
    d = fit.as_dict()
    assert d["warnings"] == [msg]
    assert d["contact_radius_to_thickness"]["max"] == pytest.approx(3.0)
    inside = fit_indentation(*synthetic(x_hi=2.0), radius=R, thickness=DELTA)
    assert inside.warnings == ()  # a/delta = 2 exactly is inside


# ---------------------------------------------------------------------------- bad inputs
def test_bad_arrays_name_the_value():
    F, s, a = synthetic(n=5)
    bad = a.copy()
    bad[2] = -1e-6
    with pytest.raises(IndentationFitError, match=r"row 2, column 'contact_radius': -1e-06 m"):
        fit_indentation(F, s, bad, radius=R, thickness=DELTA)
    bad[2] = 0.0
    with pytest.raises(IndentationFitError, match=r"'contact_radius': 0.0 m .* must be > 0"):
        fit_indentation(F, s, bad, radius=R, thickness=DELTA)
    nan = s.copy()
    nan[3] = np.nan
    with pytest.raises(IndentationFitError, match=r"row 3, column 'indentation': nan"):
        fit_indentation(F, nan, a, radius=R, thickness=DELTA)
    with pytest.raises(IndentationFitError, match="at least 2 data rows"):
        fit_indentation(F[:1], s[:1], a[:1], radius=R, thickness=DELTA)
    with pytest.raises(IndentationFitError, match="different lengths"):
        fit_indentation(F, s[:4], a, radius=R, thickness=DELTA)
    with pytest.raises(IndentationFitError, match=r"thickness = -5e-05 m"):
        fit_indentation(F, s, a, radius=R, thickness=-50e-6)
    F0, s0, a0 = synthetic(n=5)  # no adhesion: X does not depend on F
    with pytest.raises(IndentationFitError, match=r"E\* = -1.39e\+06 Pa \(<= 0\): check the signs"):
        fit_indentation(-F0, s0, a0, radius=R, thickness=DELTA)  # force with the wrong sign


def write(tmp_path, text, name="data.csv", newline="\n", bom=False):
    path = tmp_path / name
    data = text.replace("\n", newline).encode("utf-8")
    path.write_bytes((b"\xef\xbb\xbf" if bom else b"") + data)
    return path


def csv_text(F, s, a, header="force [uN],indentation [um],contact_radius [um]", sep=","):
    rows = [header.replace(",", sep)]
    rows += [sep.join(f"{v:.17g}" for v in (f * 1e6, x * 1e6, r * 1e6))
             for f, x, r in zip(F, s, a, strict=True)]
    return "\n".join(rows) + "\n"


@pytest.mark.parametrize("header, sep, newline, bom", [
    ("force [uN],indentation [um],contact_radius [um]", ",", "\n", False),
    ('"force (uN)";"indentation (um)";"contact_radius (µm)"', ";", "\r\n", True),
    ("contact_radius [um],note,force [µN],indentation [1e-6 m]", ",", "\r\n", False),
])
def test_csv_with_unit_headers_round_trips(tmp_path, header, sep, newline, bom):
    F, s, a = synthetic(w=0.02, n=12)
    names = [h.strip('"').split()[0] for h in header.split(sep)]
    cols = {"force": F * 1e6, "indentation": s * 1e6, "contact_radius": a * 1e6}
    lines = ["# spreadsheet export", header]
    for i in range(F.size):
        lines.append(sep.join("x" if n == "note" else f"{cols[n][i]:.17g}" for n in names))
    path = write(tmp_path, "\n".join(lines) + "\n", newline=newline, bom=bom)
    data = read_indentation_csv(path)
    np.testing.assert_allclose(data.force, F, rtol=1e-14)
    np.testing.assert_allclose(data.contact_radius, a, rtol=1e-14)
    fit = data.fit(radius=R, thickness=DELTA)
    assert fit.reduced_modulus == pytest.approx(E_STAR, rel=1e-10)


def test_csv_units_from_a_comment_line(tmp_path):
    F, s, a = synthetic(n=4)
    body = csv_text(F * 1e-3, s, a, header="force,indentation,contact_radius")  # F in mN
    path = write(tmp_path, "# units: force [mN], indentation [um], contact_radius [um]\n" + body)
    np.testing.assert_allclose(read_indentation_csv(path).force, F, rtol=1e-14)


def test_csv_errors_name_the_file_line_column_and_value(tmp_path):
    F, s, a = synthetic(n=4)
    good = csv_text(F, s, a)
    lines = good.splitlines()
    cases = {
        "missing": ("force [uN],indentation [um]\n1,2\n3,4\n",
                    r"missing column\(s\) \['contact_radius'\]"),
        "nounit": (good.replace("force [uN]", "force"),
                   r"no unit for column 'force': write it as 'force \[uN\]'"),
        "wrongdim": (good.replace("force [uN]", "force [um]"),
                     r"column 'force \[um\]'.*expected a force"),
        "negative": ("\n".join(lines[:2] + [lines[2].rsplit(",", 1)[0] + ",-3.5"]
                               + lines[3:]) + "\n",
                     r"line 3, column 'contact_radius': -3.5e-06 m is invalid"),
        "zero": ("\n".join(lines[:3] + [lines[3].rsplit(",", 1)[0] + ",0"] + lines[4:]) + "\n",
                 r"line 4, column 'contact_radius': 0.0 m"),
        "nan": ("\n".join(lines[:2] + ["nan," + lines[2].split(",", 1)[1]] + lines[3:]) + "\n",
                r"line 3, column 'force': nan is not a finite number"),
        "text": ("\n".join(lines[:4] + ["abc," + lines[4].split(",", 1)[1]]) + "\n",
                 r"line 5, column 'force \[uN\]': cannot read 'abc' as a number"),
        "onerow": ("\n".join(lines[:2]) + "\n", r"need at least 2 data rows \(found 1\)"),
        "twice": ("force [uN],force [mN],indentation [um],contact_radius [um]\n1,2,3,4\n",
                  r"column 'force' appears twice"),
    }
    for name, (text, pattern) in cases.items():
        path = write(tmp_path, text, name=f"{name}.csv")
        with pytest.raises(IndentationFitError, match=pattern) as info:
            read_indentation_csv(path)
        assert str(path) in str(info.value), name


# ---------------------------------------------------------------------------------- output
def test_indent_json_keys_and_plot(tmp_path):
    F, s, a = synthetic(x_hi=2.5, w=0.02)
    rng = np.random.default_rng(1)
    fit = fit_indentation(F + rng.normal(0, 2e-6, F.size), s, a, radius=R, thickness=DELTA,
                          poisson=0.5, source="x.csv")
    path = write_indentation_json(fit, tmp_path / "indent.json")
    d = json.loads(path.read_text())
    assert {"reduced_modulus", "youngs_modulus", "poisson_ratio", "friction", "points",
            "contact_radius_to_thickness", "warnings"} <= set(d)
    assert set(d["reduced_modulus"]) >= {"value", "stderr"}
    assert d["reduced_modulus"]["value"] == fit.reduced_modulus
    assert d["youngs_modulus"]["value"] == pytest.approx(0.75 * fit.reduced_modulus)
    assert d["youngs_modulus"]["stderr"] == pytest.approx(0.75 * fit.reduced_modulus_stderr)
    assert d["poisson_ratio"] == 0.5 and d["friction"] == "full" and d["points"] == 25
    assert d["contact_radius_to_thickness"]["min"] == pytest.approx(0.1)
    assert len(d["warnings"]) == 1
    png = plot_indentation(fit, tmp_path / "indent.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = fit.summary()
    assert "reduced modulus E*" in text and " MPa +- " in text and "points" in text
