"""Analytic references for the small-amplitude oscillatory response of the film (dynamic SFA,
colloidal-probe AFM): a sphere driven at ``D(t) = Dbar + Re[h_w e^{i w t}]`` over a coating.

Conventions (SI; ``w`` is the angular frequency in rad/s): ``F(t) = F0 + Re[F_w e^{i w t}]``
is the film's repulsive force on the sphere and ``G* = -F_w/h_w = G' + i G''`` (N/m) its
complex stiffness. The rigid, infinite film gives the viscous damping
``G''_0 = 6 pi eta R^2 w / D`` (Reynolds 1886); soft walls are written as

.. math::  G^* = i\\,G''_0\\, f^*(D/D_c), \\qquad D_c = 8 R\\,(\\eta\\omega/E^*)^{2/3},

(the form of Leroy & Charlaix, J. Fluid Mech. 674, 389 (2011), and Leroy et al., Phys. Rev.
Lett. 108, 264501 (2012); their modulus convention is not assumed here), so ``G''/G''_0 =
Re f*`` and ``G'/G''_0 = -Im f*``. The compliance of the oscillating film is
``kappa_w = eta w R^{3/2}/(E* D^{3/2})``, and ``eps = 16 sqrt(2) kappa_w = (D_c/D)^{3/2}``.

The first-order (small-compliance) laws follow from linearising Reynolds' equation about the
undeformed gap ``H0 = D + r^2/2R``: the rigid oscillation pressure is
``p0 = 3 eta R (i w h_w)/H0^2 = p_c (1 + r^2/c^2)^{-2}`` with ``c = sqrt(2 R D)``, its deformation
``w0 = K p0`` feeds back as an extra squeeze ``i w w0`` (derived here; the same integrals as the
quasi-static small-deformation force laws):

* half-space: ``f* = 1 - i beta1 eps + O(eps^2)``, ``beta1 = 27 pi^2/1536``, i.e.
  ``G' = (27 sqrt(2) pi^3/16) eta^2 w^2 R^{7/2}/(E* D^{5/2})``;
* any layer bonded to a rigid base (kernel X of Wang & Frechette 2018, eq. 4):
  ``beta1(T, nu) = (3/16) int_0^inf X(k T; nu) k^2 K1(k)^2 dk`` with ``T = delta/sqrt(2 R D)``
  (the Hankel transform of ``p0`` is ``~ k K1(k)``, ``k = xi c``);
* thin compressible (Winkler) layer ``w = delta p/M``: ``mu = 24 eta w R delta/(M D^2)``,
  ``f* = 1 - i mu/24 - mu^2/384 + ...``, ``G' = 6 pi eta^2 w^2 R^3 delta/(M D^3)``;
* thin incompressible bonded layer (``nu = 1/2``, ``w = -delta^3 lap p/(3 G)``):
  ``nu_I = 4 eta w delta^3/(G D^3)`` and, exactly,
  ``f* = 2 int_0^inf t dt/((1 + t)^3 + i nu_I) = 1 - i nu_I/10 - nu_I^2/28 + ...``,
  ``G' = (12 pi/5) eta^2 w^2 R^2 delta^3/(G D^4)``.

A rigid wall at finite amplitude ``a`` (``beta = a/Dbar < 1``, prescribed motion) has the exact
drag ``F = 6 pi eta R^2 (-dD/dt)/D``: no storage, no rectified force, and a first harmonic
``G'' = G''_0 2(1 - sqrt(1 - beta^2))/beta^2`` (the first Fourier sine coefficient of
``sin t/(1 + beta cos t)``). On a finite disk with ``p = 0`` at ``r_max`` (the model's outer
condition) the rigid response is reduced by ``(Lambda/(D + h_s + Lambda))^2``,
``Lambda = r_max^2/2R`` (:mod:`drainage_model.physics.rigid_reference`).
"""

from __future__ import annotations

import math

import numpy as np

from .layered_kernel import layered_kernel

__all__ = [
    "HALF_SPACE_STORAGE_CONSTANT",
    "HALF_SPACE_FIRST_ORDER",
    "CROSSOVER_PREFACTOR",
    "viscous_loss",
    "crossover_distance",
    "oscillation_compliance",
    "compliance_parameter",
    "finite_disk_factor",
    "rigid_finite_amplitude_loss",
    "half_space_storage_first_order",
    "bonded_layer_first_order",
    "bonded_layer_storage_first_order",
    "winkler_parameter",
    "winkler_storage_first_order",
    "winkler_response_small",
    "thin_incompressible_parameter",
    "thin_incompressible_storage_first_order",
    "thin_incompressible_response",
    "complex_stiffness",
]

