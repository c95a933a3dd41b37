"""Parameter sweeps run in parallel on Dask (``dask.distributed``).

Sweep file (TOML)::

    name = "thickness"                 # optional; default: the file name without .toml
    base = "fig4b.toml"                # optional scenario file, relative to this file
                                       # (default: an empty scenario file, i.e. the Fig. 4b
                                       #  values without profile times)
    [fixed]                            # optional: dotted parameters set in every case
    "numerics.radial_nodes" = 120
    [grid]                             # optional: the Cartesian product of these lists
    "coating.thickness" = ["30 um", "54 um", "147 um"]
    "fluid.shifted_plane" = ["0 nm", "35 nm"]
    [[cases]]                          # optional: a list of cases (dotted parameters,
    name = "half-space"                #  and an optional scenario name)
    "coating.model" = "half_space"

Keys are the dotted parameter names of :func:`~drainage_model.scenario.toml_io.scenario_from_flat`
(quoted, ``"coating.thickness"``, or as TOML dotted keys, ``coating.thickness``); values are SI
numbers or unit strings. The scenarios are ``cases x grid`` (either may be absent), each applied
on top of ``base`` + ``[fixed]``; every scenario is validated before anything runs, and legal but
implausible values (a bare number far from its parameter's scale, a key the case's coating
model ignores, a motor stop after the end) give one
:class:`~drainage_model.scenario.errors.PlausibilityWarning` each (as for scenario files).

Each scenario runs in a Dask task (:func:`run_case`) on a single-threaded worker process
prepared once by :func:`prepare_worker` (so that a case costs inside a worker what it costs
in-process, not 1.5-2x more): BLAS pinned to one thread (threadpoolctl, on every worker and inside
the task); glibc's malloc given back its usual thresholds (the Dask nanny starts workers with
``MALLOC_TRIM_THRESHOLD_=65536``, which fixes the mmap threshold at 128 KiB: every dense
matrix of the solver was then an ``mmap``/``munmap`` pair and fresh zeroed pages, ~16x the
page faults); the solver imported before the first task. The cases are submitted so that
scenarios sharing an elastic matrix (same coating) do not start together
(:func:`submission_order`): with a cold disk cache two workers would otherwise build the same
matrix at the same time. A task returns plain numbers and arrays (~40 kB), not the
:class:`~drainage_model.solver.result.Result`. The results are gathered into

* ``sweep.csv``: one row per scenario: ``case``, ``name``, the swept parameters (SI) and
  :data:`SUMMARY_COLUMNS`;
* ``sweep.nc`` (xarray, netCDF4): the time series ``(case, sample)`` and the profiles
  ``(case, profile, node)``, NaN-padded, with the summary and swept parameters along ``case``
  and every scenario as TOML text (``scenario_toml``).

Both are written atomically (a temporary file renamed into place). With a
:class:`~drainage_model.science.sweep_store.CaseStore` (what ``drainage sweep`` passes), each
case is also written to ``DIR/cases`` the moment it finishes, so that an interrupted sweep keeps
its finished cases and a resume runs only the missing ones (see that module).
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..scenario.atomic import atomic_open, atomic_path
from ..scenario.errors import ParameterError, ScenarioFileError

__all__ = [
    "ERROR_ESTIMATE_FIELDS",
    "LOCAL_CLUSTER_CONFIG",
    "SUMMARY_COLUMNS",
    "SUMMARY_UNITS",
    "SchedulerError",
    "SweepSpec",
    "SweepResult",
    "load_sweep",
    "sweep_from_dict",
    "prepare_worker",
    "run_case",
    "run_sweep",
    "submission_order",
    "write_table",
    "write_netcdf",
]

PathLike = str | os.PathLike[str]

#: The run's own error estimate (``Result.error_estimate``, SI): largest estimated errors of
#: the central gap, the minimum gap and the profile h(r, t) (m), and of the force relative to
#: max |F| (dimensionless). Fields of :class:`~drainage_model.solver.result.ErrorEstimate`.
ERROR_ESTIMATE_FIELDS: tuple[str, ...] = ("central_gap", "minimum_gap", "profile", "force")
SUMMARY_COLUMNS: tuple[str, ...] = (
    "status", "final_central_gap", "min_gap", "min_gap_radius", "max_force", "shape_class",
    "dimple_onset_time", "contact_time", "wall_time", "steps",
    *(f"error_estimate.{k}" for k in ERROR_ESTIMATE_FIELDS),
)
SUMMARY_UNITS: dict[str, str] = {
    "status": "", "final_central_gap": "m", "min_gap": "m", "min_gap_radius": "m",
    "max_force": "N", "shape_class": "", "dimple_onset_time": "s", "contact_time": "s",
    "wall_time": "s", "steps": "", "error_estimate.central_gap": "m",
    "error_estimate.minimum_gap": "m", "error_estimate.profile": "m",
    "error_estimate.force": "",
}
SERIES = ("central_gap", "hydrodynamic_force", "separation", "spring_deflection",
          "motor_position", "minimum_gap", "minimum_gap_radius", "central_deformation")
SERIES_UNITS = {"time": "s", "central_gap": "m", "hydrodynamic_force": "N", "separation": "m",
                "spring_deflection": "m", "motor_position": "m", "minimum_gap": "m",
                "minimum_gap_radius": "m", "central_deformation": "m"}
_TOP_LEVEL = ("name", "base", "fixed", "grid", "cases")


# ------------------------------------------------------------------------------ sweep files
@dataclass
class SweepSpec:
    """A validated sweep: its ``scenarios`` and, per scenario, the dotted ``values`` given in
    the file; ``swept`` lists the dotted names that vary (file order)."""

    name: str
    base: Any
    scenarios: list[Any]
    values: list[dict[str, Any]]
    swept: list[str]


def _flatten(table: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in table.items():
        dotted = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flatten(value, dotted + "."))
        else:
            out[dotted] = value
    return out


def sweep_from_dict(data: Mapping[str, Any], *, root: PathLike = ".",
                    default_name: str = "sweep", source: str | None = None) -> SweepSpec:
    """Build a :class:`SweepSpec` from the parsed TOML (see the module docstring). ``root``:
    directory that ``base`` is relative to. Errors are :class:`ScenarioFileError` /
    :class:`ParameterError` naming the key (prefixed with ``source``)."""
    from ..scenario.toml_io import load_scenario, scenario_from_dict, scenario_from_flat

    where = f"{source}: " if source else ""

    def fail(key: str, message: str) -> ScenarioFileError:
        return ScenarioFileError(key, where + message, value=key)

    for key in data:
        if key not in _TOP_LEVEL:
            raise fail(key, f"unknown key {key!r} in a sweep file (valid: "
                            f"{', '.join(_TOP_LEVEL)})")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name.strip():
        raise fail("name", "'name' must be a non-empty string")
    base_path = data.get("base")
    if base_path is None:  # like an empty scenario file: defaults valid for any end time
        base = scenario_from_dict({}, default_name="fig4b")
    elif isinstance(base_path, str):
        path = Path(root) / base_path
        try:
            base = load_scenario(path)
        except FileNotFoundError:
            raise fail("base", f"base scenario file not found: {path}") from None
    else:
        raise fail("base", "'base' must be the path of a scenario file")
    fixed = data.get("fixed", {})
    grid = data.get("grid", {})
    cases = data.get("cases", [{}])
    if not isinstance(fixed, Mapping):
        raise fail("fixed", "'fixed' must be a table ([fixed])")
    if not isinstance(grid, Mapping):
        raise fail("grid", "'grid' must be a table ([grid])")
    if not isinstance(cases, list) or not all(isinstance(c, Mapping) for c in cases):
        raise fail("cases", "'cases' must be an array of tables ([[cases]])")
    if not cases:
        raise fail("cases", "'cases' is empty")
    fixed = _flatten(fixed)
    grid = _flatten(grid)
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise fail(f"grid.{key}", f"grid.{key} must be a non-empty list of values")
    try:
        base = scenario_from_flat(fixed, base=base) if fixed else base
    except ParameterError as exc:
        raise exc.with_source(source) if source else exc from None
    flat_cases = [_flatten(c) for c in cases]
    swept: list[str] = []
    for c in flat_cases:
        for key in c:
            if key != "name" and key not in swept:
                swept.append(key)
    for key in grid:
        if key not in swept:
            swept.append(key)
    grid_keys = list(grid)
    combos = list(itertools.product(*(grid[k] for k in grid_keys))) if grid_keys else [()]
    scenarios, values, case_of = [], [], []
    for case in flat_cases:
        for combo in combos:
            v = {k: case[k] for k in case if k != "name"}
            v.update(zip(grid_keys, combo, strict=True))
            i = len(scenarios)
            label = case.get("name")
            scen_name = f"{name}-{i:03d}" if label is None else (
                str(label) if len(combos) == 1 else f"{label}-{i:03d}")
            try:
                scenarios.append(scenario_from_flat({**v, "name": scen_name}, base=base))
            except ParameterError as exc:
                msg = f"case {i} ({scen_name}): {exc}"
                raise ScenarioFileError(exc.name, where + msg, value=exc.value) from None
            values.append(v)
            case_of.append({k: case[k] for k in case if k != "name"})
    _warn_implausible(scenarios, values, case_of, fixed, where)
    return SweepSpec(name=name, base=base, scenarios=scenarios, values=values, swept=swept)


def _warn_implausible(scenarios: list[Any], values: list[dict[str, Any]],
                      cases: list[dict[str, Any]], fixed: Mapping[str, Any],
                      where: str) -> None:
    """One :class:`PlausibilityWarning` per distinct message over all scenarios (``values``:
    each scenario's case + grid values, ``cases``: its case's own values). A key ignored by
    the scenario (a thickness with a half-space, an applied force under prescribed motion) is
    reported when the case itself sets it, or when it comes from ``[fixed]`` or ``[grid]`` and
    every scenario ignores it; a ``[fixed]`` thickness over cases of which only some are
    half-spaces is a normal sweep design."""
    import warnings

    from ..scenario.errors import PlausibilityWarning
    from ..scenario.toml_io import plausibility_messages

    seen: list[str] = []
    shared: dict[str, list[list[str]]] = {}  # [fixed]/[grid] key -> messages per scenario
    for scen, v, case in zip(scenarios, values, cases, strict=True):
        messages = plausibility_messages(scen, {**fixed, **v}, checks=("bands", "times"))
        messages += plausibility_messages(scen, case, checks=("ignored",))
        seen += [m for m in messages if m not in seen]
        for key, raw in {**fixed, **v}.items():
            if key not in case:
                shared.setdefault(key, []).append(
                    plausibility_messages(scen, {key: raw}, checks=("ignored",)))
    for per_scenario in shared.values():
        if len(per_scenario) == len(scenarios) and all(per_scenario):
            seen += [m for ms in per_scenario for m in ms]
    for text in dict.fromkeys(seen):  # distinct, in order
        warnings.warn(PlausibilityWarning(where + text), stacklevel=3)


def load_sweep(path: PathLike) -> SweepSpec:
    """Read and validate a sweep TOML file (see the module docstring)."""
    from ..scenario.toml_io import tomllib

    path = Path(path)
    with open(path, "rb") as fh:
        raw = fh.read()
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise ScenarioFileError(str(path), f"{path}: malformed TOML: {exc}",
                                value=str(path)) from None
    return sweep_from_dict(data, root=path.parent, default_name=path.stem, source=str(path))


# --------------------------------------------------------------------------------- one case
#: glibc ``mallopt`` parameters and the values :func:`_tune_malloc` sets: the upper ends of
#: glibc's own dynamic thresholds (64-bit), i.e. what an ordinary process settles on.
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
_MMAP_THRESHOLD = 32 * 2**20
_TRIM_THRESHOLD = 2 * _MMAP_THRESHOLD


def _pin_blas() -> None:
    """Limit BLAS/OpenMP pools of this process to one thread (used on every worker)."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    import scipy.linalg  # noqa: F401  (load scipy's BLAS first)
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)


