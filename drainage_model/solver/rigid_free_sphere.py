"""Exact ODE of a free rigid sphere (``apparatus.mass > 0``) on a rigid wall, surface forces
included: the grid model's free sphere without the grid.

For a rigid paraboloid the film ``h = D + r^2/2R`` carries the drag of
:func:`~drainage_model.solver.rigid_shortcut.film_factor` exactly (``F_h = 6 pi eta R^2 U
g(D)``, finite domain, shifted plane and slip as in the rigid ODE) and the surface force
``F_s = 2 pi R [W(D) - W(D + Lambda)]`` exactly, so the sphere's equation of motion (eq. 6
with inertia, Davis, Serayssol & Hinch, J. Fluid Mech. 163, 479 (1986)) is two states
``(Y, U)``, ``D = h0 - Y``:

.. math::  \\dot Y = U,\\qquad m \\dot U = k (X_m - Y) + F_a - F_h(D, U) - F_s(D)

with the dissipation ``int F_h U dt`` and the external work ``int F_a U + k (X_m - Y)
\\dot X_m dt`` integrated alongside (4 states). The stored energies are ``1/2 m U^2``,
``1/2 k (X_m - Y)^2`` and the surface energy ``int W(h) dA = 2 pi R int_D^(D+Lambda) W dh``
(Gauss-Legendre in ``ln h``); ``dissipated + stored - stored(0) = external work`` to the ODE
tolerance (each is computed on its own). The rebound events are found on the integrator's
dense output by the grid model's own :class:`~drainage_model.solver.free_sphere.ReboundTracker`
(its ``minimum_gap``, the least film at the step ends, is replaced by the exact least film,
``D`` at the turning point, where that is smaller).
Integrator: ``scipy.integrate`` LSODA (it switches to BDF where a light sphere makes the
relaxation ``m / (6 pi eta R^2 g)`` stiff).
"""

from __future__ import annotations

import math
import time as _time

import numpy as np
from numpy.polynomial import legendre as _leg

from .free_sphere import ReboundTracker
from .result import ContactEvent

__all__ = ["simulate_free_rigid", "surface_energy"]

_TQ, _WQ = _leg.leggauss(32)


class _ODEFailed(RuntimeError):
    """The integrator stopped short of the end time."""

_PANELS = 8


def surface_energy(surface, D: float, R: float, r_max: float) -> float:
    """``int_0^r_max 2 pi r W(D + r^2/2R) dr = 2 pi R int_D^(D + Lambda) W(h) dh`` (J) by
    :data:`_PANELS` x 32-point Gauss-Legendre in ``v = ln h`` (``dh = h dv``: smooth for the
    power laws and exponentials of the disjoining pressures)."""
    lam = r_max * r_max / (2.0 * R)
    edges = np.linspace(math.log(D), math.log(D + lam), _PANELS + 1)
    a, b = edges[:-1, None], edges[1:, None]
    v = 0.5 * (a + b) + 0.5 * (b - a) * _TQ[None, :]
    h = np.exp(v).ravel()
    w = (0.5 * (b - a) * _WQ[None, :]).ravel() * h
    return 2.0 * math.pi * R * float(w @ surface.energy(h))


def _run_pieces(model, mass: float, u0: float, rtol: float):
    """Integrate ``(Y, U, dissipated, work)`` over the motor's pieces; returns the list of
    ``(t_steps, dense)`` per piece, the contact time (or None) and the work count."""
    from scipy.integrate import solve_ivp  # dense output and stiff switching

    k, fa, h0 = model.k, float(model.applied), model.h0
    drag = model.drag

    def rhs(t, y):
        Y, U = y[0], y[1]
        D = h0 - Y
        fh = drag * float(model.g(D)) * U
        spring = k * (float(model.xm(t)) - Y) if k else 0.0
        dU = (spring + fa - fh - model.fs(D)) / mass
        return [U, dU, fh * U, fa * U + (spring * model.v_eff(t) if k else 0.0)]

    def contact(t, y):
        return h0 - y[0] - model.contact_gap

    terminal = model.on_contact == "stop"
    contact.terminal = terminal
    contact.direction = -1
    g0 = float(model.g(h0))
    u_s = max(abs(u0), abs(model.V), abs(fa - model.fs(h0)) / (drag * g0), 1e-30)
    e_s = max(0.5 * mass * u_s**2, drag * g0 * u_s * h0)
    atol = [1e-12 * rtol * h0, 1e-9 * rtol * u_s, 1e-6 * rtol * e_s, 1e-6 * rtol * e_s]
    y = np.array([0.0, u0, 0.0, 0.0])
    pieces, t_contact, nfev = [], None, 0
    bounds = model.pieces(model.end_time)
    for t0, t1 in zip(bounds[:-1], bounds[1:], strict=True):
        sol = solve_ivp(rhs, (t0, t1), y, method="LSODA", dense_output=True, rtol=rtol,
                        atol=atol, events=contact if t_contact is None else None)
        if sol.status < 0:
            raise _ODEFailed(f"free rigid sphere ODE failed: {sol.message}")
        nfev += sol.nfev
        pieces.append((sol.t, sol.sol))
        if t_contact is None and sol.t_events is not None and sol.t_events[0].size:
            t_contact = float(sol.t_events[0][0])
            if terminal:
                break
        y = sol.y[:, -1]
    return pieces, t_contact, nfev


