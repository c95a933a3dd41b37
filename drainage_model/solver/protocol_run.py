"""Drive a stepping solver through a scenario's protocol and collect a :class:`Result`.

Protocol: the motor drives the spring base at ``protocol.drive_velocity`` from rest at t = 0;
at ``protocol.motor_stop_time`` (if given) it halts, and the spring then holds a constant force
while the film drains (the paper's Fig. 6a). Output times are ``k * output_interval`` (and the
end time); values between solver steps come from the integrator's own interpolating polynomial,
which carries the same order of accuracy as the steps. Any object with the
:class:`~drainage_model.solver.stepper.DrainageSolver` interface can be driven (the paper's
Picard scheme is one).
"""

from __future__ import annotations

import time as _time
from collections.abc import Callable

import numpy as np

from ..physics.morphology import classify_profile
from .result import Profile, Result, output_times

__all__ = ["run_protocol"]


def run_protocol(scenario, sol, *, wall0: float, setup_time: float,
                 progress: Callable[[float, float], None] | None = None,
                 track_shape: bool = False, min_dimple_depth: float = 1e-12,
                 keep_gaps: bool = False) -> Result:
    """Integrate ``sol`` (already built for ``scenario``) over the protocol; ``wall0`` is the
    ``perf_counter`` time the run started (its set-up, ``setup_time`` s, included).

    ``keep_gaps=True`` also stores the nodal gap h(r_i) at every output and profile time in
    ``result.extra["gap_times"]`` and ``result.extra["gaps"]`` (what an error estimate
    compares)."""
    pr = scenario.protocol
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
    gap_t, gaps = [], []
    for t, p, keep in zip(times, pressures, is_out, strict=True):
        h = sol.gap(t, p, xm(t))
        o = sol.outputs_at(t, p, xm(t), h=h)
        if keep_gaps and (keep or t in tp_set):
            gap_t.append(float(t))
            gaps.append(h)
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
            profiles.append(Profile(float(t), r, h, pp, w, m.shape_class, m.dimple_radii,
                                    m.secondary_radius))
    r, h, *_ = sol.profile_at(times[-1], pressures[-1], xm(times[-1]))
    final = classify_profile(r, h, min_dimple_depth)
    stats = dict(sol.stats)
    stats["wall_time"] = _time.perf_counter() - wall0
    stats["setup_time"] = setup_time
    stats["radial_nodes"] = sol.grid.n_nodes
    extra = {}
    if keep_gaps:
        extra["gap_times"] = np.asarray(gap_t)
        extra["gaps"] = np.asarray(gaps)
    return Result(scenario=scenario, time=np.asarray(out_t),
                  **{k: np.asarray(v) for k, v in cols.items()}, profiles=profiles,
                  shape_class=final.shape_class, dimple_radii=final.dimple_radii,
                  contact=sol.contact, stats=stats, shape_classes=shapes, extra=extra,
                  secondary_radius=final.secondary_radius)
