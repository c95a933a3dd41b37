"""``drainage indent``: a coating's modulus from spherical indentation data."""

from __future__ import annotations

import argparse
import sys

from .common import EXIT_OK, PROG, CommandError, length_arg, require
from .options import shared_options
from .output import OutputDir


def cmd_indent(args: argparse.Namespace) -> int:
    """``drainage indent``: the reduced modulus E* of a bonded coating from spherical
    indentation data with Shull's finite-thickness corrections (eq. S5 of Wang & Frechette
    2018's supplementary, :mod:`drainage_model.science.indentation`). Prints E*, E = E*(1 -
    nu^2), their standard errors, the number of points and the a/delta range (MPa); data beyond
    the calibrated a/delta range give a ``drainage: warning:`` line (exit status 0: the fit is
    made, its corrections extrapolated). ``--output DIR`` writes ``DIR/indent.json`` (SI) and
    ``DIR/indent.png``."""
    from ..science.indentation import (
        IndentationFitError,
        plot_indentation,
        read_indentation_csv,
        write_indentation_json,
    )

    radius = length_arg(args.radius, "--radius", like="geometry.sphere_radius")
    thickness = length_arg(args.thickness, "--thickness", like="coating.thickness")
    out = OutputDir(args.output)
    out.check()
    if out.root is not None and args.plot:
        require("matplotlib", "indent", ", or --no-plot")
    try:
        data = read_indentation_csv(args.data)
        result = data.fit(radius=radius, thickness=thickness, poisson=args.poisson,
                          friction=args.friction)
    except IndentationFitError as exc:
        raise CommandError(str(exc)) from None
    written = []
    if out.root is not None:
        with out:  # a failed or interrupted write leaves nothing of its own
            written.append(str(write_indentation_json(result, out.file("indent.json"))))
            if args.plot:
                written.append(str(plot_indentation(result, out.file("indent.png"))))
    if not args.quiet:
        print(result.summary())
        if written:
            print("wrote " + ", ".join(written))
    for warning in result.warnings:
        print(f"{PROG}: warning: {' '.join(warning.split())}", file=sys.stderr)
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``drainage indent``."""
    options = shared_options(
        output="write DIR/indent.json (SI) and DIR/indent.png",
        quiet="print nothing on success (warnings still go to stderr)")
    indent = sub.add_parser("indent", parents=[options],
                            help="coating modulus from spherical indentation data",
                            description="Fit the reduced modulus E* of a coating bonded to a "
                                        "rigid substrate to spherical-indentation data with "
                                        "Shull's finite-thickness corrections (Wang & "
                                        "Frechette 2018, supplementary eq. S1-S6). DATA.csv "
                                        "has the columns force, indentation and "
                                        "contact_radius with units in the header, e.g. "
                                        "'force [uN],indentation [um],contact_radius [um]'.")
    indent.add_argument("data", metavar="DATA.csv", help="indentation data")
    indent.add_argument("--radius", required=True, metavar="LENGTH",
                        help='radius of the spherical indenter, e.g. "3.175 mm" (a bare '
                             "number is metres)")
    indent.add_argument("--thickness", required=True, metavar="LENGTH",
                        help='coating thickness, e.g. "54 um" (a bare number is metres)')
    indent.add_argument("--poisson", type=float, default=0.5, metavar="NU",
                        help="Poisson ratio of the coating, in [0, 0.5] (default 0.5)")
    indent.add_argument("--friction", choices=("full", "frictionless"), default="full",
                        help="friction at the indenter: beta = 0.33 (full, default) or 0.15")
    indent.add_argument("--no-plot", dest="plot", action="store_false",
                        help="with --output: write indent.json only")
    indent.set_defaults(func=cmd_indent)
