"""DriveMotor model core (FMI 2.0 and 3.0 adapters in ``fmu_src/``): the motor that drives
the base of the cantilever spring.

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

Motor program (String parameter ``program``, empty = the equations above): a TOML text with
the motor keys of a scenario's ``[protocol]`` table (see
:func:`drainage_model.scenario.motor_program.protocol_from_program_text`), e.g.::

    segments = [{velocity = 6.2e-08, duration = 30}, {hold = 10},
                {to_position = 0, velocity = 1e-07}]
    oscillation = {amplitude = 1e-09, frequency = 10, phase = 0}

(SI numbers; unit strings such as ``"62 nm/s"`` need pint in the FMU host). Without
``segments``, ``trajectory`` or ``drive_velocity`` the program is ``velocity`` plus the
oscillation; with them ``velocity`` is not used. ``ramp_time`` must be 0 with a program. With a
program ``X(t)`` (:class:`~drainage_model.scenario.motor_program.MotorProgram`)::

    drive_velocity(t) = 0                         if stopped(t)
                      = X'(t)                     otherwise (right derivative)

evaluated at the communication point ``t`` and held by the master over the step. At a
breakpoint of the program (a segment boundary) the output is the NEW segment's velocity, so a
master that steps at the breakpoints hands the drainage FMU exactly the piecewise-constant
program velocity (a cycle reproduces the direct solver bit for bit); a communication point
within 1e-9 max(1 s, |t|) of a breakpoint counts as the breakpoint (fixed-step masters
accumulate rounding in t). An oscillation is sampled at the communication points (first order
in the step). ``stop_time`` and ``stop_request`` stop the motor (oscillation included) as
above.

``velocity_averaging = dt > 0`` replaces the sampled velocity by its mean over the next
``dt`` seconds, ``drive_velocity(t) = (X(min(t + dt, t_s)) - X(t)) / dt`` (0 once stopped): with
``dt`` the master's (fixed) communication step the drainage FMU integrates exactly the motor's
displacement over every step, so its motor position is exact at the communication points and a
breakpoint or an oscillation inside a step costs a second-order error instead of a first-order
one (measured in tests/cosim/fmu/test_drive_motor_program.py). A ``stop_request`` cannot be
anticipated: the mean assumes the motor runs.

``motor_position(t)`` (m) is the motor displacement of the motor's own law: ``X(t)`` of the
program (or ``int V min(1, (s - t0)/T_r) ds`` without one), frozen at its value at the first
communication point where the motor is stopped (with ``velocity_averaging``: at ``stop_time``,
where the averaged velocity stopped it).
"""

from __future__ import annotations

import math

from ..scenario.errors import ParameterError
from .fmu_parameters import NEVER

__all__ = ["BREAKPOINT_SNAP", "DriveMotorCore"]

#: A communication point this close (relative to max(1 s, |t|)) to a program breakpoint counts
#: as the breakpoint.
BREAKPOINT_SNAP = 1e-9


