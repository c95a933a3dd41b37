"""``drainage build-fmus``, ``build-ssp`` and ``cosim``: the co-simulation FMUs, the SSP
systems packed from them, and a system run on an engine or on this package's masters."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..scenario.units import format_quantity
from .common import EXIT_OK, EXIT_SOLVER_FAILED, CommandError, first_line
from .options import shared_options
from .output import OutputDir


def cmd_build_fmus(args: argparse.Namespace) -> int:
    """``drainage build-fmus``: build the co-simulation FMUs (the four FMI 2.0 FMUs with
    pythonfmu, or the three FMI 3.0 FMUs with pythonfmu3 for ``--fmi-version 3``)."""
    from ..cosim.fmu_build import build_fmus

    with OutputDir(args.output) as out:  # a failed or interrupted build leaves nothing
        paths = build_fmus(out.make(), fmi_version=args.fmi_version)
    if not args.quiet:
        for path in paths:
            print(f"wrote {path}")
    return EXIT_OK


def cmd_build_ssp(args: argparse.Namespace) -> int:
    """``drainage build-ssp``: pack the SSP systems (building missing FMUs first)."""
    from ..cosim.ssp_build import build_ssp

    fmu_dir = Path(args.fmu_dir) if args.fmu_dir is not None else Path(args.output).parent / "fmu"
    # a failed or interrupted build leaves nothing of its own (FMUs it built included)
    with OutputDir(args.output) as out, OutputDir(fmu_dir) as fmus:
        try:
            paths = build_ssp(out.make(), fmus.make())
        except RuntimeError as exc:
            raise CommandError(first_line(exc), EXIT_SOLVER_FAILED) from exc
    if not args.quiet:
        for path in paths:
            print(f"wrote {path}")
    return EXIT_OK


def cmd_cosim(args: argparse.Namespace) -> int:
    """``drainage cosim``: run an SSP system on a co-simulation engine."""
    from ..cosim.ssp_run import EngineUnavailable, SystemInputError, read_system, run_system
    from ..scenario.units import to_si

    step = to_si(args.step, "time", "--step") if args.step is not None else None
    if step is not None and not step > 0:
        raise CommandError(f"--step = {args.step!r} is invalid: must be > 0 s")
    stop = to_si(args.stop_time, "time", "--stop-time") if args.stop_time is not None else None
    tolerance = None
    if args.tolerance is not None:
        if args.master != "adaptive":
            raise CommandError("--tolerance needs --master adaptive")
        try:
            tolerance = float(args.tolerance)
        except ValueError:
            tolerance = math.nan
        if not (tolerance > 0 and math.isfinite(tolerance)):
            raise CommandError(f"--tolerance = {args.tolerance!r} is invalid: must be a "
                               f"number > 0 (relative coupling tolerance, e.g. 1e-4)")
    out = OutputDir(args.output)
    out.check()  # fail before a long run, not after; create the directory only to write
    try:
        if step is None:
            step = read_system(args.ssp, args.parameter_set).step_hint or 0.1
        if args.master is not None:
            from ..cosim.ssp_master import run_master_system

            result = run_master_system(args.ssp, args.master, step, args.parameter_set, stop,
                                       tolerance=tolerance)
        else:
            result = run_system(args.ssp, args.engine, step, args.parameter_set, stop)
    except (SystemInputError, EngineUnavailable) as exc:
        raise CommandError(first_line(exc)) from None
    except Exception as exc:  # EngineError and anything the engine raised
        raise CommandError(f"co-simulation failed: {first_line(exc)}",
                           EXIT_SOLVER_FAILED) from exc  # the cause: its traceback with --debug
    written = []
    if out.root is not None:
        from ..scenario.csv_io import write_timeseries

        with out:  # a failed or interrupted write leaves nothing of its own
            path = out.file("timeseries.csv")
            write_timeseries(result, path)
            written.append(str(path))
    if not args.quiet:
        stop_at = result.motor_stop_time
        rows = [("system", f"{result.system} (parameter set {result.parameter_set})"),
                ("engine", f"{result.engine}, communication step "
                           f"{format_quantity(result.step_size, 's')}"),
                ("rows", f"{result.time.size}, t = {format_quantity(result.time[0], 's')} .. "
                         f"{format_quantity(result.time[-1], 's')}"),
                ("central gap", format_quantity(result.central_gap[-1], "nm")),
                ("hydrodynamic force", format_quantity(result.hydrodynamic_force[-1], "mN")),
                ("motor stop", "never" if stop_at is None else
                 f"reported at t = {format_quantity(stop_at, 's')}"),
                ("wall time", f"{result.stats.get('wall_time', float('nan')):.3g} s")]
        width = max(len(label) for label, _ in rows)
        for label, value in rows:
            print(f"  {label.ljust(width)}  {value}")
        if written:
            print("wrote " + ", ".join(written))
    return EXIT_OK


def add_build_fmus_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``drainage build-fmus``."""
    options = shared_options(
        output="output folder (default: build/fmu)",
        default="build/fmu")
    fmus = sub.add_parser("build-fmus", parents=[options],
                          help="build the co-simulation FMUs (FMI 2.0 or 3.0)",
                          description="Build SoftContactDrainage.fmu, DriveMotor.fmu, "
                                      "CantileverSpring.fmu and SphereInertia.fmu (FMI 2.0, "
                                      "pythonfmu, state handling on) into DIR and validate "
                                      "them with fmpy; with --fmi-version 3 the first three "
                                      "as FMI 3.0 FMUs (pythonfmu3).")
    fmus.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                      help="FMI version: 2 (pythonfmu, default) or 3 (pythonfmu3: "
                           "SoftContactDrainage with profile arrays, DriveMotor, "
                           "CantileverSpring)")
    fmus.set_defaults(func=cmd_build_fmus)


