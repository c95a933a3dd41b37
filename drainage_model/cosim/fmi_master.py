"""A small fixed-step Jacobi co-simulation master over :class:`fmpy.fmi2.FMU2Slave` and
:class:`fmpy.fmi3.FMU3Slave`.

Used by the FMU tests and benchmarks to couple DriveMotor -> SoftContactDrainage ->
CantileverSpring -> DriveMotor; it works for any FMI 2.0 or FMI 3.0 co-simulation FMUs (mixed
freely, each driven by the adapter its model description's ``fmiVersion`` selects, see
:func:`open_instance`) whose connections join outputs to inputs of the same type. The protocol
below names the FMI 2.0 calls; an FMI 3.0 unit has no ``SetupExperiment`` (the start time goes
to ``fmi3EnterInitializationMode``, see :mod:`drainage_model.cosim.fmi3_instance`).

Protocol (communication points ``t_k = t_0 + k h`` computed as products, never by
accumulation; ``N = round((t_end - t_0) / h)``)::

    instantiate, fmi2SetupExperiment(t_0), fmi2EnterInitializationMode   (every component)
    set the parameters given for each component
    repeat (number of components) times:            # settle the initial values of the inputs
        u_dst := y_src  for every connection whose source value is available (finite)
    fmi2ExitInitializationMode                                          (every component)
    for k = 0 .. N-1:
        y   := outputs of every component at t_k     (recorded as the row of t_k)
        u_dst := y_src for every connection           (Jacobi: all inputs from the same y)
        fmi2DoStep(t_k, t_{k+1} - t_k)               (every component)
    y   := outputs at t_N                             (recorded)

Inputs are held constant over a step (zero-order hold) and every input sees the outputs of
the previous communication point, so each FMU in a feedback loop adds up to one step of lag:
the coupling error is O(h) (first order). Outputs with direct feedthrough are not iterated
(no Gauss-Seidel, no algebraic-loop solution): keep stiff algebraic couplings inside one FMU.

An FMI call that returns an error status (fmpy raises ``FMICallException``; our pythonfmu FMUs
answer a bad parameter, a non-finite input or a failed step with ``fmi2Fatal``, and an invalid
``doStep`` call with ``fmi2Discard``, see drainage_model/cosim/fmi_support.py) raises
:class:`MasterError` naming the component, the call and the time, with the messages the FMU
logged.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .fmu_unit import FmuUnitBase

__all__ = ["Component", "CouplingMaster", "JacobiMaster", "MasterError",
           "communication_points"]


class MasterError(RuntimeError):
    """An FMI call failed; ``messages`` holds what the component logged."""

    def __init__(self, message: str, messages: Sequence[str] = ()):
        self.messages = list(messages)
        text = message
        if self.messages:
            text += "\nFMU log:\n  " + "\n  ".join(m.splitlines()[0] for m in self.messages)
        super().__init__(text)


@dataclass
class Component:
    """One FMU instance: ``name`` (instance name used in connections), ``fmu`` (path of the
    ``.fmu``, or a callable ``factory(name)`` returning an in-process unit with the methods of
    :class:`_Instance`, e.g. a model written in Python) and start values of its parameters
    (``{"numerics.radial_nodes": 80, ...}``)."""

    name: str
    fmu: str | Path | Callable[[str], Any]
    parameters: Mapping[str, Any] = field(default_factory=dict)


def communication_points(t0: float, t_end: float, h: float) -> np.ndarray:
    """``t_0 + k h`` for ``k = 0..N``, ``N = round((t_end - t_0)/h)``, last point = ``t_end``."""
    n = int(round((t_end - t0) / h))
    if n < 1 or abs(t0 + n * h - t_end) > 1e-9 * max(1.0, abs(t_end)):
        raise ValueError(f"(t_end - t0) / h = {(t_end - t0) / h!r} must be a positive integer")
    t = t0 + h * np.arange(n + 1, dtype=float)
    t[-1] = t_end
    return t


def open_instance(component: Component, debug_logging: bool) -> Any:
    """The unit adapter for ``component.fmu`` chosen by its model description's fmiVersion:
    :class:`_Instance` (FMI 2.0) or :class:`~drainage_model.cosim.fmi3_instance.Fmi3Instance`."""
    from fmpy import read_model_description

    version = read_model_description(str(component.fmu)).fmiVersion
    if version.startswith("3."):
        from .fmi3_instance import Fmi3Instance

        return Fmi3Instance(component, debug_logging)
    if version.startswith("2."):
        return _Instance(component, debug_logging)
    raise ValueError(f"{component.name}: fmiVersion {version!r} of {component.fmu} is not "
                     "supported (valid: 2.0, 3.0)")


class _Instance(FmuUnitBase):
    """An instantiated FMU with value references by name and a message log."""

    def __init__(self, component: Component, debug_logging: bool):
        from fmpy import calloc, extract, free, read_model_description
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        self.name = component.name
        self.api = "fmi2"
        self.messages: list[str] = []
        self.unzipdir = extract(str(component.fmu))
        md = read_model_description(self.unzipdir)
        self.variables = {v.name: v for v in md.modelVariables}
        self.outputs = [v.name for v in md.modelVariables if v.causality == "output"]
        #: output -> the inputs it depends on directly (ModelStructure/Outputs dependencies)
        self.dependencies = {u.variable.name: tuple(d.name for d in (u.dependencies or ()))
                             for u in md.outputs}

        self.error_logged = False

        def logger(env, instance, status, category, message):
            self.messages.append(message.decode("utf-8", "replace") if message else "")
            if status >= 3:  # fmi2Error, fmi2Fatal
                self.error_logged = True

        # keep references: the FMU calls back into these for its whole life
        self._logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        try:
            from ctypes import byref

            from fmpy.logging import addLoggerProxy

            addLoggerProxy(byref(self._callbacks))
        except Exception:  # pragma: no cover - the proxy only formats printf arguments
            pass
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=component.name)
        self.instantiated = False
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=debug_logging)
        self.instantiated = True
        if debug_logging:
            self.fmu.setDebugLogging(True, [])

    def get(self, names: Sequence[str]) -> list[Any]:
        """Values of ``names`` (one call per type)."""
        out: list[Any] = [None] * len(names)
        by_type: dict[str, list[int]] = {}
        for i, n in enumerate(names):
            by_type.setdefault(self.var(n).type, []).append(i)
        for typ, idx in by_type.items():
            vrs = [self.variables[names[i]].valueReference for i in idx]
            if typ == "Real":
                vals = self.fmu.getReal(vrs)
            elif typ == "Integer" or typ == "Enumeration":
                vals = self.fmu.getInteger(vrs)
            elif typ == "Boolean":
                vals = [bool(v) for v in self.fmu.getBoolean(vrs)]
            else:
                vals = [v.decode("utf-8") for v in self.fmu.getString(vrs)]
            for i, v in zip(idx, vals, strict=True):
                out[i] = v
        return out

    def set(self, values: Mapping[str, Any]) -> None:
        by_type: dict[str, tuple[list[int], list[Any]]] = {}
        for n, v in values.items():
            var = self.var(n)
            vrs, vals = by_type.setdefault(var.type, ([], []))
            vrs.append(var.valueReference)
            vals.append(v)
        for typ, (vrs, vals) in by_type.items():
            if typ == "Real":
                self.fmu.setReal(vrs, [float(v) for v in vals])
            elif typ == "Integer" or typ == "Enumeration":
                self.fmu.setInteger(vrs, [int(v) for v in vals])
            elif typ == "Boolean":
                self.fmu.setBoolean(vrs, [bool(v) for v in vals])
            else:
                self.fmu.setString(vrs, [str(v) for v in vals])

    # -- the unit protocol the masters use (an in-process unit offers the same) ------------

    def setup(self, start_time: float) -> None:
        """fmi2SetupExperiment(start_time) and fmi2EnterInitializationMode."""
        self.fmu.setupExperiment(None, start_time, None)
        self.fmu.enterInitializationMode()

    def exit_initialization(self) -> None:
        self.fmu.exitInitializationMode()

    def do_step(self, t: float, h: float) -> None:
        self.fmu.doStep(t, h)

    def kind(self, name: str) -> str:
        """FMI type of variable ``name`` ("Real", "Integer", "Boolean", ...)."""
        return self.var(name).type


class CouplingMaster:
    """What every master here shares: instances, initialisation (inputs settled from the
    start outputs), the exchange along the connections and the recording of rows.

    ``connections``: ``("motor.drive_velocity", "drainage.drive_velocity")`` pairs, source
    ``instance.output`` -> destination ``instance.input`` (the first dot splits the instance
    name from the variable name, so variable names may contain dots).

    Use as a context manager (or call :meth:`close`) so that the instances are freed.
    """

    def __init__(self, components: Iterable[Component],
                 connections: Iterable[tuple[str, str]], *, debug_logging: bool = True):
        self.components = list(components)
        self.debug_logging = debug_logging
        self._instances: dict[str, Any] = {}
        self.connections: list[tuple[str, str, str, str]] = []
        for src, dst in connections:
            s_inst, s_var = src.split(".", 1)
            d_inst, d_var = dst.split(".", 1)
            self.connections.append((s_inst, s_var, d_inst, d_var))
        self.time = math.nan

    # -- lifecycle --------------------------------------------------------------------------

    def __enter__(self) -> JacobiMaster:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        for inst in self._instances.values():
            inst.close()
        self._instances.clear()

    def instance(self, name: str) -> Any:
        return self._instances[name]

    def _call(self, inst: _Instance, what: str, func, *args):
        from fmpy.fmi1 import FMICallException

        if what.startswith("fmi2"):  # name the function of the unit's FMI version
            what = getattr(inst, "api", "fmi2") + what[4:]
        try:
            return func(*args)
        except FMICallException as exc:
            raise MasterError(f"{inst.name}: {what} at t = {self.time!r} s failed: {exc}",
                              inst.messages) from None

    def initialize(self, start_time: float = 0.0) -> None:
        """Instantiate, set parameters, settle the inputs, exit initialisation mode."""
        self.time = float(start_time)
        for comp in self.components:
            if comp.name in self._instances:
                raise ValueError(f"duplicate component name {comp.name!r}")
            self._instances[comp.name] = (comp.fmu(comp.name) if callable(comp.fmu)
                                          else open_instance(comp, self.debug_logging))
        for comp in self.components:
            inst = self._instances[comp.name]
            self._call(inst, "fmi2SetupExperiment/EnterInitializationMode", inst.setup,
                       self.time)
            if comp.parameters:
                self._call(inst, "setting parameters", inst.set, dict(comp.parameters))
        for _ in range(len(self.components)):
            self._exchange(initial=True)
        for comp in self.components:
            inst = self._instances[comp.name]
            self._call(inst, "fmi2ExitInitializationMode", inst.exit_initialization)
            if inst.error_logged:
                # pythonfmu cannot return an error status here; the FMU logs the error and
                # refuses every doStep: report it now rather than one call later
                raise MasterError(f"{inst.name}: fmi2ExitInitializationMode reported an error",
                                  inst.messages)

    def _exchange(self, initial: bool = False) -> None:
        """Jacobi exchange: read every connected source first, then set every destination."""
        values: list[tuple[str, str, Any]] = []
        for s_inst, s_var, d_inst, d_var in self.connections:
            src = self._instances[s_inst]
            (value,) = self._call(src, f"get {s_var}", src.get, [s_var])
            if initial and isinstance(value, float) and not math.isfinite(value):
                continue  # not available before initialisation: keep the start value
            values.append((d_inst, d_var, value))
        per_dest: dict[str, dict[str, Any]] = {}
        for d_inst, d_var, value in values:
            per_dest.setdefault(d_inst, {})[d_var] = value
        for d_inst, vals in per_dest.items():
            dst = self._instances[d_inst]
            self._call(dst, "set inputs", dst.set, vals)

    def _record(self, names: Sequence[tuple[str, str]]) -> list[Any]:
        by_inst: dict[str, list[int]] = {}
        for i, (inst, _var) in enumerate(names):
            by_inst.setdefault(inst, []).append(i)
        row: list[Any] = [None] * len(names)
        for inst_name, idx in by_inst.items():
            inst = self._instances[inst_name]
            vals = self._call(inst, "get outputs", inst.get, [names[i][1] for i in idx])
            for i, v in zip(idx, vals, strict=True):
                row[i] = v
        return row

    def _record_names(self, record: Sequence[str] | None) -> list[str]:
        if record is None:
            record = [f"{c.name}.{o}" for c in self.components
                      for o in self._instances[c.name].outputs]
        return list(record)


class JacobiMaster(CouplingMaster):
    """Fixed-step Jacobi master (see module docstring for the exact protocol)."""

    def run(self, stop_time: float, step_size: float, record: Sequence[str] | None = None,
            start_time: float = 0.0) -> dict[str, np.ndarray]:
        """Initialise (if needed) and run to ``stop_time`` with the fixed communication step
        ``step_size``; returns ``{"time": t, "instance.variable": values, ...}`` at every
        communication point (``record`` defaults to every output of every component)."""
        if not self._instances:
            self.initialize(start_time)
        times = communication_points(self.time, float(stop_time), float(step_size))
        record = self._record_names(record)
        names = [tuple(r.split(".", 1)) for r in record]
        rows = [self._record(names)]
        for k in range(times.size - 1):
            self.time = float(times[k])
            self._exchange()
            h = float(times[k + 1] - times[k])
            for comp in self.components:
                inst = self._instances[comp.name]
                self._call(inst, "fmi2DoStep", inst.do_step, self.time, h)
            self.time = float(times[k + 1])
            rows.append(self._record(names))
        result = {"time": times}
        for j, key in enumerate(record):
            result[key] = np.array([row[j] for row in rows])
        return result
