"""Exceptions for invalid input: which parameter, which value, which range.

Every error raised for bad user input is a :class:`ParameterError` (a :class:`ValueError`), so
callers can catch one type. Its message is a single line, e.g.::

    coating.thickness = -5e-05 m is invalid: must be > 0 m (valid range (0, inf))

and the pieces are available as attributes: ``name`` (dotted, e.g. ``"coating.thickness"``),
``value`` (what was given), ``valid`` (text of the valid range or set of values).
:class:`ScenarioFileError` is the subclass for problems with a scenario file itself (malformed
TOML, unknown tables or keys, a value of the wrong type).
"""

from __future__ import annotations

import math
import numbers
from typing import Any

__all__ = ["ParameterError", "ScenarioFileError", "format_value"]


def format_value(value: Any, unit: str = "") -> str:
    """Short, unambiguous text for ``value`` in an error message (``repr`` precision)."""
    if isinstance(value, bool) or value is None:
        text = repr(value)
    elif isinstance(value, float):
        text = "nan" if math.isnan(value) else repr(float(value))
    elif isinstance(value, int):
        text = str(int(value))
    elif isinstance(value, str):
        text = repr(value)
    elif isinstance(value, (tuple, list)):
        text = "[" + ", ".join(format_value(v) for v in value) + "]"
    else:
        try:
            text = repr(float(value))
        except (TypeError, ValueError):
            text = repr(value)
    if unit and isinstance(value, numbers.Real) and not isinstance(value, bool):
        text = f"{text} {unit}"
    return _one_line(text)


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


class ParameterError(ValueError):
    """An invalid parameter value.

    Parameters
    ----------
    name:
        Dotted parameter name, e.g. ``"coating.thickness"``.
    value:
        The offending value as given (SI number, string, ...).
    valid:
        Text of the valid range or of the valid values, e.g. ``"(0, inf)"``.
    valid_label:
        Word after "valid" in the message: ``"range"`` (default) or ``"values"``.
    requirement:
        What the value must satisfy, e.g. ``"must be > 0 m"``; default ``"must be in <valid>"``.
    unit:
        SI unit appended to a numeric value in the message.
    message:
        Full message text, replacing the generated one (used by :class:`ScenarioFileError`).
    source:
        File the value came from; prefixed to the message as ``"<source>: "``.
    """

    def __init__(
        self,
        name: str,
        value: Any = None,
        valid: str = "",
        *,
        requirement: str | None = None,
        unit: str = "",
        message: str | None = None,
        source: str | None = None,
        valid_label: str = "range",
    ) -> None:
        self.name = name
        self.value = value
        self.valid = valid
        self.requirement = requirement
        self.unit = unit
        self.valid_label = valid_label
        self.source = source
        self._message = message
        if message is None:
            req = requirement if requirement is not None else f"must be in {valid}"
            message = f"{name} = {format_value(value, unit)} is invalid: {req}"
            if valid:
                message += f" (valid {valid_label} {valid})"
        message = _one_line(message)
        if source:
            message = f"{source}: {message}"
        self.message = message
        super().__init__(message)

    def with_source(self, source: str) -> ParameterError:
        """The same error, with ``source`` (a file name) prefixed to the message."""
        if self.source:
            return self
        return type(self)._rebuild(self._state(), source)

    # ------------------------------------------------------------------ pickling / copying
    def _state(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "value": self.value,
            "valid": self.valid,
            "requirement": self.requirement,
            "unit": self.unit,
            "message": self._message,
            "valid_label": self.valid_label,
        }

    @classmethod
    def _rebuild(cls, state: dict[str, Any], source: str | None) -> ParameterError:
        err = ParameterError.__new__(cls)
        ParameterError.__init__(err, **state, source=source)
        return err

    def __reduce__(self):  # keeps the attributes through multiprocessing / pickle
        return (type(self)._rebuild, (self._state(), self.source))

    def __str__(self) -> str:
        return self.message


class ScenarioFileError(ParameterError):
    """A malformed scenario file or mapping: TOML syntax, unknown key, wrong type.

    ``name`` is the offending key (dotted, e.g. ``"coating.thicknes"``) or the file name.
    """

    def __init__(
        self,
        name: str,
        message: str | None = None,
        *,
        value: Any = None,
        valid: str = "",
        requirement: str | None = None,
        unit: str = "",
        source: str | None = None,
    ) -> None:
        super().__init__(
            name,
            value,
            valid,
            requirement=requirement,
            unit=unit,
            message=message,
            source=source,
        )
