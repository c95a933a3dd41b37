"""The stepping solver: one object the CLI, the FMUs and the benchmarks drive (the driver).

:class:`DrainageSolver` builds the model (:mod:`~drainage_model.solver.film_model`: state
layout, gap, Reynolds residual and Jacobian, with the free-sphere and viscoelastic variants),
the NDF integrator (:mod:`~drainage_model.solver.ndf_integrator`) and drives them: it steps,
locates the events between steps (contact, snap, collapse:
:mod:`~drainage_model.solver.contact_events`), restarts the integrator at the motor's
breakpoints (:mod:`~drainage_model.solver.motor_drive`), integrates a free sphere's energy
budget, and serialises the integrator's and the drive's state for the FMUs.

Construction builds and runs nothing (cf. scipy's ``OdeSolver`` and SUNDIALS' setup calls):
``DrainageSolver(scenario, plan)`` on a
:class:`~drainage_model.solver.numerics_plan.NumericsPlan`, ``DrainageSolver(scenario,
grid=..., rtol=...)`` on a grid of the caller's own, or ``DrainageSolver(scenario)`` when an
explicit ``numerics.radial_nodes`` fixes the grid. The grid that meets ``numerics.accuracy``
comes from a pilot pair of runs, which belongs to the plan: :meth:`DrainageSolver.planned`
makes the plan (:func:`~drainage_model.solver.numerics_plan.plan_numerics`, cached by
:mod:`~drainage_model.solver.plan_cache`) and then constructs; the FMUs, their direct
references and :func:`~drainage_model.solver.simulation.simulate` build that way, so one
scenario gives them the same grid bit for bit.

Contract (cf. scipy ``OdeSolver``):

* ``advance_to(t)`` integrates from ``self.t`` to exactly ``t`` (``t >= self.t``). It returns
  early only at a terminal contact event (``numerics.on_contact = "stop"``): then ``self.t`` is
  the contact time and ``self.contact`` describes it.
* ``set_drive_velocity(v)`` / ``set_motor_stop(flag)`` may be called between calls; a change
  is a discontinuity, and the integrator restarts from the current state at order 1.
* ``get_state()`` returns every piece of internal state as numpy arrays; ``set_state()``
  restores it so that the continuation is bit-identical.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..physics.elastic_operator import elastic_matrix_for
from ..physics.radial_grid import RadialGrid
from . import contact_events as ev
from .blas_threads import limit_blas_threads
from .diagnostics import Outputs, power
from .errors import DrainageSolverError
from .film_model import VDW_CONTACT_GAP, DrainageModel
from .ndf_integrator import NDFIntegrator
from .numerics_plan import (  # noqa: F401  (default_grid re-exported)
    NumericsPlan,
    default_grid,
    explicit_plan,
    plan_numerics,
    rtol_for,
)
from .result import ContactEvent
from .solver_base import SolverBase

__all__ = ["DrainageSolver", "DrainageSolverError", "Outputs", "VDW_CONTACT_GAP",
           "default_grid"]

STATE_VERSION = 3
#: the keys of :meth:`DrainageSolver.get_state`, in order (``ve_J``: viscoelastic only)
STATE_KEYS = ("version", "n", "t", "D", "order", "n_equal", "h_abs", "p_peak", "V", "stopped",
              "t_seg", "x_seg", "terminated", "jac_current", "has_contact", "contact", "stats",
              "has_J", "J", "has_LU", "c_LU", "LU", "piv", "has_last", "last_t", "last_order",
              "last_D", "u_peak", "energy", "rebound", "ve_J")


class DrainageSolver(SolverBase):
    """Adaptive implicit integrator of the stratified EHD drainage model (see module doc)."""

    def __init__(self, scenario, plan: NumericsPlan | None = None, *,
                 grid: RadialGrid | None = None, elastic_matrix: np.ndarray | None = None,
                 rtol: float | None = None, max_step: float | None = None,
                 model_type: Callable[..., DrainageModel] = DrainageModel):
        """Build the model and the integrator; run nothing (module doc, "Construction").

        ``plan``: the grid, rtol and largest step to use (``self.plan``); ``grid`` with
        optional ``rtol`` (else :func:`rtol_for`) and ``max_step`` (else unlimited): a grid
        of the caller's own (``self.plan`` is None). With neither, an explicit
        ``numerics.radial_nodes`` gives :func:`explicit_plan`; an automatic one needs the
        accuracy plan's pilot pair, so it is refused: build with :meth:`planned`.
        ``elastic_matrix``: the grid's matrix if the caller has it. ``model_type``: builds
        the model from ``(scenario, grid, elastic_matrix, counters)``, e.g. a
        :class:`DrainageModel` subclass (a test harness replacing a force law or the layer's
        load)."""
        limit_blas_threads()
        self.plan = _plan_of(scenario, plan, grid, rtol, max_step)
        if self.plan is not None:
            grid, rtol, max_step = self.plan.grid, self.plan.rtol, self.plan.max_step
        K = elastic_matrix if elastic_matrix is not None else elastic_matrix_for(scenario, grid)
        self.stats = dict(steps=0, rejected_steps=0, newton_iterations=0, nfev=0, njev=0,
                          lu_decompositions=0, error_estimate=0.0)
        model = model_type(scenario, grid, K, self.stats)
        super().__init__(model)
        self.rtol = rtol if rtol is not None else rtol_for(scenario)
        self.integrator = NDFIntegrator(
            model, rtol=self.rtol, atol=self.atol,
            max_step=math.inf if max_step is None else float(max_step), stats=self.stats,
            y0=model.initial_state())

    @classmethod
    def planned(cls, scenario, **options) -> DrainageSolver:
        """The solver on the plan that meets ``numerics.accuracy``: :func:`plan_numerics`
        (the pilot pair, or its cache; :func:`explicit_plan` for an explicit
        ``numerics.radial_nodes``), then the constructor. ``options``: ``elastic_matrix``,
        ``model_type`` (the pilots always run the plain model, so the plan, and the cache,
        depend on the scenario alone)."""
        return cls(scenario, plan_numerics(scenario, DrainageSolver), **options)

    # ------------------------------------------------------------------ state at t
    @property
    def t(self) -> float:
        return self.integrator.t

    @t.setter
    def t(self, value: float) -> None:
        self.integrator.t = value

    @property
    def max_step(self) -> float:
        """Largest time step (s): the accuracy plan's floor on the step count, else inf."""
        return self.integrator.max_step

    @property
    def state_vector(self) -> np.ndarray:
        """The unknowns ``y`` at :attr:`t`: the total normal stress ``sigma = p + Pi(h)`` at
        the nodes (``p`` alone without surface forces), then ``Y, U`` for a free sphere, then
        a viscoelastic layer's ``q_k``; what :meth:`gap`, :meth:`outputs_at` and
        :meth:`profile_at` take."""
        return self.integrator.D[0].copy()

    # ------------------------------------------------------------------ discontinuities
    def _discontinuity(self, jump: float) -> None:
        model, ig = self.model, self.integrator
        if self.algebraic:
            ig.D[0] = model.algebraic_pressure(self.t)
            return
        ig.restart()
        layer = model.layer
        if layer is not None and layer.chain.j0 == 0.0 and not self.free and not self.inv_k:
            ig.D[0, :self.n] = model.consistent_stress(self.t, ig.D[0])
        hmin = float(np.min(self.gap(self.t, ig.D[0]))) + self.hs
        ig.h_abs = min(ig.h_abs, 1e-4 * max(hmin, self.atol) / jump * math.sqrt(self.rtol)
                       * 1e2)

    # ------------------------------------------------------------------ driving
    def integrate(self, t_end: float, t_eval=None, callback=None):
        """Advance to ``t_end`` (exactly); return the states at the sorted ``t_eval`` times
        in ``(self.t, t_end]`` reached before a terminal event, as ``(times, Y)``."""
        t_end = float(t_end)
        if not math.isfinite(t_end):
            raise ValueError(f"t = {t_end} s is invalid: must be a finite time >= {self.t} s")
        if not t_end >= self.t:
            raise ValueError(f"cannot integrate backwards: t = {t_end} < current {self.t}")
        te = np.asarray([] if t_eval is None else t_eval, dtype=float)
        if te.size and (not np.all(np.isfinite(te)) or np.any(np.diff(te) < 0)):
            raise ValueError("t_eval must be finite and sorted in increasing order")
        ig = self.integrator
        out_t, out_p = [], []
        j = 0
        while j < te.size and te[j] <= self.t:
            if te[j] == self.t:
                out_t.append(te[j])
                out_p.append(ig.D[0].copy())
            j += 1
        if self.terminated:
            return np.array(out_t), np.array(out_p).reshape(len(out_t), self.n_state)
        if self.algebraic:
            return self._integrate_algebraic(t_end, te, j, out_t, out_p)
        self.eval_energy = []
        while self.t < t_end:
            if self.stats["steps"] >= self.max_steps:
                raise DrainageSolverError(
                    f"numerics.max_steps = {self.max_steps} reached at t = {self.t:.6g} s")
            try:
                ig.step(t_end)
            except DrainageSolverError:
                if not self._step_collapse_is_contact():
                    raise
                break
            stop = self._check_contact()
            j = self._record_step(te, j, out_t, out_p)
            if callback is not None:
                callback(self.t, t_end)
            if stop:
                break
        return np.array(out_t), np.array(out_p).reshape(len(out_t), self.n_state)

    def _record_step(self, te, j: int, out_t: list, out_p: list) -> int:
        """After a step: a free sphere's energy and rebound events, and the states at the
        ``t_eval`` times inside the step (its polynomial); returns the next ``t_eval`` index."""
        ig = self.integrator
        t_hi = self.t
        energy_old = self.energy.copy()
        if self.free:
            self._track_free_sphere(ig.last[0], t_hi)
        while j < te.size and te[j] <= t_hi:
            out_t.append(te[j])
            out_p.append(ig.dense(te[j]) if te[j] != t_hi else ig.D[0].copy())
            if self.free:
                self.eval_energy.append(
                    energy_old + self._energy_between(ig.last[0], te[j])
                    if te[j] != t_hi else self.energy.copy())
            j += 1
        return j

    def _step_collapse_is_contact(self) -> bool:
        """The steps collapsed: True (and a terminal contact recorded) when that is the film
        snapping or closing (:mod:`~drainage_model.solver.contact_events`)."""
        if self.contact is not None:
            return False
        y = self.integrator.D[0]
        if ev.snapped(self.model, self.t, y):
            self.contact = ev.snap_contact(self.model, self.t, y, self.on_contact)
        elif self.on_contact == "stop" and ev.collapsed(self.model, self.t, y):
            self.contact = ev.closed_contact(self.model, self.t, y)
        else:
            return False
        self.terminated = True  # the protocol loop adds the state at the contact time
        return True

    def _check_contact(self) -> bool:
        """After a step: detect the first zero of min(h); return True if the run must stop."""
        ig = self.integrator
        if self.contact is not None or ig.last is None:
            return False
        t_old, t_new = ig.last[0], ig.last[1]
        found = self._locate_contact(t_old, t_new, ig.D[0], ig.dense)
        if found is None:
            return False
        t_c, p_c = found
        if self.on_contact == "stop":
            last = ig.last
            ig.t = t_c
            ig.D[0] = p_c
            ig.restart()
            ig.last = last  # outputs up to t_c still come from the last step's polynomial
            self.terminated = True
            return True
        return False

    def _integrate_algebraic(self, t_end, te, j, out_t, out_p):
        """Rigid wall, k = inf: D = h0 - X_m(t) is prescribed and p follows algebraically.

        Contact is when D reaches ``contact_gap`` (0, or atol without a shifted plane), at
        ``t_c = t_seg + (h0 - x_seg - contact_gap)/V``; with ``on_contact = "stop"`` no output
        lies beyond it and the solver stops there."""
        model, drive = self.model, self.model.drive
        v = drive.effective_velocity()
        t_c = math.inf
        if drive.oscillation is not None:
            if self.contact is None:
                t_c = ev.prescribed_contact(model, self.contact_gap, self.t, t_end)
        elif self.contact is None and v > 0:
            t_c = drive.t_seg + (self.h0 - drive.x_seg - self.contact_gap) / v
            t_c = max(t_c, self.t)
        stop = self.on_contact == "stop" and t_c <= t_end
        t_last = t_c if stop else t_end
        while j < te.size and te[j] <= t_last:
            out_t.append(te[j])
            out_p.append(model.algebraic_pressure(te[j]))
            j += 1
        if t_c <= t_end:
            self.contact = ContactEvent(time=t_c, radius=0.0, kind=self.contact_kind)
        self.integrator.D[0] = model.algebraic_pressure(t_last)
        self.t = t_last
        self.terminated = stop
        return np.array(out_t), np.array(out_p).reshape(len(out_t), self.n_state)

    # ------------------------------------------------------------------ free sphere
    def _energy_between(self, t_a: float, t_b: float) -> np.ndarray:
        """Simpson's rule for the integrals of :meth:`power` over ``[t_a, t_b]`` inside the
        last step (the step's own polynomial; error O(h^5) per step, below the step's
        local error)."""
        if t_b <= t_a:
            return np.zeros(2)
        tm = 0.5 * (t_a + t_b)
        dense = self.integrator.dense
        rates = [power(self.model, t, dense(t)) for t in (t_a, tm, t_b)]
        return (t_b - t_a) / 6.0 * (rates[0] + 4.0 * rates[1] + rates[2])

    def _track_free_sphere(self, t_old: float, t_new: float) -> None:
        """After a step: accumulate the energy integrals and record the rebound events on
        the step's polynomial (:class:`~drainage_model.solver.free_sphere.ReboundTracker`)."""
        self.energy = self.energy + self._energy_between(t_old, t_new)
        n = self.n
        min_film = float(np.min(self.gap(t_new, self.integrator.D[0])))
        dense = self.integrator.dense
        self.rebound.update(t_old, t_new, lambda t: dense(t)[n:n + 2], min_film)

    # ------------------------------------------------------------------ state
    def get_state(self) -> dict[str, np.ndarray]:
        """All internal state as numpy arrays (for FMU rollback and serialisation): the
        integrator's, the drive's and the events'."""
        st = self.integrator.get_state()
        st.update(self.model.drive.get_state())
        st.update({
            "version": np.array(STATE_VERSION),
            "n": np.array(self.n),
            "terminated": np.array(self.terminated),
            "has_contact": np.array(self.contact is not None),
            "contact": np.array([self.contact.time, self.contact.radius]
                                if self.contact else [np.nan, np.nan]),
            "energy": self.energy.copy(),
            "rebound": (self.rebound.as_array() if self.rebound is not None
                        else np.zeros(0)),
        })
        return {k: st[k] for k in STATE_KEYS if k in st}

    def set_state(self, st: dict[str, np.ndarray]) -> None:
        """Restore a state from :meth:`get_state` (shapes are checked)."""
        if int(st["version"]) != STATE_VERSION or int(st["n"]) != self.n:
            raise ValueError("state does not match this solver (version or grid size)")
        self.integrator.set_state(st)
        self.model.drive.set_state(st)
        self.terminated = bool(st["terminated"])
        self.energy = np.array(st["energy"], dtype=float)
        if self.rebound is not None:
            self.rebound.load(st["rebound"])
        c = st["contact"]
        self.contact = (ContactEvent(float(c[0]), float(c[1]), self.contact_kind)
                        if bool(st["has_contact"]) else None)


