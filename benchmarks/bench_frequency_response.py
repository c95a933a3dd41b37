"""Cost per distance of the small-amplitude oscillatory response (``linear_response``).

Run:  python benchmarks/bench_frequency_response.py [--repeat 5] [--nodes 201 301 401 801]

One BLAS thread. For each coating and node count: the **warm** cost per distance (elastic
matrix in the in-process cache: grid, operator lookup, Reynolds assembly, the complex dense
solve and the nested-grid error estimate; minimum over repeats of a call at one distance),
the same without the error estimate, and the **cold** cost (in-process cache cleared, disk
cache off: the elastic-matrix build included). The relative error estimate of ``G''`` is
printed with each row (``G_loss_error/|G*|``).

Cases (R = 10 mm, eta = 0.1 Pa s, E = 1 MPa, nu = 0.5, r_max = R):

* ``rigid``: D = 10 nm (real tridiagonal solve);
* ``half_space``: D = 10 nm at D/D_c = 0.3;
* ``layered``: delta = sqrt(2 R D), D = 100 nm at D/D_c = 1 (xi quadrature: 6528 nodes);
* ``thin_layer``: delta = 80 nm (two-term operator), D = 10 nm at nu_I = 1.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses as dc  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import scipy.linalg  # noqa: E402,F401  (load scipy's BLAS before limiting it)
from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(limits=1, user_api="blas")

sys.path.insert(0, str(Path(__file__).resolve().parent))

from work_precision import caches_off  # noqa: E402

from drainage_model.scenario.parameters import Scenario  # noqa: E402
from drainage_model.solver.frequency_response import linear_response  # noqa: E402

R, ETA, E, NU = 10e-3, 0.1, 1e6, 0.5
E_STAR = E / (1 - NU**2)


def scenario(model: str, thickness: float | None = None) -> Scenario:
    s = Scenario.default()
    return dc.replace(
        s,
        geometry=dc.replace(s.geometry, sphere_radius=R),
        coating=dc.replace(s.coating, model=model, youngs_modulus=E, poisson_ratio=NU,
                           thickness=thickness),
        fluid=dc.replace(s.fluid, viscosity=ETA, shifted_plane=0.0),
        apparatus=dc.replace(s.apparatus, initial_gap=10e-9),
        numerics=dc.replace(s.numerics, outer_radius=R),
    )


def omega_at(distance: float, ratio: float) -> float:
    return (distance / ratio / (8 * R)) ** 1.5 * E_STAR / ETA


def cases():
    d_layer = 100e-9
    delta_thin = 80e-9
    return [
        ("rigid", scenario("rigid"), 10e-9, 1.0),
        ("half_space", scenario("half_space"), 10e-9, omega_at(10e-9, 0.3)),
        ("layered", scenario("layered", math.sqrt(2 * R * d_layer)), d_layer,
         omega_at(d_layer, 1.0)),
        ("thin_layer", scenario("layered", delta_thin), 10e-9,
         (E / 3) * (10e-9) ** 3 / (4 * ETA * delta_thin**3)),
    ]


def best_of(fn, repeat: int) -> float:
    best = math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def cold_time(fn) -> float:
    """Wall time of ``fn()`` with nothing cached (work_precision.caches_off)."""
    with caches_off():
        t0 = time.perf_counter()
        fn()
        return time.perf_counter() - t0


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--nodes", type=int, nargs="+", default=[201, 301, 401, 801])
    args = ap.parse_args(argv)
    print(f"# {platform.processor() or platform.machine()}, python {platform.python_version()}, "
          "1 BLAS thread; times per distance (ms), minimum of "
          f"{args.repeat} warm repeats")
    print(f"{'case':<11} {'nodes':>5} {'warm':>9} {'warm, no est.':>14} {'cold':>9} "
          f"{'est. err G_loss/|G*|':>21}")
    for _, s, D, w in cases():  # one-time costs (imports, quadrature rules) out of the table
        linear_response(s, D, w, radial_nodes=21)
    for name, s, D, w in cases():
        for n in args.nodes:
            def call(est=True, s=s, D=D, w=w, n=n):
                return linear_response(s, D, w, radial_nodes=n, estimate_error=est)[0]

            cold = cold_time(call)
            res = call()  # fills the cache
            warm = best_of(call, args.repeat)
            warm_plain = best_of(lambda call=call: call(False), args.repeat)
            err = res.G_loss_error / abs(res.complex_stiffness)
            print(f"{name:<11} {n:>5} {1e3 * warm:>9.2f} {1e3 * warm_plain:>14.2f} "
                  f"{1e3 * cold:>9.1f} {err:>21.2e}")


if __name__ == "__main__":
    main()
