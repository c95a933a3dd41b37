"""The motor's drive: its position and velocity in time, piecewise linear plus an oscillation.

``X_m(t) = x_seg + V_eff (t - t_seg) + a sin(w t + phi)`` (positive = towards the coating):
the current segment starts at ``(t_seg, x_seg)``; ``V_eff`` is the drive velocity, 0 while the
motor is stopped; the oscillation (``protocol.oscillation``) is smooth and needs no restart. A
change of the velocity or of the stop flag starts a new segment, a discontinuity the
integrator restarts from (the jump is returned).
"""

from __future__ import annotations

import math

import numpy as np


class MotorDrive:
    """The motor program's current segment (mutable: the FMU and the protocol loop set it)."""

    def __init__(self, protocol):
        """A motor program (segments, a trajectory) starts at its first segment's velocity and
        sets the speed scale by its fastest one, so that a one-segment program is the
        shorthand step for step (``protocol.drive_velocity`` is then the unused default)."""
        speed = abs(float(protocol.drive_velocity))
        if getattr(protocol, "program_kind", "constant") != "constant":
            from ..scenario.motor_program import motor_program_for

            program = motor_program_for(protocol)
            self.velocity = float(program.segment_velocity(0.0))
            speed = float(np.max(np.abs(program.velocities)))
        else:
            self.velocity = float(protocol.drive_velocity)
        #: the fastest drive speed of the protocol (m/s): the scale of the step and tolerances
        self.speed = speed
        osc = getattr(protocol, "oscillation", None)
        # (amplitude a, angular frequency w, phase): X_m += a sin(w t + phase)
        self.oscillation = (None if osc is None else
                            (float(osc.amplitude), float(osc.angular_frequency),
                             float(osc.phase)))
        self.stopped = False
        self.t_seg = 0.0
        self.x_seg = 0.0

    def effective_velocity(self) -> float:
        """The current segment's motor velocity (0 while stopped; no oscillation)."""
        return 0.0 if self.stopped else self.velocity

    def velocity_at(self, t: float) -> float:
        """``dX_m/dt``: the segment's velocity plus the oscillation's ``a w cos(w t + phi)``."""
        if self.oscillation is None:
            return self.effective_velocity()
        a, w, phi = self.oscillation
        return self.effective_velocity() + a * w * math.cos(w * t + phi)

    def oscillation_at(self, t: float) -> float:
        """The oscillation's part of the motor position, ``a sin(w t + phi)`` (0 without)."""
        if self.oscillation is None:
            return 0.0
        a, w, phi = self.oscillation
        return a * math.sin(w * t + phi)

    def position(self, t: float) -> float:
        """Motor displacement ``X_m(t) = int_0^t V dt`` (positive = towards the coating),
        plus the oscillation ``a sin(w t + phi)``."""
        x = self.x_seg + self.effective_velocity() * (t - self.t_seg)
        if self.oscillation is None:
            return x
        return x + self.oscillation_at(t)

    def oscillation_speed(self) -> float:
        """``a w``, the oscillation's velocity amplitude (0 without)."""
        return 0.0 if self.oscillation is None else self.oscillation[0] * self.oscillation[1]

    def set_velocity(self, v: float, t: float) -> float:
        """New drive velocity ``v`` (m/s) from ``t`` on; returns the jump of the effective
        velocity (0: no discontinuity)."""
        v = float(v)
        if not math.isfinite(v):
            raise ValueError(f"drive_velocity = {v} m/s is invalid: must be finite")
        if v == self.velocity:
            return 0.0
        self.x_seg = self.position(t)
        self.t_seg = t
        jump = abs(v - self.velocity) if not self.stopped else 0.0
        self.velocity = v
        return jump

    def set_stopped(self, stopped: bool, t: float) -> float:
        """Halt (True) or release (False) the motor at ``t``; returns the velocity jump."""
        if not isinstance(stopped, (bool, np.bool_)):
            raise TypeError(f"motor_stop = {stopped!r} is invalid: must be a bool")
        stopped = bool(stopped)
        if stopped == self.stopped:
            return 0.0
        self.x_seg = self.position(t)
        self.t_seg = t
        self.stopped = stopped
        return abs(self.velocity) if self.velocity != 0.0 else 0.0

    def get_state(self) -> dict[str, np.ndarray]:
        """The segment as numpy arrays (:meth:`set_state` restores it)."""
        return {"V": np.array(self.velocity), "stopped": np.array(self.stopped),
                "t_seg": np.array(self.t_seg), "x_seg": np.array(self.x_seg)}

    def set_state(self, st: dict[str, np.ndarray]) -> None:
        self.velocity = float(st["V"])
        self.stopped = bool(st["stopped"])
        self.t_seg = float(st["t_seg"])
        self.x_seg = float(st["x_seg"])
