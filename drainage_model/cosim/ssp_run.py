"""Run an SSP system (``build/ssp/<System>.ssp``) on a co-simulation engine (``drainage cosim``).

Engines
-------
* ``libcosim`` (libcosimpy 0.0.6, the Open Simulation Platform's libcosim 0.11): loads the
  chosen variant ``<set>.ssd`` (or ``SystemStructure.ssd``) of the extracted archive and applies
  its component-level ParameterBindings itself (String values included: the DriveMotor's
  ``program`` in ``OscillatoryProbe``). Fixed-step Jacobi master: every FMU steps from
  ``t_k`` with the inputs transferred at ``t_k``, then all outputs are transferred. The initial
  outputs are propagated during initialisation, so the first step already sees the motor's
  velocity (and the drainage FMU builds its solver with it: with a program that starts with an
  oscillation, ``V + a omega`` rather than the bound start value). The step size is always
  passed explicitly (libcosimpy segfaults without one).
* ``fmpy`` (``fmpy.ssp.simulate_ssp``): fixed-step Jacobi as well, but it ignores
  ParameterBindings, so the chosen set's ``.ssv`` files are read here and passed as start values
  (``parameter_set=``); it never reads the initial outputs (every input is 0.0 / false during
  the first step) and labels each row one step early (row ``k`` holds the values at
  ``t_{k+1}``): the rows are relabelled here and the t = 0 row does not exist.
  String parameters cannot be set through fmpy: one whose value equals the FMU's start value is
  skipped, any other is refused (``OscillatoryProbe``'s ``motor.program``: use libcosim).
* ``omsimulator`` (when the ``OMSimulator`` package is importable): the default system is
  imported, the chosen set's values are set after instantiation, and it is stepped with
  ``stepUntil``. Not installable on the development machine, hence untested.

Result
------
:class:`CosimResult` has one row per communication point ``t_k = t_0 + k h`` (fmpy: from
``t_1``), every connector output of every component (``variables["contact.central_gap"]``,
Booleans as 0.0/1.0, NaN where an engine cannot observe a value: libcosim reads no Boolean
before the first step), the inputs the drainage FMU received during each step
(``applied``), and the ``timeseries.csv`` columns of ``drainage run``:
``central_gap, hydrodynamic_force, separation, spring_deflection, minimum_gap,
minimum_gap_radius`` are the drainage FMU's outputs; ``motor_position`` is the integral of the
drive velocity the drainage FMU received (zero-order hold over each step, 0 while
``motor_stop`` is true).

Process isolation
-----------------
A process that loaded pythonfmu FMUs may abort at interpreter exit (PythonFMU issue #228), and a
crashing FMU can take its host down. :func:`run_system` therefore runs the engine in a child
process (``python -m drainage_model.cosim.ssp_run``) by default; the child saves the result to an
``.npz`` (no pickle) and leaves through ``os._exit``.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time as _time
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree import ElementTree as ET

import numpy as np

from .ssp_build import NS, component_problems, read_ssv_values

__all__ = [
    "ENGINES",
    "MASTER_ENGINES",
    "CosimResult",
    "child_main",
    "describe_run",
    "EngineError",
    "EngineUnavailable",
    "SystemInputError",
    "SystemDescription",
    "available_engines",
    "read_system",
    "run_system",
]

ENGINES = ("libcosim", "fmpy", "omsimulator")
#: this package's masters, over fmpy's low-level FMI API: run by
#: :mod:`drainage_model.cosim.ssp_master` (which imports this module, not the reverse)
MASTER_ENGINES = ("jacobi", "adaptive")
_ENGINE_MODULES = {"libcosim": "libcosimpy", "fmpy": "fmpy", "omsimulator": "OMSimulator"}
_DRAINAGE = "contact"
#: prefix of a libcosim log line: "[time] [thread] [error]   [FMI status=..., category=...] "
_LOGGED = re.compile(r"^.*?\[error\]\s*(\[FMI status=[^\]]*\]\s*)?")


class EngineError(RuntimeError):
    """The engine could not run the system (message: one line first, details after)."""


class EngineUnavailable(EngineError):
    """The engine's Python package is not installed."""


