"""What every command shares: exit statuses, the one-line error, and the parsing of
command-line values (scenario files, lengths in user units, positive integers)."""

from __future__ import annotations

import argparse
import warnings
from typing import Any

from ..scenario.parameters import Scenario

PROG = "drainage"
EXIT_OK = 0
EXIT_SOLVER_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130
#: 128 + SIGPIPE: stdout was closed by its reader (``drainage run | head -1``).
EXIT_BROKEN_PIPE = 141


class CommandError(Exception):
    """A failure reported as one line on stderr with the given exit status."""

    def __init__(self, message: str, status: int = EXIT_USAGE) -> None:
        super().__init__(message)
        self.status = status



def scenario_arg(path: str | None) -> Scenario:
    if path is None:
        return Scenario.default()
    from ..scenario.toml_io import load_scenario

    return load_scenario(path)


def length_arg(text: str, option: str, *, positive: bool = True,
                like: str | None = None) -> float:
    """A command-line length (``"0.05 nm"``; a bare number is SI, metres, as in scenario
    files); with ``positive`` it must be finite and > 0 (the error names ``option``). ``like``
    (a dotted scenario parameter): a bare number outside its plausible band warns as it does
    in a scenario file (``--radius 3.175`` is 3.175 m)."""
    from ..scenario.units import to_si

    value: Any = text
    try:
        value = float(text)
    except ValueError:
        pass
    v = to_si(value, "length", option)
    if positive and not (v > 0 and v < float("inf")):
        raise CommandError(f"{option} = {text!r} is invalid: must be a length > 0")
    if like is not None:
        warn_bare(like, text, v, option)
    return v


def warn_bare(dotted: str, text: str, value: float, option: str) -> None:
    """A :class:`PlausibilityWarning` for a bare number outside ``dotted``'s band."""
    from ..scenario.errors import PlausibilityWarning
    from ..scenario.toml_io import bare_number_message

    message = bare_number_message(dotted, text, value, label=option)
    if message:
        warnings.warn(PlausibilityWarning(message), stacklevel=3)


def with_accuracy(scenario: Scenario, text: str) -> Scenario:
    """``scenario`` with ``numerics.accuracy`` from a command-line length (``"0.05 nm"``)."""
    import dataclasses as dc

    accuracy = length_arg(text, "numerics.accuracy", positive=False)  # range: Numerics
    return dc.replace(scenario, numerics=dc.replace(scenario.numerics, accuracy=accuracy))


def os_error_text(exc: OSError) -> str:
    if exc.strerror and exc.filename is not None:
        return f"{exc.strerror}: {exc.filename}"
    return " ".join(str(exc).split())



def require(module: str, command: str, alternative: str = "") -> None:
    """Exit 2 with an install hint (and ``alternative``, a way around it) if an optional
    dependency is missing."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise CommandError(f"'drainage {command}' needs the Python package {module!r}: "
                           "pip install 'drainage-model[science]'" + alternative)


def positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid integer {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


def is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def first_line(exc: BaseException) -> str:
    """The first line of an error's message (its type's name if it has none)."""
    return (str(exc).splitlines() or [type(exc).__name__])[0]
