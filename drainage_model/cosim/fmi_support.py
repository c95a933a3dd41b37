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

import math
import traceback
from abc import abstractmethod
from collections.abc import Callable
from typing import Any

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

from .fmu_interface import UNIT_DEFINITIONS, IntegerVariable, RealVariable, SlaveInterfaceMixin
from .fmu_parameters import (  # noqa: F401 (re-exported: the FMU scripts import them here)
    DRAINAGE_PARAMETER_SECTIONS,
    NEVER,
    drainage_parameters,
    drainage_scenario,
)
from .fmu_process import (  # noqa: F401 (re-exported)
    _EXIT_GUARDED,
    _EXIT_RELEASED,
    _FATAL_KEEPALIVE,
    _donate_references,
    _print_error,
    _release_pythonfmu_state,
    _resources_path,
    drop_repeated_resources_path,
    forget_slave_script,
    guard_pythonfmu_exit,
)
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




# ----------------------------------------------------------------------------------------
# pythonfmu 0.7.0 workarounds: errors that reach the user, and a clean process exit
# ----------------------------------------------------------------------------------------

class FmuFatalError(RuntimeError):
    """Raised into pythonfmu on purpose so that the FMI call returns ``fmi2Fatal``: with
    pythonfmu 0.7.0 it is the only status other than ``fmi2OK`` that a callback can produce
    outside ``fmi2DoStep``, and the only one ``fmpy.simulate_fmu`` does not take for a normal
    end (see the module docstring)."""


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
        forget_slave_script(self.resources)
        drop_repeated_resources_path(self.resources)
        self._reset_slave_values()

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

    def warn(self, message: str) -> None:
        """Log ``message`` with status warning (the model cores use this in both FMI versions)."""
        self.log(message, Fmi2Status.warning)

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

    # -- FMI callbacks ----------------------------------------------------------------------------

    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> bool:
        return self._guard("fmi2SetupExperiment", lambda: self._start_at(start_time))

    def enter_initialization_mode(self) -> bool:
        return True

    def exit_initialization_mode(self) -> bool:
        if not self._guard("fmi2ExitInitializationMode", self._finish_initialization):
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
