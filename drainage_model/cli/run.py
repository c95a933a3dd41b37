"""``drainage run``: simulate a scenario, print its summary, write its CSV files."""

from __future__ import annotations

import argparse
import sys
import warnings

from ..scenario.errors import RunWarning
from .common import EXIT_OK, EXIT_SOLVER_FAILED, CommandError, scenario_arg, with_accuracy
from .options import shared_options
from .output import OutputDir
from .progress import ProgressBar, ProgressLog
from .summary import format_summary


def _warn_gap_range(scenario, result) -> None:
    """A :class:`RunWarning` if the run's central gap left the lubrication range."""
    from ..scenario.lubrication_range import gap_range_message

    text = gap_range_message(scenario, result.time, result.central_gap)
    if text:
        warnings.warn(RunWarning(text), stacklevel=2)


# ------------------------------------------------------------------------------ commands
def cmd_run(args: argparse.Namespace) -> int:
    """``drainage run``: simulate and summarise; warn about profile times not reached."""
    scenario = scenario_arg(args.scenario)
    if getattr(args, "accuracy", None) is not None:
        scenario = with_accuracy(scenario, args.accuracy)
    if getattr(args, "strict_accuracy", False):
        import dataclasses as dc

        scenario = dc.replace(scenario, numerics=dc.replace(scenario.numerics,
                                                            on_accuracy_miss="error"))
    out = OutputDir(args.output)
    out.check()  # fail before a long run, not after; create the directory only to write
    from ..solver.forecast import output_warning

    too_many_rows = output_warning(scenario)
    if too_many_rows:
        warnings.warn(RunWarning(too_many_rows), stacklevel=1)
    import importlib

    from ..solver.stepper import DrainageSolverError

    simulation = importlib.import_module("..solver.simulation", __package__)

    simulate = simulation.simulate
    # numerics.on_accuracy_miss = "error" (absent from a stand-in module: catches nothing)
    accuracy_error = getattr(simulation, "AccuracyNotMetError", ())

    bar = None
    if not args.quiet and sys.stderr.isatty():
        bar = ProgressBar(sys.stderr, scenario.protocol.end_time)
        bar.scenario = scenario
    elif not args.quiet:
        bar = ProgressLog(sys.stderr, scenario.protocol.end_time, scenario=scenario)
    try:
        result = simulate(scenario, progress=bar)
    except accuracy_error as exc:
        raise CommandError(str(exc), EXIT_SOLVER_FAILED) from None
    except DrainageSolverError as exc:
        raise CommandError(f"solver failed: {exc}", EXIT_SOLVER_FAILED) from None
    finally:
        if bar is not None:
            bar.close()
    for note in ("accuracy_miss_message", "unreached_profiles_message"):
        message = getattr(result, note, None)
        if callable(message) and message():
            warnings.warn(RunWarning(message()), stacklevel=1)
    _warn_gap_range(scenario, result)
    written = []
    if out.root is not None:
        from ..scenario.csv_io import write_profiles, write_timeseries

        with out:  # a failed or interrupted write leaves nothing of its own
            for name, writer in (("timeseries.csv", write_timeseries),
                                 ("profiles.csv", write_profiles)):
                path = out.file(name)
                writer(result, path)
                written.append(str(path))
    if not args.quiet:
        print(format_summary(result))
        if written:
            print("wrote " + ", ".join(written))
    return EXIT_OK



def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``drainage run``."""
    options = shared_options(
        output="write DIR/timeseries.csv and DIR/profiles.csv (SI units)",
        quiet="print nothing on success (no summary, no progress bar)")
    run = sub.add_parser("run", parents=[options],
                         help="simulate a scenario and print a summary",
                         description="Simulate SCENARIO.toml (default: the built-in Fig. 4b "
                                     "scenario) and print a summary in user units.")
    run.add_argument("scenario", nargs="?", metavar="SCENARIO.toml",
                     help="scenario file (default: built-in Fig. 4b scenario)")
    run.add_argument("--accuracy", metavar="LENGTH",
                     help='target error of h(r, t) in the contact zone, e.g. "0.05 nm" '
                          "(overrides numerics.accuracy; a bare number is metres)")
    run.add_argument("--strict-accuracy", action="store_true",
                     help="exit with status 1 when the run's error estimate misses the "
                          'accuracy (numerics.on_accuracy_miss = "error"; default: a warning)')
    run.set_defaults(func=cmd_run)
