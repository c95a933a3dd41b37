"""Quantities with units: parse user input to SI floats, print SI floats in user units.

Scenario files give quantities as strings such as ``"54 um"``, ``"1.05 MPa"``, ``"0.2 Pa*s"``,
``"62 nm/s"``, ``"165.3 N/m"``, ``"50 s"``, ``"4e-19 J"``, ``"-50 mV"``, ``"1 mM"`` (millimolar,
1 mol/m^3); a bare number is taken as SI. Parsing uses `pint <https://pint.readthedocs.io>`_; the
unit registry is created on first use (it takes about half a second) and cached, so importing this
module is cheap and no registry exists at import. Temperatures may be given in offset units:
``"25 degC"`` is 298.15 K (the registry converts offset units to kelvin; a bare number is kelvin).

Fast path: building pint's registry costs 0.6-0.8 s per process, more than a whole run of most
scenario files, so ``"<number> <unit>"`` with a unit of :data:`FAST_UNITS` (the SI units and
their usual prefixes that scenario files use) of the expected dimension is converted by the
table, ``magnitude x factor`` rounded to 15 significant digits exactly as the pint path rounds
it (the factors are exact decimal powers, or ``pi/180``, 60, 3600); everything else (offset
temperatures, compound or unusual units, a wrong dimension and its error message) goes to pint.
tests/scenario/test_units_fast_path.py checks the table against pint, value for value.
"""

from __future__ import annotations

import functools
import math
import numbers
import re
from typing import Any

from .errors import ParameterError

__all__ = ["DIMENSIONS", "EXAMPLES", "FAST_UNITS", "to_si", "format_quantity", "unit_factor"]

#: Physical dimension name -> SI unit expression.
DIMENSIONS: dict[str, str] = {
    "length": "m",
    "pressure": "Pa",
    "viscosity": "Pa*s",
    "velocity": "m/s",
    "stiffness": "N/m",
    "time": "s",
    "force": "N",
    "mass": "kg",
    "energy": "J",
    "potential": "V",
    "concentration": "mol/m^3",
    "temperature": "K",
    "dimensionless": "",
}

#: An example quantity string per dimension (used in error messages and docs).
EXAMPLES: dict[str, str] = {
    "length": "'54 um'",
    "pressure": "'1.05 MPa'",
    "viscosity": "'0.2 Pa*s'",
    "velocity": "'62 nm/s'",
    "stiffness": "'165.3 N/m'",
    "time": "'50 s'",
    "force": "'1 mN'",
    "mass": "'0.29 g'",
    "energy": "'4e-19 J'",
    "potential": "'-50 mV'",
    "concentration": "'1 mM'",
    "temperature": "'25 degC'",
    "dimensionless": "0.5",
}

# SI factor of the units the CLI prints, so that printing never needs pint.
_FACTORS: dict[str, float] = {
    "m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "nm": 1e-9,
    "N": 1.0, "mN": 1e-3, "uN": 1e-6, "µN": 1e-6, "nN": 1e-9,
    "Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "Pa*s": 1.0, "mPa*s": 1e-3,
    "s": 1.0, "ms": 1e-3, "min": 60.0,
    "m/s": 1.0, "um/s": 1e-6, "µm/s": 1e-6, "nm/s": 1e-9, "N/m": 1.0,
    "kg": 1.0, "g": 1e-3, "mg": 1e-6,
    "J": 1.0, "zJ": 1e-21, "J/m^2": 1.0, "mJ/m^2": 1e-3,
    "V": 1.0, "mV": 1e-3,
    "mol/m^3": 1.0, "M": 1e3, "mM": 1.0, "uM": 1e-3, "µM": 1e-3,
    "K": 1.0,
}

