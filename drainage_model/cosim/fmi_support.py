"""FMU-side helpers shared by the four pythonfmu slaves in ``fmu_src/``.

The slaves (``SoftContactDrainage``, ``DriveMotor``, ``CantileverSpring``, ``SphereInertia``)
are thin adapters.
Everything they have in common lives here, inside the package, because pythonfmu bundles
every extra module of an FMU into its ``resources/`` folder and module names are global in a
process: a helper module next to the slave scripts would be imported once and shared by
whichever FMU came first.

What this module provides
-------------------------
* :class:`GuardedSlave`: an abstract :class:`pythonfmu.Fmi2Slave` that guards every FMI
  callback and lets an exception reach pythonfmu's C++ layer only on purpose, to report
  ``fmi2Fatal`` (see below). Its other jobs live beside it:

  - :mod:`drainage_model.cosim.fmu_interface`: parameters (``causality=parameter``,
    ``variability=fixed``), inputs and outputs with legal causality/variability/initial
    combinations, variables with ``unit``/``min``/``max``, and a Reference-FMUs style model
    description (``UnitDefinitions``, ``Outputs`` with ``dependencies``, ``InitialUnknowns``);
  - :mod:`drainage_model.cosim.fmu_state`: the FMU state as plain arrays, serialised as an
    in-memory ``.npz`` with a format tag, a version and a shape/dtype check on load (never
    pickle).
* the exit guard of pythonfmu's native library and the SoftContactDrainage parameter table
  (:func:`drainage_parameters`, :func:`drainage_scenario`).

Error contract (measured with pythonfmu 0.7.0 and fmpy 0.3)
-----------------------------------------------------------
pythonfmu 0.7.0 cannot return ``fmi2Error`` from Python: it ignores the return value of every
callback except ``do_step`` (``False`` -> ``fmi2Discard`` *and* ``fmi2Terminated`` = true,
which ``fmpy.simulate_fmu`` takes for a normal end: a last row of NaN at the same time, no
exception), and turns any exception escaping a callback into ``fmi2Fatal``. Its logger
forwards messages only when debug logging is on. The error statuses are therefore:

* ``fmi2Fatal`` (fmpy raises ``FMICallException: ... failed with status 4 (fatal)``), from

  - ``fmi2ExitInitializationMode`` when a parameter is invalid (the message names the
    parameter, its value and the valid range) or an earlier call already failed (non-finite
    start time, refused value, unknown value reference);
  - ``fmi2DoStep`` when the instance is in the *failed* state (an error after initialisation:
    NaN/inf input, change of a fixed parameter, unknown value reference, refused FMU state);
  - ``fmi2DoStep`` when the step itself fails (e.g. the solver's step budget is used up).

  The FMU raises :class:`FmuFatalError` into pythonfmu for this, after printing
  ``[ERROR] <model> instance '<name>': <message>`` to ``sys.stderr`` (flushed), so the user
  sees the reason without debug logging. After ``fmi2Fatal`` a master may only call
  ``fmi2FreeInstance`` (FMI 2.0); terminating or calling on is nevertheless memory-safe (see
  :func:`_donate_references`).
* ``fmi2Discard`` from ``fmi2DoStep`` for invalid calls that leave the instance unchanged
  (before initialisation, non-positive or non-finite step, a communication point that does not
  match the instance time); the message is printed to ``sys.stderr`` as well.
* every other callback catches its exceptions and returns normally; an error there (logged
  with its traceback at status ``error``) puts the instance into the sticky *failed* state:
  Real outputs read NaN and the next ``fmi2ExitInitializationMode``/``fmi2DoStep`` returns
  ``fmi2Fatal``. A failure recorded after initialisation is cleared by a successful
  ``fmi2SetFMUstate`` made *before* that ``doStep``; once ``fmi2Fatal`` was returned the
  instance stays failed. A refused state leaves the instance failed.

The last error is also kept in ``GuardedSlave.last_error``. Why ``fmi2Fatal`` and not a fix in
pythonfmu: 0.7.0 is its latest release and no later commit changes this, and a patched native
library would have to be compiled (C++, per platform) by every ``build_fmus``.

Process exit
------------
pythonfmu 0.7.0's native library frees a global ``std::shared_ptr`` twice at process exit,
which aborts some runs of every process that loaded it ("corrupted double-linked list",
exit code 134). :func:`guard_pythonfmu_exit`, called for every instance, releases it once,
early, from a Python ``atexit`` hook (Linux; a no-op elsewhere).
"""