class SystemInputError(EngineError):
    """Invalid input: unreadable archive, unknown parameter set, bad step or stop time."""


def available_engines() -> list[str]:
    """Engines whose Python package can be imported here."""
    import importlib.util

    return [e for e in ENGINES if importlib.util.find_spec(_ENGINE_MODULES[e]) is not None]


# --------------------------------------------------------------------------------------------
# Reading an archive
# --------------------------------------------------------------------------------------------

@dataclass
class SystemDescription:
    """What a run needs from one ``.ssd`` of an ``.ssp``."""

    archive: Path
    ssd_name: str                                  # "SystemStructure.ssd" or "<set>.ssd"
    system: str
    parameter_set: str                             # name of the bound .ssv ParameterSets
    components: dict[str, str]                     # name -> source ("resources/X.fmu")
    connectors: dict[str, dict[str, tuple[str, str]]]   # comp -> var -> (kind, type)
    connections: list[tuple[str, str, str, str]]
    parameters: dict[str, dict[str, tuple[str, Any, str | None]]]   # comp -> name -> (t, v, u)
    start_time: float
    stop_time: float | None
    step_hint: float | None


def _variants(names: Sequence[str]) -> list[str]:
    return sorted(n[:-4] for n in names if n.endswith(".ssd") and "/" not in n
                  and n != "SystemStructure.ssd")


class _ZipContent(Mapping):
    """``{name: bytes}`` view of an open zip archive, read on access."""

    def __init__(self, zf: zipfile.ZipFile):
        self._zf, self._names = zf, set(zf.namelist())

    def __getitem__(self, name: str) -> bytes:
        if name not in self._names:
            raise KeyError(name)
        return self._zf.read(name)

    def __contains__(self, name: object) -> bool:
        return name in self._names

    def __iter__(self):
        return iter(self._names)

    def __len__(self) -> int:
        return len(self._names)


def read_system(archive: str | os.PathLike, parameter_set: str | None = None
                ) -> SystemDescription:
    """Parse ``SystemStructure.ssd`` (``parameter_set=None``) or the variant
    ``<parameter_set>.ssd`` of ``archive`` with the ``.ssv`` files its components bind.
    Raises ``EngineError`` for a missing file, an unknown set or an unreadable archive."""
    path = Path(archive)
    if not path.is_file():
        raise SystemInputError(f"{path}: no such file")
    try:
        zf = zipfile.ZipFile(path)
    except zipfile.BadZipFile:
        raise SystemInputError(f"{path}: not an SSP archive (not a zip file)") from None
    with zf:
        names = zf.namelist()
        ssd_name = "SystemStructure.ssd" if parameter_set is None else f"{parameter_set}.ssd"
        if ssd_name not in names:
            if parameter_set is not None:
                raise SystemInputError(f"{path}: no parameter set {parameter_set!r} (available: "
                                  f"{', '.join(_variants(names)) or 'none'})")
            raise SystemInputError(f"{path}: not an SSP archive (no SystemStructure.ssd)")
        try:
            root = ET.fromstring(zf.read(ssd_name))
        except ET.ParseError as exc:
            raise SystemInputError(f"{path}: {ssd_name}: {exc}") from None
        system = root.find("ssd:System", NS)
        if system is None:
            raise SystemInputError(f"{path}: {ssd_name} has no System")
        components, connectors, parameters = {}, {}, {}
        set_names = set()
        content, interfaces = _ZipContent(zf), {}
        for comp in system.findall("ssd:Elements/ssd:Component", NS):
            name, source = comp.get("name"), comp.get("source")
            # checked here, before any engine starts: engines answer a missing FMU or an unknown
            # variable with an error that does not name it, or (libcosim, .ssv) not at all
            try:
                problems = component_problems(ssd_name, comp, content, interfaces)
            except Exception as exc:  # an FMU fmpy cannot read
                raise SystemInputError(f"{path}: {source}: not a readable FMU "
                                       f"({str(exc).splitlines()[0]})") from None
            if problems:
                raise SystemInputError(f"{path}: {problems[0]}")
            components[name] = source
            connectors[name] = {
                c.get("name"): (c.get("kind"), next(iter(c)).tag.split("}")[1])
                for c in comp.findall("ssd:Connectors/ssd:Connector", NS)}
            values: dict[str, tuple[str, Any, str | None]] = {}
            for b in comp.findall("ssd:ParameterBindings/ssd:ParameterBinding", NS):
                data = zf.read(b.get("source"))  # present: checked above
                set_names.add(ET.fromstring(data).get("name"))
                values.update(read_ssv_values(data))
            parameters[name] = values
        connections = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"),
                        c.get("endConnector"))
                       for c in system.findall("ssd:Connections/ssd:Connection", NS)]
        exp = root.find("ssd:DefaultExperiment", NS)
        start = float(exp.get("startTime", 0.0)) if exp is not None else 0.0
        stop = float(exp.get("stopTime")) if exp is not None and exp.get("stopTime") else None
        hint = None
        if exp is not None:
            algo = exp.find("ssd:Annotations/ssc:Annotation/osp:Algorithm/"
                            "osp:FixedStepAlgorithm", NS)
            if algo is not None:
                hint = float(algo.get("baseStepSize"))
    label = parameter_set if parameter_set is not None else (
        set_names.pop() if len(set_names) == 1 else "default")
    return SystemDescription(path, ssd_name, system.get("name"), label, components,
                             connectors, connections, parameters, start, stop, hint)


