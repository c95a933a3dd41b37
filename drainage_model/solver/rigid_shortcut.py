"""Scalar-ODE shortcut for a rigid (or negligibly deformed) wall, and its error bound.

For a rigid wall the gap is ``h = D(t) + r^2/2R`` and Reynolds (eq. 2) integrates in closed
form with ``p(r_max) = 0`` (:mod:`drainage_model.physics.rigid_reference`):

.. math::  F = 6\\pi\\eta R^2 (-\\dot D)\\, g(D),\\qquad
           g = \\frac{\\Lambda^2}{H_0 (H_0+\\Lambda)^2},\\quad H_0 = D + h_s,\\quad
           \\Lambda = \\frac{r_{max}^2}{2R}

(with Navier slip, ``g = (1/6\\eta) \\int_0^\\Lambda u\\, du / m(H_0 + u)`` by quadrature), and
the spring balance (eq. 6) ``F = k (D - h_0 + X_m(t))`` closes the scalar ODE

.. math::  \\dot D = -\\frac{k (D - h_0 + X_m(t))}{6\\pi\\eta R^2 g(D)}

(``k = inf``: ``D = h_0 - X_m``, ``F = 6 pi eta R^2 V g``). With surface forces and an applied
force ``F_a`` the balance is ``k (D - h_0 + X_m) + F_a = 6 pi eta R^2 (-Ddot) g(D) + F_s(D)``,
``F_s = 2 pi R [W(D) - W(D + Lambda)]`` exactly
(:meth:`~drainage_model.physics.surface_forces.DisjoiningPressure.sphere_force`; derivation in
docs/performance/scene_costs.md), with the grid model's contact gaps and kinds.
:func:`simulate_rigid_scalar` integrates it (Dormand-Prince, :mod:`.scalar_ode`, at
:data:`ODE_RTOL`; LSODA where that is stiff) with the protocol's motor program and a contact
event, and returns the same :class:`~drainage_model.solver.result.Result` as ``simulate``;
:func:`simulate_rigid_estimated` adds the estimate from a companion run. Cost: ~10-70 ms
instead of the PDE solve.

What it differs from the full solver by (:func:`rigid_shortcut_error_terms`):

1. **Discretisation of the full solver.** The finite-volume rigid model on a grid is *exactly*
   the same scalar ODE with ``g_FV(D) = -W^T L(D)^{-1} A / (6 pi eta R^2)`` (one tridiagonal
   solve per ``D``), whose relative difference ``e_g = g_FV/g - 1`` is O(dr^2): ~5e-5 on the
   default 200-node grid (measured: tests/solver/test_shortcuts.py). The shortcut is the dr -> 0
   limit, i.e. *more* accurate than the PDE solver; the term is its distance to the PDE
   solution on the scenario's grid, obtained by integrating the perturbed ODE (first order in
   ``e_g``, tabulated on the trajectory).
2. **Elastic deformation neglected** (soft coatings): the first-order small-deformation law
   (the rigid pressure ``p0 = 3 eta R (-Ddot)/h(r)^2`` deforms the wall by ``u = K p0``
   and the force is expanded to first order in ``u``: the small-deformation limit of Davis,
   Serayssol & Hinch, J. Fluid Mech. 163 (1986); constants checked by full runs in
   tests/solver/test_small_deformation.py) with the actual ``D(t)``, ``Ddot``, ``Dddot`` of the
   rigid trajectory and the half-space constants, which bound a bonded layer of the same ``E*, nu``
   (``0 <= X(xi delta) <= 1``: the layer is stiffer than the half-space at every wavenumber):

   * central deformation ``u(0) = (3 pi/sqrt 2) eta (-Ddot) R^{3/2} / (E* H0^{3/2})``
     (``u(0)/D = 6.6643 kappa D^^{-5/2}``);
   * drag ``F = 6 pi eta R^2 (-Ddot)/H0 [1 - c_HS eta R^{3/2}(-Ddot)/(E* H0^{5/2})]
     + C_HS eta^2 R^{7/2} Dddot/(E* H0^{5/2})``, ``c_HS = 8.893963``, ``C_HS = 73.99603``,
     whose effect on ``D`` through the spring is integrated like term 1.

   Both are first order in the compliance (asymptotically exact as ``kappa -> 0``); they are
   estimates, not rigorous bounds, and are meant to be used where they are small.

:func:`rigid_shortcut_error_bound` returns ``SAFETY * (term 1 + term 2)`` (``SAFETY = 2``), a
bound on ``max_t |h(0)_shortcut - h(0)_full|`` over the run, with the full solver run to a
time error well below it.

Selection rule proposed for ``simulate``: use the shortcut when ``coating.model == "rigid"``
(term 2 is zero; the shortcut is then the exact solution of the continuous model), or when the
elastic term alone is below the gap tolerance, ``elastic <= max(atol, rtol * min_t(D + h_s))``.
"""