from __future__ import annotations

import atexit
import ctypes
import glob
import math
import os
import sys
import threading
import traceback
import urllib.parse
from abc import abstractmethod
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

from .fmu_interface import UNIT_DEFINITIONS, IntegerVariable, RealVariable, SlaveInterfaceMixin
from .fmu_state import STATE_FORMAT, SlaveStateMixin, decode_state, encode_state

__all__ = [
    "NEVER",
    "STATE_FORMAT",
    "UNIT_DEFINITIONS",
    "FmuFatalError",
    "GuardedSlave",
    "IntegerVariable",
    "RealVariable",
    "decode_state",
    "encode_state",
    "guard_pythonfmu_exit",
]

#: Sentinel for "never" (stop time, stop force). A finite number validates everywhere and
#: survives every master and SSP parameter file; an XML ``INF`` does not.
NEVER = 1e300



# ----------------------------------------------------------------------------------------
# pythonfmu 0.7.0 workarounds: errors that reach the user, and a clean process exit
# ----------------------------------------------------------------------------------------

class FmuFatalError(RuntimeError):
    """Raised into pythonfmu on purpose so that the FMI call returns ``fmi2Fatal``: with
    pythonfmu 0.7.0 it is the only status other than ``fmi2OK`` that a callback can produce
    outside ``fmi2DoStep``, and the only one ``fmpy.simulate_fmu`` does not take for a normal
    end (see the module docstring)."""


#: Fallback of :func:`_donate_references` when the C API is not reachable through ctypes:
#: plain references, never released (see there for the residual risk).
_FATAL_KEEPALIVE: list[tuple[Any, ...]] = []


def _donate_references(objects: Iterable[Any]) -> None:
    """Give pythonfmu one extra reference to each of ``objects`` (instance, log queue, class).

    pythonfmu 0.7.0 (``PySlaveInstance::handle_py_exception`` -> ``cleanPyObject``) drops its
    references to the instance, its class and its log queue when a callback raises, but keeps
    the pointers: later calls (``fmi2Terminate``, ``fmi2GetReal``) use them, and
    ``fmi2FreeInstance`` drops them a second time. One donated reference per exception makes
    the counts balance: the objects stay alive until ``fmi2FreeInstance`` and are freed
    there, as without an error; an instance that is never freed leaks, as it would anyway.
    ``Py_IncRef`` rather than a Python container: a container's reference is released again
    at interpreter shutdown, after ``fmi2FreeInstance`` already freed the object (valgrind:
    invalid reads in the garbage collector and in ``list_dealloc``). The container
    (``_FATAL_KEEPALIVE``) is only the fallback for a process whose C API ctypes cannot reach.
    """
    objects = tuple(objects)
    try:
        incref = ctypes.pythonapi.Py_IncRef
        incref.argtypes = [ctypes.py_object]
        incref.restype = None
        for obj in objects:
            incref(obj)
    except Exception:  # no C API symbols in the process: keep them alive instead
        _FATAL_KEEPALIVE.append(objects)


def _print_error(text: str) -> None:
    """``text`` on ``sys.stderr``, flushed; never raises (pythonfmu 0.7.0 forwards log
    messages only with debug logging on, so this is what a user sees by default)."""
    try:
        stream = sys.stderr
        if stream is not None:
            print(text, file=stream, flush=True)
    except Exception:
        pass


#: Native FMU libraries whose exit hook is registered: real path -> ctypes handle (the handle
#: also keeps the library mapped until the hook has run).
_EXIT_GUARDED: dict[str, ctypes.CDLL] = {}
#: Libraries whose ``finalizePythonInterpreter`` the exit hook called (real paths; tests).
_EXIT_RELEASED: list[str] = []


