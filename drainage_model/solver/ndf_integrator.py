"""The time integrator: variable-order (1-5), variable-step NDF/BDF with a Newton corrector.

Shampine & Reichelt 1997 (the ode15s family) in scipy's ``integrate._ivp.bdf`` backward-
difference form (:mod:`~drainage_model.solver.bdf_tables`), for the model's constant,
possibly singular mass matrix: ``M y' = f(t, y)``. Full Newton on the model's dense Jacobian,
its LU reused across steps while Newton converges (as SUNDIALS IDA: while ``c`` stays within
``LU_REUSE_MIN..LU_REUSE_MAX`` of the ``c`` it was built with, the correction rescaled by
``2/(1 + c_LU/c)``). The local error is controlled on the gap,
``|err h_i| <= atol + rtol (h_i + h_s)`` in the max norm (``err h = C err y``), and on the
pressure, ``|err p_i| <= max(rtol, 1e-6) max(max |p|, peak |p| so far, 3 eta R V/(h0 + h_s)^2)``,
which keeps the force controlled where the gap barely feels the pressure (``C p << rtol h``).

Step contract (cf. scipy ``OdeSolver``): the integrator owns ``t``, the history ``D`` (its
``D[0]`` is the state at ``t``), the order, the step size and the counters (``stats``).
:meth:`NDFIntegrator.step` makes exactly one accepted step towards ``t_bound`` (landing on it,
never beyond) or raises :class:`~drainage_model.solver.errors.DrainageSolverError` when the
step size collapses; :meth:`NDFIntegrator.dense` evaluates the last step's interpolating
polynomial anywhere in it; :meth:`NDFIntegrator.restart` drops the history (order 1) after a
discontinuity. Events are the driver's business (:mod:`~drainage_model.solver.stepper`).
"""

from __future__ import annotations

import math

import numpy as np

from . import bdf_tables as bt
from .errors import DrainageSolverError
from .film_model import DrainageModel, ErrorScales
from .lapack import dgetrf, dgetrs  # not scipy.linalg: its import costs ~0.25 s

NEWTON_MAXITER = 4
# The LU of C - c J is kept while c stays within this ratio of the c it was built with (as
# SUNDIALS IDA does); the Newton correction is then rescaled by 2/(1 + c_LU/c).
LU_REUSE_MIN, LU_REUSE_MAX = 0.6, 1.0 / 0.6
MIN_FACTOR = 0.2
# The error test (and Newton) also bound the pressure, relative to max(max |p|, p_ref), so that
# the force is controlled where C p << rtol h (large gaps with a stiff spring; prescribed motion
# into a stiff coating). Its relative tolerance is never below 1e-6: the pressure solve cannot
# attain much better at the film contrasts of a closing film (measured: 1e-8 makes Newton stall
# on rounding at h(0) = 0.08 nm, (h_max/h_min)^3 ~ 1e18, rigid sphere on the spring, hs = 0),
# and 1e-6 of the force is far below what a surface-force experiment resolves.
RTOL_PRESSURE_MIN = 1e-6
MAX_FACTOR = 10.0

#: the counters of :attr:`NDFIntegrator.stats`, in order (also the state's ``stats`` array)
STAT_KEYS = ("steps", "rejected_steps", "newton_iterations", "nfev", "njev",
             "lu_decompositions", "error_estimate")


def lu_factor(a: np.ndarray):
    """LAPACK getrf without scipy's wrapper checks (they cost ~20 % of a run at N ~ 200)."""
    lu, piv, info = dgetrf(a, overwrite_a=True)
    if info < 0:
        raise ValueError(f"dgetrf: illegal argument {-info}")
    return lu, piv  # info > 0 (exactly singular): Newton fails and the step is reduced


def lu_solve(lu_piv, b: np.ndarray) -> np.ndarray:
    x, info = dgetrs(lu_piv[0], lu_piv[1], b)
    if info != 0:
        raise ValueError(f"dgetrs: illegal argument {-info}")
    return x


