"""The motor program of a protocol as a function of time (pure: no solver imports).

A :class:`MotorProgram` is a piecewise-linear motor displacement ``X_p(t)`` (m, positive =
toward the coating, ``X_p(0) = 0``) with breakpoints ``t_0 = 0 < t_1 < ...`` and a constant
velocity from each breakpoint to the next, plus an optional
:class:`~drainage_model.scenario.parameters.Oscillation` on top::

    X(t) = X_p(t) + a sin(omega t + phase),      omega = 2.0 * math.pi * f
    X_p(t) = positions[k] + velocities[k] * (t - times[k]),   times[k] <= t < times[k+1]

The last velocity applies after the last breakpoint (0 = hold). The positions accumulate as a
velocity-driven motor does, ``positions[k+1] = positions[k] + velocities[k] * (times[k+1] -
times[k])``: this is the arithmetic of the stepping solver's motor (``x_seg + V (t - t_seg)``,
restarted at each velocity change), so a solver driven by ``set_drive_velocity`` at the
breakpoints -- directly or through the FMUs, stepped at the breakpoints -- moves the motor
bit for bit like :meth:`MotorProgram.program_position`. At a breakpoint the velocity is the
new segment's (:meth:`MotorProgram.velocity` is the right derivative). An integrator treats
every breakpoint as a discontinuity (restart) and the oscillation as smooth.

:func:`motor_program_for` builds the program of a
:class:`~drainage_model.scenario.parameters.Protocol` from

* the shorthand ``drive_velocity`` + ``motor_stop_time``: ``X = V t``, then ``V t_stop`` (one
  breakpoint at the stop time; none without a stop or with ``V = 0``), exactly today's motion;
* ``segments`` (:func:`~drainage_model.scenario.parameters.segment_breakpoints`); breakpoints
  where the velocity does not change are dropped, and the motor holds after the last segment;
* ``trajectory``, a CSV file read by :func:`read_trajectory_csv`.

Trajectory files (read with :func:`drainage_model.scenario.csv_io.read_csv_table`: a UTF-8
byte-order mark, quoted names, CRLF, ``;`` or tab delimiters, ``#`` comment and blank lines are
accepted): a ``time`` column and a ``position`` (or ``motor_position``) or ``velocity`` (or
``drive_velocity``) column, each with its unit in brackets, ``time [s],position [nm]``, or bare
names with a ``# units: time [s], position [nm]`` comment line (this package's own
``timeseries.csv`` replays as it is). Other columns are ignored. The first time must be 0 and
the times strictly increasing; a position column must start at 0 (``X(0) = 0``) and have at
least 2 rows. ``trajectory_interpolation = "linear"`` (default) uses the position column,
linear between the rows; ``"previous"`` uses the velocity column, each row's velocity held
until the next row (zero-order hold; the last row ends the record). After the last row the
motor holds. Consecutive intervals whose velocities agree to :data:`SLOPE_RTOL` of the largest
speed are merged into one segment (a recorded constant-velocity run is one segment, not a
restart at every row). Every error is a
:class:`~drainage_model.scenario.errors.ParameterError` named ``protocol.trajectory`` whose
message names the file, the line and the value.
"""

from __future__ import annotations

import difflib
import math
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .errors import ParameterError, ScenarioFileError
from .parameters import (
    TRAJECTORY_INTERPOLATIONS,
    Oscillation,
    Protocol,
    segment_breakpoints,
)

__all__ = [
    "PROGRAM_KEYS",
    "SLOPE_RTOL",
    "MotorProgram",
    "Oscillation",
    "motor_program_for",
    "program_from_toml",
    "protocol_from_program_text",
    "read_trajectory_csv",
]

#: Relative agreement (of the largest speed) under which the velocities of consecutive
#: trajectory intervals count as one segment.
SLOPE_RTOL = 1e-9
#: Keys of a program text (:func:`protocol_from_program_text`): the motor keys of [protocol].
PROGRAM_KEYS = ("drive_velocity", "motor_stop_time", "segments", "trajectory",
                "trajectory_interpolation", "oscillation")

