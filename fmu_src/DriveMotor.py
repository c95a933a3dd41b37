"""DriveMotor: the motor that drives the base of the cantilever spring (FMI 2.0 co-simulation).

Equations (time ``t``, start time ``t0``, ``V`` = ``velocity``, ``T_r`` = ``ramp_time``,
``t_s`` = ``stop_time``)::

    stopped(t)        = latched  or  stop_request(t)  or  t >= t_s
    drive_velocity(t) = 0                                   if stopped(t)
                      = V * min(1, (t - t0) / T_r)          if T_r > 0
                      = V                                   otherwise
    motor_stop(t)     = stopped(t)

``latched`` becomes true in ``doStep`` once a ``stop_request`` was seen or ``t_s`` was reached,
and never clears: a stopped motor stays stopped. ``stop_time = 1e300`` (the default) means
never. ``velocity > 0`` moves the spring base towards the coating (approach).

Both outputs depend directly on the input ``stop_request`` (declared as ``dependencies``); the
master holds the outputs constant over a communication step (zero-order hold), so a ramp is
seen by the drainage FMU as a staircase: an O(step) coupling error.
"""

# Several FMUs in one process share module names. fmpy deletes an FMU's extracted folder
# after simulate_fmu, so the drainage_model/pythonfmu packages a previous FMU loaded from
# there can no longer import their submodules: drop such stale packages, so that this FMU
# imports its own copies (a package the host installed and imported is left alone).
import os as _os
import sys as _sys

for _pkg in ("drainage_model", "pythonfmu"):
    _mod = _sys.modules.get(_pkg)
    if _mod is not None and not all(_os.path.isdir(p) for p in getattr(_mod, "__path__", ())):
        for _name in [m for m in _sys.modules if m == _pkg or m.startswith(_pkg + ".")]:
            del _sys.modules[_name]

from pythonfmu import DefaultExperiment

from drainage_model.cosim.fmi_support import NEVER, GuardedSlave
from drainage_model.scenario.errors import ParameterError


class DriveMotor(GuardedSlave):
    """Motor velocity program with a latched stop."""

    author = "drainage-model contributors"
    description = ("Drive motor of the surface force apparatus: constant velocity with an "
                   "optional linear ramp, stopped (latched) at stop_time or on stop_request")
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=120.0,
                                                    step_size=0.5)
        self._latched = False

        self.add_parameter("velocity", "Real", 62e-9,
                           "motor velocity V at the spring base after the ramp "
                           "(positive = approach)", unit="m/s")
        self.add_parameter("stop_time", "Real", NEVER,
                           "simulation time at which the motor stops and stays stopped; "
                           "the default 1e300 s means never", unit="s", min=0.0)
        self.add_parameter("ramp_time", "Real", 0.0,
                           "duration of the linear velocity ramp from 0 to V after the start "
                           "time (0: no ramp)", unit="s", min=0.0)
        self.add_input("stop_request", "Boolean", False,
                       "request to stop the motor (e.g. from a force sensor); latched")
        self.add_output("drive_velocity", "Real", self._drive_velocity,
                        "velocity of the spring base (0 once stopped)", unit="m/s",
                        depends_on=["stop_request"])
        self.add_output("motor_stop", "Boolean", self._stopped,
                        "true once the motor is stopped (latched)",
                        depends_on=["stop_request"])

    # -- equations ------------------------------------------------------------------------------

    def _stopped(self) -> bool:
        return bool(self._latched or self.input("stop_request")
                    or self.time >= self.param("stop_time"))

    def _drive_velocity(self) -> float:
        if self._stopped():
            return 0.0
        v, ramp = self.param("velocity"), self.param("ramp_time")
        if ramp > 0.0:
            return v * min(1.0, max(0.0, (self.time - self.start_time) / ramp))
        return v

    # -- GuardedSlave hooks -----------------------------------------------------------------------

    def _initialize(self) -> None:
        v, ts, tr = (self.param(k) for k in ("velocity", "stop_time", "ramp_time"))
        if not abs(v) < float("inf"):
            raise ParameterError("velocity", v, "(-inf, inf)", requirement="must be finite",
                                 unit="m/s")
        if not 0.0 <= ts < float("inf"):
            raise ParameterError("stop_time", ts, "[0, inf)",
                                 requirement="must be >= 0 s and finite (1e300 = never)",
                                 unit="s")
        if not 0.0 <= tr < float("inf"):
            raise ParameterError("ramp_time", tr, "[0, inf)",
                                 requirement="must be >= 0 s and finite", unit="s")
        self._latched = False

    def _step(self, t_end: float) -> None:
        if self.input("stop_request") or t_end >= self.param("stop_time"):
            self._latched = True

    def _extra_state(self):
        return {"latched": self._latched}

    def _restore_extra_state(self, state) -> None:
        self._latched = bool(state["latched"])