def simulate_free_rigid(scenario, *, track_shape: bool = False, rtol: float):
    """The free rigid sphere as the exact ODE (module doc): a
    :class:`~drainage_model.solver.result.Result` with the grid model's fields for a free
    sphere (time series, :data:`~drainage_model.solver.result.FREE_SPHERE_SERIES`, the
    rebound, the contact), profiles on the default grid with the exact rigid pressure."""
    from ..physics.morphology import classify_profile
    from .result import Profile, Result, output_times
    from .rigid_shortcut import _Model, _pressure_profile
    from .stepper import default_grid

    wall0 = _time.perf_counter()
    m = _Model(scenario)
    ap, pr = scenario.apparatus, scenario.protocol
    mass, u0 = float(ap.mass), float(ap.initial_velocity or 0.0)
    pieces, t_c, nfev = _run_pieces(m, mass, u0, rtol)
    stopped = t_c is not None and m.on_contact == "stop"
    t_out = output_times(pr.end_time, pr.output_interval)
    t_prof = np.asarray(sorted(pr.profile_times), dtype=float)
    t_all = np.union1d(t_out, t_prof)
    if stopped:
        t_all = np.append(t_all[t_all < t_c], t_c)
    t_all = t_all[t_all <= pieces[-1][0][-1]]
    # states at the stored times, each from the piece that holds it (the first one at a
    # breakpoint: the state is continuous there)
    states = np.empty((t_all.size, 4))
    tracker = ReboundTracker(m.h0, u0)
    for i, (ts, dense) in enumerate(pieces):
        lo = t_all >= ts[0] if i == 0 else t_all > ts[0]
        sel = lo & (t_all <= ts[-1])
        if sel.any():
            states[sel] = dense(t_all[sel]).T
        for a, b in zip(ts[:-1], ts[1:], strict=True):
            b = min(b, t_c) if stopped else b
            tracker.update(a, b, lambda t, d=dense: d(t)[:2], m.h0 - float(dense(b)[0]))
    rebound = tracker.result()
    if rebound.least_separation < rebound.minimum_gap:
        # the rigid film's least thickness is D at the turning point, found on the dense
        # output: exact, where the step ends sample it
        tracker.load(np.where(np.arange(len(tracker.values)) == 2, rebound.least_separation,
                              tracker.values))
    Y, U, dissipated, work = states.T
    D = m.h0 - Y
    xm = np.asarray(m.xm(t_all), dtype=float) * np.ones_like(D)
    F = m.drag * np.asarray(m.g(D), dtype=float) * U
    Fs = np.array([m.fs(d) for d in D.tolist()])
    S = (xm - Y) if m.k else np.zeros_like(D)
    es = (np.array([surface_energy(m.surface, d, m.R, m.r_max) for d in D.tolist()])
          if m.surface is not None else np.zeros_like(D))
    series = {"sphere_velocity": U, "kinetic_energy": 0.5 * mass * U**2,
              "elastic_energy": np.zeros_like(D), "spring_energy": 0.5 * m.k * S**2,
              "surface_energy": es, "dissipated_energy": dissipated, "external_work": work}
    if m.surface is not None:
        series = {"surface_force": Fs, **series}
    grid = default_grid(scenario)
    prof_set = set(t_prof.tolist())
    profiles = []
    for t, d, u in zip(t_all, D, U, strict=True):
        if t in prof_set:
            h = d + grid.r**2 / (2 * m.R)
            p = _pressure_profile(grid.r, d, -u, R=m.R, r_max=m.r_max, mobility=m.mob)
            mo = classify_profile(grid.r, h)
            profiles.append(Profile(float(t), grid.r.copy(), h, p, np.zeros_like(h),
                                    mo.shape_class, mo.dimple_radii))
    is_out = np.isin(t_all, t_out) | (stopped & (t_all == t_all[-1]))
    final = classify_profile(grid.r, D[-1] + grid.r**2 / (2 * m.R))
    contact = ContactEvent(time=t_c, radius=0.0, kind=m.contact_kind) if t_c is not None \
        else None
    n_out = int(is_out.sum())
    stats = dict(method="rigid_free_sphere_ode", steps=sum(len(ts) - 1 for ts, _ in pieces),
                 nfev=int(nfev), wall_time=0.0, setup_time=0.0, radial_nodes=grid.n_nodes)
    zeros = np.zeros(n_out)
    res = Result(scenario=scenario, time=t_all[is_out], central_gap=D[is_out],
                 hydrodynamic_force=F[is_out], separation=D[is_out],
                 spring_deflection=S[is_out], motor_position=xm[is_out], minimum_gap=D[is_out],
                 minimum_gap_radius=zeros.copy(), central_deformation=zeros.copy(),
                 profiles=profiles, shape_class=final.shape_class,
                 dimple_radii=final.dimple_radii, contact=contact, stats=stats,
                 shape_classes=[final.shape_class] * n_out if track_shape else None,
                 series={k: v[is_out] for k, v in series.items()}, rebound=tracker.result())
    res.extra["elastic_deformation_estimate"] = 0.0
    res.extra["elastic_relative_drag_estimate"] = 0.0
    res.stats["wall_time"] = _time.perf_counter() - wall0
    return res


