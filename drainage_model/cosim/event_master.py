"""A co-simulation master that removes the coupling lag: event location, coupling-error
control and consistent interface values, over FMI 2.0 FMUs through fmpy (or in-process units).

Same components, connections and results as :class:`~drainage_model.cosim.fmi_master.JacobiMaster`
(one row per communication point ``t_k = t_0 + k h``); between two communication points it
takes as many internal steps as its controls ask for. Each internal step from ``t`` by ``s``:

1. save every unit's state (``fmi2GetFMUstate``) and the inputs ``u(t)``;
2. step every unit by ``s`` with its inputs held (zero-order hold, as Jacobi);
3. settle the interface at ``t + s``: every connected input takes its source's value,
   iterated to ``u = y(u)`` (fixed point, Newton with a finite-difference interface Jacobian
   for a Real loop: :mod:`drainage_model.cosim.interface_loop`), so a chain of feedthroughs
   (force -> spring's ``stop_request`` -> motor's ``motor_stop`` -> drainage) acts at once
   instead of one step per link;
4. events: when a declared :class:`Threshold` was crossed (a connected output reaching a
   level, e.g. the force set point of the constant-force protocol) or a connected Boolean
   changed, roll back (``fmi2SetFMUstate``) and locate the instant by trial steps (Illinois
   regula falsi on the threshold, bisection on a Boolean:
   :mod:`drainage_model.cosim.event_location`)
   to ``event_tolerance``; continue from just after it with the interface settled there;
5. coupling error (embedded extrapolation): the held input ``u(t)`` is the zero-order
   extrapolation of a signal whose value at ``t + s`` is now known; ``|u(t + s) - u(t)|``
   over ``tolerance`` times the signal's scale is the error estimate of the step. Above one
   the step is rejected (rolled back) and retried with ``s * 0.8 / err``; below, the next step
   grows to at most ``2 s`` (and never beyond the communication step). Step doubling
   (``error_estimate="doubling"``: one step of ``s`` against two of ``s/2`` on the connected
   outputs) is the costlier alternative.

Which inputs are error-controlled: every Real input that some output of its unit does not list
among its direct dependencies (the input acts through the unit's state). An input that every
output of its unit depends on directly (the spring's force: its deflection and stop request are
functions of the force at the same instant) only matters at the communication points, where it
is exact after step 3; FMI 2.0 co-simulation does not say whether such an input also drives a
state, so ``controlled=`` overrides the choice.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .event_location import locate_crossing, locate_flip
from .fmi_master import Component, CouplingMaster, communication_points
from .interface_loop import solve_interface

__all__ = ["AdaptiveMaster", "Threshold"]

ERROR_ESTIMATES = ("extrapolation", "doubling")
HOLDS = ("extrapolated", "zero")


@dataclass(frozen=True)
class Threshold:
    """Event when ``signal`` (``"instance.output"``, Real) reaches ``level``; ``direction``
    +1: rising (``y - level`` from < 0 to >= 0), -1: falling, 0: either."""

    signal: str
    level: float
    direction: int = 1

    def __post_init__(self):
        if "." not in self.signal:
            raise ValueError(f"Threshold signal {self.signal!r} must be 'instance.output'")
        if not math.isfinite(self.level):
            raise ValueError(f"Threshold level = {self.level!r} must be finite")
        if self.direction not in (-1, 0, 1):
            raise ValueError(f"Threshold direction = {self.direction!r} must be -1, 0 or +1")

    def indicator(self, value: float, previous: float | None = None) -> float:
        """``g`` with the crossing at ``g`` from < 0 to >= 0 (for direction 0 the sign is set by
        the value at the start of the step, ``previous``)."""
        d = self.direction
        if d == 0:
            d = 1 if previous is None or previous < self.level else -1
        return d * (value - self.level)


class AdaptiveMaster(CouplingMaster):
    """Event-locating, error-controlled master (see module docstring).

    ``tolerance``: coupling tolerance (relative to each signal's scale, the largest magnitude
    seen so far); ``events``: :class:`Threshold` s; ``event_tolerance``: width of the time
    bracket of an event (s; default ``1e-6`` of the communication step); ``min_step``: smallest
    internal step (default ``1e-6`` of the communication step; a step at the minimum is accepted
    whatever its error, and counted in ``stats["forced"]``).
    After :meth:`run`, ``stats`` holds counts and ``events`` the located event times.
    """

    def __init__(self, components: Iterable[Component], connections: Iterable[tuple[str, str]],
                 *, tolerance: float = 1e-4, events: Iterable[Threshold] = (),
                 event_tolerance: float | None = None, min_step: float | None = None,
                 error_estimate: str = "extrapolation", hold: str = "extrapolated",
                 controlled: Iterable[str] | None = None, iterate: bool = False,
                 debug_logging: bool = True):
        super().__init__(components, connections, debug_logging=debug_logging)
        if not (tolerance > 0.0 and math.isfinite(tolerance)):
            raise ValueError(f"tolerance = {tolerance!r} must be > 0 and finite")
        for name, value in (("event_tolerance", event_tolerance), ("min_step", min_step)):
            if value is not None and not (value > 0.0 and math.isfinite(value)):
                raise ValueError(f"{name} = {value!r} s must be > 0 and finite")
        if error_estimate not in ERROR_ESTIMATES:
            raise ValueError(f"error_estimate = {error_estimate!r} must be one of "
                             f"{', '.join(ERROR_ESTIMATES)}")
        if hold not in HOLDS:
            raise ValueError(f"hold = {hold!r} must be one of {', '.join(HOLDS)}")
        self.hold = hold
        self.iterate = bool(iterate)
        self.tolerance = float(tolerance)
        self.thresholds = list(events)
        self.event_tolerance = event_tolerance
        self.min_step = min_step
        self.error_estimate = error_estimate
        self._controlled_names = None if controlled is None else set(controlled)
        self.events: list[float] = []
        self.stats: dict[str, Any] = {}
        self._scale: dict[tuple[str, str], float] = {}
        #: (t, u) at the start of the last accepted step (slopes of the extrapolated hold)
        self._history: tuple[float, dict] | None = None

    # -- interface ----------------------------------------------------------------------------

    def _destinations(self) -> list[tuple[str, str]]:
        return [(d_inst, d_var) for _s, _sv, d_inst, d_var in self.connections]

    def _read_sources(self) -> dict[tuple[str, str], Any]:
        by_inst: dict[str, list[int]] = {}
        for i, (s_inst, _sv, _d, _dv) in enumerate(self.connections):
            by_inst.setdefault(s_inst, []).append(i)
        values: dict[tuple[str, str], Any] = {}
        for s_inst, idx in by_inst.items():
            inst = self._instances[s_inst]
            got = self._call(inst, "get outputs", inst.get, [self.connections[i][1] for i in idx])
            for i, v in zip(idx, got, strict=True):
                values[self.connections[i][2:]] = v
        return values

    def _write(self, values: dict[tuple[str, str], Any]) -> None:
        per_dest: dict[str, dict[str, Any]] = {}
        for (d_inst, d_var), value in values.items():
            per_dest.setdefault(d_inst, {})[d_var] = value
        for d_inst, vals in per_dest.items():
            inst = self._instances[d_inst]
            self._call(inst, "set inputs", inst.set, vals)

    def _evaluate(self, values: dict[tuple[str, str], Any]) -> dict[tuple[str, str], Any]:
        self._write(values)
        self.stats["interface_evaluations"] = self.stats.get("interface_evaluations", 0) + 1
        return self._read_sources()

    def _settle(self) -> dict[tuple[str, str], Any]:
        """Set every connected input to a consistent value ``u = y(u)`` and return ``u``."""
        start = self._read_sources()
        for key, value in start.items():
            if key in self._scale and isinstance(value, float) and math.isfinite(value):
                self._scale[key] = max(self._scale[key], abs(value))
        u, _count, method = solve_interface(self._evaluate, start, self._reals, self._scale)
        if method == "newton":
            self.stats["newton"] = self.stats.get("newton", 0) + 1
        self._write(u)
        return u

    def _classify(self) -> None:
        """Real destinations (with their scales) and which of them are error-controlled."""
        self._reals, self._controlled = [], []
        for d_inst, d_var in self._destinations():
            inst = self._instances[d_inst]
            if inst.kind(d_var) != "Real":
                continue
            key = (d_inst, d_var)
            self._reals.append(key)
            self._scale.setdefault(key, 0.0)
            if self._controlled_names is not None:
                if f"{d_inst}.{d_var}" in self._controlled_names:
                    self._controlled.append(key)
                continue
            deps = getattr(inst, "dependencies", {})
            if not inst.outputs or any(d_var not in deps.get(o, ()) for o in inst.outputs):
                self._controlled.append(key)

    # -- state ----------------------------------------------------------------------------------

    def _save(self) -> dict[str, Any]:
        return {n: self._call(i, "fmi2GetFMUstate", i.get_state)
                for n, i in self._instances.items()}

    def _restore(self, saved: dict[str, Any], t: float, u: dict[tuple[str, str], Any]) -> None:
        for name, state in saved.items():
            inst = self._instances[name]
            self._call(inst, "fmi2SetFMUstate", inst.set_state, state)
        self._write(u)
        self.time = t
        self.stats["rollbacks"] = self.stats.get("rollbacks", 0) + 1

    def _free(self, saved: dict[str, Any]) -> None:
        for name, state in saved.items():
            inst = self._instances[name]
            self._call(inst, "fmi2FreeFMUstate", inst.free_state, state)

    def _step_all(self, t: float, s: float) -> None:
        self.time = t
        for comp in self.components:
            inst = self._instances[comp.name]
            self._call(inst, "fmi2DoStep", inst.do_step, t, s)
        self.time = t + s
        self.stats["unit_steps"] = self.stats.get("unit_steps", 0) + 1

    # -- events ---------------------------------------------------------------------------------

    def _signal(self, threshold: Threshold) -> float:
        inst_name, var = threshold.signal.split(".", 1)
        inst = self._instances[inst_name]
        (value,) = self._call(inst, f"get {var}", inst.get, [var])
        return float(value)

    def _locate(self, t: float, s: float, saved, u0, signals: tuple[list, list],
                crossed: list[int]) -> float:
        """Offset of the first event in ``(0, s]`` (rolled back and retried; see module doc);
        ``signals``: the threshold signals at the start and at the end of the step."""
        tol = min(self._event_tol, 0.5 * s)
        best, trials = s, 0
        starts, ends = signals
        for i in crossed:
            th = self.thresholds[i]

            def g(offset: float, th=th, prev=starts[i]) -> float:
                self._restore(saved, t, u0)
                self._step_all(t, offset)
                return th.indicator(self._signal(th), prev)

            g0 = th.indicator(starts[i], starts[i])
            gs = th.indicator(ends[i], starts[i])
            b, n = locate_crossing(g, s, g0, gs, tol)
            best, trials = min(best, b), trials + n
        if not crossed:
            booleans = [k for k in u0 if k not in self._scale]

            def flipped(offset: float) -> bool:
                self._restore(saved, t, u0)
                self._step_all(t, offset)
                u = self._settle()
                return any(u[k] != u0[k] for k in booleans)

            best, trials = locate_flip(flipped, s, tol)
        self.stats["event_trials"] = self.stats.get("event_trials", 0) + trials
        return best

    # -- iterated (implicit) steps --------------------------------------------------------------

    def _iterate_hold(self, t: float, s: float, saved, u0, slopes, u1):
        """Iterate the held values ``w`` of the controlled inputs to the trapezoidal condition
        ``w = (u(t) + u(t + s; w)) / 2`` (stable for stiff loops through states, second order):
        Newton with the Jacobian ``du(t + s)/dw`` from perturbed steps from the saved state,
        a fixed-point update when Newton does not reduce the residual. Returns the settled
        inputs at ``t + s`` of the last step taken (which used the final ``w``)."""
        keys = self._controlled
        scale = np.array([max(self._scale[k], abs(float(u0[k])), 1e-300) for k in keys])
        a = np.array([float(u0[k]) for k in keys])
        w = a + 0.5 * s * np.array([slopes[k] for k in keys])

        def run(values: np.ndarray):
            self._restore(saved, t, u0)
            self._write({k: float(v) for k, v in zip(keys, values, strict=True)})
            self._step_all(t, s)
            u = self._settle()
            return u, np.array([float(u[k]) for k in keys])

        end = np.array([float(u1[k]) for k in keys])
        for _ in range(8):
            residual = (w - 0.5 * (a + end)) / scale
            if np.max(np.abs(residual)) <= min(0.1 * self.tolerance, 1e-9):
                return u1
            self.stats["step_iterations"] = self.stats.get("step_iterations", 0) + 1
            jac = np.empty((len(keys), len(keys)))
            for j in range(len(keys)):
                delta = 1e-6 * scale[j]
                probe = w.copy()
                probe[j] += delta
                jac[:, j] = (run(probe)[1] - end) / delta
            try:
                w_new = w - np.linalg.solve(np.eye(len(keys)) - 0.5 * jac,
                                            w - 0.5 * (a + end))
            except np.linalg.LinAlgError:
                w_new = 0.5 * (a + end)
            u_new, end_new = run(w_new)
            if np.max(np.abs((w_new - 0.5 * (a + end_new)) / scale)) >= np.max(np.abs(residual)):
                w_new = 0.5 * (a + end)  # fixed point
                u_new, end_new = run(w_new)
            w, u1, end = w_new, u_new, end_new
        return u1

    # -- one internal step ----------------------------------------------------------------------

    def _slopes(self, t: float, u0) -> dict[tuple[str, str], float]:
        """Slopes of the controlled inputs from the last accepted step (0 without one)."""
        if self.hold == "zero" or self._history is None or self.error_estimate == "doubling":
            return dict.fromkeys(self._controlled, 0.0)
        t_prev, u_prev = self._history
        dt = t - t_prev
        return {k: (float(u0[k]) - float(u_prev[k])) / dt if dt > 0.0 else 0.0
                for k in self._controlled}

    def _error(self, u0, u1, slopes, s: float) -> float:
        """Largest scaled difference between the inputs at the end of the step and their
        extrapolation ``u0 + s u0'`` (zero hold: ``u0``)."""
        worst = 0.0
        for key in self._controlled:
            a, b = float(u0[key]) + s * slopes[key], float(u1[key])
            ref = max(self._scale[key], abs(a), abs(b))
            if a != b and ref > 0.0:
                worst = max(worst, abs(b - a) / (self.tolerance * ref))
        return worst

    def _doubling_error(self, t, s, saved, u0) -> float:
        """Connected outputs after one step of ``s`` against two of ``s/2`` (the latter kept)."""
        self._step_all(t, s)
        full = self._read_sources()
        self._restore(saved, t, u0)
        self._step_all(t, 0.5 * s)
        self._settle()
        self._step_all(t + 0.5 * s, 0.5 * s)
        half = self._read_sources()
        worst = 0.0
        for key in self._reals:
            a, b = float(full[key]), float(half[key])
            ref = max(self._scale[key], abs(a), abs(b))
            if a != b and ref > 0.0:
                worst = max(worst, abs(b - a) / (self.tolerance * ref))
        return worst

    def _internal_step(self, s: float, h: float) -> tuple[float, float]:
        """Try a step of ``s`` from ``self.time``; returns (step taken, next step to try)."""
        t = self.time
        saved = self._save()
        try:
            u0 = dict(self._u)
            starts = [self._signal(th) for th in self.thresholds]
            g0 = [th.indicator(v, v) for th, v in zip(self.thresholds, starts, strict=True)]
            slopes = self._slopes(t, u0)
            if any(slopes.values()):
                # the held value is the extrapolated mean over the step, u0 + (s/2) u0':
                # exact for a linear signal, so the coupling is second order
                self._write({k: float(u0[k]) + 0.5 * s * slopes[k] for k in self._controlled})
            if self.error_estimate == "doubling":
                err = self._doubling_error(t, s, saved, u0)
            else:
                self._step_all(t, s)
                err = None
            u1 = self._settle()
            ends = [self._signal(th) for th in self.thresholds]
            g1 = [th.indicator(v, p) for th, v, p in zip(self.thresholds, ends, starts,
                                                         strict=True)]
            crossed = [i for i in range(len(g0)) if g0[i] < 0.0 <= g1[i]]
            flipped = any(u1[k] != u0[k] for k in u0 if k not in self._scale)
            if crossed or flipped:
                b = self._locate(t, s, saved, u0, (starts, ends), crossed)
                self._restore(saved, t, u0)
                self._step_all(t, b)
                self._u = self._settle()
                self.events.append(self.time)
                self._history = None  # no slope across an event
                return b, h
            if self.iterate and self._controlled and err is None:
                u1 = self._iterate_hold(t, s, saved, u0, slopes, u1)
            if err is None:
                err = self._error(u0, u1, slopes, s)
            order = 2.0 if any(slopes.values()) else 1.0
            if err > 1.0 and s > self._min_step:
                self._restore(saved, t, u0)
                self.stats["rejected"] = self.stats.get("rejected", 0) + 1
                return 0.0, max(self._min_step, s * max(0.1, 0.8 * err ** (-1.0 / order)))
            if err > 1.0:
                self.stats["forced"] = self.stats.get("forced", 0) + 1
                self._history = None  # a jump, not a slope
            else:
                self._history = (t, u0)
            self._u = u1
            grow = 2.0 if err <= 0.25 else 0.8 * err ** (-1.0 / order)
            return s, min(h, s * max(1.0, grow))
        finally:
            self._free(saved)

    # -- run ------------------------------------------------------------------------------------

    def run(self, stop_time: float, step_size: float, record: Sequence[str] | None = None,
            start_time: float = 0.0) -> dict[str, np.ndarray]:
        """Initialise (if needed) and run to ``stop_time``; one row per communication point
        ``t_0 + k step_size`` (as :meth:`JacobiMaster.run`)."""
        if not self._instances:
            self.initialize(start_time)
            self._classify()
            self._u = self._settle()
        h = float(step_size)
        times = communication_points(self.time, float(stop_time), h)
        self._event_tol = self.event_tolerance or 1e-6 * h
        self._min_step = self.min_step or 1e-6 * h
        record = self._record_names(record)
        names = [tuple(r.split(".", 1)) for r in record]
        rows = [self._record(names)]
        s = h
        for k in range(times.size - 1):
            target = float(times[k + 1])
            while target - self.time > 1e-9 * max(1.0, abs(target)):
                s_try = min(s, target - self.time)
                if target - self.time - s_try < self._min_step:
                    s_try = target - self.time
                taken, s = self._internal_step(s_try, h)
                self.stats["accepted"] = self.stats.get("accepted", 0) + (taken > 0.0)
            rows.append(self._record(names))
        result = {"time": times}
        for j, key in enumerate(record):
            result[key] = np.array([row[j] for row in rows])
        return result