# --------------------------------------------------------------------------------------------
# Result
# --------------------------------------------------------------------------------------------

_CSV_FROM_FMU = ("central_gap", "hydrodynamic_force", "separation", "spring_deflection",
                 "minimum_gap", "minimum_gap_radius")


@dataclass
class CosimResult:
    """One engine run (see module docstring). Arrays are float64, one entry per row."""

    system: str
    engine: str
    parameter_set: str
    step_size: float
    time: np.ndarray
    variables: dict[str, np.ndarray]
    applied: dict[str, np.ndarray]      # "contact.drive_velocity"/"contact.motor_stop" per row:
    #                                     value applied during the step that ENDS at the row
    parameters: dict[str, dict[str, Any]]
    stats: dict[str, Any] = field(default_factory=dict)
    log: str = ""                       # what the engine printed (isolated runs)

    # -- the timeseries.csv columns ----------------------------------------------------------
    def __getattr__(self, name: str) -> Any:
        if name in _CSV_FROM_FMU and "variables" in self.__dict__:
            return self.variables[f"{_DRAINAGE}.{name}"]
        raise AttributeError(name)

    @property
    def motor_position(self) -> np.ndarray:
        """``X(t_k) = sum_{j <= k} h_j v_j``, ``v_j`` = the drive velocity the drainage FMU
        received during the step ending at row ``j`` (0 while ``motor_stop``), ``X(t_0) = 0``
        (the zero-order hold the drainage FMU integrates)."""
        v = self.applied[f"{_DRAINAGE}.drive_velocity"]
        stop = self.applied[f"{_DRAINAGE}.motor_stop"]
        h = np.diff(self.time, prepend=self.start_time)
        incr = np.where(h > 0, np.where(stop > 0.5, 0.0, v) * h, 0.0)
        return np.cumsum(incr)

    @property
    def start_time(self) -> float:
        return float(self.stats.get("start_time", 0.0))

    @property
    def motor_stop_time(self) -> float | None:
        """First row at which the motor reports ``motor_stop`` (None: never)."""
        stop = self.variables["motor.motor_stop"]
        idx = np.flatnonzero(stop > 0.5)
        return float(self.time[idx[0]]) if idx.size else None

    @property
    def scenario(self):
        """The drainage scenario of this run (header of ``timeseries.csv``), with the motor's
        program (segments, trajectory, oscillation) when it has one."""
        import dataclasses as dc

        from .fmi_support import drainage_parameters, drainage_scenario

        values = {p["name"]: p["start"] for p in drainage_parameters()}
        contact = self.parameters.get(_DRAINAGE, {})
        values.update({k: v for k, v in contact.items() if k in values})
        v0 = contact.get("drive_velocity", self.parameters.get("motor", {}).get("velocity",
                                                                                 62e-9))
        s = drainage_scenario(values, v0)
        end = float(self.time[-1])
        protocol = dc.replace(s.protocol, end_time=end, output_interval=min(self.step_size, end),
                              motor_stop_time=self.motor_stop_time, profile_times=())
        return dc.replace(s, name=f"{self.system}/{self.parameter_set}",
                          protocol=self._with_motor_program(protocol))

    def _with_motor_program(self, protocol):
        """``protocol`` with the motor's ``program`` (segments, trajectory, oscillation) when
        it has one and it fits (a latched stop cannot be combined with segments or a
        trajectory: the header then keeps the stop only)."""
        import dataclasses as dc

        from ..scenario.errors import ParameterError
        from ..scenario.motor_program import protocol_from_program_text

        motor = self.parameters.get("motor", {})
        text = motor.get("program", "")
        if not isinstance(text, str) or not text.strip():
            return protocol
        try:
            program = protocol_from_program_text(
                text, drive_velocity=float(motor.get("velocity", protocol.drive_velocity)))
        except ParameterError:
            return protocol
        changes = {k: getattr(program, k) for k in ("segments", "trajectory",
                                                   "trajectory_interpolation", "oscillation")}
        if program.program_kind == "constant":
            changes["drive_velocity"] = program.drive_velocity
            if protocol.motor_stop_time is None:
                changes["motor_stop_time"] = program.motor_stop_time
        elif protocol.motor_stop_time is not None:
            return protocol
        else:
            changes["drive_velocity"] = program.drive_velocity  # the default: not used
        try:
            return dc.replace(protocol, **changes)
        except ParameterError:
            return protocol

    # -- persistence (npz, no pickle) --------------------------------------------------------
    def save(self, path: str | os.PathLike) -> None:
        meta = {"system": self.system, "engine": self.engine, "parameter_set":
                self.parameter_set, "step_size": self.step_size, "parameters": self.parameters,
                "stats": self.stats, "variables": list(self.variables),
                "applied": list(self.applied)}
        arrays = {"time": self.time, "meta": np.array(json.dumps(meta))}
        arrays.update({f"v{i}": a for i, a in enumerate(self.variables.values())})
        arrays.update({f"a{i}": a for i, a in enumerate(self.applied.values())})
        with open(path, "wb") as fh:
            np.savez(fh, allow_pickle=False, **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike) -> CosimResult:
        with np.load(path, allow_pickle=False) as npz:
            meta = json.loads(str(npz["meta"]))
            variables = {n: npz[f"v{i}"] for i, n in enumerate(meta["variables"])}
            applied = {n: npz[f"a{i}"] for i, n in enumerate(meta["applied"])}
            t = npz["time"]
        return cls(meta["system"], meta["engine"], meta["parameter_set"], meta["step_size"],
                   t, variables, applied, meta["parameters"], meta["stats"])


