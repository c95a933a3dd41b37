"""The masters' unit adapter for FMI 3.0 co-simulation FMUs, over :class:`fmpy.fmi3.FMU3Slave`.

It offers the unit protocol of the FMI 2.0 adapter (``setup``, ``get``/``set`` by name,
``exit_initialization``, ``do_step``, FMU state, ``kind``, ``close``), so that
:class:`~drainage_model.cosim.fmi_master.JacobiMaster` and
:class:`~drainage_model.cosim.event_master.AdaptiveMaster` couple FMI 2.0 and FMI 3.0 FMUs alike.

FMI 3.0 differences handled here:

- no ``fmi3SetupExperiment``: the start time goes to ``fmi3EnterInitializationMode``, which is
  entered at the first value access after ``setup``, so that structural parameters (e.g.
  ``profile_points``), settable only before initialisation, can be given with the others;
- ``kind`` maps the FMI 3.0 types onto the FMI 2.0 names the masters test ("Float64" and
  "Float32" -> "Real", the integer types -> "Integer");
- array variables are not outputs for the scalar connections (they are left out of
  ``outputs``); ``get`` of an array by name returns its values as a numpy array;
- ``fmi3DoStep``'s ``terminateSimulation`` flag is an error naming the component and the time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from fmpy.fmi1 import FMICallException

from .fmu_unit import FmuUnitBase

__all__ = ["Fmi3Instance", "SimulationTerminated"]

_INTEGERS = ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")


class SimulationTerminated(FMICallException):
    """``fmi3DoStep`` returned OK with ``terminateSimulation`` set: the masters report it as a
    failed call (component, time and log), as they report an error status."""

    def __init__(self, function: str):
        Exception.__init__(self, f"{function} asked to terminate the simulation")
        self.function, self.status = function, 0


class Fmi3Instance(FmuUnitBase):
    """An instantiated FMI 3.0 co-simulation FMU with value references by name and a log."""

    #: prefix of the FMI function names in the masters' error messages
    api = "fmi3"

    def __init__(self, component: Any, debug_logging: bool):
        """Extract and instantiate ``component.fmu`` (a :class:`Component` of the masters)."""
        from fmpy import extract, read_model_description
        from fmpy.fmi3 import FMU3Slave

        self.name = component.name
        self.messages: list[str] = []
        self.error_logged = False
        self.step_flags: tuple[bool, bool, bool, float] | None = None
        self.unzipdir = extract(str(component.fmu))
        md = read_model_description(self.unzipdir)
        self.variables = {v.name: v for v in md.modelVariables}
        self.outputs = [v.name for v in md.modelVariables
                        if v.causality == "output" and not v.dimensions]
        # an output without ``dependencies`` may depend on every input (FMI 3.0 ModelStructure)
        inputs = tuple(v.name for v in md.modelVariables if v.causality == "input")
        self.dependencies = {u.variable.name: (inputs if u.dependencies is None else
                                               tuple(d.name for d in u.dependencies))
                             for u in md.outputs}
        self._start_time: float | None = None
        self._in_initialization = False

        def logger(env, status, category, message):
            self.messages.append(message.decode("utf-8", "replace") if message else "")
            if status >= 3:  # fmi3Error, fmi3Fatal
                self.error_logged = True

        self._logger = logger  # fmpy keeps the ctypes wrapper; keep the function too
        self.fmu = FMU3Slave(guid=md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName=component.name)
        self.instantiated = False
        self.fmu.instantiate(loggingOn=debug_logging, logMessage=logger)
        self.instantiated = True

    def kind(self, name: str) -> str:
        """FMI type of ``name`` in the FMI 2.0 names ("Real", "Integer", "Boolean", ...)."""
        typ = self.var(name).type
        if typ in ("Float64", "Float32"):
            return "Real"
        return "Integer" if typ in _INTEGERS else typ

    # -- values ---------------------------------------------------------------------------------

    def _size(self, var) -> int:
        """Number of values of ``var`` (1 for a scalar; the product of its dimensions)."""
        n = 1
        for dim in var.dimensions or ():
            if dim.variable is not None:
                (size,) = self._getter(dim.variable.type)([dim.variable.valueReference])
                n *= int(size)
            else:
                n *= int(dim.start)
        return n

    def _getter(self, typ: str):
        return getattr(self.fmu, f"get{typ}")

    def get(self, names: Sequence[str]) -> list[Any]:
        """Values of ``names``: scalars batched per type, an array as a numpy array."""
        self._enter_initialization()
        out: list[Any] = [None] * len(names)
        by_type: dict[str, list[int]] = {}
        for i, n in enumerate(names):
            var = self.var(n)
            if var.dimensions:
                out[i] = np.array(self._getter(var.type)([var.valueReference],
                                                         nValues=self._size(var)))
            else:
                by_type.setdefault(var.type, []).append(i)
        for typ, idx in by_type.items():
            vals = self._getter(typ)([self.variables[names[i]].valueReference for i in idx])
            for i, v in zip(idx, vals, strict=True):
                out[i] = self._python(typ, v)
        return out

    @staticmethod
    def _python(typ: str, v: Any) -> Any:
        if typ == "Boolean":
            return bool(v)
        if typ == "String":
            return v.decode("utf-8") if isinstance(v, bytes) else v
        return v

    def set(self, values: Mapping[str, Any]) -> None:
        """Set scalars by name; structural parameters go first, before initialisation mode."""
        structural = {n: v for n, v in values.items()
                      if self.var(n).causality == "structuralParameter"}
        if structural:
            if self._start_time is None or self._in_initialization:
                raise ValueError(f"{self.name}: structural parameters {sorted(structural)} "
                                 "can only be set before initialisation mode")
            self._set(structural)
        self._enter_initialization()
        self._set({n: v for n, v in values.items() if n not in structural})

    def _set(self, values: Mapping[str, Any]) -> None:
        by_type: dict[str, tuple[list[int], list[Any]]] = {}
        for n, v in values.items():
            var = self.var(n)
            vrs, vals = by_type.setdefault(var.type, ([], []))
            vrs.append(var.valueReference)
            vals.append(v)
        for typ, (vrs, vals) in by_type.items():
            if typ in ("Float64", "Float32"):
                vals = [float(v) for v in vals]
            elif typ in _INTEGERS:
                vals = [int(v) for v in vals]
            elif typ == "Boolean":
                vals = [bool(v) for v in vals]
            else:
                vals = [str(v) for v in vals]
            getattr(self.fmu, f"set{typ}")(vrs, vals)

    # -- the unit protocol the masters use --------------------------------------------------------

    def setup(self, start_time: float) -> None:
        """Remember the start time; fmi3EnterInitializationMode follows at the first access."""
        if not math.isfinite(start_time):
            raise ValueError(f"{self.name}: start_time = {start_time!r} s must be finite")
        self._start_time = float(start_time)

    def _enter_initialization(self) -> None:
        if self._start_time is not None and not self._in_initialization:
            self._in_initialization = True
            self.fmu.enterInitializationMode(startTime=self._start_time)

    def exit_initialization(self) -> None:
        self._enter_initialization()
        self.fmu.exitInitializationMode()

    def do_step(self, t: float, h: float) -> None:
        """fmi3DoStep; a request to terminate the simulation is an error."""
        self.step_flags = self.fmu.doStep(t, h)
        if self.step_flags[1]:
            raise SimulationTerminated("fmi3DoStep")
