"""The ``drainage`` argument parser: the program's own options and one subparser per command,
registered by the command's module (in the order ``drainage --help`` lists them)."""

from __future__ import annotations

import argparse

from .common import PROG
from .cosim import add_build_fmus_parser, add_build_ssp_parser, add_cosim_parser
from .dynamic import add_parser as add_dynamic_parser
from .examples import add_parser as add_examples_parser
from .figures import add_parser as add_figures_parser
from .fit import add_parser as add_fit_parser
from .indent import add_parser as add_indent_parser
from .options import add_debug
from .run import add_parser as add_run_parser
from .show import add_parser as add_show_parser
from .sweep import add_parser as add_sweep_parser


class _VersionAction(argparse.Action):
    """``--version``: the package's one version source, read only when asked (importing
    ``importlib.metadata`` costs every other command's start-up)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="show the program's version number and exit"):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from ..scenario.package_version import package_version

        parser.exit(message=f"drainage-model {package_version()}\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with one subparser per command."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Stratified elastohydrodynamic drainage of a soft, slippery contact "
                    "(Wang & Frechette 2018).",
    )
    parser.add_argument("--version", action=_VersionAction)
    add_debug(parser)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    add_run_parser(sub)
    add_show_parser(sub)
    add_build_fmus_parser(sub)
    add_examples_parser(sub)
    add_figures_parser(sub)
    add_fit_parser(sub)
    add_indent_parser(sub)
    add_dynamic_parser(sub)
    add_sweep_parser(sub)
    add_build_ssp_parser(sub)
    add_cosim_parser(sub)
    return parser
