"""Tests of the dense elastic influence matrix (half-space ring kernel + layer correction) and
of the thin-layer operator, against the analytic references of VERIFICATION.md §3.2/§3.4.

Loads are written in units ``p_c = 1``, ``c = 1`` (or disk radius ``a = 1``) and, unless said
otherwise, ``E* = 1`` (``E = 1 - nu^2``), so displacements are in units of ``p_c c/E*``.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.special import ellipkm1, j0, j1
from threadpoolctl import threadpool_limits

from drainage_model.physics.elastic_matrix import (
    _LOG_RULE,
    build_influence_matrix,
    half_space_matrix,
    hat_hankel_transforms,
    layer_correction_matrix,
    thin_layer_operator,
    xi_point_count,
)
from drainage_model.physics.elastic_reference import (
    drainage_pressure,
    drainage_pressure_half_space,
    far_field_half_space,
    incompressible_thin_layer_drainage,
    layered_center_displacement,
    layered_drainage_profile,
    uniform_disk_half_space,
    winkler_displacement,
)
from drainage_model.physics.layered_kernel import (
    layered_kernel,
    layered_kernel_minus_one,
    series_coefficients,
    thin_layer_coefficients,
)
from drainage_model.scenario.errors import ParameterError


# ----------------------------------------------------------------------------- helpers
def graded_grid(h0: float, r_fine: float, r_max: float, q: float) -> np.ndarray:
    """Uniform spacing ``h0`` on [0, r_fine], then geometric growth ``q`` up to ``r_max``."""
    n_fine = int(round(r_fine / h0))
    r = list(h0 * np.arange(n_fine + 1))
    h = h0
    while r[-1] + h * q < r_max:
        h *= q
        r.append(r[-1] + h)
    if r_max - r[-1] < 0.5 * h:
        r[-1] = r_max
    else:
        r.append(r_max)
    return np.array(r)


def bisect(r: np.ndarray) -> np.ndarray:
    return np.sort(np.concatenate([r, 0.5 * (r[1:] + r[:-1])]))


def _ring(ri: float, s: float) -> float:
    if s == ri:  # log singularity; a point of measure zero (QAGS may land on it in floats)
        return 0.0
    return s / (ri + s) * ellipkm1(((ri - s) / (ri + s)) ** 2)


def reference_hs_entry(r: np.ndarray, i: int, j: int) -> float:
    """(4/pi) int phi_j(s) s/(r_i+s) K(m) ds by adaptive quadrature, with breakpoints graded
    geometrically towards r_i (scipy's QAGS alone misses ~1e-5 next to tiny elements)."""
    ri = r[i]
    total = 0.0
    for lo, hi, left in ((j - 1, j, True), (j, j + 1, False)):
        if lo < 0 or hi >= r.size:
            continue
        a, b = r[lo], r[hi]
        L = b - a
        if left:
            def phi(s, a=a, L=L):
                return (s - a) / L
        else:
            def phi(s, b=b, L=L):
                return (b - s) / L
        z = a if abs(ri - a) <= abs(ri - b) else b
        d = abs(ri - z)
        pts = [a, b]
        if d < 2 * L:  # grade towards the singular point down to its distance d
            sign = 1.0 if z == a else -1.0
            kmax = 3 if d == 0 else 2 + int(np.ceil(np.log(L / d) / np.log(3.0)))
            pts += [z + sign * L * 3.0**-k for k in range(1, kmax)]
        pts = np.unique(np.clip(pts, a, b))
        for x0, x1 in zip(pts[:-1], pts[1:], strict=True):
            v, _ = quad(lambda s, phi=phi: _ring(ri, s) * phi(s), x0, x1,
                        epsabs=0.0, epsrel=1e-13, limit=200)
            total += v
    return 4.0 / np.pi * total


# ----------------------------------------------------------------------------- quadrature
def test_log_product_rule_is_exact_for_polynomials():
    t, w, wlog = _LOG_RULE
    for k in range(24):
        # int_0^1 t^k ln t dt = -1/(k+1)^2; exact up to rounding of 24-term sums
        assert np.sum(wlog * t**k) == pytest.approx(-1.0 / (k + 1) ** 2, rel=1e-13)
    assert np.sum(w) == pytest.approx(1.0, rel=1e-15)


GRIDS = {
    "stretched": np.concatenate([[0.0], np.cumsum(0.05 * 1.3 ** np.arange(12))]),
    "random": np.concatenate([[0.0], np.cumsum(np.random.default_rng(7).uniform(0.05, 1.5,
                                                                              12))]),
    "tiny_elements": np.array([0.0, 1e-6, 0.1, 0.3, 0.3 + 1e-3, 0.5, 0.5 + 1e-7, 0.7, 1.0,
                               1.4, 2.0]),
}


@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
@pytest.mark.parametrize("name", list(GRIDS))
def test_half_space_entries_vs_adaptive_quadrature(name):
    r = GRIDS[name]
    K = half_space_matrix(r)
    n = r.size
    pairs = [(i, j) for i in range(n) for j in range(n)]
    worst = 0.0
    for i, j in pairs:
        ref = reference_hs_entry(r, i, j)
        worst = max(worst, abs(K[i, j] - ref) / abs(ref))
    # target ~1e-9 (task); measured <= 6.2e-15 (the reference itself is good to ~1e-13)
    assert worst <= 1e-11, worst


# ----------------------------------------------------------------------------- half-space
def test_uniform_disk_half_space():
    E, nu = 2.0, 0.3
    es = E / (1 - nu**2)
    a, p0 = 1.0, 3.0
    eps = 1e-10
    r = graded_grid(0.05, 2.0, 40.0, 1.1)
    # a node at a and one at a(1 + eps): the hat interpolant of the disk load differs from
    # the disk only by a ramp of width eps*a (it is otherwise exact)
    r = np.sort(np.append(r, a * (1 + eps)))
    assert np.any(r == a)
    p = np.where(r <= a, p0, 0.0)
    w = build_influence_matrix(r, model="half_space", youngs_modulus=E, poisson_ratio=nu) @ p
    exact = uniform_disk_half_space(r, pressure=p0, radius=a, youngs_modulus=E,
                                    poisson_ratio=nu)
    # the ramp adds exactly eps/2 (relative) at r = 0 and <~ eps (1 + ln 1/eps) ~ 2.4e-9
    # elsewhere; the quadrature itself is ~1e-13.  (Task target: 1e-4.)
    assert w[0] == pytest.approx(2 * p0 * a / es * (1 + eps / 2), rel=1e-12)
    assert np.max(np.abs(w - exact) / exact) <= 1e-8
    # far field: F/(pi E* r) (1 + a^2/(8 r^2)) up to O((a/r)^4) < 1e-5 for r >= 10a
    far = r >= 10 * a
    F = np.pi * a**2 * p0
    lead = far_field_half_space(r[far], force=F, youngs_modulus=E, poisson_ratio=nu)
    np.testing.assert_allclose(w[far], lead * (1 + a**2 / (8 * r[far] ** 2)), rtol=1e-5)


def test_drainage_load_half_space_closed_form():
    # r_max = 100c: the truncated tail (force pi c^4/r_max^2 = 3e-4) changes w(r <= 10c) by
    # <~ 2e-5 relative; h = c/80: piecewise-linear interpolation error ~3e-5 (measured
    # 1.2e-4 at c/40, 4.9e-4 at c/20).
    r = graded_grid(1 / 80, 3.0, 100.0, 1.03)
    w = half_space_matrix(r) @ drainage_pressure(r, p_center=1.0, length=1.0)
    exact = drainage_pressure_half_space(r, p_center=1.0, length=1.0, youngs_modulus=1.0,
                                         poisson_ratio=0.0)
    sel = r <= 10.0
    assert np.max(np.abs(w[sel] - exact[sel]) / exact[sel]) <= 1e-4
    assert w[0] == pytest.approx(np.pi / 2, rel=1e-4)


def test_reference_far_field_of_drainage_load():
    # E(m) -> 1 as m -> 1: relative corrections O((c/r)^2 ln(r/c)) ~ 4e-6 at r = 1000c
    r = np.array([1e3, 3e3])
    w = drainage_pressure_half_space(r, p_center=1.0, length=1.0, youngs_modulus=1.0,
                                     poisson_ratio=0.0)
    np.testing.assert_allclose(w, far_field_half_space(r, force=np.pi, youngs_modulus=1.0,
                                                       poisson_ratio=0.0), rtol=1e-5)


def _drainage_tail(ri: float, r_max: float) -> float:
    """Half-space response at r_i << r_max of the load beyond r_max (smooth integrand)."""
    def f(s):
        return (1 + s * s) ** -2 * _ring(ri, s)

    v1, _ = quad(f, r_max, 10 * r_max, epsabs=0.0, epsrel=1e-13, limit=200)
    v2, _ = quad(f, 10 * r_max, np.inf, epsabs=0.0, epsrel=1e-13, limit=200)
    return 4.0 / np.pi * (v1 + v2)


def test_half_space_observed_order():
    r_max = 20.0
    r = graded_grid(0.2, 3.0, r_max, 1.25)
    probe = r[r <= 3.0]  # base-grid nodes are kept by every bisection
    exact = drainage_pressure_half_space(probe, p_center=1.0, length=1.0, youngs_modulus=1.0,
                                         poisson_ratio=0.0)
    exact -= np.array([_drainage_tail(x, r_max) for x in probe])  # same truncated load
    hs, errs = [], []
    for k in range(4):
        w = half_space_matrix(r) @ drainage_pressure(r, p_center=1.0, length=1.0)
        idx = np.searchsorted(r, probe)
        errs.append(np.max(np.abs(w[idx] - exact)))
        hs.append(0.2 / 2**k)
        r = bisect(r)
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    # hat interpolation of a smooth load: O(h^2); measured 1.98.  Band +-0.15 allows for the
    # pre-asymptotic coarsest grid (h = c/5).
    assert 1.85 <= order <= 2.15, (order, errs)


# ----------------------------------------------------------------------------- transforms
@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
def test_hat_transforms_partition_and_single_hats():
    r = graded_grid(0.05, 1.0, 6.0, 1.15)
    xi = np.array([0.0, 0.3, 2.0, 17.0, 60.0, 200.0])
    P = hat_hankel_transforms(r, xi)
    r_max = r[-1]
    total = np.where(xi > 0, r_max * j1(xi * r_max) / np.where(xi > 0, xi, 1), r_max**2 / 2)
    scale = r_max**2 * np.minimum(1.0, 1.0 / np.sqrt(np.maximum(xi * r_max, 1e-300)))
    # sum of all hats = int_0^rmax s J0 ds exactly; calibrated to 1e-13 per element
    assert np.max(np.abs(P.sum(axis=1) - total) / scale) <= 1e-12
    L = np.diff(r)
    for j in (0, 5, r.size // 2, r.size - 2, r.size - 1):
        for q, x in enumerate(xi):
            ref = 0.0
            for lo, hi, up in ((j - 1, j, True), (j, j + 1, False)):
                if lo < 0 or hi >= r.size:
                    continue
                a, b = r[lo], r[hi]

                def f(s, a=a, b=b, up=up, x=x):
                    phi = (s - a) / (b - a) if up else (b - s) / (b - a)
                    return s * phi * j0(x * s)

                ref += quad(f, a, b, epsabs=0.0, epsrel=1e-13, limit=400)[0]
            size = r[j] * L[min(j, L.size - 1)] + L[0] ** 2
            # up to xi*L = 60 on the largest elements; 1e-13 calibration, 1e-11 allowed
            assert abs(P[q, j] - ref) <= 1e-11 * size, (j, x)


# ----------------------------------------------------------------------------- layered
@pytest.mark.filterwarnings("ignore::scipy.integrate.IntegrationWarning")
def test_layered_uniform_load_vs_one_dimensional_quadrature():
    """p = 1 on the whole grid is the uniform disk of radius r_max: exact in the hat basis.
    w = w_HS + 2 a int (X - 1) J0(xi r) J1(xi a)/xi dxi (eq. 3-5), to 1-D adaptive quadrature.
    This exercises the xi rule at the highest frequency r + s = 2 r_max."""
    a = 4.0
    delta = 0.5
    nu = 0.45
    r = graded_grid(0.04, 1.0, a, 1.08)
    p = np.ones_like(r)
    E = 1 - nu**2
    w = build_influence_matrix(r, model="layered", youngs_modulus=E, poisson_ratio=nu,
                               thickness=delta) @ p
    ref = uniform_disk_half_space(r, pressure=1.0, radius=a, youngs_modulus=E, poisson_ratio=nu)
    xmax = 40.0 / delta
    for k in sorted(set(range(0, r.size, 8)) | {r.size - 1}):  # incl. r_max: frequency 2 r_max
        ri = r[k]
        def f(x, ri=ri):
            return float(layered_kernel_minus_one(x * delta, nu)) * j0(x * ri) * j1(x * a) / x

        edges = np.arange(1e-12, xmax, np.pi / (ri + a))
        corr = sum(quad(f, x0, x1, epsabs=1e-15, epsrel=1e-13)[0]
                   for x0, x1 in zip(edges, np.append(edges[1:], xmax), strict=True))
        ref_k = ref[k] + 2 * a * corr
        # quadrature-vs-quadrature: measured 9.6e-11 of the centre value; allow 1e-9
        assert abs(w[k] - ref_k) <= 1e-9 * abs(w[0]), ri


TABLE = {  # VERIFICATION.md §3.4, w(0) E*/(p_c c), mpmath 30 digits; nu = 0.3, 0.45, 0.49, 0.5
    0.01: (8.16373009e-03, 3.31153319e-03, 7.78351880e-04, 1.06209846e-05),
    0.03: (2.45019970e-02, 1.00680934e-02, 2.55310276e-03, 2.77587449e-04),
    0.1: (8.19806549e-02, 3.74562030e-02, 1.47624299e-02, 7.93644690e-03),
    0.3: (2.46622986e-01, 1.51038889e-01, 1.05011660e-01, 9.13856271e-02),
    1.0: (6.93787412e-01, 5.77957716e-01, 5.25008421e-01, 5.09512387e-01),
    3.0: (1.16393424e+00, 1.09640685e+00, 1.06591666e+00, 1.05700124e+00),
    10.0: (1.43588890e+00, 1.41189032e+00, 1.40107745e+00, 1.39791444e+00),
}
TABLE_NUS = (0.3, 0.45, 0.49, 0.5)


def test_reference_integral_reproduces_table():
    # scipy quad of int X(kT') k K1(k) dk vs the 9-digit table: rounding 5e-9
    for T, vals in TABLE.items():
        for nu, v in zip(TABLE_NUS, vals, strict=True):
            assert layered_center_displacement(T, nu) == pytest.approx(v, rel=1e-8)


def _table_grid(T: float) -> np.ndarray:
    # fine compared with delta and c near the centre (h = min(delta/8, c/60)), geometric 6 %
    # outwards.  r_max: for thin layers the layered kernel decays like e^{-0.7 |r-s|/delta}, so
    # the truncated tail of the load is irrelevant at r_max >= 50 delta; for T' >= 1 the
    # half-space-like tail is bounded by (4/3pi)(c/r_max)^3 < 5e-5 at r_max = 30c.
    r_max = {0.01: 0.6, 0.03: 1.5, 0.1: 4.0, 0.3: 10.0, 1.0: 20.0, 3.0: 30.0, 10.0: 30.0}[T]
    h0 = min(T / 8, 1 / 60)
    return graded_grid(h0, min(max(20 * T, 0.05), 1.0), r_max, 1.06)


@pytest.mark.parametrize("T", list(TABLE))
def test_layered_center_displacement_table(T):
    r = _table_grid(T)
    p = drainage_pressure(r, p_center=1.0, length=1.0)
    for nu, ref in zip(TABLE_NUS, TABLE[T], strict=True):
        K = build_influence_matrix(r, model="layered", youngs_modulus=1 - nu**2,
                                   poisson_ratio=nu, thickness=T)
        w0 = K[0] @ p
        # 1e-3 (task).  Measured <= 2.1e-4 (interpolation error O(h^2) of the load; at
        # T' = 0.01, nu = 1/2 the K_HS/K_corr cancellation is 1.5e5 and the error still only
        # 1.9e-6, so the full matrix is used there, no thin-layer substitute).
        assert w0 == pytest.approx(ref, rel=1e-3), (T, nu)


def test_layered_profile_incompressible():
    """nu = 1/2, T' = 0.3: w E*/(p_c c) = 0.091386, 0.040272, -0.000482, -0.003352 at
    r/c = 0, 0.5, 1, 2 (VERIFICATION.md §3.4; the bulge outside is the sign change)."""
    quoted = np.array([0.091386, 0.040272, -0.000482, -0.003352])
    probe = np.array([0.0, 0.5, 1.0, 2.0])
    ws = []
    for h in (1 / 40, 1 / 80):
        r = graded_grid(h, 2.5, 10.0, 1.05)
        K = build_influence_matrix(r, model="layered", youngs_modulus=0.75, poisson_ratio=0.5,
                                   thickness=0.3)
        w = K @ drainage_pressure(r, p_center=1.0, length=1.0)
        ws.append(w[np.searchsorted(r, probe)])
    w40, w80 = ws
    rich = (4 * w80 - w40) / 3  # O(h^2) error (measured ratio 4.0) -> Richardson
    ref = layered_drainage_profile(probe, 0.3, 0.5)
    # quoted values are rounded to 1e-6 p_c c/E*: 6e-7 tolerance covers rounding
    np.testing.assert_allclose(ref, quoted, rtol=0, atol=6e-7)
    # h = c/80 alone: O(h^2) error measured 1.03e-5 p_c c/E* (at r = 0); allow 2e-5
    np.testing.assert_allclose(w80, quoted, rtol=0, atol=2e-5)
    # extrapolated: measured <= 4.5e-8 against the quadrature reference; allow 1e-6
    np.testing.assert_allclose(rich, ref, rtol=0, atol=1e-6)
    assert rich[2] < 0 and rich[3] < 0  # the upward bulge


def test_thick_layer_tends_to_half_space():
    """delta >> r_max: X - 1 matters only at xi ~ 1/delta where J0 ~ 1, so
    K_corr -> -(2 C/delta) 1 (int s phi_j ds), C = int_0^inf (1 - X) dx; relative deviation
    O((r_max/delta)^2)."""
    nu = 0.3
    C = quad(lambda x: -float(layered_kernel_minus_one(x, nu)), 0, 60, limit=200)[0]
    r = graded_grid(0.05, 3.0, 20.0, 1.1)
    KH = half_space_matrix(r)
    mom = hat_hankel_transforms(r, [0.0])[0]
    norms = []
    for delta in (200.0, 2000.0):
        KC = layer_correction_matrix(r, poisson_ratio=nu, thickness=delta)
        shift = -2 * C / delta * np.outer(np.ones(r.size), mom)
        dev = np.max(np.abs(KC - shift)) / np.max(np.abs(shift))
        # measured 0.82 (r_max/delta)^2; allow 2 (r_max/delta)^2
        assert dev <= 2 * (r[-1] / delta) ** 2
        norms.append(np.max(np.abs(KC)) / np.max(np.abs(KH)))
    assert norms[0] / norms[1] == pytest.approx(10.0, rel=0.02)  # O(1/delta) approach
    assert norms[1] < 1e-2


THIN = dict(T=0.01)


def _thin_grid(T: float) -> np.ndarray:
    # h = delta/8 out to 0.3c (30 delta), then 3 % stretching to 1.5c = 150 delta
    return graded_grid(T / 8, 0.3, 1.5, 1.03)


def test_winkler_limit_compressible_thin_layer():
    nu, T = 0.3, THIN["T"]
    r = _thin_grid(T)
    E = 1 - nu**2
    p = drainage_pressure(r, p_center=1.0, length=1.0)
    w = build_influence_matrix(r, model="layered", youngs_modulus=E, poisson_ratio=nu,
                               thickness=T) @ p
    two_term = thin_layer_operator(r, youngs_modulus=E, poisson_ratio=nu, thickness=T) @ p
    wink = winkler_displacement(p, thickness=T, youngs_modulus=E, poisson_ratio=nu)
    fine = r <= 0.25
    sc = wink[0]
    c1, c3 = thin_layer_coefficients(nu)
    # Winkler is the leading term: the c3 term is (c3/c1) T'^2 |lap p|/p <= 8 (c3/c1) T'^2
    # = 5.7e-5 relative here; allow 1.5x
    assert np.max(np.abs(w[fine] - wink[fine])) / sc <= 1.5 * 8 * (c3 / c1) * T**2
    # with the bending term the difference is O(T'^4) plus the O(h^2) interpolation error
    # (measured 7.3e-7); allow 2e-6
    assert np.max(np.abs(w[fine] - two_term[fine])) / sc <= 2e-6


def _laplacians(x: np.ndarray):
    """p = (1+x^2)^-2 and lap p, lap^2 p, lap^3 p (closed forms from sympy)."""
    y = x * x
    p = (1 + y) ** -2
    l1 = 8 * (2 * y - 1) / (1 + y) ** 4
    l2 = 192 * (3 * y**2 - 6 * y + 1) / (1 + y) ** 6
    l3 = 9216 * (4 * y**3 - 18 * y**2 + 12 * y - 1) / (1 + y) ** 8
    return p, l1, l2, l3


def _series_profile(x: np.ndarray, nu: float, T: float, terms: int = 4) -> np.ndarray:
    """(2/E*)[c1 d p - c3 d^3 lap p + c5 d^5 lap^2 p - c7 d^7 lap^3 p] (first ``terms``) for
    p = (1+x^2)^-2, E* = 1: X(xi d)/xi = c1 d + c3 d^3 xi^2 + ... and xi^2 <-> -lap."""
    c = series_coefficients(nu)
    lap = _laplacians(x)
    out = np.zeros_like(x)
    for k in range(terms):
        out += 2 * (-1) ** k * c[k] * T ** (2 * k + 1) * lap[k]
    return out


def test_thin_incompressible_limit():
    """nu = 1/2, T' = 0.01: the full matrix vs the thin-layer expansion, vs the closed form of
    the two-term model in SI units, and the thin-layer operator vs that closed form."""
    T = THIN["T"]
    R, D, eta, V, E = 0.02, 1e-6, 0.2, 1e-6, 1e6  # SFA-like numbers
    c = np.sqrt(2 * R * D)
    pc = 3 * eta * R * V / D**2
    es = E / 0.75
    delta = T * c
    x = _thin_grid(T)
    r = c * x
    p = drainage_pressure(r, p_center=pc, length=c)
    K = build_influence_matrix(r, model="layered", youngs_modulus=E, poisson_ratio=0.5,
                               thickness=delta)
    w = K @ p
    u = incompressible_thin_layer_drainage(r, sphere_radius=R, gap=D, approach_speed=V,
                                           viscosity=eta, thickness=delta, youngs_modulus=E)
    unit = pc * c / es
    fine = x <= 0.25
    series = _series_profile(x, 0.5, T) * unit
    # three-term expansion: next term c9 d^9 lap^4 ~ 1e-7 relative; with the O(h^2)
    # interpolation error measured 1.1e-5 of the centre value; allow 1e-4
    assert np.max(np.abs(w[fine] - series[fine])) <= 1e-4 * abs(w[0])
    # the two-term closed form (VERIFICATION.md §3.2) is the leading term: at the centre the
    # full X differs by (384 c5 T'^2 + 18432 c7 T'^4)/(16 c3) = -4.28e-3 relative
    c1, c3, c5, c7, _ = series_coefficients(0.5)
    pred = (384 * c5 * T**2 + 18432 * c7 * T**4) / (16 * c3)
    assert w[0] / u[0] - 1 == pytest.approx(pred, abs=2e-5)  # measured 2.4e-6 off
    # thin-layer operator (FV, second order) vs the closed form over 0 <= r <= 1.5c, including
    # the bulge (u < 0 for x > 1/sqrt 2); measured 9e-5 of u(0); allow 1e-3
    wt = thin_layer_operator(r, youngs_modulus=E, poisson_ratio=0.5, thickness=delta) @ p
    inner = x <= 1.2  # away from the Dirichlet node at r_max
    assert np.max(np.abs(wt[inner] - u[inner])) <= 1e-3 * u[0]
    assert np.any(u[inner] < 0) and np.all(np.sign(wt[inner][u[inner] < -0.01 * u[0]]) < 0)


def test_thin_layer_operator_second_order():
    nu, delta = 0.5, 1.0
    errs, hs = [], []
    for h in (0.05, 0.025, 0.0125):
        r = h * np.arange(int(round(8 / h)) + 1)
        p = drainage_pressure(r, p_center=1.0, length=1.0)
        w = thin_layer_operator(r, youngs_modulus=0.75, poisson_ratio=nu, thickness=delta) @ p
        sel = r <= 4.0
        errs.append(np.max(np.abs(w[sel] - _series_profile(r[sel], nu, delta, terms=2))))
        hs.append(h)
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    # conservative FV Laplacian on a uniform grid, incl. the r = 0 cell: second order
    # (measured 1.98 on h = 0.05 .. 0.0125); band 1.8-2.2
    assert 1.8 <= order <= 2.2, (order, errs)


# ----------------------------------------------------------------------------- API, cost
def test_models_and_validation():
    r = np.linspace(0, 1, 6)
    assert not np.any(build_influence_matrix(r, model="rigid", youngs_modulus=1.0,
                                             poisson_ratio=0.3))
    with pytest.raises(ValueError, match="coating.thickness"):
        build_influence_matrix(r, model="layered", youngs_modulus=1.0, poisson_ratio=0.3)
    with pytest.raises(ValueError, match="coating.model"):
        build_influence_matrix(r, model="elastic", youngs_modulus=1.0, poisson_ratio=0.3)
    with pytest.raises(ValueError):
        build_influence_matrix(r + 0.1, model="half_space", youngs_modulus=1.0,
                               poisson_ratio=0.3)
    with pytest.raises(ValueError):
        build_influence_matrix(r[::-1], model="half_space", youngs_modulus=1.0,
                               poisson_ratio=0.3)
    with pytest.raises(ValueError, match="poisson_ratio"):
        build_influence_matrix(r, model="half_space", youngs_modulus=1.0, poisson_ratio=0.7)
    # E* scaling: K ~ (1 - nu^2)/E
    K1 = build_influence_matrix(r, model="half_space", youngs_modulus=1.0, poisson_ratio=0.0)
    K2 = build_influence_matrix(r, model="half_space", youngs_modulus=4.0, poisson_ratio=0.5)
    np.testing.assert_allclose(K2, K1 * 0.75 / 4.0, rtol=1e-15)


def test_too_thin_layer_is_refused_with_advice():
    r = np.linspace(0.0, 1.0, 11)
    assert xi_point_count(1.0, 1e-4) > 16384
    with pytest.raises(ParameterError, match="coating.thickness") as exc:
        build_influence_matrix(r, model="layered", youngs_modulus=1.0, poisson_ratio=0.5,
                               thickness=1e-4)
    assert "thin_layer_operator" in str(exc.value)
    assert exc.value.name == "coating.thickness"


def test_kernel_sign_and_layer_reduces_displacement():
    r = graded_grid(0.02, 1.0, 5.0, 1.1)
    p = drainage_pressure(r, p_center=1.0, length=1.0)
    wh = half_space_matrix(r) @ p
    wl = build_influence_matrix(r, model="layered", youngs_modulus=0.91, poisson_ratio=0.3,
                                thickness=0.5) @ p
    assert np.all(wh > 0)  # compressive pressure opens the gap everywhere on a half-space
    assert 0 < wl[0] < wh[0]  # the rigid substrate stiffens the response (X < 1)
    assert float(layered_kernel(0.5, 0.3)) < 1


def fig4b_grid(n: int, r_fine: float = 400e-6, r_max: float = 1.91e-3) -> np.ndarray:
    """2/3 of the nodes uniform on [0, r_fine], the rest geometric out to r_max."""
    n_f = (2 * n) // 3
    h0 = r_fine / (n_f - 1)
    m = n - n_f

    def span(q):
        return h0 * q * (q**m - 1) / (q - 1) - (r_max - r_fine)

    q = brentq(span, 1.0 + 1e-12, 2.0)
    outer = r_fine + h0 * np.cumsum(q ** np.arange(1, m + 1))
    r = np.concatenate([h0 * np.arange(n_f), outer])
    r[-1] = r_max
    return r


def test_build_cost_fig4b_grid():
    """Fig. 4b: R = 19.1 mm, r_max = 0.1 R, delta = 54 um, E = 1.05 MPa, nu = 1/2."""
    r = fig4b_grid(300)
    assert r.size == 300 and np.all(np.diff(r) > 0)
    with threadpool_limits(1):
        t0 = time.perf_counter()
        K = build_influence_matrix(r, model="layered", youngs_modulus=1.05e6, poisson_ratio=0.5,
                                   thickness=54e-6)
        dt = time.perf_counter() - t0
    assert K.shape == (r.size, r.size) and np.all(np.isfinite(K))
    # target <~ 0.2 s (measured ~0.17 s on the 2-core dev machine); the 1.5 s bound only
    # catches algorithmic regressions (e.g. Python loops over node pairs) on a busy machine
    assert dt < 1.5