def _tune_malloc() -> bool:
    """Undo the Dask nanny's ``MALLOC_TRIM_THRESHOLD_=65536`` in this process (glibc only).

    Setting any malloc threshold by environment switches off glibc's dynamic mmap threshold,
    which stays at 128 KiB: every array above it (the solver's 200-400-node Jacobians and
    matrices, 0.3-1.3 MB) is then mmapped, zero-filled page by page and unmapped again, and
    the freed top of the heap is trimmed at 64 KiB. Measured on Fig. 4b cases: 16x the minor
    page faults and ~1.5x the wall time of the same case in an ordinary process. Here the
    thresholds are set, at run time, to where glibc's dynamic adjustment tops out (mmap above
    32 MiB, trim above 64 MiB), which also covers workers started outside this module
    (``--scheduler``). Returns whether both were set (``False``: not glibc, nothing done)."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        mallopt = ctypes.CDLL(None).mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD)
                and mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD))


def prepare_worker() -> dict[str, Any]:
    """Make this process run cases as fast as an ordinary ``drainage run`` process: BLAS on
    one thread (:func:`_pin_blas`), glibc malloc thresholds restored (:func:`_tune_malloc`)
    and the solver modules imported, so that the first task does not pay the imports (~0.3 s)
    inside the sweep's compute time. Run on every worker by :class:`PinBlasPlugin`; the
    benchmark calls it for in-process runs too (same conditions). Returns what was done."""
    _pin_blas()
    malloc = _tune_malloc()
    from ..solver import simulation  # noqa: F401
    from . import figures  # noqa: F401

    return {"pid": os.getpid(), "malloc_tuned": malloc}


def _error_columns(res) -> dict[str, float]:
    """The ``error_estimate.*`` summary columns of a Result (NaN without an estimate)."""
    est = getattr(res, "error_estimate", None)
    return {f"error_estimate.{k}": math.nan if est is None else float(getattr(est, k))
            for k in ERROR_ESTIMATE_FIELDS}


def run_case(scenario) -> dict[str, Any]:
    """Simulate one scenario (on a worker) and return its summary and arrays (plain numpy and
    Python types, ~40 kB for a Fig. 4b case: what ``sweep.csv`` and ``sweep.nc`` need, not the
    Result with its scenario and statistics). A solver failure gives ``status = "failed: ..."``
    and NaN outputs. ``"notes"``: warnings for the user (e.g. profile times after the contact
    that ended the run), issued by :func:`run_sweep` in the main process. ``"task_time"`` and
    ``"task_cpu_time"``: wall and thread CPU time of the whole task in the process that ran it
    (s; the per-case cost of ``benchmarks/bench_sweep_scaling.py``)."""
    from threadpoolctl import threadpool_limits

    from ..solver.simulation import simulate
    from ..solver.stepper import DrainageSolverError
    from .figures import OBSERVABLE_DEPTH

    wall0, cpu0 = time.perf_counter(), time.thread_time()
    with threadpool_limits(limits=1, user_api="blas"):
        try:
            res = simulate(scenario, track_shape=True, min_dimple_depth=OBSERVABLE_DEPTH)
        except (DrainageSolverError, ArithmeticError, np.linalg.LinAlgError) as exc:
            summary = {c: math.nan for c in SUMMARY_COLUMNS}
            summary.update(status=f"failed: {' '.join(str(exc).split())}", shape_class="",
                           wall_time=time.perf_counter() - wall0, steps=0)
            return {"summary": summary, "series": None, "profiles": None,
                    "worker_pid": os.getpid(), "notes": [],
                    "task_time": time.perf_counter() - wall0,
                    "task_cpu_time": time.thread_time() - cpu0}
    shapes = np.asarray(res.shape_classes or [], dtype=object)
    not_convex = np.nonzero(shapes != "convex")[0]
    i_min = int(np.argmin(res.minimum_gap)) if res.time.size else 0
    summary = {
        "status": "ok",
        "final_central_gap": float(res.central_gap[-1]),
        "min_gap": float(res.minimum_gap[i_min]),
        "min_gap_radius": float(res.minimum_gap_radius[i_min]),
        "max_force": float(np.max(res.hydrodynamic_force)),
        "shape_class": str(res.shape_class),
        "dimple_onset_time": float(res.time[not_convex[0]]) if not_convex.size else math.nan,
        "contact_time": math.nan if res.contact is None else float(res.contact.time),
        "wall_time": float(res.stats["wall_time"]),
        "steps": int(res.stats.get("steps", 0)),
        **_error_columns(res),
    }
    series = {"time": res.time, **{k: getattr(res, k) for k in SERIES}}
    profiles = {
        "time": np.array([p.time for p in res.profiles]),
        "r": res.profiles[0].r if res.profiles else np.zeros(0),
        "gap": np.array([p.gap for p in res.profiles]),
        "pressure": np.array([p.pressure for p in res.profiles]),
        "deformation": np.array([p.deformation for p in res.profiles]),
        "shape_class": [p.shape_class for p in res.profiles],
    }
    unreached = res.unreached_profiles_message()
    return {"summary": summary, "series": series, "profiles": profiles,
            "worker_pid": os.getpid(), "notes": [unreached] if unreached else [],
            "task_time": time.perf_counter() - wall0, "task_cpu_time": time.thread_time() - cpu0}


def _elastic_group(scenario) -> tuple:
    """What the elastic matrices of a case depend on besides its grid (coating model, nu,
    delta): cases of one group share their pilot-grid matrices."""
    c = scenario.coating
    if c.model == "layered":
        return (c.model, c.poisson_ratio, c.thickness)
    return (c.model,)


def submission_order(scenarios: Sequence[Any]) -> list[int]:
    """Indices of ``scenarios`` in the order to submit them: round-robin over their elastic
    groups (:func:`_elastic_group`, in order of first appearance), so that the cases running
    at the same time on different workers need different matrices. A grid swept
    thickness-major (the usual file order) would start its first cases, all of one coating,
    together: with a cold disk cache each worker then builds the same pilot matrices at the
    same time (0.1-0.25 s each for a 30 um coating). Interleaved, the first case of a group
    builds them and writes them to disk, and the group's later cases load them. The order
    within a group is the file order; outputs keep the file order whatever this is."""
    groups: dict[tuple, list[int]] = {}
    for i, scen in enumerate(scenarios):
        groups.setdefault(_elastic_group(scen), []).append(i)
    queues = list(groups.values())
    order: list[int] = []
    for rank in range(max((len(q) for q in queues), default=0)):
        order += [q[rank] for q in queues if rank < len(q)]
    return order


# ------------------------------------------------------------------------------- the sweep
@dataclass
class SweepResult:
    """Outputs of :func:`run_sweep` in case order, with timing."""

    spec: SweepSpec
    outputs: list[dict[str, Any]]
    workers: int
    compute_time: float       # first submission to last result (s)
    total_time: float         # including cluster start and shutdown (s)
    scheduler: str = ""
    worker_pids: list[int] = field(default_factory=list)
    resumed: int = 0          # cases read back from an earlier, interrupted run

    @property
    def throughput(self) -> float:
        """Scenarios run (not read back) per second of compute time."""
        ran = len(self.outputs) - self.resumed
        return ran / self.compute_time if self.compute_time > 0 else math.inf

    @property
    def failed(self) -> list[str]:
        """``"case i (name): status"`` of every failed case."""
        return [f"case {i} ({s.name}): {o['summary']['status']}"
                for i, (s, o) in enumerate(zip(self.spec.scenarios, self.outputs, strict=True))
                if o["summary"]["status"] != "ok"]

    @property
    def n_failed(self) -> int:
        return sum(1 for o in self.outputs if o["summary"]["status"] != "ok")


class SchedulerError(RuntimeError):
    """The Dask scheduler given by address cannot be reached, or was lost during a sweep."""


try:  # dask is an optional dependency (the "science" extra)
    from distributed import WorkerPlugin as _WorkerPluginBase
except ImportError:  # pragma: no cover - without dask the sweep cannot run anyway
    _WorkerPluginBase = object


class PinBlasPlugin(_WorkerPluginBase):
    """Dask worker plugin: :func:`prepare_worker` (BLAS on one thread, malloc thresholds,
    solver imported) when a worker starts or joins later, inside the worker process (the
    thread-pool limits and the malloc thresholds are per process)."""

    name = "drainage-pin-blas"

    def setup(self, worker) -> None:
        prepare_worker()


#: Dask configuration of the local cluster (set while it starts: the scheduler and nannies
#: read it then, and the nannies copy it to their workers). ``MALLOC_TRIM_THRESHOLD_`` is not
#: put into the workers' environment (nor into this process's, which the nanny otherwise
#: updates): see :func:`_tune_malloc`. The statistical profiler (a thread walking the task's
#: stack every 10 ms for the dashboard, which a sweep does not start) is off. The periodic
#: housekeeping is slower: the event-loop tick (20 ms, only for "unresponsive event loop"
#: warnings), the memory monitor (100 ms) and the system monitor (500 ms); between them they
#: kept an idle 2-worker cluster at 9 % of a core (now 2 %), time taken from the cases on a
#: machine with as many cores as workers. ``worker-saturation = 1``: a worker holds one case
#: at a time and the next goes to whichever worker frees first (with Dask's 1.1 a
#: one-thread worker holds two, and the sweep could end with one worker idle while a case
#: waited in the other's queue).
LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    "distributed.scheduler.worker-saturation": 1.0,
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
}


@contextlib.contextmanager
def _sigint_blocked():
    """Block SIGINT (Ctrl-C) in this thread while the block runs, e.g. while a local cluster
    spawns its worker processes. Threads and processes started meanwhile inherit the blocked
    mask (POSIX keeps it across ``exec``), so the workers never see Ctrl-C: they print no
    tracebacks and are shut down by the cluster instead. A Ctrl-C pressed meanwhile stays
    pending and is delivered here, as KeyboardInterrupt, when the block ends. No-op where
    ``signal.pthread_sigmask`` does not exist (Windows) or outside the main thread."""
    import signal
    import threading

    if (not hasattr(signal, "pthread_sigmask")
            or threading.current_thread() is not threading.main_thread()):
        yield
        return
    from multiprocessing import resource_tracker

    # Start multiprocessing's resource tracker first: starting it later (at the first spawn)
    # would unblock SIGINT in the spawning thread (it blocks and then unblocks it itself).
    resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _silence_on_error(exc_type, exc, tb) -> bool:
    """Exit callback: silence the ``distributed`` loggers of this process if the block raised
    (Ctrl-C, an error): the shutdown of an interrupted cluster logs cancelled tasks and closed
    comms, consequences of the interrupt rather than news; the CLI prints one line."""
    import logging

    if exc_type is not None:  # children with levels of their own too ("distributed.client")
        for name in ["distributed", *logging.root.manager.loggerDict]:
            if name == "distributed" or name.startswith("distributed."):
                logging.getLogger(name).setLevel(logging.CRITICAL + 1)
    return False


@contextlib.contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None, *,
                connect_timeout: str = "20s"):
    """A ``dask.distributed.Client``: connected to ``scheduler`` (an address such as
    ``tcp://host:8786``) or to a fresh ``LocalCluster`` of ``workers`` single-threaded worker
    processes (default: the CPU count). Closed (and the cluster shut down) on exit.

    The local workers are started with SIGINT blocked (:func:`_sigint_blocked`): Ctrl-C
    interrupts this process only, which then closes the cluster quietly (worker logs below
    CRITICAL, and after an error or interrupt all ``distributed`` logs of this process, are
    silenced)."""
    import logging

    import dask
    from dask.distributed import Client, LocalCluster

    logging.getLogger("distributed").setLevel(logging.WARNING)
    with contextlib.ExitStack() as stack:
        if scheduler:
            try:
                client = Client(scheduler, timeout=connect_timeout)
            except (OSError, TimeoutError) as exc:
                raise SchedulerError(f"cannot connect to the Dask scheduler at {scheduler!r}: "
                                     f"{' '.join(str(exc).split())}") from None
            stack.enter_context(client)
        else:
            n = workers or os.cpu_count() or 1
            env = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
            with _sigint_blocked(), dask.config.set(LOCAL_CLUSTER_CONFIG):
                # ":0", not None: None still binds the scheduler's HTTP server to :8787 and
                # warns on stderr when another Dask cluster (a notebook's) holds that port
                # worker logs at CRITICAL only: a failed case reaches the client as its
                # task's exception (the status column), and a worker's ERROR lines are the
                # heartbeats of a cluster shutting down after Ctrl-C ("CommClosedError ...
                # heartbeat_worker", a race with the scheduler's close: 1 CI run in 6)
                cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", env=env,
                                       silence_logs=logging.CRITICAL)
                stack.enter_context(cluster)
                stack.push(_silence_on_error)
            client = stack.enter_context(Client(cluster))
        stack.push(_silence_on_error)
        yield client


def run_sweep(spec: SweepSpec, *, workers: int | None = None, scheduler: str | None = None,
              client=None, progress: bool | None = None, stream=None,
              store=None, stop=None) -> SweepResult:
    """Run every scenario of ``spec`` as a Dask task and gather the results in case order.

    ``client``: an existing ``dask.distributed.Client`` to use (not closed here); otherwise
    one is made by :func:`dask_client` from ``workers`` / ``scheduler``. ``progress``: draw a
    tqdm bar on ``stream`` (default stderr); ``None`` means "if the stream is a terminal".
    ``store``: a :class:`~drainage_model.science.sweep_store.CaseStore`: the cases it holds
    are not run again, and every case is recorded in it (atomically) as soon as it finishes,
    so that an interruption at any moment keeps every finished case. A task whose worker
    processes died ``distributed.scheduler.allowed-failures`` + 1 times (Dask retries the
    tasks of a lost worker) is a failed case; a lost scheduler raises :class:`SchedulerError`
    (the finished cases stay in ``store``). ``stop``: a callable checked after every
    finished case; ``True`` raises KeyboardInterrupt (an interrupt the signal handler could
    not raise itself, e.g. because it arrived inside a finalizer, is not lost)."""
    from concurrent.futures import CancelledError

    from dask.distributed import as_completed
    from distributed import KilledWorker
    from distributed.comm.core import CommClosedError
    from tqdm import tqdm

    stream = sys.stderr if stream is None else stream
    total0 = time.perf_counter()
    outputs: list[dict | None] = [None] * len(spec.scenarios)
    done = store.load() if store is not None else {}
    for i, out in done.items():
        outputs[i] = out
    todo = [i for i in submission_order(spec.scenarios) if outputs[i] is None]
    if not todo:  # every case was kept by an earlier run: no cluster needed
        return SweepResult(spec=spec, outputs=outputs, workers=0, compute_time=0.0,
                           total_time=time.perf_counter() - total0, resumed=len(done))
    ctx = contextlib.nullcontext(client) if client is not None else dask_client(workers,
                                                                                scheduler)
    with ctx as cl:
        cl.register_plugin(PinBlasPlugin(), name=PinBlasPlugin.name)
        info = cl.scheduler_info()
        n_workers = len(info.get("workers", {}))
        address = str(cl.scheduler.address) if cl.scheduler is not None else str(scheduler)
        t0 = time.perf_counter()
        futures = [cl.submit(run_case, spec.scenarios[i], pure=False,
                             priority=len(todo) - rank)  # higher runs first
                   for rank, i in enumerate(todo)]
        index = {f.key: i for f, i in zip(futures, todo, strict=True)}
        disable = (not getattr(stream, "isatty", lambda: False)()) if progress is None \
            else not progress
        with tqdm(total=len(outputs), initial=len(done), desc=f"sweep {spec.name}",
                  unit="case", file=stream, disable=disable, leave=False) as bar:
            for fut in as_completed(futures):
                i = index[fut.key]
                try:
                    out = fut.result()
                except KilledWorker as exc:
                    out = _lost_case(exc)
                except (CancelledError, CommClosedError):  # futures cancelled, or the
                    raise SchedulerError(                 # gather's stream closed
                        f"lost the connection to the Dask scheduler at {address}") from None
                if store is not None:
                    store.record(i, out)
                outputs[i] = out
                bar.update(1)
                if stop is not None and stop():
                    raise KeyboardInterrupt
        compute = time.perf_counter() - t0
    pids = sorted({o["worker_pid"] for o in outputs if o is not None and "worker_pid" in o})
    _issue_notes(spec, outputs)
    return SweepResult(spec=spec, outputs=outputs, workers=n_workers, compute_time=compute,
                       total_time=time.perf_counter() - total0, scheduler=address,
                       worker_pids=pids, resumed=len(done))


def _lost_case(exc: BaseException) -> dict[str, Any]:
    """The output of a case whose worker processes kept dying while they ran it."""
    summary = {c: math.nan for c in SUMMARY_COLUMNS}
    summary.update(status=f"failed: the worker process running it died every time it was "
                          f"tried ({' '.join(str(exc).split())})", shape_class="", steps=0)
    return {"summary": summary, "series": None, "profiles": None, "notes": []}


def _issue_notes(spec: SweepSpec, outputs: Sequence[dict[str, Any] | None]) -> None:
    """One :class:`~drainage_model.scenario.errors.RunWarning` per case note (the workers'
    warnings would be lost or printed as raw multi-line text in their processes)."""
    import warnings

    from ..scenario.errors import RunWarning

    for i, (scen, out) in enumerate(zip(spec.scenarios, outputs, strict=True)):
        for note in (out or {}).get("notes", ()):
            warnings.warn(RunWarning(f"case {i} ({scen.name}): {note}"), stacklevel=3)


# ---------------------------------------------------------------------------------- outputs
def _swept_values(result: SweepResult) -> dict[str, list[Any]]:
    from ..scenario.toml_io import flatten_scenario

    flats = [flatten_scenario(s) for s in result.spec.scenarios]
    out: dict[str, list[Any]] = {}
    for k in result.spec.swept:
        if all(k in f for f in flats):
            out[k] = [f[k] for f in flats]
        else:  # a whole table swept (e.g. protocol.oscillation): its member columns
            for member in sorted({m for f in flats for m in f if m.startswith(k + ".")}):
                out[member] = [f.get(member) for f in flats]
    return out


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)
    if isinstance(value, (tuple, list)):
        return '"' + " ".join(_cell(v) for v in value) + '"'
    text = str(value)
    if any(ch in text for ch in ',"\n'):
        text = '"' + text.replace('"', '""') + '"'
    return text


def write_table(result: SweepResult, path: PathLike) -> Path:
    """``sweep.csv``: ``#`` comment lines (title, units), then one row per scenario (written
    atomically: a full disk or an interrupt leaves no truncated ``sweep.csv``)."""
    from ..scenario.toml_io import parameter_specs

    units = {s.name: s.unit for s in parameter_specs()}
    swept = _swept_values(result)
    cols = ["case", "name", *swept, *SUMMARY_COLUMNS]
    unit_of = {"case": "", "name": "", **{k: units.get(k, "") for k in swept}, **SUMMARY_UNITS}
    path = Path(path)
    with atomic_open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(f"# drainage-model sweep {result.spec.name!r}: {len(result.outputs)} "
                 f"scenarios, {result.workers} workers, {result.compute_time:.3f} s\n")
        fh.write("# units: " + ", ".join(f"{c} [{unit_of[c]}]" for c in cols if unit_of[c])
                 + "\n")
        fh.write(",".join(cols) + "\n")
        for i, (scen, out) in enumerate(zip(result.spec.scenarios, result.outputs,
                                            strict=True)):
            row = [i, scen.name, *(swept[k][i] for k in swept),
                   *(out["summary"][c] for c in SUMMARY_COLUMNS)]
            fh.write(",".join(_cell(v) for v in row) + "\n")
    return path


def _pad(arrays: Sequence[np.ndarray | None], shape_tail: tuple[int, ...] = ()) -> np.ndarray:
    n = max((a.shape[0] for a in arrays if a is not None), default=0)
    out = np.full((len(arrays), n, *shape_tail), np.nan)
    for i, a in enumerate(arrays):
        if a is not None and a.size:
            out[(i, slice(0, a.shape[0]), *(slice(0, s) for s in a.shape[1:]))] = a
    return out


def to_dataset(result: SweepResult):
    """The sweep as an ``xarray.Dataset`` (the content of ``sweep.nc``)."""
    import xarray as xr

    from ..scenario.toml_io import scenario_to_toml

    outs = result.outputs
    n = len(outs)
    series = [o["series"] for o in outs]
    profs = [o["profiles"] for o in outs]
    data: dict[str, Any] = {}
    for key in ("time", *SERIES):
        data[key] = (("case", "sample"),
                     _pad([None if s is None else np.asarray(s[key], float) for s in series]),
                     {"units": SERIES_UNITS[key]})
    n_node = max((p["r"].size for p in profs if p is not None), default=0)
    r = np.full((n, n_node), np.nan)
    for i, p in enumerate(profs):
        if p is not None:
            r[i, : p["r"].size] = p["r"]
    data["r"] = (("case", "node"), r, {"units": "m", "long_name": "radial node position"})
    data["profile_time"] = (("case", "profile"),
                            _pad([None if p is None else p["time"] for p in profs]),
                            {"units": "s"})
    for key, unit in (("gap", "m"), ("pressure", "Pa"), ("deformation", "m")):
        arrs = [None if p is None or not len(p["time"]) else np.asarray(p[key], float)
                for p in profs]
        data[f"profile_{key}"] = (("case", "profile", "node"), _pad(arrs, (n_node,)),
                                  {"units": unit})
    n_prof = data["profile_time"][1].shape[1]
    shapes = np.full((n, n_prof), "", dtype=object)
    for i, p in enumerate(profs):
        if p is not None:
            shapes[i, : len(p["shape_class"])] = p["shape_class"]
    data["profile_shape_class"] = (("case", "profile"), shapes)
    for col in SUMMARY_COLUMNS:
        vals = [o["summary"][col] for o in outs]
        if col in ("status", "shape_class"):
            arr = np.array([str(v) for v in vals], dtype=object)
        elif col == "steps":
            arr = np.array([int(v) if not (isinstance(v, float) and math.isnan(v)) else -1
                            for v in vals], dtype=np.int64)
        else:
            arr = np.array(vals, dtype=float)
        data[col] = (("case",), arr, {"units": SUMMARY_UNITS[col]} if SUMMARY_UNITS[col]
                     else {})
    data["scenario_toml"] = (("case",), np.array([scenario_to_toml(s)
                                                  for s in result.spec.scenarios],
                                                 dtype=object))
    coords: dict[str, Any] = {"case": np.arange(n),
                              "name": ("case", np.array([s.name for s in result.spec.scenarios],
                                                        dtype=object))}
    for key, vals in _swept_values(result).items():
        arr = np.array(vals, dtype=object if any(isinstance(v, str) or v is None
                                                 for v in vals) else float)
        if arr.dtype == object:
            arr = np.array(["none" if v is None else str(v) for v in vals], dtype=object)
        coords[key] = ("case", arr)
    ds = xr.Dataset(data, coords=coords,
                    attrs={"title": f"drainage-model sweep {result.spec.name}",
                           "swept_parameters": " ".join(result.spec.swept),
                           "workers": result.workers,
                           "compute_time_s": result.compute_time})
    return ds


def write_netcdf(result: SweepResult, path: PathLike) -> Path:
    """``sweep.nc`` (netCDF4 via xarray, written atomically): see :func:`to_dataset`."""
    path = Path(path)
    with atomic_path(path) as tmp:
        try:
            to_dataset(result).to_netcdf(tmp, engine="netcdf4")
        except (RuntimeError, OSError) as exc:  # a full disk: "HDF error", "Permission denied"
            raise _disk_error(path.parent, exc) from None
    return path


def _disk_error(directory: Path, exc: Exception) -> OSError:
    """An :class:`OSError` for a failed netCDF write: ENOSPC or EROFS when the file system
    of ``directory`` is full or read-only (the netCDF library reports a full disk as "HDF
    error" or even EACCES), else ``exc`` itself (an OSError) or EIO with the library's message
    (the path is added by the atomic writer)."""
    import errno

    try:
        st = os.statvfs(directory)
        full = st.f_bavail * st.f_frsize < 2**16
        read_only = bool(st.f_flag & getattr(os, "ST_RDONLY", 1))
    except (OSError, AttributeError):
        full = read_only = False
    if full or read_only:
        code = errno.ENOSPC if full else errno.EROFS
        return OSError(code, os.strerror(code))
    if isinstance(exc, OSError):
        return exc
    return OSError(errno.EIO, f"netCDF write failed ({' '.join(str(exc).split())})")


def summary_text(result: SweepResult) -> str:
    """A few lines for the terminal: cases, failures, timing, throughput."""
    ran = len(result.outputs) - result.resumed
    if ran:
        lines = [f"sweep {result.spec.name!r}: {ran} scenarios on "
                 f"{result.workers} worker(s) in {result.compute_time:.2f} s "
                 f"({result.throughput:.3g} scenarios/s; {result.total_time:.2f} s with "
                 f"cluster start-up)"]
    else:
        lines = [f"sweep {result.spec.name!r}: nothing left to run"]
    if result.resumed:
        lines.append(f"  {result.resumed} of {len(result.outputs)} scenarios were kept by "
                     "an earlier, interrupted run")
    if result.n_failed:
        lines.append(f"  {result.n_failed} scenario(s) failed (see the status column)")
    return "\n".join(lines)