def _release_pythonfmu_state(path: str, reset: Callable[[], None]) -> None:
    """atexit hook: release pythonfmu's global ``PyState`` of library ``path`` (see
    :func:`guard_pythonfmu_exit`). Only in the main thread (thread id = process id), i.e.
    when the host itself runs the interpreter: when pythonfmu started Python (a non-Python
    importer), ``Py_Finalize`` and hence this hook run in pythonfmu's worker thread from
    inside ``~PyState``, and resetting the pointer there would destroy it re-entrantly."""
    try:
        if threading.get_native_id() != os.getpid():
            return
        reset()
        _EXIT_RELEASED.append(path)
    except Exception:
        pass


def _resources_path(resources: str) -> str:
    """pythonfmu's ``resources`` argument as a file system path (pythonfmu strips a
    ``file://`` prefix and decodes ``%20`` only; other URI forms are decoded here)."""
    if resources.startswith("file:"):
        parsed = urllib.parse.urlparse(resources)
        return urllib.parse.unquote(parsed.path)
    return resources


def guard_pythonfmu_exit(resources: str | None, model_identifier: str) -> bool:
    """Avoid the abort at process exit of pythonfmu 0.7.0's native library (Linux).

    ``PySlaveInstance.cpp`` keeps its interpreter guard in a global
    ``std::shared_ptr<PyState> pyState``. At ``exit()`` the C++ static destructor of that
    ``shared_ptr`` runs first (``__cxa_atexit``) and frees the ``PyState`` block (128 bytes);
    then ``_dl_fini`` runs the library's ``__attribute__((destructor)) onLibraryUnload()`` ->
    ``finalizePythonInterpreter()`` -> ``pyState = nullptr`` on the destroyed ``shared_ptr``,
    which releases the freed block a second time (valgrind: invalid read in
    ``finalizePythonInterpreter`` from ``_dl_fini``). Depending on the heap this corrupts
    glibc's free lists ("corrupted double-linked list", exit code 134) in a fraction of the
    runs of every process that instantiated such an FMU, whatever the master does.

    The fix registers a Python ``atexit`` hook that calls the library's exported
    ``finalizePythonInterpreter()`` once, during ``Py_FinalizeEx`` and so before any C exit
    handler: the ``PyState`` is released while the ``shared_ptr`` is alive and leaves it
    empty, and both exit-time destructors become no-ops. In a Python host the ``PyState`` owns
    nothing (the interpreter was running before the FMU), so releasing it early is harmless.

    ``resources`` is the instance's resources location, ``model_identifier`` the library's
    name. The library is looked up with ``RTLD_NOLOAD`` among the FMU's ``binaries/*/``: only
    the copy already loaded (the one running this code) is found, nothing is ever loaded (at
    build time, or for an in-process instance, there is none). The ctypes handle keeps the
    library mapped until the hook has run, even if the master unloads the FMU.

    Returns True when a hook is (or already was) registered for this library. Never raises.
    A no-op returning False on other platforms: on Windows pythonfmu resets the pointer from
    ``DllMain(DLL_PROCESS_DETACH)``, before the CRT destroys the static, and pythonfmu 0.7.0
    has no macOS build.
    """
    try:
        if not sys.platform.startswith("linux") or not resources:
            return False
        fmu_root = os.path.dirname(os.path.normpath(_resources_path(str(resources))))
        pattern = os.path.join(glob.escape(fmu_root), "binaries", "*", f"{model_identifier}.so")
        for candidate in sorted(glob.glob(pattern)):
            path = os.path.realpath(candidate)
            if path in _EXIT_GUARDED:
                return True
            try:
                lib = ctypes.CDLL(path, mode=os.RTLD_NOLOAD | os.RTLD_NOW)
                reset = lib.finalizePythonInterpreter
            except (OSError, AttributeError):  # not loaded here, or not a pythonfmu library
                continue
            reset.argtypes = []
            reset.restype = None
            _EXIT_GUARDED[path] = lib
            atexit.register(_release_pythonfmu_state, path, reset)
            return True
        return False
    except Exception:
        return False


