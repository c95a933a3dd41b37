"""The stiff-spring scene against the default Fig. 4b run: wall time, peak memory, nodes, and
the error against a finer run on the same grid map.

Run:  python benchmarks/stiff_spring.py [--repeat 2] [--reference]

Fig. 4b (``Scenario()``) and the stiff spring (k = 1e6 N/m, to 60 s: the film flattens over
~300 um and the edge of the contact zone travels out to ~300 um) each run ``simulate`` in a
fresh subprocess (one BLAS thread, an empty plan cache: the pilot pairs are included), which
prints its wall time and peak RSS; the ratio is what to read (the machine may be shared:
repeat and take minima). ``--reference`` then runs the stiff scene's grid refined once
(twice the panels, same map, a quarter of the tolerance) and reports the run's measured
error ``4/3 |h_N - h_2N|`` (Richardson) over the contact zone against its estimate.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses as dc  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402

CHILD = r"""
import dataclasses as dc, json, resource, sys, time
from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.simulation import simulate
base = Scenario()
if sys.argv[1] == "stiff":
    base = dc.replace(base, apparatus=dc.replace(base.apparatus, spring_constant=1e6),
                      protocol=dc.replace(base.protocol, end_time=60.0, profile_times=()))
t0 = time.perf_counter()
res = simulate(base)
wall = time.perf_counter() - t0
est = res.error_estimate
st = res.stats
print(json.dumps(dict(wall=wall, rss=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
                      nodes=st["radial_nodes"], refinements=st["accuracy_refinements"],
                      estimate=est.profile, met=est.met, pilot=st["pilot_wall_time"])))
"""


def stiff_scenario():
    from drainage_model.scenario.parameters import Scenario

    base = Scenario()
    return dc.replace(base, apparatus=dc.replace(base.apparatus, spring_constant=1e6),
                      protocol=dc.replace(base.protocol, end_time=60.0, profile_times=()))


def child(scene: str) -> dict:
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, DRAINAGE_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, "-c", CHILD, scene], env=env, check=True,
                             capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def reference() -> None:
    import numpy as np

    from drainage_model.physics.radial_grid import refined_grid
    from drainage_model.solver.numerics_plan import plan_numerics
    from drainage_model.solver.protocol_run import run_protocol
    from drainage_model.solver.stepper import DrainageSolver

    s = stiff_scenario()
    plan = plan_numerics(s, DrainageSolver)
    runs = []
    for g, tol in ((plan.grid, plan.rtol), (refined_grid(plan.grid), plan.rtol / 4)):
        sol = DrainageSolver(s, grid=g, rtol=tol, max_step=plan.max_step)
        samples = runs[0].extra["gap_times"] if runs else None
        runs.append(run_protocol(s, sol, wall0=0.0, setup_time=0.0, keep_gaps=True,
                                 sample_times=samples, sample_steps=0 if runs else 100))
    Hn = runs[0].extra["gaps"]
    H2 = runs[1].extra["gaps"][:, ::2]
    zone = Hn <= Hn.min(axis=1, keepdims=True) + s.numerics.contact_zone_depth
    err = 4.0 / 3.0 * np.abs(Hn - H2)
    print(f"stiff: {plan.grid.n_nodes} nodes, reference {2 * plan.grid.n_nodes - 1} nodes: "
          f"measured profile error {np.max(np.where(zone, err, 0.0)) * 1e9:.4f} nm, "
          f"h(0) {np.max(err[:, 0]) * 1e9:.4f} nm (accuracy {s.numerics.accuracy * 1e9} nm)")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--reference", action="store_true")
    args = ap.parse_args(argv)
    best: dict[str, dict] = {}
    for _ in range(args.repeat):
        for scene in ("fig4b", "stiff"):
            r = child(scene)
            print(f"{scene:6s} wall {r['wall']:7.2f} s (pilot {r['pilot']:.2f} s)  peak RSS "
                  f"{r['rss'] / 1e6:6.0f} MB  nodes {r['nodes']}  refinements "
                  f"{r['refinements']}  estimate {r['estimate'] * 1e9:.3f} nm met {r['met']}",
                  flush=True)
            if scene not in best or r["wall"] < best[scene]["wall"]:
                best[scene] = r
    print(f"minima: stiff / fig4b wall = {best['stiff']['wall'] / best['fig4b']['wall']:.1f}")
    if args.reference:
        reference()
    return 0


if __name__ == "__main__":
    sys.exit(main())
