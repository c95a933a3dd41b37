"""The options every command shares, declared once: a parent parser (argparse ``parents=``)."""

from __future__ import annotations

import argparse

#: the ``--quiet`` help of most commands
QUIET = "print nothing on success"


def shared_options(*, output: str | None = None, quiet: str | None = QUIET,
                   required: bool = False, default: str | None = None) -> argparse.ArgumentParser:
    """The parent parser of a command: ``-o/--output DIR`` (with the command's own help, ``""``
    for none; ``None``: the command writes no files), ``-q/--quiet`` (``None``: none) and
    ``--debug``."""
    parent = argparse.ArgumentParser(add_help=False)
    if output is not None:
        parent.add_argument("-o", "--output", metavar="DIR", required=required, default=default,
                            help=output or None)
    if quiet is not None:
        parent.add_argument("-q", "--quiet", action="store_true", help=quiet)
    add_debug(parent, default=argparse.SUPPRESS)  # so as not to undo "drainage --debug CMD"
    return parent


def add_debug(parser: argparse.ArgumentParser, *, default: object = False) -> None:
    """``--debug``: an unexpected error prints its traceback before its one-line message
    (accepted before the command, ``drainage --debug cosim ...``, and after it)."""
    parser.add_argument("--debug", action="store_true", default=default,
                        help="print the traceback of an unexpected error (an engine's, a bug)")