from __future__ import annotations

import math
import time as _time

import numpy as np
from numpy.polynomial import legendre as _leg

from ..physics.lubrication import LubricationOperator, Mobility
from ..physics.morphology import classify_profile
from ..physics.root_finding import brentq
from ..physics.surface_forces import disjoining_pressure_for
from .result import ContactEvent
from .scalar_ode import StepLimitReached, integrate_scalar

__all__ = ["simulate_rigid_scalar", "rigid_shortcut_error_bound", "rigid_shortcut_error_terms",
           "film_factor", "fv_film_factor", "companion_differences", "scalar_shortcut_applies",
           "SAFETY", "C_HS_RATE", "C_HS_ACCEL", "U0_HS", "ODE_RTOL", "COMPANION_ODE_RTOL"]

SAFETY = 2.0
C_HS_RATE = 1305.0 * math.sqrt(2.0) * math.pi**2 / 2048.0  # 8.893963
C_HS_ACCEL = 27.0 * math.sqrt(2.0) * math.pi**3 / 16.0  # 73.99603
U0_HS = 3.0 * math.pi / math.sqrt(2.0)  # 6.6643
_ODE_RTOL = 1e-12
#: Tolerance of the scalar ODE run and of its companion run (the error estimate is their
#: difference, dominated by the companion's error: an upper estimate of the run's)
ODE_RTOL = 1e-11
COMPANION_ODE_RTOL = 1e-9
#: Contact gaps and kinds as the grid model's stepper declares them (stepper.py):
#: VDW_CONTACT_GAP under a bare van der Waals attraction, 3^(1/6) z0 with the 9-3 law
VDW_CONTACT_GAP = 1.65e-10
#: The grid model reports a contact of kind "snap" where its steps collapse below SNAP_GAP
#: under an attraction (stepper.py). Its steps cannot follow a film closing on a time scale
#: D/|Ddot| far below the time t (the step floor is 10 ulp of t): measured, a rigid sphere on
#: the spring in a 1e-5 Pa s fluid closing at D/|Ddot| = 6.6e-10 t at 1 nm snapped, at 2.4e-8 t
#: it closed at 0.165 nm; Fig. 4b's oil closes at 4.5e-4 t. Below SNAP_SCREEN t the ODE does not
#: decide the kind: the grid model runs (:func:`simulate_rigid_estimated` returns None).
SNAP_GAP = 1e-9
SNAP_SCREEN = 1e-6
#: Tolerance of the first-order sensitivity ODE: the terms are estimates used with SAFETY = 2,
#: so 1e-7 of them is plenty (1e-9 costs 2.5x for digits no decision uses).
_SENSITIVITY_RTOL = 1e-7

_T64, _W64 = _leg.leggauss(64)


# ------------------------------------------------------------------ film factor g(D)
def film_factor(D, *, R: float, r_max: float, mobility: Mobility) -> np.ndarray:
    """``g(D)`` with ``F = 6 pi eta R^2 (-Ddot) g(D)`` for a rigid paraboloid, ``p(r_max)=0``.

    Closed form without slip; with Navier slip ``g = (1/6 eta) int_0^Lambda u du/m(H0+u)``
    by 64-point Gauss-Legendre in ``v = ln(1 + u/H0)`` (the integrand is smooth in v).
    """
    D = np.asarray(D, dtype=float)
    lam = r_max**2 / (2.0 * R)
    H0 = D + mobility.shifted_plane
    if mobility.slip_length == 0.0:
        return lam**2 / (H0 * (H0 + lam) ** 2)
    Hf = np.atleast_1d(H0)
    vmax = np.log1p(lam / Hf)
    v = 0.5 * (vmax[:, None] * (_T64[None, :] + 1.0))
    wv = 0.5 * vmax[:, None] * _W64[None, :]
    u = Hf[:, None] * np.expm1(v)
    du = Hf[:, None] * np.exp(v)
    m, _ = mobility(u + Hf[:, None] - mobility.shifted_plane)
    g = np.sum(wv * u * du / m, axis=1) / (6.0 * mobility.viscosity)
    return g.reshape(np.shape(H0))


def _pressure_profile(r, D, rate, *, R, r_max, mobility: Mobility) -> np.ndarray:
    """Rigid drainage pressure ``p(r) = (-Ddot) int_r^rmax s/(2 m(H(s))) ds``."""
    r = np.asarray(r, dtype=float)
    H0 = D + mobility.shifted_plane
    if mobility.slip_length == 0.0:
        Hm = H0 + r_max**2 / (2 * R)
        return -3.0 * mobility.viscosity * R * rate * (1.0 / (H0 + r**2 / (2 * R)) ** 2
                                                       - 1.0 / Hm**2)
    out = np.empty_like(r)
    for i, ri in enumerate(r):
        s = ri + 0.5 * (r_max - ri) * (_T64 + 1.0)
        m, _ = mobility(D + s**2 / (2 * R))
        out[i] = -rate * 0.5 * (r_max - ri) * np.sum(_W64 * s / (2.0 * m))
    return out