def _fast_units() -> dict[str, tuple[float, str]]:
    """unit text -> (SI factor, SI unit expression) for the fast path (module doc)."""
    prefixes = {"": 1.0, "k": 1e3, "M": 1e6, "G": 1e9, "c": 1e-2, "m": 1e-3, "u": 1e-6,
                "µ": 1e-6, "n": 1e-9, "p": 1e-12, "f": 1e-15}
    small = ("", "m", "u", "µ", "n")
    table: dict[str, tuple[float, str]] = {}

    def add(names, base: str, si: str, scale: float = 1.0) -> None:
        for p in names:
            table[p + base] = (prefixes[p] * scale, si)

    add(("", "k", "c", "m", "u", "µ", "n", "p", "f"), "m", "m")
    add(("", "m", "u", "µ", "n", "p"), "s", "s")
    table.update({"min": (60.0, "s"), "h": (3600.0, "s")})
    add(("", "k", "M", "G"), "Pa", "Pa")
    add(("", "m"), "Pa*s", "Pa*s")
    add(("", "m", "u", "µ", "n"), "N", "N")
    add(small, "N/m", "N/m")
    add(("", "k", "m", "u", "µ"), "g", "kg", 1e-3)
    add(("", "m", "u", "µ", "n", "p", "f"), "J", "J")
    table["zJ"] = (1e-21, "J")
    add(("", "m", "u", "µ"), "V", "V")
    add(("", "m", "u", "µ", "n"), "M", "mol/m^3", 1e3)
    table["mol/m^3"] = (1.0, "mol/m^3")
    table["K"] = (1.0, "K")
    add(("", "k", "m"), "Hz", "Hz")
    table.update({"rad": (1.0, "rad"), "deg": (math.pi / 180.0, "rad")})
    for length in ("m", "mm", "um", "µm", "nm"):
        table[length + "/s"] = (table[length][0], "m/s")
    return table


#: Units converted without pint (module doc): unit text -> (SI factor, SI unit expression).
FAST_UNITS: dict[str, tuple[float, str]] = _fast_units()
_QUANTITY = re.compile(r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S+)")


def _fast_si(text: str, si: str) -> float | None:
    """``text`` in SI by :data:`FAST_UNITS`, or None where pint must decide."""
    m = _QUANTITY.fullmatch(text)
    if m is None:
        return None
    entry = FAST_UNITS.get(m.group(2))
    if entry is None or entry[1] != si:
        return None
    magnitude = float(m.group(1)) * entry[0]
    if m.group(2) != si and math.isfinite(magnitude):
        magnitude = float(f"{magnitude:.15g}")  # as the pint path rounds (to_si)
    return magnitude


_INFINITIES = {"inf": math.inf, "+inf": math.inf, "infinity": math.inf, "+infinity": math.inf,
               "-inf": -math.inf, "-infinity": -math.inf}


@functools.lru_cache(maxsize=1)
def _registry():
    import pint

    # "25 degC" is an absolute temperature (298.15 K), not an error: offset units are
    # converted to their base unit when multiplied by the magnitude
    return pint.UnitRegistry(autoconvert_offset_to_baseunit=True)


def _si_unit(dimension: str) -> tuple[str, str]:
    """(dimension label, SI unit expression) for a dimension name or a unit expression."""
    if dimension in DIMENSIONS:
        return dimension, DIMENSIONS[dimension]
    return dimension, dimension


