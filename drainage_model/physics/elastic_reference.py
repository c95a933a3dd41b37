"""Analytic reference solutions for the elastic response of the coating (tests and users).

All displacements follow the project convention: ``w > 0`` is the surface pushed away from the
sphere (the gap opens) under a positive pressure; ``E* = E/(1 - nu^2)``, ``G = E/(2(1+nu))``,
``M = E(1-nu)/((1+nu)(1-2nu))`` (bonded, oedometric modulus).  Sources: Johnson, *Contact
Mechanics* (1985) §3.4 for the uniform disk; the drainage-pressure closed forms and the layered
reference integral are derived from the Hankel transform of the drainage load below (``X = 1``
for the half-space, the small-x series of X for thin layers) and checked against quadrature in
tests/physics/test_elastic_matrix.py; Wang & Frechette (2018) eq. 3-5 for the transform
convention.

The drainage load ``p(r) = p_c (1 + r^2/c^2)^{-2}`` is the rigid-sphere drainage pressure
``p = 3 eta R V / h^2`` with ``h = D + r^2/(2R)``: ``c = sqrt(2 R D)`` and ``p_c = 3 eta R V/D^2``
(``V = -dD/dt > 0`` on approach).  Its Hankel transform is
``int_0^inf s p J0(xi s) ds = p_c c^2 (xi c/2) K1(xi c)``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.integrate import quad
from scipy.special import ellipe, ellipk, j0, k1

from .layered_kernel import layered_kernel

__all__ = [
    "reduced_modulus",
    "shear_modulus",
    "oedometric_modulus",
    "uniform_disk_half_space",
    "drainage_pressure",
    "drainage_pressure_half_space",
    "far_field_half_space",
    "winkler_displacement",
    "incompressible_thin_layer_drainage",
    "layered_center_displacement",
    "layered_drainage_profile",
    "HALF_SPACE_CENTER_VALUE",
]

#: ``w(0) E*/(p_c c)`` of the drainage load on a half-space (``int_0^inf k K1(k) dk``).
HALF_SPACE_CENTER_VALUE = math.pi / 2


def reduced_modulus(youngs_modulus: float, poisson_ratio: float) -> float:
    """``E* = E/(1 - nu^2)``."""
    return youngs_modulus / (1.0 - poisson_ratio**2)


def shear_modulus(youngs_modulus: float, poisson_ratio: float) -> float:
    """``G = E/(2(1 + nu))``."""
    return youngs_modulus / (2.0 * (1.0 + poisson_ratio))


def oedometric_modulus(youngs_modulus: float, poisson_ratio: float) -> float:
    """``M = E(1-nu)/((1+nu)(1-2nu))`` (infinite at ``nu = 1/2``)."""
    if poisson_ratio == 0.5:
        return math.inf
    return youngs_modulus * (1.0 - poisson_ratio) / ((1.0 + poisson_ratio)
                                                     * (1.0 - 2.0 * poisson_ratio))


def uniform_disk_half_space(r: ArrayLike, *, pressure: float, radius: float,
                            youngs_modulus: float, poisson_ratio: float) -> np.ndarray:
    """Half-space surface displacement under ``p = pressure`` on ``r <= radius`` (Johnson 1985,
    §3.4, eq. 3.39 with the parameter convention ``m = k^2``)::

        r <= a:  w = (4 p a/(pi E*)) E(r^2/a^2)
        r >  a:  w = (4 p r/(pi E*)) [E(a^2/r^2) - (1 - a^2/r^2) K(a^2/r^2)]

    ``w(0) = 2 p a/E*``, ``w(a) = 4 p a/(pi E*)``; far field ``F/(pi E* r)`` with
    ``F = pi a^2 p``.
    """
    ra = np.asarray(r, dtype=float)
    a = float(radius)
    es = reduced_modulus(youngs_modulus, poisson_ratio)
    out = np.empty_like(ra)
    inside = ra <= a
    out[inside] = 4.0 * pressure * a / (np.pi * es) * ellipe((ra[inside] / a) ** 2)
    ro = ra[~inside]
    m = (a / ro) ** 2
    out[~inside] = 4.0 * pressure * ro / (np.pi * es) * (ellipe(m) - (1.0 - m) * ellipk(m))
    return out


def drainage_pressure(r: ArrayLike, *, p_center: float, length: float) -> np.ndarray:
    """``p = p_c (1 + r^2/c^2)^{-2}`` (rigid drainage pressure, ``c = sqrt(2RD)``)."""
    ra = np.asarray(r, dtype=float)
    return p_center / (1.0 + (ra / length) ** 2) ** 2


def drainage_pressure_half_space(r: ArrayLike, *, p_center: float, length: float,
                                 youngs_modulus: float, poisson_ratio: float) -> np.ndarray:
    """Half-space response to ``p_c (1 + r^2/c^2)^{-2}`` (closed form)::

        w(r) = (p_c c/E*) E(m)/sqrt(1 + r^2/c^2),   m = r^2/(r^2 + c^2)

    (``scipy.special.ellipe``, parameter convention).  ``w(0) = (pi/2) p_c c/E*``; far field
    ``F/(pi E* r)`` with ``F = pi p_c c^2``.  For the rigid drainage pressure
    ``u(0)/D = (3 pi/sqrt 2) eta V R^{3/2}/(E* D^{5/2})``.
    """
    ra = np.asarray(r, dtype=float)
    es = reduced_modulus(youngs_modulus, poisson_ratio)
    q = 1.0 + (ra / length) ** 2
    m = (ra / length) ** 2 / q
    return p_center * length / es * ellipe(m) / np.sqrt(q)


def far_field_half_space(r: ArrayLike, *, force: float, youngs_modulus: float,
                         poisson_ratio: float) -> np.ndarray:
    """Boussinesq point-load far field ``w = F/(pi E* r)`` (any load of total force ``F``,
    ``r`` large compared with its extent)."""
    ra = np.asarray(r, dtype=float)
    return force / (np.pi * reduced_modulus(youngs_modulus, poisson_ratio) * ra)


def winkler_displacement(p: ArrayLike, *, thickness: float, youngs_modulus: float,
                         poisson_ratio: float) -> np.ndarray:
    """Thin compressible bonded layer (Winkler / oedometric): ``w = delta p/M``
    (``1/M = 2 c1/E*``, the first term of the small-x series of X).  Zero at ``nu = 1/2``."""
    pa = np.asarray(p, dtype=float)
    return thickness * pa / oedometric_modulus(youngs_modulus, poisson_ratio)


def incompressible_thin_layer_drainage(r: ArrayLike, *, sphere_radius: float, gap: float,
                                       approach_speed: float, viscosity: float,
                                       thickness: float, youngs_modulus: float) -> np.ndarray:
    """Thin incompressible (``nu = 1/2``) bonded layer under the rigid drainage pressure.

    For ``delta`` small compared with ``c = sqrt(2 R D)`` the layer responds as
    ``w = -(delta^3/(3G)) lap p`` (``X ~ (2/3) x^3``, ``G = E/3``), and with
    ``p = 3 eta R V/h^2``, ``h = D(1 + x^2)``, ``x = r/c``::

        u(r) = (delta^3 eta V/(2 G D^3)) (8 - 16 x^2)/(1 + x^2)^4

    positive (gap opens) for ``x < 1/sqrt 2`` and negative (the coating bulges towards the
    sphere) outside; ``int_0^inf u r dr = 0`` (the incompressible layer conserves volume).
    ``V = -dD/dt > 0`` on approach; ``D`` the central gap.
    """
    ra = np.asarray(r, dtype=float)
    G = youngs_modulus / 3.0
    x2 = ra**2 / (2.0 * sphere_radius * gap)
    pref = thickness**3 * viscosity * approach_speed / (2.0 * G * gap**3)
    return pref * (8.0 - 16.0 * x2) / (1.0 + x2) ** 4


def _layered_integral(T: float, nu: float, rho: float) -> float:
    def f(k: float) -> float:
        v = float(layered_kernel(k * T, nu)) * k * k1(k) if k > 0.0 else 0.0
        return v * j0(k * rho) if rho else v

    # k K1(k) ~ sqrt(pi k/2) e^{-k}: nothing left beyond k = 60 (< 1e-24)
    brk = [0.0, 0.5, 2.0, 6.0, 15.0, 30.0, 60.0]
    total = 0.0
    for lo, hi in zip(brk[:-1], brk[1:], strict=True):
        val, _ = quad(f, lo, hi, epsabs=1e-15, epsrel=1e-13, limit=200)
        total += val
    return total


def layered_center_displacement(thickness_ratio: float, poisson_ratio: float) -> float:
    """``w(0) E*/(p_c c) = int_0^inf X(k T') k K1(k) dk`` for the load
    ``p_c (1 + r^2/c^2)^{-2}`` on a bonded layer, ``T' = delta/c``.

    Half-space (``T' -> inf``): ``pi/2``; thin layer: ``2 c1 T' + 16 c3 T'^3 + ...``
    (``int k^2 K1 = 2``, ``int k^4 K1 = 16``).  Adaptive quadrature (scipy ``quad``), ~1e-12.
    """
    return _layered_integral(float(thickness_ratio), float(poisson_ratio), 0.0)


def layered_drainage_profile(r_over_c: ArrayLike, thickness_ratio: float,
                             poisson_ratio: float) -> np.ndarray:
    """``w(r) E*/(p_c c) = int_0^inf X(k T') k K1(k) J0(k r/c) dk`` (same load and layer as
    :func:`layered_center_displacement`); adaptive quadrature, intended for ``r/c <~ 10``."""
    rho = np.atleast_1d(np.asarray(r_over_c, dtype=float))
    out = np.array([_layered_integral(float(thickness_ratio), float(poisson_ratio), float(x))
                    for x in rho.ravel()])
    return out.reshape(rho.shape) if np.ndim(r_over_c) else out[0]