def fv_film_factor(D, grid, *, R: float, mobility: Mobility) -> np.ndarray:
    """``g_FV(D)``: the same factor of the finite-volume rigid model on ``grid`` (exact:
    ``p = L(D + r^2/2R)^{-1} A Ddot``, ``F = W^T p``)."""
    from scipy.linalg import solve_banded

    lub = LubricationOperator(grid, mobility, R)
    n = grid.n_nodes - 1  # unknowns, as in the stepper (p = 0 at r_max)
    A = grid.volumes[:n]
    W = grid.force_weights[:n]
    out = []
    for d in np.atleast_1d(np.asarray(D, dtype=float)):
        cond, _ = lub.face_coefficients(d + grid.r**2 / (2 * R))
        ab = np.zeros((3, n))
        ab[0, 1:] = cond[:-1]
        ab[1] = -cond
        ab[1, 1:] -= cond[:-1]
        ab[2, :-1] = cond[:-1]
        p = solve_banded((1, 1), ab, -A)  # Ddot = -1
        out.append(float(W @ p) / (6 * math.pi * mobility.viscosity * R**2))
    return np.array(out).reshape(np.shape(D))


# ------------------------------------------------------------------ the scalar model
class _Model:
    def __init__(self, scenario):
        from ..scenario.motor_program import motor_program_for

        g, ap, fl, pr = scenario.geometry, scenario.apparatus, scenario.fluid, scenario.protocol
        self.R = g.sphere_radius
        self.r_max = scenario.outer_radius
        self.mob = Mobility(fl.viscosity, fl.shifted_plane, fl.slip_length, fl.slip_walls)
        self.eta = fl.viscosity
        self.hs = fl.shifted_plane
        # a free sphere may have no spring (None): k = 0
        self.k = 0.0 if ap.spring_constant is None else ap.spring_constant
        self.h0 = ap.initial_gap
        self.V = pr.drive_velocity
        self.t_stop = pr.motor_stop_time
        self.end_time = pr.end_time
        # a motor program (segments, a trajectory, an oscillation): X(t) and dX/dt from it,
        # the ODE restarted at its breakpoints; the shorthand keeps its closed forms
        self.program = None
        if pr.program_kind != "constant" or pr.oscillation is not None:
            self.program = motor_program_for(pr)
        self.drag = 6.0 * math.pi * self.eta * self.R**2
        self.atol_gap = scenario.numerics.atol
        self.contact_gap = 0.0 if self.hs > 0 else self.atol_gap
        self.on_contact = scenario.numerics.on_contact
        # a constant force on a sphere held by the spring (k S = F - F_a, eq. 6); none under
        # prescribed motion (apparatus doc)
        self.applied = 0.0 if math.isinf(self.k) else float(ap.applied_force or 0.0)
        # surface forces: the exact force on the paraboloid (DisjoiningPressure.sphere_force)
        self.surface = disjoining_pressure_for(scenario)
        self.contact_kind = "closed"
        if self.surface is not None:
            sf = scenario.surface_forces
            z0 = sf.equilibrium_gap if sf.van_der_waals else None
            if z0 is not None and 3.0 ** (1.0 / 6.0) * z0 > self.contact_gap:
                self.contact_gap = 3.0 ** (1.0 / 6.0) * z0
                self.contact_kind = "adhesive"
            elif z0 is None and sf.hamaker_constant > 0:
                self.contact_gap = max(self.contact_gap, VDW_CONTACT_GAP)

    def fs(self, D: float) -> float:
        """Surface force on the rigid paraboloid at the gap D (N, > 0 repulsive)."""
        if self.surface is None:
            return 0.0
        return self.surface.sphere_force(D, self.R, self.r_max)[0]

    def film_force(self, t: float, D: float) -> float:
        """The film's share of the spring balance: ``k (D - h0 + X) + F_a - F_s(D)``."""
        return self.k * (D - self.h0 + float(self.xm(t))) + self.applied - self.fs(D)

    def xm(self, t):
        if self.program is not None:
            return self.program.position(t)
        if isinstance(t, float):
            return self.V * (t if self.t_stop is None else min(t, self.t_stop))
        t = np.asarray(t, dtype=float)
        if self.t_stop is None:
            return self.V * t
        return self.V * np.minimum(t, self.t_stop)

    def v_eff(self, t: float) -> float:
        if self.program is not None:
            return float(self.program.velocity(t))
        return 0.0 if (self.t_stop is not None and t >= self.t_stop) else self.V

    def pieces(self, t_end: float) -> list[float]:
        """``[0, breakpoints..., t_end]``: the ODE restarts where the motor velocity jumps."""
        if self.program is not None:
            return [0.0, *self.program.breakpoints(t_end).tolist(), t_end]
        if self.t_stop is not None and 0.0 < self.t_stop < t_end:
            return [0.0, self.t_stop, t_end]
        return [0.0, t_end]

    def travel(self, t_end: float) -> float:
        """Largest motor excursion ``|X|`` over ``[0, t_end]`` (m)."""
        if self.program is None:
            return abs(self.V) * t_end
        t = np.array(self.pieces(t_end))
        x = float(np.max(np.abs(self.program.program_position(t))))
        osc = self.program.oscillation
        return x + (osc.amplitude if osc is not None else 0.0)

    def g(self, D):
        if self.mob.slip_length == 0.0 and isinstance(D, float):
            H = D + self.hs
            lam = self.r_max**2 / (2.0 * self.R)
            return lam * lam / (H * (H + lam) ** 2)
        return film_factor(D, R=self.R, r_max=self.r_max, mobility=self.mob)

    def dlng(self, D):
        """d ln g / dD."""
        if self.mob.slip_length == 0.0:
            H = D + self.hs
            lam = self.r_max**2 / (2 * self.R)
            return -1.0 / H - 2.0 / (H + lam)
        eps = 1e-6 * (D + self.hs)
        return (np.log(self.g(D + eps)) - np.log(self.g(D - eps))) / (2 * eps)

    def rates(self, t: float, D: float, F: float):
        """Rigid ``Ddot`` and ``Dddot`` at the state (spring: from F; k = inf: motor)."""
        a = self.drag * float(self.g(D))
        if math.isinf(self.k):
            return -self.v_eff(t), 0.0
        Dd = -F / a
        Fd = self.k * (Dd + self.v_eff(t))
        # Dd = -F/a(D): Ddd = -(Fd a - F a' Dd)/a^2, a' = a dlng
        Ddd = -(Fd - F * float(self.dlng(D)) * Dd) / a
        return Dd, Ddd


