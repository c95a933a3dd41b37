"""Work-precision benchmark: our NDF solver against the paper's own algorithm.

Run:  python benchmarks/work_precision.py [--quick] [--repeat 3] [--png docs/work_precision.png]

Writes what it prints into docs/performance/work_precision.md (not with --quick or --no-page).

For each scene (the paper's Fig. 4a, Fig. 4b with h_s = 0 and 35 nm, constant force, a thick
and a thin coating) it measures

* our solver (DrainageSolver, variable-order NDF, default stretched grid) across rtol
  1e-4..1e-9 and 100 / 200 / 400 radial nodes: wall time (cold: elastic matrix built; warm:
  served by drainage_model.physics.elastic_cache) and the maximum errors over the run of the central
  gap (nm) and of the force (relative to max |F|);
* the paper's algorithm (drainage_model.solver.picard_scheme, 500 uniform nodes, dt_hat = 0.00667,
  0.01 nm iteration tolerance): the lab's adaptive under-relaxed fixed point ("adaptive",
  the paper's method) and the coupled-linear-solve variant ("coupled"); for Fig. 4b h_s = 35
  nm also dt_hat/2 and dt_hat/4.

Errors are against a converged run of our solver: 401 and 801 nodes at rtol 1e-10, Richardson-
extrapolated in space (second order); its own accuracy is reported (difference between the
(201, 401) and (401, 801) extrapolations, an upper estimate of the (401, 801) one's error).

Then it prints: (a) the speed ratio picard / NDF at equal or better accuracy (both errors),
(b) the wall time at which Fig. 4b (h_s = 35 nm, 120 s) reaches a central-gap error <= 0.05
nm, (c) the cost growth with N (elastic matrix, integration, steps, LU), (d) cold vs warm
elastic-matrix start, and a cProfile summary of the remaining cost. Writes the diagram to
``--png``.

Timing: BLAS pinned to one thread (threadpoolctl, after importing scipy.linalg); every NDF
time is the minimum over ``--repeat`` runs (the machine is shared); picard runs are long
(seconds) and run cold, twice at the paper's dt_hat (minimum), once at dt_hat/2 and /4.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import contextlib  # noqa: E402
import cProfile  # noqa: E402
import dataclasses as dc  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import pstats  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402  (load scipy's BLAS before limiting it)
from scipy.interpolate import CubicSpline  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(limits=1, user_api="blas")

from doc_page import captured, write_section  # noqa: E402  (benchmarks/ is sys.path[0])

from drainage_model.physics import elastic_cache as ec  # noqa: E402
from drainage_model.physics.elastic_operator import elastic_matrix_for  # noqa: E402
from drainage_model.physics.radial_grid import zone_grid  # noqa: E402
from drainage_model.scenario.parameters import Scenario  # noqa: E402
from drainage_model.solver.error_estimate import ZONE_DEPTH  # noqa: E402
from drainage_model.solver.numerics_plan import ZONE_FRACTION, plan_numerics  # noqa: E402
from drainage_model.solver.picard_scheme import PAPER_DT_HAT, simulate_picard  # noqa: E402
from drainage_model.solver.protocol_run import run_protocol  # noqa: E402
from drainage_model.solver.simulation import simulate  # noqa: E402
from drainage_model.solver.stepper import DrainageSolver, default_grid  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
GAP_TARGET = 0.05e-9  # (b): central-gap error target, m
#: numerics.accuracy of the accuracy-driven curve (m): pilot, run and companion all counted
ACCURACIES = (0.5e-9, 0.2e-9, 0.1e-9, 0.05e-9, 0.02e-9)
TIME_TARGET = 0.1  # (b): wall-time target, s


# ------------------------------------------------------------------ scenes
def _replace(s: Scenario, **sections) -> Scenario:
    return dc.replace(s, **{k: dc.replace(getattr(s, k), **v) for k, v in sections.items()})


def scenes() -> dict[str, Scenario]:
    b = Scenario.default()  # Fig. 4b: delta 54 um, R 19.1 mm, h0 1974 nm, V 62 nm/s, hs 35 nm
    return {
        "fig4a": _replace(b, geometry=dict(sphere_radius=15.5e-3),
                          coating=dict(thickness=147e-6, youngs_modulus=1.05e6),
                          fluid=dict(shifted_plane=0.0),
                          apparatus=dict(initial_gap=2558e-9),
                          protocol=dict(drive_velocity=52e-9, end_time=150.0,
                                        profile_times=(95.2,))),
        "fig4b_hs35": b,
        "fig4b_hs0": _replace(b, fluid=dict(shifted_plane=0.0)),
        "constant_force": _replace(b, protocol=dict(motor_stop_time=50.0)),
        "thick_330um": _replace(b, coating=dict(thickness=330e-6)),
        "thin_11um": _replace(b, geometry=dict(sphere_radius=10.9e-3),
                              coating=dict(thickness=11e-6, youngs_modulus=0.95e6)),
    }


def with_numerics(s: Scenario, **kw) -> Scenario:
    return dc.replace(s, numerics=dc.replace(s.numerics, **kw))


# ------------------------------------------------------------------ runs
def build_time(s: Scenario, repeat: int) -> float:
    """Cold elastic-matrix build on the default grid (min over repeats; in-process cache
    cleared and the disk cache off)."""
    g = default_grid(s)
    best = math.inf
    old_env = os.environ.get("DRAINAGE_CACHE_DIR")
    os.environ["DRAINAGE_CACHE_DIR"] = "off"
    try:
        for _ in range(repeat):
            ec.clear_cache()
            t0 = time.perf_counter()
            elastic_matrix_for(s, g)
            best = min(best, time.perf_counter() - t0)
    finally:
        if old_env is None:
            os.environ.pop("DRAINAGE_CACHE_DIR", None)
        else:
            os.environ["DRAINAGE_CACHE_DIR"] = old_env
    return best


@contextlib.contextmanager
def pilot_included():
    """Runs inside recompute their numerics plan (the pilot pair): the plan cache's look-up
    is bypassed (nothing is read, memory or disk); the elastic matrices stay cached (warm)."""
    from drainage_model.solver import plan_cache

    load = plan_cache.load_plan
    plan_cache.load_plan = lambda key: None
    try:
        yield
    finally:
        plan_cache.load_plan = load


@contextlib.contextmanager
def caches_off():
    """Nothing cached inside: the elastic matrices (in-process LRU and disk) and the numerics
    plans are built anew; the settings are restored afterwards."""
    from drainage_model.solver import plan_cache

    old_env = os.environ.get("DRAINAGE_CACHE_DIR")
    os.environ["DRAINAGE_CACHE_DIR"] = "off"
    plan_cache.clear_memory()
    ec.clear_cache()
    limit = ec.cache_info().max_bytes
    ec.set_cache_limit(0)
    try:
        yield
    finally:
        ec.set_cache_limit(limit)
        if old_env is None:
            os.environ.pop("DRAINAGE_CACHE_DIR", None)
        else:
            os.environ["DRAINAGE_CACHE_DIR"] = old_env


def cold_accuracy_run(s: Scenario, **simulate_options) -> float:
    """Wall time of one ``simulate`` with both elastic-matrix caches and the plan cache off
    (the pilot pair runs, for accuracy-driven numerics)."""
    with caches_off():
        t0 = time.perf_counter()
        simulate(s, **simulate_options)
        return time.perf_counter() - t0


def run_ndf(s: Scenario):
    """One warm run (elastic matrix from the cache, which the caller has filled)."""
    t0 = time.perf_counter()
    g = default_grid(s)
    K = elastic_matrix_for(s, g)
    res = simulate(s, solver=DrainageSolver(s, grid=g, elastic_matrix=K), keep_gaps=True)
    return time.perf_counter() - t0, res


def timed_ndf(s: Scenario, repeat: int):
    walls, res = [], None
    for _ in range(repeat):
        w, res = run_ndf(s)
        walls.append(w)
    return min(walls), res


def errors(res, ref) -> tuple[float, float]:
    """Max |central gap error| (m) and max |force error| / max |F_ref| over common times."""
    t, ia, ib = np.intersect1d(res.time, ref["t"], return_indices=True)
    if t.size < 0.5 * ref["t"].size:
        return math.inf, math.inf
    eh = float(np.max(np.abs(res.central_gap[ia] - ref["h"][ib])))
    ef = float(np.max(np.abs(res.hydrodynamic_force[ia] - ref["F"][ib]))
               / np.max(np.abs(ref["F"])))
    return eh, ef


def reference(s: Scenario, quick: bool) -> dict:
    """Richardson (order 2 in space) of (401, 801)-node runs at rtol 1e-10 (quick: 201/401)."""
    nodes = (101, 201, 401) if quick else (201, 401, 801)
    runs = {}
    t0 = time.perf_counter()
    for n in nodes:
        runs[n] = simulate(with_numerics(s, radial_nodes=n, rtol=1e-10, atol=1e-16),
                           error_estimate=False)
    wall = time.perf_counter() - t0

    # with contact (h_s > 0, stiff coatings) the runs stop at slightly different times: use
    # the output times common to all three (the contact rows are off the output grid)
    t = np.intersect1d(np.intersect1d(runs[nodes[0]].time, runs[nodes[1]].time),
                       runs[nodes[2]].time)
    idx = {n: np.searchsorted(runs[n].time, t) for n in nodes}

    def col(n, name):
        return getattr(runs[n], name)[idx[n]]

    def rich(a, b, name):
        return col(b, name) + (col(b, name) - col(a, name)) / 3.0

    n0, n1, n2 = nodes
    h = rich(n1, n2, "central_gap")
    F = rich(n1, n2, "hydrodynamic_force")
    h_coarse = rich(n0, n1, "central_gap")
    F_coarse = rich(n0, n1, "hydrodynamic_force")
    tc = None
    if all(runs[n].contact is not None for n in nodes):
        tcs = [runs[n].contact.time for n in nodes]
        tc = tcs[2] + (tcs[2] - tcs[1]) / 3.0
    return dict(t=t, h=h, F=F, nodes=nodes, wall=wall, tc=tc,
                est_h_fine=float(np.max(np.abs(col(n2, "central_gap") - col(n1, "central_gap")))
                                 / 3.0),
                est_h=float(np.max(np.abs(h - h_coarse))),
                est_F=float(np.max(np.abs(F - F_coarse)) / np.max(np.abs(F))),
                order=float(np.log2(
                    np.max(np.abs(col(n1, "central_gap") - col(n0, "central_gap")))
                    / np.max(np.abs(col(n2, "central_gap") - col(n1, "central_gap"))))))


REF_PANELS = (800, 1600)


def zone_reference(s, zone_radius=None):
    """Converged contact-zone profiles: Richardson extrapolation (order 2) of 800/1600-panel
    zone grids at rtol 1e-10 (the zone radius of the scenario's plan unless given); returns
    ``(r, t, H)`` with ``H[k]`` the gap at the 801 nodes ``r`` at time ``t[k]``."""
    if zone_radius is None:
        zone_radius = plan_numerics(with_numerics(s, accuracy=0.02e-9),
                                    DrainageSolver).zone_radius
    runs = []
    for n in REF_PANELS:
        g = zone_grid(s.outer_radius, n, zone_radius, ZONE_FRACTION)
        sol = DrainageSolver(s, grid=g, rtol=1e-10)
        res = run_protocol(s, sol, wall0=time.perf_counter(), setup_time=0.0, keep_gaps=True)
        runs.append((g.r, res.extra["gap_times"], res.extra["gaps"]))
    (r1, t1, H1), (r2, t2, H2) = runs
    assert np.array_equal(r2[::2], r1)
    t, i1, i2 = np.intersect1d(t1, t2, return_indices=True)  # a contact may end one earlier
    return r1, t, H2[i2][:, ::2] + (H2[i2][:, ::2] - H1[i1]) / 3.0


def measured_errors(res, ref):
    """Max errors (m) of the run against the reference over their common times."""
    r_ref, t_ref, H_ref = ref
    t, H, r = res.extra["gap_times"], res.extra["gaps"], res.extra["gap_r"]
    common, i, j = np.intersect1d(t, t_ref, return_indices=True)
    e_prof = e0 = emin = 0.0
    for a, b in zip(i, j, strict=True):
        h_ref = CubicSpline(r_ref, H_ref[b])(r)
        zone = h_ref <= H_ref[b].min() + ZONE_DEPTH
        err = np.abs(H[a] - h_ref)
        e_prof = max(e_prof, float(np.max(err[zone])))
        e0 = max(e0, float(err[0]))
        emin = max(emin, abs(float(H[a].min() - H_ref[b].min())))
    return e_prof, e0, emin

def profile_error(res, ref_zone) -> float:
    """Largest error (m) of the run's contact-zone profile against :func:`zone_reference`."""
    return measured_errors(res, ref_zone)[0]


# ------------------------------------------------------------------ report pieces
def cost_growth(s: Scenario, nodes, repeat: int) -> list[dict]:
    rows = []
    for n in nodes:
        sn = with_numerics(s, radial_nodes=n, rtol=1e-6)
        build = build_time(sn, repeat)
        g = default_grid(sn)
        t0 = time.perf_counter()
        elastic_matrix_for(sn, g)
        hit = time.perf_counter() - t0
        warm, res = timed_ndf(sn, repeat)
        A = np.random.default_rng(0).standard_normal((n - 1, n - 1)) + n * np.eye(n - 1)
        lu = math.inf
        for _ in range(5):
            t0 = time.perf_counter()
            scipy.linalg.lu_factor(A, check_finite=False)
            lu = min(lu, time.perf_counter() - t0)
        st = res.stats
        rows.append(dict(n=n, build=build, hit=hit, warm=warm, cold=warm + build,
                         steps=st["steps"], rejected=st["rejected_steps"],
                         newton=st["newton_iterations"], lu=st["lu_decompositions"],
                         jac=st["njev"], t_lu=lu))
    return rows


def profile_summary(s: Scenario, runs: int = 10) -> list[tuple[str, float]]:
    g = default_grid(s)
    K = elastic_matrix_for(s, g)
    pr = cProfile.Profile()
    pr.enable()
    for _ in range(runs):
        simulate(s, solver=DrainageSolver(s, grid=g, elastic_matrix=K))
    pr.disable()
    st = pstats.Stats(pr)
    total = st.total_tt
    groups = {
        "LU factorisation (lu_factor)": ("lu_factor",),
        "LU solves (lu_solve)": ("lu_solve", "_lu_solve"),
        "Jacobian assembly (tridiag x dense)": ("_jacobian",),
        "gap h = h_b - X_m + C p (dense matvec)": ("gap",),
        "Reynolds residual L(h) p + mobility": ("apply", "face_coefficients", "__call__",
                                                 "jacobian_parts"),
        "Newton loop (norms, C dy matvec)": ("_newton",),
        "step control / BDF differences": ("_step", "change_differences", "_compute_r",
                                           "dense_weights", "_dense", "_h_scale"),
        "outputs, profiles, morphology": ("outputs_at", "profile_at", "classify_profile",
                                          "simulate"),
    }
    acc = {k: 0.0 for k in groups}
    other = 0.0
    for (_, _, name), (_, _, tt, _, _) in st.stats.items():
        for k, names in groups.items():
            if name in names:
                acc[k] += tt
                break
        else:
            other += tt
    acc["numpy/scipy wrappers and other"] = other
    top = sorted(((tt, ct, nc, f"{Path(fn).name}:{name}") for (fn, _, name), (_, nc, tt, ct, _)
                  in st.stats.items()), reverse=True)[:10]
    return ([(k, v / total) for k, v in sorted(acc.items(), key=lambda kv: -kv[1])],
            total / runs, [(tt / total, ct / total, nc // runs, nm) for tt, ct, nc, nm in top])


# ------------------------------------------------------------------ plot
def plot(path: Path, data: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(data)
    panels = (("eh", "max |central gap error| [nm]", 1e9),
              ("ef", "max |force error| / max F", 1.0),
              ("ep", "max |contact-zone profile error| [nm]", 1e9))
    ncols = len(panels)
    nrows = len(names)
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.6 * ncols, 3.4 * nrows), squeeze=False)
    colors = {100: "tab:blue", 200: "tab:green", 400: "tab:purple"}
    for i, name in enumerate(names):
        d = data[name]
        for j, (key, label, scale) in enumerate(panels):
            ax = axes[i][j]
            for n in sorted({r["n"] for r in d["ndf"]}):
                rows = sorted((r for r in d["ndf"] if r["n"] == n), key=lambda r: -r["rtol"])
                x = [r[key] * scale for r in rows]
                ax.plot(x, [r["cold"] for r in rows], "o-", color=colors.get(n, "k"),
                        label=f"NDF N={n} (cold)", ms=4)
                ax.plot(x, [r["warm"] for r in rows], "o--", color=colors.get(n, "k"),
                        mfc="none", ms=4, lw=0.8, label=f"NDF N={n} (warm K)")
                for r, xx in zip(rows, x, strict=True):
                    if r["rtol"] in (1e-4, 1e-9):
                        ax.annotate(f"{r['rtol']:.0e}", (xx, r["cold"]), fontsize=6,
                                    textcoords="offset points", xytext=(3, 3))
            acc = d.get("accuracy", [])
            if acc:
                x = [r[key] * scale for r in acc]
                ax.plot(x, [r["cold"] for r in acc], "*-", color="k", ms=7,
                        label="accuracy-driven (cold; pilot + run + companion)")
                ax.plot(x, [r["warm"] for r in acc], "*--", color="k", mfc="none", ms=7,
                        lw=0.8, label="accuracy-driven (warm K)")
                for r, xx in zip(acc, x, strict=True):
                    ax.annotate(f"{r['accuracy'] * 1e9:g} nm", (xx, r["warm"]), fontsize=6,
                                textcoords="offset points", xytext=(3, -8))
            for p in d["picard"]:
                mk = "s" if p["relaxation"] == "adaptive" else "D"
                ax.plot(p[key] * scale, p["wall"], mk, color="tab:red" if mk == "s"
                        else "tab:orange", ms=7,
                        label=f"paper ({p['relaxation']}, dt^={p['dt_hat']:.3g})")
            if key != "ep":
                ax.axvline(d["ref"]["est_h" if key == "eh" else "est_F"] * scale, color="0.6",
                           ls=":", lw=1)
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(label)
            ax.set_ylabel("wall time [s]")
            ax.set_title(name, fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
            if i == 0 and j == 0:
                ax.legend(fontsize=6, loc="best")
    fig.suptitle("Work-precision: adaptive NDF on fixed sinh grids (circles), accuracy-driven "
                 "runs incl. pilot and companion (stars),\nthe paper's fixed-step Picard "
                 "(squares/diamonds); dotted: reference accuracy", fontsize=11)
    fig.tight_layout(rect=(0, 0, 1, 0.985))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


# ------------------------------------------------------------------ main
def main(argv=None) -> None:
    """Run the benchmark and write its section of docs/performance/work_precision.md."""
    with captured() as out:
        args = _run(argv)
    if not args.quick and args.page:
        page = write_section("work_precision.md", "work_precision.py",
                             "python benchmarks/work_precision.py", out.getvalue(),
                             figure="../work_precision.png")
        print(f"wrote {page}")


def _run(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="reduced run: 2 scenes, N 100/200, 3 rtols, coupled picard only")
    ap.add_argument("--repeat", type=int, default=3, help="timing repeats (minimum taken)")
    ap.add_argument("--png", type=Path, default=ROOT / "docs" / "work_precision.png")
    ap.add_argument("--scenes", nargs="*", default=None, help="subset of scene names")
    ap.add_argument("--no-page", dest="page", action="store_false",
                    help="do not rewrite docs/performance/work_precision.md (--quick never does)")
    args = ap.parse_args(argv)
    quick = args.quick
    all_scenes = scenes()
    names = args.scenes or (["fig4b_hs35", "fig4a"] if quick else list(all_scenes))
    nodes = (100, 200) if quick else (100, 200, 400)
    rtols = (1e-4, 1e-6, 1e-8) if quick else (1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
    repeat = 1 if quick else args.repeat
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"python {platform.python_version()}, BLAS threads 1, repeats {repeat}")
    data = {}
    t_start = time.perf_counter()
    for name in names:
        s0 = all_scenes[name]
        print(f"\n=== {name} (to {s0.protocol.end_time:g} s) ===", flush=True)
        ref = reference(s0, quick)
        ref_zone = zone_reference(s0)
        print(f"reference: {ref['nodes'][1]}/{ref['nodes'][2]} nodes, rtol 1e-10, Richardson; "
              f"observed order {ref['order']:.2f}; est. error h {ref['est_h'] * 1e9:.2e} nm, "
              f"F {ref['est_F']:.1e} (finest grid alone: {ref['est_h_fine'] * 1e9:.2e} nm); "
              f"{ref['wall']:.1f} s", flush=True)
        if ref["tc"] is not None:
            print(f"contact (h = 0 at the shifted plane) at t = {ref['tc']:.4f} s; errors are "
                  "over the output times before it", flush=True)
        indep = ROOT / "tests" / "data" / "fig4a_noslip_reference.npz"
        if name == "fig4a" and indep.exists():
            z = np.load(indep)  # independent solver (Radau IIA, 400/800 panels, Richardson)
            _, ia, ib = np.intersect1d(ref["t"], z["t"], return_indices=True)
            dh = np.max(np.abs(ref["h"][ia] - z["h_center_rich"][ib]))
            dF = np.max(np.abs(ref["F"][ia] - z["F_rich"][ib])) / np.max(np.abs(z["F_rich"]))
            print(f"  vs the independent Fig. 4a reference (tests/data): max |dh| "
                  f"{dh * 1e9:.1e} nm, max |dF|/max F {dF:.1e}", flush=True)
        rows = []
        print(f"{'N':>5} {'rtol':>7} {'cold [s]':>9} {'warm [s]':>9} {'steps':>6} "
              f"{'LU':>4} {'err h [nm]':>11} {'err F':>9} {'profile [nm]':>11}"
              + (f" {'t_c [ms]':>9}" if ref["tc"] is not None else ""))
        for n in nodes:
            build = build_time(with_numerics(s0, radial_nodes=n), repeat)
            for rtol in rtols:
                s = with_numerics(s0, radial_nodes=n, rtol=rtol, atol=min(1e-12, rtol * 1e-8))
                warm, res = timed_ndf(s, repeat)
                eh, ef = errors(res, ref)
                ep = profile_error(res, ref_zone)
                rows.append(dict(n=n, rtol=rtol, warm=warm, cold=warm + build, build=build,
                                 eh=eh, ef=ef, ep=ep, steps=res.stats["steps"],
                                 lu=res.stats["lu_decompositions"]))
                tc = "" if res.contact is None or ref["tc"] is None else \
                    f" {abs(res.contact.time - ref['tc']) * 1e3:9.2f}"
                print(f"{n:5d} {rtol:7.0e} {warm + build:9.3f} {warm:9.3f} "
                      f"{res.stats['steps']:6d} {res.stats['lu_decompositions']:4d} "
                      f"{eh * 1e9:11.4f} {ef:9.2e} {ep * 1e9:11.4f}{tc}", flush=True)
        pic = []
        variants = [("coupled", PAPER_DT_HAT)] if quick else [("adaptive", PAPER_DT_HAT),
                                                             ("coupled", PAPER_DT_HAT)]
        if name == "fig4b_hs35" and not quick:
            variants += [("coupled", PAPER_DT_HAT / 2), ("coupled", PAPER_DT_HAT / 4)]
        for relaxation, dt_hat in variants:
            wall = math.inf
            for _ in range(1 if quick or dt_hat != PAPER_DT_HAT else 2):
                ec.clear_cache()
                t0 = time.perf_counter()
                res = simulate_picard(s0, relaxation=relaxation, dt_hat=dt_hat, keep_gaps=True)
                wall = min(wall, time.perf_counter() - t0)
            eh, ef = errors(res, ref)
            ep = profile_error(res, ref_zone)
            st = res.stats
            tc = "" if res.contact is None or ref["tc"] is None else \
                f", contact time error {abs(res.contact.time - ref['tc']) * 1e3:.1f} ms"
            pic.append(dict(relaxation=relaxation, dt_hat=dt_hat, wall=wall, eh=eh, ef=ef, ep=ep,
                            steps=st["steps"], iterations=st["iterations"],
                            max_it=st["max_step_iterations"], unconv=st["unconverged_steps"]))
            print(f"paper/picard {relaxation:8s} dt^={dt_hat:.5f}: wall {wall:8.2f} s, "
                  f"{st['steps']} steps, {st['iterations']} iterations (max "
                  f"{st['max_step_iterations']}/step, {st['unconverged_steps']} unconverged), "
                  f"err h {eh * 1e9:.4f} nm, err F {ef:.2e}, err profile {ep * 1e9:.4f} nm{tc}",
                  flush=True)
        acc_rows = []
        for acc in ACCURACIES:
            sa = with_numerics(s0, accuracy=acc)
            cold = cold_accuracy_run(sa)
            warm, res = math.inf, None
            for _ in range(repeat):
                with pilot_included():
                    t0 = time.perf_counter()
                    res = simulate(sa, keep_gaps=True)
                    warm = min(warm, time.perf_counter() - t0)
            eh, ef = errors(res, ref)
            ep = profile_error(res, ref_zone)
            est = res.error_estimate
            acc_rows.append(dict(accuracy=acc, warm=warm, cold=cold, eh=eh, ef=ef, ep=ep,
                                 n=res.stats.get("radial_nodes"), rtol=res.stats.get("rtol"),
                                 est_h=est.central_gap, est_F=est.force))
            print(f"accuracy {acc * 1e9:5.2f} nm: N = {res.stats.get('radial_nodes')}, rtol "
                  f"{res.stats.get('rtol', 0):.1e}, cold {cold:.3f} s, warm {warm:.3f} s, "
                  f"err h {eh * 1e9:.4f} nm (estimate {est.central_gap * 1e9:.4f}), err F "
                  f"{ef:.2e} (estimate {est.force:.1e}), err profile {ep * 1e9:.4f} nm "
                  f"(estimate {est.profile * 1e9:.4f})", flush=True)
        data[name] = dict(ref=ref, ndf=rows, picard=pic, accuracy=acc_rows)

    # ---------------- (a) speed ratio at equal or better accuracy
    print("\n(a) speed ratio picard / NDF at equal or better accuracy (both max errors "
          "<= the picard run's); NDF cold = elastic matrix built, as for picard")
    print(f"{'scene':>15} {'picard':>18} {'t_pic [s]':>10} {'err h [nm]':>10} {'err F':>8} "
          f"{'NDF (N, rtol)':>14} {'t_NDF cold':>10} {'ratio cold':>10} {'ratio warm':>10}")
    ratios = []
    for name, d in data.items():
        for p in d["picard"]:
            ok = [r for r in d["ndf"] if r["eh"] <= p["eh"] and r["ef"] <= p["ef"]]
            if not ok:
                print(f"{name:>15} {p['relaxation']:>9}@{p['dt_hat']:.5f}: no NDF run as accurate")
                continue
            best = min(ok, key=lambda r: r["cold"])
            bw = min(ok, key=lambda r: r["warm"])
            rc, rw = p["wall"] / best["cold"], p["wall"] / bw["warm"]
            if p["dt_hat"] == PAPER_DT_HAT:
                ratios.append((name, p["relaxation"], rc, rw))
            print(f"{name:>15} {p['relaxation']:>9}@{p['dt_hat']:.5f} {p['wall']:10.2f} "
                  f"{p['eh'] * 1e9:10.3f} {p['ef']:8.1e} {best['n']:>6d}, {best['rtol']:.0e} "
                  f"{best['cold']:10.3f} {rc:10.0f}x {rw:9.0f}x")
    if ratios:
        rc_min = min(r[2] for r in ratios)
        print(f"    minimum over scenes at the paper's dt_hat: {rc_min:.0f}x cold "
              f"(target >= 100x: {'met' if rc_min >= 100 else 'NOT met'})")

    # ---------------- (b) Fig. 4b, hs = 35 nm: time to 0.05 nm
    if "fig4b_hs35" in data:
        s0 = all_scenes["fig4b_hs35"]
        ref = data["fig4b_hs35"]["ref"]
        extra = [] if quick else [(n, rtol) for n in (120, 140, 160, 180, 250, 300)
                                  for rtol in (1e-4, 3e-5, 1e-5, 3e-6, 1e-6)]
        cand = [dict(r) for r in data["fig4b_hs35"]["ndf"]]
        for n, rtol in extra:
            s = with_numerics(s0, radial_nodes=n, rtol=rtol, atol=min(1e-12, rtol * 1e-8))
            build = build_time(s, repeat)
            warm, res = timed_ndf(s, repeat)
            eh, ef = errors(res, ref)
            cand.append(dict(n=n, rtol=rtol, warm=warm, cold=warm + build, eh=eh, ef=ef,
                             steps=res.stats["steps"]))
        ok = [r for r in cand if r["eh"] <= GAP_TARGET]
        print(f"\n(b) Fig. 4b hs = 35 nm to 120 s, central-gap error <= "
              f"{GAP_TARGET * 1e9:.2f} nm (target wall <= {TIME_TARGET} s):")
        if ok:
            bc = min(ok, key=lambda r: r["cold"])
            bw = min(ok, key=lambda r: r["warm"])
            print(f"    cold (elastic matrix built): {bc['cold']:.3f} s at N = {bc['n']}, "
                  f"rtol {bc['rtol']:.0e} (err {bc['eh'] * 1e9:.4f} nm, {bc['steps']} steps)")
            print(f"    warm (matrix cached):        {bw['warm']:.3f} s at N = {bw['n']}, "
                  f"rtol {bw['rtol']:.0e} (err {bw['eh'] * 1e9:.4f} nm, {bw['steps']} steps)")
            print(f"    target {'met' if bw['warm'] <= TIME_TARGET else 'NOT met'} warm, "
                  f"{'met' if bc['cold'] <= TIME_TARGET else 'NOT met'} cold")
        else:
            print("    not reached by any configuration")
        best_s = (with_numerics(s0, radial_nodes=bw["n"], rtol=bw["rtol"],
                                atol=min(1e-12, bw["rtol"] * 1e-8)) if ok else s0)

        # ---------------- (c) cost growth with N, (d) cold vs warm
        gn = (100, 200, 400) if quick else (100, 200, 400, 800)
        rows = cost_growth(s0, gn, repeat)
        print("\n(c) cost growth with N (Fig. 4b hs = 35 nm, rtol 1e-6)")
        print(f"{'N':>5} {'K build [s]':>11} {'integr. [s]':>11} {'steps':>6} {'rej':>4} "
              f"{'Newton':>7} {'LU':>4} {'Jac':>4} {'one LU [ms]':>11} {'LU total [s]':>12}")
        for r in rows:
            print(f"{r['n']:5d} {r['build']:11.3f} {r['warm']:11.3f} {r['steps']:6d} "
                  f"{r['rejected']:4d} {r['newton']:7d} {r['lu']:4d} {r['jac']:4d} "
                  f"{r['t_lu'] * 1e3:11.2f} {r['lu'] * r['t_lu']:12.3f}")
        print("\n(d) cold vs warm elastic-matrix start (Fig. 4b, default grid)")
        print(f"{'N':>5} {'build (cold) [s]':>16} {'cache hit [ms]':>14} {'run cold [s]':>12} "
              f"{'run warm [s]':>12} {'speed-up':>8}")
        for r in rows:
            print(f"{r['n']:5d} {r['build']:16.3f} {r['hit'] * 1e3:14.3f} {r['cold']:12.3f} "
                  f"{r['warm']:12.3f} {r['cold'] / r['warm']:7.1f}x")

        # ---------------- profile
        groups, per_run, top = profile_summary(best_s, runs=3 if quick else 10)
        print(f"\nprofile of the (b) configuration (N = {best_s.numerics.radial_nodes}, rtol "
              f"{best_s.numerics.rtol:.0e}, warm), {per_run * 1e3:.0f} ms/run under cProfile:")
        for k, f in groups:
            print(f"    {f * 100:5.1f} %  {k}")
        print("  top functions (own time, cumulative, calls per run):")
        for tt, ct, nc, nm in top:
            print(f"    {tt * 100:5.1f} % own {ct * 100:5.1f} % cum {nc:6d}  {nm}")

    plot(args.png, data)
    print(f"\nwrote {args.png} (total benchmark time {time.perf_counter() - t_start:.0f} s)")
    sys.stdout.flush()
    return args


if __name__ == "__main__":
    main()
