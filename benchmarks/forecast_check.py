"""How close is the run forecast (drainage_model/solver/forecast.py) to the run?

Run:  python benchmarks/forecast_check.py [--scenes fig4b,tight,closing,stiff]

Per scene: the plan (nodes, rtol), the forecast of the run and its companion (steps, wall
time, memory) and the measured wall time and steps of ``simulate`` (plan cached, so the pilot
is not in the measured time; refinements after a miss are, and are listed). One BLAS thread;
the machine may be shared, so the wall times are noisy (the ratio measured / forecast is what
to look at).

Measured (one BLAS thread, shared 2-core machine at load ~7): measured / forecast 0.67 (Fig.
4b, 223 nodes, 0.28 s), 0.69 (Fig. 4b at 0.02 nm, 495 nodes, 1.2 s), 0.89 (the closing film,
221 nodes); the forecast steps 1.3-1.8x the run's. Outside this script: Fig. 4b with k = inf,
hs = 10 nm forecast 15 s for an 835-node run of 53 s (728 steps against 438 forecast; the
machine loaded), and at V = 1 m/s 71-93 s for 1601 nodes against 326 s (2263 steps against
393: the fine grid resolves a rim the 41-node pilot does not have).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses as dc  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

from drainage_model.scenario.parameters import Scenario  # noqa: E402
from drainage_model.solver.forecast import forecast_run  # noqa: E402
from drainage_model.solver.numerics_plan import plan_numerics  # noqa: E402
from drainage_model.solver.simulation import simulate  # noqa: E402
from drainage_model.solver.stepper import DrainageSolver  # noqa: E402


def scenes() -> dict[str, Scenario]:
    base = Scenario.default()
    no_profiles = dc.replace(base.protocol, profile_times=())
    return {
        "fig4b": base,
        "tight": dc.replace(base, numerics=dc.replace(base.numerics, accuracy=0.02e-9)),
        "closing": dc.replace(base, coating=dc.replace(base.coating, thickness=30e-6),
                              fluid=dc.replace(base.fluid, shifted_plane=110e-9),
                              protocol=no_profiles),
        "stiff": dc.replace(base, apparatus=dc.replace(base.apparatus, spring_constant=1e6),
                            protocol=dc.replace(no_profiles, end_time=60.0)),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenes", default="fig4b,tight,closing,stiff")
    args = ap.parse_args(argv)
    table = scenes()
    print("scene     nodes  rtol     steps fc/run  wall fc / run (s)  ratio  MB fc  refinements")
    for name in args.scenes.split(","):
        s = table[name]
        plan = plan_numerics(s, DrainageSolver)  # cached for the run below
        f = forecast_run(s, plan)
        t0 = time.perf_counter()
        res = simulate(s)
        wall = time.perf_counter() - t0
        steps = res.stats.get("steps", 0)
        print(f"{name:8s} {plan.grid.n_nodes:6d}  {plan.rtol:.1e}  {f.steps:5d}/{steps:<5d}  "
              f"{f.wall_time:8.2f} / {wall:8.2f}  {wall / f.wall_time:5.2f}  "
              f"{f.memory / 1e6:5.0f}  {res.stats.get('accuracy_refinements', 0)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
