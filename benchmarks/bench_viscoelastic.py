"""Cost of a viscoelastic coating against the elastic one: Fig. 4b side by side.

Run:  python benchmarks/bench_viscoelastic.py [--repeat 7]

``simulate(Scenario())`` (the paper's Fig. 4b: accuracy-driven numerics, pilot pair, run and
companion with its error estimate, all included) with ``coating.rheology`` set, in one process
(BLAS on one thread; the machine may be shared: the runs are interleaved, minimum and median of
``--repeat``, warm: the elastic matrices are cached after the first round):

* ``elastic``: the built-in scenario (E = 1.05 MPa);
* ``kelvin_voigt``: long-time E = 1.05 MPa, retardation time 5 s (instantaneously rigid);
* ``sls``: E_inf = 1.05 MPa, E_0 = 3 MPa, relaxation time 2 s (retardation 5.71 s);
* ``prony3``: E_inf = 1.05 MPa and three terms (0.2 MPa, 0.1 s), (0.5 MPa, 1 s), (1 MPa, 10 s).

Printed per case: wall time, steps, rejected steps, Newton iterations, LU decompositions, grid
and tolerance of the plan, the estimated contact-zone profile error, and the model's outcome
(central gap at the paper's 71.2 s profile and at 120 s, minimum gap, shape class).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses as dc  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402,F401  (load scipy's BLAS before limiting it)
from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(limits=1, user_api="blas")

from drainage_model.scenario.parameters import Scenario  # noqa: E402
from drainage_model.solver.simulation import simulate  # noqa: E402

CASES = {
    "elastic": {},
    "kelvin_voigt": dict(rheology="kelvin_voigt", retardation_time=5.0),
    "sls": dict(rheology="standard_linear_solid", instantaneous_modulus=3e6,
                relaxation_time=2.0),
    "prony3": dict(rheology="prony", prony_terms=((2e5, 0.1), (5e5, 1.0), (1e6, 10.0))),
}


def scenario(case: str) -> Scenario:
    s = Scenario()
    return dc.replace(s, coating=dc.replace(s.coating, **CASES[case])) if CASES[case] else s


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args(argv)
    scenarios = {c: scenario(c) for c in CASES}
    for s in scenarios.values():  # warm-up: build and cache every matrix
        simulate(s)
    times: dict[str, list[float]] = {c: [] for c in CASES}
    results = {}
    for _ in range(args.repeat):
        for case, s in scenarios.items():
            t0 = time.perf_counter()
            results[case] = simulate(s)
            times[case].append(time.perf_counter() - t0)
    print(f"# {platform.machine()}, Python {platform.python_version()}, numpy {np.__version__},"
          f" load average {os.getloadavg()[0]:.2f}, repeat {args.repeat}")
    base = statistics.median(times["elastic"])
    print(f"{'case':13s} {'min [s]':>8s} {'median':>8s} {'x elastic':>9s} {'steps':>6s} "
          f"{'rej':>4s} {'newton':>7s} {'LU':>4s} {'nodes':>6s} {'rtol':>8s} "
          f"{'est [nm]':>8s}  h(0) 71.2 s / 120 s [nm], h_min [nm], shape")
    for case in CASES:
        r, ts = results[case], times[case]
        st = r.stats
        h71 = float(r.profiles[0].gap[0])  # the profile at 71.2 s
        print(f"{case:13s} {min(ts):8.3f} {statistics.median(ts):8.3f} "
              f"{statistics.median(ts) / base:9.2f} {st['steps']:6d} {st['rejected_steps']:4d} "
              f"{st['newton_iterations']:7d} {st['lu_decompositions']:4d} "
              f"{st['radial_nodes']:6d} {st['rtol']:8.2g} "
              f"{r.error_estimate.profile * 1e9:8.3f}  {h71 * 1e9:.2f} / "
              f"{r.central_gap[-1] * 1e9:.2f}, {r.minimum_gap[-1] * 1e9:.2f}, {r.shape_class}")


if __name__ == "__main__":
    main()