def _integrate(model: _Model, t_eval: np.ndarray, t_end: float, drag_factor=None,
               force_offset=None, rtol: float = ODE_RTOL):
    """D(t) at ``t_eval`` for ``a(D) factor (-Ddot) + offset = F_spring``; contact event.

    ``drag_factor(t, D)`` and ``force_offset(t, D)`` perturb the rigid law (None: rigid).
    Dormand-Prince (:mod:`.scalar_ode`); LSODA (``scipy.integrate``) only where that is stiff
    (a very stiff spring: the relaxation time ``a/k`` far below the run)."""
    pieces = model.pieces(t_end)
    nfev = 0

    def rhs(t, D):
        F = model.film_force(t, D)
        if force_offset is not None:
            F = F - force_offset(t, D)
        a = model.drag * float(model.g(D))
        if drag_factor is not None:
            a *= drag_factor(t, D)
        return -F / a

    terminal = model.on_contact == "stop"
    D0 = model.h0
    ts, Ds = [], []
    t_contact = None
    for i, (t0, t1) in enumerate(zip(pieces[:-1], pieces[1:], strict=True)):
        lo = (t_eval >= t0) if i == 0 else (t_eval > t0)
        sel = t_eval[lo & (t_eval <= t1)]
        level = model.contact_gap if t_contact is None else None
        try:
            sol = integrate_scalar(rhs, t0, t1, D0, sel, rtol=rtol, atol=1e-12 * rtol * model.h0,
                                   level=level, terminal=terminal)
            t_s, y_s, t_ev, y_ev, y_end = sol.t, sol.y, sol.t_event, sol.y_event, sol.y_end
        except StepLimitReached:
            t_s, y_s, t_ev, y_ev, y_end, nf = _integrate_lsoda(rhs, t0, t1, D0, sel, rtol,
                                                               model, level, terminal)
            nfev += nf
        else:
            nfev += sol.nfev
        ts.extend(t_s.tolist())
        Ds.extend(y_s.tolist())
        if t_ev is not None and t_contact is None:
            t_contact = float(t_ev)
            if terminal:
                ts.append(t_contact)
                Ds.append(float(y_ev))
                break
        D0 = float(y_end)
    return np.array(ts), np.array(Ds), t_contact, nfev


