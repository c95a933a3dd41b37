"""Analytic and quasi-analytic references for surface forces, constant-force drainage, the free
sphere and the dry Hertz impact (tests and users; cf. ContactMechanics ``ReferenceSolutions``).

Pure functions of SI floats or arrays (numpy/scipy only). Conventions: forces repulsive-positive
(van der Waals attraction is negative), disjoining pressure ``Pi > 0`` repulsive, ``A > 0``
attractive Hamaker constant, ``D`` the undeformed central gap, ``h_s`` the shifted no-slip plane
(the drag is evaluated at ``D + h_s``; surface forces at the true gap ``D``), ``U = -dD/dt > 0``
on approach, ``E* = E/(1 - nu^2)``. Closed forms are used where they exist; otherwise
``scipy.integrate.solve_ivp`` (DOP853, ``rtol = 1e-12``) on a variable in which the equation is
regular up to contact.

Sources and contents:

* **Derjaguin forces** (Derjaguin 1934; Israelachvili, *Intermolecular and Surface Forces*,
  3rd ed., 2011, chs. 11, 13, 14): a rigid sphere on a flat, gap ``h = D + r^2/2R``, feels
  ``F = int_0^{r_max} 2 pi r Pi(h) dr = 2 pi R [W(D) - W(D + Lambda)]``, ``Lambda = r_max^2/2R``,
  ``W(h) = int_h^inf Pi`` the plate energy per area (``r_max = inf``: ``F = 2 pi R W(D)``).
  Non-retarded van der Waals ``W = -A/(12 pi h^2)``; its 9-3 (Lennard-Jones surface)
  regularisation ``Pi = (A/6 pi h^3)[(z0/h)^6 - 1]``; the linear-superposition double layer
  ``Pi = 64 n k T gamma1 gamma2 e^{-kappa h}``, ``gamma = tanh(z e psi/4kT)``.
* **Spring instability** (jump-in of a force-measuring spring, Israelachvili 2011 ch. 13):
  ``k = AR/(3 D^3)``.
* **Constant-force drainage of a rigid sphere with vdW**: Reynolds (1886) drag with the shifted
  plane, ``6 pi eta R^2 (-dD/dt)/(D + h_s) = F_applied(D) + AR/(6 D^2)``; closed forms derived
  below, checked against the ODE in tests/physics/test_surface_force_reference.py.
* **Flat-disk Stefan-Reynolds drainage with vdW** (Stefan 1874; Chan, Klaseboer & Manica,
  Soft Matter 7, 2235 (2011), eqs. 46-47), the curves of Wang & Frechette (2018) Fig. 6a.
* **Free sphere with inertia** (Davis, Serayssol & Hinch, J. Fluid Mech. 163, 479 (1986)):
  Stokes number, DSH elasticity parameter, the exact rigid-wall trajectory.
* **Dry Hertz impact** (Hertz 1882; Johnson, *Contact Mechanics*, 1985, ch. 11).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.special import expi

from .root_finding import brentq

__all__ = [
    "ELEMENTARY_CHARGE",
    "BOLTZMANN",
    "VACUUM_PERMITTIVITY",
    "AVOGADRO",
    "HERTZ_CONTACT_TIME_CONSTANT",
    "vdw_plate_energy",
    "vdw_disjoining_pressure",
    "derjaguin_vdw_force",
    "dmt_adhesion_energy",
    "dmt_pull_off_force",
    "salt_debye_length",
    "double_layer_gamma",
    "double_layer_interaction_constant",
    "derjaguin_double_layer_force",
    "spring_jump_in_distance",
    "drainage_time_scale",
    "vdw_drainage_antiderivative",
    "rigid_constant_force_time",
    "rigid_constant_force_contact_time",
    "rigid_constant_force_gap",
    "flat_disk_radius",
    "flat_disk_vdw_parameter",
    "flat_disk_time",
    "flat_disk_contact_time",
    "flat_disk_drainage",
    "stokes_number",
    "dsh_elasticity_parameter",
    "finite_disk_drag_factor",
    "free_rigid_sphere_velocity",
    "free_rigid_sphere_stop_gap",
    "free_rigid_sphere_time",
    "free_rigid_sphere_trajectory",
    "overdamped_settling_gap",
    "HertzImpact",
    "hertz_impact",
]

#: CODATA 2018 (the first three exact in the 2019 SI): e [C], k_B [J/K], N_A [1/mol];
#: vacuum permittivity epsilon_0 [F/m].
ELEMENTARY_CHARGE = 1.602176634e-19
BOLTZMANN = 1.380649e-23
AVOGADRO = 6.02214076e23
VACUUM_PERMITTIVITY = 8.8541878128e-12

_RTOL = 1e-12


def _lam(r_max: float, R: float) -> float:
    return r_max**2 / (2.0 * R)


# ---------------------------------------------------------------------------------------------
# Derjaguin forces
# ---------------------------------------------------------------------------------------------

def vdw_plate_energy(h, A: float, z0: float | None = None):
    """Interaction energy per area of two plates at gap ``h`` [J/m^2].

    ``W = -A/(12 pi h^2)`` (non-retarded); with the 9-3 law ``Pi = (A/6 pi h^3)[(z0/h)^6 - 1]``,
    ``W = int_h^inf Pi = -A/(12 pi h^2) [1 - (z0/h)^6/4]``, so ``W(z0) = -A/(16 pi z0^2)``
    (Israelachvili 2011, ch. 13).
    """
    h = np.asarray(h, dtype=float)
    W = -A / (12.0 * math.pi * h**2)
    if z0 is not None:
        W = W * (1.0 - 0.25 * (z0 / h) ** 6)
    return W


def vdw_disjoining_pressure(h, A: float, z0: float | None = None):
    """``Pi = -dW/dh = -A/(6 pi h^3)``, or ``(A/6 pi h^3)[(z0/h)^6 - 1]`` with the 9-3 law [Pa]."""
    h = np.asarray(h, dtype=float)
    P = -A / (6.0 * math.pi * h**3)
    if z0 is not None:
        P = P * (1.0 - (z0 / h) ** 6)
    return P


def derjaguin_vdw_force(D, R: float, A: float, z0: float | None = None,
                        r_max: float | None = None):
    """Van der Waals force on a rigid sphere of radius ``R`` at gap ``D`` from a flat [N].

    Derjaguin approximation ``F = 2 pi R W(D) = -AR/(6 D^2)`` (attractive, negative); with the
    9-3 law ``F = -(AR/6D^2)[1 - (z0/D)^6/4]``, whose value at ``D = z0`` is the DMT pull-off
    ``-2 pi R Delta_gamma``, ``Delta_gamma = A/(16 pi z0^2)``. With ``r_max`` the pressure is
    integrated over ``r < r_max`` only: ``F = 2 pi R [W(D) - W(D + Lambda)]``,
    ``Lambda = r_max^2/2R`` (Derjaguin 1934; Israelachvili 2011, chs. 11 and 13).
    """
    F = 2.0 * math.pi * R * vdw_plate_energy(D, A, z0)
    if r_max is not None:
        F = F - 2.0 * math.pi * R * vdw_plate_energy(np.asarray(D, dtype=float)
                                                     + _lam(r_max, R), A, z0)
    return F


def dmt_adhesion_energy(A: float, z0: float) -> float:
    """``Delta_gamma = -W(z0) = A/(16 pi z0^2)`` for the 9-3 law [J/m^2]."""
    return A / (16.0 * math.pi * z0**2)


def dmt_pull_off_force(R: float, A: float, z0: float) -> float:
    """DMT pull-off ``-2 pi R Delta_gamma = -AR/(8 z0^2)`` (Derjaguin, Muller & Toporov 1975) [N].

    Equal to :func:`derjaguin_vdw_force` at ``D = z0`` with the 9-3 law:
    ``-(AR/6 z0^2)(1 - 1/4) = -AR/(8 z0^2)``.
    """
    return -2.0 * math.pi * R * dmt_adhesion_energy(A, z0)


def salt_debye_length(concentration: float, T: float = 298.15, eps_r: float = 78.4,
                      valence: int = 1) -> float:
    """Debye length ``1/kappa`` of a symmetric z:z salt [m], ``concentration`` in mol/m^3 (= mM).

    ``kappa^2 = 2 n z^2 e^2/(eps_r eps_0 k T)``, ``n = N_A c`` (Israelachvili 2011, ch. 14):
    1 mM 1:1 in water (``eps_r = 78.4``, 25 C) gives 9.62 nm (``0.304 nm/sqrt(c/M)``).
    """
    n = AVOGADRO * concentration
    kappa2 = 2.0 * n * (valence * ELEMENTARY_CHARGE) ** 2 / (
        eps_r * VACUUM_PERMITTIVITY * BOLTZMANN * T)
    return 1.0 / math.sqrt(kappa2)


def double_layer_gamma(psi, T: float = 298.15, valence: int = 1):
    """``gamma = tanh(z e psi/(4 k T))`` of a surface potential ``psi`` [V] (Gouy-Chapman)."""
    return np.tanh(valence * ELEMENTARY_CHARGE * np.asarray(psi, dtype=float)
                   / (4.0 * BOLTZMANN * T))


def double_layer_interaction_constant(psi1: float, psi2: float, T: float = 298.15,
                                      eps_r: float = 78.4, valence: int = 1) -> float:
    """``Z = 64 pi eps_r eps_0 (kT/ze)^2 gamma1 gamma2`` [J/m] (Israelachvili 2011, ch. 14).

    ``Z/(gamma1 gamma2) = 9.21e-11 J/m`` for 1:1 salt in water at 25 C.
    """
    return (64.0 * math.pi * eps_r * VACUUM_PERMITTIVITY
            * (BOLTZMANN * T / (valence * ELEMENTARY_CHARGE)) ** 2
            * float(double_layer_gamma(psi1, T, valence) * double_layer_gamma(psi2, T, valence)))


def derjaguin_double_layer_force(D, R: float, debye_length: float, psi1: float, psi2: float,
                                 *, T: float = 298.15, eps_r: float = 78.4, valence: int = 1,
                                 r_max: float | None = None):
    """Double-layer force on a rigid sphere at gap ``D`` (weak overlap, superposition) [N].

    ``Pi = 64 n k T gamma1 gamma2 e^{-kappa h}`` with ``kappa^2 = 2 n z^2 e^2/(eps eps_0 k T)``
    gives ``W = (Z kappa/2 pi) e^{-kappa h}`` and, by Derjaguin, ``F = kappa R Z e^{-kappa D}``
    (Israelachvili 2011, ch. 14); ``n`` is implied by ``debye_length = 1/kappa``, so
    the potentials ``psi1``, ``psi2`` [V], ``T``, ``eps_r`` and the valence fix ``Z``
    (:func:`double_layer_interaction_constant`). With ``r_max``:
    ``F = kappa R Z [e^{-kappa D} - e^{-kappa (D + Lambda)}]``.
    """
    kappa = 1.0 / debye_length
    Z = double_layer_interaction_constant(psi1, psi2, T, eps_r, valence)
    D = np.asarray(D, dtype=float)
    decay = np.exp(-kappa * D)
    if r_max is not None:
        decay = decay - np.exp(-kappa * (D + _lam(r_max, R)))
    return kappa * R * Z * decay


def spring_jump_in_distance(A: float, R: float, k: float) -> float:
    """Gap below which a spring of stiffness ``k`` cannot hold the sphere [m].

    The equilibrium is stable while ``k > dF_vdW/dD = AR/(3 D^3)``, so
    ``D_J = (AR/(3k))^{1/3}`` (Israelachvili 2011, ch. 13); 24.88 nm for ``A = 4e-19 J``,
    ``R = 19.1 mm``, ``k = 165.3 N/m``.
    """
    return (A * R / (3.0 * k)) ** (1.0 / 3.0)


# ---------------------------------------------------------------------------------------------
# Constant-force drainage of a rigid sphere with vdW
# ---------------------------------------------------------------------------------------------

def drainage_time_scale(R: float, eta: float, F0: float) -> float:
    """``T_R = 6 pi eta R^2/F0`` [s]: without vdW and ``h_s = 0``, ``D = D0 e^{-t/T_R}``."""
    return 6.0 * math.pi * eta * R**2 / F0


def vdw_drainage_antiderivative(x, hs: float, c: float):
    """``G(x)`` with ``G'(x) = x^2/((x + hs)(x^2 + c^2))`` (``hs > 0``, ``c > 0``).

    Partial fractions: ``x^2/((x+hs)(x^2+c^2)) = alpha/(x+hs) + (beta x + gamma)/(x^2+c^2)``,
    ``alpha = hs^2/(hs^2+c^2)`` (residue at ``x = -hs``), ``beta = 1 - alpha = c^2/(hs^2+c^2)``
    (the ``x^2`` coefficient), ``gamma = -alpha c^2/hs = -hs c^2/(hs^2+c^2)`` (the constant), so

    ``G(x) = alpha ln(x + hs) + (beta/2) ln(x^2 + c^2) + (gamma/c) atan(x/c)``.
    """
    x = np.asarray(x, dtype=float)
    s = hs**2 + c**2
    alpha, beta, gamma = hs**2 / s, c**2 / s, -hs * c**2 / s
    return (alpha * np.log(x + hs) + 0.5 * beta * np.log(x**2 + c**2)
            + (gamma / c) * np.arctan(x / c))


def rigid_constant_force_time(D, D0: float, R: float, eta: float, F0: float, A: float = 0.0,
                              hs: float = 0.0):
    """Time to drain from ``D0`` to ``D`` at constant applied force ``F0`` (motor gone) [s].

    ODE ``6 pi eta R^2 (-dD/dt)/(D + hs) = F0 + AR/(6 D^2)``; with ``T_R = 6 pi eta R^2/F0``,
    ``a_v = AR/6`` and ``c^2 = a_v/F0``: ``dt = -T_R D^2 dD/((D + hs)(D^2 + c^2))``, so

    * ``hs = 0``: ``D^2 = (D0^2 + c^2) e^{-2t/T_R} - c^2``, i.e.
      ``t = (T_R/2) ln((D0^2 + c^2)/(D^2 + c^2))``;
    * ``hs > 0``: ``t = T_R [G(D0) - G(D)]`` (:func:`vdw_drainage_antiderivative`);
    * ``A = 0``: ``t = T_R ln((D0 + hs)/(D + hs))``.
    """
    D = np.asarray(D, dtype=float)
    TR = drainage_time_scale(R, eta, F0)
    c2 = A * R / (6.0 * F0)
    if A == 0.0:
        return TR * np.log((D0 + hs) / (D + hs))
    if hs == 0.0:
        return 0.5 * TR * np.log((D0**2 + c2) / (D**2 + c2))
    c = math.sqrt(c2)
    return TR * (vdw_drainage_antiderivative(D0, hs, c) - vdw_drainage_antiderivative(D, hs, c))


def _check_method(method: str) -> None:
    if method not in ("auto", "closed", "ode"):
        raise ValueError(f"method must be 'auto', 'closed' or 'ode', not {method!r}")


def _constant_force_ode(t_eval, t_end, D0, R, eta, F0, A, hs, k, D_stop, contact_gap):
    """Integrate the constant-force ODE in ``y = (D/D0)^p`` (regular at ``D = 0``).

    ``-dD/dt = (D + hs)(F(D) D^2 + a_v)/(6 pi eta R^2 D^2)``: ``p = 2`` for ``hs = 0``
    (``dy/dt = -2 (F D^2 + a_v)/(6 pi eta R^2 D0^2)``), else ``p = 3``
    (``dy/dt = -3 (D + hs)(F D^2 + a_v)/(6 pi eta R^2 D0^3)``); an event at ``D = contact_gap``.
    """
    drag = 6.0 * math.pi * eta * R**2
    a_v = A * R / 6.0
    p = 2 if hs == 0.0 else 3

    def gap(y):
        return D0 * (math.sqrt(max(y, 0.0)) if p == 2 else float(np.cbrt(y)))

    def force(D):
        return F0 if k is None else F0 - k * (D_stop - D)

    def rhs(_t, yy):
        D = gap(yy[0])
        if p == 2:
            return [-2.0 * (force(D) * D**2 + a_v) / (drag * D0**2)]
        return [-3.0 * (D + hs) * (force(D) * D**2 + a_v) / (drag * D0**3)]

    y_c = (contact_gap / D0) ** p

    def contact(_t, yy):
        return yy[0] - y_c

    contact.terminal = True
    contact.direction = -1
    sol = solve_ivp(rhs, (0.0, t_end), [1.0], method="DOP853", t_eval=t_eval, events=contact,
                    rtol=_RTOL, atol=1e-22)
    if not sol.success:
        raise RuntimeError(sol.message)
    t_c = float(sol.t_events[0][0]) if sol.t_events[0].size else math.inf
    t_out = np.asarray(sol.t, dtype=float)
    if t_out.size == 0:  # contact before the first output time (or no output asked)
        return t_out, np.empty(0), t_c
    return t_out, np.array([gap(y) for y in np.asarray(sol.y)[0]]), t_c


def rigid_constant_force_contact_time(D0: float, R: float, eta: float, F0: float,
                                      A: float = 0.0, hs: float = 0.0, k: float | None = None,
                                      *, D_stop: float | None = None, contact_gap: float = 0.0,
                                      method: str = "auto", t_max: float | None = None) -> float:
    """Time at which the gap reaches ``contact_gap`` (``inf`` if never) [s].

    Closed form (:func:`rigid_constant_force_time` at ``contact_gap``) without the spring; with
    ``k`` (or ``method='ode'``) the ODE of :func:`rigid_constant_force_gap` with an event,
    integrated up to ``t_max`` (default ``1000 T_R``). Without vdW and ``hs = 0`` there is no
    contact (``D = D0 e^{-t/T_R}`` for ``k = None``).
    """
    _check_method(method)
    if A == 0.0 and hs == 0.0 and contact_gap == 0.0:
        return math.inf
    if k is None and method != "ode":
        return float(rigid_constant_force_time(contact_gap, D0, R, eta, F0, A, hs))
    if method == "closed":
        raise ValueError("no closed form with the spring (k given)")
    t_max = 1000.0 * drainage_time_scale(R, eta, F0) if t_max is None else t_max
    return _constant_force_ode(None, t_max, D0, R, eta, F0, A, hs, k,
                               D0 if D_stop is None else D_stop, contact_gap)[2]


def rigid_constant_force_gap(t, D0: float, R: float, eta: float, F0: float, A: float = 0.0,
                             hs: float = 0.0, k: float | None = None, *,
                             D_stop: float | None = None, contact_gap: float = 0.0,
                             method: str = "auto"):
    """Gap ``D(t)`` of a rigid sphere draining at constant force from ``D(0) = D0`` [m].

    ``6 pi eta R^2 (-dD/dt)/(D + hs) = F_applied(D) + AR/(6 D^2)`` (Reynolds drag with the
    shifted plane, Derjaguin vdW), ``F_applied = F0`` (motor gone, ``k = None``) or
    ``F0 - k (D_stop - D)`` (motor held with a spring of stiffness ``k`` at the gap ``D_stop``,
    default ``D0``: the spring relaxes as ``D`` falls). ``NaN`` after contact, i.e. once ``D``
    reaches ``contact_gap`` (default 0). Without the spring the closed forms of
    :func:`rigid_constant_force_time` (``D`` explicit for ``hs = 0``, else the inverse of
    ``t(D)`` by Brent's method); with it ``solve_ivp`` (DOP853, ``rtol = 1e-12``) on
    ``(D/D0)^2`` (``hs = 0``) or ``(D/D0)^3`` (``hs > 0``), in which the ODE is regular at
    ``D = 0``. ``method = 'ode'`` forces the integration (for tests).
    """
    _check_method(method)
    t = np.asarray(t, dtype=float)
    flat = t.ravel()
    if np.any(flat < 0.0):
        raise ValueError("t must be >= 0")
    out = np.full(flat.shape, math.nan)
    D_stop = D0 if D_stop is None else D_stop
    if flat.size == 0:
        return out.reshape(t.shape)
    if k is None and method != "ode":
        TR = drainage_time_scale(R, eta, F0)
        t_c = rigid_constant_force_contact_time(D0, R, eta, F0, A, hs, contact_gap=contact_gap)
        alive = flat <= t_c
        if A == 0.0:
            out[alive] = np.maximum((D0 + hs) * np.exp(-flat[alive] / TR) - hs, contact_gap)
        elif hs == 0.0:
            c2 = A * R / (6.0 * F0)
            out[alive] = np.sqrt(np.maximum((D0**2 + c2) * np.exp(-2.0 * flat[alive] / TR) - c2,
                                            contact_gap**2))
        else:
            for i in np.flatnonzero(alive):
                ti = flat[i]
                if ti == 0.0:
                    out[i] = D0
                elif ti == t_c:
                    out[i] = contact_gap
                else:
                    out[i] = brentq(lambda D, ti=ti: float(
                        rigid_constant_force_time(D, D0, R, eta, F0, A, hs)) - ti,
                        contact_gap, D0, xtol=1e-16 * D0, rtol=1e-15)
        return out.reshape(t.shape)
    if method == "closed":
        raise ValueError("no closed form with the spring (k given)")
    order = np.argsort(flat, kind="stable")
    ts = flat[order]
    t_sol, D_sol, _ = _constant_force_ode(ts, float(ts[-1]), D0, R, eta, F0, A, hs, k,
                                          D_stop, contact_gap)
    vals = np.full(ts.shape, math.nan)
    vals[: t_sol.size] = D_sol
    out[order] = vals
    return out.reshape(t.shape)


# ---------------------------------------------------------------------------------------------
# Flat-disk Stefan-Reynolds drainage (Chan, Klaseboer & Manica 2011, eqs. 46-47)
# ---------------------------------------------------------------------------------------------

def flat_disk_radius(F: float, h_stop: float, tau: float, eta: float) -> float:
    """Disk radius ``a`` with Stefan time ``tau = 3 pi eta a^4/(2 F h_stop^2)``, i.e.
    ``a^4 = 2 F h_stop^2 tau/(3 pi eta)`` [m] (Stefan 1874, Reynolds 1886)."""
    return (2.0 * F * h_stop**2 * tau / (3.0 * math.pi * eta)) ** 0.25


def flat_disk_vdw_parameter(h_stop: float, tau: float, F: float, eta: float,
                            A: float) -> float:
    """``epsilon = A tau/(9 pi eta a^2 h_stop)``: vdW drainage rate over ``h_stop/tau``."""
    a = flat_disk_radius(F, h_stop, tau, eta)
    return A * tau / (9.0 * math.pi * eta * a**2 * h_stop)


def _flat_disk_S(H, c):
    """``S(H)`` with ``S'(H) = 1/(H^3 + c^3)`` (Chan, Klaseboer & Manica 2011, eq. 47)."""
    H = np.asarray(H, dtype=float)
    r3 = math.sqrt(3.0)
    return ((2.0 * np.log(H + c) - np.log(H**2 - c * H + c**2)) / (6.0 * c**2)
            + np.arctan((2.0 * H - c) / (r3 * c)) / (r3 * c**2))


def flat_disk_time(h, h_stop: float, tau: float, F: float, eta: float, A: float = 0.0):
    """Time for a flat disk at constant force ``F`` to drain from ``h_stop`` to ``h`` [s].

    ``F = 3 pi eta a^4 (-dh/dt)/(2 h^3) - A a^2/(6 h^3)`` (Stefan drag, vdW over the disk), so
    ``-dh/dt = h^3/(tau h_stop^2) + A/(9 pi eta a^2)`` and, with ``H = h/h_stop``, ``s = t/tau``,
    ``dH/ds = -(H^3 + epsilon)``, ``c = epsilon^{1/3}`` (:func:`flat_disk_vdw_parameter`):
    ``s(H) = S(1) - S(H)``, ``S(H) = [2 ln(H + c) - ln(H^2 - cH + c^2)]/(6c^2)
    + atan((2H - c)/(sqrt(3) c))/(sqrt(3) c^2)`` (Chan, Klaseboer & Manica 2011, eqs. 46-47);
    ``A = 0``: ``s = (H^{-2} - 1)/2``. (The difference ``S(1) - S(H)`` loses about
    ``log10(1/c^2)`` digits; ``c ~ 0.1`` in Wang & Frechette's Fig. 6a.)
    """
    H = np.asarray(h, dtype=float) / h_stop
    if A == 0.0:
        return tau * 0.5 * (H**-2 - 1.0)
    c = flat_disk_vdw_parameter(h_stop, tau, F, eta, A) ** (1.0 / 3.0)
    return tau * (_flat_disk_S(1.0, c) - _flat_disk_S(H, c))


def flat_disk_contact_time(h_stop: float, tau: float, F: float, eta: float, A: float) -> float:
    """``t_c = tau [S(1) - S(0)]``, ``S(0) = -pi/(6 sqrt(3) c^2)`` (``inf`` for ``A = 0``) [s]."""
    if A == 0.0:
        return math.inf
    return float(flat_disk_time(0.0, h_stop, tau, F, eta, A))


def flat_disk_drainage(t, h_stop: float, tau: float, F: float, eta: float, A: float = 0.0):
    """Film thickness ``h(t)`` of flat-disk Stefan-Reynolds drainage [m], ``NaN`` after contact.

    Without vdW ``h/h_stop = (1 + 2t/tau)^{-1/2}`` (Wang & Frechette 2018, Fig. 6a fit); with it
    the inverse of :func:`flat_disk_time` by Brent's method (``H`` to ``1e-15``).
    """
    t = np.asarray(t, dtype=float)
    if A == 0.0:
        return h_stop * (1.0 + 2.0 * t / tau) ** -0.5
    t_c = flat_disk_contact_time(h_stop, tau, F, eta, A)
    flat = t.ravel()
    out = np.full(flat.shape, math.nan)
    for i, ti in enumerate(flat):
        if ti < 0.0:
            raise ValueError("t must be >= 0")
        if ti == 0.0:
            out[i] = h_stop
        elif ti < t_c:
            out[i] = h_stop * brentq(lambda H, ti=ti: float(
                flat_disk_time(H * h_stop, h_stop, tau, F, eta, A)) - ti, 0.0, 1.0,
                xtol=1e-15, rtol=1e-15)
        elif ti == t_c:
            out[i] = 0.0
    return out.reshape(t.shape)


# ---------------------------------------------------------------------------------------------
# Free sphere with inertia (Davis, Serayssol & Hinch 1986)
# ---------------------------------------------------------------------------------------------

def stokes_number(m: float, U0: float, R: float, eta: float) -> float:
    """``St = m U0/(6 pi eta R^2)`` (Davis, Serayssol & Hinch 1986): the sphere's momentum over
    the Reynolds drag coefficient ``6 pi eta R^2`` times a gap. For a sphere of density
    ``rho``, ``St = 2 rho R U0/(9 eta)``."""
    return m * U0 / (6.0 * math.pi * eta * R**2)


def dsh_elasticity_parameter(eta: float, U0: float, R: float, E_star: float,
                             x0: float) -> float:
    """DSH elasticity parameter ``epsilon = (4/pi) eta U0 R^{3/2}/(E* x0^{5/2})``.

    Davis, Serayssol & Hinch (1986): ``epsilon = 4 theta mu V a^{3/2}/x0^{5/2}`` with
    ``theta = sum_i (1 - nu_i^2)/(pi E_i)``; one deformable body: ``theta = 1/(pi E*)``,
    ``E* = E/(1 - nu^2)`` (plane-strain modulus, not the two-body Hertz modulus), and ``x0`` the
    gap at which the sphere has speed ``U0`` (the start gap ``h0``). So ``epsilon = (4/pi) kappa``
    with the paper's compliance ``kappa = eta V R^{3/2}/(E* h0^{5/2})``. Example (R = 5 cm,
    E = 1 MPa, nu = 0.5, eta = 1 mPa s, x0 = 10.8994 um, U0 = 3.673469 mm/s): 0.1000.
    """
    return (4.0 / math.pi) * eta * U0 * R**1.5 / (E_star * x0**2.5)


def finite_disk_drag_factor(D, r_max: float, R: float, hs: float = 0.0):
    """Finite-domain drag over the infinite-film drag, ``(Lambda/(D + hs + Lambda))^2``.

    Reynolds' equation for a rigid paraboloid, ``(1/r)(r H^3 p'/12 eta)' = dD/dt`` with
    ``H = D + hs + r^2/2R``, gives ``p' = 6 eta (dD/dt) r/H^3`` and, with ``p(r_max) = 0``,
    ``p = -3 eta R (dD/dt)(1/H^2 - 1/H_m^2)``, ``H_m = D + hs + Lambda``,
    ``Lambda = r_max^2/2R``. Then ``F = 2 pi R int p dH
    = 6 pi eta R^2 U [1/H_0 - 1/H_m - Lambda/H_m^2] = (6 pi eta R^2 U/(D + hs)) (Lambda/H_m)^2``
    (``U = -dD/dt``); equal to ``(D + hs)`` times
    :func:`~drainage_model.physics.rigid_reference.finite_disk_factor`.
    """
    lam = _lam(r_max, R)
    return (lam / (np.asarray(D, dtype=float) + hs + lam)) ** 2


def _finite_disk_phi(x, lam):
    """``Phi = ln(x/(x + Lambda)) + Lambda/(x + Lambda)``, ``Phi' = Lambda^2/(x (x+Lambda)^2)``."""
    return np.log(x / (x + lam)) + lam / (x + lam)


def free_rigid_sphere_velocity(D, D0: float, U0: float, m: float, R: float, eta: float,
                               hs: float = 0.0, r_max: float | None = None):
    """Approach speed ``U = -dD/dt`` of a free rigid sphere at gap ``D`` [m/s].

    Rigid wall, no gravity: ``m dU/dt = -6 pi eta R^2 U/(D + hs)`` and ``dD = -U dt`` give
    ``dU/dD = 6 pi eta R^2/(m (D + hs))``, so ``U = U0 - (6 pi eta R^2/m) ln((D0+hs)/(D+hs))``
    (Davis, Serayssol & Hinch 1986, the rigid limit). With ``r_max`` (``p = 0`` there,
    :func:`finite_disk_drag_factor`) the drag is ``6 pi eta R^2 U Lambda^2/(x (x + Lambda)^2)``,
    ``x = D + hs``, and ``U = U0 - (6 pi eta R^2/m)[Phi(x0) - Phi(x)]``,
    ``Phi(x) = ln(x/(x + Lambda)) + Lambda/(x + Lambda)``.
    """
    b = 6.0 * math.pi * eta * R**2 / m
    x = np.asarray(D, dtype=float) + hs
    x0 = D0 + hs
    if r_max is None:
        return U0 - b * np.log(x0 / x)
    lam = _lam(r_max, R)
    return U0 - b * (_finite_disk_phi(x0, lam) - _finite_disk_phi(x, lam))


def free_rigid_sphere_stop_gap(D0: float, U0: float, m: float, R: float, eta: float,
                               hs: float = 0.0, r_max: float | None = None) -> float:
    """Gap at which a free rigid sphere launched at ``U0`` from ``D0`` stops [m].

    ``D_stop + hs = (D0 + hs) e^{-St}``, ``St`` = :func:`stokes_number` (DSH 1986, rigid limit);
    a negative value means contact (``D = 0``) before the sphere stops (possible for
    ``hs > 0``). With ``r_max``: the root of :func:`free_rigid_sphere_velocity` (Brent's method
    in ``ln(D + hs)``; it always exists, ``Phi -> -inf`` as ``x -> 0``).
    """
    St = stokes_number(m, U0, R, eta)
    x0 = D0 + hs
    if r_max is None:
        return x0 * math.exp(-St) - hs
    lam = _lam(r_max, R)
    b = 6.0 * math.pi * eta * R**2 / m
    target = _finite_disk_phi(x0, lam) - U0 / b  # Phi(x_stop) = target

    def g(lx):
        return float(_finite_disk_phi(math.exp(lx), lam)) - target

    hi = math.log(x0)
    lo = hi - St - 1.0  # Phi(x) - Phi(x0) <= ln(x/x0) for x < x0, so the root is above
    while g(lo) > 0.0:
        lo -= St + 1.0
    return math.exp(brentq(g, lo, hi, xtol=1e-15, rtol=1e-15)) - hs


def free_rigid_sphere_time(D, D0: float, U0: float, m: float, R: float, eta: float,
                           hs: float = 0.0):
    """Time for a free rigid sphere to travel from ``D0`` to ``D`` (no applied force) [s].

    ``t = int_D^{D0} dD'/U(D')`` with :func:`free_rigid_sphere_velocity`; substituting
    ``w = U/b``, ``b = 6 pi eta R^2/m``, ``x = D + hs = (D0 + hs) e^{w - St}``:
    ``t = ((D0 + hs)/b) e^{-St} [Ei(St) - Ei(w)]`` (``Ei`` the exponential integral;
    ``t -> inf`` as ``D -> D_stop``, ``w -> 0``). Valid for ``D_stop < D <= D0``.
    """
    b = 6.0 * math.pi * eta * R**2 / m
    St = U0 / b
    x0 = D0 + hs
    w = St - np.log(x0 / (np.asarray(D, dtype=float) + hs))
    return (x0 / b) * math.exp(-St) * (expi(St) - expi(w))


def _free_sphere_ode(ts, D0, U0, m, R, eta, hs, W, r_max):
    """``dD/dt = -U``, ``m dU/dt = W - 6 pi eta R^2 U f(D)/(D + hs)`` (``f`` = finite-disk
    factor or 1), scaled by ``D0`` and ``U_s``; event at ``D = 0`` (only if ``hs > 0``)."""
    drag = 6.0 * math.pi * eta * R**2
    Us = max(abs(U0), abs(W) * D0 / drag)
    if Us == 0.0:
        return ts, np.full(ts.shape, D0)

    def rhs(_t, y):
        D = y[0] * D0
        f = 1.0 if r_max is None else float(finite_disk_drag_factor(D, r_max, R, hs))
        dU = (W - drag * y[1] * Us * f / (D + hs)) / m
        return [-y[1] * Us / D0, dU / Us]

    def contact(_t, y):
        return y[0]

    contact.terminal = True
    contact.direction = -1
    # a light sphere relaxes to the overdamped speed within St (D + hs)/U_s: the ODE is stiff
    # (and stiff solvers are no faster at rtol 1e-12); refuse instead of running for minutes
    if m * Us / drag < 1e-4:
        raise ValueError("Stokes number below 1e-4: use overdamped_settling_gap")
    sol = solve_ivp(rhs, (0.0, float(ts[-1])), [1.0, U0 / Us], method="DOP853", t_eval=ts,
                    events=contact if hs > 0.0 else None, rtol=_RTOL, atol=1e-18)
    if not sol.success:
        raise RuntimeError(sol.message)
    t_out = np.asarray(sol.t, dtype=float)
    if t_out.size == 0:  # contact before the first output time
        return t_out, np.empty(0)
    return t_out, np.asarray(sol.y)[0] * D0


def free_rigid_sphere_trajectory(t, D0: float, U0: float, m: float, R: float, eta: float,
                                 hs: float = 0.0, W: float = 0.0, r_max: float | None = None,
                                 *, method: str = "auto"):
    """Gap ``D(t)`` of a free rigid sphere launched at ``U0 = -dD/dt`` from ``D0`` [m].

    ``m d^2D/dt^2 = 6 pi eta R^2 (-dD/dt) f/(D + hs) - W`` with a constant applied force ``W``
    towards the wall (e.g. the buoyant weight), ``f = 1`` or :func:`finite_disk_drag_factor`.
    ``W = 0``, ``r_max = None``: exact, by inverting :func:`free_rigid_sphere_time` for
    ``w = U/b`` (``Ei(w)`` monotonic; Brent's method in ``ln w``) and
    ``D = D_stop + (D_stop + hs) expm1(w)``; otherwise ``solve_ivp`` (DOP853,
    ``rtol = 1e-12``), refused (``ValueError``) for ``m U_s/(6 pi eta R^2) < 1e-4``,
    ``U_s = max(|U0|, W D0/(6 pi eta R^2))``: that near-overdamped case is stiff, and
    :func:`overdamped_settling_gap` is its limit (relative lag ``-St (1 - e^{-t/T})`` for
    ``hs = 0``, ``U0`` the overdamped speed, ``T = 6 pi eta R^2/W``).
    ``NaN`` after contact (``D = 0``, possible for ``hs > 0``).
    """
    _check_method(method)
    t = np.asarray(t, dtype=float)
    flat = t.ravel()
    if np.any(flat < 0.0):
        raise ValueError("t must be >= 0")
    out = np.full(flat.shape, math.nan)
    if flat.size == 0:
        return out.reshape(t.shape)
    if W == 0.0 and r_max is None and U0 > 0.0 and method != "ode":
        b = 6.0 * math.pi * eta * R**2 / m
        St = U0 / b
        x0 = D0 + hs
        x_stop = x0 * math.exp(-St)
        D_stop = x_stop - hs
        w_c = -math.inf if D_stop >= 0.0 else St - math.log(x0 / hs)  # w at contact
        e_st = expi(St)
        lw_min = math.log(1e-300)
        for i, ti in enumerate(flat):
            target = e_st - ti * b * math.exp(St) / x0  # Ei(w(t))
            if ti == 0.0:
                out[i] = D0
                continue
            if w_c > 0.0 and target <= expi(w_c):
                continue  # contact reached
            if target <= expi(1e-300):
                out[i] = D_stop  # converged to the stop gap to machine precision
                continue
            lw = brentq(lambda lw, target=target: float(expi(math.exp(lw))) - target,
                        lw_min, math.log(St), xtol=1e-14, rtol=1e-15)
            out[i] = D_stop + x_stop * math.expm1(math.exp(lw))
        return out.reshape(t.shape)
    if method == "closed":
        raise ValueError("closed form only for W = 0, r_max = None and U0 > 0")
    order = np.argsort(flat, kind="stable")
    ts = flat[order]
    t_sol, D_sol = _free_sphere_ode(ts, D0, U0, m, R, eta, hs, W, r_max)
    vals = np.full(ts.shape, math.nan)
    vals[: t_sol.size] = D_sol
    out[order] = vals
    return out.reshape(t.shape)


def overdamped_settling_gap(t, D0: float, W: float, R: float, eta: float, hs: float = 0.0):
    """Gap of a massless sphere pushed by a constant force ``W`` (``m -> 0``) [m].

    ``W = 6 pi eta R^2 (-dD/dt)/(D + hs)`` gives ``D + hs = (D0 + hs) exp(-W t/(6 pi eta R^2))``
    (``hs = 0``: ``D = D0 exp(-W t/(6 pi eta R^2))``, Reynolds 1886); ``NaN`` after contact.
    """
    t = np.asarray(t, dtype=float)
    D = (D0 + hs) * np.exp(-W * t / (6.0 * math.pi * eta * R**2)) - hs
    return np.where(D >= 0.0, D, math.nan)


# ---------------------------------------------------------------------------------------------
# Dry Hertz impact
# ---------------------------------------------------------------------------------------------

#: ``t_c V0/d_max = 2 int_0^1 dx/sqrt(1 - x^{5/2}) = (4/5) B(2/5, 1/2)
#: = (4/5) Gamma(2/5) Gamma(1/2)/Gamma(9/10) = 2.943275...``
HERTZ_CONTACT_TIME_CONSTANT = 0.8 * math.gamma(0.4) * math.gamma(0.5) / math.gamma(0.9)


@dataclasses.dataclass(frozen=True)
class HertzImpact:
    """Dry elastic impact of a sphere on a flat (SI): the largest indentation ``d_max``, the
    contact duration, the largest force and the largest contact radius."""

    d_max: float
    contact_time: float
    F_max: float
    contact_radius: float


def hertz_impact(m: float, V0: float, R: float, E_star: float) -> HertzImpact:
    """Hertz impact of a mass ``m`` at speed ``V0``, radius ``R``, modulus ``E*`` (Johnson 1985,
    ch. 11).

    ``m d'' = -(4/3) E* R^{1/2} d^{3/2}``; energy: ``m V0^2/2 = (8/15) E* R^{1/2} d_max^{5/2}``,
    so ``d_max = (15 m V0^2/(16 E* R^{1/2}))^{2/5}``; ``t_c = 2 int_0^{d_max} dd/V(d)``,
    ``V = V0 sqrt(1 - (d/d_max)^{5/2}): t_c = HERTZ_CONTACT_TIME_CONSTANT d_max/V0``
    (``2.943275``); ``F_max = (4/3) E* R^{1/2} d_max^{3/2}``; contact radius ``sqrt(R d_max)``.
    """
    d_max = (15.0 * m * V0**2 / (16.0 * E_star * math.sqrt(R))) ** 0.4
    return HertzImpact(
        d_max=d_max,
        contact_time=HERTZ_CONTACT_TIME_CONSTANT * d_max / V0,
        F_max=4.0 / 3.0 * E_star * math.sqrt(R) * d_max**1.5,
        contact_radius=math.sqrt(R * d_max),
    )