def _grid(t0: float, t_end: float, h: float) -> np.ndarray:
    if not (h > 0 and math.isfinite(h)):
        raise SystemInputError(f"step size {h!r} s must be > 0")
    n = int(round((t_end - t0) / h))
    if n < 1 or abs(t0 + n * h - t_end) > 1e-9 * max(1.0, abs(t_end)):
        raise SystemInputError(f"the run {t0!r} .. {t_end!r} s is not a whole number of steps of "
                          f"{h!r} s")
    t = t0 + h * np.arange(n + 1, dtype=float)
    t[-1] = t_end
    return t


def _plain(values: Mapping[str, tuple[str, Any, str | None]]) -> dict[str, Any]:
    return {k: v for k, (_t, v, _u) in values.items()}


def _outputs(desc: SystemDescription) -> list[tuple[str, str, str]]:
    return [(comp, var, typ) for comp, conns in desc.connectors.items()
            for var, (kind, typ) in conns.items() if kind == "output"]


# --------------------------------------------------------------------------------------------
# libcosim
# --------------------------------------------------------------------------------------------

def _run_libcosim(desc: SystemDescription, step: float, stop: float) -> CosimResult:
    try:
        from libcosimpy.CosimEnums import CosimVariableType
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except ImportError:
        raise EngineUnavailable("engine libcosim needs libcosimpy: pip install "
                                "'drainage-model[cosim]'") from None
    from libcosimpy._internal import get_last_error_message

    times = _grid(desc.start_time, stop, step)
    step_ns = int(round(step * 1e9))
    if abs(step_ns * 1e-9 - step) > 1e-12 * step:
        raise SystemInputError(f"libcosim needs a step size in whole nanoseconds, got "
                               f"{step!r} s")
    log_output_level(CosimLogLevel.WARNING)
    tmp = Path(tempfile.mkdtemp(prefix="drainage-ssp-"))
    try:
        with zipfile.ZipFile(desc.archive) as zf:
            zf.extractall(tmp)
        execution = CosimExecution.from_ssp_file(str(tmp / desc.ssd_name), step_size=step_ns)
        last = CosimObserver.create_last_value()
        series = CosimObserver.create_time_series()
        execution.add_observer(last)
        execution.add_observer(series)
        index = {s.name.decode(): s.index for s in execution.slave_infos()}
        refs: dict[tuple[str, str], int] = {}
        for name, i in index.items():
            for v in execution.slave_variables(i):
                refs[(name, v.name.decode())] = v.reference
        wanted = _outputs(desc) + [(_DRAINAGE, "drive_velocity", "Real"),
                                   (_DRAINAGE, "motor_stop", "Boolean")]
        per_slave: dict[tuple[str, str], list[tuple[str, int]]] = {}
        for comp, var, typ in wanted:
            per_slave.setdefault((comp, typ), []).append((var, refs[(comp, var)]))
        real_keys = [(c, v) for c, v, t in wanted if t == "Real"]
        for comp, var in real_keys:
            series.start_time_series(index[comp], refs[(comp, var)], CosimVariableType.REAL)
        rows: list[dict[str, float]] = []
        t_wall = _time.perf_counter()
        for k in range(times.size - 1):
            if not execution.step():
                raise EngineError(f"libcosim: step {k} from t = {float(times[k])!r} s failed: "
                                  f"{get_last_error_message()}")
            row: dict[str, float] = {}
            for (comp, typ), items in per_slave.items():
                vrs = [r for _, r in items]
                if typ == "Real":
                    vals = last.last_real_values(index[comp], vrs)
                elif typ == "Boolean":
                    vals = [float(bool(b)) for b in last.last_boolean_values(index[comp], vrs)]
                elif typ == "Integer":
                    vals = last.last_integer_values(index[comp], vrs)
                else:
                    continue
                for (var, _), val in zip(items, vals, strict=True):
                    row[f"{comp}.{var}"] = float(val)
            rows.append(row)
        status = execution.status()
        if abs(status.current_time * 1e-9 - (times[-1] - times[0])) > 1e-9 * max(1, stop):
            raise EngineError(f"libcosim stopped at t = {status.current_time * 1e-9!r} s, "
                              f"expected {times[-1]!r} s")
        first: dict[str, float] = {}
        for comp, var in real_keys:
            # libcosimpy 0.0.6 drops the last filled sample when step 0 is among them:
            # ask for two, keep step 0
            _t, steps, vals = series.time_series_real_samples(index[comp], refs[(comp, var)],
                                                              0, 2)
            first[f"{comp}.{var}"] = float(vals[0]) if steps and steps[0] == 0 else math.nan
        wall = _time.perf_counter() - t_wall
        del execution, last, series
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    keys = list(rows[0])
    table = {key: np.array([first.get(key, math.nan)] + [r[key] for r in rows])
             for key in keys}
    # libcosim's last-value observer reports an input at t_k as the value the FMU used during
    # the step t_{k-1} -> t_k (measured: spring.hydrodynamic_force at t_k = F(t_{k-1})); no
    # step ends at t_0.
    applied = {}
    for var in ("drive_velocity", "motor_stop"):
        seen = table.pop(f"{_DRAINAGE}.{var}")
        seen[0] = math.nan
        applied[f"{_DRAINAGE}.{var}"] = seen
    return CosimResult(desc.system, "libcosim", desc.parameter_set, step, times, table,
                       applied, {c: _plain(v) for c, v in desc.parameters.items()},
                       {"start_time": float(times[0]), "wall_time": wall})