def _plan_of(scenario, plan: NumericsPlan | None, grid: RadialGrid | None, rtol: float | None,
             max_step: float | None) -> NumericsPlan | None:
    """The plan a constructor's arguments name (None: the caller's own ``grid``), or a clear
    error for arguments that contradict each other or would need a pilot run."""
    if plan is not None:
        if not isinstance(plan, NumericsPlan):
            raise TypeError(f"plan = {plan!r} is invalid: must be a NumericsPlan "
                            "(drainage_model.solver.numerics_plan.plan_numerics)")
        given = [k for k, v in (("grid", grid), ("rtol", rtol), ("max_step", max_step))
                 if v is not None]
        if given:
            raise ValueError(f"{', '.join(given)} given with a plan, which fixes the grid, "
                             "rtol and max_step: pass either plan or grid (with rtol and "
                             "max_step)")
        return plan
    if grid is not None:
        return None
    if rtol is not None or max_step is not None:
        raise ValueError("rtol and max_step go with an explicit grid: pass grid=... with "
                         "them, or a plan")
    if scenario.numerics.radial_nodes is None:
        raise ValueError(
            f"numerics.radial_nodes = None (automatic) with numerics.accuracy = "
            f"{scenario.numerics.accuracy!r} m: the grid comes from the accuracy plan, "
            "whose pilot pair of runs the constructor does not make; build with "
            "DrainageSolver.planned(scenario) (the plan, from its cache when it ran "
            "before), or pass plan=plan_numerics(scenario, DrainageSolver), or grid=...")
    return explicit_plan(scenario)
