"""The paper's own algorithm (Wang & Frechette 2018, "Numerical methods"), as a selectable method.

What the paper does: ``r < 0.1 R`` discretised into 500 evenly spaced points with ``p = 0`` at
``r_max``; fixed time step ``dt_hat = 0.00667`` in units of ``h0/V``; at every step the gap
``h(r)`` is first estimated from the previous steps, then "iterated from Equations 2, 3 and 6
until the maximum error between calculated h(r) and estimated h(r) is less than 0.01 nm".
The Frechette-lab MATLAB code (GitHub mtan13/elastohydrodynamic_matlab) extrapolates
the guess linearly, ``h_g = 2 h^n - h^{n-1}``, and mixes ``90 % old / 10 % new`` with an
adaptive ratio (more damping when the iterate oscillates, less after 50 quiet iterations),
up to 10^4 iterations per step.

This module reproduces that scheme on *our* discrete operators, so that the difference to
:class:`~drainage_model.solver.stepper.DrainageSolver` on the same grid is the time integration
only:

* grid: :func:`~drainage_model.physics.radial_grid.uniform_grid` with ``n_nodes`` nodes on
  ``[0, r_max]`` (``r_max`` of the scenario, 0.1 R by default), ``p(r_max) = 0``;
* space: the same finite-volume Reynolds operator (:class:`LubricationOperator`), the same
  elastic matrix (:func:`drainage_model.physics.elastic_operator.elastic_matrix_for`: the
  cached ``build_influence_matrix`` or the thin-layer operator), the same spring balance;
* time: backward Euler with the fixed step ``dt = dt_hat h0/|V|`` on the grid ``t_k = k dt``
  (shortened steps land exactly on the motor stop and the end time): with
  ``h(p, t) = h0 - X_m(t) + r^2/2R + K p + (W^T p/k) 1`` (eq. 3-6),

  .. math::  A_i \\,\\frac{h_i^{n+1} - h_i^{n}}{\\Delta t} = \\bigl(L(h^{n+1})\\,p^{n+1}\\bigr)_i ;

* nonlinear solve, one of (``relaxation=``):

  ``"adaptive"`` (default; the paper's / Frechette lab's scheme) -- fixed-point iteration on
  the gap. Given the estimate ``h_g = h_b + w_g + s_g 1`` (``h_b = h0 - X_m + r^2/2R``), solve
  the Reynolds equation for ``p`` with the mobility of ``h_g`` *and the spring balance eq. 6
  taken implicitly* (``s = W^T p/k``: a tridiagonal matrix plus a rank-one term, solved by
  Sherman-Morrison in O(N)), then ``w = K p`` and ``h_c = h_b + w + s 1``; stop when
  ``max|h_c - h_g| < tol``; otherwise ``w_g <- w_g + omega (w - w_g)``. ``omega`` starts at
  ``initial_mix`` = 0.1 (10 % new) and adapts as in the lab code: ``omega <- 0.9 omega``
  whenever the update reverses direction (``d_k . d_{k-1} < 0``, ``d = h_c - h_g``: the
  iterate oscillates), ``omega <- omega / 0.9`` after 50 consecutive non-oscillating
  iterations; an estimate that leaves the model (``h + h_s <= 0``) is retried from the last
  admissible one with ``omega / 2``. ``omega`` is carried over to the next step (scaled by
  ``dt/dt_full`` on a shortened step, since the coupling grows like ``1/dt``); the first
  estimate is extrapolated linearly from the two previous steps. (Lagging the spring too, as
  the MATLAB code does, adds the eigenvalue ``~ -(h0/D)/(beta dt_hat)`` ~ -5e4 for Fig. 4b at
  120 s to the iteration; the implicit spring removes it at no cost.) The elastic part of the
  iteration matrix, ``K L^{-1} A/dt``, has real eigenvalues in ``[-lambda, 0]`` with
  ``lambda`` ~ 3e3 at the end of Fig. 4b (measured), so any fixed or adaptive
  under-relaxation needs ``omega < 2/(1 + lambda)`` and ~``1/omega`` iterations per decade of
  the slow modes: this is the cost the paper's method pays; measured on
  Fig. 4b, 500 nodes: 35 898 iterations in 566 steps (max 340 per step). Where a step
  exceeds ``max_iter`` it is accepted unconverged and counted in
  ``stats["unconverged_steps"]`` (as the MATLAB code stops iterating at 10^4). Cost per
  iteration: one O(N^2) matvec ``K p`` and an O(N) tridiagonal solve.

  ``"coupled"`` -- a coupled linear solve inside the iteration (Picard on the mobility only,
  "lagged h^3" as in Bertin's code): given ``h_m``, solve the dense system
  ``(diag(A/dt) C - L(h_m)) p = (A/dt)(h^n - h_b)`` (``C = K + k^{-1} 1 W^T``, one LU) and
  set ``h_m <- h(p)`` until ``max|Delta h| < tol``. Robust (2-3 iterations per step, measured)
  but O(N^3) per iteration.

  a float ``omega`` in (0, 1] -- plain (``1.0``) or fixed under-relaxed fixed-point iteration,
  as "adaptive" without the adaptation (plain iteration diverges at strong coupling).

Both iterations converge to the same discrete backward-Euler solution (to ``tol``), whose
global time error is first order, ``O(dt)``: measured on Fig. 4b
(tests/solver/test_picard_scheme.py)
by halving ``dt_hat``.

Use :func:`simulate_picard` (same :class:`~drainage_model.solver.result.Result` as
:func:`~drainage_model.solver.simulation.simulate`: same output times, profiles, contact handling;
``stats`` has ``steps``, ``iterations``, ``max_step_iterations``, ``unconverged_steps``, ...),
or drive :class:`PicardSolver` (the drainage model of the NDF solver with this scheme's
``integrate``) with
``simulate(scenario, solver=PicardSolver(scenario))``.
"""

