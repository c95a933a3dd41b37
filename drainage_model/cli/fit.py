"""``drainage fit``: fit the shifted plane (and E, a retardation time) to measured curves."""

from __future__ import annotations

import argparse
import sys

from .common import (
    EXIT_OK,
    EXIT_SOLVER_FAILED,
    PROG,
    CommandError,
    positive_int,
    scenario_arg,
    with_accuracy,
)
from .options import shared_options
from .output import OutputDir


def cmd_fit(args: argparse.Namespace) -> int:
    """``drainage fit``: fit the shifted plane (and optionally E) to measured curves. A fit
    with warnings (:attr:`FitResult.warnings`: not converged, a parameter undetermined, a
    residual far above the data's scatter) prints and writes its result, then one
    ``drainage: warning:`` line per problem on stderr, and exits with status 1."""
    from ..scenario.units import to_si
    from ..science.fitting import (
        FitError,
        ModelRunError,
        fit_curves,
        parse_initial,
        plot_fit,
        read_curve,
        write_fit_json,
    )

    out = OutputDir(args.output)
    out.check()  # fail before the fit, not after; create the directory only to write
    try:
        curves = [read_curve(p) for p in args.data]
        if args.scenario:
            if len(args.scenario) not in (1, len(curves)):
                raise FitError(f"{len(args.scenario)} --scenario options for {len(curves)} "
                               "data files: give one for all files or one per file")
            scenarios = [scenario_arg(p) for p in args.scenario]
        else:
            missing = [c.source for c in curves if c.scenario is None]
            if missing:
                raise FitError(f"no scenario for {', '.join(missing)}: give --scenario "
                               "S.toml (once for all files or once per file)")
            scenarios = [c.scenario for c in curves]
        initial = parse_initial(args.initial or [])
        sigma_gap = to_si(args.sigma_gap, "length", "--sigma-gap")
        sigma_force = to_si(args.sigma_force, "force", "--sigma-force")
        for label, value in (("--sigma-gap", sigma_gap), ("--sigma-force", sigma_force)):
            if not value > 0:
                raise FitError(f"{label} must be > 0")
        log = print if args.verbose else None
        radial_nodes, rtol = args.radial_nodes, args.rtol
        if args.accuracy is not None:
            scenarios = [with_accuracy(sc, args.accuracy) for sc in scenarios]
        else:  # the fit's classic numerics: tens of model runs, 120 nodes each
            radial_nodes = 120 if radial_nodes is None else radial_nodes
            rtol = 1e-6 if rtol is None else rtol
        result = fit_curves(curves, scenarios, args.fit or ["shifted_plane"], initial=initial,
                            radial_nodes=radial_nodes, rtol=rtol,
                            use_force=args.use_force, sigma_gap=sigma_gap,
                            sigma_force=sigma_force, log=log)
    except ModelRunError as exc:
        raise CommandError(str(exc), EXIT_SOLVER_FAILED) from None
    except FitError as exc:
        raise CommandError(str(exc)) from None
    written = []
    if out.root is not None:
        with out:  # a failed or interrupted write leaves nothing of its own
            written.append(str(write_fit_json(result, out.file("fit.json"))))
            written.append(str(plot_fit(result, out.file("fit.png"))))
    if not args.quiet or result.warnings:
        print(result.summary())
        if written:
            print("wrote " + ", ".join(written))
    for warning in result.warnings:  # a poor fit is not a success: exit status 1
        print(f"{PROG}: warning: {' '.join(warning.split())}", file=sys.stderr)
    return EXIT_SOLVER_FAILED if result.warnings else EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``drainage fit``."""
    options = shared_options(
        output="write DIR/fit.json (SI) and DIR/fit.png",
        quiet="print nothing on success (a fit with warnings still prints)")
    fit = sub.add_parser("fit", parents=[options],
                         help="fit the shifted plane (and E) to measured curves",
                         description="Least-squares fit of parameters shared by all data "
                                     "files (columns time, central_gap, optional "
                                     "hydrodynamic_force; our timeseries.csv in SI or a CSV "
                                     "with units in the header such as 'time [s],"
                                     "central_gap [nm]').")
    fit.add_argument("data", nargs="+", metavar="DATA.csv", help="measured drainage curves")
    fit.add_argument("-s", "--scenario", action="append", metavar="S.toml",
                     help="scenario of the experiment: once for all files or once per file "
                          "(default: the scenario in a timeseries.csv header)")
    fit.add_argument("--fit", action="append",
                     choices=["shifted_plane", "youngs_modulus", "retardation_time",
                              "relaxation_time"],
                     help="parameter to fit (repeatable; default shifted_plane); "
                          "retardation_time needs coating.rheology = 'kelvin_voigt', "
                          "relaxation_time 'standard_linear_solid'")
    fit.add_argument("--initial", action="append", metavar="NAME=VALUE",
                     help="starting value, e.g. shifted_plane='10 nm'; a bare number is SI "
                          "(default: the scenario's value)")
    fit.add_argument("--use-force", action="store_true",
                     help="fit the hydrodynamic_force column too")
    fit.add_argument("--sigma-gap", default="1 nm", metavar="LENGTH",
                     help="weight of the gap residuals (default 1 nm)")
    fit.add_argument("--sigma-force", default="1 uN", metavar="FORCE",
                     help="weight of the force residuals (default 1 uN)")
    fit.add_argument("--radial-nodes", type=positive_int, default=None, metavar="N",
                     help="radial nodes of the inner simulations (default 120; with "
                          "--accuracy: chosen from it)")
    fit.add_argument("--rtol", type=float, default=None,
                     help="solver tolerance of the inner simulations (default 1e-6; with "
                          "--accuracy: chosen from it)")
    fit.add_argument("--accuracy", metavar="LENGTH",
                     help='accuracy-driven inner simulations, e.g. "0.1 nm" (sets '
                          "numerics.accuracy; slower than the default 120 nodes)")
    fit.add_argument("-v", "--verbose", action="store_true",
                     help="print every model evaluation")
    fit.set_defaults(func=cmd_fit)
