"""Disjoining pressures (physics/surface_forces.py) against closed forms and the literature.

Tolerance tiers: identities between two closed forms of one function, 1e-12 relative (a few
ulps of rounding, amplified at most ~100x by cancellation); energies against adaptive quadrature
of Pi (QUADPACK at epsrel 1e-12), 1e-8 relative; analytic derivatives against central
differences with step 1e-5 h (truncation (1e-5)^2 ~ 1e-10, rounding eps/1e-5 ~ 2e-11 of the
scale |Pi|/h), 1e-7 of that scale; quoted literature numbers to the digits quoted (half a unit
of their last digit).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from drainage_model.physics.surface_forces import (
    BOLTZMANN,
    ELEMENTARY_CHARGE,
    VACUUM_PERMITTIVITY,
    DisjoiningPressure,
    debye_length_of,
    disjoining_pressure_for,
)
from drainage_model.scenario.parameters import Scenario, SurfaceForces

R = 19.1e-3            # sphere radius of the paper (m)
A = 4e-19              # the paper's Hamaker constant (J)
KT = BOLTZMANN * 298.15
EPS = 78.4 * VACUUM_PERMITTIVITY
NM = 1e-9

#: The laws tested below, each on its own and in combination.
MODELS = {
    "vdw": SurfaceForces(hamaker_constant=A),
    "vdw_repulsive": SurfaceForces(hamaker_constant=-3e-20),
    "retarded": SurfaceForces(hamaker_constant=A, retardation_length=100 * NM),
    "9-3": SurfaceForces(hamaker_constant=A, equilibrium_gap=0.3 * NM),
    "9-3_retarded": SurfaceForces(hamaker_constant=A, equilibrium_gap=0.3 * NM,
                                  retardation_length=100 * NM),
    "superposition": SurfaceForces(salt_concentration=1.0, surface_potentials=(-0.05, -0.05)),
    "superposition_dissimilar": SurfaceForces(salt_concentration=10.0,
                                              surface_potentials=(-0.08, 0.03), valence=2),
    "constant_potential": SurfaceForces(salt_concentration=1.0,
                                        surface_potentials=(-0.05, -0.02),
                                        double_layer="constant_potential"),
    "constant_potential_symmetric": SurfaceForces(debye_length=5 * NM,
                                                  surface_potentials=(0.03, 0.03),
                                                  double_layer="constant_potential"),
    "constant_charge": SurfaceForces(salt_concentration=1.0, surface_potentials=(-0.05, -0.02),
                                     double_layer="constant_charge"),
    "constant_charge_opposite": SurfaceForces(salt_concentration=1.0,
                                              surface_potentials=(-0.05, 0.04),
                                              double_layer="constant_charge"),
    "dlvo": SurfaceForces(hamaker_constant=A, equilibrium_gap=0.3 * NM,
                          retardation_length=100 * NM, salt_concentration=1.0,
                          surface_potentials=(-0.05, -0.05), double_layer="constant_charge"),
}
GAPS = np.array([0.35, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 150.0]) * NM


def _agrees_to_quoted_digits(value: float, quoted: str) -> bool:
    """``value`` rounds to the quoted number: within half a unit of its last digit."""
    mantissa = quoted.lower().split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent = int(quoted.lower().split("e")[1]) if "e" in quoted.lower() else 0
    return abs(value - float(quoted)) <= 0.5 * 10.0 ** (exponent - decimals) * (1 + 1e-12)


# ------------------------------------------------------------------------------ constants
@pytest.mark.parametrize("c_mM, expected_nm", [(0.1, "30.40"), (1.0, "9.614"), (10.0, "3.040"),
                                               (100.0, "0.9614")])
def test_debye_length_of_a_1_1_salt_in_water(c_mM, expected_nm):
    """1:1 in water at 25 degC: 1/kappa = 0.304 nm/sqrt(c/M); 4 digits (Israelachvili 2011,
    ch. 14)."""
    debye = debye_length_of(c_mM, 1, 298.15, 78.4)   # mol/m^3 = mM
    assert _agrees_to_quoted_digits(debye / NM, expected_nm)
    assert debye * math.sqrt(c_mM / 1000.0) / NM == pytest.approx(0.304, abs=5e-4)


def test_debye_length_scales_with_valence_and_temperature():
    base = debye_length_of(1.0, 1, 298.15, 78.4)
    assert debye_length_of(1.0, 2, 298.15, 78.4) == pytest.approx(base / 2, rel=1e-14)
    assert debye_length_of(4.0, 1, 298.15, 78.4) == pytest.approx(base / 2, rel=1e-14)
    assert debye_length_of(1.0, 1, 2 * 298.15, 2 * 78.4) == pytest.approx(2 * base, rel=1e-14)
    for bad in ((0.0, 1, 298.15, 78.4), (1.0, 1, -1.0, 78.4), (1.0, 1, 298.15, math.nan)):
        with pytest.raises(ValueError, match="must be finite and > 0"):
            debye_length_of(*bad)


def test_double_layer_constant_z_over_gamma_squared():
    """Z/gamma^2 = 64 pi eps eps0 (kT/e)^2 = 9.21e-11 J/m in water at 25 degC, and the
    Derjaguin force of the superposition law is kappa R Z exp(-kappa D)."""
    z_per_gamma2 = 64 * math.pi * EPS * (KT / ELEMENTARY_CHARGE) ** 2
    assert _agrees_to_quoted_digits(z_per_gamma2, "9.21e-11")
    forces = MODELS["superposition"]
    d = DisjoiningPressure(forces)
    kappa = 1.0 / d.debye_length
    gamma = math.tanh(ELEMENTARY_CHARGE * -0.05 / (4 * KT))
    for D in GAPS:
        F = 2 * math.pi * R * d.energy(D)
        assert F == pytest.approx(kappa * R * z_per_gamma2 * gamma**2 * math.exp(-kappa * D),
                                  rel=1e-12)


# ------------------------------------------------------------------------- van der Waals
def test_non_retarded_van_der_waals_and_derjaguin_force():
    d = DisjoiningPressure(MODELS["vdw"])
    Pi, dPi = d(GAPS)
    np.testing.assert_allclose(Pi, -A / (6 * math.pi * GAPS**3), rtol=1e-14)
    np.testing.assert_allclose(dPi, A / (2 * math.pi * GAPS**4), rtol=1e-14)
    np.testing.assert_allclose(d.energy(GAPS), -A / (12 * math.pi * GAPS**2), rtol=1e-14)
    # the paper: A = 4e-19 J, D = 20 nm, R = 19.1 mm: |F| = 3.18 uN ("cannot exceed 3 uN")
    F = 2 * math.pi * R * d.energy(20 * NM)
    assert F == pytest.approx(-A * R / (6 * (20 * NM) ** 2), rel=1e-14)
    assert _agrees_to_quoted_digits(F, "-3.18e-6")
    assert d.adhesion_energy is None and d.debye_length is None


def test_negative_hamaker_constant_is_repulsive():
    d = DisjoiningPressure(MODELS["vdw_repulsive"])
    Pi, dPi = d(GAPS)
    assert np.all(Pi > 0) and np.all(dPi < 0) and np.all(d.energy(GAPS) > 0)
    assert "repulsive (negative Hamaker constant)" in d.summary()[0]


@pytest.mark.parametrize("z0_nm, adhesion, pi_min", [(0.3, "0.0884", "-3.03e8"),
                                                     (1.0, "0.00796", "-8.17e6")])
def test_9_3_law_numbers(z0_nm, adhesion, pi_min):
    """Adhesion energy A/(16 pi z0^2), Pi_min = -A/(9 sqrt 3 pi z0^3) at 3^(1/6) z0, Pi(z0) = 0,
    stiffness dPi/dh(z0) = -A/(pi z0^4), W(z0) = -adhesion (Dupré work of adhesion; DMT
    pull-off 2 pi R adhesion), F = -(AR/6D^2)[1 - (z0/D)^6/4]."""
    z0 = z0_nm * NM
    d = DisjoiningPressure(SurfaceForces(hamaker_constant=A, equilibrium_gap=z0))
    assert d.adhesion_energy == pytest.approx(A / (16 * math.pi * z0**2), rel=1e-15)
    assert _agrees_to_quoted_digits(d.adhesion_energy, adhesion)
    h_min = 3 ** (1 / 6) * z0
    Pi, dPi = d(np.array([h_min]))
    assert Pi[0] == pytest.approx(-A / (9 * math.sqrt(3) * math.pi * z0**3), rel=1e-13)
    assert _agrees_to_quoted_digits(Pi[0], pi_min)
    scale = A / (6 * math.pi * z0**3)  # each of the two terms of Pi at z0
    assert abs(dPi[0]) < 1e-12 * scale / z0  # the minimum
    Pi0, dPi0 = d(np.array([z0]))
    assert abs(Pi0[0]) < 1e-14 * scale
    assert dPi0[0] == pytest.approx(-A / (math.pi * z0**4), rel=1e-13)
    assert d.energy(z0) == pytest.approx(-d.adhesion_energy, rel=1e-14)
    # DMT pull-off: F(z0) = 2 pi R W(z0) = -2 pi R adhesion
    assert 2 * math.pi * R * d.energy(z0) == pytest.approx(-2 * math.pi * R * d.adhesion_energy,
                                                           rel=1e-14)
    D = np.array([1.0, 1.5, 3.0, 10.0]) * z0
    np.testing.assert_allclose(2 * math.pi * R * d.energy(D),
                               -(A * R / (6 * D**2)) * (1 - (z0 / D) ** 6 / 4), rtol=1e-13)


@pytest.mark.parametrize("D_nm, factor", [(5, "0.59"), (20, "0.26"), (50, "0.125"),
                                          (150, "0.045")])
def test_gregory_retardation_factor(D_nm, factor):
    """Gregory (1981): V_ret/V = 1/(1 + 14 D/lambda) for the sphere-plate energy V(D) =
    2 pi R int_D^inf W (Derjaguin), here from quadrature of our W; lambda = 100 nm."""
    D = D_nm * NM
    d = DisjoiningPressure(MODELS["retarded"])
    V, _ = quad(lambda x: float(d.energy(x * D)[()]) * D, 1.0, np.inf, epsabs=0.0,
                epsrel=1e-12, limit=200)
    ratio = 2 * math.pi * R * V / (-A * R / (6 * D))
    assert ratio == pytest.approx(1.0 / (1.0 + 14 * D / (100 * NM)), rel=1e-9)
    assert _agrees_to_quoted_digits(ratio, factor)


def test_retarded_forms_agree_and_limits():
    d = DisjoiningPressure(MODELS["retarded"])
    b = 14 / (100 * NM)
    Pi, dPi = d(GAPS)
    np.testing.assert_allclose(Pi, -(A / (6 * math.pi)) * (GAPS**-3 - b**3 / (1 + b * GAPS)**3),
                               rtol=1e-11)
    np.testing.assert_allclose(dPi, (A / (2 * math.pi)) * (GAPS**-4 - b**4 / (1 + b * GAPS)**4),
                               rtol=1e-11)
    # the sphere force is Gregory's F = -(AR/6)(1 + 2bD)/(D^2 (1 + bD)^2)
    np.testing.assert_allclose(2 * math.pi * R * d.energy(GAPS),
                               -(A * R / 6) * (1 + 2 * b * GAPS)
                               / (GAPS**2 * (1 + b * GAPS) ** 2), rtol=1e-13)
    # far out the retarded h^-4 law, -A/(2 pi b h^4)
    far = np.array([1e-4])
    assert d(far)[0][0] == pytest.approx(-A / (2 * math.pi * b * far[0]**4), rel=3 / (b * far[0]))
    # lambda -> inf: the non-retarded law
    slow = DisjoiningPressure(SurfaceForces(hamaker_constant=A, retardation_length=1e6))
    np.testing.assert_allclose(slow(GAPS)[0], -A / (6 * math.pi * GAPS**3), rtol=1e-9)


def test_retarded_9_3_adhesion_is_the_well_depth():
    d = DisjoiningPressure(MODELS["9-3_retarded"])
    z0 = 0.3 * NM
    h_eq = brentq(lambda h: float(d(np.array([h]))[0][0]), 0.9 * z0, 1.2 * z0, xtol=1e-25,
                  rtol=1e-15)
    x = 14 * z0 / (100 * NM)
    # (z0/h)^6 = 1 - (x/(1 + x))^3: h_eq = z0 (1 + y/6 + O(y^2)), y = (x/(1 + x))^3 = 6.5e-5
    assert h_eq / z0 - 1 == pytest.approx((x / (1 + x)) ** 3 / 6, rel=1e-3)
    assert d.adhesion_energy == pytest.approx(-float(d.energy(h_eq)), rel=1e-12)
    # retardation weakens the attraction: a smaller well than A/(16 pi z0^2)
    assert 0.99 < d.adhesion_energy / (A / (16 * math.pi * z0**2)) < 1.0


# ---------------------------------------------------------------------------- double layer
def test_double_layer_forces_on_the_papers_sphere():
    """R = 19.1 mm, 1 mM 1:1, psi = -50 mV on both: F = 2 pi R W(D) = 2.2177e-5 N at 5 nm and
    4.66e-6 N at 20 nm (superposition)."""
    d = DisjoiningPressure(MODELS["superposition"])
    F5, F20 = 2 * math.pi * R * d.energy(np.array([5 * NM, 20 * NM]))
    assert _agrees_to_quoted_digits(F5, "2.2177e-5")
    assert _agrees_to_quoted_digits(F20, "4.66e-6")


def test_a_given_debye_length_is_the_same_as_its_salt():
    salt = DisjoiningPressure(MODELS["superposition"])
    given = DisjoiningPressure(SurfaceForces(debye_length=salt.debye_length,
                                             surface_potentials=(-0.05, -0.05)))
    np.testing.assert_allclose(given(GAPS)[0], salt(GAPS)[0], rtol=1e-13)


@pytest.mark.parametrize("psi1, psi2", [(-0.05, -0.02), (0.03, 0.03), (-0.05, 0.04),
                                        (0.0, 0.02)])
def test_hhf_closed_forms(psi1, psi2):
    """The cancellation-free forms equal the Hogg-Healy-Fuerstenau cosh/sinh forms (brief),
    at moderate kappa h where those are accurate."""
    debye = 5 * NM
    kappa = 1 / debye
    h = np.linspace(0.1, 6.0, 25) * debye
    x = kappa * h
    P, S = psi1 * psi2, psi1**2 + psi2**2
    for model, sign in (("constant_potential", -1), ("constant_charge", 1)):
        d = DisjoiningPressure(SurfaceForces(debye_length=debye, surface_potentials=(psi1, psi2),
                                             double_layer=model))
        expected = EPS * kappa**2 * (2 * P * np.cosh(x) + sign * S) / (2 * np.sinh(x) ** 2)
        scale = EPS * kappa**2 * S / (2 * np.sinh(x) ** 2)
        assert np.all(np.abs(d(h)[0] - expected) <= 1e-12 * scale)
        W = EPS * kappa / 2 * (2 * P / np.sinh(x) + sign * S * (1 / np.tanh(x) - 1))
        assert np.all(np.abs(d.energy(h) - W) <= 1e-12 * EPS * kappa * S / np.sinh(x))


def test_hhf_symmetric_reductions_and_limits():
    psi, debye = -0.05, 9.614 * NM
    kappa = 1 / debye
    h = np.array([0.01, 0.1, 1.0, 3.0, 10.0]) * debye
    x = kappa * h
    cp = DisjoiningPressure(SurfaceForces(debye_length=debye, surface_potentials=(psi, psi),
                                          double_layer="constant_potential"))
    cc = DisjoiningPressure(SurfaceForces(debye_length=debye, surface_potentials=(psi, psi),
                                          double_layer="constant_charge"))
    np.testing.assert_allclose(cp(h)[0], EPS * kappa**2 * psi**2 / (1 + np.cosh(x)), rtol=1e-13)
    np.testing.assert_allclose(cc(h)[0], EPS * kappa**2 * psi**2 / np.expm1(x) ** 2 * 2
                               * np.exp(x), rtol=1e-13)  # = eps kappa^2 psi^2/(cosh x - 1)
    # W = eps kappa psi^2 (1 - tanh(x/2)) and eps kappa psi^2 (coth(x/2) - 1), written as
    # 2/(1 + e^x) and 2/(e^x - 1) (no cancellation in the reference at large x)
    np.testing.assert_allclose(cp.energy(h), EPS * kappa * psi**2 * 2 / (1 + np.exp(x)),
                               rtol=1e-13)
    np.testing.assert_allclose(cc.energy(h), EPS * kappa * psi**2 * 2 / np.expm1(x),
                               rtol=1e-13)
    # far apart both are Debye-Hückel, 2 eps kappa^2 psi1 psi2 exp(-kappa h)
    far = np.array([30.0]) * debye
    for d in (cp, cc):
        assert d(far)[0][0] == pytest.approx(2 * EPS * kappa**2 * psi**2 * math.exp(-30),
                                             rel=1e-11)
    # weak potentials: the superposition law is Debye-Hückel too (tanh x ~ x, rel. x^2 ~ 1e-6)
    weak = 1e-4
    sup = DisjoiningPressure(SurfaceForces(debye_length=debye, surface_potentials=(weak, weak)))
    dh = DisjoiningPressure(SurfaceForces(debye_length=debye, surface_potentials=(weak, weak),
                                          double_layer="constant_potential"))
    np.testing.assert_allclose(sup(far)[0], dh(far)[0], rtol=1e-5)


def test_double_layer_signs():
    h = np.geomspace(0.05, 10.0, 40) * 9.614 * NM
    cp = DisjoiningPressure(MODELS["constant_potential"])
    cc = DisjoiningPressure(MODELS["constant_charge"])
    # like charges repel far out; dissimilar constant potentials attract at short range (HHF)
    assert cp(h[-1:])[0][0] > 0 and cp(h[:1])[0][0] < 0
    assert np.all(cc(h)[0] > 0) and np.all(cc(h)[0] > cp(h)[0])
    opposite = DisjoiningPressure(SurfaceForces(salt_concentration=1.0,
                                                surface_potentials=(-0.05, 0.04)))
    assert np.all(opposite(h)[0] < 0)  # opposite charges attract (superposition)


# ------------------------------------------------------------------ energies, derivatives
@pytest.mark.parametrize("name", list(MODELS))
def test_energy_is_the_integral_of_pi(name):
    d = DisjoiningPressure(MODELS[name])
    for h in GAPS:
        def pi_of(x, h=h):
            return float(d(np.array([x * h]))[0][0]) * h
        integral, _ = quad(pi_of, 1.0, np.inf, epsabs=0.0, epsrel=1e-12, limit=400)
        size, _ = quad(lambda x: abs(pi_of(x)), 1.0, np.inf, epsabs=0.0, epsrel=1e-12,
                       limit=400)
        assert abs(float(d.energy(h)) - integral) <= 1e-8 * size, (name, h)


@pytest.mark.parametrize("name", list(MODELS))
def test_derivative_is_exact(name):
    d = DisjoiningPressure(MODELS[name])
    delta = 1e-5 * GAPS
    Pi, dPi = d(GAPS)
    fd = (d(GAPS + delta)[0] - d(GAPS - delta)[0]) / (2 * delta)
    kappa = 1 / d.debye_length if d.debye_length else 0.0
    scale = np.abs(dPi) + np.abs(Pi) / GAPS + kappa * np.abs(Pi)
    assert np.all(np.abs(fd - dPi) <= 1e-7 * scale), name


# ---------------------------------------------------------------------------------- API
def test_shapes_and_inactive_forces():
    d = DisjoiningPressure(MODELS["dlvo"])
    h = np.full((3, 4), 5 * NM)
    Pi, dPi = d(h)
    assert Pi.shape == dPi.shape == d.energy(h).shape == (3, 4)
    assert np.asarray(d(5 * NM)[0]).shape == ()
    # nothing on: zeros (disjoining_pressure_for gives None)
    none = DisjoiningPressure(SurfaceForces(debye_length=5 * NM))
    assert np.all(none(GAPS)[0] == 0) and np.all(none.energy(GAPS) == 0)
    assert none.summary() == [] and none.debye_length == 5 * NM
    with pytest.raises(TypeError, match="SurfaceForces"):
        DisjoiningPressure(Scenario())


def test_disjoining_pressure_for_scenarios():
    assert disjoining_pressure_for(Scenario()) is None
    assert disjoining_pressure_for(object()) is None
    s = Scenario(surface_forces=MODELS["9-3"])
    d = disjoining_pressure_for(s)
    assert isinstance(d, DisjoiningPressure) and d.forces == MODELS["9-3"]
    assert d == DisjoiningPressure(MODELS["9-3"])


def test_summary_texts():
    assert DisjoiningPressure(MODELS["9-3"]).summary() == [
        "van der Waals: A = 4e-19 J (attractive), 9-3 regularisation z0 = 0.3 nm, "
        "adhesion energy 88.4 mJ/m²"]
    lines = DisjoiningPressure(MODELS["dlvo"]).summary()
    assert lines[0].startswith("van der Waals: A = 4e-19 J (attractive), retarded (Gregory "
                               "1981) with λ = 100 nm, 9-3 regularisation z0 = 0.3 nm")
    assert lines[1] == ("double layer (constant charge, linear Poisson-Boltzmann): "
                        "ψ1 = -50 mV, ψ2 = -50 mV, Debye length 9.614 nm (1 mM 1:1 salt, "
                        "298.15 K, ε_r = 78.4)")
    given = DisjoiningPressure(SurfaceForces(debye_length=30 * NM, surface_potentials=(0.02, 0.01),
                                             valence=2))
    assert given.summary() == ["double layer (superposition, weak overlap): ψ1 = 20 mV, "
                               "ψ2 = 10 mV, Debye length 30 nm (given; 298.15 K, ε_r = 78.4)"]
    assert "2 M 2:2 salt" in DisjoiningPressure(SurfaceForces(
        salt_concentration=2000.0, valence=2, surface_potentials=(0.01, 0.01))).summary()[0]