def forget_slave_script(cls: type, resources: str | None) -> bool:
    """Drop the FMU's slave script module (``cls``'s module) from ``sys.modules`` once the
    instance exists, so that the next instantiation of this model imports the script anew.

    pythonfmu imports the script by module name (``PyImport_ImportModule``) from the FMU's
    ``resources/``, and fmpy deletes an FMU's extracted folder after ``simulate_fmu``. A cached
    script would keep a ``drainage_model`` copy whose folder is gone (or one that another FMU
    replaced), so a later instance fails on its first lazy import ("No module named
    drainage_model.scenario.toml_io"). Imported anew, the script drops such stale packages
    itself (the block at its top) and imports the copy of its own folder. Only a script that
    lives in ``resources`` is dropped (never a module the host imported); returns whether it
    was. Never raises.
    """
    try:
        module = sys.modules.get(cls.__module__)
        if module is None or not resources or "." in cls.__module__:
            return False
        folder = os.path.dirname(os.path.realpath(getattr(module, "__file__", "") or ""))
        if folder != os.path.realpath(_resources_path(str(resources))):
            return False
        del sys.modules[cls.__module__]
        return True
    except Exception:
        return False


# ----------------------------------------------------------------------------------------
# The guarded slave
# ----------------------------------------------------------------------------------------



class GuardedSlave(SlaveStateMixin, SlaveInterfaceMixin, Fmi2Slave):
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

    def __init__(self, **kwargs: Any):
        super().__init__(**kwargs)
        # every process that instantiates a pythonfmu 0.7.0 FMU may otherwise abort at exit
        guard_pythonfmu_exit(self.resources, type(self).__name__)
        forget_slave_script(type(self), self.resources)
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

    def _error_line(self, message: str) -> str:
        """The one line printed to stderr for an error status: model, instance, message
        (first line only: tracebacks stay in the log)."""
        first = str(message).splitlines()[0] if message else "unknown error"
        return f"[ERROR] {type(self).__name__} instance {self.instance_name!r}: {first}"

    def _refuse_step(self, message: str) -> bool:
        """Refuse an invalid ``doStep`` (``fmi2Discard``, instance unchanged); the message is
        logged and printed to stderr."""
        _print_error(self._error_line(message))
        return self.refuse(message)

    def _raise_fatal(self, message: str, *, log: bool = True) -> None:
        """Make the current FMI call return ``fmi2Fatal`` (the module docstring says why):
        log ``message`` (unless already logged), print it to stderr, give pythonfmu the
        references its error path drops once too often, and raise :class:`FmuFatalError`.
        The instance stays failed for good (no ``fmi2SetFMUstate`` recovery)."""
        self.last_error = message
        if self.failure is None:
            self.failure = message
        self._failure_recoverable = False
        if log:
            self.log(message, Fmi2Status.error)
        _print_error(self._error_line(message))
        _donate_references((self, self.log_queue, type(self)))
        raise FmuFatalError(message)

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
        if not self._guard("fmi2ExitInitializationMode", run):
            # pythonfmu ignores a False here: the error must be raised to reach the master
            self._raise_fatal(self.failure, log=False)
        return True

    def do_step(self, current_time: float, step_size: float) -> bool:
        # False would be fmi2Discard + fmi2Terminated, which fmpy.simulate_fmu takes for a
        # normal end (a duplicate last row of NaN, no exception): errors of the instance are
        # fmi2Fatal; only invalid calls that leave the instance unchanged are refused.
        if self.failure is not None:
            self._raise_fatal("doStep refused: the instance is in the error state after: "
                              + self.failure.splitlines()[0])
        try:
            if not self.initialized:
                return self._refuse_step("doStep refused: call fmi2ExitInitializationMode "
                                         "first")
            t, h = float(current_time), float(step_size)
            if not (math.isfinite(t) and math.isfinite(h)):
                return self._refuse_step(f"doStep refused: non-finite time {t!r} or step "
                                         f"{h!r}")
            if h <= 0.0:
                return self._refuse_step(f"doStep refused: communication step {h!r} s must "
                                         f"be > 0")
            if abs(t - self.time) > 1e-9 * max(1.0, abs(self.time)):
                return self._refuse_step(f"doStep refused: communication point {t!r} s does "
                                         f"not match the instance time {self.time!r} s")
            t_end = t + h
            self._step(t_end)
            self.time = t_end
            return True
        except Exception as exc:
            self.fail(f"doStep({current_time!r}, {step_size!r}) failed: "
                      f"{type(exc).__name__}: {exc}", traceback.format_exc())
        self._raise_fatal(self.failure, log=False)
        return False  # not reached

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

    # -- to implement -----------------------------------------------------------------------

    def _initialize(self) -> None:
        """Validate the parameters and build the model (raise to refuse)."""

    @abstractmethod
    def _step(self, t_end: float) -> None:
        """Advance from ``self.time`` to ``t_end`` with the inputs held (raise on failure)."""