def to_si(value: Any, dimension: str, name: str) -> float:
    """Convert ``value`` to an SI float.

    ``value`` is a number (taken as SI) or a string: a quantity with units (``"54 um"``), a bare
    number (SI), or ``"inf"``. ``dimension`` is a key of :data:`DIMENSIONS` (``"length"``,
    ``"pressure"``, ``"viscosity"``, ``"velocity"``, ``"stiffness"``, ``"time"``, ``"force"``,
    ``"mass"``, ``"energy"``, ``"potential"``, ``"concentration"``, ``"temperature"``,
    ``"dimensionless"``) or an SI unit expression (``"m"``). ``name`` is the dotted parameter
    name used in errors.

    Values converted from another unit are rounded to 15 significant digits, so that
    ``"19.1 mm"`` gives exactly ``0.0191`` (not ``0.019100000000000002``).

    Raises :class:`ParameterError` for an unparsable string, a wrong physical dimension (e.g.
    ``"54 Pa"`` for a length) or a value that is neither number nor string. Range checks are
    not done here (the parameter dataclasses do them).
    """
    label, si = _si_unit(dimension)
    if label == "dimensionless":
        expected = "plain numbers"
        wanted = "a dimensionless number"
    else:
        example = EXAMPLES.get(label, repr(f"1 {si}"))
        expected = f"{label} quantities such as {example}, or numbers in {si}"
        wanted = f"a {label}"
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, str)):
        raise ParameterError(name, value, expected, valid_label="values",
                             requirement="must be a number or a quantity string")
    if isinstance(value, numbers.Real):
        return float(value)
    text = value.strip()
    if text.lower() in _INFINITIES:
        return _INFINITIES[text.lower()]
    try:
        return float(text)
    except ValueError:
        pass
    fast = _fast_si(text, si) if si else None
    if fast is not None:
        return fast
    ureg = _registry()
    try:
        quantity = ureg.Quantity(text)
    except Exception as exc:  # pint raises many types (undefined unit, syntax, ...)
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ParameterError(name, value, expected, valid_label="values",
                             requirement=f"cannot be parsed as a quantity ({reason})") from None
    if not isinstance(quantity, ureg.Quantity):  # e.g. a plain number from an expression
        return float(quantity)
    target = ureg.Quantity(1.0, si) if si else ureg.Quantity(1.0)
    if quantity.dimensionality != target.dimensionality:
        got = _dimension_text(quantity.dimensionality)
        want = f" {_dimension_text(target.dimensionality)}, SI unit {si}" if si else ""
        raise ParameterError(
            name, value, expected, valid_label="values",
            requirement=f"has dimension {got}, expected {wanted}{want}",
        )
    magnitude = float(quantity.to(target.units).magnitude)
    if quantity.units != target.units and math.isfinite(magnitude):
        magnitude = float(f"{magnitude:.15g}")
    return magnitude


def _dimension_text(dimensionality: Any) -> str:
    text = str(dimensionality)
    return "[dimensionless]" if text in ("", "dimensionless") else text


def unit_factor(unit: str) -> float:
    """SI value of one ``unit`` (``unit_factor("um") == 1e-6``); pint only for units the CLI
    does not print."""
    return _unit_factor(unit)


def _unit_factor(unit: str) -> float:
    if unit in _FACTORS:
        return _FACTORS[unit]
    if unit in FAST_UNITS:
        return FAST_UNITS[unit][0]
    ureg = _registry()
    return float(ureg.Quantity(1.0, unit).to_base_units().magnitude)


def _display_unit(unit: str) -> str:
    if unit.startswith("u") and len(unit) > 1 and unit[1] in "mNsPM":
        return "µ" + unit[1:]
    return unit


def format_quantity(value_si: float | None, unit: str, digits: int = 4) -> str:
    """Format an SI value in ``unit`` with ``digits`` significant digits, e.g.
    ``format_quantity(1.2345e-7, "nm") == "123.5 nm"``, ``format_quantity(2e-6, "um") ==
    "2.000 µm"``. ``None`` gives ``"none"``; ``inf`` gives ``"inf <unit>"``."""
    shown = _display_unit(unit)
    if value_si is None:
        return "none"
    x = float(value_si)
    if math.isnan(x) or math.isinf(x):
        return f"{x} {shown}".strip()
    mag = x / _unit_factor(unit)
    if mag == 0.0:
        text = f"{0.0:.{max(digits - 1, 0)}f}"
    elif 1e-3 <= abs(mag) < 1e6:
        decimals = max(0, digits - 1 - int(math.floor(math.log10(abs(mag)))))
        text = f"{mag:.{decimals}f}"
    else:
        text = f"{mag:.{max(digits - 1, 0)}e}"
    return f"{text} {shown}".strip()
