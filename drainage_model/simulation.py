"""Run a scenario's protocol with the stepping solver and collect the results.

Protocol: the motor drives the spring base at ``protocol.drive_velocity`` from rest at t = 0;
at ``protocol.motor_stop_time`` (if given) it halts, and the spring then holds a constant force
while the film drains (the paper's Fig. 6a). Output times are ``k * output_interval`` (and the
end time); values between solver steps come from the integrator's own interpolating polynomial,
which carries the same order of accuracy as the steps.
"""

from __future__ import annotations

import math
import time as _time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .morphology import classify_profile
from .stepper import ContactEvent, DrainageSolver


@dataclass(frozen=True)
class Profile:
    """Radial profiles at one time (SI): gap h, pressure p, deformation w; and their shape."""

    time: float
    r: np.ndarray
    gap: np.ndarray
    pressure: np.ndarray
    deformation: np.ndarray
    shape_class: str
    dimple_radii: tuple[float, ...]


@dataclass
class Result:
    """Time series (arrays named like the CSV columns), profiles, statistics and scenario."""

    scenario: object
    time: np.ndarray
    central_gap: np.ndarray
    hydrodynamic_force: np.ndarray
    separation: np.ndarray
    spring_deflection: np.ndarray
    motor_position: np.ndarray
    minimum_gap: np.ndarray
    minimum_gap_radius: np.ndarray
    central_deformation: np.ndarray
    profiles: list[Profile]
    shape_class: str
    dimple_radii: tuple[float, ...]
    contact: ContactEvent | None
    stats: dict
    shape_classes: list[str] | None = None
    extra: dict = field(default_factory=dict)

    def column(self, name: str) -> np.ndarray:
        return getattr(self, name)


def output_times(end_time: float, interval: float) -> np.ndarray:
    """``k * interval`` for k = 0, 1, ... up to ``end_time`` (appended if not on the grid)."""
    n = int(math.floor(end_time / interval * (1 + 1e-12)))
    t = np.arange(n + 1) * interval
    if end_time - t[-1] > 1e-9 * interval:
        t = np.append(t, end_time)
    else:
        t[-1] = min(t[-1], end_time)
    return t


def simulate(scenario, *, progress: Callable[[float, float], None] | None = None,
             track_shape: bool = False, solver: DrainageSolver | None = None,
             min_dimple_depth: float = 1e-12, method: str = "ndf", shortcuts: bool = False,
             **method_options) -> Result:
    """Run ``scenario`` (a :class:`~drainage_model.parameters.Scenario`) and return a Result.

    ``track_shape=True`` also classifies the profile at every output time
    (``result.shape_classes``); otherwise only the profile times and the final state are.
    ``method="ndf"`` (default) is the adaptive solver of drainage_model.stepper;
    ``method="picard"`` the paper's own fixed-step fixed-point scheme
    (drainage_model.picard_scheme; ``method_options`` go to it). With ``shortcuts=True`` a
    rigid wall runs as the exact scalar ODE of drainage_model.rigid_shortcut (same Result,
    15-30 ms) instead of the N-node finite-volume model (opt-in: its LSODA step sequence is
    not exactly scale invariant, see tests/stress/test_invariance.py).
    """
    if method == "picard":
        from .picard_scheme import simulate_picard

        return simulate_picard(scenario, progress=progress, track_shape=track_shape,
                               **method_options)
    if method != "ndf":
        raise ValueError(f"method = {method!r} is invalid: must be 'ndf' or 'picard'")
    if method_options:
        raise TypeError(f"unexpected options for method 'ndf': {sorted(method_options)}")
    if solver is None and shortcuts and scenario.coating.model == "rigid":
        from .rigid_shortcut import simulate_rigid_scalar

        return simulate_rigid_scalar(scenario, track_shape=track_shape)
    pr = scenario.protocol
    wall0 = _time.perf_counter()
    sol = solver if solver is not None else DrainageSolver(scenario)
    setup_time = _time.perf_counter() - wall0
    t_out = output_times(pr.end_time, pr.output_interval)
    t_prof = np.asarray(sorted(pr.profile_times), dtype=float)
    t_all = np.union1d(t_out, t_prof)
    breaks = [pr.end_time]
    stop_t = pr.motor_stop_time
    if stop_t is not None and stop_t < pr.end_time:
        breaks = [stop_t, pr.end_time]
    times, pressures = [], []
    if t_all[0] == 0.0:
        times.append(0.0)
        pressures.append(sol.pressure)
    for seg_end in breaks:
        sel = t_all[(t_all > sol.t) & (t_all <= seg_end)]
        ts, ps = sol.integrate(seg_end, sel, callback=progress)
        times.extend(ts.tolist())
        pressures.extend(list(ps))
        if sol.terminated:
            break
        if stop_t is not None and seg_end == stop_t:
            sol.set_motor_stop(True)
    if sol.terminated and sol.contact is not None and (not times or times[-1] < sol.t):
        times.append(sol.t)
        pressures.append(sol.pressure)
    times = np.asarray(times)
    is_out = np.isin(times, t_out) | (times == sol.t)
    # Motor position is piecewise linear: recompute it per time from the protocol.
    V = pr.drive_velocity

    def xm(t):
        if stop_t is not None and t > stop_t:
            return V * stop_t
        return V * t

    cols = {k: [] for k in ("central_gap", "hydrodynamic_force", "separation",
                            "spring_deflection", "motor_position", "minimum_gap",
                            "minimum_gap_radius", "central_deformation")}
    shapes = [] if track_shape else None
    profiles = []
    tp_set = set(t_prof.tolist())
    out_t = []
    for t, p, keep in zip(times, pressures, is_out, strict=True):
        o = sol.outputs_at(t, p, xm(t))
        if keep:
            out_t.append(t)
            for k in cols:
                cols[k].append(getattr(o, k))
            if track_shape:
                r, h, *_ = sol.profile_at(t, p, xm(t))
                shapes.append(classify_profile(r, h, min_dimple_depth).shape_class)
        if t in tp_set:
            r, h, pp, w = sol.profile_at(t, p, xm(t))
            m = classify_profile(r, h, min_dimple_depth)
            profiles.append(Profile(float(t), r, h, pp, w, m.shape_class, m.dimple_radii))
    r, h, *_ = sol.profile_at(times[-1], pressures[-1], xm(times[-1]))
    final = classify_profile(r, h, min_dimple_depth)
    stats = dict(sol.stats)
    stats["wall_time"] = _time.perf_counter() - wall0
    stats["setup_time"] = setup_time
    stats["radial_nodes"] = sol.grid.n_nodes
    return Result(scenario=scenario, time=np.asarray(out_t),
                  **{k: np.asarray(v) for k, v in cols.items()}, profiles=profiles,
                  shape_class=final.shape_class, dimple_radii=final.dimple_radii,
                  contact=sol.contact, stats=stats, shape_classes=shapes)
