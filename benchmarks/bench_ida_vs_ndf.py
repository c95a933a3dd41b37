"""SUNDIALS IDA (scikit-sundae) versus our NDF/BDF stepper: the measurement behind the choice.

Run:  python benchmarks/bench_ida_vs_ndf.py [--repeat 3] [--cases default rigid half_space]

The issue asks to choose the time integrator *by measurement*: SUNDIALS IDA through
scikit-sundae, or the hand-written variable-order NDF/BDF of ``drainage_model/solver/stepper.py``.
This script is that measurement. In one process, with every BLAS pinned to one thread
(scipy's, numpy's *and the OpenBLAS that scikit-sundae bundles*, which is loaded only when
``sksundae`` is imported -- so it is imported before the limit is applied), it integrates the
same index-1 DAE

    C p' = f(t, p) = A^{-1} L(h(p, t)) p + V 1,        p(0) = 0,

on the same radial grid with both integrators, for the default scenario (the paper's Fig. 4b,
0..120 s, outputs every 0.5 s), a rigid-wall variant (finite spring, so C = k^{-1} 1 W^T has
rank one) and a half-space variant. Every run is scored against a converged run of OUR solver
at rtol = 1e-10 (atol 1e-16 m) on the same grid, so the spatial error cancels and only the
time-integration error remains: max |Delta h(r=0)| (nm) and max |Delta F| / max F over the
0.5 s output times. Wall time is the minimum of ``--repeat`` runs.

What each side gets (no physics is re-derived here; IDA calls the solver's own operators):

* IDA: residual ``F(t, p, p') = C p' - f(t, p)`` (``DrainageModel.rhs``), user Jacobian
  ``dF/dp + cj dF/dp' = cj C - J`` (``DrainageModel.jacobian``), dense direct linear solver
  (``dense``: SUNDIALS' own LU; ``lapackdense``: LAPACK getrf from the bundled OpenBLAS), max
  order 5, the contact event ``min h = contact_gap`` as a terminal root (our solver's
  ``on_contact = "stop"``). Timed: IDA construction and ``solve``. Steps are counted in a
  separate, untimed ``onestep`` run (scikit-sundae exposes nfev/njev but not IDAGetNumSteps);
  IDA's stepping does not depend on the output times, so the count is that of the timed run.
* Ours: ``simulate(scenario with numerics.rtol = rtol)`` on a ``DrainageSolver`` built outside
  the timing (sharing the elastic matrix, as IDA shares the operators); timed: the whole
  ``simulate`` call, including its output post-processing (a few ms, against us). Besides the
  default ``numerics.atol = 1e-12 m`` we also run ``atol = 1e-16 m`` at the tight rtols: with
  the default, the gap's absolute tolerance (1e-3 nm) and not rtol limits the error there.

Tolerances. Ours controls the local error of the gap in the max norm,
``|err h_i| <= atol_h + rtol (h_i + h_s)``. IDA controls the local error of ``p`` in the
weighted RMS norm, weights ``1 / (rtol |p_i| + atol_i)``. Since ``err h = C_full err p`` and
``||C_full e||_inf <= ||C_full||_inf ||e||_inf``, a pressure error of
``(atol_h + rtol h_s) / ||C_full||_inf`` in every node moves no gap by more than the smallest
value our error scale can take (at h -> 0). IDA therefore gets the per-component (uniform)

    atol_i = (atol_h + rtol * h_s) / ||C_full||_inf          [Pa],   atol_h = numerics.atol

(``--atol-scale`` multiplies it): IDA's absolute tolerance scales with rtol as ours does, and
its relative part ``rtol |p_i|`` plays the role of our ``rtol h_i``. This mapping is
conservative (worst-case alignment of the errors) while the RMS norm is lenient (up to sqrt(N)
against a max norm), so equal rtol does not mean equal error: the verdict compares the methods
at equal *achieved* error, on the work-precision fronts (log-log interpolation of the fastest
wall time reaching a given error). IDA is also run at rtol 1e-3 and 3e-4 (``--ida-extra``)
because its errors at equal rtol are ~20x smaller than ours, which would otherwise leave
little overlap.

Consistent initialisation. p(0) = 0 satisfies every algebraic constraint (f(0, 0) = V 1). The
timed runs all start from the exact consistent p'(0), computed once outside the timing: for an
invertible C, p'(0) = C^{-1} f(0, 0); for the rigid wall (C of rank one, so no *component* of p
is algebraic -- every p_j' enters every row through W^T p' -- and ``algebraic_idx`` cannot
describe the DAE in these coordinates) p' = C^+ f + Z z, Z spanning null(C), z from the
differentiated constraints N^T (J p' + f_t) = 0, N spanning the left null space of C. IDA's own
``calc_initcond='yp0'`` (nothing marked algebraic) is tried as a diagnostic, at
``calc_init_dt`` = 0.5 s (the first output time) and 0.01 s (scikit-sundae's default), and its
p'(0) compared with the exact one; the outcome is printed in the notes.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import math
import os
import platform
import time

import numpy as np
import scipy.linalg  # noqa: F401  (load scipy's BLAS before pinning the thread count)
import sksundae
import sksundae.ida  # noqa: F401  (loads scikit-sundae's bundled OpenBLAS before the pinning)
from sksundae.ida import IDA
from threadpoolctl import threadpool_info, threadpool_limits

from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.simulation import output_times, simulate
from drainage_model.solver.stepper import DrainageSolver

RTOLS = (1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
IDA_EXTRA_RTOLS = (1e-3, 3e-4)
OURS_TIGHT_ATOL = 1e-16
OURS_TIGHT_RTOLS = (1e-7, 1e-8)
REF_RTOL = 1e-10
REF_ATOL = 1e-16


# ------------------------------------------------------------------------------ scenarios
def with_numerics(s: Scenario, **kw) -> Scenario:
    return s.replace({f"numerics.{k}": v for k, v in kw.items()})


def cases() -> dict[str, Scenario]:
    s = Scenario.default()
    return {
        "default": s,
        "rigid": dc.replace(s, coating=dc.replace(s.coating, model="rigid")),
        "half_space": dc.replace(s, coating=dc.replace(s.coating, model="half_space")),
    }


def full_elastic_matrix(sol: DrainageSolver) -> np.ndarray:
    """The (N+1) x (N+1) influence matrix of ``sol`` (its last column multiplies p_N = 0 and
    is dropped by the solver, so zeros there are exact)."""
    K = np.zeros((sol.n + 1, sol.n + 1))
    K[:, :sol.n] = sol.K
    return K


# ------------------------------------------------------------------------------ our solver
def run_ours(sc: Scenario, base: DrainageSolver, K: np.ndarray):
    sol = DrainageSolver(sc, grid=base.grid, elastic_matrix=K)
    t0, c0 = time.perf_counter(), time.process_time()
    res = simulate(sc, solver=sol)
    return time.perf_counter() - t0, time.process_time() - c0, res


def series_ours(res, t_grid: np.ndarray):
    """Central gap and force at the 0.5 s grid times reached (the contact row is dropped)."""
    keep = np.isin(res.time, t_grid)
    return res.time[keep], res.central_gap[keep], res.hydrodynamic_force[keep]


# ------------------------------------------------------------------------------ IDA
def consistent_yp0(sol: DrainageSolver, t0: float, p0: np.ndarray) -> np.ndarray:
    """p'(t0) with C p' = f and, on the left null space N of C, N^T (J p' + f_t) = 0."""
    C = sol.C
    f = sol.model.rhs(t0, p0)
    U, s, Vt = np.linalg.svd(C)
    r = int(np.sum(s > s[0] * C.shape[0] * np.finfo(float).eps))
    if r == C.shape[0]:
        return np.linalg.solve(C, f)
    N = U[:, r:]            # left null space: N^T C = 0 (algebraic constraints N^T f = 0)
    Z = Vt[r:].T            # right null space: C Z = 0
    yp_part = Vt[:r].T @ ((U[:, :r].T @ f) / s[:r])        # C^+ f
    J = sol.model.jacobian(t0, p0)
    tau = 1e-6 * (sol.h0 + sol.hs) / max(abs(sol.drive_velocity), 1e-30)
    f_t = (sol.model.rhs(t0 + tau, p0) - sol.model.rhs(t0 - tau, p0)) / (2 * tau)
    z = np.linalg.solve(N.T @ J @ Z, -N.T @ (f_t + J @ yp_part))
    return yp_part + Z @ z


class IDAProblem:
    """Residual, Jacobian and contact event of ``C p' = f(t, p)`` on a DrainageSolver."""

    def __init__(self, sol: DrainageSolver):
        self.sol = sol
        self.C = np.ascontiguousarray(sol.C)

    def resfn(self, t, y, yp, res):
        res[:] = self.C @ yp - self.sol.model.rhs(t, y)

    def jacfn(self, t, y, yp, res, cj, JJ):
        JJ[:, :] = cj * self.C - self.sol.model.jacobian(t, y)

    def eventsfn(self, t, y, yp, events):
        events[0] = np.min(self.sol.gap(t, y)) - self.sol.contact_gap


def ida_atol(sol: DrainageSolver, rtol: float, atol_h: float, scale: float) -> np.ndarray:
    norm_c = float(np.max(np.sum(np.abs(sol.C_full), axis=1)))
    return np.full(sol.n, scale * (atol_h + rtol * sol.hs) / norm_c)


def make_ida(prob: IDAProblem, rtol, atol, linsolver, calc_initcond=None, calc_init_dt=0.01):
    def ev(t, y, yp, events):
        prob.eventsfn(t, y, yp, events)

    ev.terminal = [True]
    ev.direction = [-1]
    return IDA(prob.resfn, jacfn=prob.jacfn, rtol=rtol, atol=atol, linsolver=linsolver,
               calc_initcond=calc_initcond, calc_init_dt=calc_init_dt, max_order=5,
               max_num_steps=1_000_000, eventsfn=ev, num_events=1)


def ida_init_diagnostic(prob: IDAProblem, yp_ref: np.ndarray, linsolver: str) -> str:
    """Outcome of IDA's own calc_initcond='yp0' (nothing marked algebraic) from p = 0."""
    n = prob.sol.n
    atol = ida_atol(prob.sol, 1e-6, prob.sol.atol, 1.0)
    out = []
    for dt in (0.5, 0.01):
        try:
            r = make_ida(prob, 1e-6, atol, linsolver, "yp0", dt).init_step(
                0.0, np.zeros(n), np.zeros(n))
            if not r.success or not np.all(np.isfinite(r.yp)):
                out.append(f"dt {dt:g}: failed (status {r.status}: {r.message})")
                continue
            dev = float(np.max(np.abs(r.yp - yp_ref)) / np.max(np.abs(yp_ref)))
            out.append(f"dt {dt:g}: ok, max rel. deviation from exact p'(0) {dev:.1e}")
        except Exception as exc:  # noqa: BLE001  (SUNDIALS failures arrive as RuntimeError)
            out.append(f"dt {dt:g}: FAILED ({exc})")
    return "IDA calc_initcond='yp0' at rtol 1e-6: " + "; ".join(out)


def count_ida_steps(prob, rtol, atol, linsolver, yp0, t_end) -> int:
    n = prob.sol.n
    ida = make_ida(prob, rtol, atol, linsolver)
    ida.init_step(0.0, np.zeros(n), yp0)
    steps, t = 0, 0.0
    while t < t_end:
        r = ida.step(t_end, method="onestep", tstop=t_end)
        if not r.success:
            break
        steps += 1
        t = float(np.atleast_1d(r.t)[-1])
        if r.status == 2:  # terminal contact root
            break
    return steps


def run_ida(prob, rtol, atol, linsolver, yp0, tspan):
    n = prob.sol.n
    t0, c0 = time.perf_counter(), time.process_time()
    r = make_ida(prob, rtol, atol, linsolver).solve(tspan, np.zeros(n), yp0)
    return time.perf_counter() - t0, time.process_time() - c0, r


def series_ida(prob, r, t_grid):
    t = np.asarray(r.t)
    keep = np.isin(t, t_grid)
    sol = prob.sol
    h0 = np.array([sol.gap(ti, yi)[0] for ti, yi in zip(t[keep], r.y[keep], strict=True)])
    return t[keep], h0, r.y[keep] @ sol.W


# ------------------------------------------------------------------------------ scoring
def errors(t, h, F, ref):
    t_ref, h_ref, F_ref = ref
    _, i_ref, i = np.intersect1d(t_ref, t, return_indices=True)
    eh = float(np.max(np.abs(h[i] - h_ref[i_ref])))
    ef = float(np.max(np.abs(F[i] - F_ref[i_ref])) / np.max(np.abs(F_ref)))
    return eh, ef, i.size


def front(points):
    """Work-precision front: (log err, log wall) of the points no other point beats on both."""
    pts = sorted((e, w) for e, w in points if e > 0 and math.isfinite(e) and math.isfinite(w))
    out, best = [], math.inf
    for e, w in pts:            # increasing error: keep a point only if it is also faster
        if w < best:
            out.append((math.log(e), math.log(w)))
            best = w
    return out


def equal_error_ratios(ida_points, our_points, k=9):
    """wall(IDA) / wall(ours) at k log-spaced errors inside both fronts' ranges."""
    a, b = front(ida_points), front(our_points)
    if len(a) < 2 or len(b) < 2:
        return None
    lo, hi = max(a[0][0], b[0][0]), min(a[-1][0], b[-1][0])
    if not lo < hi:
        return None
    le = np.linspace(lo, hi, k)
    wa = np.interp(le, [p[0] for p in a], [p[1] for p in a])
    wb = np.interp(le, [p[0] for p in b], [p[1] for p in b])
    q = np.exp(wa - wb)
    return dict(err_lo=math.exp(lo), err_hi=math.exp(hi), gmean=float(np.exp(np.mean(wa - wb))),
                qmin=float(q.min()), qmax=float(q.max()))


# ------------------------------------------------------------------------------ main
def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="timing repeats (minimum is kept)")
    ap.add_argument("--cases", nargs="+", default=list(cases()), choices=list(cases()))
    ap.add_argument("--rtols", nargs="+", type=float, default=list(RTOLS))
    ap.add_argument("--ida-extra", nargs="*", type=float, default=list(IDA_EXTRA_RTOLS),
                    help="additional (looser) IDA rtols, to overlap our error range")
    ap.add_argument("--atol-scale", type=float, default=1.0,
                    help="multiplies IDA's per-component atol (see the module docstring)")
    ap.add_argument("--linsolvers", nargs="+", default=["dense", "lapackdense"],
                    choices=("dense", "lapackdense"))
    args = ap.parse_args(argv)
    threadpool_limits(limits=1, user_api="blas")
    pools = ", ".join(f"{p['prefix']} {p.get('version')}: {p['num_threads']}"
                      for p in threadpool_info() if p["user_api"] == "blas")

    print("Measurement for the choice of time integrator (issue: 'choose by measurement'): "
          f"SUNDIALS IDA via scikit-sundae {getattr(sksundae, '__version__', '?')} vs our "
          "NDF/BDF (drainage_model.solver.stepper)")
    print(f"machine: {platform.processor() or platform.machine()}, python "
          f"{platform.python_version()}, numpy {np.__version__}; BLAS threads: {pools}")
    print(f"errors vs our solver at rtol {REF_RTOL:g} (atol {REF_ATOL:g} m) on the same grid; "
          f"wall = min of {args.repeat}")
    rows, notes, summary = [], [], {}
    for name in args.cases:
        sc = cases()[name]
        assert sc.protocol.motor_stop_time is None, "the IDA driver assumes one smooth segment"
        base = DrainageSolver.planned(sc)
        K = full_elastic_matrix(base)
        t_grid = output_times(sc.protocol.end_time, sc.protocol.output_interval)
        ref_res = run_ours(with_numerics(sc, rtol=REF_RTOL, atol=REF_ATOL), base, K)[2]
        ref = series_ours(ref_res, t_grid)
        tspan = t_grid  # IDA runs to end_time unless its terminal contact root stops it
        if ref_res.contact is not None:
            notes.append(f"{name}: contact (min h = 0) at t = {ref_res.contact.time:.6f} s in "
                         f"the reference; both integrators stop there (IDA: terminal root); "
                         f"scored on the {ref[0].size} output times t <= {ref[0][-1]:g} s")
        prob = IDAProblem(base)
        p0 = np.zeros(base.n)
        yp0 = consistent_yp0(base, 0.0, p0)
        res0 = float(np.max(np.abs(base.C @ yp0 - base.model.rhs(0.0, p0))) /
                     np.max(np.abs(base.model.rhs(0.0, p0))))
        rank = int(np.linalg.matrix_rank(base.C))
        notes.append(f"{name}: rank C = {rank}/{base.n}, exact p'(0) residual "
                     f"|C p' - f|/|f| = {res0:.1e}; "
                     + ida_init_diagnostic(prob, yp0, args.linsolvers[0]))
        # jobs: (label, rtol, run() -> (wall, cpu, result)); repeats are interleaved across
        # all jobs of the case so that a change in machine load hits every method alike
        jobs = []
        for rtol in args.rtols:
            jobs.append(("ours NDF", rtol, sc.numerics.atol))
        for rtol in OURS_TIGHT_RTOLS:
            jobs.append((f"ours a{OURS_TIGHT_ATOL:.0e}", rtol, OURS_TIGHT_ATOL))
        for ls in args.linsolvers:
            for rtol in sorted(set(args.ida_extra) | set(args.rtols), reverse=True):
                jobs.append(("IDA " + ("dense" if ls == "dense" else "lapack"), rtol, ls))

        def run_job(job, sc=sc, base=base, K=K, prob=prob, yp0=yp0, tspan=tspan):
            label, rtol, opt = job
            if label.startswith("ours"):
                return run_ours(with_numerics(sc, rtol=rtol, atol=opt), base, K)
            return run_ida(prob, rtol, ida_atol(base, rtol, sc.numerics.atol, args.atol_scale),
                           opt, yp0, tspan)

        timings = {i: [] for i in range(len(jobs))}
        results, errs = {}, {}
        for _ in range(args.repeat):
            for i, job in enumerate(jobs):
                if i in errs:
                    continue
                try:
                    w, c, res = run_job(job)
                except Exception as exc:  # noqa: BLE001  (a failure is a measured outcome)
                    errs[i] = f"FAIL {type(exc).__name__}: {exc}"
                    continue
                timings[i].append((w, c))
                results[i] = res
        pts = {}
        for i, (label, rtol, opt) in enumerate(jobs):
            if i in errs:
                rows.append((name, label, rtol, math.nan, math.nan, 0, "-", 0, 0, math.nan,
                             math.nan, errs[i]))
                continue
            wall = min(w for w, _ in timings[i])
            cpu = min(c for _, c in timings[i])
            res = results[i]
            if label.startswith("ours"):
                eh, ef, m = errors(*series_ours(res, t_grid), ref)
                st = res.stats
                note = "" if m == ref[0].size else f"FAIL: reached only {m}/{ref[0].size} outputs"
                if res.contact is not None:
                    note += f"contact t={res.contact.time:.6f}"
                rows.append((name, label, rtol, wall, cpu, st["steps"],
                             str(st["rejected_steps"]), st["lu_decompositions"], st["nfev"], eh,
                             ef, note))
                key = "ours"
            else:
                atol = ida_atol(base, rtol, sc.numerics.atol, args.atol_scale)
                eh, ef, m = errors(*series_ida(prob, res, t_grid), ref)
                note = ""
                if not res.success:
                    note = (f"FAIL status {res.status} at t={np.atleast_1d(res.t)[-1]:.6g}: "
                            f"{res.message} ")
                elif m < ref[0].size:
                    note = f"FAIL: reached only {m}/{ref[0].size} outputs "
                if res.t_events is not None and len(res.t_events):
                    note += f"contact t={float(res.t_events[0]):.6f} "
                note += f"atol_p={atol[0]:.2e} Pa"
                steps = count_ida_steps(prob, rtol, atol, opt, yp0, float(tspan[-1]))
                rows.append((name, label, rtol, wall, cpu, steps, "-", res.njev, res.nfev, eh, ef,
                             note))
                key = label
            if not note.startswith("FAIL"):
                pts.setdefault(key, []).append((eh, wall, cpu))
        summary[name] = {
            lab: {kind: equal_error_ratios([(e, t[j]) for e, *t in p],
                                           [(e, t[j]) for e, *t in pts.get("ours", [])])
                  for j, kind in enumerate(("wall", "cpu"))}
            for lab, p in pts.items() if lab != "ours"}

    # ---------------------------------------------------------------- table
    print()
    hdr = (f"{'case':<10} {'method':<12} {'rtol':>6} {'wall s':>7} {'cpu s':>7} {'steps':>5} "
           f"{'rej':>3} "
           f"{'LU':>3} {'nfev':>5} {'max|dh(0)|nm':>12} {'max|dF|/Fmax':>12}  note")
    print(hdr)
    print("-" * len(hdr))
    prev = None
    for (name, meth, rtol, wall, cpu, steps, rej, lu, nfev, eh, ef, note) in rows:
        if prev is not None and name != prev:
            print()
        prev = name
        print(f"{name:<10} {meth:<12} {rtol:>6.0e} {wall:>7.3f} {cpu:>7.3f} {steps:>5d} {rej:>3} "
              f"{lu:>3d} "
              f"{nfev:>5d} {eh * 1e9:>12.3e} {ef:>12.3e}  {note}")
    print()
    print("ours NDF: default numerics.atol = 1e-12 m; ours a1e-16: numerics.atol = 1e-16 m. "
          "IDA dense / lapack: linsolver 'dense' / 'lapackdense'. steps: accepted steps (IDA: "
          "internal steps from an untimed onestep run; its rejections are not exposed); "
          "LU: our LU factorisations / IDA Jacobian evaluations (each is followed by one LU); "
          "nfev: right-hand-side (ours) / residual (IDA) evaluations.")
    for n_ in notes:
        print("note:", n_)

    # ---------------------------------------------------------------- verdict
    print()
    print("Equal-error speed on the work-precision fronts (central-gap error): time(IDA) / "
          "time(ours), geometric mean [min..max] over 9 log-spaced errors in the common range")
    gms: dict[tuple[str, str], list[float]] = {}
    for name, d in summary.items():
        for lab, qq in d.items():
            txt = []
            for kind in ("wall", "cpu"):
                q = qq[kind]
                if q is None:
                    txt.append(f"{kind}: no common error range")
                    continue
                gms.setdefault((lab, kind), []).append(q["gmean"])
                txt.append(f"{kind} {q['gmean']:.2f} [{q['qmin']:.2f}..{q['qmax']:.2f}]")
            q = qq["wall"] or qq["cpu"]
            rng = (f"  (errors {q['err_lo'] * 1e9:.1e}..{q['err_hi'] * 1e9:.1e} nm)"
                   if q else "")
            print(f"  {name:<10} {lab:<11} " + ", ".join(txt) + rng)
    fails = [r for r in rows if r[11].startswith("FAIL")]
    load1 = os.getloadavg()[0] if hasattr(os, "getloadavg") else math.nan
    print(f"load average at the end: {load1:.2f} on {os.cpu_count()} CPUs (cpu s = process "
          "time, robust to other processes; BLAS is single-threaded, so cpu ~ wall when idle)")
    print()
    parts = []
    for (lab, kind), g in gms.items():
        m = math.exp(float(np.mean(np.log(g))))
        who = "ours" if m > 1 else lab
        n_faster = sum(x < 1 for x in g)
        parts.append(f"{lab} needs {m:.2f}x our {kind} time ({who} faster by {max(m, 1 / m):.2f}x"
                     f"; per case {', '.join(f'{x:.2f}' for x in g)}; IDA faster in {n_faster}"
                     f" of {len(g)} cases)")
    verdict = "VERDICT (measured, at equal achieved central-gap error): " + (
        "; ".join(parts) + ". " if parts else "no equal-error comparison possible. ")
    if fails:
        verdict += ("Failures: " + "; ".join(f"{r[0]} {r[1]} rtol {r[2]:.0e}: {r[11]}"
                                             for r in fails) + ". ")
    else:
        verdict += ("No integration failed, including the rigid wall's rank-one mass matrix "
                    "(IDA's iteration matrix cj C - J stays regular for this index-1 DAE) and "
                    "both contact stops. ")
    ic = [n_ for n_ in notes if "FAILED" in n_ or "failed" in n_]
    if ic:
        verdict += ("IDA's own consistent initialisation was fragile: " +
                    " | ".join(n_.split("; IDA ")[0].split(":")[0] + ": IDA " +
                               n_.split("; IDA ", 1)[1] for n_ in ic) +
                    "; the timed IDA runs start from the exact p'(0) supplied by the script. ")
    by_key = {(r[0], r[1], r[2]): r for r in rows if not r[11].startswith("FAIL")}
    sr, lr = [], []
    for (name, meth, rtol), r in by_key.items():
        o = by_key.get((name, "ours NDF", rtol))
        if meth.startswith("IDA") and o is not None and o[5] > 0 and o[7] > 0:
            sr.append(r[5] / o[5])
            lr.append(r[7] / o[7])
    lu_per_step = [r[7] / r[5] for r in by_key.values() if r[1].startswith("ours") and r[5]]
    if sr:
        verdict += (f"At equal rtol IDA takes {min(sr):.1f}-{max(sr):.1f}x our steps with "
                    f"{min(lr):.2f}-{max(lr):.2f}x our LU factorisations (IDA keeps its "
                    "factorised iteration matrix until cj has changed substantially, rescaling "
                    "the Newton correction meanwhile; ours refactors at every step-size "
                    f"change: {min(lu_per_step):.2f}-{max(lu_per_step):.2f} LU per step): more, "
                    "cheaper steps against fewer, costlier ones controlled on the gap itself. ")
    verdict += ("With the default atol (1e-12 m on h) our error floors at ~1e-3 nm for "
                "rtol <= 1e-7; that is the tolerance, not the method (the atol 1e-16 rows keep "
                "converging).")
    print(verdict)


if __name__ == "__main__":
    main()