# --------------------------------------------------------------------------------------------
# fmpy
# --------------------------------------------------------------------------------------------

class _Param:
    def __init__(self, name: str, value: Any):
        self.name, self.value = name, value


class _ParamSet:
    def __init__(self, parameters: list[_Param]):
        self.parameters = parameters


def _fmpy_parameter_set(desc: SystemDescription) -> _ParamSet:
    from fmpy import read_model_description

    params = []
    with zipfile.ZipFile(desc.archive) as zf:
        for comp, values in desc.parameters.items():
            md = None
            for name, (typ, value, _unit) in values.items():
                if typ == "String":
                    if md is None:
                        with zf.open(desc.components[comp]) as fh:
                            import io

                            md = read_model_description(io.BytesIO(fh.read()), validate=False)
                    start = next((v.start for v in md.modelVariables if v.name == name), None)
                    if start == value:
                        continue  # the FMU's own start value: nothing to set
                    raise SystemInputError(f"engine fmpy cannot set the String parameter "
                                      f"{comp}.{name} = {value!r} (fmpy.ssp sets only Real, "
                                      "Integer and Boolean values; use --engine libcosim)")
                params.append(_Param(f"{comp}.{name}", value))
    return _ParamSet(params)


def _run_fmpy(desc: SystemDescription, step: float, stop: float) -> CosimResult:
    from fmpy.ssp.simulation import simulate_ssp

    default = read_system(desc.archive)
    if (default.components, default.connections) != (desc.components, desc.connections):
        raise SystemInputError(f"{desc.archive}: {desc.ssd_name} differs in structure from "
                          "SystemStructure.ssd, which is all fmpy reads")
    times = _grid(desc.start_time, stop, step)
    pset = _fmpy_parameter_set(desc)
    t_wall = _time.perf_counter()
    # fmpy loops `while time < stop_time` with an accumulated time: stop half a step early so
    # that rounding never adds a step
    rows = simulate_ssp(str(desc.archive), start_time=float(times[0]),
                        stop_time=float(times[-1]) - 0.5 * step, step_size=step,
                        parameter_set=pset)
    wall = _time.perf_counter() - t_wall
    n = times.size - 1
    if rows.shape[0] != n:
        raise EngineError(f"fmpy returned {rows.shape[0]} rows, expected {n}")
    if np.max(np.abs(rows["time"] - times[:-1])) > 1e-9 * max(1.0, stop):
        raise EngineError("fmpy's communication points drifted from t0 + k h")
    table = {}
    for comp, var, _typ in _outputs(desc):
        table[f"{comp}.{var}"] = np.asarray(rows[f"{comp}.{var}"], dtype=float)
    applied = {}
    for var in ("drive_velocity", "motor_stop"):
        # the input connector of row j holds the value set after step j, used in step j+1;
        # fmpy starts every input at 0.0 (false) in the first step
        seen = np.asarray(rows[f"{_DRAINAGE}.{var}"], dtype=float)
        applied[f"{_DRAINAGE}.{var}"] = np.concatenate(([0.0], seen[:-1]))
    return CosimResult(desc.system, "fmpy", desc.parameter_set, step, times[1:], table,
                       applied, {c: _plain(v) for c, v in desc.parameters.items()},
                       {"start_time": float(times[0]), "wall_time": wall})


