"""Exceptions for invalid input: which parameter, which value, which range.

Every error raised for bad user input is a :class:`ParameterError` (a :class:`ValueError`), so
callers can catch one type. Its message is a single line, e.g.::

    coating.thickness = -5e-05 m is invalid: must be > 0 m (valid range (0, inf))

and the pieces are available as attributes: ``name`` (dotted, e.g. ``"coating.thickness"``),
``value`` (what was given), ``valid`` (text of the valid range or set of values).
:class:`ScenarioFileError` is the subclass for problems with a scenario file itself (malformed
TOML, unknown tables or keys, a value of the wrong type).

Numbers appear in messages as plain numbers (``-5e-09``), never as the ``repr`` of a NumPy
scalar (``np.float64(-5e-09)``): :func:`format_value` unwraps NumPy scalars and arrays, and
:func:`plain_numbers` rewrites any such ``repr`` that a caller put into a message text.

Warnings: :class:`DrainageWarning` is the base class of the warnings this package issues for
legal but suspicious input (:class:`PlausibilityWarning`, e.g. ``thickness = 54``, a bare number
read as 54 m) and for runs that did not deliver everything asked for (:class:`RunWarning`,
e.g. a profile time after the contact that ended the run). The CLI shows them as one line
``drainage: warning: <message>``.
"""

from __future__ import annotations

import math
import numbers
import re
from typing import Any

__all__ = [
    "DrainageWarning",
    "ParameterError",
    "PlausibilityWarning",
    "RunWarning",
    "ScenarioFileError",
    "format_value",
    "plain_numbers",
]

#: ``np.float64(-5e-09)``, ``np.int64(3)``, ``np.True_``, ``np.str_('x')``: NumPy >= 2 reprs.
_NUMPY_REPR = re.compile(
    r"\bnp\.(?:float|int|uint|complex|longdouble|clongdouble)\w*\((?P<num>[^()]*)\)"
    r"|\bnp\.(?P<bool>True|False)_"
    r"|\bnp\.(?:str|bytes)_\((?P<str>'[^']*'|\"[^\"]*\")\)"
)


def plain_numbers(text: str) -> str:
    """``text`` with NumPy scalar reprs replaced by plain values: ``np.float64(-5e-09)`` ->
    ``-5e-09``, ``np.True_`` -> ``True``, ``np.str_('x')`` -> ``'x'`` (messages are for
    people; the NumPy type of a number is an implementation detail)."""

    def repl(m: re.Match[str]) -> str:
        return m.group("num") or m.group("bool") or m.group("str") or ""

    return _NUMPY_REPR.sub(repl, str(text))


def _unwrap_numpy(value: Any) -> Any:
    """A NumPy scalar as the Python scalar it holds, an array as a (nested) list (both via
    ``tolist``); anything else unchanged (NumPy is not imported here)."""
    if type(value).__module__ == "numpy" and callable(getattr(value, "tolist", None)):
        try:
            return value.tolist()
        except (TypeError, ValueError):
            pass
    return value


def format_value(value: Any, unit: str = "") -> str:
    """Short, unambiguous text for ``value`` in an error message (``repr`` precision; NumPy
    scalars and arrays as plain numbers and lists)."""
    value = _unwrap_numpy(value)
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
    return plain_numbers(" ".join(str(text).split()))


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

    def renamed(self, name: str) -> ParameterError:
        """The same error under the name an interface gives the parameter (an FMU's input
        ``drive_velocity`` for ``protocol.drive_velocity``): the name and its mentions in
        the message."""
        state = self._state()
        old = self.name
        if state["message"] is not None:
            state["message"] = state["message"].replace(old, name)
        state["requirement"] = (None if self.requirement is None
                                else self.requirement.replace(old, name))
        state["name"] = name
        return type(self)._rebuild(state, self.source)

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


class DrainageWarning(UserWarning):
    """Base class of the warnings of drainage-model (legal input or a run that needs a note);
    the CLI prints them as one line ``drainage: warning: <message>``."""


class PlausibilityWarning(DrainageWarning):
    """A legal value that is almost surely a slip: a bare number many orders of magnitude
    from the parameter's scale (SI assumed: ``thickness = 54`` is 54 m), a key that the chosen
    model ignores, a time outside the run. The message names the parameter, the value and
    the plausible range."""


class RunWarning(DrainageWarning):
    """A run that did not deliver everything the scenario asked for, e.g. profile times after
    the contact that ended the run (recorded in ``Result.unreached_profile_times``)."""
