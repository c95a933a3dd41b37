"""Dense elastic influence matrix ``w = K p`` of the soft coating on a radial grid.

Conventions
-----------
* Nodes ``0 = r_0 < r_1 < ... < r_{n-1} = r_max``.  The pressure is piecewise LINEAR between
  the nodes, ``p(r) = sum_j p_j phi_j(r)`` with hat functions ``phi_j`` (half hats at both
  ends), and ``p = 0`` for ``r > r_max``.  ``K[i, j]`` is the normal surface displacement at
  ``r_i`` produced by ``phi_j``; ``w > 0`` means the surface is pushed away from the sphere (the
  gap opens) under a positive (compressive) pressure.
* ``E* = E/(1 - nu^2)``.  Transform convention of Wang & Frechette (2018), eq. 3 and 5:
  ``w(r) = int_0^inf (2/(E* xi)) X(xi delta) Z(xi) J0(xi r) dxi`` with
  ``Z(xi) = xi int_0^inf s p(s) J0(xi s) ds``, i.e.

      w(r) = (2/E*) int_0^inf X(xi delta) J0(xi r) Phat(xi) dxi,
      Phat(xi) = int_0^inf s p(s) J0(xi s) ds,

  and X of eq. 4 (:mod:`drainage_model.physics.layered_kernel`).  ``X = 1`` is the half-space.

Splitting: ``K = K_HS + K_corr``.

``K_HS`` -- Boussinesq ring kernel (Johnson, *Contact Mechanics*, 1985, §3.4):

    w(r) = (4/(pi E*)) int_0^inf p(s) s/(r+s) K(m) ds,   m = 4rs/(r+s)^2,

``K`` the complete elliptic integral of the first kind (parameter convention), evaluated as
``ellipkm1(m1)`` with ``m1 = 1 - m = ((r-s)/(r+s))^2`` computed from ``|r - s|`` directly (no
loss of accuracy near the diagonal).  Each hat is integrated element by element:

* far elements (distance ``d`` from ``r_i`` at least half the element length ``L``): plain
  Gauss-Legendre, 6/8/12 points by ``d/L`` tier (the log singularity at ``s = r_i`` lies outside
  a Bernstein ellipse of parameter rho >= 3.7, so the error is <~ rho^(-2 nq) <~ 2e-14);
* near elements (``d < L/2``, which includes the two elements touching ``r_i``): the element is
  cut geometrically (ratio 1/3) towards its end nearest to ``r_i`` until every piece is at
  least half its length away from ``r_i`` (12-point Gauss each), except the innermost piece of
  an element touching ``r_i``, where the logarithm is split off exactly,

      K(m) = A(m1) - (1/pi) K(m1) ln m1,   A(m1) = K(1-m1) + (1/pi) K(m1) ln m1 analytic,
      ln m1 = 2 ln|r-s| - 2 ln(r+s),

  and ``int f(t) ln t dt`` is done by 24-point product integration (Legendre interpolation at
  the Gauss nodes, exact log-moments ``int_0^1 P~_n(t) ln t dt = (-1)^{n+1}/(n(n+1))``).
  This is robust to abrupt changes of the element size (tiny elements next to large ones).
* row 0 (``r = 0``, ``K(0) = pi/2``): ``w(0) = (2/E*) int p ds``, exactly.

Measured entry accuracy <= 1e-14 relative (tests against adaptive quadrature).

``K_corr`` (model ``"layered"``):

    K_corr[i, j] = (2/E*) int_0^xi_max (X(xi delta) - 1) J0(xi r_i) Phat_j(xi) dxi,
    Phat_j(xi) = int s phi_j(s) J0(xi s) ds.

``X - 1`` decays like ``-(4x^2+4x+g^2+1) e^{-2x}/g`` (``x = xi delta``); the integral is
truncated at ``x = 20`` (``|X - 1| < 7e-15``).  The integrand oscillates with frequency at most
``r_i + s <= 2 r_max`` (period ``pi/r_max``); composite 32-point Gauss-Legendre panels of length
``min(7 pi/r_max, 1/delta)`` (~4.6 points per period; the Chebyshev coefficient of the highest
oscillation at degree 64 is < 1e-21, and the poles of ``X`` at ``|Im x| ~ 0.7`` stay outside
the panels' Bernstein ellipses).  ``Phat`` is computed by Gauss-Legendre quadrature over each
element with a point count that grows with ``xi L_e`` (calibrated to 1e-13).  The assembly is
the matrix product ``J0(xi_q r_i) diag(w_q (X_q - 1)) Phat(xi_q)_j`` in chunks of panels.
The cost grows like ``r_max/delta``: above ``max_xi_points`` quadrature nodes (default
16384, i.e. ``r_max/delta`` above ~560) a :class:`~drainage_model.scenario.errors.ParameterError`
naming ``coating.thickness`` is raised and the thin-layer operator
(:func:`thin_layer_operator`) is the recommended model; for such thin
layers ``w`` is local, and for a pressure varying on the scale ``l`` the two-term operator has
a relative error ``O((delta/l)^4)`` for compressible layers and ``O((delta/l)^2)`` at
``nu = 1/2`` (``-43 (delta/c)^2`` at the centre of the drainage load, ``c = sqrt(2RD)``).

Numerical ill-conditioning: ``K`` is a smoothing operator and, for
``nu -> 1/2`` thin layers, nearly singular at low wavenumber; it is meant to be applied
forward only -- never invert it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.polynomial import legendre as _leg
from numpy.typing import ArrayLike

from ..scenario.errors import ParameterError
from .layered_kernel import layered_kernel_minus_one, thin_layer_coefficients

__all__ = [
    "build_influence_matrix",
    "half_space_matrix",
    "layer_correction_matrix",
    "thin_layer_operator",
    "hat_hankel_transforms",
    "DEFAULT_MAX_XI_POINTS",
]

MODELS = ("half_space", "layered", "rigid")

#: Largest number of xi quadrature nodes of the layer correction before the build is refused.
DEFAULT_MAX_XI_POINTS = 16384

_XI_DELTA_MAX = 20.0  # truncation of the xi integral: |X - 1| < 7e-15 beyond
_XI_PANEL_POINTS = 32
_XI_PANEL_PERIODS = 7.0  # panel length 7 pi / r_max (oscillation period pi/r_max)
_XI_CHUNK_PANELS = 8

_GRADE = 1.0 / 3.0  # geometric cut ratio of near elements
_NQ_NEAR = 12  # Gauss points on graded pieces (rho >= 3.73 -> ~2e-14)
_NQ_LOG = 24  # product-integration points on the logarithmic piece
_PAIRS_PER_BLOCK = 200_000  # (row, element) pairs per block of the half-space build


# ---------------------------------------------------------------------------------------------
# quadrature rules
def _gauss01(m: int) -> tuple[np.ndarray, np.ndarray]:
    t, w = _leg.leggauss(m)
    return 0.5 * (t + 1.0), 0.5 * w


def _log_product_rule(m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes ``t`` and weights ``w`` (Gauss-Legendre on [0,1]) and ``wlog`` with
    ``int_0^1 f(t) ln t dt ~= sum wlog_k f(t_k)``, exact for polynomials of degree < m."""
    t, w = _gauss01(m)
    n = np.arange(m)
    mu = np.empty(m)
    mu[0] = -1.0
    mu[1:] = (-1.0) ** (n[1:] + 1) / (n[1:] * (n[1:] + 1.0))
    # shifted Legendre P~_n(t) = P_n(2t - 1) at the nodes, shape (m, m) [n, k]
    P = _leg.legvander(2.0 * t - 1.0, m - 1).T
    wlog = w * (((2.0 * n + 1.0) * mu) @ P)
    return t, w, wlog


