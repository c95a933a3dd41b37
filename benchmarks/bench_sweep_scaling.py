"""Throughput of ``drainage sweep``: 1 worker, 2 workers and in-process, warm and cold cache.

Run:  python benchmarks/bench_sweep_scaling.py [--sweep examples/sweep_thickness.toml]
          [--repeat 3] [--modes inproc,1,2] [--caches warm,cold] [--json out.json]

Does a sweep scale with its workers? Each measurement runs in a fresh Python process, so
every mode pays its own first imports and starts with an empty in-process elastic LRU:

* ``inproc``: :func:`drainage_model.science.sweep.run_case` on each scenario in a loop, in
  that process after :func:`~drainage_model.science.sweep.prepare_worker` (BLAS on one
  thread, solver imported, as on a worker) -- what the sweep costs without Dask (the CLI has
  no in-process mode);
* ``1``, ``2``, ...: :func:`~drainage_model.science.sweep.run_sweep` on a fresh
  ``LocalCluster`` of that many worker processes.

``warm``: the disk cache of elastic matrices (``DRAINAGE_CACHE_DIR``) is a directory filled by
an untimed run first; ``cold``: an empty directory per measurement. Reported per mode and
cache: cases/s (scenarios / compute time: first submission to last result, cluster start-up
excluded), the per-case task cost (``task_time`` of each case: the whole task inside the
process that ran it) and the cluster start-up, each the median over ``--repeat`` measurements
(per-case costs: the median over all cases of all repeats), plus the load average
(``os.getloadavg``) before and after. On a shared machine the load average says how much the
numbers can be trusted: the 2-worker figure needs both cores.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_SWEEP = ROOT / "examples" / "sweep_thickness.toml"


def measure_once(sweep: str, mode: str) -> dict[str, Any]:
    """One measurement in this process (called in a fresh child process by :func:`main`)."""
    import warnings

    warnings.simplefilter("ignore")
    from drainage_model.science.sweep import load_sweep, prepare_worker, run_case, run_sweep

    spec = load_sweep(sweep)
    if mode == "inproc":
        prepare_worker()  # as on every worker: BLAS pinned, malloc thresholds, imports
        t0 = time.perf_counter()
        outs = [run_case(s) for s in spec.scenarios]
        compute = time.perf_counter() - t0
        startup = 0.0
    else:
        res = run_sweep(spec, workers=int(mode), progress=False)
        outs, compute = res.outputs, res.compute_time
        startup = res.total_time - res.compute_time
    return {"cases": len(outs), "compute_time": compute, "startup": startup,
            "task_times": [o.get("task_time", o["summary"]["wall_time"]) for o in outs],
            "task_cpu_times": [o.get("task_cpu_time", math.nan) for o in outs],
            "wall_times": [o["summary"]["wall_time"] for o in outs],
            "failed": sum(o["summary"]["status"] != "ok" for o in outs)}


def _child(sweep: str, mode: str, cache_dir: str) -> dict[str, Any]:
    env = {**os.environ, "DRAINAGE_CACHE_DIR": cache_dir}
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", mode, "--sweep", sweep]
    out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sweep", default=str(DEFAULT_SWEEP))
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--modes", default="inproc,1,2")
    ap.add_argument("--caches", default="warm,cold")
    ap.add_argument("--json", metavar="PATH", help="also write the raw measurements here")
    ap.add_argument("--child", metavar="MODE", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(measure_once(args.sweep, args.child)))
        return
    modes = args.modes.split(",")
    caches = args.caches.split(",")
    load0 = os.getloadavg()
    raw: dict[str, list[dict[str, Any]]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        warm_dir = os.path.join(tmp, "warm")
        if "warm" in caches:
            _child(args.sweep, "inproc", warm_dir)  # fill the disk cache, untimed
        for rep in range(args.repeat):
            for cache in caches:
                for mode in modes:
                    cache_dir = warm_dir if cache == "warm" else os.path.join(
                        tmp, f"cold-{mode}-{rep}")
                    m = _child(args.sweep, mode, cache_dir)
                    m["load"] = os.getloadavg()[0]
                    raw.setdefault(f"{mode}/{cache}", []).append(m)
                    print(f"  rep {rep} {mode:>6} {cache}: {m['cases'] / m['compute_time']:.2f}"
                          f" cases/s, load {m['load']:.2f}", file=sys.stderr, flush=True)
    load1 = os.getloadavg()
    print(f"sweep {Path(args.sweep).name}, {os.cpu_count()} CPUs, median of {args.repeat}; "
          f"load average before {load0[0]:.2f}/{load0[1]:.2f}, after {load1[0]:.2f}/"
          f"{load1[1]:.2f} (1/5 min)")
    print("| mode | cache | cases/s | task cost per case, s (median / min / max) | "
          "task CPU per case, s (median) | start-up, s | failed |")
    print("|---|---|---|---|---|---|---|")
    medians: dict[str, float] = {}
    for key, ms in raw.items():
        mode, cache = key.split("/")
        rate = statistics.median(m["cases"] / m["compute_time"] for m in ms)
        medians[key] = rate
        tasks = [t for m in ms for t in m["task_times"]]
        cpus = [t for m in ms for t in m.get("task_cpu_times", [])]
        start = statistics.median(m["startup"] for m in ms)
        label = "in-process" if mode == "inproc" else f"{mode} worker(s)"
        print(f"| {label} | {cache} | {rate:.2f} | {statistics.median(tasks):.3f} / "
              f"{min(tasks):.3f} / {max(tasks):.3f} | {statistics.median(cpus):.3f} | "
              f"{start:.2f} | "
              f"{sum(m['failed'] for m in ms)} |")
    for cache in caches:
        one, two, inp = (medians.get(f"{m}/{cache}") for m in ("1", "2", "inproc"))
        if one and two:
            print(f"{cache}: 2 workers / 1 worker = {two / one:.2f}x", end="")
            print(f"; 1 worker / in-process = {one / inp:.2f}" if inp else "")
    if args.json:
        Path(args.json).write_text(json.dumps({"load_before": load0, "load_after": load1,
                                               "raw": raw}, indent=1))


if __name__ == "__main__":
    main()