# ----------------------------------------------------------------------------------------
# SoftContactDrainage: parameters = the scenario's dotted keys
# ----------------------------------------------------------------------------------------

#: Scenario tables that become FMU parameters (``protocol`` is the master's job: the motor
#: velocity and stop arrive as inputs, the output times are the communication points).
DRAINAGE_PARAMETER_SECTIONS = ("geometry", "coating", "fluid", "apparatus", "surface_forces",
                               "numerics")

_KIND_TO_FMI = {"quantity": "Real", "number": "Real", "int": "Integer", "choice": "String",
                "quantity_list": "Real"}
_UNIT_TO_FMI = {"": "1", "Pa*s": "Pa.s", "mol/m^3": "mol/m3"}
#: List parameters as FMI array elements (structured names ``name[1]``, ``name[2]``): FMI 2.0
#: has no array parameters. All elements 0 mean the empty list (no surface potentials: no
#: double layer, exactly the same as none, since Pi vanishes with either potential).
_LIST_LENGTHS = {"surface_forces.surface_potentials": 2}


def _drainage_bounds() -> dict[str, tuple[float | None, float | None, str]]:
    from ..scenario.parameters import (
        MAX_ACCURACY,
        MAX_RADIAL_NODES,
        MAX_SURFACE_POTENTIAL,
        MAX_VALENCE,
        MIN_ACCURACY,
    )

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
        "apparatus.mass": (0.0, None, "; 0 means a massless (quasi-static) sphere"),
        "surface_forces.retardation_length": positive,
        "surface_forces.equilibrium_gap": positive,
        "surface_forces.debye_length": positive,
        "surface_forces.salt_concentration": positive,
        "surface_forces.valence": (1, MAX_VALENCE, ""),
        "surface_forces.temperature": positive,
        "surface_forces.relative_permittivity": positive,
        "surface_forces.surface_potentials": (-MAX_SURFACE_POTENTIAL, MAX_SURFACE_POTENTIAL, ""),
        "numerics.accuracy": (MIN_ACCURACY, MAX_ACCURACY, ""),
        "numerics.contact_zone_depth": positive,
        "numerics.rtol": (0.0, 0.1, ""),
        "numerics.atol": positive,
        "numerics.radial_nodes": (0, MAX_RADIAL_NODES, ""),
        "numerics.outer_radius": (0.0, None, ""),
        "numerics.max_steps": (1, None, "; counted over the whole run"),
    }


#: Optional parameters whose "none" (default / automatic / off) is 0 in the FMU (FMI has no
#: None).
_ZERO_MEANS_NONE = {"numerics.outer_radius": 0.0, "numerics.rtol": 0.0,
                    "numerics.radial_nodes": 0, "apparatus.spring_constant": 0.0,
                    "surface_forces.retardation_length": 0.0,
                    "surface_forces.equilibrium_gap": 0.0, "surface_forces.debye_length": 0.0,
                    "surface_forces.salt_concentration": 0.0}