class NDFIntegrator:
    """NDF/BDF stepping of a :class:`~drainage_model.solver.film_model.DrainageModel` (module
    doc). ``stats`` is the counters dict (shared with the model's evaluation counts)."""

    def __init__(self, model: DrainageModel, *, rtol: float, atol: float, max_step: float,
                 stats: dict, y0: np.ndarray):
        self.model = model
        self.rtol = rtol
        self.atol = atol
        #: largest time step (s)
        self.max_step = max_step
        self.stats = stats
        self.rtol_pressure = max(rtol, RTOL_PRESSURE_MIN)
        self.newton_tol = max(10 * np.finfo(float).eps / rtol, min(0.03, rtol**0.5))
        self.t = 0.0
        self.D = np.zeros((bt.MAX_ORDER + 3, model.n_state))
        self.D[0] = y0
        self.order = 1
        self.n_equal = 0
        self.J: np.ndarray | None = None
        self.jac_current = False
        self.LU = None
        self.c_LU = 0.0
        V = model.speed_scale
        #: the speed scale of the velocity tolerance (free sphere)
        self.u_ref = V
        tau = (model.h0 + model.hs) / V if V > 0 else 1.0
        self.h_abs = 1e-4 * tau * math.sqrt(rtol)
        self.last = None  # (t_old, t_new, h, order, D) of the last accepted step
        # floor of the pressure tolerance: max |p| over the accepted steps, and at least the
        # Reynolds pressure of the scenario's drive velocity (the FMU may start at V = 0)
        self.p_peak = model.pressure_per_velocity * V
        self.u_peak = abs(model.initial_velocity)

    # ------------------------------------------------------------------ tolerances
    def _h_scale(self, h: np.ndarray) -> np.ndarray:
        return self.atol + self.rtol * np.maximum(h + self.model.hs, 0.0)

    def _p_scale(self, p_max: float) -> float:
        """Pressure tolerance ``max(rtol, RTOL_PRESSURE_MIN) max(p_max, p_peak, p_V)``
        (``p_max = max |p|``): relative to the pressure, floored by the largest pressure of the
        run so far (a pressure decaying through zero, e.g. a hold after retraction, needs an
        absolute floor) and by ``p_V = 3 eta R |V| / (h0 + h_s)^2``, the Reynolds central
        pressure at the start of an approach, for the current and the scenario's V (inf: no
        pressure term while there has been neither pressure nor drive)."""
        drive = self.model.drive
        speed = abs(drive.effective_velocity()) + drive.oscillation_speed()
        p_ref = max(p_max, self.p_peak, self.model.pressure_per_velocity * speed)
        return self.rtol_pressure * p_ref if p_ref > 0 else math.inf

    def _u_scale(self) -> float:
        """Tolerance on a free sphere's velocity: rtol of the largest speed so far (at least
        the initial or settling speed)."""
        return self.rtol * max(self.u_peak, self.u_ref) + self.atol * 1e-3

    def _scales(self, y: np.ndarray, h: np.ndarray):
        """``(ErrorScales, max |p|)`` of the state ``y`` with gap ``h``."""
        p_max, dpi = self.model.film_pressure_max(y, h)
        u = self._u_scale() if self.model.free else math.inf
        return ErrorScales(self._h_scale(h), self._p_scale(p_max), u, dpi), p_max

    # ------------------------------------------------------------------ history
    def restart(self) -> None:
        """Drop the history after a discontinuity: order 1 from the current state."""
        self.order = 1
        self.D[1:] = 0.0
        self.n_equal = 0
        self.LU = None
        self.last = None

    def dense(self, t: float) -> np.ndarray:
        """State at ``t`` inside the last accepted step (BDF interpolating polynomial)."""
        t_old, t_new, h, order, D = self.last
        if t == t_new:
            return D[0].copy()
        w = bt.dense_weights(t, t_new, h, order)
        return D[0] + w @ D[1:order + 1]

    # ------------------------------------------------------------------ Newton
    def _fresh_jacobian(self, t: float, p: np.ndarray) -> bool:
        """Jacobian at the trial point (LU invalidated); False (and no Jacobian kept) when the
        point left the model (h + hs <= 0 makes it NaN): the caller then shrinks the step."""
        J = self.model.newton_jacobian(t, p)
        self.LU = None
        if not np.all(np.isfinite(J)):
            self.J = None
            self.jac_current = False
            return False
        self.J = J
        self.jac_current = True
        return True

    def newton(self, t_new, y_pred, h_pred, c, psi, scales: ErrorScales):
        """Simplified Newton on the NDF corrector ``M (d + psi) = c f(y_pred + d)`` for every
        model variant (the model's corrector says how a correction moves the state and the
        gap); returns ``(converged, iterations, y, d, h, C d)`` with ``h`` the gap at ``y``
        and ``C d`` the gap change of the correction ``d``."""
        model = self.model
        n, ny = model.n, model.n_y
        corr = model.corrector(c, y_pred, h_pred, psi)
        y, d, h, Cd = corr.y, corr.d, corr.h, corr.Cd
        extra = model.mass_extra
        dy_norm_old = None
        converged = False
        k = 0
        # A trial point may leave the model (h + hs <= 0: NaN mobility) or meet a singular
        # iteration matrix near a closed film: both are a failed iteration, never an error
        # (one errstate for the whole loop: entering one costs as much as an iteration's
        # ufuncs at a few hundred nodes).
        with np.errstate(all="ignore"):
            for k in range(NEWTON_MAXITER):
                f = model.newton_rhs(t_new, y, h)
                if not np.isfinite(f).all():
                    break
                Md = Cd[:n] if extra is None else np.concatenate(
                    (Cd[:n], extra * d[n:ny]))  # M d: the gap rows are G d
                dy = lu_solve(self.LU, c * f - corr.Mpsi - Md)
                if c != self.c_LU:
                    dy *= 2.0 / (1.0 + self.c_LU / c)
                dy_full, Cdy_full = corr.expand(dy)
                if not corr.finite(dy, Cdy_full):
                    break
                dy_norm = model.error_norm(dy_full, scales, Cdy_full)
                rate = None if dy_norm_old is None else dy_norm / dy_norm_old
                if rate is not None and (rate >= 1 or
                                         rate**(NEWTON_MAXITER - k) / (1 - rate) * dy_norm
                                         > self.newton_tol):
                    break
                y += dy_full
                d += dy_full
                Cd += Cdy_full
                h += Cdy_full
                if dy_norm == 0 or (rate is not None and rate / (1 - rate) * dy_norm
                                    < self.newton_tol):
                    converged = True
                    break
                dy_norm_old = dy_norm
        self.stats["newton_iterations"] += k + 1
        # a converged point with a closed film (h + hs <= 0) is not accepted
        if converged and h.min() + model.hs <= 0:
            converged = False
        return converged, k + 1, y, d, h, Cd

    def _correct(self, t_new: float, h: float, y_pred, h_pred):
        """Solve the corrector of a step of size ``h`` to ``t_new`` (a fresh Jacobian if the
        kept one fails); ``None`` if Newton failed, else ``(iterations, y, d, h, C d)``."""
        D, order = self.D, self.order
        psi = D[1:order + 1].T @ bt.GAMMA[1:order + 1] / bt.ALPHA[order]
        c = h / bt.ALPHA[order]
        while True:
            if self.J is None:
                if not self._fresh_jacobian(t_new, y_pred):
                    return None
            if self.LU is None or not (LU_REUSE_MIN < c / self.c_LU < LU_REUSE_MAX):
                self.LU = lu_factor(self.model.iteration_matrix(c, self.J))
                self.c_LU = c
                self.stats["lu_decompositions"] += 1
            converged, n_iter, y_new, d, h_new, Cd = self.newton(
                t_new, y_pred, h_pred, c, psi, self._scales(y_pred, h_pred)[0])
            if converged:
                return n_iter, y_new, d, h_new, Cd
            if self.jac_current or not self._fresh_jacobian(t_new, y_pred):
                return None

    def _reject(self, factor: float) -> float:
        bt.change_differences(self.D, self.order, factor)
        self.n_equal = 0
        self.stats["rejected_steps"] += 1
        return factor

    # ------------------------------------------------------------------ one step
    def step(self, t_bound: float) -> None:
        """One accepted step towards ``t_bound`` (never beyond it)."""
        t = self.t
        D = self.D
        order = self.order
        h_abs = self.h_abs
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        clipped_from = None
        while True:
            if h_abs < min_step:
                from .diagnostics import film_diagnosis

                y = self.D[0]
                raise DrainageSolverError(
                    f"step size {h_abs:.3g} s fell below the minimum at t = {t:.9g} s "
                    f"(min gap {float(np.min(self.model.gap(t, y))) * 1e9:.4g} nm)"
                    f"{film_diagnosis(self.model, t, y)}")
            t_new = t + h_abs
            if t_new > t_bound - 0.05 * h_abs:
                # land exactly on t_bound (stretch by <= 5 % to avoid a sliver step)
                if clipped_from is None:
                    clipped_from = h_abs
                new_h = t_bound - t
                bt.change_differences(D, order, new_h / h_abs)
                self.n_equal = 0
                h_abs = new_h
                t_new = t_bound
            h = t_new - t
            y_pred = D[:order + 1].sum(axis=0)
            h_pred = self.model.gap(t_new, y_pred)
            result = self._correct(t_new, h, y_pred, h_pred)
            if result is None:
                h_abs *= self._reject(0.5)
                self.LU = None
                continue
            n_iter, y_new, d, h_new, Cd = result
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
            scales, p_max = self._scales(y_new, h_new)
            err_const = bt.ERROR_CONST[order]
            err_norm = self.model.error_norm(err_const * d, scales, err_const * Cd)
            if err_norm > 1:
                h_abs *= self._reject(max(MIN_FACTOR,
                                          safety * err_norm ** (-1 / (order + 1))))
                continue
            break
        self._accept(t, t_new, h, d, y_new, p_max, err_norm)
        self.h_abs = h_abs
        self._adapt(safety, scales, err_norm, clipped_from)

    def _accept(self, t_old, t_new, h, d, y_new, p_max, err_norm) -> None:
        """Update the history with the accepted correction ``d``."""
        D, order = self.D, self.order
        self.stats["steps"] += 1
        self.p_peak = max(self.p_peak, p_max)
        if self.model.free:
            self.u_peak = max(self.u_peak, abs(float(y_new[self.model.n + 1])))
        self.stats["error_estimate"] = max(self.stats["error_estimate"], err_norm)
        self.jac_current = False
        self.n_equal += 1
        self.t = t_new
        D[order + 2] = d - D[order + 1]
        D[order + 1] = d
        for i in reversed(range(order + 1)):
            D[i] += D[i + 1]
        self.last = (t_old, t_new, h, order, D[:order + 1].copy())

    def _adapt(self, safety: float, scales: ErrorScales, err_norm: float,
               clipped_from: float | None) -> None:
        """Choose the next order and step size (after ``order + 1`` equal steps), or resume
        the natural size after a step shortened to land on its bound."""
        D, order, h_abs = self.D, self.order, self.h_abs
        norm = self.model.error_norm
        if self.n_equal >= order + 1:
            err_m = (norm(bt.ERROR_CONST[order - 1] * D[order], scales)
                     if order > 1 else np.inf)
            err_p = (norm(bt.ERROR_CONST[order + 1] * D[order + 2], scales)
                     if order < bt.MAX_ORDER else np.inf)
            norms = np.array([err_m, err_norm, err_p])
            with np.errstate(divide="ignore"):
                factors = norms ** (-1.0 / np.arange(order, order + 3))
            order += int(np.argmax(factors)) - 1
            factor = min(MAX_FACTOR, safety * float(np.max(factors)),
                         self.max_step / self.h_abs)
            self.order = order
            self.h_abs *= factor
            bt.change_differences(D, order, factor)
            self.n_equal = 0
        elif clipped_from is not None and clipped_from > h_abs:
            # the step was shortened only to land on t_bound: resume the natural size
            factor = min(clipped_from / h_abs, MAX_FACTOR, self.max_step / h_abs)
            self.h_abs *= factor
            bt.change_differences(D, order, factor)
            self.n_equal = 0

    # ------------------------------------------------------------------ serialisation
    def get_state(self) -> dict[str, np.ndarray]:
        """The integrator's state as numpy arrays (:meth:`set_state` restores it)."""
        model = self.model
        last = self.last
        st = {
            "t": np.array(self.t),
            "D": self.D.copy(),
            "order": np.array(self.order),
            "n_equal": np.array(self.n_equal),
            "h_abs": np.array(self.h_abs),
            "p_peak": np.array(self.p_peak),
            "jac_current": np.array(self.jac_current),
            "stats": np.array([float(self.stats[k]) for k in STAT_KEYS]),
            "has_J": np.array(self.J is not None),
            "J": (self.J.copy() if self.J is not None and model.layer is None
                  else np.zeros((0, 0))),
            "has_LU": np.array(self.LU is not None),
            "c_LU": np.array(self.c_LU),
            "LU": self.LU[0].copy() if self.LU is not None else np.zeros((0, 0)),
            "piv": self.LU[1].copy() if self.LU is not None else np.zeros(0, dtype=np.int32),
            "has_last": np.array(last is not None),
            "last_t": np.array(last[:3] if last else [np.nan] * 3, dtype=float),
            "last_order": np.array(last[3] if last else 0),
            "last_D": last[4].copy() if last else np.zeros((0, model.n_state)),
            "u_peak": np.array(self.u_peak),
        }
        if model.layer is not None:  # the Jacobian's tridiagonal parts (fixed shape)
            st["ve_J"] = self.J.copy() if self.J is not None else np.zeros((6, model.n))
        return st

    def set_state(self, st: dict[str, np.ndarray]) -> None:
        """Restore :meth:`get_state` (shapes are checked)."""
        model = self.model
        if st["D"].shape != self.D.shape:
            raise ValueError("state array D has the wrong shape")
        self.t = float(st["t"])
        self.D = np.array(st["D"], dtype=float)
        self.order = int(st["order"])
        self.n_equal = int(st["n_equal"])
        self.h_abs = float(st["h_abs"])
        self.p_peak = float(st["p_peak"])
        self.jac_current = bool(st["jac_current"])
        self.u_peak = float(st["u_peak"])
        for k, v in zip(STAT_KEYS, st["stats"], strict=True):
            self.stats[k] = float(v) if k == "error_estimate" else int(v)
        if bool(st["has_J"]) and model.layer is not None:
            if st["ve_J"].shape != (6, model.n):
                raise ValueError("state array ve_J has the wrong shape")
            self.J = np.array(st["ve_J"], dtype=float)
        elif bool(st["has_J"]):
            if st["J"].shape != model.newton_jacobian_shape:
                raise ValueError("state array J has the wrong shape")
            self.J = np.array(st["J"], dtype=float)
        else:
            self.J = None
        if bool(st["has_LU"]):
            if st["LU"].shape != (model.n_y, model.n_y) or st["piv"].shape != (model.n_y,):
                raise ValueError("state arrays LU/piv have the wrong shape")
            self.LU = (np.array(st["LU"], dtype=float), np.array(st["piv"], dtype=np.int32))
            self.c_LU = float(st["c_LU"])
        else:
            self.LU = None
        if bool(st["has_last"]):
            lt = st["last_t"]
            self.last = (float(lt[0]), float(lt[1]), float(lt[2]), int(st["last_order"]),
                         np.array(st["last_D"], dtype=float))
        else:
            self.last = None