def _integrate_lsoda(rhs, t0, t1, D0, sel, rtol, model, level, terminal):
    """The stiff case of :func:`_integrate` by ``solve_ivp`` LSODA (same outputs)."""
    from scipy.integrate import solve_ivp  # ~0.7 s to import: only where it is needed

    def contact(t, y):
        return y[0] - (level if level is not None else -math.inf)

    contact.terminal = terminal
    contact.direction = -1
    ev = np.union1d(sel, [t1])
    sol = solve_ivp(lambda t, y: [rhs(t, y[0])], (t0, t1), [D0], method="LSODA", t_eval=ev,
                    rtol=rtol, atol=1e-12 * rtol * model.h0,
                    events=contact if level is not None else None)
    if sol.status < 0:
        raise RuntimeError(f"rigid shortcut ODE failed: {sol.message}")
    keep = np.isin(sol.t, sel)
    t_ev = y_ev = None
    if level is not None and sol.t_events[0].size:
        t_ev, y_ev = float(sol.t_events[0][0]), float(sol.y_events[0][0][0])
    return sol.t[keep], sol.y[0][keep], t_ev, y_ev, float(sol.y[0, -1]), sol.nfev


def _program_contact(model: _Model, t_end: float) -> float | None:
    """First time the prescribed ``D = h0 - X(t)`` of a motor program reaches the contact gap
    (linear pieces exactly; with an oscillation, 32 samples per period then a root solve)."""
    prog = model.program
    osc = prog.oscillation
    pieces = model.pieces(t_end)

    def gap(t: float) -> float:
        return model.h0 - float(prog.position(t)) - model.contact_gap

    for t0, t1 in zip(pieces[:-1], pieces[1:], strict=True):
        n = 2 if osc is None else max(2, int(math.ceil(32 * (t1 - t0) * osc.frequency)) + 1)
        ts = np.linspace(t0, t1, n)
        gs = np.array([gap(t) for t in ts])
        hit = np.nonzero(gs <= 0.0)[0]
        if not hit.size:
            continue
        i = int(hit[0])
        if i == 0:
            return float(ts[0])
        if osc is None:  # linear piece: the exact crossing
            return float(ts[i - 1] + (ts[i] - ts[i - 1]) * gs[i - 1] / (gs[i - 1] - gs[i]))
        return float(brentq(gap, ts[i - 1], ts[i], xtol=1e-15 * max(t1, 1.0), rtol=1e-15))
    return None


def _prescribed(model: _Model, t_eval: np.ndarray, t_end: float):
    """k = inf: D = h0 - X_m(t); contact when D reaches the contact gap."""
    D = model.h0 - model.xm(t_eval)
    t_contact = None
    if model.program is not None:
        t_contact = _program_contact(model, t_end)
    else:
        below = np.nonzero(D <= model.contact_gap)[0]
        if below.size and model.V > 0:
            t_c = (model.h0 - model.contact_gap) / model.V
            if model.t_stop is None or t_c <= model.t_stop:
                t_contact = t_c
    if t_contact is not None and model.on_contact == "stop":
        keep = t_eval < t_contact
        t_eval = np.append(t_eval[keep], t_contact)
        D = model.h0 - model.xm(t_eval)
    return t_eval, D, t_contact, 0


