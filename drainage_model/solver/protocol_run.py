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
from .result import FREE_SPHERE_SERIES, Profile, Result, output_times

__all__ = ["run_protocol"]


def run_protocol(scenario, sol, *, wall0: float, setup_time: float,
                 progress: Callable[[float, float], None] | None = None,
                 track_shape: bool = False, min_dimple_depth: float = 1e-12,
                 keep_gaps: bool = False, sample_times: np.ndarray | None = None,
                 sample_steps: int = 0) -> Result:
    """Integrate ``sol`` (already built for ``scenario``) over the protocol; ``wall0`` is the
    ``perf_counter`` time the run started (its set-up, ``setup_time`` s, included).

    ``keep_gaps=True`` also stores the nodal gap h(r_i) at every output and profile time in
    ``result.extra["gap_times"]`` and ``result.extra["gaps"]`` (what an error estimate
    compares), and at the *samples* of the run, which do not depend on the output interval:
    the ``sample_times`` given (from the integrator's dense output: the step sequence does
    not change) and up to ``2 * sample_steps`` of the accepted steps (:class:`_StepSampler`),
    so that a pair of runs is compared where the integrator worked (near a contact)."""
    pr = scenario.protocol
    t_out = output_times(pr.end_time, pr.output_interval)
    t_prof = np.asarray(sorted(pr.profile_times), dtype=float)
    t_all = np.union1d(t_out, t_prof)
    t_samples = _sample_times(sample_times if keep_gaps else None, pr.end_time)
    t_all = np.union1d(t_all, t_samples)
    steps = _StepSampler(sol, sample_steps, progress) if keep_gaps and sample_steps else None
    progress = steps or progress
    times, pressures, energies, program = _integrate(pr, sol, t_all, progress)
    free = bool(getattr(sol, "free", False))
    stop_t = pr.motor_stop_time
    times = np.asarray(times)
    is_out = np.isin(times, t_out) | (times == sol.t)
    is_sample = np.isin(times, t_samples)
    # Motor position is piecewise linear (plus the oscillation): recompute it per time from
    # the protocol.
    V = pr.drive_velocity
    osc_x = getattr(sol, "motor_oscillation", None)

    def xm(t):
        if program is not None:
            return program.position(t)
        x = V * stop_t if stop_t is not None and t > stop_t else V * t
        return x if osc_x is None else x + osc_x(t)

    cols = {k: [] for k in ("central_gap", "hydrodynamic_force", "separation",
                            "spring_deflection", "motor_position", "minimum_gap",
                            "minimum_gap_radius", "central_deformation")}
    surface = getattr(sol, "surface", None) is not None
    series = {k: [] for k in ((("surface_force",) if surface else ())
                              + (FREE_SPHERE_SERIES if free else ()))}
    shapes = [] if track_shape else None
    profiles = []
    tp_set = set(t_prof.tolist())
    out_t = []
    gap_t, gaps = [], []
    for i_t, (t, p, keep) in enumerate(zip(times, pressures, is_out, strict=True)):
        h = sol.gap(t, p, xm(t))
        if keep_gaps and (keep or t in tp_set or is_sample[i_t]):
            gap_t.append(float(t))
            gaps.append(h)
        if keep:
            o = sol.outputs_at(t, p, xm(t), h=h)
            out_t.append(t)
            for k in cols:
                cols[k].append(getattr(o, k))
            if surface:
                series["surface_force"].append(o.surface_force)
            if free:
                stored = sol.stored_energy(t, p)
                dissipated, work = energies[i_t]
                for k, v in (("sphere_velocity", o.sphere_velocity),
                             ("kinetic_energy", stored["kinetic"]),
                             ("elastic_energy", stored["elastic"]),
                             ("spring_energy", stored["spring"]),
                             ("surface_energy", stored["surface"]),
                             ("dissipated_energy", dissipated), ("external_work", work)):
                    series[k].append(v)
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
    if getattr(sol, "rtol", None) is not None:  # the run's own (the plan's overrides); not Picard
        stats["rtol"] = float(sol.rtol)
    extra = {}
    if keep_gaps:
        for t, p in steps.samples if steps is not None else ():
            gap_t.append(t)
            gaps.append(sol.gap(t, p, xm(t)))
        gap_t, first = np.unique(np.asarray(gap_t, dtype=float), return_index=True)
        extra.update(gap_times=gap_t, gaps=np.asarray(gaps)[first].reshape(gap_t.size, -1))
    return Result(scenario=scenario, time=np.asarray(out_t),
                  **{k: np.asarray(v) for k, v in cols.items()}, profiles=profiles,
                  shape_class=final.shape_class, dimple_radii=final.dimple_radii,
                  contact=sol.contact, stats=stats, shape_classes=shapes, extra=extra,
                  secondary_radius=final.secondary_radius,
                  series={k: np.asarray(v, dtype=float) for k, v in series.items()},
                  rebound=sol.rebound.result() if free else None)