# --------------------------------------------------------------------------------------------
# OMSimulator (optional; untested here: the package cannot be installed on this machine)
# --------------------------------------------------------------------------------------------

def _run_omsimulator(desc: SystemDescription, step: float, stop: float
                     ) -> CosimResult:  # pragma: no cover - needs OMSimulator
    try:
        from OMSimulator import OMSimulator
    except ImportError:
        raise EngineUnavailable("engine omsimulator needs the OMSimulator package") from None
    times = _grid(desc.start_time, stop, step)
    oms = OMSimulator()
    model, status = oms.importFile(str(desc.archive))
    if status:
        raise EngineError(f"OMSimulator could not import {desc.archive} (status {status})")
    root = f"{model}.{desc.system}"
    oms.setStartTime(model, float(times[0]))
    oms.setStopTime(model, float(times[-1]))
    oms.setFixedStepSize(root, step)
    oms.instantiate(model)
    for comp, values in desc.parameters.items():
        for name, (typ, value, _unit) in values.items():
            setter = {"Real": oms.setReal, "Integer": oms.setInteger,
                      "Boolean": oms.setBoolean, "String": oms.setString}[typ]
            setter(f"{root}.{comp}.{name}", value)
    oms.initialize(model)
    getters = {"Real": oms.getReal, "Integer": oms.getInteger, "Boolean": oms.getBoolean}
    keys = _outputs(desc) + [(_DRAINAGE, "drive_velocity", "Real"),
                             (_DRAINAGE, "motor_stop", "Boolean")]

    def read() -> dict[str, float]:
        out = {}
        for comp, var, typ in keys:
            value, _status = getters[typ](f"{root}.{comp}.{var}")
            out[f"{comp}.{var}"] = float(value)
        return out

    t_wall = _time.perf_counter()
    rows = [read()]
    for t in times[1:]:
        oms.stepUntil(model, float(t))
        rows.append(read())
    wall = _time.perf_counter() - t_wall
    oms.terminate(model)
    oms.delete(model)
    table = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    applied = {}
    for var in ("drive_velocity", "motor_stop"):
        # an input read at t_k holds the value used during the step ending at t_k
        seen = table.pop(f"{_DRAINAGE}.{var}")
        seen[0] = math.nan
        applied[f"{_DRAINAGE}.{var}"] = seen
    return CosimResult(desc.system, "omsimulator", desc.parameter_set, step, times, table,
                       applied, {c: _plain(v) for c, v in desc.parameters.items()},
                       {"start_time": float(times[0]), "wall_time": wall})


