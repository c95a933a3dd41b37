"""Accuracy on request: does every run meet ``numerics.accuracy``, is its own error
estimate honest, and what does it cost?

Run:  python benchmarks/accuracy.py [--accuracies 0.1,0.02] [--scenes fig4b_hs35,thin_11um]
                                    [--repeat 3] [--picard] [--cli]

For each scene of benchmarks/work_precision.py and each accuracy it runs ``simulate`` (pilot
pair, fine run, companion, refinement if needed) and measures against a converged reference
of our own: Richardson extrapolation of runs on the same zone-grid map (the plan's zone radius)
with 800 and 1600 panels at rtol 1e-10, interpolated onto the run's nodes with a cubic spline.
Reported per run: nodes, rtol, wall time (warm: elastic matrices cached; cold: caches off),
the estimate and the measured error of the contact-zone profile, h(0) and h_min, and the
honesty ratios (measured / estimate must be <= 1.5; estimate / measured <= 10 where the
measured error exceeds 1e-3 nm).

``--picard``: Fig. 4b (h_s = 35 nm) at accuracy 0.05 nm against the paper's own scheme
(``method="picard"``, its default 500 nodes and dt) in the same process, warm and cold.
``--cli``: ``drainage run`` end to end (process start to exit), median of 5, warm disk cache
(elastic matrices and the numerics plan).

Warm runs recompute their plan (the pilot pair) unless said otherwise ("plan cached":
:mod:`drainage_model.solver.plan_cache` serves it).

Timing: BLAS pinned to one thread; the machine is small and may be shared: ratios are
measured side by side in one process.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402,F401  (load scipy's BLAS before limiting it)
from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(limits=1, user_api="blas")

sys.path.insert(0, str(Path(__file__).resolve().parent))

from work_precision import cold_accuracy_run as cold  # noqa: E402
from work_precision import measured_errors as measured  # noqa: E402
from work_precision import pilot_included, scenes  # noqa: E402
from work_precision import zone_reference as reference  # noqa: E402

from drainage_model.solver.numerics_plan import plan_numerics  # noqa: E402
from drainage_model.solver.simulation import simulate  # noqa: E402
from drainage_model.solver.stepper import DrainageSolver  # noqa: E402


def with_accuracy(s, accuracy):
    return s.replace({"numerics.accuracy": accuracy})


def timed(s, repeat):
    """Warm wall time (minimum over ``repeat``), the pilot pair included in every run."""
    walls, res = [], None
    for _ in range(repeat):
        with pilot_included():
            t0 = time.perf_counter()
            res = simulate(s, keep_gaps=True)
            walls.append(time.perf_counter() - t0)
    return min(walls), res


def honesty(meas, est):
    over = meas / est if est > 0 else float("inf")
    under = est / meas if meas > 1e-12 else float("nan")
    ok = over <= 1.5 and (meas <= 1e-12 or under <= 10)
    return over, under, ok


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--accuracies", default="0.1,0.02", help="nm, comma-separated")
    ap.add_argument("--scenes", default=None,
                    help="comma-separated names (default: all six; 'none': only --picard/--cli)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--picard", action="store_true")
    ap.add_argument("--cli", action="store_true")
    args = ap.parse_args(argv)
    accs = [float(a) * 1e-9 for a in args.accuracies.split(",")]
    table = scenes()
    names = (list(table) if not args.scenes else
             [] if args.scenes == "none" else args.scenes.split(","))
    print(f"# python {sys.version.split()[0]}, numpy {np.__version__}, "
          f"load average {os.getloadavg()[0]:.2f}")
    print("scene            acc[nm] nodes  rtol     warm[s] cold[s] | profile est/meas [nm]"
          "  h0 est/meas        hmin est/meas      | ok")
    all_ok = True
    for name in names:
        s0 = table[name]
        plan = plan_numerics(with_accuracy(s0, min(accs)), DrainageSolver)
        t0 = time.perf_counter()
        ref = reference(s0, plan.zone_radius)
        ref_wall = time.perf_counter() - t0
        for acc in accs:
            s = with_accuracy(s0, acc)
            cold_wall = cold(s)
            warm, res = timed(s, args.repeat)
            est = res.error_estimate
            e_prof, e0, emin = measured(res, ref)
            rows = [honesty(e_prof, est.profile), honesty(e0, est.central_gap),
                    honesty(emin, est.minimum_gap)]
            ok = all(r[2] for r in rows) and e_prof <= acc
            all_ok &= ok
            print(f"{name:16s} {acc * 1e9:6.3f} {res.stats['radial_nodes']:5d} "
                  f"{res.stats['rtol']:.2e} {warm:7.3f} {cold_wall:7.3f} | "
                  f"{est.profile * 1e9:.4f}/{e_prof * 1e9:.4f}  "
                  f"{est.central_gap * 1e9:.4f}/{e0 * 1e9:.4f}  "
                  f"{est.minimum_gap * 1e9:.4f}/{emin * 1e9:.4f} | "
                  f"{'ok' if ok else 'MISS'} (refined {res.stats['accuracy_refinements']}x,"
                  f" ref {ref_wall:.0f} s)", flush=True)
    if args.picard:
        s = with_accuracy(table["fig4b_hs35"], 0.05e-9)
        ours_cold = cold(s)
        ours, res = timed(s, args.repeat)
        simulate(s)  # its plan cached from now on
        walls = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            simulate(s)
            walls.append(time.perf_counter() - t0)
        ours_cached = min(walls)
        t0 = time.perf_counter()
        pic = simulate(s, method="picard")
        pic_wall = time.perf_counter() - t0
        t0 = time.perf_counter()
        simulate(s, method="picard")
        pic_warm = time.perf_counter() - t0
        print(f"picard (500 nodes, paper dt): {pic_wall:.2f} s cold, {pic_warm:.2f} s warm; "
              f"ours at 0.05 nm: {ours:.3f} s warm, {ours_cold:.3f} s cold -> "
              f"{pic_warm / ours:.0f}x warm, {pic_wall / ours_cold:.0f}x cold; plan cached "
              f"{ours_cached:.3f} s, {pic_warm / ours_cached:.0f}x warm; "
              f"our h(0) estimate {res.error_estimate.central_gap * 1e9:.4f} nm, picard "
              f"steps {pic.stats.get('steps')}")
    if args.cli:
        import drainage_model

        # as installed by pip (which byte-compiles the package) and as run from a checkout
        # where no bytecode may be written (PYTHONDONTWRITEBYTECODE=1: every module compiled
        # from source in every process)
        prefix = tempfile.mkdtemp(prefix="drainage-pyc-")
        env_pyc = dict(os.environ, PYTHONPYCACHEPREFIX=prefix)
        env_pyc.pop("PYTHONDONTWRITEBYTECODE", None)
        subprocess.run([sys.executable, "-m", "compileall", "-q",
                        str(Path(drainage_model.__file__).parent)], check=True, env=env_pyc)
        env_src = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
        env_src.pop("PYTHONPYCACHEPREFIX", None)
        for label, env in (("bytecode cached (a pip install)", env_pyc),
                           ("no bytecode written (PYTHONDONTWRITEBYTECODE=1)", env_src)):
            walls = []
            for _ in range(6):
                t0 = time.perf_counter()
                subprocess.run([sys.executable, "-m", "drainage_model.cli", "run", "-q"],
                               check=True, env=env)
                walls.append(time.perf_counter() - t0)
            print(f"drainage run end to end, {label}: median of 5 (after 1 warm-up) "
                  f"{statistics.median(walls[1:]):.3f} s; all: "
                  + ", ".join(f"{w:.3f}" for w in walls))
    return 0 if all_ok else 1


if __name__ == "__main__":
    sys.exit(main())
