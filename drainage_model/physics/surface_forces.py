"""Surface forces across the film: the disjoining pressure ``Pi(h)`` and its energy ``W(h)``.

Conventions
-----------
``h`` is the true gap (m), the separation of the two surfaces; it is *not* ``h + h_s``: the
shifted no-slip plane is hydrodynamic only. ``Pi(h)`` (Pa) is the force per unit area between
two parallel half-spaces, ``> 0`` repulsive (it pushes the surfaces apart); the total normal
stress on the coating is ``p + Pi``. ``W(h) = int_h^inf Pi(h') dh'`` (J/m^2) is the interaction
free energy per unit area, ``W(inf) = 0``, ``Pi = -dW/dh`` (``W < 0``: attraction). For a
sphere of radius ``R >> h`` on a flat, Derjaguin's approximation (Derjaguin, Kolloid-Z. 69, 155
(1934)) gives the force ``F(D) = 2 pi R W(D)`` (> 0 repulsive) at the closest gap ``D``, and the
sphere-plate energy ``V(D) = 2 pi R int_D^inf W``.

van der Waals (Israelachvili, *Intermolecular and Surface Forces*, 3rd ed., Academic Press
2011, ch. 13; Hamaker constant ``A > 0`` attractive, ``A < 0`` repulsive):

.. math::  \\Pi = -\\frac{A}{6\\pi h^3}, \\qquad W = -\\frac{A}{12\\pi h^2}.

*Retarded* (``retardation_length`` ``lambda``, ``b = 14/lambda``): Gregory's sphere-plate
energy (J. Gregory, J. Colloid Interface Sci. 83, 138 (1981), doi:10.1016/0021-9797(81)90018-7)
``V = -(A R/6 D)/(1 + b D)`` gives through Derjaguin (``W = F/(2 pi R)``, ``F = -dV/dD``,
``Pi = -dW/dh``), with ``x = b h``,

.. math::  W = -\\frac{A}{12\\pi}\\,\\frac{1 + 2x}{h^2 (1 + x)^2}, \\qquad
           \\Pi = -\\frac{A}{6\\pi}\\,\\frac{1 + 3x + 3x^2}{h^3 (1 + x)^3}
                = -\\frac{A}{6\\pi}\\left[\\frac{1}{h^3} - \\frac{b^3}{(1 + b h)^3}\\right],

the non-retarded law for ``x -> 0`` and ``Pi ~ -A/(2 pi b h^4)`` far out (the retarded
``h^-4``). The ratio ``V_ret/V = 1/(1 + 14 D/lambda)`` is 0.59, 0.26, 0.125, 0.045 at 5, 20, 50,
150 nm for ``lambda = 100 nm``.

*9-3 repulsive core* (``equilibrium_gap`` ``z0``; the Lennard-Jones 12-6 pair potential summed
over two half-spaces): the Born repulsion ``A z0^6/(6 pi h^9)`` is added,

.. math::  \\Pi = \\frac{A}{6\\pi h^3}\\left[\\left(\\frac{z_0}{h}\\right)^6 - 1\\right], \\qquad
           W = -\\frac{A}{12\\pi h^2}\\left[1 - \\frac{1}{4}\\left(\\frac{z_0}{h}\\right)^6
               \\right],

``Pi(z0) = 0``, most negative ``Pi = -A/(9 sqrt(3) pi z0^3)`` at ``h = 3^(1/6) z0``, stiffness
``dPi/dh(z0) = -A/(pi z0^4)``. The work of adhesion per unit area (Dupré; ``2 gamma`` for
identical surfaces) is ``Delta_gamma = -W(z0) = A/(16 pi z0^2)`` -- note ``W(z0) = -Delta_gamma``,
not ``-2 Delta_gamma`` -- and the DMT pull-off force is ``2 pi R Delta_gamma = -F(z0)``. With
both retardation and ``z0`` the core stays non-retarded (it is short-ranged) and is added to the
retarded attraction, ``Pi = -(A/6 pi)[h^-3 - b^3/(1 + b h)^3] + A z0^6/(6 pi h^9)``; its zero
``h_eq`` is then slightly above ``z0`` (by ``y z0/6``, ``y = (b z0/(1 + b z0))^3``: 1e-5
relative for 0.3 nm and 100 nm), and :attr:`DisjoiningPressure.adhesion_energy` is
``-W_vdW(h_eq)``. The core is refused for ``A < 0`` (by
:class:`~drainage_model.scenario.parameters.SurfaceForces`).

Electrical double layer, symmetric ``z:z`` salt of bulk number density ``n`` per ion species
(``n = N_A c``, ``c`` in mol/m^3), Debye length ``1/kappa``,
``kappa^2 = 2 n z^2 e^2/(eps_r eps_0 k T)`` (1:1 in water, ``eps_r = 78.4``, 25 degC:
``1/kappa = 0.304 nm/sqrt(c/M)``), surface potentials ``psi_1, psi_2``, ``eps = eps_r eps_0``,
``t = exp(-kappa h)``:

* ``"superposition"`` (weak overlap, any potentials; Israelachvili 2011, eq. 14.36; Russel,
  Saville & Schowalter, *Colloidal Dispersions*, CUP 1989, ch. 4):
  ``Pi = 64 n k T gamma_1 gamma_2 exp(-kappa h)``, ``gamma_i = tanh(z e psi_i/(4 k T))``,
  ``W = Pi/kappa``; sphere-plate force ``F = kappa R Z exp(-kappa D)`` with
  ``Z = 64 pi eps (kT/ze)^2 gamma_1 gamma_2``.
* ``"constant_potential"`` (linearised Poisson-Boltzmann, dissimilar potentials: Hogg, Healy &
  Fuerstenau, Trans. Faraday Soc. 62, 1638 (1966), doi:10.1039/TF9666201638):

  .. math::  \\Pi = \\frac{\\varepsilon\\kappa^2\\,[2\\psi_1\\psi_2\\cosh\\kappa h - \\psi_1^2
             - \\psi_2^2]}{2\\sinh^2\\kappa h}, \\qquad
             W = \\frac{\\varepsilon\\kappa}{2}\\left[2\\psi_1\\psi_2\\,\\mathrm{csch}\\,\\kappa h
             - (\\psi_1^2 + \\psi_2^2)(\\coth\\kappa h - 1)\\right];

  identical plates: ``Pi = eps kappa^2 psi^2/(1 + cosh kappa h)``, ``W = eps kappa psi^2
  (1 - tanh(kappa h/2))``; far out ``Pi -> 2 eps kappa^2 psi_1 psi_2 exp(-kappa h)`` (Debye-
  Hückel), the weak-potential limit of the superposition law.
* ``"constant_charge"`` (linearised Poisson-Boltzmann, each surface keeping the charge
  ``sigma_i = eps kappa psi_i`` it has when isolated; ``psi_i`` are those isolated-surface
  potentials; Wiese & Healy, Trans. Faraday Soc. 66, 490 (1970); Usui, J. Colloid Interface
  Sci. 44, 107 (1973)):

  .. math::  \\Pi = \\frac{\\varepsilon\\kappa^2\\,[2\\psi_1\\psi_2\\cosh\\kappa h + \\psi_1^2
             + \\psi_2^2]}{2\\sinh^2\\kappa h}, \\qquad
             W = \\frac{\\varepsilon\\kappa}{2}\\left[2\\psi_1\\psi_2\\,\\mathrm{csch}\\,\\kappa h
             + (\\psi_1^2 + \\psi_2^2)(\\coth\\kappa h - 1)\\right];

  identical plates: ``Pi = eps kappa^2 psi^2/(cosh kappa h - 1)``.

Both linear laws are evaluated in the cancellation-free forms (``u = 1 - t``, ``s = 1 - t^2``,
``Delta = psi_1 - psi_2``, ``Sigma = psi_1 + psi_2``)
``Pi_cp = 2 eps kappa^2 [psi_1 psi_2 t/(1 + t)^2 - Delta^2 t^2/s^2]``,
``Pi_cc = 2 eps kappa^2 [psi_1 psi_2 t/(1 + t)^2 + Sigma^2 t^2/s^2]``,
``W_cp = eps kappa [2 psi_1 psi_2 t/(1 + t) - Delta^2 t^2/s]``,
``W_cc = eps kappa [2 psi_1 psi_2 t/(1 + t) + Sigma^2 t^2/s]`` (the same functions, rewritten
with ``cosh = (1 + t^2)/2t``, ``sinh = s/2t``). Derivatives ``dPi/dh`` are analytic. Linear
Poisson-Boltzmann is exact for ``|z e psi| << kT`` (25.7 mV at 25 degC for ``z = 1``) and an
approximation above.

All laws are singular or meaningless at ``h <= 0``: evaluate them at positive gaps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..scenario.parameters import SurfaceForces

__all__ = [
    "ELEMENTARY_CHARGE",
    "BOLTZMANN",
    "AVOGADRO",
    "VACUUM_PERMITTIVITY",
    "DisjoiningPressure",
    "disjoining_pressure_for",
    "debye_length_of",
]

#: Exact SI values (2019 redefinition): e (C), k_B (J/K), N_A (1/mol).
ELEMENTARY_CHARGE = 1.602176634e-19
BOLTZMANN = 1.380649e-23
AVOGADRO = 6.02214076e23
#: eps_0 (F/m), CODATA 2022.
VACUUM_PERMITTIVITY = 8.8541878188e-12

#: Gregory (1981): the retarded sphere-plate energy is V/(1 + GREGORY_FACTOR D/lambda).
GREGORY_FACTOR = 14.0


def debye_length_of(salt_concentration: float, valence: int, temperature: float,
                    relative_permittivity: float) -> float:
    """Debye length ``1/kappa`` (m) of a symmetric ``z:z`` salt of concentration ``c``
    (mol/m^3; 1 mM = 1 mol/m^3): ``kappa^2 = 2 N_A c z^2 e^2/(eps_r eps_0 k T)``.

    1:1 in water (``eps_r = 78.4``, 298.15 K): 30.40, 9.614, 3.040, 0.9614 nm at 0.1, 1, 10,
    100 mM. Raises :class:`ValueError` for a non-positive or non-finite argument."""
    for name, value in (("salt_concentration", salt_concentration), ("valence", valence),
                        ("temperature", temperature),
                        ("relative_permittivity", relative_permittivity)):
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"debye_length_of: {name} = {value!r} must be finite and > 0")
    n = AVOGADRO * salt_concentration
    eps = relative_permittivity * VACUUM_PERMITTIVITY
    kappa2 = 2.0 * n * (valence * ELEMENTARY_CHARGE) ** 2 / (eps * BOLTZMANN * temperature)
    return 1.0 / math.sqrt(kappa2)


def _fmt(x: float, unit: str, digits: int = 3) -> str:
    return f"{x:.{digits}g} {unit}"


def _salt_text(c: float) -> str:
    """A concentration (mol/m^3) in the unit chemists use: M, mM or µM."""
    if c >= 1e3:
        return _fmt(c / 1e3, "M")
    if c >= 1.0:
        return _fmt(c, "mM")
    return _fmt(c * 1e3, "µM")


@dataclass(frozen=True)
class DisjoiningPressure:
    """The disjoining pressure ``Pi(h)`` of :class:`SurfaceForces` ``forces`` (module doc),
    built once: ``Pi, dPi_dh = disjoining(h)``, ``W = disjoining.energy(h)``.

    ``adhesion_energy`` (J/m^2): the work of adhesion ``Delta_gamma = -W_vdW(h_eq)`` of the 9-3
    law, ``A/(16 pi z0^2)`` without retardation (``h_eq = z0``); ``None`` without
    ``equilibrium_gap`` or without van der Waals. The DMT pull-off force of a sphere is
    ``2 pi R adhesion_energy``. ``debye_length`` (m): ``1/kappa``, given or from the salt
    (:func:`debye_length_of`); ``None`` without either.
    """

    forces: SurfaceForces
    adhesion_energy: float | None = field(init=False)
    debye_length: float | None = field(init=False)

    def __post_init__(self) -> None:
        f = self.forces
        if not isinstance(f, SurfaceForces):
            raise TypeError(f"DisjoiningPressure needs a SurfaceForces, got {type(f).__name__}")
        lam = f.retardation_length
        self._set("_A", f.hamaker_constant)
        self._set("_b", 0.0 if lam is None else GREGORY_FACTOR / lam)
        z0 = f.equilibrium_gap if f.van_der_waals else None
        self._set("_z0", z0)
        self._set("_z6", 0.0 if z0 is None else z0**6)
        debye = f.debye_length
        if debye is None and f.salt_concentration is not None:
            debye = debye_length_of(f.salt_concentration, f.valence, f.temperature,
                                    f.relative_permittivity)
        self._set("debye_length", debye)
        self._set("adhesion_energy", self._adhesion_energy())
        # double layer constants
        self._set("_edl", f.electric_double_layer)
        if f.electric_double_layer:
            assert debye is not None
            kT = BOLTZMANN * f.temperature
            ze = f.valence * ELEMENTARY_CHARGE
            eps = f.relative_permittivity * VACUUM_PERMITTIVITY
            kappa = 1.0 / debye
            psi1, psi2 = f.surface_potentials
            # n from kappa (equal to N_A c when the salt is given): consistent with a given
            # Debye length
            n = kappa**2 * eps * kT / (2.0 * ze**2)
            g1, g2 = (math.tanh(ze * psi / (4.0 * kT)) for psi in (psi1, psi2))
            self._set("_kappa", kappa)
            self._set("_eps", eps)
            self._set("_psi", (psi1, psi2))
            self._set("_Pi_sup", 64.0 * n * kT * g1 * g2)

    def _set(self, name: str, value: object) -> None:
        object.__setattr__(self, name, value)

    # ---------------------------------------------------------------- van der Waals
    def _vdw(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Pi, dPi/dh, W) of the van der Waals part (module doc)."""
        A, b = self._A, self._b
        c = A / (6.0 * math.pi)
        if b == 0.0:
            inv = 1.0 / h
            inv2 = inv * inv
            Pi = -c * inv2 * inv
            dPi = 3.0 * c * inv2 * inv2
            W = -0.5 * c * inv2
        else:
            x = b * h
            q = 1.0 / (1.0 + x)
            inv = 1.0 / h
            Pi = -c * (1.0 + 3.0 * x + 3.0 * x * x) * (inv * q) ** 3
            dPi = 3.0 * c * (1.0 + x * (4.0 + x * (6.0 + 4.0 * x))) * (inv * q) ** 4
            W = -0.5 * c * (1.0 + 2.0 * x) * (inv * q) ** 2
        if self._z6:
            inv = 1.0 / h
            core = c * self._z6 * inv**9
            Pi = Pi + core
            dPi = dPi - 9.0 * core * inv
            W = W + core * h / 8.0
        return Pi, dPi, W

    def _adhesion_energy(self) -> float | None:
        z0 = self._z0
        if z0 is None:
            return None
        A, b = self._A, self._b
        if b == 0.0:
            return A / (16.0 * math.pi * z0**2)
        # the zero h_eq of Pi_vdW: (z0/h)^6 = (1 + 3x + 3x^2)/(1 + x)^3, x = b h; Newton in
        # ln h on ln q = 6 ln h + ln(1 + 3x + 3x^2) - 3 ln(1 + x) - 6 ln z0, whose slope
        # 6 - 3x^3/((1 + 3x + 3x^2)(1 + x)) lies in (5, 6]: q is increasing, one root >= z0
        u = math.log(z0)
        for _ in range(60):
            h = math.exp(u)
            x = b * h
            p = 1.0 + 3.0 * x + 3.0 * x * x
            g = 6.0 * (u - math.log(z0)) + math.log(p) - 3.0 * math.log1p(x)
            step = g / (6.0 - 3.0 * x**3 / (p * (1.0 + x)))
            u -= step
            if abs(step) < 1e-15:
                break
        h_eq = math.exp(u)
        return -float(self._vdw(np.array([h_eq]))[2][0])

    # ---------------------------------------------------------------- double layer
    def _double_layer(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Pi, dPi/dh, W) of the double-layer part (module doc)."""
        kappa = self._kappa
        t = np.exp(-kappa * h)
        model = self.forces.double_layer
        if model == "superposition":
            Pi = self._Pi_sup * t
            return Pi, -kappa * Pi, Pi / kappa
        psi1, psi2 = self._psi
        P = psi1 * psi2
        sign = -1.0 if model == "constant_potential" else 1.0
        D2 = (psi1 - psi2) ** 2 if sign < 0 else (psi1 + psi2) ** 2
        eps = self._eps
        u = -np.expm1(-kappa * h)          # 1 - t
        s = u * (1.0 + t)                  # 1 - t^2
        r = 1.0 / (1.0 + t)
        t2s = (t / s) ** 2 if D2 else 0.0  # t^2/s^2
        Pi = 2.0 * eps * kappa**2 * (P * t * r * r + sign * D2 * t2s)
        dPi = -2.0 * eps * kappa**3 * (P * t * u * r**3
                                       + sign * D2 * 2.0 * t2s * (1.0 + t * t) / s)
        W = eps * kappa * (2.0 * P * t * r + sign * D2 * t * t / s)
        return Pi, dPi, W

    # ---------------------------------------------------------------- public
    def _parts(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        Pi = np.zeros_like(h)
        dPi = np.zeros_like(h)
        W = np.zeros_like(h)
        if self._A != 0.0:
            p, d, w = self._vdw(h)
            Pi, dPi, W = Pi + p, dPi + d, W + w
        if self._edl:
            p, d, w = self._double_layer(h)
            Pi, dPi, W = Pi + p, dPi + d, W + w
        return Pi, dPi, W

    def __call__(self, h: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(Pi, dPi/dh)`` (Pa, Pa/m) at the gaps ``h`` (m, > 0), arrays of ``h``'s shape."""
        Pi, dPi, _ = self._parts(np.asarray(h, dtype=float))
        return Pi, dPi

    def energy(self, h: np.ndarray) -> np.ndarray:
        """``W(h) = int_h^inf Pi dh'`` (J/m^2), the interaction free energy per unit area,
        ``W(inf) = 0``; Derjaguin's sphere-plate force is ``2 pi R W(D)``."""
        return self._parts(np.asarray(h, dtype=float))[2]

    def energy_scalar(self, h: float) -> tuple[float, float]:
        """``(W(h), Pi(h))`` at one gap ``h`` (m, > 0) in Python floats: the same closed forms
        as :meth:`energy` without numpy's per-call cost (the scalar ODE of a rigid wall
        evaluates them ~10^4 times per run)."""
        h = float(h)
        W = Pi = 0.0
        if self._A != 0.0:
            p, _, w = self._vdw(h)
            W, Pi = W + float(w), Pi + float(p)
        if self._edl:
            p, _, w = self._double_layer(h)
            W, Pi = W + float(w), Pi + float(p)
        return W, Pi

    def sphere_force(self, D: float, R: float, r_max: float) -> tuple[float, float]:
        """``(F_s, dF_s/dD)`` (N, N/m): the surface force on a *rigid* paraboloid of radius
        ``R`` at the closest gap ``D``, integrated over the domain ``r <= r_max``.

        With ``h = D + r^2/2R`` (so ``2 pi r dr = 2 pi R dh``) the integral is exact in one
        dimension for any ``Pi``: ``F_s = int_0^r_max 2 pi r Pi(h) dr = 2 pi R int_D^(D +
        Lambda) Pi dh = 2 pi R [W(D) - W(D + Lambda)]``, ``Lambda = r_max^2/2R``: Derjaguin's
        ``2 pi R W(D)`` (module doc) is exact for a paraboloid, the finite domain included;
        ``dF_s/dD = 2 pi R [Pi(D + Lambda) - Pi(D)]``."""
        lam = r_max * r_max / (2.0 * R)
        w0, p0 = self.energy_scalar(D)
        w1, p1 = self.energy_scalar(D + lam)
        c = 2.0 * math.pi * R
        return c * (w0 - w1), c * (p1 - p0)

    def summary(self) -> list[str]:
        """One line per force that is on, in the units users think in, e.g. ``"van der Waals:
        A = 4e-19 J (attractive), 9-3 regularisation z0 = 0.3 nm, adhesion energy 88.4
        mJ/m²"``."""
        f = self.forces
        lines = []
        if f.van_der_waals:
            A = f.hamaker_constant
            kind = "attractive" if A > 0 else "repulsive (negative Hamaker constant)"
            parts = [f"van der Waals: A = {_fmt(A, 'J')} ({kind})"]
            if f.retardation_length is not None:
                parts.append("retarded (Gregory 1981) with λ = "
                             f"{_fmt(f.retardation_length * 1e9, 'nm')}")
            if self._z0 is not None:
                parts.append(f"9-3 regularisation z0 = {_fmt(self._z0 * 1e9, 'nm')}")
                assert self.adhesion_energy is not None
                parts.append(f"adhesion energy {_fmt(self.adhesion_energy * 1e3, 'mJ/m²')}")
            lines.append(", ".join(parts))
        if f.electric_double_layer:
            assert self.debye_length is not None
            psi1, psi2 = f.surface_potentials
            model = {"superposition": "superposition, weak overlap",
                     "constant_potential": "constant potential, linear Poisson-Boltzmann",
                     "constant_charge": "constant charge, linear Poisson-Boltzmann"}
            text = (f"double layer ({model[f.double_layer]}): ψ1 = {_fmt(psi1 * 1e3, 'mV')}, "
                    f"ψ2 = {_fmt(psi2 * 1e3, 'mV')}, Debye length "
                    f"{_fmt(self.debye_length * 1e9, 'nm', 4)}")
            if f.salt_concentration is not None:
                z = f.valence
                text += (f" ({_salt_text(f.salt_concentration)} {z}:{z} salt, "
                         f"{f.temperature:g} K, ε_r = {f.relative_permittivity:g})")
            else:
                text += f" (given; {f.temperature:g} K, ε_r = {f.relative_permittivity:g})"
            lines.append(text)
        return lines


def disjoining_pressure_for(scenario) -> DisjoiningPressure | None:
    """The :class:`DisjoiningPressure` of ``scenario.surface_forces``, or ``None`` when no
    surface force is on (``surface_forces.active`` is False, the default) or the scenario has
    no ``surface_forces``."""
    forces = getattr(scenario, "surface_forces", None)
    if forces is None or not forces.active:
        return None
    return DisjoiningPressure(forces)