#: Tolerances of the run and of its companion (the estimate is their difference, dominated by
#: the companion's error: an upper estimate of the run's)
FREE_RTOL = 1e-10
FREE_COMPANION_RTOL = 1e-8
_REBOUND_FIELDS = ("turning_time", "least_separation", "minimum_gap", "contact_start",
                   "contact_end", "exit_time", "exit_velocity")


def simulate_free_rigid_estimated(scenario, *, track_shape: bool = False):
    """:func:`simulate_free_rigid` with its estimate from a companion run at
    :data:`FREE_COMPANION_RTOL`: the largest differences of the gap, the force (relative to its
    largest value), the contact time and of each rebound event (``extra["rebound_error"]``),
    floored by ``2 rtol (h + h_s)``; no space error (the drag and the surface force are exact
    in r). None (the grid model then runs) where an attraction closes the film too fast for the
    ODE to say whether the grid model's contact kind is "closed" or "snap", or where the
    integrator fails."""
    from .result import ErrorEstimate
    from .rigid_shortcut import _Model, _snap_undecided, companion_differences

    nm = scenario.numerics
    try:
        res = simulate_free_rigid(scenario, track_shape=track_shape, rtol=FREE_RTOL)
        comp = simulate_free_rigid(scenario, rtol=FREE_COMPANION_RTOL)
    except _ODEFailed:  # LSODA gave up (a film closing faster than it can follow)
        return None
    speed = float(res.series["sphere_velocity"][-1]) if res.time.size else None
    if _snap_undecided(_Model(scenario), res.contact, speed=speed):
        return None
    hs = scenario.fluid.shifted_plane
    gap = 2.0 * FREE_RTOL * (float(np.max(res.central_gap)) + hs)
    force = 2.0 * FREE_RTOL
    gap, force, t_contact = companion_differences(res, comp, gap, force)
    res.extra["rebound_error"] = {
        name: abs(getattr(res.rebound, name) - getattr(comp.rebound, name))
        for name in _REBOUND_FIELDS}
    res.stats["nfev"] += comp.stats["nfev"]
    res.error_estimate = ErrorEstimate(
        central_gap=gap, minimum_gap=gap, profile=gap, force=force, accuracy=nm.accuracy,
        met=gap <= nm.accuracy, method="exact_rigid_ode", rtol=FREE_RTOL,
        companion_rtol=FREE_COMPANION_RTOL, contact_time=t_contact)
    return res