_GL_CACHE: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _gl(m: int) -> tuple[np.ndarray, np.ndarray]:
    if m not in _GL_CACHE:
        _GL_CACHE[m] = _gauss01(m)
    return _GL_CACHE[m]


_LOG_RULE = _log_product_rule(_NQ_LOG)


# ---------------------------------------------------------------------------------------------
# validation
def _check_grid(r: ArrayLike) -> np.ndarray:
    ra = np.asarray(r, dtype=float)
    if ra.ndim != 1 or ra.size < 2:
        raise ValueError("r must be a 1-D array of at least 2 nodes")
    if not np.all(np.isfinite(ra)):
        raise ValueError("r must be finite")
    if ra[0] != 0.0:
        raise ValueError("r[0] must be 0 (the axis)")
    if np.any(np.diff(ra) <= 0.0):
        raise ValueError("r must be strictly increasing")
    return ra


def _reduced_modulus(youngs_modulus: float, poisson_ratio: float) -> float:
    E = float(youngs_modulus)
    nu = float(poisson_ratio)
    if not (E > 0.0 and math.isfinite(E)):
        raise ParameterError("coating.youngs_modulus", youngs_modulus, "(0, inf)",
                             requirement="must be > 0 Pa", unit="Pa")
    if not (0.0 <= nu <= 0.5):
        raise ParameterError("coating.poisson_ratio", poisson_ratio, "[0, 0.5]")
    return E / (1.0 - nu * nu)