_NAME = "protocol.trajectory"
_HEADER = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[(.*)\])?\s*$")
#: column name in the file -> (canonical name, physical dimension)
_COLUMNS = {"time": ("time", "time"), "position": ("position", "length"),
            "motor_position": ("position", "length"), "velocity": ("velocity", "velocity"),
            "drive_velocity": ("velocity", "velocity")}


def _frozen_array(values: Any) -> np.ndarray:
    array = np.array(values, dtype=np.float64).reshape(-1)
    array.setflags(write=False)
    return array


@dataclass(frozen=True, eq=False)
class MotorProgram:
    """Piecewise-linear motor displacement X_p(t) plus an optional oscillation.

    ``times``: breakpoints ``t_0 = 0 < t_1 < ...`` (segment boundaries), float64;
    ``positions``: ``X_p`` at the breakpoints; ``velocities``: the velocity on ``[t_k,
    t_{k+1})``, the last one after the last breakpoint (0 = hold); ``oscillation``: ``a
    sin(omega t + phase)`` added by :meth:`position` and :meth:`velocity`. Arrays are
    read-only; equality compares them exactly.
    """

    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    oscillation: Oscillation | None = field(default=None)

    def __post_init__(self) -> None:
        t = _frozen_array(self.times)
        x = _frozen_array(self.positions)
        v = _frozen_array(self.velocities)
        if not (t.size >= 1 and t.size == x.size == v.size):
            raise ValueError(f"MotorProgram needs equally long, non-empty times, positions "
                             f"and velocities (got {t.size}, {x.size}, {v.size})")
        if t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
            raise ValueError("MotorProgram times must start at 0 and increase strictly")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
            raise ValueError("MotorProgram times, positions and velocities must be finite")
        if self.oscillation is not None and not isinstance(self.oscillation, Oscillation):
            raise TypeError("MotorProgram.oscillation must be an Oscillation or None")
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "positions", x)
        object.__setattr__(self, "velocities", v)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MotorProgram):
            return NotImplemented
        return (np.array_equal(self.times, other.times)
                and np.array_equal(self.positions, other.positions)
                and np.array_equal(self.velocities, other.velocities)
                and self.oscillation == other.oscillation)

    def __hash__(self) -> int:
        return hash((self.times.tobytes(), self.positions.tobytes(),
                     self.velocities.tobytes(), self.oscillation))

    # ------------------------------------------------------------------ evaluation
    def _segment(self, t: float) -> int:
        """Index ``k`` of the segment holding ``t`` (``times[k] <= t``; 0 before 0)."""
        return max(int(np.searchsorted(self.times, t, side="right")) - 1, 0)

    def _each(self, func, t):
        if np.ndim(t):
            return np.array([func(float(x)) for x in np.asarray(t, dtype=float).ravel()]
                            ).reshape(np.shape(t))
        return func(float(t))

    def program_position(self, t: float) -> float:
        """``X_p(t)``, exactly ``positions[k] + velocities[k] * (t - times[k])``."""
        def one(t: float) -> float:
            k = self._segment(t)
            return float(self.positions[k]) + float(self.velocities[k]) * (
                t - float(self.times[k]))
        return self._each(one, t)

    def segment_velocity(self, t: float) -> float:
        """The piecewise-constant program velocity at ``t`` (at a breakpoint: the new
        segment's)."""
        return self._each(lambda t: float(self.velocities[self._segment(t)]), t)

    def oscillation_position(self, t: float) -> float:
        """``a * math.sin(omega * t + phase)`` (0.0 without an oscillation)."""
        osc = self.oscillation
        if osc is None:
            return self._each(lambda t: 0.0, t)
        omega = osc.angular_frequency
        return self._each(lambda t: osc.amplitude * math.sin(omega * t + osc.phase), t)

    def oscillation_velocity(self, t: float) -> float:
        """``a * omega * math.cos(omega * t + phase)`` (0.0 without an oscillation)."""
        osc = self.oscillation
        if osc is None:
            return self._each(lambda t: 0.0, t)
        omega = osc.angular_frequency
        return self._each(
            lambda t: osc.amplitude * omega * math.cos(omega * t + osc.phase), t)

    def position(self, t: float) -> float:
        """``X(t) = X_p(t) + a sin(2 pi f t + phase)``."""
        if self.oscillation is None:
            return self.program_position(t)
        return self.program_position(t) + self.oscillation_position(t)

    def velocity(self, t: float) -> float:
        """``dX/dt`` from the right: :meth:`segment_velocity` (at a breakpoint the new
        segment's) plus :meth:`oscillation_velocity`."""
        if self.oscillation is None:
            return self.segment_velocity(t)
        return self.segment_velocity(t) + self.oscillation_velocity(t)

    def breakpoints(self, t_end: float) -> np.ndarray:
        """The breakpoints strictly inside ``(0, t_end)``, where the velocity jumps."""
        t = self.times
        return t[(t > 0.0) & (t < t_end)].copy()

    @property
    def speed_scale(self) -> float:
        """Largest ``|velocity|`` of the program plus ``a omega`` (m/s; a scale for
        tolerances, 0 for a motor at rest)."""
        speed = float(np.max(np.abs(self.velocities)))
        if self.oscillation is not None:
            speed += self.oscillation.amplitude * self.oscillation.angular_frequency
        return speed


