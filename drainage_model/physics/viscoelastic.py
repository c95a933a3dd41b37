"""Linear viscoelastic coatings: the creep (Kelvin-chain) form the solver integrates.

Model. For a time-independent Poisson ratio the layer's response separates (the
correspondence principle: exact for constant nu, in particular for nu = 1/2):

.. math::  w(r, t) = K_1 \\int_{-\\infty}^t J(t - t')\\, \\partial_{t'} \\sigma(r, t')\\, dt',
           \\qquad K(E) = K_1 / E^*,

with ``K_1`` the elastic influence operator of unit reduced modulus (E* = 1 at the same nu,
the same layer thickness) and ``J(t)`` the *Young's* creep compliance (1/Pa; the reduced one is
``(1 - nu^2) J``). The Kelvin chain

.. math::  J(t) = J_0 + \\sum_k J_k (1 - e^{-t/\\lambda_k})

turns the convolution into one first-order equation per node and branch,

.. math::  w = K_1 (1 - \\nu^2) [J_0 \\sigma + \\sum_k J_k q_k],
           \\qquad \\lambda_k \\dot q_k + q_k = \\sigma ,

so with ``K_ref`` the elastic matrix of the scenario's ``youngs_modulus`` E_ref (the long-time
modulus: 1/J(inf)), ``w = K_ref [j_0 sigma + sum_k j_k q_k]`` with the dimensionless weights
``j = J E_ref`` (``j_0 + sum_k j_k = 1``: the long-time response is the elastic one of E_ref).
The solver (:mod:`drainage_model.solver.stepper`) carries the ``q_k`` as unknowns of the same
NDF/BDF system.

Rheologies (``coating.rheology``), in the parameters users know:

* ``"kelvin_voigt"``: ``E(t) = E + eta_s delta(t)``; creep ``J = (1 - e^{-t/tau})/E`` with the
  *retardation* time ``tau = eta_s/E``: ``J_0 = 0``, one branch (1/E, tau). The instantaneous
  response is rigid.
* ``"standard_linear_solid"`` (Zener): relaxation ``E(t) = E_inf + (E_0 - E_inf) e^{-t/tau_R}``
  (``youngs_modulus`` = E_inf, ``instantaneous_modulus`` = E_0, ``relaxation_time`` = tau_R);
  creep ``J_0 = 1/E_0``, one branch ``(1/E_inf - 1/E_0, lambda = tau_R E_0/E_inf)``: the
  retardation time is *longer* than the relaxation time by E_0/E_inf.
* ``"prony"``: relaxation ``E(t) = E_inf + sum_i E_i e^{-t/tau_i}``. Its operational modulus
  ``Ebar(s) = E_inf + sum_i E_i s tau_i/(1 + s tau_i)`` is the reciprocal of the operational
  compliance ``sbar J(s) = J_0 + sum_k J_k/(1 + s lambda_k)``, so ``lambda_k = -1/s_k`` at the
  zeros ``s_k`` of ``Ebar`` and ``J_k = lambda_k / Ebar'(s_k)`` (the residues); ``J_0 = 1/E_0``,
  ``E_0 = E_inf + sum E_i``. With ``x = -s``, ``Ebar`` decreases strictly between consecutive
  poles ``x = 1/tau_i`` from +inf to -inf (and from E_inf at x = 0), and from +inf to E_0 > 0
  beyond the last: exactly one zero in each of the m intervals, so ``tau_i < lambda_i <
  tau_{i+1}`` (interlacing) and each zero is found by Brent's method inside its bracket.
  ``J(inf) = J_0 + sum J_k = 1/E_inf`` is checked (to 1e-10).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .root_finding import brentq

__all__ = ["CreepSpectrum", "creep_spectrum", "prony_to_creep", "rheology_lines",
           "VISCOELASTIC_RHEOLOGIES"]

#: The rheologies with memory (``coating.rheology`` other than ``"elastic"``).
VISCOELASTIC_RHEOLOGIES = ("kelvin_voigt", "standard_linear_solid", "prony")


@dataclass(frozen=True)
class CreepSpectrum:
    """``J(t) = J_0 + sum_k J_k (1 - exp(-t/lambda_k))`` (Young's compliance, 1/Pa), with the
    relaxed modulus ``E_ref = 1/J(inf)`` (the coating's ``youngs_modulus``)."""

    instantaneous_compliance: float           # J_0 (1/Pa); 0 for Kelvin-Voigt
    compliances: tuple[float, ...]            # J_k (1/Pa)
    retardation_times: tuple[float, ...]      # lambda_k (s), increasing
    relaxed_modulus: float                    # E_ref (Pa)

    @property
    def weights(self) -> tuple[float, np.ndarray]:
        """``(j_0, j_k)``: the compliances relative to the relaxed one, ``J E_ref``
        (dimensionless; their sum is 1 to rounding)."""
        e = self.relaxed_modulus
        return self.instantaneous_compliance * e, np.array(self.compliances) * e

    def compliance(self, t) -> np.ndarray:
        """``J(t)`` (1/Pa) at the times ``t`` (s, >= 0)."""
        t = np.asarray(t, dtype=float)
        out = np.full(t.shape, self.instantaneous_compliance)
        for jk, lam in zip(self.compliances, self.retardation_times, strict=True):
            out = out + jk * -np.expm1(-t / lam)
        return out

    @property
    def long_time_compliance(self) -> float:
        """``J(inf) = J_0 + sum_k J_k`` (1/Pa)."""
        return self.instantaneous_compliance + math.fsum(self.compliances)


def _ebar(x: float, e_inf: float, moduli: np.ndarray, taus: np.ndarray) -> float:
    """``Ebar(s = -x) = E_inf - sum E_i x tau_i/(1 - x tau_i)``."""
    xt = x * taus
    return e_inf - float(np.sum(moduli * xt / (1.0 - xt)))


def prony_to_creep(e_inf: float, moduli, taus) -> tuple[float, tuple[float, ...],
                                                       tuple[float, ...]]:
    """Relaxation Prony series ``E(t) = E_inf + sum E_i exp(-t/tau_i)`` (``tau_i`` strictly
    increasing, all positive) -> creep Kelvin chain ``(J_0, J_k, lambda_k)`` (module doc)."""
    moduli = np.asarray(moduli, dtype=float)
    taus = np.asarray(taus, dtype=float)
    m = taus.size
    e0 = e_inf + math.fsum(moduli)
    j0 = 1.0 / e0
    if m == 1:  # the standard linear solid, closed form
        lam = float(taus[0]) * e0 / e_inf
        return j0, (1.0 / e_inf - 1.0 / e0,), (lam,)
    poles = np.sort(1.0 / taus)  # x = 1/tau_m < ... < 1/tau_1
    edges = np.concatenate(([0.0], poles))
    lams, comps = [], []
    for k in range(m):
        lo, hi = float(edges[k]), float(edges[k + 1])
        # Ebar decreases from E_inf (x = 0) or +inf (right of a pole) to -inf at hi
        a = lo if k == 0 else lo + max(1e-14 * lo, 1e-300)
        b = hi - 1e-14 * hi
        f = lambda x: _ebar(x, e_inf, moduli, taus)  # noqa: E731
        fa, fb = f(a), f(b)
        eps = 1e-14
        while not (fa > 0.0 > fb):  # the zero sits closer to a pole than the nudge
            eps *= 1e-1
            if eps < 1e-300 or (fa <= 0.0 and k == 0):
                raise ValueError("Prony series: cannot bracket a zero of the operational "
                                 f"modulus between x = {lo!r} and {hi!r}")
            if fa <= 0.0:
                a = lo + eps * lo
                fa = f(a)
            if fb >= 0.0:
                b = hi - eps * hi
                fb = f(b)
        x = brentq(f, a, b, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=400)
        lam = 1.0 / x
        # residue: J_k = lambda_k / Ebar'(s_k), Ebar'(s) = sum E_i tau_i/(1 + s tau_i)^2
        deriv = float(np.sum(moduli * taus / (1.0 - x * taus) ** 2))
        lams.append(lam)
        comps.append(lam / deriv)
    order = np.argsort(lams)
    lams = [lams[i] for i in order]
    comps = [comps[i] for i in order]
    total = j0 + math.fsum(comps)
    if abs(total * e_inf - 1.0) > 1e-10:
        raise ValueError(f"Prony series: the creep form misses J(inf) = 1/E_inf by "
                         f"{total * e_inf - 1.0:.3g} (relative)")
    return j0, tuple(comps), tuple(lams)


def creep_spectrum(coating) -> CreepSpectrum | None:
    """The Kelvin chain of ``coating`` (a validated
    :class:`~drainage_model.scenario.parameters.Coating`), or ``None`` for an elastic or rigid
    coating (no memory)."""
    rheology = getattr(coating, "rheology", "elastic")
    if coating.model == "rigid" or rheology == "elastic":
        return None
    e = float(coating.youngs_modulus)
    if rheology == "kelvin_voigt":
        return CreepSpectrum(0.0, (1.0 / e,), (float(coating.effective_retardation_time),), e)
    if rheology == "standard_linear_solid":
        j0, jk, lam = prony_to_creep(e, [coating.instantaneous_modulus - e],
                                     [coating.relaxation_time])
        return CreepSpectrum(j0, jk, lam, e)
    if rheology == "prony":
        moduli = [t[0] for t in coating.prony_terms]
        taus = [t[1] for t in coating.prony_terms]
        j0, jk, lam = prony_to_creep(e, moduli, taus)
        return CreepSpectrum(j0, jk, lam, e)
    raise ValueError(f"coating.rheology = {rheology!r} is unknown")


def _g(x: float, unit: str = "") -> str:
    text = f"{x:.6g}"
    return f"{text} {unit}" if unit else text


def rheology_lines(coating) -> list[str]:
    """Text lines for ``drainage show``: the relaxation form as given and the creep
    (Kelvin-chain) form the solver integrates, with ``J(inf) E_inf`` as the check; ``[]`` for
    an elastic or rigid coating."""
    spec = creep_spectrum(coating)
    if spec is None:
        return []
    rheology = coating.rheology
    e = coating.youngs_modulus
    nu = coating.poisson_ratio
    lines = [f"rheology: {rheology} (Poisson ratio {nu:g} taken time-independent; "
             "reduced moduli E* = E/(1 - nu^2))"]
    if rheology == "kelvin_voigt":
        eta = e * coating.effective_retardation_time
        lines.append(f"  relaxation: E(t) = E + eta_s delta(t), E = {_g(e, 'Pa')}, "
                     f"eta_s = {_g(eta, 'Pa*s')}")
    else:
        terms = ([(coating.instantaneous_modulus - e, coating.relaxation_time)]
                 if rheology == "standard_linear_solid" else list(coating.prony_terms))
        e0 = e + math.fsum(t[0] for t in terms)
        lines.append(f"  relaxation: E(t) = E_inf + sum E_i exp(-t/tau_i), E_inf = "
                     f"{_g(e, 'Pa')}, E_0 = E(0) = {_g(e0, 'Pa')}")
        for i, (ei, ti) in enumerate(terms, 1):
            lines.append(f"    term {i}: E_{i} = {_g(ei, 'Pa')}, relaxation time tau_{i} = "
                         f"{_g(ti, 's')}")
    lines.append(f"  creep: J(t) = J_0 + sum J_k (1 - exp(-t/lambda_k)), J_0 = "
                 f"{_g(spec.instantaneous_compliance, '1/Pa')}"
                 + (" (instantaneously rigid)" if spec.instantaneous_compliance == 0 else ""))
    for k, (jk, lam) in enumerate(zip(spec.compliances, spec.retardation_times,
                                      strict=True), 1):
        lines.append(f"    branch {k}: J_{k} = {_g(jk, '1/Pa')}, retardation time lambda_{k} = "
                     f"{_g(lam, 's')}")
    lines.append(f"  check: J(inf) E_inf = {spec.long_time_compliance * e:.15g}")
    return lines