_RUNNERS = {"libcosim": _run_libcosim, "fmpy": _run_fmpy, "omsimulator": _run_omsimulator}


# --------------------------------------------------------------------------------------------
# Entry points
# --------------------------------------------------------------------------------------------

def describe_run(archive: str | os.PathLike, parameter_set: str | None,
                 stop_time: float | None) -> tuple[SystemDescription, float]:
    """The chosen variant of ``archive`` and the stop time (given or its DefaultExperiment)."""
    desc = read_system(archive, parameter_set)
    stop = desc.stop_time if stop_time is None else float(stop_time)
    if stop is None:
        raise SystemInputError(f"{archive}: {desc.ssd_name} has no DefaultExperiment stopTime; "
                               "pass a stop time")
    if not stop > desc.start_time:
        raise SystemInputError(f"stop time {stop!r} s must be after the start time "
                               f"{desc.start_time!r} s")
    return desc, stop


def run_in_process(archive: str | os.PathLike, engine: str, step: float,
                   parameter_set: str | None = None, stop_time: float | None = None,
                   tolerance: float | None = None) -> CosimResult:
    """Run in this process (see :func:`run_system`; the process may abort at exit).
    ``tolerance`` is for the package's adaptive master only (none of these engines has one)."""
    if tolerance is not None:
        raise SystemInputError(f"engine {engine} has no coupling tolerance")
    if engine in MASTER_ENGINES:
        raise SystemInputError(f"engine {engine!r} is a master of this package: run it with "
                               "drainage_model.cosim.ssp_master.run_master_system")
    if engine not in _RUNNERS:
        raise SystemInputError(f"unknown engine {engine!r} (choose from {', '.join(ENGINES)})")
    import importlib.util

    if importlib.util.find_spec(_ENGINE_MODULES[engine]) is None:
        hint = {"libcosim": "pip install 'drainage-model[cosim]'",
                "fmpy": "pip install fmpy",
                "omsimulator": "pip install OMSimulator"}[engine]
        raise EngineUnavailable(f"engine {engine} needs the Python package "
                                f"{_ENGINE_MODULES[engine]!r}: {hint}")
    desc, stop = describe_run(archive, parameter_set, stop_time)
    result = _RUNNERS[engine](desc, float(step), stop)
    result.stats = {"system": desc.system, "parameter_set": desc.parameter_set,
                    "engine": engine, "step_size": float(step), **result.stats}
    return result


