"""Helpers of the built-FMU tests: the direct-solver reference driven exactly like the
drainage FMU, an fmpy slave wrapper with captured logs, and small numeric utilities."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from drainage_model.cosim.fmi_support import drainage_parameters, drainage_scenario

#: A coarser grid for the comparisons that do not need the default (wall time).
COARSE = {"numerics.radial_nodes": 80, "numerics.rtol": 1e-5}

#: Outputs compared between the drainage FMU and the direct solver.
DRAINAGE_OUTPUTS = ("central_gap", "hydrodynamic_force", "surface_force", "spring_deflection",
                    "separation",
                    "minimum_gap", "minimum_gap_radius", "central_deformation")


def drainage_values(overrides: dict | None = None) -> dict:
    """The drainage FMU's parameter values (defaults = Fig. 4b) with ``overrides``."""
    values = {p["name"]: p["start"] for p in drainage_parameters()}
    values.update(overrides or {})
    return values


class DirectDrainage:
    """The direct solver driven exactly as SoftContactDrainage drives it.

    Same scenario (:func:`drainage_scenario`), same calls: ``set_motor_stop`` once at
    initialisation, then per step ``set_drive_velocity``/``set_motor_stop`` (no-ops when
    unchanged) and ``advance_to(t + h)`` with the FMU's own arithmetic for the end time.
    """

    def __init__(self, values: dict, drive_velocity: float = 62e-9, motor_stop: bool = False):
        from drainage_model.solver.stepper import DrainageSolver

        self.solver = DrainageSolver.planned(drainage_scenario(values, drive_velocity))
        self.solver.set_motor_stop(motor_stop)
        self.velocity = drive_velocity
        self.motor_stop = motor_stop
        self.time = 0.0

    def do_step(self, t: float, h: float) -> None:
        assert abs(t - self.time) <= 1e-9 * max(1.0, abs(t))  # as the FMU checks
        self.solver.set_drive_velocity(self.velocity)
        self.solver.set_motor_stop(self.motor_stop)
        self.solver.advance_to(t + h)
        self.time = t + h

    def outputs(self) -> dict[str, float]:
        o = self.solver.outputs()
        return {name: getattr(o, name) for name in DRAINAGE_OUTPUTS}

    def run(self, times, motor_stop_at: float | None = None) -> dict[str, np.ndarray]:
        """Outputs at ``times`` (communication points); the motor stops at the first point
        ``>= motor_stop_at`` (as a Boolean input applied at that communication point)."""
        rows = [self.outputs()]
        for k in range(len(times) - 1):
            if motor_stop_at is not None and times[k] >= motor_stop_at:
                self.motor_stop = True
            self.do_step(float(times[k]), float(times[k + 1] - times[k]))
            rows.append(self.outputs())
        return {name: np.array([r[name] for r in rows]) for name in DRAINAGE_OUTPUTS}


def max_rel_diff(a, b) -> float:
    """``max |a - b| / max |b|`` (normalised by the largest magnitude of the reference)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = np.max(np.abs(b))
    return float(np.max(np.abs(a - b)) / scale) if scale > 0 else float(np.max(np.abs(a - b)))


class Slave:
    """An fmpy ``FMU2Slave`` with name-based get/set and captured log messages."""

    def __init__(self, path: Path, name: str = "instance", logging: bool = True):
        from fmpy import calloc, extract, free, read_model_description
        from fmpy.fmi2 import (
            FMU2Slave,
            fmi2CallbackAllocateMemoryTYPE,
            fmi2CallbackFreeMemoryTYPE,
            fmi2CallbackFunctions,
            fmi2CallbackLoggerTYPE,
        )

        self.unzipdir = extract(str(path))
        md = read_model_description(self.unzipdir)
        self.vars = {v.name: v for v in md.modelVariables}
        self.messages: list[tuple[int, str]] = []

        def logger(env, instance, status, category, message):
            self.messages.append((int(status), message.decode("utf-8", "replace")))

        self._logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging)
        if logging:
            self.fmu.setDebugLogging(True, [])

    def start(self, parameters: dict | None = None, inputs: dict | None = None) -> Slave:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**(parameters or {}), **(inputs or {}))
        self.fmu.exitInitializationMode()
        return self

    def set(self, **values) -> None:
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Real":
                self.fmu.setReal([v.valueReference], [float(value)])
            elif v.type == "Integer":
                self.fmu.setInteger([v.valueReference], [int(value)])
            elif v.type == "Boolean":
                self.fmu.setBoolean([v.valueReference], [bool(value)])
            else:
                self.fmu.setString([v.valueReference], [str(value)])

    def get(self, name: str):
        v = self.vars[name]
        if v.type == "Real":
            return self.fmu.getReal([v.valueReference])[0]
        if v.type == "Integer":
            return self.fmu.getInteger([v.valueReference])[0]
        if v.type == "Boolean":
            return bool(self.fmu.getBoolean([v.valueReference])[0])
        return self.fmu.getString([v.valueReference])[0].decode()

    def reals(self, names) -> list[float]:
        return self.fmu.getReal([self.vars[n].valueReference for n in names])

    def step_status(self, t: float, h: float) -> int:
        """``fmi2DoStep`` status (0 = OK, 2 = discard, 4 = fatal) without raising."""
        return call_status(self.fmu.doStep, t, h)

    def start_status(self, parameters: dict | None = None, inputs: dict | None = None) -> int:
        """:meth:`start` returning the ``fmi2ExitInitializationMode`` status instead of
        raising (a bad parameter gives 4, ``fmi2Fatal``)."""
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**(parameters or {}), **(inputs or {}))
        return call_status(self.fmu.exitInitializationMode)

    def errors(self) -> list[str]:
        return [m for s, m in self.messages if s >= 3]

    def close(self) -> None:
        try:
            self.fmu.terminate()
        except Exception:
            pass
        self.fmu.freeInstance()
        shutil.rmtree(self.unzipdir, ignore_errors=True)


def call_status(func, *args) -> int:
    """FMI status of the fmpy call ``func(*args)`` (0 = OK) without raising."""
    from fmpy.fmi1 import FMICallException

    try:
        func(*args)
        return 0
    except FMICallException as exc:
        return exc.status


def fit_order(steps, errors) -> float:
    """Least-squares slope of log(error) against log(step)."""
    return float(np.polyfit(np.log(steps), np.log(errors), 1)[0])