from __future__ import annotations

import math
import time as _time

import numpy as np
from scipy.linalg import lu_factor, lu_solve
from scipy.linalg.lapack import dgtsv as _gtsv

from ..physics.elastic_operator import elastic_matrix_for
from ..physics.radial_grid import uniform_grid
from .errors import DrainageSolverError
from .film_model import DrainageModel
from .protocol_run import run_protocol
from .solver_base import SolverBase

__all__ = ["PicardSolver", "simulate_picard", "PAPER_NODES", "PAPER_DT_HAT", "PAPER_TOL"]

PAPER_NODES = 500
PAPER_DT_HAT = 0.00667
PAPER_TOL = 0.01e-9  # 0.01 nm
_QUIET_ITERATIONS = 50  # lab code: relax the damping after 50 quiet iterations
_DAMP = 0.9  # lab code: ratio <- ratio + 0.1 (1 - ratio), i.e. omega <- 0.9 omega


class PicardSolver(SolverBase):
    """Fixed-step backward Euler + fixed-point iteration (see module doc) on the drainage
    model, behind the solver interface that :func:`~drainage_model.solver.simulation.simulate`
    drives."""

    def __init__(self, scenario, *, n_nodes: int = PAPER_NODES, dt_hat: float = PAPER_DT_HAT,
                 tol: float = PAPER_TOL, max_iter: int = 10000,
                 relaxation: str | float = "adaptive", initial_mix: float = 0.1,
                 grid=None, elastic_matrix=None):
        if grid is None:
            grid = uniform_grid(scenario.outer_radius, int(n_nodes) - 1)
        if elastic_matrix is None:
            elastic_matrix = elastic_matrix_for(scenario, grid)
        pr = scenario.protocol
        # the model is the discrete model of the NDF solver (grid, K, W, C_full, lub, gap, the
        # motor program); the base class gives its outputs and contact events; this scheme
        # adds its own stepping
        super().__init__(DrainageModel(scenario, grid, elastic_matrix))
        if isinstance(relaxation, str):
            if relaxation not in ("adaptive", "coupled"):
                raise ValueError(f"relaxation = {relaxation!r}: use 'adaptive', 'coupled' "
                                 "or a number in (0, 1]")
            self.relaxation = relaxation
            self._omega = float(initial_mix)
        else:
            omega = float(relaxation)
            if not 0.0 < omega <= 1.0:
                raise ValueError(f"relaxation = {relaxation!r}: a fixed mix must be in (0, 1]")
            self.relaxation = "fixed"
            self._omega = omega
        if not 0.0 < initial_mix <= 1.0:
            raise ValueError(f"initial_mix = {initial_mix!r} must be in (0, 1]")
        if not dt_hat > 0:
            raise ValueError(f"dt_hat = {dt_hat!r} must be > 0")
        V = abs(self.drive_velocity)
        tau = self.h0 / V if V > 0 else pr.end_time / 1000.0 / dt_hat
        self.dt = float(dt_hat) * tau
        self.dt_hat = float(dt_hat)
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self.t = 0.0
        self.Kf = np.ascontiguousarray(self.K)  # (N+1, n): w at all nodes from the unknowns
        self._G12 = self.lub.G / (12.0 * self.lub.mobility.viscosity)
        # from rest: p = 0, except a rigid wall on an infinitely stiff spring, whose pressure
        # follows the motor instantly (L(h) p = -A V)
        self._p = np.zeros(self.n)
        v = self.drive_velocity
        if scenario.coating.model == "rigid" and self.inv_k == 0.0 and v != 0.0:
            self._p = self._reynolds_with_spring(self.gap(0.0, self._p), -self.A * v, self.dt)
        self._last = None  # (t_old, t_new, p_old, p_new) of the last step
        self._p_prev = None  # p^{n-1} and the step that led to p^n (extrapolated guess)
        self._dt_prev = None
        self.stats = dict(steps=0, rejected_steps=0, iterations=0, max_step_iterations=0,
                          unconverged_steps=0, lu_decompositions=0, error_estimate=0.0,
                          method="picard", relaxation=self.relaxation, dt=self.dt,
                          dt_hat=self.dt_hat, tol=self.tol, final_mix=self._omega)

    # ------------------------------------------------------------------ interface
    @property
    def pressure(self) -> np.ndarray:
        return self._p.copy()

    @property
    def state_vector(self) -> np.ndarray:
        """The unknowns (the nodal pressures: this scheme has no surface forces)."""
        return self._p.copy()

    def _discontinuity(self, jump: float) -> None:
        """A drive change (the model's drive keeps the motor program): do not extrapolate the
        iteration's first guess across it."""
        self._p_prev = None

    def get_state(self):  # pragma: no cover - not offered by this method
        raise NotImplementedError("PicardSolver has no serialisable state")

    def set_state(self, st):  # pragma: no cover
        raise NotImplementedError("PicardSolver has no serialisable state")

    # ------------------------------------------------------------------ one step
    def _conductances(self, h: np.ndarray) -> np.ndarray:
        """Face conductances ``G m(h_f)`` of :class:`LubricationOperator` (no-slip fast path:
        the same arithmetic without the derivative)."""
        mob = self.lub.mobility
        if mob.slip_length != 0.0:
            return self.lub.face_coefficients(h)[0]
        H = 0.5 * (h[:-1] + h[1:]) - self.lub.face_shift + mob.shifted_plane
        return self._G12 * (H * H * H)

    def _tridiagonal(self, h: np.ndarray) -> np.ndarray:
        """Banded storage of ``L(h)`` (face mobilities of ``h``)."""
        cond = self._conductances(h)
        n = self.n
        ab = np.empty((3, n))
        ab[0, 0] = 0.0
        ab[0, 1:] = cond[:-1]
        ab[1] = -cond
        ab[1, 1:] -= cond[:-1]
        ab[2, :-1] = cond[:-1]
        ab[2, -1] = 0.0
        return ab

    def _reynolds_with_spring(self, h_mob: np.ndarray, b: np.ndarray, dt: float) -> np.ndarray:
        """Solve ``L(h_mob) p - (A/(k dt)) 1 W^T p = b`` (tridiagonal + rank one, LAPACK
        gtsv; Sherman-Morrison for the spring column)."""
        cond = self._conductances(h_mob)
        off = cond[:-1]
        diag = -cond
        diag[1:] -= off
        if self.inv_k == 0.0:
            rhs = b[:, None]
        else:
            rhs = np.empty((self.n, 2), order="F")
            rhs[:, 0] = b
            rhs[:, 1] = self.A * (self.inv_k / dt)
        _, _, _, x, info = _gtsv(off, diag, off.copy(), rhs, overwrite_b=True)
        if info != 0:
            raise DrainageSolverError(f"picard: singular Reynolds matrix (gtsv info {info})")
        if self.inv_k == 0.0:
            return x[:, 0]
        y, z = x[:, 0], x[:, 1]
        return y + z * ((self.W @ y) / (1.0 - self.W @ z))

    def _guess(self, dt: float) -> np.ndarray:
        p = self._p
        if self._p_prev is None:
            return p.copy()
        return p + (dt / self._dt_prev) * (p - self._p_prev)

    def _solve_fixed_point(self, t_new: float, dt: float, h_old: np.ndarray,
                           p_guess: np.ndarray):
        hb = self.base_gap - self.motor_position(t_new)
        w_g = self.Kf @ p_guess
        s_g = self.inv_k * float(self.W @ p_guess)
        A_dt = self.A / dt
        adaptive = self.relaxation == "adaptive"
        # the coupling K L^-1 A/dt scales like 1/dt: a shortened step (landing on the motor
        # stop or the end time) starts from the carried mix scaled by dt/dt_full
        scale = min(1.0, dt / self.dt) if adaptive else 1.0
        omega = self._omega * scale
        best = None  # (w_g, s_g, w_c, s_c) of the last admissible estimate
        d_prev = None
        quiet = 0
        res = math.inf
        p = p_guess
        it = 0
        for it in range(1, self.max_iter + 1):  # noqa: B007 (the count is returned)
            h_g = hb + w_g + s_g
            ok = bool(np.all(h_g + self.hs > 0))
            if ok:
                with np.errstate(all="ignore"):
                    p = self._reynolds_with_spring(h_g, A_dt * (hb + w_g - h_old)[:-1], dt)
                    w_c = self.Kf @ p
                    s_c = self.inv_k * float(self.W @ p)
                    d = w_c + s_c - w_g - s_g  # h_calc - h_estimate
                    res = float(np.max(np.abs(d)))
                ok = math.isfinite(res)
            if ok and res < self.tol:
                break
            if not ok:
                if not adaptive or best is None:
                    raise DrainageSolverError(
                        f"picard: the gap estimate at t = {t_new:.6g} s left the model "
                        f"(h + h_s <= 0 or non-finite; relaxation {self.relaxation}, "
                        f"mix {omega:.3g})")
                # diverged out of the model: back to the last admissible estimate, damp hard
                omega *= 0.5
                w_b, s_b, w_cb, s_cb = best
                w_g = w_b + omega * (w_cb - w_b)
                s_g = s_cb
                d_prev = None
                continue
            best = (w_g, s_g, w_c, s_c)
            if adaptive:
                if d_prev is not None and float(d @ d_prev) < 0.0:
                    # the update reversed direction (oscillation): more damping
                    omega *= _DAMP
                    quiet = 0
                else:
                    quiet += 1
                    if quiet > _QUIET_ITERATIONS:
                        omega = min(1.0, omega / _DAMP)
                        quiet = 0
                d_prev = d
            w_g = w_g + omega * (w_c - w_g)
            s_g = s_c
        self._omega = min(1.0, omega / scale) if adaptive else omega
        return p, it, res

    def _solve_coupled(self, t_new: float, dt: float, h_old: np.ndarray, p_guess: np.ndarray):
        hb = self.base_gap - self.motor_position(t_new)
        A_dt = self.A / dt
        M0 = A_dt[:, None] * self.C
        rhs = A_dt * (h_old - hb)[:-1]
        h_m = hb + self.C_full @ p_guess
        res = math.inf
        p = p_guess
        it = 0
        for it in range(1, self.max_iter + 1):  # noqa: B007 (the count is returned)
            if not np.all(h_m + self.hs > 0):
                raise DrainageSolverError(
                    f"picard: the estimated gap at t = {t_new:.6g} s is not admissible")
            ab = self._tridiagonal(h_m)
            M = M0.copy()
            idx = np.arange(self.n)
            M[idx, idx] -= ab[1]
            M[idx[:-1], idx[:-1] + 1] -= ab[0, 1:]
            M[idx[1:], idx[1:] - 1] -= ab[2, :-1]
            p = lu_solve(lu_factor(M, check_finite=False), rhs, check_finite=False)
            self.stats["lu_decompositions"] += 1
            h_c = hb + self.C_full @ p
            res = float(np.max(np.abs(h_c - h_m)))
            h_m = h_c
            if res < self.tol:
                break
        return p, it, res

    def _step_to(self, t_new: float) -> None:
        t_old = self.t
        dt = t_new - t_old
        h_old = self.gap(t_old, self._p)
        guess = self._guess(dt)
        solve = self._solve_coupled if self.relaxation == "coupled" else self._solve_fixed_point
        p, it, res = solve(t_new, dt, h_old, guess)
        st = self.stats
        st["steps"] += 1
        st["iterations"] += it
        st["max_step_iterations"] = max(st["max_step_iterations"], it)
        st["error_estimate"] = max(st["error_estimate"], res / self.tol)
        if not res < self.tol:
            st["unconverged_steps"] += 1
        st["final_mix"] = self._omega
        self._last = (t_old, t_new, self._p.copy(), p.copy())
        self._p_prev, self._dt_prev = self._p, dt
        self._p = p
        self.t = t_new

    def _interp(self, t: float) -> np.ndarray:
        t0, t1, p0, p1 = self._last
        if t == t1:
            return p1.copy()
        a = (t - t0) / (t1 - t0)
        return (1.0 - a) * p0 + a * p1

    def _check_contact(self) -> bool:
        if self.contact is not None or self._last is None:
            return False
        found = self._locate_contact(self._last[0], self._last[1], self._p, self._interp)
        if found is None:
            return False
        t_c, p_c = found
        if self.on_contact == "stop":
            self.t = t_c
            self._p = p_c
            self.terminated = True
            return True
        return False

    def integrate(self, t_end: float, t_eval=None, callback=None):
        """Fixed steps on ``t_k = k dt`` (the last one shortened to land on ``t_end``);
        pressures at ``t_eval`` by linear interpolation (consistent with backward Euler)."""
        t_end = float(t_end)
        if not t_end >= self.t:
            raise ValueError(f"cannot integrate backwards: t = {t_end} < current {self.t}")
        te = np.asarray([] if t_eval is None else t_eval, dtype=float)
        out_t, out_p = [], []
        j = 0
        while j < te.size and te[j] <= self.t:
            if te[j] == self.t:
                out_t.append(te[j])
                out_p.append(self._p.copy())
            j += 1
        sliver = 1e-9 * self.dt
        while not self.terminated and self.t < t_end:
            # next point of the fixed grid t_k = k dt strictly after t (t itself may be a
            # grid point up to rounding, or a break such as the motor stop)
            k = math.floor(self.t / self.dt + 1e-9) + 1
            t_next = k * self.dt
            t_new = t_end if t_next >= t_end - sliver else t_next
            self._step_to(t_new)
            stop = self._check_contact()
            while j < te.size and te[j] <= self.t:
                out_t.append(te[j])
                out_p.append(self._interp(te[j]) if te[j] != self.t else self._p.copy())
                j += 1
            if callback is not None:
                callback(self.t, t_end)
            if stop:
                break
        return np.array(out_t), np.array(out_p).reshape(len(out_t), self.n)


