"""Speed of the solver on the default scenario (the paper's Fig. 4b), with its error.

Run:  python benchmarks/bench_solver_speed.py [--repeat 7]

Side by side in one process (BLAS on one thread; the machine may be shared: minimum and median
of interleaved repeats), warm (elastic matrices cached) and cold (caches off):

* ``default``: ``simulate(Scenario.default())`` -- accuracy-driven numerics (0.1 nm: pilot pair,
  zone grid, companion run and error estimate all included);
* ``cached``: the same with its numerics plan from the plan cache (a repeated scenario: the
  pilot pair skipped, the run and the estimate as before, bit for bit);
* ``classic``: a fixed 200-node sinh grid at rtol 1e-6, one run, no estimate.

Errors: the largest central-gap and contact-zone profile errors (h <= min h + 500 nm at every
output time) and the force error, against a converged run of our own (zone grid, 800/1600
panels, rtol 1e-10, Richardson-extrapolated; interpolated onto each run's nodes).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses as dc  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402,F401  (load scipy's BLAS before limiting it)
from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(limits=1, user_api="blas")
sys.path.insert(0, str(Path(__file__).resolve().parent))

from accuracy import cold, measured, pilot_included, reference  # noqa: E402

from drainage_model.scenario.parameters import Scenario  # noqa: E402
from drainage_model.solver.numerics_plan import plan_numerics  # noqa: E402
from drainage_model.solver.simulation import simulate  # noqa: E402
from drainage_model.solver.stepper import DrainageSolver  # noqa: E402


def force_error(res, ref_res) -> float:
    t, i, j = np.intersect1d(res.time, ref_res.time, return_indices=True)
    f = ref_res.hydrodynamic_force
    return float(np.max(np.abs(res.hydrodynamic_force[i] - f[j])) / np.max(np.abs(f)))


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    s = Scenario.default()
    classic = dc.replace(s, numerics=dc.replace(s.numerics, radial_nodes=200, rtol=1e-6))
    def with_pilot():
        with pilot_included():
            return simulate(s, keep_gaps=True)

    runs = {"default": with_pilot,
            "cached": lambda: simulate(s, keep_gaps=True),
            "classic": lambda: simulate(classic, error_estimate=False, keep_gaps=True)}
    colds = {"default": cold(s), "cached": math.nan, "classic": cold(classic, error_estimate=False)}
    simulate(s)  # "cached": the plan from the plan cache
    walls = {k: [] for k in runs}
    results = {}
    for _ in range(args.repeat):
        for k, f in runs.items():
            t0 = time.perf_counter()
            results[k] = f()
            walls[k].append(time.perf_counter() - t0)
    plan = plan_numerics(s, DrainageSolver)
    ref = reference(s, plan.zone_radius)
    ref_res = simulate(dc.replace(s, numerics=dc.replace(s.numerics, radial_nodes=801,
                                                         rtol=1e-10, atol=1e-16)),
                       error_estimate=False)
    print(f"machine: {platform.processor() or platform.machine()}, python "
          f"{platform.python_version()}, load average {os.getloadavg()[0]:.2f}")
    for k, res in results.items():
        st = res.stats
        e_prof, e0, _ = measured(res, ref)
        est = res.error_estimate
        est_text = ("no estimate" if est is None else
                    f"estimate: profile {est.profile * 1e9:.4f} nm, h(0) "
                    f"{est.central_gap * 1e9:.4f} nm")
        print(f"{k:8s} {st['radial_nodes']} nodes, rtol {st.get('rtol', 1e-6):.2e}: warm min "
              f"{min(walls[k]):.3f} s median {statistics.median(walls[k]):.3f} s, cold "
              f"{colds[k]:.3f} s; {st['steps']} steps, {st['lu_decompositions']} LU; errors: "
              f"profile {e_prof * 1e9:.4f} nm, h(0) {e0 * 1e9:.4f} nm, force "
              f"{force_error(res, ref_res):.1e}; {est_text}")
    for k in ("default", "cached"):
        ratio = statistics.median(walls[k]) / statistics.median(walls["classic"])
        print(f"{k} / classic wall (medians, warm): {ratio:.2f}")


if __name__ == "__main__":
    main()
