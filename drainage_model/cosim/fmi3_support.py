"""FMI 3.0 adapter of the drainage-model FMU cores (pythonfmu3 0.3.4).

:class:`GuardedSlave3` offers the interface API of the FMI 2.0 :class:`GuardedSlave`
(``add_parameter``, ``add_input``, ``add_output``, ``param``, ``input``, ``warn``,
``fail``/``refuse``) on :class:`pythonfmu3.Fmi3Slave`, so the model cores of
:mod:`drainage_model.cosim.fmu_models` run unchanged, plus ``add_array_output`` (Float64
arrays whose length is a structural parameter). FMU state: :class:`SlaveStateMixin` (whole
state as a versioned ``.npz``, no pickle, crafted state refused).

Error contract (measured with pythonfmu3 0.3.4 and fmpy 0.3.32, see ``docs/cosim/fmi3.md``):
an invalid parameter or a failed step is logged with status error, printed to stderr and
raised into pythonfmu3, which returns an error status from the FMI call (fmpy raises
``FMICallException``). Other callbacks catch their exceptions, log them and put the instance
into the sticky failed state (Float64 outputs read NaN, the next step is refused).
"""

from __future__ import annotations

import math
import traceback
from collections.abc import Callable, Iterable
from typing import Any

from pythonfmu3 import (
    Boolean,
    Float64,
    Fmi3Causality,
    Fmi3Initial,
    Fmi3Slave,
    Fmi3Variability,
    Int64,
    String,
    UInt64,
)
from pythonfmu3.enums import Fmi3Status
from pythonfmu3.fmi3slave import Fmi3StepResult
from pythonfmu3.unit import Unit
from pythonfmu3.variables import Dimension

from .fmu_parameters import UNIT_DEFINITIONS, GuardedValuesMixin
from .fmu_process import (
    _donate_references,
    _print_error,
    drop_repeated_resources_path,
    forget_slave_script,
)
from .fmu_state import SlaveStateMixin

__all__ = ["FmuFatalError3", "GuardedSlave3"]

_TYPES = {"Real": float, "Integer": int, "Boolean": bool, "String": str, "UInt64": int}


class FmuFatalError3(RuntimeError):
    """Raised into pythonfmu3 on purpose so that the FMI call returns an error status."""


class _Bounded:
    """``min``/``max`` attributes for pythonfmu3 variables (its classes have none)."""

    def __init__(self, *args: Any, min: float | None = None, max: float | None = None,
                 **kwargs: Any):
        super().__init__(*args, **kwargs)
        self.min, self.max = min, max

    def to_xml(self):
        node = super().to_xml()
        fmt = (lambda v: repr(float(v))) if isinstance(self, Float64) else (lambda v: str(int(v)))
        if self.min is not None:
            node.set("min", fmt(self.min))
        if self.max is not None:
            node.set("max", fmt(self.max))
        return node


class BoundedFloat64(_Bounded, Float64):
    """pythonfmu3 ``Float64`` with ``min``/``max``."""


class BoundedInt64(_Bounded, Int64):
    """pythonfmu3 ``Int64`` with ``min``/``max`` (FMI 2.0 ``Integer`` parameters)."""


class BoundedUInt64(_Bounded, UInt64):
    """pythonfmu3 ``UInt64`` with ``min``/``max`` (structural parameters)."""


