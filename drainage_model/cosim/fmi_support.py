"""FMU-side helpers shared by the three pythonfmu slaves in ``fmu_src/``.

The slaves (``SoftContactDrainage``, ``DriveMotor``, ``CantileverSpring``) are thin adapters.
Everything they have in common lives here, inside the package, because pythonfmu bundles
every extra module of an FMU into its ``resources/`` folder and module names are global in a
process: a helper module next to the slave scripts would be imported once and shared by
whichever FMU came first.

What this module provides
-------------------------
* :class:`RealVariable` / :class:`IntegerVariable`: pythonfmu variables with ``unit``, ``min``,
  ``max`` (pythonfmu 0.7.0's ``Real`` has none of them).
* :class:`GuardedSlave`: an abstract :class:`pythonfmu.Fmi2Slave` that

  - registers parameters (``causality=parameter``, ``variability=fixed``), inputs and outputs
    with legal causality/variability/initial combinations,
  - writes a Reference-FMUs style model description (``UnitDefinitions``, ``Outputs`` with
    ``dependencies``, ``InitialUnknowns``),
  - never lets an exception escape into pythonfmu's C++ layer (see below),
  - saves and restores its state as plain arrays, serialised as an in-memory ``.npz`` with a
    format tag, a version and a shape/dtype check on load (never pickle).

Error contract (measured with pythonfmu 0.7.0, see ``/work/shared/FMI-NOTES.md``)
----------------------------------------------------------------------------------
A Python exception in any callback becomes ``fmi2Fatal``; pythonfmu then releases the Python
instance while keeping pointers to it, so the next call into the instance can crash the host.
pythonfmu ignores the return value of every callback except ``do_step`` (``False`` ->
``fmi2Discard``). Hence:

* every callback catches all exceptions and logs the traceback with status ``error``;
* an error outside ``do_step`` (invalid parameter at initialisation, NaN/inf input, change of a
  fixed parameter, unknown value reference, refused state) puts the instance into a sticky
  *failed* state; the message is logged when it happens and every later ``doStep`` returns
  ``fmi2Discard`` with the message logged again, so a master stops at the next step at the
  latest (fmpy raises ``FMICallException``);
* invalid ``doStep`` calls (before initialisation, non-positive or non-finite step, a
  communication point that does not match the instance's time) are refused with
  ``fmi2Discard`` and leave the instance unchanged;
* a failure after initialisation (e.g. the solver gave up in ``doStep``) is cleared by a
  successful ``fmi2SetFMUstate``: a master can roll back and retry, as FMI 2.0 intends for
  ``fmi2Discard``. A refused state leaves the instance failed.

Log messages reach the importer only when debug logging is on (pythonfmu's logger filters
everything else). The last error is also kept in ``GuardedSlave.last_error``.
"""

from __future__ import annotations

import io
import math
import traceback
from abc import abstractmethod
from collections.abc import Callable, Iterable, Mapping
from typing import Any
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import (
    Boolean,
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Slave,
    Fmi2Variability,
    Integer,
    Real,
    String,
)
from pythonfmu.enums import Fmi2Status

__all__ = [
    "NEVER",
    "STATE_FORMAT",
    "UNIT_DEFINITIONS",
    "GuardedSlave",
    "IntegerVariable",
    "RealVariable",
    "decode_state",
    "encode_state",
]

#: Sentinel for "never" (stop time, stop force). A finite number validates everywhere and
#: survives every master and SSP parameter file; an XML ``INF`` does not.
NEVER = 1e300

#: Format tag written into every serialised FMU state.
STATE_FORMAT = "drainage-model/fmu-state"