def simulate_rigid_scalar(scenario, *, track_shape: bool = False, rtol: float = ODE_RTOL):
    """Run ``scenario`` as a rigid wall with the scalar ODE (module doc); returns a
    :class:`~drainage_model.solver.result.Result` like ``simulate`` (central gap = minimum gap
    = separation ``D``, central deformation 0, profiles on the scenario's default grid with
    the exact rigid pressure; ``track_shape``: every profile ``D + r^2/2R`` is convex).
    ``result.extra`` holds the cheap first-order screening of the neglected elasticity:
    ``elastic_deformation_estimate`` (max central deformation, m) and
    ``elastic_relative_drag_estimate``.

    Valid as the full model's solution when ``coating.model == "rigid"``, or within
    :func:`rigid_shortcut_error_bound` for a soft coating.
    """
    from .result import Profile, Result, output_times
    from .stepper import default_grid

    wall0 = _time.perf_counter()
    m = _Model(scenario)
    pr = scenario.protocol
    t_out = output_times(pr.end_time, pr.output_interval)
    t_prof = np.asarray(sorted(pr.profile_times), dtype=float)
    t_all = np.union1d(t_out, t_prof)
    if math.isinf(m.k):
        ts, Ds, t_c, nfev = _prescribed(m, t_all, pr.end_time)
    else:
        ts, Ds, t_c, nfev = _integrate(m, t_all, pr.end_time, rtol=rtol)
    xm = m.xm(ts)
    g = m.g(Ds)
    Fs = np.array([m.fs(D) for D in Ds.tolist()])  # the surface force, exact (module doc)
    if math.isinf(m.k):
        v = np.array([m.v_eff(t) for t in ts])
        F = m.drag * v * g  # the film's force; the total adds Fs
        S = np.zeros_like(F)
    else:
        F = m.k * (Ds - m.h0 + xm) + m.applied - Fs
        S = (F + Fs - m.applied) / m.k
    contact = ContactEvent(time=t_c, radius=0.0, kind=m.contact_kind) if t_c is not None \
        else None
    stopped = contact is not None and m.on_contact == "stop"
    is_out = np.isin(ts, t_out) | (stopped & (ts == ts[-1]))
    grid = default_grid(scenario)
    profiles = []
    for t, D, f in zip(ts, Ds, F, strict=True):
        if t in set(t_prof.tolist()):
            rate = -f / (m.drag * float(m.g(D))) if f != 0 else 0.0
            h = D + grid.r**2 / (2 * m.R)
            p = _pressure_profile(grid.r, D, rate, R=m.R, r_max=m.r_max, mobility=m.mob)
            mo = classify_profile(grid.r, h)
            profiles.append(Profile(float(t), grid.r.copy(), h, p, np.zeros_like(h),
                                    mo.shape_class, mo.dimple_radii))
    h_last = Ds[-1] + grid.r**2 / (2 * m.R)
    final = classify_profile(grid.r, h_last)
    sel = is_out
    zeros = np.zeros(int(sel.sum()))
    stats = dict(method="rigid_scalar", steps=0, nfev=int(nfev), wall_time=0.0,
                 setup_time=0.0, radial_nodes=grid.n_nodes)
    res = Result(scenario=scenario, time=ts[sel], central_gap=Ds[sel],
                 hydrodynamic_force=F[sel], separation=(m.h0 - xm + S)[sel],
                 spring_deflection=S[sel], motor_position=xm[sel], minimum_gap=Ds[sel],
                 minimum_gap_radius=zeros.copy(), central_deformation=zeros.copy(),
                 profiles=profiles, shape_class=final.shape_class,
                 dimple_radii=final.dimple_radii, contact=contact, stats=stats,
                 shape_classes=[final.shape_class] * int(sel.sum()) if track_shape else None,
                 series={"surface_force": Fs[sel]} if m.surface is not None else {})
    # cheap screening of the elastic neglect along the trajectory (first-order half-space,
    # module doc): the full bound is rigid_shortcut_error_bound
    e_star = scenario.coating.reduced_modulus
    if math.isfinite(e_star):
        with np.errstate(all="ignore"):
            rate = np.abs(F / (m.drag * g)) if not math.isinf(m.k) else np.abs(v)
            H = Ds + m.hs
            u0 = U0_HS * m.eta * rate * m.R**1.5 / (e_star * H**1.5)
            eps1 = C_HS_RATE * m.eta * rate * m.R**1.5 / (e_star * H**2.5)
        res.extra["elastic_deformation_estimate"] = float(np.max(u0))
        res.extra["elastic_relative_drag_estimate"] = float(np.max(eps1))
    else:
        res.extra["elastic_deformation_estimate"] = 0.0
        res.extra["elastic_relative_drag_estimate"] = 0.0
    res.stats["wall_time"] = _time.perf_counter() - wall0
    return res


def scalar_shortcut_applies(scenario) -> bool:
    """True when the scalar ODE (or, for a free sphere, the two-state ODE of
    :mod:`drainage_model.solver.rigid_free_sphere`) is the rigid wall's exact model: a rigid
    coating and no contact to continue through a singular attraction (a bare van der Waals
    law, which the grid model cannot continue either)."""
    if scenario.coating.model != "rigid":
        return False
    sf = getattr(scenario, "surface_forces", None)
    if sf is None or not sf.active:
        return True
    bare_attraction = (sf.van_der_waals and sf.hamaker_constant > 0
                       and sf.equilibrium_gap is None)
    return not (bare_attraction and scenario.numerics.on_contact != "stop")


def _snap_undecided(model: _Model, contact, speed: float | None = None) -> bool:
    """True where the grid model might call this contact a "snap" (:data:`SNAP_SCREEN`);
    ``speed``: the closing speed at contact where it is known (a free sphere's U)."""
    if contact is None or model.surface is None or model.contact_kind != "closed" \
            or model.contact_gap >= SNAP_GAP:
        return False
    _, pi = model.surface.energy_scalar(SNAP_GAP)
    if pi >= 0.0:
        return False
    if speed is not None:
        rate = abs(speed)
    elif math.isinf(model.k):
        rate = abs(model.v_eff(contact.time))
    else:
        rate = abs(model.film_force(contact.time, SNAP_GAP)
                   / (model.drag * float(model.g(SNAP_GAP))))
    return rate > 0 and SNAP_GAP / rate < SNAP_SCREEN * contact.time


