"""Shared machinery of the stability map: scenarios from dimensionless groups, a
checked run of the stepping solver, and the invariants every run must satisfy.

Used by ``tests/stress/`` (a fixed small sample in CI) and by ``benchmarks/stability_map.py``
(the long sweep that writes ``docs/stability_map.png``).

Scenario from the paper's groups (Wang & Frechette 2018, eq. 7; README "Scenarios"):

.. math::  T = \\frac{\\delta}{\\sqrt{R h_0}}, \\quad
           \\kappa = \\frac{\\eta V R^{3/2}}{E^* h_0^{5/2}}, \\quad
           \\beta = \\frac{k h_0^2}{6\\pi\\eta R^2 V}, \\quad \\hat h_s = \\frac{h_s}{h_0}

so, given ``R``, ``h0``, ``|V|``, ``eta`` and ``nu``: ``delta = T sqrt(R h0)``,
``E = (1 - nu^2) eta |V| R^{3/2} / (kappa h0^{5/2})``, ``k = 6 pi eta R^2 |V| beta / h0^2``
(``beta = None``: ``k = inf``, prescribed motion), ``h_s = hs_hat h0``. Times are given in
units of ``tau = h0/|V|``. ``atol`` is scaled with ``h0`` (``atol = ATOL_PER_RTOL rtol h0``) so
that the error control means the same thing across the map. With ``accuracy_hat`` set the
numerics are accuracy-driven instead: ``numerics.accuracy = accuracy_hat h0``, the
contact zone ``zone_depth_hat h0`` deep, ``atol = ATOL_PER_ACCURACY accuracy``, and the grid and
rtol come from :func:`~drainage_model.solver.numerics_plan.plan_numerics` (the pilot pair).

Invariants checked on every run (:func:`run_case`):

* every output (gap, force, deformation, pressure) finite;
* ``min h + h_s > 0`` at every sampled time before a reported contact event (and after it for
  ``on_contact = "continue"``);
* fluid volume: the change of the discrete film volume ``int 2 pi r h dr`` equals the time
  integral of the inflow through ``r_max`` (3-point Gauss per step on the integrator's dense
  output), to ``VOLUME_TOL_PER_RTOL * rtol`` of ``pi r_max^2 max(h0, motor travel)``;
* the step sequence does not depend on the output times (the volume check runs twice);
* bounded work: ``numerics.max_steps`` and a wall-time limit (a callback after each step);
  hitting either is a *clear error* (:class:`~drainage_model.solver.stepper.DrainageSolverError`
  with a
  message that names the bound), recorded, never a hang.

A refusal at construction (:class:`~drainage_model.scenario.errors.ParameterError`, e.g. the cost
bound of
the full layered kernel, which names ``coating.thickness``) is an accepted outcome ("refused").
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.integrate import simpson

from drainage_model.scenario.errors import ParameterError
from drainage_model.scenario.parameters import (
    Apparatus,
    Coating,
    Fluid,
    Geometry,
    Numerics,
    Protocol,
    Scenario,
)
from drainage_model.solver.stepper import DrainageSolver, DrainageSolverError

#: atol = ATOL_PER_RTOL * rtol * h0 (the defaults, atol = 1e-12 m at rtol = 1e-6, are
#: atol = 0.5 rtol h0 for the Fig. 4b gap).
ATOL_PER_RTOL = 0.5
#: Volume conservation bound per unit rtol, relative to pi r_max^2 max(h0, motor travel). The
#: finite-volume scheme conserves exactly; what remains is the time error of the dense output
#: inside a step. Measured (benchmarks/stability_map.py, with the pressure term in the error
#: norm): <= 39 rtol over the map at 200 nodes, rtol 1e-6 (V x h0 sweep), <= 18 rtol
#: at 80 nodes, rtol 1e-5. (With the gap-only norm: up to 1e4 rtol at h0 = 50 um, V <= 10 nm/s,
#: where the force between steps was off by up to 10 %.)
VOLUME_TOL_PER_RTOL = 100.0

#: Accuracy-driven cases: atol = ATOL_PER_ACCURACY * accuracy (the defaults: 1e-12 m at 0.1 nm).
ATOL_PER_ACCURACY = 0.01

PROTOCOLS = ("approach", "retract", "cycle", "stop0", "hold")

#: Fig. 4b reference values used when a group is not varied.
FIG4B = dict(T=0.278, kappa=4.27e-3, beta=7.55, hs_hat=35e-9 / 1974e-9, nu=0.5, V=62e-9,
             h0=1974e-9, R=19.1e-3, eta=0.2)


class WallTimeExceeded(DrainageSolverError):
    """The run exceeded its wall-time budget (raised from the step callback)."""


@dataclass(frozen=True)
class Case:
    """One point of the map. ``model``: ``"layered"`` (needs ``T``), ``"half_space"`` or
    ``"rigid"`` (``kappa`` ignored). ``beta = None``: prescribed motion (``k = inf``).
    ``V`` is the speed (> 0); the protocol sets the sign. Times in units of ``tau = h0/V``.

    Protocols: ``approach`` (V > 0 to ``end_tau``), ``retract`` (V < 0 from h0), ``cycle``
    (approach to 0.5 tau, retract to 1.0 tau, approach to 1.5 tau, retract to ``end_tau``),
    ``stop0`` (motor stopped at t = 0, i.e. never moves), ``hold`` (approach to
    ``stop_tau``, then the motor is held for ``hold_seconds`` of physical time)."""

    model: str = "layered"
    T: float | None = FIG4B["T"]
    kappa: float | None = FIG4B["kappa"]
    beta: float | None = FIG4B["beta"]
    hs_hat: float = FIG4B["hs_hat"]
    nu: float = FIG4B["nu"]
    V: float = FIG4B["V"]
    h0: float = FIG4B["h0"]
    R: float = FIG4B["R"]
    eta: float = FIG4B["eta"]
    protocol: str = "approach"
    end_tau: float = 2.0
    stop_tau: float = 0.5
    hold_seconds: float = 3600.0
    nodes: int = 80
    rtol: float = 1e-5
    on_contact: str = "stop"
    max_steps: int = 20000
    outer_radius_scaled: float | None = None  # r_max / sqrt(R h0); None: 0.1 R
    #: accuracy-driven numerics: numerics.accuracy / h0 (None: ``nodes`` and ``rtol``)
    accuracy_hat: float | None = None
    #: numerics.contact_zone_depth / h0 (the default 500 nm at the Fig. 4b h0)
    zone_depth_hat: float = 500e-9 / FIG4B["h0"]

    def label(self) -> str:
        g = []
        if self.model == "layered":
            g.append(f"T={self.T:.3g}")
        else:
            g.append(self.model)
        if self.model != "rigid":
            g.append(f"kappa={self.kappa:.3g}")
        g.append("k=inf" if self.beta is None else f"beta={self.beta:.3g}")
        g.append(f"hs={self.hs_hat:.3g}")
        if self.model != "rigid":
            g.append(f"nu={self.nu:g}")
        g.append(f"V={self.V:.3g}")
        g.append(f"h0={self.h0:.3g}")
        g.append(self.protocol)
        if self.on_contact != "stop":
            g.append(self.on_contact)
        if self.accuracy_hat is not None:
            g.append(f"accuracy={self.accuracy_hat:.3g}h0")
        return ",".join(g)

    # ------------------------------------------------------------------ the scenario
    def scenario(self) -> Scenario:
        R, h0, V, eta = self.R, self.h0, abs(self.V), self.eta
        if self.model == "rigid":
            coating = Coating(model="rigid", thickness=None, youngs_modulus=None,
                              poisson_ratio=None)
        else:
            e_star = eta * V * R**1.5 / (self.kappa * h0**2.5)
            E = e_star * (1.0 - self.nu**2)
            if self.model == "layered":
                coating = Coating(model="layered", thickness=self.T * math.sqrt(R * h0),
                                  youngs_modulus=E, poisson_ratio=self.nu)
            else:
                coating = Coating(model="half_space", thickness=None, youngs_modulus=E,
                                  poisson_ratio=self.nu)
        k = math.inf if self.beta is None else 6 * math.pi * eta * R**2 * V * self.beta / h0**2
        tau = h0 / V
        sign = -1.0 if self.protocol == "retract" else 1.0
        end = self.end_time()
        stop = None
        if self.protocol == "stop0":
            stop = 0.0
        elif self.protocol == "hold":
            stop = self.stop_tau * tau
        r_out = (None if self.outer_radius_scaled is None
                 else self.outer_radius_scaled * math.sqrt(R * h0))
        return Scenario(
            geometry=Geometry(sphere_radius=R),
            coating=coating,
            fluid=Fluid(viscosity=eta, shifted_plane=self.hs_hat * h0),
            apparatus=Apparatus(spring_constant=k, initial_gap=h0),
            protocol=Protocol(drive_velocity=sign * V, motor_stop_time=stop, end_time=end,
                              output_interval=end, profile_times=()),
            numerics=self._numerics(h0, r_out),
            name="stress",
        )

    def _numerics(self, h0: float, r_out: float | None) -> Numerics:
        common = dict(outer_radius=r_out, on_contact=self.on_contact, max_steps=self.max_steps)
        if self.accuracy_hat is None:
            return Numerics(rtol=self.rtol, atol=ATOL_PER_RTOL * self.rtol * h0,
                            radial_nodes=self.nodes, **common)
        accuracy = self.accuracy_hat * h0
        return Numerics(accuracy=accuracy, contact_zone_depth=self.zone_depth_hat * h0,
                        atol=ATOL_PER_ACCURACY * accuracy, **common)

    def end_time(self) -> float:
        tau = self.h0 / abs(self.V)
        if self.protocol == "hold":
            return self.stop_tau * tau + self.hold_seconds
        return self.end_tau * tau

    def segments(self) -> list[tuple[float, str]]:
        """``(t_end, action applied at the start of the segment)`` in seconds; actions:
        ``"keep"``, ``"reverse"`` (flip the drive velocity), ``"stop"`` (hold the motor)."""
        tau = self.h0 / abs(self.V)
        end = self.end_time()
        if self.protocol == "cycle":
            marks = [t for t in (0.5 * tau, 1.0 * tau, 1.5 * tau) if t < end]
            out = [(marks[0], "keep")] + [(t, "reverse") for t in marks[1:]]
            return out + [(end, "reverse")]
        if self.protocol == "hold":
            return [(self.stop_tau * tau, "keep"), (end, "stop")]
        if self.protocol == "stop0":
            return [(end, "stop")]
        return [(end, "keep")]


@dataclass
class Outcome:
    """Result of :func:`run_case`. ``status``: ``"ok"``; ``"contact"`` (ran to a reported
    contact event); ``"refused"`` (ParameterError at construction); ``"step_limit"``
    (``numerics.max_steps`` reached), ``"wall_limit"`` (wall-time budget exceeded) or
    ``"solver_error"`` (any other DrainageSolverError, e.g. the step size fell below its
    minimum): clear errors with a message; ``"violation"``: an invariant failed (a bug).
    ``gap_at_error``: ``(min h + h_s)/h0`` at the last accepted step of a failed run."""

    case: Case
    status: str
    message: str = ""
    steps: int = 0
    rejected: int = 0
    wall: float = 0.0
    t_reached: float = 0.0
    volume_error: float = math.nan
    min_film: float = math.nan  # min over samples of (min h + hs) / h0 (before contact)
    final_gap: float = math.nan  # central gap / h0 at the end
    final_force: float = math.nan  # F / (eta V R^2 / h0)
    violations: list[str] = field(default_factory=list)
    error_name: str | None = None  # ParameterError.name for "refused"
    gap_at_error: float = math.nan
    nodes: int = 0  # radial nodes of the run (the plan's for accuracy-driven cases)
    rtol: float = math.nan

    @property
    def clear(self) -> bool:
        """Not a bug: ok, contact, refused with a named parameter, or a solver error with a
        message."""
        if self.status in ("ok", "contact"):
            return True
        if self.status == "refused":
            return bool(self.error_name) and self.error_name in self.message
        if self.status in ("solver_error", "step_limit", "wall_limit"):
            return bool(self.message.strip())
        return False


_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(3)


def _algebraic_times(t0: float, t1: float, n: int) -> np.ndarray:
    """``n`` uniform times in ``(t0, t1]`` (rigid wall with k = inf: no time steps)."""
    return t0 + (t1 - t0) * np.linspace(0.0, 1.0, n + 1)[1:]


class _Pass:
    """One pass over the protocol with the stepping solver: the state after every accepted
    step (from the step callback) and, optionally, the pressure at given times."""

    def __init__(self, case: Case, scenario: Scenario, K: np.ndarray, grid, wall0: float,
                 wall_limit: float, rtol: float | None = None, max_step: float | None = None):
        self.solver = DrainageSolver(scenario, grid=grid, elastic_matrix=K, rtol=rtol,
                                     max_step=max_step)
        self.case = case
        self.wall0 = wall0
        self.wall_limit = wall_limit
        self.steps: list[list[tuple[float, np.ndarray]]] = []

    def watchdog(self, t: float, t_end: float) -> None:
        sol = self.solver
        self.steps[-1].append((float(sol.t), sol.pressure))
        elapsed = time.perf_counter() - self.wall0
        if elapsed > self.wall_limit:
            raise WallTimeExceeded(
                f"wall-time limit {self.wall_limit:g} s exceeded at t = {t:.6g} s of "
                f"{t_end:.6g} s after {sol.stats['steps']} steps")

    def run(self, t_eval: list[np.ndarray] | None = None, on_segment=None) -> None:
        sol = self.solver
        for j, (t_seg, action) in enumerate(self.case.segments()):
            if action == "reverse":
                sol.set_drive_velocity(-sol.drive_velocity)
            elif action == "stop":
                sol.set_motor_stop(True)
            t_start = float(sol.t)
            self.steps.append([(t_start, sol.pressure)])
            te = None if t_eval is None else t_eval[j]
            with np.errstate(all="raise", under="ignore"):
                ts, P = sol.integrate(t_seg, te, callback=self.watchdog)
            if on_segment is not None:
                on_segment(j, ts, P)
            if sol.terminated:
                break


def run_case(case: Case, *, wall_limit: float = 30.0, check_volume: bool = True,
             volume_tol: float | None = None, algebraic_samples: int = 397) -> Outcome:
    """Run ``case`` with the stepping solver and check the invariants (module docstring).

    The stepping runs twice when ``check_volume``: the first pass records the state after
    every accepted step (callback), the second re-runs the identical step sequence (the
    stepping does not depend on the output times; checked) and samples the integrator's dense
    output at 3 Gauss-Legendre points inside every step, which integrates the inflow through
    ``r_max`` step by step to the order of the method."""
    from drainage_model.physics.elastic_operator import elastic_matrix_for
    from drainage_model.solver.numerics_plan import plan_numerics
    from drainage_model.solver.stepper import default_grid

    wall0 = time.perf_counter()
    rtol, max_step = case.rtol, None
    try:
        scenario = case.scenario()
        if case.accuracy_hat is None:
            grid = default_grid(scenario)
        else:  # the accuracy-driven plan (pilot pair): its grid and rtol
            plan = plan_numerics(scenario, DrainageSolver)
            grid, rtol, max_step = plan.grid, plan.rtol, plan.max_step
        K = elastic_matrix_for(scenario, grid)
    except ParameterError as exc:
        return Outcome(case, "refused", str(exc), wall=time.perf_counter() - wall0,
                       error_name=exc.name)
    if volume_tol is None:
        volume_tol = VOLUME_TOL_PER_RTOL * rtol
    h0, hs = case.h0, scenario.fluid.shifted_plane
    force_scale = case.eta * abs(case.V) * case.R**2 / h0
    out = Outcome(case, "ok", nodes=grid.n_nodes, rtol=float(rtol))
    first = _Pass(case, scenario, K, grid, wall0, wall_limit, rtol, max_step)
    sol = first.solver
    algebraic = sol.algebraic
    status = "ok"
    records: list[tuple[float, np.ndarray, float]] = []  # (t, p, motor position)
    flux_integral = 0.0
    try:
        if algebraic:
            grids = [_algebraic_times(t0, t1, algebraic_samples) for t0, t1 in
                     zip([0.0] + [t for t, _ in case.segments()[:-1]],
                         [t for t, _ in case.segments()], strict=True)]
            seg_q: list[float] = []

            def on_segment(j, ts, P):
                t_all = np.concatenate(([first.steps[j][0][0]], ts))
                P_all = np.vstack([first.steps[j][0][1][None, :], P]) if len(ts) else \
                    first.steps[j][0][1][None, :]
                for t, p in zip(t_all, P_all, strict=True):
                    records.append((float(t), p, sol.motor_position(t)))
                q = [sol.outer_flux(t, p) for t, p in zip(t_all, P_all, strict=True)]
                if len(t_all) >= 3 and np.all(np.isfinite(q)):
                    seg_q.append(float(simpson(q, x=t_all)))
                else:
                    seg_q.append(float("nan") if len(t_all) > 1 else 0.0)

            first.run(grids, on_segment)
            flux_integral = float(np.sum(seg_q))
        else:
            first.run()
            if check_volume:
                t_eval = []
                for seg in first.steps:
                    ts = np.array([t for t, _ in seg])
                    a, b = ts[:-1], ts[1:]
                    pts = (0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * _GAUSS_X[None, :])
                    t_eval.append(pts.ravel())
                second = _Pass(case, scenario, K, grid, wall0, 2 * wall_limit, rtol, max_step)
                seg_flux: list[float] = []

                def on_segment(j, ts, P):
                    s2 = second.solver
                    q = np.array([s2.outer_flux(t, p) for t, p in zip(ts, P, strict=True)])
                    seg = first.steps[j]
                    dt = np.diff([t for t, _ in seg])
                    n = min(len(dt), q.size // 3)
                    w = (0.5 * dt[:n, None] * _GAUSS_W[None, :]).ravel()
                    seg_flux.append(float(np.sum(w * q[:3 * n])))

                second.run(t_eval, on_segment)
                if second.solver.stats["steps"] != sol.stats["steps"] or \
                        second.solver.t != sol.t:
                    out.violations.append(
                        "the step sequence depends on the output times: "
                        f"{sol.stats['steps']} vs {second.solver.stats['steps']} steps")
                flux_integral = float(np.sum(seg_flux))
            for seg in first.steps:
                for t, p in seg:
                    records.append((t, p, None))
    except WallTimeExceeded as exc:
        status = "wall_limit"
        out.message = str(exc)
    except DrainageSolverError as exc:
        status = "step_limit" if str(exc).startswith("numerics.max_steps") else "solver_error"
        out.message = str(exc)
        with np.errstate(all="ignore"):
            out.gap_at_error = (float(np.min(sol.gap(sol.t, sol.pressure))) + hs) / h0
    except FloatingPointError as exc:
        out.violations.append(f"floating-point error: {exc}")
    if status == "ok" and not out.violations:
        _check_records(out, case, sol, scenario, records, flux_integral, check_volume,
                       volume_tol, hs, h0, force_scale)
        if sol.contact is not None:
            status = "contact"
    out.steps = int(sol.stats["steps"])
    out.rejected = int(sol.stats["rejected_steps"])
    out.t_reached = float(sol.t)
    out.wall = time.perf_counter() - wall0
    if out.violations:
        status = "violation"
        out.message = "; ".join(out.violations)
    out.status = status
    return out


def _check_records(out, case, sol, scenario, records, flux_integral, check_volume, volume_tol,
                   hs, h0, force_scale) -> None:
    """Finite outputs, h + hs > 0 before contact, volume balance (see :func:`run_case`)."""
    # the motor position at a recorded time: piecewise linear in the protocol
    V = scenario.protocol.drive_velocity

    def motor(t: float) -> float:
        x, t_prev, v = 0.0, 0.0, V
        for t_seg, action in case.segments():
            if action == "reverse":
                v = -v
            elif action == "stop":
                v = 0.0
            if t <= t_seg:
                return x + v * (t - t_prev)
            x += v * (t_seg - t_prev)
            t_prev = t_seg
        return x + v * (t - t_prev)

    t_c = sol.contact.time if sol.contact is not None else math.inf
    min_film = math.inf
    vols = []
    for t, p, xm in records:
        xm = motor(t) if xm is None else xm
        if not np.all(np.isfinite(p)):
            out.violations.append(f"non-finite pressure at t = {t:.9g} s "
                                  f"(contact at {t_c:.9g} s)")
            return
        o = sol.outputs_at(t, p, xm)
        for name in ("central_gap", "hydrodynamic_force", "minimum_gap",
                     "central_deformation", "separation"):
            if not math.isfinite(getattr(o, name)):
                out.violations.append(f"{name} = {getattr(o, name)} at t = {t:.9g} s")
                return
        if t > t_c * (1 + 1e-12) and case.on_contact == "stop":
            out.violations.append(f"output at t = {t:.9g} s after the terminal contact "
                                  f"event at {t_c:.9g} s")
        film = o.minimum_gap + hs
        if t < t_c or case.on_contact != "stop":
            min_film = min(min_film, film)
            if film <= 0.0:
                out.violations.append(f"h + hs = {film:.3g} m <= 0 at t = {t:.9g} s "
                                      "before any contact event")
        vols.append(2 * np.pi * float(sol.A @ sol.gap(t, p, xm)[:sol.n]))
    last_t, last_p, last_x = records[-1]
    o = sol.outputs_at(last_t, last_p, motor(last_t) if last_x is None else last_x)
    out.final_gap = o.central_gap / h0
    out.final_force = o.hydrodynamic_force / force_scale
    out.min_film = min_film / h0
    if check_volume:
        travel = sum(abs(b - a) for a, b in zip(
            [motor(t) for t, _, _ in records[:-1]], [motor(t) for t, _, _ in records[1:]],
            strict=True))
        r_max = sol.grid.outer_radius
        err = abs((vols[-1] - vols[0]) - flux_integral)
        out.volume_error = err / (math.pi * r_max**2 * max(h0, travel))
        if not out.volume_error <= volume_tol:
            out.violations.append(
                f"fluid volume not conserved: |change - inflow| = {out.volume_error:.3g} of "
                f"pi r_max^2 max(h0, travel), bound {volume_tol:g}")


def with_(case: Case, **changes) -> Case:
    return replace(case, **changes)