#: SI units used by the FMUs, as FMI 2.0 ``BaseUnit`` exponents.
UNIT_DEFINITIONS: dict[str, dict[str, int]] = {
    "1": {},
    "s": {"s": 1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "Pa.s": {"kg": 1, "m": -1, "s": -1},
}

_CHILD_ORDER = ("declaredType", "quantity", "unit", "min", "max", "nominal", "start")


def _fmt_real(value: float) -> str:
    # FMI wants at least 16 significant digits for a double; repr() is the shortest exact form.
    return repr(float(value))


class RealVariable(Real):
    """pythonfmu ``Real`` with the ``unit``, ``min``, ``max`` attributes of FMI 2.0."""

    def __init__(self, name: str, *, unit: str, min: float | None = None,
                 max: float | None = None, **kwargs: Any):
        if unit not in UNIT_DEFINITIONS:
            raise ValueError(f"unit {unit!r} of {name!r} is not in UNIT_DEFINITIONS")
        super().__init__(name, **kwargs)
        self.unit = unit
        self.min = min
        self.max = max

    def to_xml(self) -> Element:
        node = super().to_xml()
        child = node.find("Real")
        attrib = dict(child.attrib)
        attrib["unit"] = self.unit
        if self.min is not None:
            attrib["min"] = _fmt_real(self.min)
        if self.max is not None:
            attrib["max"] = _fmt_real(self.max)
        if self.start is not None:
            attrib["start"] = _fmt_real(self.start)
        child.attrib = {k: attrib[k] for k in _CHILD_ORDER if k in attrib}
        return node


class IntegerVariable(Integer):
    """pythonfmu ``Integer`` with ``min`` and ``max``."""

    def __init__(self, name: str, *, min: int | None = None, max: int | None = None,
                 **kwargs: Any):
        super().__init__(name, **kwargs)
        self.min = min
        self.max = max

    def to_xml(self) -> Element:
        node = super().to_xml()
        child = node.find("Integer")
        attrib = dict(child.attrib)
        if self.min is not None:
            attrib["min"] = str(int(self.min))
        if self.max is not None:
            attrib["max"] = str(int(self.max))
        child.attrib = {k: attrib[k] for k in _CHILD_ORDER if k in attrib}
        return node


# ----------------------------------------------------------------------------------------
# State serialisation: in-memory .npz, no pickle
# ----------------------------------------------------------------------------------------

def _check_array(key: str, value: Any) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype.hasobject or array.dtype.kind not in "biufcU":
        raise TypeError(f"state entry {key!r} has unsupported dtype {array.dtype}")
    return array


def encode_state(model: str, version: int, arrays: Mapping[str, np.ndarray]) -> bytes:
    """Serialise a flat ``{name: array}`` state to ``.npz`` bytes with a format header.

    Only numeric, boolean and unicode arrays are accepted; nothing is pickled.
    """
    payload = {"__format__": np.array(STATE_FORMAT), "__model__": np.array(model),
               "__version__": np.array(int(version), dtype=np.int64)}
    for key, value in arrays.items():
        if key.startswith("__"):
            raise KeyError(f"state key {key!r} is reserved")
        payload[key] = _check_array(key, value)
    buffer = io.BytesIO()
    np.savez(buffer, allow_pickle=False, **payload)
    return buffer.getvalue()


def decode_state(data: bytes, model: str, version: int) -> dict[str, np.ndarray]:
    """Inverse of :func:`encode_state`; raises ``ValueError`` on anything unexpected."""
    try:
        with np.load(io.BytesIO(bytes(data)), allow_pickle=False) as npz:
            arrays = {key: npz[key] for key in npz.files}
    except Exception as exc:  # zip/npy format errors, pickled members, ...
        raise ValueError(f"not a serialised {model} state ({type(exc).__name__}: {exc})") from None
    header = {key: arrays.pop(key, None) for key in ("__format__", "__model__", "__version__")}
    if header["__format__"] is None or str(header["__format__"]) != STATE_FORMAT:
        raise ValueError(f"not a serialised {model} state (format tag missing or wrong)")
    if str(header["__model__"]) != model:
        raise ValueError(f"state belongs to model {str(header['__model__'])!r}, not {model!r}")
    if header["__version__"] is None or int(header["__version__"]) != version:
        raise ValueError(f"state format version {header['__version__']} is not {version}")
    for key, value in arrays.items():
        _check_array(key, value)
    return arrays


class _InvalidState(dict):
    """Returned by ``_fmu_state_from_bytes`` for a blob that was refused (pythonfmu calls it on
    the class, so it cannot log); ``_set_fmu_state`` logs the reason and refuses it."""

    def __init__(self, reason: str):
        super().__init__()
        self.reason = reason


# ----------------------------------------------------------------------------------------
# The guarded slave
# ----------------------------------------------------------------------------------------

_TYPE_NAMES = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


class GuardedSlave(Fmi2Slave):
    """Abstract base of the drainage-model FMUs.

    Subclasses declare their interface in ``__init__`` with :meth:`add_parameter`,
    :meth:`add_input` and :meth:`add_output` and implement

    * :meth:`_initialize` (called at ``fmi2ExitInitializationMode``, parameters are final),
    * :meth:`_step` (advance from ``self.time`` to ``t_end``; inputs are held over the step),
    * :meth:`_extra_state` / :meth:`_restore_extra_state` for internal state beyond the
      parameter, input and time values that the base class saves itself.

    ``self.time`` is the FMU's time (the master's communication point); ``self.start_time`` is
    the start time from ``fmi2SetupExperiment``.
    """

    #: State format version; bump when the saved arrays change meaning.
    state_version = 1

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        self.start_time = 0.0
        self.time = 0.0
        self.initialized = False
        self.failure: str | None = None
        self._failure_recoverable = False
        self.last_error: str | None = None
        self._params: dict[str, Any] = {}
        self._inputs: dict[str, Any] = {}
        self._kinds: dict[str, str] = {}
        self._outputs: list[str] = []
        self._dependencies: dict[str, tuple[str, ...]] = {}

    # -- interface declaration ----------------------------------------------------------------

    def add_parameter(self, name: str, kind: str, start: Any, description: str, *,
                      unit: str | None = None, min: float | None = None,
                      max: float | None = None) -> None:
        """A ``fixed`` parameter: settable until ``fmi2ExitInitializationMode``."""
        self._params[name] = _TYPE_NAMES[kind](start)
        self._kinds[name] = kind
        self._register(name, kind, description, unit, min, max,
                       causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                       initial=Fmi2Initial.exact,
                       getter=lambda: self._params[name],
                       setter=lambda value: self._set_parameter(name, value))

    def add_input(self, name: str, kind: str, start: Any, description: str, *,
                  unit: str | None = None) -> None:
        """A continuous (Real) or discrete (Boolean/Integer) input; NaN/inf are refused."""
        self._inputs[name] = _TYPE_NAMES[kind](start)
        self._kinds[name] = kind
        variability = Fmi2Variability.continuous if kind == "Real" else Fmi2Variability.discrete
        self._register(name, kind, description, unit, None, None,
                       causality=Fmi2Causality.input, variability=variability,
                       initial=None,
                       getter=lambda: self._inputs[name],
                       setter=lambda value: self._set_input(name, value))

    def add_output(self, name: str, kind: str, getter: Callable[[], Any], description: str, *,
                   unit: str | None = None, depends_on: Iterable[str] = ()) -> None:
        """An output computed by ``getter``; ``depends_on`` lists the inputs it depends on
        directly (within the same communication point), written as ``dependencies``."""
        depends_on = tuple(depends_on)
        for dep in depends_on:
            if dep not in self._inputs:
                raise KeyError(f"output {name!r} depends on {dep!r}, which is not an input")
        self._kinds[name] = kind
        self._outputs.append(name)
        self._dependencies[name] = depends_on
        variability = Fmi2Variability.continuous if kind == "Real" else Fmi2Variability.discrete

        def refuse(value: Any) -> None:
            raise PermissionError(f"{name!r} is an output and cannot be set")

        if kind == "Real":
            def read() -> Any:
                return math.nan if self.failure is not None else getter()
        else:
            read = getter
        self._register(name, kind, description, unit, None, None,
                       causality=Fmi2Causality.output, variability=variability,
                       initial=Fmi2Initial.calculated, getter=read, setter=refuse)

    def _register(self, name, kind, description, unit, min, max, **attrs) -> None:
        if kind == "Real":
            var = RealVariable(name, unit=unit or "1", min=min, max=max,
                               description=description, **attrs)
        elif kind == "Integer":
            var = IntegerVariable(name, min=min, max=max, description=description, **attrs)
        elif kind == "Boolean":
            var = Boolean(name, description=description, **attrs)
        elif kind == "String":
            var = String(name, description=description, **attrs)
        else:
            raise ValueError(f"unknown kind {kind!r}")
        self.register_variable(var, nested=False)

    # -- setters with guards --------------------------------------------------------------------

    def _coerce(self, name: str, value: Any) -> Any:
        kind = self._kinds[name]
        if kind == "Real":
            value = float(value)
        elif kind == "Integer":
            value = int(value)
        elif kind == "Boolean":
            value = bool(value)
        else:
            value = str(value)
        return value

    def _set_parameter(self, name: str, value: Any) -> None:
        value = self._coerce(name, value)
        if self.initialized:
            current = self._params[name]
            same = value == current or (
                isinstance(value, float) and math.isnan(value) and math.isnan(current))
            if not same:
                raise PermissionError(
                    f"parameter {name!r} has variability 'fixed' and cannot change after "
                    f"initialisation (is {current!r}, got {value!r})")
            return
        self._params[name] = value

    def _set_input(self, name: str, value: Any) -> None:
        value = self._coerce(name, value)
        if isinstance(value, float) and not math.isfinite(value):
            raise ValueError(f"input {name!r} = {value!r} is not finite")
        self._inputs[name] = value

    def param(self, name: str) -> Any:
        return self._params[name]

    def input(self, name: str) -> Any:
        return self._inputs[name]

    # -- error handling -----------------------------------------------------------------------

    def fail(self, message: str, details: str = "") -> None:
        """Log ``message`` (+ ``details``, e.g. a traceback) with status error and enter the
        sticky failed state; from now on Real outputs read NaN and ``doStep`` is refused."""
        self.last_error = message
        if self.failure is None:
            self.failure = message
            # after initialisation a complete saved state can bring the instance back
            self._failure_recoverable = self.initialized
        self.log(message + ("\n" + details if details else ""), Fmi2Status.error)

    def log(self, msg: str, status: Fmi2Status = Fmi2Status.ok, category: str | None = None,
            debug: Any = None) -> None:
        """pythonfmu's log, with ``%`` escaped: FMI 2.0 importers (fmpy's logger proxy among
        them) treat the message as a printf format string."""
        super().log(str(msg).replace("%", "%%"), status, category)

    def refuse(self, message: str) -> bool:
        """Log ``message`` with status error without changing the instance; returns False."""
        self.last_error = message
        self.log(message, Fmi2Status.error)
        return False

    def _guard(self, what: str, func: Callable[[], Any]) -> bool:
        try:
            func()
            return True
        except Exception as exc:
            self.fail(f"{what} failed: {type(exc).__name__}: {exc}", traceback.format_exc())
            return False

    # -- FMI callbacks ----------------------------------------------------------------------------

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> bool:
        def run():
            if not math.isfinite(float(start_time)):
                raise ValueError(f"start time {start_time!r} is not finite")
            self.start_time = float(start_time)
            self.time = self.start_time
        return self._guard("fmi2SetupExperiment", run)

    def enter_initialization_mode(self) -> bool:
        return True

    def exit_initialization_mode(self) -> bool:
        def run():
            if self.failure is not None:
                raise RuntimeError(f"instance already failed: {self.failure.splitlines()[0]}")
            self.time = self.start_time
            self._initialize()
            self.initialized = True
        return self._guard("fmi2ExitInitializationMode", run)

    def do_step(self, current_time: float, step_size: float) -> bool:
        try:
            if self.failure is not None:
                return self.refuse("doStep refused: the instance is in the error state "
                                   "after: " + self.failure)
            if not self.initialized:
                return self.refuse("doStep refused: call fmi2ExitInitializationMode first")
            t, h = float(current_time), float(step_size)
            if not (math.isfinite(t) and math.isfinite(h)):
                return self.refuse(f"doStep refused: non-finite time {t!r} or step {h!r}")
            if h <= 0.0:
                return self.refuse(f"doStep refused: communication step {h!r} s must be > 0")
            if abs(t - self.time) > 1e-9 * max(1.0, abs(self.time)):
                return self.refuse(f"doStep refused: communication point {t!r} s does not "
                                   f"match the instance time {self.time!r} s")
            t_end = t + h
            self._step(t_end)
            self.time = t_end
            return True
        except Exception as exc:
            self.fail(f"doStep({current_time!r}, {step_size!r}) failed: "
                      f"{type(exc).__name__}: {exc}", traceback.format_exc())
            return False

    def terminate(self) -> bool:
        return True

    def _getter(self, func: Callable[[list[int]], list], vrs: list[int], default: Any) -> list:
        try:
            return func(vrs)
        except Exception as exc:
            self.fail(f"get of value references {list(vrs)} failed: "
                      f"{type(exc).__name__}: {exc}", traceback.format_exc())
            return [default] * len(vrs)

    def get_real(self, vrs):
        return self._getter(super().get_real, vrs, math.nan)

    def get_integer(self, vrs):
        return self._getter(super().get_integer, vrs, 0)

    def get_boolean(self, vrs):
        return self._getter(super().get_boolean, vrs, False)

    def get_string(self, vrs):
        return self._getter(super().get_string, vrs, "")

    def _setter(self, func: Callable[[list[int], list], None], vrs, values) -> bool:
        # set one by one so that a refused value does not hide the others' names
        ok = True
        for vr, value in zip(vrs, values, strict=False):  # pythonfmu passes equal lengths
            try:
                func([vr], [value])
            except Exception as exc:
                name = self.vars[vr].name if vr in self.vars else f"<value reference {vr}>"
                self.fail(f"setting {name} = {value!r} failed: {type(exc).__name__}: {exc}")
                ok = False
        return ok

    def set_real(self, vrs, values):
        return self._setter(super().set_real, vrs, values)

    def set_integer(self, vrs, values):
        return self._setter(super().set_integer, vrs, values)

    def set_boolean(self, vrs, values):
        return self._setter(super().set_boolean, vrs, values)

    def set_string(self, vrs, values):
        return self._setter(super().set_string, vrs, values)

    # -- FMU state --------------------------------------------------------------------------

    def _capture_state(self) -> dict[str, np.ndarray]:
        state: dict[str, np.ndarray] = {
            "time": np.array(self.time, dtype=np.float64),
            "start_time": np.array(self.start_time, dtype=np.float64),
        }
        for name, value in self._params.items():
            state["param/" + name] = np.array(value)
        for name, value in self._inputs.items():
            state["input/" + name] = np.array(value)
        for key, value in self._extra_state().items():
            state["x/" + key] = np.array(value, copy=True)
        return state

    def _get_fmu_state(self) -> dict[str, np.ndarray]:
        if self.failure is not None or not self.initialized:
            why = ("the instance is in the error state" if self.failure is not None
                   else "the instance is not initialised (call fmi2ExitInitializationMode)")
            message = f"fmi2GetFMUstate refused: {why}"
            self.refuse(message)
            return _InvalidState(message)  # setting it later is refused
        try:
            return self._capture_state()
        except Exception as exc:
            message = f"fmi2GetFMUstate failed: {type(exc).__name__}: {exc}"
            self.fail(message, traceback.format_exc())
            return _InvalidState(message)

    def _set_fmu_state(self, state: Any) -> bool:
        try:
            if isinstance(state, _InvalidState):
                raise ValueError(f"refused state: {state.reason}")
            if not isinstance(state, dict):
                raise TypeError(f"state is a {type(state).__name__}, not a dict")
            if not self.initialized:
                raise RuntimeError("fmi2SetFMUstate needs an initialised instance "
                                   "(call fmi2ExitInitializationMode first)")
            reference = self._capture_state()
            missing = sorted(set(reference) - set(state))
            unknown = sorted(set(state) - set(reference))
            if missing or unknown:
                raise ValueError(f"state keys do not match this model (missing {missing}, "
                                 f"unknown {unknown})")
            for key, ref in reference.items():
                got = np.asarray(state[key])
                shape_ok = (self._state_shape_ok(key[2:], got, ref) if key[:2] == "x/"
                            else got.shape == ref.shape)
                if got.dtype.kind != ref.dtype.kind or not shape_ok:
                    raise ValueError(f"state entry {key!r} has shape {got.shape} and dtype "
                                     f"{got.dtype}, expected {ref.shape} and {ref.dtype}")
            for name, value in self._params.items():
                saved = state["param/" + name].item()
                if saved != value and not (isinstance(value, float) and math.isnan(value)
                                           and math.isnan(saved)):
                    raise ValueError(f"state was saved with {name} = {saved!r}, this instance "
                                     f"has {value!r}")
            self._restore_extra_state(
                {key[2:]: np.array(state[key], copy=True) for key in state if key[:2] == "x/"})
            for name in self._inputs:
                self._inputs[name] = self._coerce(name, state["input/" + name].item())
            self.time = float(state["time"])
            self.start_time = float(state["start_time"])
            if self.failure is not None and self._failure_recoverable:
                self.log(f"state restored at t = {self.time!r} s; cleared the error state "
                         f"after: {self.failure}", Fmi2Status.warning)
                self.failure = None
            return True
        except Exception as exc:
            self.fail(f"fmi2SetFMUstate failed: {type(exc).__name__}: {exc}")
            return False

    # pythonfmu calls these two on the class, not on an instance.
    @classmethod
    def _fmu_state_to_bytes(cls, state: Any) -> bytes:
        if isinstance(state, _InvalidState):
            return b""
        try:
            return encode_state(cls.__name__, cls.state_version, state)
        except Exception:
            return b""  # decodes to a refused state; never raise into pythonfmu

    @classmethod
    def _fmu_state_from_bytes(cls, data: bytes) -> dict:
        try:
            return decode_state(data, cls.__name__, cls.state_version)
        except Exception as exc:
            return _InvalidState(str(exc))

    # -- model description ----------------------------------------------------------------------

    def to_xml(self, model_options: dict[str, str] = dict()) -> Element:  # noqa: B006 (upstream)
        root = super().to_xml(model_options)
        # UnitDefinitions come right after ModelExchange/CoSimulation (FMI 2.0 schema order)
        units = Element("UnitDefinitions")
        used = {v.unit for v in self.vars.values() if isinstance(v, RealVariable)}
        for unit, exponents in UNIT_DEFINITIONS.items():
            if unit in used:
                node = SubElement(units, "Unit", {"name": unit})
                SubElement(node, "BaseUnit", {k: str(e) for k, e in exponents.items()})
        cosim = root.find("CoSimulation")
        root.insert(list(root).index(cosim) + 1, units)

        index = {v.name: i + 1 for i, v in enumerate(self.vars.values())}
        parameters = [str(index[name]) for name in self._params]
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        if self._outputs:
            outputs = SubElement(structure, "Outputs")
            initial = SubElement(structure, "InitialUnknowns")
            for name in self._outputs:
                deps = [str(index[d]) for d in self._dependencies[name]]
                SubElement(outputs, "Unknown", {"index": str(index[name]),
                                                "dependencies": " ".join(deps)})
                # at initialisation an output depends on the parameters and its direct inputs
                init_deps = sorted(set(parameters) | set(deps), key=int)
                SubElement(initial, "Unknown", {"index": str(index[name]),
                                                "dependencies": " ".join(init_deps)})
        return root

    # -- to implement -----------------------------------------------------------------------

    def _initialize(self) -> None:
        """Validate the parameters and build the model (raise to refuse)."""

    @abstractmethod
    def _step(self, t_end: float) -> None:
        """Advance from ``self.time`` to ``t_end`` with the inputs held (raise on failure)."""

    def _extra_state(self) -> dict[str, np.ndarray]:
        """Internal state beyond parameters, inputs and time, as arrays (copied by caller)."""
        return {}

    def _restore_extra_state(self, state: dict[str, np.ndarray]) -> None:
        """Restore what :meth:`_extra_state` returned (already shape/dtype checked)."""

    def _state_shape_ok(self, key: str, got: np.ndarray, reference: np.ndarray) -> bool:
        """Shape check of an :meth:`_extra_state` entry (key as returned there) against this
        instance's own; override for entries whose shape legitimately varies (the dtype kind is
        checked separately)."""
        return got.shape == reference.shape


# ----------------------------------------------------------------------------------------
# SoftContactDrainage: parameters = the scenario's dotted keys
# ----------------------------------------------------------------------------------------

#: Scenario tables that become FMU parameters (``protocol`` is the master's job: the motor
#: velocity and stop arrive as inputs, the output times are the communication points).
DRAINAGE_PARAMETER_SECTIONS = ("geometry", "coating", "fluid", "apparatus", "numerics")

_KIND_TO_FMI = {"quantity": "Real", "number": "Real", "int": "Integer", "choice": "String"}
_UNIT_TO_FMI = {"": "1", "Pa*s": "Pa.s"}


def _drainage_bounds() -> dict[str, tuple[float | None, float | None, str]]:
    from ..scenario.parameters import MAX_RADIAL_NODES, MIN_RADIAL_NODES

    positive = (0.0, None, "")
    return {
        "geometry.sphere_radius": positive,
        "coating.thickness": (0.0, None, "; ignored unless coating.model = 'layered'"),
        "coating.youngs_modulus": (0.0, None, "; ignored for coating.model = 'rigid'"),
        "coating.poisson_ratio": (0.0, 0.5, ""),
        "fluid.viscosity": positive,
        "fluid.shifted_plane": positive,
        "fluid.slip_length": positive,
        "apparatus.spring_constant": positive,
        "apparatus.initial_gap": (0.0, None, "; at most 0.01 geometry.sphere_radius"),
        "numerics.rtol": (1e-12, 0.1, ""),
        "numerics.atol": positive,
        "numerics.radial_nodes": (MIN_RADIAL_NODES, MAX_RADIAL_NODES, ""),
        "numerics.outer_radius": (0.0, None, ""),
        "numerics.max_steps": (1, None, "; counted over the whole run"),
    }


_DESCRIPTIONS = {
    "coating.poisson_ratio": "Poisson ratio nu; ignored for coating.model = 'rigid'",
    "numerics.outer_radius": "outer radius r_max where p = 0; 0 means the default "
                             "0.1 geometry.sphere_radius",
}


def drainage_parameters() -> list[dict[str, Any]]:
    """The SoftContactDrainage parameters, derived from
    :func:`drainage_model.scenario.toml_io.parameter_specs` (one source of truth): dicts with
    ``name`` (dotted scenario key), ``kind`` (FMI type), ``start`` (the Fig. 4b default, SI),
    ``unit``, ``min``, ``max`` and ``description``."""
    from ..scenario.toml_io import parameter_specs

    bounds = _drainage_bounds()
    table = []
    for spec in parameter_specs():
        if spec.section not in DRAINAGE_PARAMETER_SECTIONS:
            continue
        kind = _KIND_TO_FMI[spec.kind]
        lo, hi, note = bounds.get(spec.name, (None, None, ""))
        start = spec.default
        if spec.name == "numerics.outer_radius" and start is None:
            start = 0.0
        description = _DESCRIPTIONS.get(spec.name, spec.description)
        if spec.choices:
            description += " (" + " | ".join(spec.choices) + ")"
        description += note
        table.append({"name": spec.name, "kind": kind, "start": start,
                      "unit": _UNIT_TO_FMI.get(spec.unit, spec.unit) if kind == "Real" else None,
                      "min": lo, "max": hi, "description": description})
    return table


def drainage_scenario(values: Mapping[str, Any], drive_velocity: float):
    """The :class:`~drainage_model.scenario.parameters.Scenario` that SoftContactDrainage builds
    from its
    parameter ``values`` (dotted keys, FMU conventions: ``numerics.outer_radius = 0`` means the
    default) and the initial ``drive_velocity`` input; raises ``ParameterError`` naming the
    offending parameter. The direct-solver references in tests and benchmarks use this too, so
    that both sides integrate the very same scenario."""
    from ..scenario.toml_io import scenario_from_flat

    flat = dict(values)
    if flat.get("numerics.outer_radius") == 0.0:
        flat["numerics.outer_radius"] = None
    flat["protocol.drive_velocity"] = float(drive_velocity)
    return scenario_from_flat(flat)