def companion_differences(res, comp, gap: float, force: float):
    """``(gap, force, contact_time)``: the largest differences between a run and its
    companion at their common output times (gap in m, force relative to the run's largest),
    at least the floors ``gap`` and ``force``; the contact times' (None if either has none)."""
    _, ia, ib = np.intersect1d(res.time, comp.time, return_indices=True)
    if ia.size:
        gap = max(gap, float(np.max(np.abs(res.central_gap[ia] - comp.central_gap[ib]))))
        fa, fb = res.total_force[ia], comp.total_force[ib]
        f_max = float(np.max(np.abs(res.total_force)))
        if f_max > 0:
            force = max(force, float(np.max(np.abs(fa - fb))) / f_max)
    t_contact = None
    if res.contact is not None and comp.contact is not None:
        t_contact = abs(res.contact.time - comp.contact.time)
    return gap, force, t_contact


def simulate_rigid_estimated(scenario, *, track_shape: bool = False):
    """:func:`simulate_rigid_scalar` with its error estimate: the run at :data:`ODE_RTOL` and
    a companion at :data:`COMPANION_ODE_RTOL`, whose difference (dominated by the companion's
    error, so an upper estimate of the run's) is the estimate of the gap, the force and the
    contact time; floored by ``2 rtol (h + h_s)``. There is no space error: the film law and
    the surface force are exact in r. Under prescribed motion ``D`` is the motor's and only
    rounding remains. None where an attraction closes the film too fast for the ODE to say
    whether the grid model's kind is "closed" or "snap" (:data:`SNAP_SCREEN`)."""
    from .result import ErrorEstimate

    nm = scenario.numerics
    res = simulate_rigid_scalar(scenario, track_shape=track_shape, rtol=ODE_RTOL)
    if _snap_undecided(_Model(scenario), res.contact):
        return None
    hs = scenario.fluid.shifted_plane
    floor = 2.0 * ODE_RTOL * (float(res.central_gap.max()) + hs) if res.time.size else 0.0
    gap, force, t_contact = floor, 2.0 * ODE_RTOL, None
    k = scenario.apparatus.spring_constant
    if not math.isinf(k) and res.time.size:
        comp = simulate_rigid_scalar(scenario, rtol=COMPANION_ODE_RTOL)
        gap, force, t_contact = companion_differences(res, comp, gap, force)
        res.stats["nfev"] += comp.stats["nfev"]
    res.error_estimate = ErrorEstimate(
        central_gap=gap, minimum_gap=gap, profile=gap, force=force, accuracy=nm.accuracy,
        met=gap <= nm.accuracy, method="exact_rigid_ode", rtol=ODE_RTOL,
        companion_rtol=COMPANION_ODE_RTOL, contact_time=t_contact)
    return res


# ------------------------------------------------------------------ error terms
def _sensitivities(model: _Model, t_eval: np.ndarray, t_end: float, e_g, soft: bool,
                   e_star: float):
    """Rigid ``D(t)`` with the first-order responses ``dD_fv``, ``dD_el`` to the drag
    perturbations of the module doc, integrated together (linearised, one solve):

    ``Ddot = f(t, D) = -F/a(D)``; a relative drag change ``e`` adds ``-f e`` and a force
    offset ``c`` adds ``c/a`` to ``d(dD)/dt = (df/dD) dD + ...``, ``df/dD = -k/a - f (ln g)'``.
    """
    from scipy.integrate import solve_ivp  # ~0.7 s to import: only the soft-coating bound

    pieces = model.pieces(t_end)

    def rhs(t, y):
        D = float(y[0])
        t = float(t)
        F = model.k * (D - model.h0 + model.xm(t))
        a = model.drag * model.g(D)
        f = -F / a
        dfdD = -model.k / a - f * float(model.dlng(D))
        src_fv = -f * e_g(D)
        src_el = 0.0
        if soft:
            H = D + model.hs
            eps1 = C_HS_RATE * model.eta * model.R**1.5 * (-f) / (e_star * H**2.5)
            Fd = model.k * (f + model.v_eff(t))
            Ddd = -(Fd - F * float(model.dlng(D)) * f) / a
            c2 = C_HS_ACCEL * model.eta**2 * model.R**3.5 * Ddd / (e_star * H**2.5)
            src_el = f * eps1 + c2 / a
        return [f, dfdD * y[1] + src_fv, dfdD * y[2] + src_el]

    def contact(t, y):
        return y[0] - model.contact_gap

    contact.terminal = True
    contact.direction = -1
    y0 = np.array([model.h0, 0.0, 0.0])
    atol = np.array([1e-12, 1e-16, 1e-16]) * model.h0 * 1e-6
    out = []
    for i, (t0, t1) in enumerate(zip(pieces[:-1], pieces[1:], strict=True)):
        lo = (t_eval >= t0) if i == 0 else (t_eval > t0)
        sel = t_eval[lo & (t_eval <= t1)]
        ev = np.union1d(sel, [t1])
        sol = solve_ivp(rhs, (t0, t1), y0, method="LSODA", t_eval=ev, rtol=_SENSITIVITY_RTOL,
                        atol=atol, events=contact)
        if sol.status < 0:
            raise RuntimeError(f"rigid shortcut sensitivity ODE failed: {sol.message}")
        keep = np.isin(sol.t, sel)
        out.append(np.vstack((sol.t[keep], sol.y[:, keep])))
        if sol.status == 1:  # contact: the comparison ends there (both runs stop)
            break
        y0 = sol.y[:, -1]
    return np.hstack(out)