# ------------------------------------------------------------------------------ building
def _from_velocities(times, velocities, oscillation) -> MotorProgram:
    """The program with velocity ``velocities[k]`` from ``times[k]``; breakpoints where the
    velocity does not change are dropped, positions accumulate from 0."""
    keep_t, keep_v = [float(times[0])], [float(velocities[0])]
    for t, v in zip(times[1:], velocities[1:], strict=True):
        if float(v) != keep_v[-1]:
            keep_t.append(float(t))
            keep_v.append(float(v))
    x = [0.0]
    for k in range(1, len(keep_t)):
        x.append(x[-1] + keep_v[k - 1] * (keep_t[k] - keep_t[k - 1]))
    return MotorProgram(np.array(keep_t), np.array(x), np.array(keep_v), oscillation)


def _merged(times: np.ndarray, positions: np.ndarray, velocities: np.ndarray
            ) -> tuple[list[float], list[float]]:
    """Breakpoints and velocities of a trajectory (``velocities[i]`` on ``[times[i],
    times[i+1])``) with runs of velocities that agree to :data:`SLOPE_RTOL` merged: a run's
    velocity is its common value if exactly equal, else its chord ``(x_j - x_i)/(t_j - t_i)``;
    the motor holds from the last row on."""
    n = velocities.size
    tol = SLOPE_RTOL * float(np.max(np.abs(velocities))) if n else 0.0
    bp, vel = [], []
    i = 0
    while i < n:
        j, lo, hi = i, velocities[i], velocities[i]
        while j + 1 < n and max(hi, velocities[j + 1]) - min(lo, velocities[j + 1]) <= tol:
            j += 1
            lo, hi = min(lo, velocities[j]), max(hi, velocities[j])
        v = float(lo) if lo == hi else float(
            (positions[j + 1] - positions[i]) / (times[j + 1] - times[i]))
        bp.append(float(times[i]))
        vel.append(v)
        i = j + 1
    bp.append(float(times[-1]))
    vel.append(0.0)
    return bp, vel


def motor_program_for(protocol: Protocol) -> MotorProgram:
    """The :class:`MotorProgram` of ``protocol`` (see the module docstring): its segments, its
    trajectory (the file is read now; errors as in :func:`read_trajectory_csv`) or the
    shorthand ``drive_velocity`` + ``motor_stop_time``, with its oscillation."""
    osc = protocol.oscillation
    if protocol.segments:
        times, _positions, velocities = segment_breakpoints(protocol.segments)
        return _from_velocities(times, velocities, osc)
    if protocol.trajectory is not None:
        t, x, v = _read_trajectory(protocol.trajectory, protocol.trajectory_interpolation)
        times, velocities = _merged(t, x, v)
        return _from_velocities(times, velocities, osc)
    V, stop = protocol.drive_velocity, protocol.motor_stop_time
    if stop is None:
        return _from_velocities([0.0], [V], osc)
    if stop == 0.0:
        return _from_velocities([0.0], [0.0], osc)
    return _from_velocities([0.0, stop], [V, 0.0], osc)


# ------------------------------------------------------------------------- trajectory files
def _error(message: str, path: str) -> ParameterError:
    return ParameterError(_NAME, path, "a trajectory CSV file", valid_label="values",
                          message=f"{_NAME}: {message}")


