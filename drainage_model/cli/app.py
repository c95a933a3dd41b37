"""The entry point: parse, run the command, turn the expected failures into one line on stderr
and an exit status (the table in :mod:`drainage_model.cli`)."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence

from ..scenario.errors import DrainageWarning, ParameterError, plain_numbers
from .common import (
    EXIT_BROKEN_PIPE,
    EXIT_INTERRUPTED,
    EXIT_SOLVER_FAILED,
    EXIT_USAGE,
    PROG,
    CommandError,
    first_line,
    os_error_text,
)
from .parser import build_parser


def _error(message: str) -> None:
    print(f"{PROG}: error: {plain_numbers(' '.join(str(message).split()))}", file=sys.stderr)


def _show_warning_one_line(default):
    """A ``warnings.showwarning`` that prints this package's warnings
    (:class:`~drainage_model.scenario.errors.DrainageWarning`) as one line
    ``drainage: warning: <message>`` and leaves other warnings to ``default``."""

    def show(message, category, filename, lineno, file=None, line=None):
        if isinstance(category, type) and issubclass(category, DrainageWarning):
            text = plain_numbers(" ".join(str(message).split()))
            print(f"{PROG}: warning: {text}", file=sys.stderr if file is None else file)
        else:
            default(message, category, filename, lineno, file, line)

    return show


def _silence_stdout() -> None:
    """Point stdout at /dev/null after its reader went away, so that the interpreter's final
    flush does not print "Exception ignored ... BrokenPipeError" (Python docs, "Note on
    SIGPIPE")."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # no real file descriptor (tests)
        pass


def _traceback(exc: BaseException) -> None:
    """Print ``exc``'s traceback (and its chain) on stderr: what ``--debug`` adds."""
    import traceback

    traceback.print_exception(type(exc), exc, exc.__traceback__, file=sys.stderr)


def _dispatch(args: argparse.Namespace) -> int:
    """Run the command; turn the expected failures into one line and an exit status. An
    unexpected error (a bug, an engine's own exception) is one line too, and with ``--debug``
    its traceback comes first (for a :class:`CommandError` raised ``from`` an error: the
    traceback of that cause)."""
    debug = getattr(args, "debug", False)
    try:
        return int(args.func(args))
    except BrokenPipeError:  # stdout closed by its reader (| head): quiet, as unix tools are
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except ParameterError as exc:  # includes ScenarioFileError
        _error(str(exc))
        return EXIT_USAGE
    except OSError as exc:
        _error(os_error_text(exc))
        return EXIT_USAGE
    except CommandError as exc:
        if debug and exc.__cause__ is not None:
            _traceback(exc.__cause__)
        _error(str(exc))
        return exc.status
    except KeyboardInterrupt:
        newline = "\n" if sys.stderr.isatty() else ""  # end the "^C" the terminal echoed
        print(f"{newline}{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # a bug or an unexpected failure below: never a bare traceback
        if debug:
            _traceback(exc)
        hint = "" if debug else " (--debug prints the traceback)"
        _error(f"unexpected {type(exc).__name__}: {first_line(exc)}{hint}")
        return EXIT_SOLVER_FAILED


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``drainage`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    with warnings.catch_warnings():  # restores the filters and showwarning afterwards
        warnings.simplefilter("always", DrainageWarning)
        warnings.showwarning = _show_warning_one_line(warnings.showwarning)
        status = _dispatch(args)
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        _silence_stdout()
        status = EXIT_BROKEN_PIPE
    except (OSError, ValueError):
        pass
    return status