def rigid_shortcut_error_terms(scenario, grid=None, n_table: int = 96) -> dict:
    """The two differences of the module doc, as maxima over the run's output times up to
    contact (m):

    ``discretization`` (FV solver on ``grid`` -- default: the scenario's default grid -- vs
    the exact film law), ``elastic_deformation`` (max central deformation ``u(0)``),
    ``elastic_separation`` (max change of ``D`` by the elastic drag correction),
    ``elastic = elastic_deformation + elastic_separation``, ``fv_relative_drag`` (max
    ``|g_FV/g - 1|`` on the trajectory), ``elastic_relative_drag`` (max first-order relative
    drag change), ``min_film`` (min ``D + h_s``) and ``bound = SAFETY (discretization +
    elastic)``; ``inf`` where the first-order estimate breaks down (non-finite).
    """
    from .result import output_times
    from .stepper import default_grid

    m = _Model(scenario)
    pr = scenario.protocol
    t_eval = output_times(pr.end_time, pr.output_interval)
    c = scenario.coating
    e_star = c.reduced_modulus
    soft = math.isfinite(e_star)
    grid = default_grid(scenario) if grid is None else grid
    # e_g tabulated in ln H over every film the run can reach (no trajectory needed first)
    h_far = m.h0 + m.travel(pr.end_time) + m.hs
    Htab = np.geomspace(0.98 * max(m.hs + m.contact_gap, 1e-6 * m.h0), 1.02 * h_far, n_table)
    e_tab = fv_film_factor(Htab - m.hs, grid, R=m.R, mobility=m.mob) / m.g(Htab - m.hs) - 1.0
    lnH = np.log(Htab)

    def e_g(D_):
        return float(np.interp(math.log(max(D_ + m.hs, Htab[0])), lnH, e_tab))

    with np.errstate(all="ignore"):
        if math.isinf(m.k):
            # prescribed motion: D is imposed, the central gap differs by u(0) only; the
            # force by the relative drag errors
            ts, D, _, _ = _prescribed(m, t_eval, pr.end_time)
            H = D + m.hs
            Dd = -np.array([m.v_eff(t) for t in ts])
            dD_fv = dD_el = np.zeros(1)
        else:
            sens = _sensitivities(m, t_eval, pr.end_time, e_g, soft, e_star)
            ts, D, dD_fv, dD_el = sens
            H = D + m.hs
            F = m.k * (D - m.h0 + m.xm(ts))
            Dd = -F / (m.drag * m.g(D))
        e_fv_rel = float(np.max(np.abs(np.interp(np.log(np.maximum(H, Htab[0])), lnH, e_tab))))
        if soft:
            u0 = U0_HS * m.eta * np.abs(Dd) * m.R**1.5 / (e_star * H**1.5)
            eps1 = C_HS_RATE * m.eta * m.R**1.5 * np.abs(Dd) / (e_star * H**2.5)
        else:
            u0 = eps1 = np.zeros(1)

    def mx(a):
        v = float(np.max(np.abs(a))) if np.size(a) else 0.0
        return v if math.isfinite(v) else math.inf

    terms = dict(
        discretization=mx(dD_fv),
        elastic_deformation=mx(u0),
        elastic_separation=mx(dD_el),
        fv_relative_drag=e_fv_rel,
        elastic_relative_drag=mx(eps1),
        min_film=float(np.min(H)),
    )
    terms["elastic"] = terms["elastic_deformation"] + terms["elastic_separation"]
    terms["bound"] = SAFETY * (terms["discretization"] + terms["elastic"])
    return terms


def rigid_shortcut_error_bound(scenario, grid=None) -> float:
    """Bound (m) on ``max_t |central gap(shortcut) - central gap(full solver on grid)|``:
    ``SAFETY (discretisation + elastic)`` of :func:`rigid_shortcut_error_terms`."""
    return rigid_shortcut_error_terms(scenario, grid)["bound"]