def _integrate(pr, sol, t_all: np.ndarray, progress):
    """Integrate over the protocol's segments (restarting at the motor's breakpoints);
    returns the stored ``(times, states, energies, program)`` (``program``: the motor program,
    None for the shorthand drive)."""
    breaks = [pr.end_time]
    stop_t = pr.motor_stop_time
    # a motor program (segments or a recorded trajectory): its breakpoints are
    # discontinuities the solver restarts from; the shorthand (drive_velocity +
    # motor_stop_time) keeps its own path (set_motor_stop), step for step as before
    program = None
    if getattr(pr, "segments", ()) or getattr(pr, "trajectory", None) is not None:
        from ..scenario.motor_program import motor_program_for

        program = motor_program_for(pr)
        breaks = [float(b) for b in program.breakpoints(pr.end_time)] + [pr.end_time]
        sol.set_drive_velocity(program.segment_velocity(sol.t))
    elif stop_t is not None and stop_t < pr.end_time:
        breaks = [stop_t, pr.end_time]
    times, pressures = [], []
    free = bool(getattr(sol, "free", False))
    energies = []  # free sphere: (dissipated, external work) at each stored time
    if t_all[0] == 0.0:
        times.append(0.0)
        pressures.append(sol.state_vector)
        energies.append(np.zeros(2))
    for seg_end in breaks:
        sel = t_all[(t_all > sol.t) & (t_all <= seg_end)]
        ts, ps = sol.integrate(seg_end, sel, callback=progress)
        times.extend(ts.tolist())
        pressures.extend(list(ps))
        if free:
            energies.extend(sol.eval_energy)
        if sol.terminated:
            break
        if program is not None:
            if seg_end < pr.end_time:
                sol.set_drive_velocity(program.segment_velocity(seg_end))
        elif stop_t is not None and seg_end == stop_t:
            sol.set_motor_stop(True)
    if sol.terminated and sol.contact is not None and (not times or times[-1] < sol.t):
        times.append(sol.t)
        pressures.append(sol.state_vector)
        energies.append(sol.energy.copy())
    return times, pressures, energies, program


def _sample_times(sample_times, end_time: float) -> np.ndarray:
    """The given sample times within ``[0, end_time]`` (none: an empty array)."""
    if sample_times is None:
        return np.empty(0)
    t = np.asarray(sample_times, dtype=float)
    return t[(t >= 0.0) & (t <= end_time)]


class _StepSampler:
    """Progress callback that also keeps the state at accepted steps: every ``stride``-th
    step, the stride doubling (and every second sample dropped) whenever ``2 * keep``
    samples are held, so that at most ``2 * keep`` states spread evenly over the step
    sequence are kept: dense where the integrator took small steps (the approach to a
    contact), whatever the output interval. Passes every call on to ``progress``."""

    def __init__(self, sol, keep: int, progress: Callable[[float, float], None] | None):
        self._sol, self._keep, self._progress = sol, int(keep), progress
        self._stride, self._count = 1, 0
        self.samples: list[tuple[float, np.ndarray]] = []

    def __call__(self, t: float, t_end: float) -> None:
        if self._count % self._stride == 0:
            self.samples.append((float(self._sol.t), self._sol.state_vector))
            if len(self.samples) >= 2 * self._keep:
                self.samples = self.samples[::2]
                self._stride *= 2
        self._count += 1
        if self._progress is not None:
            self._progress(t, t_end)