def simulate_picard(scenario, *, n_nodes: int = PAPER_NODES, dt_hat: float = PAPER_DT_HAT,
                    tol: float = PAPER_TOL, max_iter: int = 10000,
                    relaxation: str | float = "adaptive", initial_mix: float = 0.1,
                    progress=None, track_shape: bool = False, keep_gaps: bool = False):
    """Run ``scenario`` with the paper's algorithm (module doc); returns a
    :class:`~drainage_model.solver.result.Result` like
    :func:`~drainage_model.solver.simulation.simulate`.

    ``stats`` adds ``method = "picard"``, ``iterations`` (all fixed-point iterations),
    ``max_step_iterations``, ``unconverged_steps``, ``dt`` (s), ``relaxation``, ``final_mix``,
    and ``setup_time`` (grid + elastic matrix); ``wall_time`` includes the set-up.
    """
    wall0 = _time.perf_counter()
    sol = PicardSolver(scenario, n_nodes=n_nodes, dt_hat=dt_hat, tol=tol, max_iter=max_iter,
                       relaxation=relaxation, initial_mix=initial_mix)
    setup = _time.perf_counter() - wall0
    res = run_protocol(scenario, sol, wall0=wall0, setup_time=setup, progress=progress,
                       track_shape=track_shape, keep_gaps=keep_gaps)
    if keep_gaps:  # nodal gaps at every output time, for error measurements
        res.extra["gap_r"] = sol.grid.r.copy()
    return res