class DriveMotorCore:
    """Motor velocity program with a latched stop."""

    author = "drainage-model contributors"
    description = ("Drive motor of the surface force apparatus: constant velocity with an "
                   "optional linear ramp, or a motor program (segments, a recorded "
                   "trajectory, an oscillation), stopped (latched) at stop_time or on "
                   "stop_request")
    license = "MIT"

    def _declare(self) -> None:
        """Declare parameters, input and outputs (call from ``__init__``)."""
        self._latched = False
        self._x_stop = math.nan  # motor position at the stop (NaN: running)
        self._program = None  # MotorProgram, built from the "program" parameter
        self._program_text = None  # the text it was built from

        self.add_parameter("velocity", "Real", 62e-9,
                           "motor velocity V at the spring base after the ramp "
                           "(positive = approach)", unit="m/s")
        self.add_parameter("stop_time", "Real", NEVER,
                           "simulation time at which the motor stops and stays stopped; "
                           "the default 1e300 s means never", unit="s", min=0.0)
        self.add_parameter("ramp_time", "Real", 0.0,
                           "duration of the linear velocity ramp from 0 to V after the start "
                           "time (0: no ramp)", unit="s", min=0.0)
        self.add_parameter("program", "String", "",
                           "motor program: TOML with the motor keys of a scenario's [protocol] "
                           "(segments, trajectory, trajectory_interpolation, oscillation, "
                           "drive_velocity, motor_stop_time), SI numbers, e.g. 'oscillation = "
                           "{amplitude = 1e-09, frequency = 10}'; empty: velocity and ramp_time")
        self.add_parameter("velocity_averaging", "Real", 0.0,
                           "0: drive_velocity is the velocity at the communication point; "
                           "> 0: its mean over the next velocity_averaging seconds, "
                           "(X(t + dt) - X(t))/dt (the stop_time included): set it to the "
                           "master's communication step, and the drainage FMU's motor "
                           "position is exact at every communication point", unit="s",
                           min=0.0)
        self.add_input("stop_request", "Boolean", False,
                       "request to stop the motor (e.g. from a force sensor); latched")
        self.add_output("drive_velocity", "Real", self._drive_velocity,
                        "velocity of the spring base (0 once stopped); with a program its "
                        "velocity at the communication point (the new segment's at a "
                        "breakpoint)", unit="m/s", depends_on=["stop_request"])
        self.add_output("motor_stop", "Boolean", self._stopped,
                        "true once the motor is stopped (latched)",
                        depends_on=["stop_request"])
        self.add_output("motor_position", "Real", self._motor_position,
                        "motor displacement X (positive = approach), frozen once stopped",
                        unit="m")

    # -- equations ------------------------------------------------------------------------------

    def _stopped(self) -> bool:
        return bool(self._latched or self.input("stop_request")
                    or self.time >= self.param("stop_time"))

    def _motor_program(self):
        """The MotorProgram of the ``program`` parameter (None: empty, or not valid yet; the
        error is reported by fmi2ExitInitializationMode). Outputs are read in Initialization
        Mode too (libcosim), before the parameters are final: built on demand."""
        text = self.param("program")
        if text != self._program_text:
            self._program_text, self._program = text, None
            if text.strip():
                try:
                    self._program = self._build_program(text)
                except Exception:
                    self._program = None
        return self._program

    def _build_program(self, text: str):
        from ..scenario.motor_program import program_from_toml

        try:
            return program_from_toml(text, drive_velocity=self.param("velocity"))
        except ImportError as exc:  # unit strings without pint in the FMU host
            raise ParameterError(
                "program", text, "SI numbers", valid_label="values",
                requirement=f"needs {exc.name or 'a package'} for unit strings, which this "
                            "FMU host lacks: write SI numbers (e.g. amplitude = 1e-09)") from None

    def _program_time(self, program, t: float) -> float:
        """``t``, or the program breakpoint within BREAKPOINT_SNAP of it."""
        times = program.times
        k = int(times.searchsorted(t))
        tol = BREAKPOINT_SNAP * max(1.0, abs(t))
        for j in (k - 1, k):
            if 0 <= j < times.size and abs(float(times[j]) - t) <= tol:
                return float(times[j])
        return t

    def _drive_velocity(self) -> float:
        if self._stopped():
            return 0.0
        dt = self.param("velocity_averaging")
        if dt > 0.0:  # the mean over [t, t + dt]: exact positions at the next point
            t = self.time
            t_hi = min(t + dt, max(t, self.param("stop_time")))
            return (self._position(t_hi) - self._position(t)) / dt
        program = self._motor_program()
        if program is not None:
            t = self.time - self.start_time
            return (program.segment_velocity(self._program_time(program, t))
                    + program.oscillation_velocity(t))
        v, ramp = self.param("velocity"), self.param("ramp_time")
        if ramp > 0.0:
            return v * min(1.0, max(0.0, (self.time - self.start_time) / ramp))
        return v

    def _position(self, t: float) -> float:
        """Motor displacement at time ``t`` of the motor's law (program, or velocity/ramp)."""
        tau = t - self.start_time
        program = self._motor_program()
        if program is not None:
            return program.position(tau)
        v, ramp = self.param("velocity"), self.param("ramp_time")
        if ramp > 0.0 and tau < ramp:
            return v * max(tau, 0.0) ** 2 / (2.0 * ramp)
        if ramp > 0.0:
            return v * (tau - 0.5 * ramp)
        return v * tau

    def _motor_position(self) -> float:
        if not math.isnan(self._x_stop):
            return self._x_stop
        return self._position(self.time)

    # -- guarded-slave hooks -----------------------------------------------------------------------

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
        dt = self.param("velocity_averaging")
        if not 0.0 <= dt < float("inf"):
            raise ParameterError("velocity_averaging", dt, "[0, inf)", unit="s",
                                 requirement="must be >= 0 s and finite (0: the velocity at "
                                             "the communication point)")
        text = self.param("program")
        self._program_text, self._program = text, None
        if text.strip():
            if tr != 0.0:
                raise ParameterError("ramp_time", tr, "[0, 0]", unit="s",
                                     requirement="must be 0 s with a program (a ramp is not "
                                                 "a piecewise-linear motor program: give it "
                                                 "as segments)")
            self._program = self._build_program(text)  # errors name "program: <key>"
        self._latched = False
        self._x_stop = math.nan

    def _step(self, t_end: float) -> None:
        if not self._latched:
            if self._stopped():  # stopped at the start of the step (request or stop time)
                self._x_stop = self._position(self.time)
                self._latched = True
            elif t_end >= self.param("stop_time"):
                # where the drainage FMU's motor is now: held at the sampled velocity it ran
                # to t_end; with the averaged velocity it stopped at stop_time
                t_x = t_end
                if self.param("velocity_averaging") > 0.0:
                    t_x = max(self.time, self.param("stop_time"))
                self._x_stop = self._position(t_x)
                self._latched = True

    def _extra_state(self):
        return {"latched": self._latched, "x_stop": self._x_stop}

    def _restore_extra_state(self, state) -> None:
        self._latched = bool(state["latched"])
        self._x_stop = float(state["x_stop"])