#: ``C_HS = 27 sqrt(2) pi^3/16 = 73.99603``: ``G' = C_HS eta^2 w^2 R^{7/2}/(E* D^{5/2})``.
HALF_SPACE_STORAGE_CONSTANT = 27.0 * math.sqrt(2.0) * math.pi**3 / 16.0
#: ``beta1 = 27 pi^2/1536 = 0.1734891`` of the half-space: ``f* = 1 - i beta1 eps + O(eps^2)``.
HALF_SPACE_FIRST_ORDER = 27.0 * math.pi**2 / 1536.0
#: ``D_c = 8 R (eta w/E*)^{2/3}``, so that ``eps = 16 sqrt(2) kappa_w = (D_c/D)^{3/2}``.
CROSSOVER_PREFACTOR = 8.0


def viscous_loss(distance: float, sphere_radius: float, viscosity: float,
                 omega: float) -> float:
    """``G''_0 = 6 pi eta R^2 w/D`` (N/m): the rigid, infinite film (Reynolds)."""
    return 6.0 * math.pi * viscosity * sphere_radius**2 * omega / distance


def crossover_distance(sphere_radius: float, viscosity: float, omega: float,
                       reduced_modulus: float) -> float:
    """``D_c = 8 R (eta w/E*)^{2/3}`` (m); 0 for a rigid wall (``E* = inf``)."""
    if math.isinf(reduced_modulus):
        return 0.0
    return CROSSOVER_PREFACTOR * sphere_radius * (viscosity * omega / reduced_modulus) ** (2 / 3)


def oscillation_compliance(distance: float, sphere_radius: float, viscosity: float,
                           omega: float, reduced_modulus: float) -> float:
    """``kappa_w = eta w R^{3/2}/(E* D^{3/2})`` (convention-free compliance)."""
    return viscosity * omega * sphere_radius**1.5 / (reduced_modulus * distance**1.5)


def compliance_parameter(distance: float, sphere_radius: float, viscosity: float,
                         omega: float, reduced_modulus: float) -> float:
    """``eps = 16 sqrt(2) kappa_w = (D_c/D)^{3/2}``."""
    return 16.0 * math.sqrt(2.0) * oscillation_compliance(distance, sphere_radius, viscosity,
                                                         omega, reduced_modulus)


def finite_disk_factor(distance: float, outer_radius: float, sphere_radius: float,
                       shifted_plane: float = 0.0) -> float:
    """``(Lambda/(D + h_s + Lambda))^2``, ``Lambda = r_max^2/2R``: the rigid film's force on a
    disk with ``p = 0`` at ``r_max``, relative to the infinite film ``6 pi eta R^2 (-dD/dt)/(D +
    h_s)`` (exact for the paraboloid; also the linear response ``G''`` of a rigid wall)."""
    lam = outer_radius**2 / (2.0 * sphere_radius)
    return (lam / (distance + shifted_plane + lam)) ** 2


def rigid_finite_amplitude_loss(distance: float, amplitude: float, sphere_radius: float,
                                viscosity: float, omega: float) -> float:
    """First-harmonic loss stiffness ``G''`` of a rigid wall driven at ``D = Dbar + a cos wt``:
    ``G''_0 2(1 - sqrt(1 - beta^2))/beta^2`` with ``beta = a/Dbar < 1`` (exact; 1.002513
    ``G''_0`` at ``beta = 0.1``; ``G' = 0`` and no rectified force at any amplitude)."""
    beta = amplitude / distance
    if not 0.0 <= beta < 1.0:
        raise ValueError(f"amplitude/distance = {beta!r} is invalid: must be in [0, 1)")
    g0 = viscous_loss(distance, sphere_radius, viscosity, omega)
    if beta < 1e-4:  # series: 1 + beta^2/4 + beta^4/8 (avoids the cancellation)
        return g0 * (1.0 + beta**2 / 4.0 + beta**4 / 8.0)
    return g0 * 2.0 * (1.0 - math.sqrt(1.0 - beta**2)) / beta**2


def half_space_storage_first_order(distance: float, sphere_radius: float, viscosity: float,
                                   omega: float, reduced_modulus: float) -> float:
    """``G' = (27 sqrt(2) pi^3/16) eta^2 w^2 R^{7/2}/(E* D^{5/2})`` (N/m), valid for
    ``D >> D_c``."""
    return (HALF_SPACE_STORAGE_CONSTANT * viscosity**2 * omega**2 * sphere_radius**3.5
            / (reduced_modulus * distance**2.5))


def bonded_layer_first_order(thickness_ratio: float, poisson_ratio: float) -> float:
    """``beta1(T, nu) = (3/16) int_0^inf X(k T; nu) k^2 K1(k)^2 dk``, ``T = delta/sqrt(2 R D)``
    (``f* = 1 - i beta1 eps + O(eps^2)`` for a layer bonded to a rigid base; ``T = inf``: the
    half-space value 27 pi^2/1536). Adaptive quadrature, ~1e-12 relative."""
    from scipy.integrate import quad
    from scipy.special import k1

    T = float(thickness_ratio)
    if math.isinf(T):
        return HALF_SPACE_FIRST_ORDER
    if not T > 0.0:
        raise ValueError(f"thickness ratio T = {thickness_ratio!r} is invalid: must be > 0")
    nu = float(poisson_ratio)

    def f(k: float) -> float:
        if k <= 0.0:
            return 0.0
        return float(layered_kernel(k * T, nu)) * (k * k1(k)) ** 2

    # (k K1)^2 ~ (pi k/2) e^{-2k}: below 1e-24 of the integral beyond k = 30; X(k T) rises
    # on k ~ 1/T (a thick layer differs from the half-space by ~0.332/T, from k < 1/T)
    brk = sorted({0.0, 0.5, 2.0, 6.0, 15.0, 30.0}
                 | {f / T for f in (0.1, 1.0, 10.0, 100.0) if f / T < 0.5})
    total = 0.0
    for lo, hi in zip(brk[:-1], brk[1:], strict=True):
        val, _ = quad(f, lo, hi, epsabs=1e-16, epsrel=1e-13, limit=200)
        total += val
    return 3.0 / 16.0 * total


