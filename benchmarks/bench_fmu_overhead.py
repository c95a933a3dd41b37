"""Overhead of the SoftContactDrainage FMU (pythonfmu + fmpy) over the direct solver.

Both sides integrate the same scenario (Fig. 4b unless overridden) from 0 to 120 s at constant
drive velocity and stop at every communication point ``k h``:

* FMU: ``fmpy.simulate_fmu`` on the FMU extracted once beforehand (as a repeated-run user
  would; unzipping and deleting the ~30 files cost another ~25 ms per run here): read the
  model description, load, instantiate, initialise (= build the solver), one ``fmi2DoStep``
  per point, fmpy's recorder reading all outputs per point, terminate, free;
* direct: ``DrainageSolver.planned(scenario)`` + ``advance_to(t_k)`` + ``outputs()`` per point.

Work and time are reported together (STYLE item 15): solver steps and right-hand-side
evaluations (identical on both sides: same calls), communication points, best-of-N wall time,
and the ratio FMU / direct. BLAS is pinned to one thread (threadpoolctl) on both sides.
Target: ratio <= 1.2 at h = 0.5 s.

Usage::

    python benchmarks/bench_fmu_overhead.py [--steps 0.5 0.05] [--repeat 3] [--nodes 200]
                                            [--rtol 1e-6] [--set KEY=VALUE ...] [--fmu-dir DIR]

The process leaves through ``os._exit`` (pythonfmu FMUs can crash at interpreter exit,
PythonFMU issue #228).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402,F401  (load scipy's BLAS before limiting it)
from threadpoolctl import threadpool_limits  # noqa: E402

from drainage_model.cosim.fmi_support import drainage_parameters, drainage_scenario  # noqa: E402
from drainage_model.cosim.fmu_build import build_fmus  # noqa: E402
from drainage_model.solver.stepper import DrainageSolver  # noqa: E402

STOP_TIME = 120.0
VELOCITY = 62e-9


def run_direct(values: dict, times: np.ndarray) -> tuple[float, dict]:
    t0 = time.perf_counter()
    solver = DrainageSolver.planned(drainage_scenario(values, VELOCITY))
    solver.set_motor_stop(False)
    rows = [solver.outputs()]
    for k in range(times.size - 1):
        solver.advance_to(times[k] + (times[k + 1] - times[k]))
        rows.append(solver.outputs())
    elapsed = time.perf_counter() - t0
    return elapsed, {"solver_steps": solver.stats["steps"], "nfev": solver.stats["nfev"],
                     "F_end": rows[-1].hydrodynamic_force}


def run_fmu(fmu: Path, start_values: dict, step: float) -> tuple[float, dict]:
    from fmpy import simulate_fmu

    t0 = time.perf_counter()
    result = simulate_fmu(str(fmu), stop_time=STOP_TIME, output_interval=step,
                          start_values=start_values)
    elapsed = time.perf_counter() - t0
    return elapsed, {"points": len(result), "F_end": float(result["hydrodynamic_force"][-1])}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=float, nargs="+", default=[0.5, 0.05])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--nodes", type=int, default=None, help="numerics.radial_nodes")
    parser.add_argument("--rtol", type=float, default=None, help="numerics.rtol")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="another drainage parameter, e.g. coating.model=rigid")
    parser.add_argument("--fmu-dir", type=Path, default=None,
                        help="directory with a built SoftContactDrainage.fmu (default: build)")
    args = parser.parse_args(argv)

    overrides = {}
    if args.nodes is not None:
        overrides["numerics.radial_nodes"] = args.nodes
    if args.rtol is not None:
        overrides["numerics.rtol"] = args.rtol
    table = {p["name"]: p for p in drainage_parameters()}
    for item in args.set:
        key, _, text = item.partition("=")
        if key not in table:
            parser.error(f"unknown parameter {key!r}")
        kind = table[key]["kind"]
        overrides[key] = float(text) if kind == "Real" else int(text) if kind == "Integer" \
            else text
    values = {name: p["start"] for name, p in table.items()}
    values.update(overrides)

    if args.fmu_dir is None:
        fmu_dir = Path(tempfile.mkdtemp(prefix="bench_fmu_"))
        (fmu,) = build_fmus(fmu_dir, ["SoftContactDrainage"])
    else:
        fmu = args.fmu_dir / "SoftContactDrainage.fmu"

    from fmpy import extract

    fmu = Path(extract(str(fmu)))  # a directory: simulate_fmu then skips unzip/cleanup
    with threadpool_limits(limits=1):
        # warm-up: imports, first-instance costs, caches
        run_direct(values, np.array([0.0, 1.0]))
        run_fmu(fmu, overrides, 1.0)
        extra = f" with {overrides}" if overrides else ""
        print(f"scenario: Fig. 4b{extra}, radial_nodes = {values['numerics.radial_nodes']}, "
              f"rtol = {values['numerics.rtol']:g}, 0..{STOP_TIME:g} s, BLAS threads = 1")
        print(f"{'h [s]':>7} {'points':>7} {'steps':>7} {'nfev':>7} "
              f"{'direct [s]':>11} {'FMU [s]':>9} {'ratio':>7} {'per point [us]':>15}")
        ratios = {}
        for step in args.steps:
            n = int(round(STOP_TIME / step))
            times = step * np.arange(n + 1, dtype=float)
            direct, fmu_t = [], []
            for _ in range(args.repeat):
                t_d, work = run_direct(values, times)
                t_f, info = run_fmu(fmu, overrides, step)
                direct.append(t_d)
                fmu_t.append(t_f)
            assert info["points"] == times.size
            rel = abs(info["F_end"] - work["F_end"]) / abs(work["F_end"])
            assert rel <= 1e-9, f"FMU and direct solver disagree: {rel:.3g}"
            d, f = min(direct), min(fmu_t)
            ratios[step] = f / d
            print(f"{step:7.3g} {times.size:7d} {work['solver_steps']:7d} {work['nfev']:7d} "
                  f"{d:11.3f} {f:9.3f} {f / d:7.3f} {(f - d) / times.size * 1e6:15.1f}")
        if 0.5 in ratios:
            verdict = "meets" if ratios[0.5] <= 1.2 else "MISSES"
            print(f"ratio at h = 0.5 s: {ratios[0.5]:.3f} ({verdict} the 1.2x target)")
    sys.stdout.flush()
    sys.stderr.flush()
    return 0


if __name__ == "__main__":
    os._exit(main())