# ---------------------------------------------------------------------------------------------
# half-space part
def _ring_kernel(r: np.ndarray, s: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """``s/(r+s) K(m)`` with ``|r - s| = dist`` given separately (accuracy near s = r)."""
    from scipy.special import ellipkm1  # deferred: disk-cache hits need no scipy.special

    rs = r + s
    return (s / rs) * ellipkm1((dist / rs) ** 2)


def _hat_moments(G: np.ndarray, s: np.ndarray, a: np.ndarray, b: np.ndarray,
                 L: np.ndarray, wlen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(int G phi_left, int G phi_right)`` from kernel values ``G`` at points ``s`` with
    quadrature weights ``wlen`` (already multiplied by the piece length); shape (P, q)."""
    fw = G * wlen
    left = np.sum(fw * (b[:, None] - s), axis=1) / L
    right = np.sum(fw * (s - a[:, None]), axis=1) / L
    return left, right


def half_space_matrix(r: ArrayLike) -> np.ndarray:
    """Half-space influence matrix for ``E* = 1`` (multiply by ``1/E*``), shape (n, n).

    ``K_HS[i, j] = (4/pi) int phi_j(s) s/(r_i+s) K(4 r_i s/(r_i+s)^2) ds`` (see module doc).
    """
    r = _check_grid(r)
    n = r.size
    L_e = np.diff(r)
    K = np.zeros((n, n))
    # row 0: K(0) = pi/2 -> w(0) = 2 int p ds
    hat = np.zeros(n)
    hat[:-1] += 0.5 * L_e
    hat[1:] += 0.5 * L_e
    K[0] = 2.0 * hat
    c0 = 4.0 / np.pi
    block = max(1, _PAIRS_PER_BLOCK // (n - 1))  # bounds the memory for large n
    for start in range(1, n, block):
        stop = min(n, start + block)
        IL, IR = _half_space_rows(r, r[start:stop])
        K[start:stop, :-1] += c0 * IL
        K[start:stop, 1:] += c0 * IR
    return K


def _half_space_rows(r: np.ndarray, ri: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(int G phi_left, int G phi_right)`` over every element for the rows ``ri > 0``."""
    from scipy.special import ellipk, ellipkm1

    a_e, b_e = r[:-1], r[1:]
    L_e = b_e - a_e
    ne = r.size - 1
    # distance of r_i from element e (r_i is never strictly inside an element)
    right_of = ri[:, None] >= b_e[None, :]  # element lies left of r_i
    d = np.where(right_of, ri[:, None] - b_e[None, :], a_e[None, :] - ri[:, None])
    ratio = d / L_e[None, :]
    IL = np.zeros((ri.size, ne))
    IR = np.zeros((ri.size, ne))

    # ---- far pairs: one Gauss-Legendre rule over the element, by tier
    for lo, hi, nq in ((0.5, 2.0, 12), (2.0, 8.0, 8), (8.0, np.inf, 6)):
        ii, ee = np.nonzero((ratio >= lo) & (ratio < hi))
        if ii.size == 0:
            continue
        t, w = _gl(nq)
        a = a_e[ee]
        b = b_e[ee]
        L = L_e[ee]
        rr = ri[ii]
        s = a[:, None] + L[:, None] * t[None, :]
        # |r - s| without cancellation: d + (distance from the near end)
        ro = right_of[ii, ee]
        dd = d[ii, ee][:, None] + L[:, None] * np.where(ro[:, None], 1.0 - t[None, :], t[None, :])
        G = _ring_kernel(rr[:, None], s, dd)
        left, right = _hat_moments(G, s, a, b, L, L[:, None] * w[None, :])
        IL[ii, ee] = left
        IR[ii, ee] = right

    # ---- near pairs: geometric grading towards the near end, log split on touching elements
    ii, ee = np.nonzero(ratio < 0.5)
    if ii.size:
        a = a_e[ee]
        b = b_e[ee]
        L = L_e[ee]
        rr = ri[ii]
        ro = right_of[ii, ee]
        dn = d[ii, ee]
        z = np.where(ro, b, a)  # near end
        sgn = np.where(ro, -1.0, 1.0)  # s = z + sgn * (distance from z)
        touching = dn == 0.0
        lnsig = math.log(1.0 / _GRADE)
        with np.errstate(divide="ignore"):
            lev_far = np.ceil(np.log(L / (2.0 * dn)) / lnsig)
        lev_touch = np.ceil(np.log(L / (0.5 * rr)) / lnsig)
        levels = np.where(touching, lev_touch, lev_far)
        levels = np.maximum(levels, 0.0).astype(int)
        t12, w12 = _gl(_NQ_NEAR)
        accL = np.zeros(ii.size)
        accR = np.zeros(ii.size)

        def piece(sel: np.ndarray, t_lo: np.ndarray, t_hi: np.ndarray) -> None:
            # plain Gauss on the piece at distances [t_lo, t_hi] from the near end
            ln = t_hi - t_lo
            tq = t_lo[:, None] + ln[:, None] * t12[None, :]
            s = z[sel][:, None] + sgn[sel][:, None] * tq
            G = _ring_kernel(rr[sel][:, None], s, dn[sel][:, None] + tq)
            lft, rgt = _hat_moments(G, s, a[sel], b[sel], L[sel], ln[:, None] * w12[None, :])
            accL[sel] += lft
            accR[sel] += rgt

        kmax = int(levels.max()) if levels.size else 0
        for k in range(kmax):
            sel = np.nonzero(levels > k)[0]
            Ls = L[sel]
            piece(sel, Ls * _GRADE ** (k + 1), Ls * _GRADE**k)
        inner_hi = L * _GRADE ** levels.astype(float)
        sel = np.nonzero(~touching)[0]
        if sel.size:
            piece(sel, np.zeros(sel.size), inner_hi[sel])
        sel = np.nonzero(touching)[0]
        if sel.size:
            tl, wl, wlog = _LOG_RULE
            ell = inner_hi[sel][:, None]
            rs_ = rr[sel][:, None]
            dist = ell * tl[None, :]
            s = z[sel][:, None] + sgn[sel][:, None] * dist
            rsum = rs_ + s
            m1 = (dist / rsum) ** 2
            km1 = ellipk(m1)
            lnm1 = 2.0 * (np.log(dist) - np.log(rsum))
            A = ellipkm1(m1) + km1 * lnm1 / np.pi
            fac = s / rsum
            # G = fac*[A + (2/pi) K(m1) (ln(r+s) - ln ell)] - (2/pi) fac K(m1) ln t
            smooth = fac * (A + (2.0 / np.pi) * km1 * (np.log(rsum) - np.log(ell)))
            logc = -(2.0 / np.pi) * fac * km1
            ww = ell * (smooth * wl[None, :] + logc * wlog[None, :])
            asel, bsel, Lsel = a[sel][:, None], b[sel][:, None], L[sel]
            accL[sel] += np.sum(ww * (bsel - s), axis=1) / Lsel
            accR[sel] += np.sum(ww * (s - asel), axis=1) / Lsel
        IL[ii, ee] = accL
        IR[ii, ee] = accR
    return IL, IR


# ---------------------------------------------------------------------------------------------
# layer correction
# (xi*L, Gauss points) needed for |error| <= 1e-13 (relative to int s phi ds x Bessel envelope,
# worst case over element offsets a/L in [0, 1e5]); measured, see
# tests/physics/test_elastic_matrix.py
_NQ_THETA = np.array([0.1, 0.2, 0.5, 1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0, 24.0, 32.0, 48.0])
_NQ_COUNT = np.array([4, 5, 5, 6, 7, 8, 9, 10, 11, 13, 14, 17, 20, 25], dtype=float)


def _points_for(theta: np.ndarray) -> np.ndarray:
    """Gauss points per element for ``int s phi J0(xi s) ds`` with ``xi L <= theta``
    (20 % margin on ``theta``; linear growth ``theta/3`` beyond the calibrated range)."""
    th = 1.2 * np.asarray(theta, dtype=float)
    m = np.interp(th, _NQ_THETA, _NQ_COUNT)
    m = np.where(th > _NQ_THETA[-1], _NQ_COUNT[-1] + (th - _NQ_THETA[-1]) / 3.0, m)
    return np.ceil(m).astype(int)


def hat_hankel_transforms(r: ArrayLike, xi: ArrayLike) -> np.ndarray:
    """``Phat[q, j] = int_0^inf s phi_j(s) J0(xi_q s) ds`` for the hat basis on ``r``.

    Gauss-Legendre over every element with a point count set by ``max(xi) * L_e``; shape
    ``(len(xi), n)``.  (``sum_j Phat[:, j] = r_max J1(xi r_max)/xi``.)
    """
    from scipy.special import j0

    r = _check_grid(r)
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    a_e, L_e = r[:-1], np.diff(r)
    m_e = _points_for(float(xi.max(initial=0.0)) * L_e)
    P = np.zeros((xi.size, r.size))
    for m in np.unique(m_e):
        e = np.nonzero(m_e == m)[0]
        t, w = _gl(int(m))
        s = a_e[e][:, None] + L_e[e][:, None] * t[None, :]  # (E, m)
        base = (L_e[e][:, None] * w[None, :]) * s
        wl = base * (1.0 - t)[None, :]
        wr = base * t[None, :]
        J = j0(xi[:, None, None] * s[None, :, :])  # (Q, E, m)
        P[:, e] += np.einsum("qem,em->qe", J, wl, optimize=True)
        P[:, e + 1] += np.einsum("qem,em->qe", J, wr, optimize=True)
    return P


def _xi_rule(r_max: float, thickness: float) -> tuple[np.ndarray, np.ndarray, int]:
    xi_max = _XI_DELTA_MAX / thickness
    panel = min(_XI_PANEL_PERIODS * np.pi / r_max, 1.0 / thickness)
    n_panels = max(1, math.ceil(xi_max / panel))
    edges = np.linspace(0.0, xi_max, n_panels + 1)
    t, w = _gl(_XI_PANEL_POINTS)
    h = np.diff(edges)
    xi = (edges[:-1, None] + h[:, None] * t[None, :]).ravel()
    wx = (h[:, None] * w[None, :]).ravel()
    return xi, wx, n_panels


def xi_point_count(r_max: float, thickness: float) -> int:
    """Number of xi quadrature nodes the layer correction would use."""
    return _xi_rule(float(r_max), float(thickness))[2] * _XI_PANEL_POINTS


def layer_correction_matrix(r: ArrayLike, *, poisson_ratio: float, thickness: float,
                            max_xi_points: int = DEFAULT_MAX_XI_POINTS) -> np.ndarray:
    """``K_corr`` for ``E* = 1`` (multiply by ``1/E*``): the layered matrix is
    ``(half_space_matrix(r) + layer_correction_matrix(r, ...)) / E*``.  See module doc."""
    from scipy.special import j0

    r = _check_grid(r)
    delta = float(thickness)
    if not (delta > 0.0 and math.isfinite(delta)):
        raise ParameterError("coating.thickness", thickness, "(0, inf)",
                             requirement="must be > 0 m", unit="m")
    r_max = float(r[-1])
    xi, wx, n_panels = _xi_rule(r_max, delta)
    if xi.size > max_xi_points:
        raise ParameterError(
            "coating.thickness", delta,
            message=(f"coating.thickness = {delta!r} m is too thin for the full layered "
                     f"influence matrix on r_max = {r_max!r} m (r_max/thickness = "
                     f"{r_max / delta:.4g} needs {xi.size} xi quadrature nodes > "
                     f"max_xi_points = {max_xi_points}); use the thin-layer operator "
                     "(drainage_model.physics.elastic_matrix.thin_layer_operator, w = delta p/M - "
                     "B delta^3 lap p), which is accurate for such thin layers, or raise "
                     "max_xi_points"),
        )
    f = wx * layered_kernel_minus_one(xi * delta, poisson_ratio)
    n = r.size
    K = np.zeros((n, n))
    per = _XI_CHUNK_PANELS * _XI_PANEL_POINTS
    for start in range(0, xi.size, per):
        xc = xi[start:start + per]
        fc = f[start:start + per]
        Jr = j0(xc[:, None] * r[None, :])
        P = hat_hankel_transforms(r, xc)
        K += (Jr * fc[:, None]).T @ P
    K *= 2.0  # in place: no second N x N array at the build's peak
    return K


# ---------------------------------------------------------------------------------------------
# public builders
def build_influence_matrix(r: ArrayLike, *, model: str, youngs_modulus: float,
                           poisson_ratio: float, thickness: float | None = None,
                           max_xi_points: int = DEFAULT_MAX_XI_POINTS) -> np.ndarray:
    """Dense ``(n, n)`` matrix ``K`` with ``w_i = sum_j K[i, j] p_j`` (see module doc).

    Parameters
    ----------
    r:
        Strictly increasing nodes, ``r[0] = 0``, ``r[-1] = r_max`` (p = 0 beyond ``r_max``).
    model:
        ``"half_space"`` (Boussinesq, eq. 3 with X = 1), ``"layered"`` (coating of thickness
        ``thickness`` bonded to a rigid substrate, eq. 3-5) or ``"rigid"`` (zeros).
    youngs_modulus, poisson_ratio:
        ``E`` (Pa) and ``nu`` in [0, 1/2]; ``E* = E/(1 - nu^2)``.
    thickness:
        Coating thickness ``delta`` (m), required for ``"layered"``.
    max_xi_points:
        Cost bound of the layer correction (``~29 r_max/delta`` nodes are needed); a
        :class:`~drainage_model.scenario.errors.ParameterError` naming ``coating.thickness`` is
        raised
        beyond it (use :func:`thin_layer_operator` for such thin layers).

    ``w > 0`` opens the gap.  Apply forward only; never invert ``K``.
    """
    r = _check_grid(r)
    if model not in MODELS:
        raise ParameterError("coating.model", model, "{half_space, layered, rigid}",
                             valid_label="values")
    n = r.size
    if model == "rigid":
        return np.zeros((n, n))
    e_star = _reduced_modulus(youngs_modulus, poisson_ratio)
    K = half_space_matrix(r)
    if model == "layered":
        if thickness is None:
            raise ParameterError("coating.thickness", None, "(0, inf)",
                                 requirement="is required for the layered model")
        K += layer_correction_matrix(r, poisson_ratio=poisson_ratio, thickness=thickness,
                                     max_xi_points=max_xi_points)
    K /= e_star
    return K


def thin_layer_operator(r: ArrayLike, *, youngs_modulus: float, poisson_ratio: float,
                        thickness: float) -> np.ndarray:
    """Dense ``(n, n)`` matrix of the two-term thin-layer model (the first two terms of the
    small-x series of X, :func:`~drainage_model.physics.layered_kernel.thin_layer_coefficients`)

        w = (2 c1 delta/E*) p - (2 c3 delta^3/E*) lap p,   lap p = (1/r) d/dr (r dp/dr),

    ``c1, c3`` from :func:`~drainage_model.physics.layered_kernel.thin_layer_coefficients`
    (``2c1/E* = 1/M``, the bonded oedometric compliance; ``2c3/E* = 1/(3G)`` at nu = 1/2).
    The Laplacian is the conservative finite-volume form on the nodes: control volume
    ``[f_{i-1/2}, f_{i+1/2}]`` (faces at the midpoints, ``f_{-1/2} = 0``, i.e. zero slope at
    ``r = 0``), area ``A_i = (f_{i+1/2}^2 - f_{i-1/2}^2)/2`` and face fluxes
    ``f (p_{i+1} - p_i)/(r_{i+1} - r_i)``.  The last node is the Dirichlet node ``p(r_max) = 0``:
    its control volume ``[f_{n-3/2}, r_max]`` has the outer face gradient ``(0 - p_{n-1})/h``
    with ``h = r_{n-1} - r_{n-2}`` (the exterior pressure is zero), so a nonzero ``p_{n-1}`` is
    handled consistently with ``p = 0`` beyond ``r_max``.  Tridiagonal, returned dense; second
    order on smooth grids.  Valid for ``delta`` small compared with the length scale of ``p``.
    """
    r = _check_grid(r)
    delta = float(thickness)
    if not (delta > 0.0 and math.isfinite(delta)):
        raise ParameterError("coating.thickness", thickness, "(0, inf)",
                             requirement="must be > 0 m", unit="m")
    e_star = _reduced_modulus(youngs_modulus, poisson_ratio)
    c1, c3 = thin_layer_coefficients(poisson_ratio)
    n = r.size
    h = np.diff(r)
    f = 0.5 * (r[:-1] + r[1:])  # faces i+1/2, i = 0..n-2
    f_lo = np.concatenate(([0.0], f))  # lower face of each node
    f_hi = np.concatenate((f, [r[-1]]))  # upper face (r_max for the last node)
    A = 0.5 * (f_hi**2 - f_lo**2)
    lap = np.zeros((n, n))
    g = f / h  # conductance of interior faces
    idx = np.arange(n - 1)
    lap[idx, idx + 1] += g / A[:-1]
    lap[idx, idx] -= g / A[:-1]
    lap[idx + 1, idx] += g / A[1:]
    lap[idx + 1, idx + 1] -= g / A[1:]
    lap[n - 1, n - 1] -= r[-1] / h[-1] / A[-1]
    return (2.0 * c1 * delta / e_star) * np.eye(n) - (2.0 * c3 * delta**3 / e_star) * lap
