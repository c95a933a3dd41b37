"""Parameter table of the SoftContactDrainage FMU (both FMI versions): the scenario's dotted
keys with FMI types, units, ranges and what 0 means where FMI has no "none"."""

from __future__ import annotations

import math
import traceback
import weakref
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["DRAINAGE_PARAMETER_SECTIONS", "NEVER", "UNIT_DEFINITIONS", "GuardedValuesMixin",
           "drainage_parameters", "drainage_scenario"]

#: SI units used by the FMUs, as ``BaseUnit`` exponents (FMI 2.0 and 3.0).
UNIT_DEFINITIONS: dict[str, dict[str, int]] = {
    "1": {},
    "s": {"s": 1},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "Pa": {"kg": 1, "m": -1, "s": -2},
    "Pa.s": {"kg": 1, "m": -1, "s": -1},
    "kg": {"kg": 1},
    "J": {"kg": 1, "m": 2, "s": -2},
    "V": {"kg": 1, "m": 2, "s": -3, "A": -1},
    "K": {"K": 1},
    "mol/m3": {"mol": 1, "m": -3},
}

#: Sentinel for "never" (stop time, stop force). A finite number validates everywhere and
#: survives every master and SSP parameter file; an XML ``INF`` does not.
NEVER = 1e300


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


class GuardedValuesMixin:
    """The guarded parameter and input values of a slave (FMI 2.0 and 3.0 adapters alike):
    ``fixed`` parameters refuse a change after initialisation, inputs refuse non-finite
    reals. :meth:`_reset_slave_values` sets up what it expects besides a
    ``_coerce(name, value)``."""

    def _reset_slave_values(self) -> None:
        """The adapter's bookkeeping at instantiation: times, the failure state, the values
        and the declared interface (filled by ``add_parameter``/``add_input``/...)."""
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
        #: output -> the inputs it depends on directly (written as ``dependencies``)
        self._dependencies: dict[str, tuple[str, ...]] = {}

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

    def _weak(self) -> Any:
        """A weak proxy of this instance, for the getters and setters its variables keep:
        closures over ``self`` would put the instance in reference cycles, which only the
        cyclic garbage collector frees, so an instance (its solver, its N x N matrices) would
        outlive ``fmi2FreeInstance``, where pythonfmu drops its one reference."""
        return weakref.proxy(self)

    def _weak_getter(self, getter: Callable[[], Any]) -> Callable[[], Any]:
        """``getter``, or, if it is a bound method of this instance, a call of it through a
        weak reference (same reason as :meth:`_weak`)."""
        if getattr(getter, "__self__", None) is not self:
            return getter
        method = weakref.WeakMethod(getter)
        return lambda: method()()

    def _start_at(self, start_time: float) -> None:
        """The body of setting up the experiment: its (finite) start time."""
        if not math.isfinite(float(start_time)):
            raise ValueError(f"start time {start_time!r} is not finite")
        self.start_time = float(start_time)
        self.time = self.start_time

    def _finish_initialization(self) -> None:
        """The body of leaving initialisation mode: the adapter's ``_initialize`` at the
        start time, refused for an instance that already failed."""
        if self.failure is not None:
            raise RuntimeError(f"instance already failed: {self.failure.splitlines()[0]}")
        self.time = self.start_time
        self._initialize()
        self.initialized = True

    def _guard(self, what: str, func: Callable[[], Any]) -> bool:
        """Run an FMI callback's body; an exception becomes the adapter's ``fail`` (logged with
        its traceback, the instance failed) and ``False``, never an escape into the host."""
        try:
            func()
            return True
        except Exception as exc:
            self.fail(f"{what} failed: {type(exc).__name__}: {exc}", traceback.format_exc())
            return False

    def input(self, name: str) -> Any:
        return self._inputs[name]