#: What 0 means for the parameters of :data:`_ZERO_MEANS_NONE` (appended to their errors).
_ZERO_MEANING = {"numerics.outer_radius": "the default 0.1 geometry.sphere_radius",
                 "numerics.rtol": "chosen from numerics.accuracy",
                 "numerics.radial_nodes": "chosen from numerics.accuracy",
                 "apparatus.spring_constant": "no spring (a free sphere; needs apparatus.mass "
                                              "> 0 and drive_velocity = 0)",
                 "surface_forces.retardation_length": "no retardation",
                 "surface_forces.equilibrium_gap": "no 9-3 regularisation",
                 "surface_forces.debye_length": "from surface_forces.salt_concentration",
                 "surface_forces.salt_concentration": "from surface_forces.debye_length"}

_DESCRIPTIONS = {
    "coating.poisson_ratio": "Poisson ratio nu; ignored for coating.model = 'rigid'",
    "numerics.outer_radius": "outer radius r_max where p = 0; 0 means the default "
                             "0.1 geometry.sphere_radius",
    "numerics.rtol": "relative tolerance of the time stepper (>= 1e-12); 0 means chosen "
                     "from numerics.accuracy",
    "numerics.radial_nodes": "number of radial grid nodes (>= 20); 0 means chosen from "
                             "numerics.accuracy",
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
        if spec.name in _ZERO_MEANS_NONE and start is None:
            start = _ZERO_MEANS_NONE[spec.name]
        description = _DESCRIPTIONS.get(spec.name, spec.description)
        if spec.name in _ZERO_MEANING and spec.name not in _DESCRIPTIONS:
            description += f"; 0 means {_ZERO_MEANING[spec.name]}"
        if spec.choices:
            description += " (" + " | ".join(spec.choices) + ")"
        description += note
        unit = _UNIT_TO_FMI.get(spec.unit, spec.unit) if kind == "Real" else None
        if spec.name in _LIST_LENGTHS:
            values = tuple(start or ())
            for i in range(_LIST_LENGTHS[spec.name]):
                table.append({"name": f"{spec.name}[{i + 1}]", "kind": kind,
                              "start": float(values[i]) if i < len(values) else 0.0,
                              "unit": unit, "min": lo, "max": hi,
                              "description": f"{description} (element {i + 1}; all 0: none)"})
            continue
        table.append({"name": spec.name, "kind": kind, "start": start,
                      "unit": unit, "min": lo, "max": hi, "description": description})
    return table


def drainage_scenario(values: Mapping[str, Any], drive_velocity: float):
    """The :class:`~drainage_model.scenario.parameters.Scenario` that SoftContactDrainage builds
    from its
    parameter ``values`` (dotted keys, FMU conventions: 0 stands for the scenario's "none" for
    the parameters of ``_ZERO_MEANS_NONE``) and the initial ``drive_velocity`` input; raises
    ``ParameterError`` naming the offending parameter, its value and valid range (for those
    parameters, with what 0 means, since "none" cannot be set in an FMU). The direct-solver
    references in tests and benchmarks use this too, so
    that both sides integrate the very same scenario."""
    from ..scenario.errors import ParameterError
    from ..scenario.toml_io import scenario_from_flat

    flat = dict(values)
    for name in _ZERO_MEANS_NONE:
        if name in flat and flat[name] == 0:
            flat[name] = None
    for name, length in _LIST_LENGTHS.items():
        items = [flat.pop(f"{name}[{i + 1}]", 0.0) for i in range(length)]
        if any(v != 0 for v in items):
            flat[name] = tuple(items)
    flat["protocol.drive_velocity"] = float(drive_velocity)
    try:
        return scenario_from_flat(flat)
    except ParameterError as exc:
        if exc.name == "protocol.drive_velocity":  # the FMU's input, not a parameter
            raise exc.renamed("drive_velocity") from None
        meaning = _ZERO_MEANING.get(exc.name)
        if meaning is None or type(exc) is not ParameterError:
            raise
        # the scenario's "none" is 0 in the FMU: say so, or 0 would look invalid
        text = str(exc)
        if " or none)" in text:
            text = text.replace(" or none)", " or 0)")
        elif text.endswith(")"):
            text = text[:-1] + " or 0)"
        raise ParameterError(exc.name, exc.value, exc.valid, requirement=exc.requirement,
                             unit=exc.unit, valid_label=exc.valid_label,
                             message=f"{text}; 0 means {meaning}") from None