class GuardedSlave3(GuardedValuesMixin, SlaveStateMixin, Fmi3Slave):
    """Abstract FMI 3.0 base of the drainage-model FMUs (see the module docstring)."""

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        forget_slave_script(self.resources)
        drop_repeated_resources_path(self.resources)
        for attr in ("author", "description", "license"):  # pythonfmu3 resets them
            value = getattr(type(self), attr, None)
            if isinstance(value, str):
                setattr(self, attr, value)
        self._reset_slave_values()
        self._units: set[str] = {"s"}
        # FMI 3.0 wants exactly one independent variable
        me = self._weak()  # pythonfmu3's default setter would hold the instance itself
        self.register_variable(Float64("time", causality=Fmi3Causality.independent,
                                       variability=Fmi3Variability.continuous, unit="s",
                                       description="simulation time",
                                       getter=lambda: me.time,
                                       setter=lambda value: setattr(me, "time", value)),
                               nested=False)

    # -- interface declaration (same signatures as the FMI 2.0 SlaveInterfaceMixin) ----------

    def add_parameter(self, name: str, kind: str, start: Any, description: str, *,
                      unit: str | None = None, min: float | None = None,
                      max: float | None = None, structural: bool = False) -> None:
        """A ``fixed`` parameter (``structural``: a ``structuralParameter``, UInt64)."""
        kind = "UInt64" if structural else kind
        self._params[name] = _TYPES[kind](start)
        self._kinds[name] = kind
        causality = (Fmi3Causality.structuralParameter if structural
                     else Fmi3Causality.parameter)
        me = self._weak()
        self._register(name, kind, description, unit, min, max, causality=causality,
                       variability=Fmi3Variability.fixed, initial=Fmi3Initial.exact,
                       getter=lambda: me._params[name],
                       setter=lambda value: me._set_parameter(name, value))

    def add_input(self, name: str, kind: str, start: Any, description: str, *,
                  unit: str | None = None) -> None:
        """A continuous (Float64) or discrete (Boolean/Int64) input; NaN/inf are refused."""
        self._inputs[name] = _TYPES[kind](start)
        self._kinds[name] = kind
        variability = (Fmi3Variability.continuous if kind == "Real"
                       else Fmi3Variability.discrete)
        me = self._weak()
        self._register(name, kind, description, unit, None, None,
                       causality=Fmi3Causality.input, variability=variability,
                       getter=lambda: me._inputs[name],
                       setter=lambda value: me._set_input(name, value))

    def add_output(self, name: str, kind: str, getter: Callable[[], Any], description: str, *,
                   unit: str | None = None, depends_on: Iterable[str] = ()) -> None:
        """An output computed by ``getter`` (Float64 outputs read NaN once failed);
        ``depends_on``: the inputs it depends on directly (none: no direct feedthrough)."""
        getter = self._weak_getter(getter)
        self._kinds[name] = kind
        self._outputs.append(name)
        self._dependencies[name] = tuple(depends_on)
        variability = (Fmi3Variability.continuous if kind == "Real"
                       else Fmi3Variability.discrete)
        me = self._weak()
        if kind == "Real":
            def read() -> Any:
                return math.nan if me.failure is not None else getter()
        else:
            read = getter
        self._register(name, kind, description, unit, None, None,
                       causality=Fmi3Causality.output, variability=variability,
                       initial=Fmi3Initial.calculated, getter=read, setter=None)

    def add_array_output(self, name: str, size_parameter: str,
                         getter: Callable[[], list[float]], description: str, *,
                         unit: str) -> None:
        """A Float64 array output whose length is the structural parameter ``size_parameter``
        (NaN everywhere once failed)."""
        getter = self._weak_getter(getter)
        size_vr = next(v.value_reference for v in self.vars.values()
                       if v.name == size_parameter)
        self._kinds[name] = "Real"
        self._outputs.append(name)

        me = self._weak()

        def read() -> list[float]:
            if me.failure is not None:
                return [math.nan] * int(me._params[size_parameter])
            return [float(v) for v in getter()]

        self._units.add(unit)
        var = Float64(name, causality=Fmi3Causality.output,
                      variability=Fmi3Variability.continuous, initial=Fmi3Initial.calculated,
                      description=description, unit=unit, getter=read,
                      dimensions=[Dimension(valueReference=str(size_vr))])
        self.register_variable(var, nested=False)

    def _register(self, name, kind, description, unit, min, max, **attrs) -> None:
        if kind == "Real":
            unit = unit or "1"
            if unit not in UNIT_DEFINITIONS:
                raise ValueError(f"unit {unit!r} of {name!r} is not in UNIT_DEFINITIONS")
            self._units.add(unit)
            var = BoundedFloat64(name, unit=unit, min=min, max=max, description=description,
                                 **attrs)
        elif kind == "Integer":
            var = BoundedInt64(name, min=min, max=max, description=description, **attrs)
        elif kind == "UInt64":
            var = BoundedUInt64(name, min=min, max=max, description=description, **attrs)
        elif kind == "Boolean":
            var = Boolean(name, description=description, **attrs)
        elif kind == "String":
            var = String(name, description=description, **attrs)
        else:
            raise ValueError(f"unknown kind {kind!r}")
        self.register_variable(var, nested=False)

    def to_xml(self, model_options: dict[str, str] = dict()):  # noqa: B006 (upstream)
        self.register_units([Unit(u, **UNIT_DEFINITIONS[u]) for u in UNIT_DEFINITIONS
                             if u in self._units])
        root = super().to_xml(model_options)
        # declare the direct feedthrough of the scalar outputs (absent = depends on every input)
        vr = {v.name: v.value_reference for v in self.vars.values()}
        by_vr = {str(vr[name]): deps for name, deps in self._dependencies.items()}
        for node in root.find("ModelStructure").iter("Output"):
            deps = by_vr.get(node.get("valueReference"))
            if deps is not None:
                node.set("dependencies", " ".join(str(vr[d]) for d in deps))
        return root

    # -- values with guards -------------------------------------------------------------------

    def _coerce(self, name: str, value: Any) -> Any:
        return _TYPES[self._kinds[name]](value)

    # -- errors and log -----------------------------------------------------------------------

    def warn(self, message: str) -> None:
        """Log ``message`` with status warning."""
        self.log(message, Fmi3Status.warning)

    def refuse(self, message: str) -> bool:
        """Log ``message`` with status error without changing the instance; returns False."""
        self.last_error = message
        self.log(message, Fmi3Status.error)
        return False

    def fail(self, message: str, details: str = "") -> None:
        """Log ``message`` (+ ``details``) with status error and enter the failed state."""
        self.last_error = message
        if self.failure is None:
            self.failure = message
            self._failure_recoverable = self.initialized
        self.log(message + ("\n" + details if details else ""), Fmi3Status.error)

    def _raise_fatal(self, message: str) -> None:
        """Print ``message`` to stderr and raise it into pythonfmu3 (error status)."""
        self.last_error = message
        if self.failure is None:
            self.failure = message
        self._failure_recoverable = False
        first = str(message).splitlines()[0]
        _print_error(f"[ERROR] {type(self).__name__} instance {self.instance_name!r}: {first}")
        # pythonfmu3's error path drops references it still uses (as pythonfmu 0.7.0 does)
        _donate_references((self, self.log_queue, type(self)))
        raise FmuFatalError3(message)

    # -- FMI callbacks ------------------------------------------------------------------------

    def setup_experiment(self, start_time: float) -> None:
        self._guard("fmi3EnterInitializationMode (start time)",
                    lambda: self._start_at(start_time))

    def enter_initialization_mode(self, *args: Any) -> None:
        return None

    def exit_initialization_mode(self) -> None:
        if not self._guard("fmi3ExitInitializationMode", self._finish_initialization):
            self._raise_fatal(self.failure)

    def do_step(self, current_time: float, step_size: float) -> Fmi3StepResult:
        # pythonfmu3 returns the status of the result: a failed step is fmi3Error with its
        # message in the log (no exception into the native layer)
        if self.failure is not None:
            self.refuse("doStep refused: the instance is in the error state after: "
                        + self.failure.splitlines()[0])
            return Fmi3StepResult(status=Fmi3Status.error)
        t, h = float(current_time), float(step_size)
        if not self.initialized or not (math.isfinite(t) and math.isfinite(h)) or h <= 0.0:
            self.refuse(f"doStep({t!r}, {h!r}) refused: not initialised, or a non-finite or "
                        f"non-positive step")
            return Fmi3StepResult(status=Fmi3Status.discard)
        if abs(t - self.time) > 1e-9 * max(1.0, abs(self.time)):
            self.refuse(f"doStep refused: communication point {t!r} s does not match the "
                        f"instance time {self.time!r} s")
            return Fmi3StepResult(status=Fmi3Status.discard)
        try:
            self._step(t + h)
            self.time = t + h
            return Fmi3StepResult()
        except Exception as exc:
            self.fail(f"doStep({t!r}, {h!r}) failed: {type(exc).__name__}: {exc}",
                      traceback.format_exc())
            _print_error(f"[ERROR] {type(self).__name__} instance {self.instance_name!r}: "
                         f"{self.failure.splitlines()[0]}")
            self._failure_recoverable = False
            return Fmi3StepResult(status=Fmi3Status.error)

    def terminate(self) -> None:
        return None

    def _getter(self, func, vrs, default):
        try:
            return func(vrs)
        except Exception as exc:
            self.fail(f"get of value references {list(vrs)} failed: "
                      f"{type(exc).__name__}: {exc}", traceback.format_exc())
            return [default] * len(vrs)

    def get_float64(self, vrs):
        return self._getter(super().get_float64, vrs, math.nan)

    def _setter(self, func, vrs, values) -> None:
        try:
            func(vrs, values)
        except Exception as exc:
            self.fail(f"setting value references {list(vrs)} = {list(values)!r} failed: "
                      f"{type(exc).__name__}: {exc}")

    def set_float64(self, vrs, values):
        self._setter(super().set_float64, vrs, values)

    def set_int64(self, vrs, values):
        self._setter(super().set_int64, vrs, values)

    def set_uint64(self, vrs, values):
        self._setter(super().set_uint64, vrs, [int(getattr(v, "value", v)) for v in values])

    def set_boolean(self, vrs, values):
        self._setter(super().set_boolean, vrs, values)

    def set_string(self, vrs, values):
        self._setter(super().set_string, vrs, values)
