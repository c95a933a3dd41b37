"""``drainage dynamic``: G', G'' against distance under a small oscillation."""

from __future__ import annotations

import argparse
import math
import warnings

from ..scenario.errors import ParameterError
from ..scenario.parameters import Scenario
from ..scenario.units import format_quantity
from .common import (
    EXIT_OK,
    CommandError,
    is_float,
    length_arg,
    positive_int,
    require,
    scenario_arg,
    warn_bare,
)
from .options import shared_options
from .output import OutputDir


def _dynamic_at(scenario, frequency: float, amplitude: float, distances, method: str):
    """One frequency of ``drainage dynamic`` (a Dask task: top level, picklable)."""
    from ..science.dynamic import dynamic_response

    return dynamic_response(scenario, frequency=frequency, amplitude=amplitude,
                            distances=distances, method=method)


def _check_distances(scenario: Scenario, text: str, distances) -> None:
    """Each ``--distances`` value is the start gap of a run: bare numbers are warned about
    as ``apparatus.initial_gap`` is in a file, and a gap the scenario refuses is an error
    naming ``--distances`` (not the scenario's initial_gap, which the user did not set)."""
    import dataclasses as dc

    from ..scenario.errors import PlausibilityWarning
    from ..scenario.lubrication_range import initial_gap_message

    parts = [p.strip() for p in text.replace("..", ",").split(":")[0].split(",") if p.strip()]
    for part in parts:
        if is_float(part):
            warn_bare("apparatus.initial_gap", part, float(part), "--distances")
    for d in sorted(distances, reverse=True):
        try:
            held = dc.replace(scenario, apparatus=dc.replace(scenario.apparatus, initial_gap=d))
        except ParameterError as exc:
            if exc.name != "apparatus.initial_gap":
                raise
            bare = " (a bare number is metres: write the unit, e.g. \"50 nm\")" if any(
                is_float(p) for p in parts) else ""
            raise CommandError(
                f"--distances = {text!r} is invalid: the distance {format_quantity(d, 'm')} "
                f"is the start gap of a run and {exc.requirement}{bare}") from None
        if d == max(distances):  # the largest distance has the largest lubrication error
            note = initial_gap_message(held)
            if note:
                warnings.warn(PlausibilityWarning(f"--distances: {note}"), stacklevel=2)



def cmd_dynamic(args: argparse.Namespace) -> int:
    """``drainage dynamic``: G', G'' vs distance under a small oscillation; several
    frequencies run on Dask (``--workers``) like ``drainage sweep``."""
    from ..scenario.errors import ParameterError
    from ..scenario.units import to_si
    from ..science.dynamic import parse_distances, plot_dynamic, write_dynamic_csv

    scenario = scenario_arg(args.scenario)
    try:
        freqs = [to_si(f.strip(), "Hz", "--frequency")
                 for f in args.frequency.split(",") if f.strip()]
        amplitude = length_arg(args.amplitude, "--amplitude")
        distances = parse_distances(args.distances)
    except ParameterError as exc:
        raise CommandError(str(exc)) from None
    _check_distances(scenario, args.distances, distances)
    for f in freqs:
        if not (f > 0 and math.isfinite(f)):
            raise CommandError(f"--frequency = {f!r} Hz is invalid: must be > 0")
    out = OutputDir(args.output)
    out.check()
    if out.root is not None and args.plot:
        require("matplotlib", "dynamic", ", or --no-plot")  # before the runs, not after
    if len(freqs) > 1 and args.workers != 1:
        for module in ("distributed",):
            require(module, "dynamic")
        from ..science.sweep import dask_client

        with dask_client(workers=args.workers) as client:
            futures = [client.submit(_dynamic_at, scenario, f, amplitude, distances,
                                     args.method, pure=False) for f in freqs]
            responses = client.gather(futures)
    else:
        try:
            responses = [_dynamic_at(scenario, f, amplitude, distances, args.method)
                         for f in freqs]
        except (ParameterError, RuntimeError) as exc:
            raise CommandError(str(exc)) from None
    written = []
    if out.root is not None:
        with out:  # a failed or interrupted write leaves nothing of its own
            for resp in responses:
                tag = "" if len(freqs) == 1 else f"_{resp.frequency:g}Hz"
                write_dynamic_csv(resp, out.file(f"dynamic{tag}.csv"))
                written.append(f"dynamic{tag}.csv")
                if args.plot:
                    plot_dynamic(resp, out.file(f"dynamic{tag}.png"))
                    written.append(f"dynamic{tag}.png")
    if not args.quiet:
        for resp in responses:
            print(f"{resp.method} domain, f = {resp.frequency:g} Hz, motor amplitude "
                  f"{format_quantity(resp.amplitude, 'nm')}:")
            print(f"  method: {resp.reason}")
            print(f"  {'distance':>12s} {'G_storage':>12s} {'± error':>9s} {'G_loss':>12s} "
                  f"{'± error':>9s} {'phase':>8s} {'cost':>7s}")
            for p in resp.points:
                print(f"  {format_quantity(p.distance, 'nm'):>12s} {p.G_storage:12.5g} "
                      f"{p.G_storage_error:9.2g} {p.G_loss:12.5g} {p.G_loss_error:9.2g} "
                      f"{math.degrees(p.phase):7.2f}° {p.wall_time:6.2f}s")
            print(f"  (G, errors in N/m; p = 0 at r_max lowers G_loss by "
                  f"{resp.domain_loss:.3g} N/m against an infinite film)")
        if written:
            print(f"wrote {', '.join(written)} in {out.root}")
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``drainage dynamic``."""
    options = shared_options(
        output="write DIR/dynamic.csv and .png")
    dyn = sub.add_parser("dynamic", parents=[options],
                         help="G', G'' vs distance under a small oscillation",
                         description="Hold the motor at each mean distance, superpose an "
                                     "oscillation and extract the first harmonic of force and "
                                     "separation (G* = -F1/D1 = G' + iG''); write "
                                     "DIR/dynamic.csv (distance, G_storage, G_loss, "
                                     "force_amplitude, phase, G_storage_error, G_loss_error; "
                                     "SI, N/m) and DIR/dynamic.png.")
    dyn.add_argument("scenario", metavar="SCENARIO.toml")
    dyn.add_argument("--frequency", required=True, metavar="F",
                     help='oscillation frequency, e.g. "10 Hz"; a comma-separated list runs '
                          "each on Dask (see --workers)")
    dyn.add_argument("--amplitude", required=True, metavar="LENGTH",
                     help='motor oscillation amplitude, e.g. "0.5 nm"')
    dyn.add_argument("--distances", required=True, metavar="LIST",
                     help='mean distances: "20 nm, 50 nm" or "20 nm..2 um:12" (12 log-spaced)')
    dyn.add_argument("--method", choices=("auto", "time", "frequency"), default="auto",
                     help="auto (default): frequency where the response is linear (amplitude "
                          "<= 0.02 of every distance, no surface forces), else time; time: the "
                          "full model stepped through the oscillation (gap accuracy 1 %% of "
                          "the amplitude); frequency: the linearised small-amplitude solve")
    dyn.add_argument("-w", "--workers", type=positive_int, metavar="N",
                     help="Dask worker processes for several frequencies (1: in this process)")
    dyn.add_argument("--no-plot", dest="plot", action="store_false",
                     help="with --output: write dynamic.csv only")
    dyn.set_defaults(func=cmd_dynamic)
