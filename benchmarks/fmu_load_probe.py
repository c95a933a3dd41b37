"""FMU long-load probe: one process, fmpy's low-level API, the built drainage FMU.

Two loads, each measured in this process (resident memory from ``/proc/self/statm``, open file
descriptors from ``/proc/self/fd``, entries of the temporary directory ``TMPDIR``):

* ``steps``: one SoftContactDrainage instance driven for ``--steps`` communication steps of
  ``--step-size`` seconds (constant drive velocity; outputs read at every step as a master
  does);
* ``cycles``: ``--cycles`` times instantiate, initialise, take ``--cycle-steps`` steps,
  terminate and free an instance (the FMU extracted and its binary loaded once, as a
  repeated-run host does).

FMI 2.0 (pythonfmu) and FMI 3.0 (pythonfmu3) FMUs alike (the version is read from the FMU).

Memory is sampled ``--samples`` times along each load; "flat" means the last sample is within
10 % of the sample taken after the warm-up (the first 10 % of the load: imports, the first
instance's scipy, the elastic matrices). Prints one JSON object and leaves through
``os._exit`` (pythonfmu FMUs can crash at interpreter exit, PythonFMU issue #228). Used by
``benchmarks/bench_faults.py`` (full size) and ``tests/cosim/fmu/test_fmu_long_load.py``
(shortened).

Usage::

    python benchmarks/fmu_load_probe.py FMU [--steps 100000] [--step-size 1e-3]
        [--cycles 1000] [--cycle-steps 2] [--nodes 40] [--samples 20]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
import time

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

WARM_UP = 0.1    # fraction of a load before the reference memory sample
FLAT = 0.10      # allowed relative growth of resident memory after the warm-up


def rss_bytes() -> int:
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def open_fds() -> int:
    return len(os.listdir("/proc/self/fd"))


def tmp_entries() -> list[str]:
    return sorted(os.listdir(tempfile.gettempdir()))


class Slave:
    """The FMU's binary loaded once (fmpy ``FMU2Slave`` or ``FMU3Slave``, by the FMU's FMI
    version); :meth:`start` instantiates and initialises an instance, :meth:`free`
    terminates and frees it (the same loaded library may instantiate again)."""

    def __init__(self, md, unzipdir: str, parameters: dict[str, float]) -> None:
        self.fmi3 = str(md.fmiVersion).startswith("3")
        if self.fmi3:
            from fmpy.fmi3 import FMU3Slave as host
        else:
            from fmpy.fmi2 import FMU2Slave as host
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.fmu = host(guid=md.instantiationToken if self.fmi3 else md.guid,
                        unzipDirectory=unzipdir,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="probe")
        self.set_real, self.set_int, self.get_real = (
            (self.fmu.setFloat64, self.fmu.setInt64, self.fmu.getFloat64) if self.fmi3 else
            (self.fmu.setReal, self.fmu.setInteger, self.fmu.getReal))
        self.parameters = parameters
        self.outputs = [self.vr["central_gap"], self.vr["hydrodynamic_force"]]

    def start(self) -> None:
        self.fmu.instantiate()
        if self.fmi3:
            self.fmu.enterInitializationMode(startTime=0.0)
        else:
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
        for name, value in self.parameters.items():
            if name == "numerics.radial_nodes":
                self.set_int([self.vr[name]], [int(value)])
            else:
                self.set_real([self.vr[name]], [float(value)])
        self.fmu.exitInitializationMode()

    def step(self, t: float, h: float) -> list[float]:
        self.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        return self.get_real(self.outputs)

    def free(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def _flat(samples: list[int], n_total: int, at: list[int]) -> dict:
    """Growth after the warm-up: last sample against the first one after it, and the
    least-squares slope through all samples after it (bytes per step or cycle; less
    sensitive than the end points to the page-sized steps of resident memory)."""
    after = [(i, s) for s, i in zip(samples, at, strict=True) if i >= WARM_UP * n_total]
    i_ref, ref = after[0]
    growth = samples[-1] / ref - 1.0
    slope = (statistics.linear_regression([i for i, _ in after], [s for _, s in after]).slope
             if len(after) > 1 else 0.0)
    return {"rss_after_warm_up_mb": ref / 2**20, "rss_end_mb": samples[-1] / 2**20,
            "growth": growth, "flat": growth <= FLAT,
            "growth_per_unit_bytes": (samples[-1] - ref) / max(1, at[-1] - i_ref),
            "slope_bytes": slope}


def run_steps(md, unzipdir, params, n_steps: int, h: float, n_samples: int) -> dict:
    fds0, t0 = open_fds(), time.perf_counter()
    inst = Slave(md, unzipdir, params)
    inst.start()
    samples, at = [], []
    every = max(1, n_steps // n_samples)
    t, gap = 0.0, float("nan")
    for k in range(n_steps):
        gap = inst.step(t, h)[0]
        t = (k + 1) * h
        if (k + 1) % every == 0:
            samples.append(rss_bytes())
            at.append(k + 1)
    inst.free()
    return {"steps": n_steps, "step_size": h, "end_time": t, "final_central_gap": gap,
            "wall_time": time.perf_counter() - t0, "fds_before": fds0,
            "fds_after": open_fds(), **_flat(samples, n_steps, at)}


def run_cycles(md, unzipdir, params, n_cycles: int, n_steps: int, n_samples: int) -> dict:
    fds0, t0 = open_fds(), time.perf_counter()
    samples, at = [], []
    every = max(1, n_cycles // n_samples)
    inst = Slave(md, unzipdir, params)
    for c in range(n_cycles):
        inst.start()
        for k in range(n_steps):
            inst.step(k * 0.5, 0.5)
        inst.free()
        if (c + 1) % every == 0:
            samples.append(rss_bytes())
            at.append(c + 1)
    return {"cycles": n_cycles, "steps_per_cycle": n_steps,
            "wall_time": time.perf_counter() - t0, "fds_before": fds0,
            "fds_after": open_fds(), **_flat(samples, n_cycles, at)}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("fmu")
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--step-size", type=float, default=1e-3)
    ap.add_argument("--cycles", type=int, default=1000)
    ap.add_argument("--cycle-steps", type=int, default=2)
    ap.add_argument("--nodes", type=int, default=40)
    ap.add_argument("--samples", type=int, default=20)
    args = ap.parse_args(argv)
    from fmpy import extract, read_model_description

    tmp0 = tmp_entries()
    unzipdir = extract(args.fmu)
    md = read_model_description(unzipdir)
    params = {"numerics.radial_nodes": args.nodes}
    out = {"pid": os.getpid()}
    if args.steps:
        out["steps"] = run_steps(md, unzipdir, params, args.steps, args.step_size,
                                 args.samples)
    if args.cycles:
        out["cycles"] = run_cycles(md, unzipdir, params, args.cycles, args.cycle_steps,
                                   args.samples)
    shutil.rmtree(unzipdir)
    out["tmp_left"] = sorted(set(tmp_entries()) - set(tmp0))
    return out


if __name__ == "__main__":
    try:
        result = main()
        status = 0
    except Exception as exc:  # reported as JSON: the parent decides
        result, status = {"error": f"{type(exc).__name__}: {exc}"}, 1
    print(json.dumps(result), flush=True)
    sys.stderr.flush()
    os._exit(status)