def bonded_layer_storage_first_order(distance: float, sphere_radius: float, viscosity: float,
                                     omega: float, reduced_modulus: float, thickness: float,
                                     poisson_ratio: float) -> float:
    """``G' = G''_0 beta1(T, nu) eps`` (N/m), ``T = delta/sqrt(2 R D)``, valid for small eps."""
    T = thickness / math.sqrt(2.0 * sphere_radius * distance)
    eps = compliance_parameter(distance, sphere_radius, viscosity, omega, reduced_modulus)
    return (viscous_loss(distance, sphere_radius, viscosity, omega)
            * bonded_layer_first_order(T, poisson_ratio) * eps)


def winkler_parameter(distance: float, sphere_radius: float, viscosity: float, omega: float,
                      thickness: float, oedometric_modulus: float) -> float:
    """``mu = 24 eta w R delta/(M D^2)`` of a thin compressible layer ``w = delta p/M``."""
    return 24.0 * viscosity * omega * sphere_radius * thickness / (oedometric_modulus
                                                                   * distance**2)


def winkler_storage_first_order(distance: float, sphere_radius: float, viscosity: float,
                                omega: float, thickness: float,
                                oedometric_modulus: float) -> float:
    """``G' = 6 pi eta^2 w^2 R^3 delta/(M D^3)`` (N/m), small ``mu``."""
    return (6.0 * math.pi * viscosity**2 * omega**2 * sphere_radius**3 * thickness
            / (oedometric_modulus * distance**3))


def winkler_response_small(mu: float) -> complex:
    """``f* = 1 - i mu/24 - mu^2/384`` (Winkler layer, to second order in ``mu``)."""
    return complex(1.0 - mu**2 / 384.0, -mu / 24.0)


def thin_incompressible_parameter(distance: float, viscosity: float, omega: float,
                                  thickness: float, shear_modulus: float) -> float:
    """``nu_I = 4 eta w delta^3/(G D^3)`` of a thin bonded incompressible layer."""
    return 4.0 * viscosity * omega * thickness**3 / (shear_modulus * distance**3)


def thin_incompressible_storage_first_order(distance: float, sphere_radius: float,
                                            viscosity: float, omega: float, thickness: float,
                                            shear_modulus: float) -> float:
    """``G' = (12 pi/5) eta^2 w^2 R^2 delta^3/(G D^4)`` (N/m), small ``nu_I``."""
    return (12.0 * math.pi / 5.0 * viscosity**2 * omega**2 * sphere_radius**2 * thickness**3
            / (shear_modulus * distance**4))


def thin_incompressible_response(nu_i: float) -> complex:
    """Exact ``f* = 2 int_0^inf t dt/((1 + t)^3 + i nu_I)`` of the thin incompressible layer
    (``w = -delta^3 lap p/(3G)`` on an infinite film); ``nu_I -> inf``: phase 60 deg."""
    from scipy.integrate import quad

    nu = float(nu_i)
    if not nu >= 0.0:
        raise ValueError(f"nu_I = {nu_i!r} is invalid: must be >= 0")

    # t = s/(1 - s) maps [0, inf) to [0, 1); dt = ds/(1 - s)^2
    def part(s: float, imag: bool) -> float:
        if s >= 1.0:
            return 0.0
        t = s / (1.0 - s)
        u3 = (1.0 + t) ** 3
        den = u3 * u3 + nu * nu
        val = (-nu if imag else u3) / den
        return 2.0 * t * val / (1.0 - s) ** 2

    re, _ = quad(part, 0.0, 1.0, args=(False,), epsabs=1e-14, epsrel=1e-12, limit=200)
    im, _ = quad(part, 0.0, 1.0, args=(True,), epsabs=1e-14, epsrel=1e-12, limit=200)
    return complex(re, im)


def complex_stiffness(f_star, distance, sphere_radius: float, viscosity: float, omega: float):
    """``G* = i G''_0 f*`` (N/m) from a normalised response ``f*`` (scalars or arrays)."""
    d = np.asarray(distance, dtype=float)
    g0 = 6.0 * math.pi * viscosity * sphere_radius**2 * omega / d
    return (1j * g0 * np.asarray(f_star))[()]