def add_build_ssp_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``drainage build-ssp``."""
    options = shared_options(
        output="output folder (default: build/ssp)",
        default="build/ssp")
    bssp = sub.add_parser("build-ssp", parents=[options],
                          help="pack the SSP systems (.ssp) with the FMUs",
                          description="Pack ConstantVelocityApproach.ssp, "
                                      "ConstantForceDrainage.ssp and OscillatoryProbe.ssp (SSP "
                                      "1.0, one variant .ssd per parameter set) into DIR; the "
                                      "FMUs come from --fmu-dir and are built there if missing.")
    bssp.add_argument("--fmu-dir", metavar="DIR",
                      help="folder of the FMUs (default: DIR/../fmu, i.e. build/fmu)")
    bssp.set_defaults(func=cmd_build_ssp)


def add_cosim_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``drainage cosim``."""
    options = shared_options(
        output="write DIR/timeseries.csv (SI)")
    cosim = sub.add_parser("cosim", parents=[options],
                           help="run an SSP system on a co-simulation engine",
                           description="Run SYSTEM.ssp on libcosim, fmpy or OMSimulator with a "
                                       "fixed communication step, or on this package's Jacobi "
                                       "or adaptive master (--master), and write "
                                       "DIR/timeseries.csv (the columns of 'drainage run').")
    cosim.add_argument("ssp", metavar="SYSTEM.ssp")
    cosim.add_argument("--engine", choices=("libcosim", "fmpy", "omsimulator"),
                       default="libcosim", help="co-simulation engine (default: libcosim)")
    cosim.add_argument("--master", choices=("jacobi", "adaptive"),
                       help="run on this package's own master over fmpy's FMI API instead of "
                            "--engine: jacobi (fixed step) or adaptive (events located by "
                            "rollback, coupling error controlled)")
    cosim.add_argument("--tolerance", metavar="TOL",
                       help="relative coupling tolerance of --master adaptive (default 1e-4)")
    cosim.add_argument("--step", metavar="TIME",
                       help="communication step, e.g. 0.1s (default: the system's step hint)")
    cosim.add_argument("--parameter-set", metavar="NAME",
                       help="variant NAME.ssd of the archive (default: SystemStructure.ssd)")
    cosim.add_argument("--stop-time", metavar="TIME",
                       help="end time (default: the DefaultExperiment stop time)")
    cosim.set_defaults(func=cmd_cosim)
