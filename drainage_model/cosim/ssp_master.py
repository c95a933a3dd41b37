"""Run an SSP system on this package's own masters (``drainage cosim --master jacobi|adaptive``).

The archive is extracted, its components instantiated through fmpy's low-level FMI 2.0 API
with the chosen variant's parameter values (``.ssv`` bindings, String values included), and
run by :class:`~drainage_model.cosim.fmi_master.JacobiMaster` or
:class:`~drainage_model.cosim.event_master.AdaptiveMaster` along the system's connections.

For the adaptive master, a CantileverSpring whose ``stop_force`` is finite and whose force input
is connected makes that connection's source a :class:`~drainage_model.cosim.event_master.Threshold`
at ``stop_force`` (the set point of the constant-force protocol is located by the secant method
rather than by bisection on the Boolean ``stop_request``; both work).

Rows as for the other engines (:class:`~drainage_model.cosim.ssp_run.CosimResult`), from ``t_0``;
``applied`` holds the drainage inputs set at the start of each step (the value at a row is the
one set at the previous communication point; with the adaptive master an event inside the
step changes it from the event on, which the zero-order-hold ``motor_position`` does not see).
"""

from __future__ import annotations

import math
import shutil
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

from .event_master import AdaptiveMaster, Threshold
from .fmi_master import Component, JacobiMaster, MasterError
from .fmi_support import NEVER
from .ssp_run import (
    _DRAINAGE,
    MASTER_ENGINES,
    CosimResult,
    EngineError,
    EngineUnavailable,
    SystemDescription,
    SystemInputError,
    _grid,
    _outputs,
    _plain,
    child_main,
    describe_run,
    run_system,
)

__all__ = ["MASTERS", "run_master_in_process", "run_master_system", "run_with_master",
           "thresholds"]

MASTERS = MASTER_ENGINES


def thresholds(desc: SystemDescription) -> list[Threshold]:
    """Force set points of the system's CantileverSprings (see module docstring)."""
    found = []
    for s_comp, s_var, d_comp, d_var in desc.connections:
        if Path(desc.components[d_comp]).stem != "CantileverSpring":
            continue
        if d_var != "hydrodynamic_force":
            continue
        entry = desc.parameters.get(d_comp, {}).get("stop_force")
        level = float(entry[1]) if entry is not None else NEVER
        if math.isfinite(level) and abs(level) < NEVER:
            found.append(Threshold(f"{s_comp}.{s_var}", level))
    return found


def run_with_master(desc: SystemDescription, step: float, stop: float, master: str,
                    tolerance: float | None = None) -> CosimResult:
    """Run ``desc`` to ``stop`` with communication step ``step`` on ``master``."""
    if master not in MASTERS:
        raise SystemInputError(f"unknown master {master!r} (choose from {', '.join(MASTERS)})")
    if tolerance is not None and master != "adaptive":
        raise SystemInputError("a coupling tolerance needs the adaptive master")
    times = _grid(desc.start_time, stop, step)
    tmp = Path(tempfile.mkdtemp(prefix="drainage-master-"))
    try:
        with zipfile.ZipFile(desc.archive) as zf:
            zf.extractall(tmp)
        components = [Component(name, tmp / source, _plain(desc.parameters.get(name, {})))
                      for name, source in desc.components.items()]
        connections = [(f"{a}.{b}", f"{c}.{d}") for a, b, c, d in desc.connections]
        outputs = [f"{c}.{v}" for c, v, _t in _outputs(desc)]
        inputs = [f"{_DRAINAGE}.drive_velocity", f"{_DRAINAGE}.motor_stop"]
        record = outputs + [k for k in inputs if _DRAINAGE in desc.components]
        if master == "adaptive":
            runner = AdaptiveMaster(components, connections, events=thresholds(desc),
                                    **({} if tolerance is None else {"tolerance": tolerance}))
        else:
            runner = JacobiMaster(components, connections)
        t_wall = time.perf_counter()
        try:
            with runner:
                rows = runner.run(float(times[-1]), step, record=record,
                                  start_time=float(times[0]))
                stats = dict(getattr(runner, "stats", {}))
                events = list(getattr(runner, "events", []))
        except MasterError as exc:
            raise EngineError(f"{master} master: {exc}") from None
        wall = time.perf_counter() - t_wall
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    table = {k: np.asarray(rows[k], dtype=float) for k in outputs}
    applied = {}
    for key in inputs:
        if key in rows:
            seen = np.asarray(rows[key], dtype=float)
            applied[key] = np.concatenate(([math.nan], seen[:-1]))
    stats.update({"start_time": float(times[0]), "wall_time": wall, "events": events})
    return CosimResult(desc.system, master, desc.parameter_set, step, np.asarray(rows["time"]),
                       table, applied, {c: _plain(v) for c, v in desc.parameters.items()},
                       stats)


def run_master_in_process(archive, master: str, step: float, parameter_set: str | None = None,
                          stop_time: float | None = None, tolerance: float | None = None
                          ) -> CosimResult:
    """:func:`run_with_master` on the chosen variant of ``archive`` (in this process)."""
    if master not in MASTERS:
        raise SystemInputError(f"unknown master {master!r} (choose from {', '.join(MASTERS)})")
    import importlib.util

    if importlib.util.find_spec("fmpy") is None:
        raise EngineUnavailable(f"master {master} needs the Python package 'fmpy': "
                                "pip install fmpy")
    desc, stop = describe_run(archive, parameter_set, stop_time)
    result = run_with_master(desc, float(step), stop, master, tolerance)
    result.stats = {"system": desc.system, "parameter_set": desc.parameter_set,
                    "engine": master, "step_size": float(step), **result.stats}
    return result


def run_master_system(archive, master: str = "adaptive", step: float = 0.1,
                      parameter_set: str | None = None, stop_time: float | None = None, *,
                      tolerance: float | None = None, isolate: bool = True,
                      timeout: float | None = None) -> CosimResult:
    """Run ``archive`` on the package's ``master`` (see
    :func:`drainage_model.cosim.ssp_run.run_system`; by default in a child process)."""
    if not isolate:
        return run_master_in_process(archive, master, step, parameter_set, stop_time, tolerance)
    return run_system(archive, master, step, parameter_set, stop_time, timeout=timeout,
                      tolerance=tolerance, child_module="drainage_model.cosim.ssp_master")


if __name__ == "__main__":
    import sys

    child_main(sys.argv[1:], runner=run_master_in_process)