def run_system(archive: str | os.PathLike, engine: str = "libcosim", step: float = 0.1,
               parameter_set: str | None = None, stop_time: float | None = None, *,
               isolate: bool = True, timeout: float | None = None,
               tolerance: float | None = None,
               child_module: str = "drainage_model.cosim.ssp_run") -> CosimResult:
    """Run the system in ``archive`` on ``engine`` with communication step ``step`` (s), the
    variant ``parameter_set`` (default: ``SystemStructure.ssd``) to ``stop_time`` (default: its
    DefaultExperiment). ``isolate``: in a child process (default), ``python -m child_module``
    (whose ``__main__`` calls :func:`child_main` with its own in-process runner; the
    package's masters use this, :mod:`drainage_model.cosim.ssp_master`). Raises
    ``EngineError``."""
    if not isolate:
        return run_in_process(archive, engine, step, parameter_set, stop_time, tolerance)
    with tempfile.TemporaryDirectory(prefix="drainage-cosim-") as tmp:
        out = Path(tmp) / "result.npz"
        spec = {"archive": str(archive), "engine": engine, "step": float(step),
                "parameter_set": parameter_set, "stop_time": stop_time, "output": str(out),
                "tolerance": tolerance}
        env = dict(os.environ)
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            env.setdefault(var, "1")
        proc = subprocess.run([sys.executable, "-m", child_module,
        json.dumps(spec)],
                              capture_output=True, text=True, env=env, timeout=timeout)
        if proc.returncode == 0 and out.is_file():
            result = CosimResult.load(out)
            result.log = proc.stdout + proc.stderr
            return result
        # libcosim logs (the FMUs' messages included) to stdout, Python to stderr
        log = [ln for ln in proc.stdout.splitlines() if ln.strip()]
        lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
        message = next((ln[len("ssp_run: error: "):] for ln in lines
                        if ln.startswith("ssp_run: error: ")), None)
        if message is None:
            message = (f"engine {engine} crashed (exit code {proc.returncode})"
                       + (f": {lines[-1]}" if lines else ""))
        cls = {2: SystemInputError, 3: EngineUnavailable}.get(proc.returncode, EngineError)
        fmu_errors = [_LOGGED.sub("", ln) for ln in log + lines if "[error]" in ln]
        if fmu_errors:
            message += f" (first error logged: {fmu_errors[0].strip()})"
        raise cls(message + "\n" + "\n".join((log + lines)[-40:]))


def child_main(argv: Sequence[str], runner=run_in_process) -> int:
    """Entry point of the child process of :func:`run_system`: run ``runner`` (signature of
    :func:`run_in_process`) on the JSON spec ``argv[0]``, save the result, ``os._exit``."""
    spec = json.loads(argv[0])
    try:
        result = runner(spec["archive"], spec["engine"], spec["step"], spec["parameter_set"],
                        spec["stop_time"], spec.get("tolerance"))
        result.save(spec["output"])
        status = 0
    except EngineUnavailable as exc:
        print(f"ssp_run: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        status = 3
    except SystemInputError as exc:
        print(f"ssp_run: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        status = 2
    except EngineError as exc:
        print(f"ssp_run: error: {str(exc).splitlines()[0]}", file=sys.stderr)
        status = 1
    except Exception as exc:  # report, never hang
        import traceback

        traceback.print_exc()
        print(f"ssp_run: error: {type(exc).__name__}: {' '.join(str(exc).split())}",
              file=sys.stderr)
        status = 1
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(status)  # never run pythonfmu's exit-time teardown (PythonFMU issue #228)


if __name__ == "__main__":
    child_main(sys.argv[1:])