def _column_values(table, path: str, index: int, header: str, unit: str, dimension: str
                   ) -> np.ndarray:
    from .csv_io import CsvFormatError
    from .units import to_si

    try:
        factor = to_si(f"1 {unit}", dimension, f"{path}: column {header!r}")
    except ParameterError as exc:
        reason = exc.requirement or str(exc)
        raise _error(f"{path}: column {header!r}: unit [{unit}] {reason} (a {dimension} "
                     f"column)", path) from None
    try:
        raw = table.numbers(index)
    except CsvFormatError as exc:
        raise _error(str(exc), path) from None
    bad = np.flatnonzero(~np.isfinite(raw))
    if bad.size:
        i = int(bad[0])
        raise _error(f"{path}: line {table.lines[i]}, column {header!r}: "
                     f"{table.rows[i][index]!r} is not a finite number (a trajectory needs "
                     "a value on every row)", path)
    return raw * factor


def _read_trajectory(path: str | os.PathLike, interpolation: str = "linear"
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(times, positions, velocities)`` of a trajectory file (SI): the rows' times and
    positions (a velocity column integrated from 0, ``x_{i+1} = x_i + v_i (t_{i+1} - t_i)``)
    and the velocity on each interval between rows (``size - 1`` of them)."""
    from .csv_io import CsvFormatError, comment_units, read_csv_table

    path = os.fspath(path)
    if interpolation not in TRAJECTORY_INTERPOLATIONS:
        raise ParameterError("protocol.trajectory_interpolation", interpolation,
                             " | ".join(repr(c) for c in TRAJECTORY_INTERPOLATIONS),
                             valid_label="values", requirement="must be one of the valid values")
    try:
        table = read_csv_table(path)
    except CsvFormatError as exc:
        raise _error(str(exc), path) from None
    except OSError as exc:
        raise _error(f"{path}: cannot read the file ({exc.strerror or exc})", path) from None
    found: dict[str, tuple[int, str, str | None]] = {}
    for i, text in enumerate(table.names):
        m = _HEADER.match(text)
        if not m or m.group(1) not in _COLUMNS:
            continue  # another column: ignored
        canonical, _dim = _COLUMNS[m.group(1)]
        if canonical in found:
            raise _error(f"{path}: line {table.header_line}: columns "
                         f"{table.names[found[canonical][0]]!r} and {text!r} are both a "
                         f"{canonical} column (keep one)", path)
        found[canonical] = (i, m.group(1), None if m.group(2) is None else m.group(2).strip())
    want = "position" if interpolation == "linear" else "velocity"
    other = "velocity" if want == "position" else "position"
    if "time" not in found:
        raise _error(f"{path}: missing column 'time' (found {list(table.names)}; write e.g. "
                     "'time [s]')", path)
    if want not in found:
        hint = ""
        if other in found:
            choice = "previous" if other == "velocity" else "linear"
            hint = (f"; the file has a {other} column: set protocol.trajectory_interpolation "
                    f"= {choice!r}")
        raise _error(f"{path}: missing column {want!r} (trajectory_interpolation = "
                     f"{interpolation!r} reads a {want} column; found {list(table.names)}"
                     f"{hint})", path)
    units = comment_units(table.comments, _HEADER)
    columns = {}
    for canonical in ("time", want):
        index, bare, unit = found[canonical]
        unit = unit if unit is not None else units.get(bare)
        header = table.names[index]
        if not unit:
            raise _error(f"{path}: no unit for column {header!r}: write it as "
                         f"'{bare} [unit]' (e.g. 'time [s]', 'position [nm]', "
                         "'velocity [nm/s]')", path)
        columns[canonical] = _column_values(table, path, index, header, unit,
                                            _COLUMNS[bare][1])
    t = columns["time"]
    lines = table.lines
    need = 2 if want == "position" else 1
    if t.size < need:
        raise _error(f"{path}: {t.size} data rows; a {want} trajectory needs at least {need}",
                     path)
    t_col = table.names[found["time"][0]]
    if t[0] != 0.0:
        raise _error(f"{path}: line {lines[0]}, column {t_col!r}: the first time is "
                     f"{float(t[0])!r} s; a trajectory starts at t = 0 (the motor start)",
                     path)
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        what = ("repeats the time of line" if steps[i - 1] == 0.0 else "is before the time of "
                "line")
        raise _error(f"{path}: line {lines[i]}, column {t_col!r}: time {float(t[i])!r} s "
                     f"{what} {lines[i - 1]} ({float(t[i - 1])!r} s): times must be strictly "
                     "increasing (a duplicate or non-monotonic time)", path)
    if want == "position":
        x = columns["position"]
        if x[0] != 0.0:
            col = table.names[found["position"][0]]
            raise _error(f"{path}: line {lines[0]}, column {col!r}: the first position is "
                         f"{float(x[0])!r} m; positions are the motor displacement X from the "
                         "start, X(0) = 0 (subtract the first value)", path)
        v = np.diff(x) / steps
        return t, x, v
    v = columns["velocity"][:-1]  # the last row ends the record
    x = np.zeros(t.size)
    for i in range(t.size - 1):
        x[i + 1] = x[i] + v[i] * (t[i + 1] - t[i])
    return t, x, v


def read_trajectory_csv(path: str | os.PathLike, interpolation: str = "linear"
                        ) -> tuple[np.ndarray, np.ndarray]:
    """``(times, positions)`` (s, m) of a recorded trajectory (see the module docstring):
    the rows of a position column (``interpolation="linear"``) or, for ``"previous"``, the
    positions a velocity column reaches at the rows when each row's velocity is held until the
    next. Raises :class:`ParameterError` (name ``protocol.trajectory``) naming the file, the
    line and the value for a missing file or column, a missing or wrong unit, an empty,
    non-numeric or non-finite cell, a first time other than 0, a duplicate or decreasing time,
    a first position other than 0."""
    t, x, _v = _read_trajectory(path, interpolation)
    return t, x


# ------------------------------------------------------------------------- program texts
def protocol_from_program_text(text: str, *, drive_velocity: float = 0.0,
                               source: str = "program") -> Protocol:
    """The :class:`Protocol` of a program text: TOML with the motor keys of ``[protocol]``
    (:data:`PROGRAM_KEYS`), e.g. ``segments = [{velocity = 6.2e-08, duration = 30}, {hold =
    10}]`` and/or ``oscillation = {amplitude = 1e-09, frequency = 10}`` (a ``[protocol]``
    table around them is accepted too). Without ``segments``, ``trajectory`` or
    ``drive_velocity`` the program is the constant ``drive_velocity`` given here (an
    oscillation alone rides on it). Unit strings need pint; a relative ``trajectory`` path is
    resolved against the working directory. Errors are :class:`ParameterError` prefixed with
    ``source``."""
    from .toml_io import scenario_from_dict, tomllib

    if not isinstance(text, str):
        raise ParameterError(source, text, "a TOML text", valid_label="values",
                             requirement="must be a string")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioFileError(source, f"{source}: malformed TOML: {exc}", value=text,
                                valid="TOML with the keys " + ", ".join(PROGRAM_KEYS)) from None
    if set(data) == {"protocol"} and isinstance(data["protocol"], Mapping):
        data = data["protocol"]
    for key in data:
        if key not in PROGRAM_KEYS:
            close = difflib.get_close_matches(str(key), PROGRAM_KEYS, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ScenarioFileError(f"{source}.{key}", f"{source}: unknown key {key!r}{hint} "
                                    f"(valid: {', '.join(PROGRAM_KEYS)})", value=key,
                                    valid=", ".join(PROGRAM_KEYS))
    table = dict(data)
    if not any(k in table for k in ("segments", "trajectory", "drive_velocity")):
        table["drive_velocity"] = float(drive_velocity)
    return scenario_from_dict({"protocol": table}, source=source).protocol


def program_from_toml(text: str, *, drive_velocity: float = 0.0,
                      source: str = "program") -> MotorProgram:
    """:func:`motor_program_for` of :func:`protocol_from_program_text` (the DriveMotor FMU's
    ``program`` parameter)."""
    protocol = protocol_from_program_text(text, drive_velocity=drive_velocity, source=source)
    try:
        return motor_program_for(protocol)
    except ParameterError as exc:  # a trajectory file
        raise exc.with_source(source) from None
