"""Cost per step of the stepping solver, side by side for two (or more) source trees.

Run:  python benchmarks/bench_step_cost.py --trees /path/to/base /path/to/this [--rounds 3]
                                           [--picard] [--memory-nodes 2593]

Each tree is run in its own subprocess (``PYTHONPATH=tree``), the trees alternating, ``--rounds``
times; every subprocess pins BLAS to one thread and turns the disk caches off, then times
(wall clock and process CPU time: on a shared machine the CPU time is the steadier of the two;
the tables report the minima over the rounds):

* ``cold 0.05``: the first ``simulate`` of Fig. 4b (h_s = 35 nm) at accuracy 0.05 nm in the
  process (elastic matrices built, the plan's pilot pair run);
* ``warm 0.05``: the same again, minimum of 5 (elastic matrices and plan cached in-process);
* ``warm 0.01``: Fig. 4b at 0.01 nm, minimum of 3 after a first run;
* with ``--picard``: ``simulate(s, method="picard")`` (the paper's scheme), cold then warm;
* with ``--memory-nodes N``: the peak resident memory (``ru_maxrss``) of the stiff-spring scene
  (Fig. 4b with k = 1e6 N/m) on a fixed N-node grid at rtol 3e-5 over its first 2 s, after
  building the solver and after the run.

The step counters (nodes, steps, Newton iterations, LU factorisations) are printed too: equal
counters and equal outputs (``benchmarks/bit_identity.py``) make the timings comparable.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

CHILD = r"""
import json, os, resource, sys, time
import scipy.linalg  # load scipy's BLAS before limiting it
from threadpoolctl import threadpool_limits
threadpool_limits(limits=1, user_api="blas")
from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.simulation import simulate
from drainage_model.solver.stepper import DrainageSolver

args = json.loads(sys.argv[1])
out = {}


def timed(fn):
    w, c = time.perf_counter(), time.process_time()
    res = fn()
    return res, time.perf_counter() - w, time.process_time() - c


def counters(r):
    return [r.stats[k] for k in ("radial_nodes", "steps", "newton_iterations",
                                 "lu_decompositions")]


if args["memory_nodes"]:
    s = Scenario().replace({"apparatus.spring_constant": 1e6, "protocol.end_time": 2.0,
                            "protocol.profile_times": [],
                            "numerics.radial_nodes": args["memory_nodes"],
                            "numerics.rtol": 3e-5})
    sol = DrainageSolver(s)
    out["rss_build_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    sol.advance_to(2.0)
    out["rss_run_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
else:
    for acc, reps in ((0.05, 5), (0.01, 3)):
        s = Scenario().replace({"numerics.accuracy": acc * 1e-9})
        r, w, c = timed(lambda: simulate(s))
        out[f"cold {acc}"] = (w, c)
        best = (float("inf"), float("inf"))
        for _ in range(reps):
            r, w, c = timed(lambda: simulate(s))
            best = (min(best[0], w), min(best[1], c))
        out[f"warm {acc}"] = best
        out[f"counters {acc}"] = counters(r)
        if acc == 0.05 and args["picard"]:
            for kind in ("cold", "warm"):
                _, w, c = timed(lambda: simulate(s, method="picard"))
                out[f"picard {kind}"] = (w, c)
print(json.dumps(out))
"""


def run_tree(tree: str, args: dict) -> dict:
    env = dict(os.environ, PYTHONPATH=tree, DRAINAGE_CACHE_DIR="off", OPENBLAS_NUM_THREADS="1",
               OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", CHILD, json.dumps(args)], env=env, cwd=tree,
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trees", nargs="+", required=True, help="source trees to compare")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--picard", action="store_true", help="also time method='picard'")
    ap.add_argument("--memory-nodes", type=int, default=0,
                    help="measure the stiff-spring scene's peak memory on this many nodes")
    a = ap.parse_args(argv)
    child = dict(picard=a.picard, memory_nodes=a.memory_nodes)
    best: dict[str, dict] = {t: {} for t in a.trees}
    for _ in range(a.rounds):
        for tree in a.trees:
            res = run_tree(tree, child)
            print(tree, json.dumps(res), flush=True)
            for key, v in res.items():
                old = best[tree].get(key)
                if isinstance(v, list) and v and isinstance(v[0], float):
                    best[tree][key] = (v if old is None
                                       else [min(x, y) for x, y in zip(old, v, strict=True)])
                elif isinstance(v, float):
                    best[tree][key] = v if old is None else min(old, v)
                else:
                    best[tree][key] = v
    keys = list(best[a.trees[0]])
    print("\nminima over the rounds (timings: wall s / CPU s)")
    print("| quantity | " + " | ".join(a.trees) + " |")
    print("|---|" + "---|" * len(a.trees))
    for key in keys:
        cells = []
        for tree in a.trees:
            v = best[tree].get(key)
            if isinstance(v, list) and v and isinstance(v[0], float):
                cells.append(f"{v[0]:.3f} / {v[1]:.3f}")
            elif isinstance(v, float):
                cells.append(f"{v:.0f}")
            else:
                cells.append(str(v))
        print(f"| {key} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
