"""Interface declaration of the drainage-model FMUs: variables with unit/min/max, guarded
parameter and input values, and a Reference-FMUs style model description.

pythonfmu 0.7.0's FMI 2.0 ``Real`` has no ``unit``, ``min`` or ``max`` and its model description
lacks ``UnitDefinitions`` and ``InitialUnknowns`` (``fmpy validate`` refuses it): the variable
classes and :meth:`SlaveInterfaceMixin.to_xml` add them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import (
    Boolean,
    Fmi2Causality,
    Fmi2Initial,
    Fmi2Variability,
    Integer,
    Real,
    String,
)

from .fmu_parameters import UNIT_DEFINITIONS, GuardedValuesMixin

__all__ = ["UNIT_DEFINITIONS", "IntegerVariable", "RealVariable", "SlaveInterfaceMixin"]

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



_TYPE_NAMES = {"Real": float, "Integer": int, "Boolean": bool, "String": str}


class SlaveInterfaceMixin(GuardedValuesMixin):
    """Parameters (``fixed``), inputs and outputs of a pythonfmu slave, their guarded values
    and the model description. Expects ``_params``, ``_inputs``, ``_kinds``, ``_outputs``,
    ``_dependencies`` and ``initialized``/``failure`` set by the slave's ``__init__``."""

    # -- interface declaration ----------------------------------------------------------------

    def add_parameter(self, name: str, kind: str, start: Any, description: str, *,
                      unit: str | None = None, min: float | None = None,
                      max: float | None = None) -> None:
        """A ``fixed`` parameter: settable until ``fmi2ExitInitializationMode``."""
        self._params[name] = _TYPE_NAMES[kind](start)
        self._kinds[name] = kind
        me = self._weak()
        self._register(name, kind, description, unit, min, max,
                       causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed,
                       initial=Fmi2Initial.exact,
                       getter=lambda: me._params[name],
                       setter=lambda value: me._set_parameter(name, value))

    def add_input(self, name: str, kind: str, start: Any, description: str, *,
                  unit: str | None = None) -> None:
        """A continuous (Real) or discrete (Boolean/Integer) input; NaN/inf are refused."""
        self._inputs[name] = _TYPE_NAMES[kind](start)
        self._kinds[name] = kind
        variability = Fmi2Variability.continuous if kind == "Real" else Fmi2Variability.discrete
        me = self._weak()
        self._register(name, kind, description, unit, None, None,
                       causality=Fmi2Causality.input, variability=variability,
                       initial=None,
                       getter=lambda: me._inputs[name],
                       setter=lambda value: me._set_input(name, value))

    def add_output(self, name: str, kind: str, getter: Callable[[], Any], description: str, *,
                   unit: str | None = None, depends_on: Iterable[str] = ()) -> None:
        """An output computed by ``getter``; ``depends_on`` lists the inputs it depends on
        directly (within the same communication point), written as ``dependencies``."""
        depends_on = tuple(depends_on)
        getter = self._weak_getter(getter)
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
            me = self._weak()

            def read() -> Any:
                return math.nan if me.failure is not None else getter()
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
