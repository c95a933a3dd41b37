"""Command line interface: ``drainage <command> ...``.

Commands:

* ``drainage run [SCENARIO.toml] [--output DIR] [--quiet]``: simulate a scenario (default: the
  built-in Fig. 4b scenario), print a summary in user units, optionally write
  ``DIR/timeseries.csv`` and ``DIR/profiles.csv``.
* ``drainage show [SCENARIO.toml]``: validate a scenario and print it (TOML, SI units) with its
  dimensionless groups.
* ``drainage build-ssp [--output DIR] [--fmu-dir DIR]``: pack the SSP systems
  (:mod:`drainage_model.cosim.ssp_build`).
* ``drainage cosim SYSTEM.ssp --engine libcosim|fmpy|omsimulator --step 0.1s
  [--parameter-set NAME] [--output DIR]``: run an SSP system (:mod:`drainage_model.cosim.ssp_run`).

Exit status: 0 on success, 2 for invalid input (bad parameter, malformed scenario file,
unreadable file or unwritable output: one line ``drainage: error: <message>`` on stderr, no
traceback), 1 if the solver fails, 130 on Ctrl-C. One function per command (``cmd_<name>``);
new commands register in :func:`build_parser`.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from .scenario.errors import ParameterError
from .scenario.parameters import Scenario
from .scenario.units import format_quantity

PROG = "drainage"
EXIT_OK = 0
EXIT_SOLVER_FAILED = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class CommandError(Exception):
    """A failure reported as one line on stderr with the given exit status."""

    def __init__(self, message: str, status: int = EXIT_USAGE) -> None:
        super().__init__(message)
        self.status = status


# ------------------------------------------------------------------------------- helpers
def _load(path: str | None) -> Scenario:
    if path is None:
        return Scenario.default()
    from .scenario.toml_io import load_scenario

    return load_scenario(path)


def _os_error_text(exc: OSError) -> str:
    if exc.strerror and exc.filename is not None:
        return f"{exc.strerror}: {exc.filename}"
    return " ".join(str(exc).split())


class ProgressBar:
    """Progress callback ``f(t_current, t_end)`` drawing a bar on a TTY stream.

    Nothing is drawn during the first ``delay`` seconds (short runs stay silent); redraws are
    throttled to ``interval`` seconds. ``total`` (the protocol's end time) is used instead of the
    per-segment ``t_end`` the solver passes, so that the bar runs once from 0 to 100 %.
    """

    def __init__(self, stream: TextIO, total: float, *, delay: float = 1.0,
                 interval: float = 0.1, width: int = 30) -> None:
        self.stream = stream
        self.total = float(total)
        self.delay = delay
        self.interval = interval
        self.width = width
        self._start = time.monotonic()
        self._last = -float("inf")
        self._drawn = 0

    def __call__(self, t_current: float, t_end: float) -> None:
        now = time.monotonic()
        elapsed = now - self._start
        if elapsed < self.delay or now - self._last < self.interval:
            return
        self._last = now
        total = max(self.total, float(t_end)) or 1.0
        frac = min(max(float(t_current) / total, 0.0), 1.0)
        filled = int(round(frac * self.width))
        line = (f"[{'#' * filled}{'.' * (self.width - filled)}] {100 * frac:5.1f} %  "
                f"t = {t_current:.4g} / {total:.4g} s  ({elapsed:.0f} s)")
        self.stream.write("\r" + line.ljust(self._drawn))
        self.stream.flush()
        self._drawn = len(line)

    def close(self) -> None:
        """Erase the bar (if one was drawn)."""
        if self._drawn:
            self.stream.write("\r" + " " * self._drawn + "\r")
            self.stream.flush()
            self._drawn = 0


def _fmt_radii(radii: Sequence[float]) -> str:
    if not radii:
        return "none"
    return ", ".join(format_quantity(r, "um") for r in radii)


def _describe_scenario(s: Scenario) -> str:
    d = s.dimensionless()
    parts = [f"{s.coating.model} coating"]
    for label, value in (("T", d.T), ("kappa", d.kappa), ("beta", d.beta),
                         ("hs/h0", d.hs_hat)):
        if value is not None:
            parts.append(f"{label} = {value:.4g}")
    return f"scenario {s.name!r}: " + ", ".join(parts)


def format_summary(result: Any) -> str:
    """Multi-line summary of a :class:`~drainage_model.solver.simulation.Result` in user units."""
    s = result.scenario
    rows: list[tuple[str, str]] = []
    if len(result.time):
        i = -1
        rows += [
            ("final time", format_quantity(result.time[i], "s")),
            ("central gap", format_quantity(result.central_gap[i], "nm")),
            ("hydrodynamic force", format_quantity(result.hydrodynamic_force[i], "mN")),
            ("minimum gap", f"{format_quantity(result.minimum_gap[i], 'nm')} at r = "
                            f"{format_quantity(result.minimum_gap_radius[i], 'um')}"),
        ]
    rows.append(("shape", str(result.shape_class)))
    rows.append(("dimple radii", _fmt_radii(result.dimple_radii)))
    contact = result.contact
    rows.append(("contact", "none" if contact is None else
                 f"at t = {format_quantity(contact.time, 's')}, "
                 f"r = {format_quantity(contact.radius, 'um')}"))
    stats = dict(result.stats or {})
    if "wall_time" in stats:
        rows.append(("wall time", f"{stats['wall_time']:.3g} s"))
    solver = []
    for key, label in (("steps", "steps"), ("rejected_steps", "rejected"),
                       ("newton_iterations", "Newton iterations"),
                       ("lu_decompositions", "LU decompositions")):
        if key in stats:
            solver.append(f"{stats[key]} {label}")
    if "error_estimate" in stats:
        solver.append(f"error estimate {float(stats['error_estimate']):.2g}")
    if solver:
        rows.append(("solver", ", ".join(solver)))
    width = max(len(label) for label, _ in rows)
    lines = [_describe_scenario(s)] if s is not None else []
    lines += [f"  {label.ljust(width)}  {value}" for label, value in rows]
    return "\n".join(lines)


# ------------------------------------------------------------------------------ commands
def cmd_run(args: argparse.Namespace) -> int:
    """``drainage run``: simulate and summarise."""
    scenario = _load(args.scenario)
    out_dir = Path(args.output) if args.output is not None else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)  # fail before a long run, not after
    from .solver.simulation import simulate
    from .solver.stepper import DrainageSolverError

    bar = None
    if not args.quiet and sys.stderr.isatty():
        bar = ProgressBar(sys.stderr, scenario.protocol.end_time)
    try:
        result = simulate(scenario, progress=bar)
    except DrainageSolverError as exc:
        raise CommandError(f"solver failed: {exc}", EXIT_SOLVER_FAILED) from None
    finally:
        if bar is not None:
            bar.close()
    written = []
    if out_dir is not None:
        from .scenario.csv_io import write_profiles, write_timeseries

        for name, writer in (("timeseries.csv", write_timeseries),
                             ("profiles.csv", write_profiles)):
            path = out_dir / name
            writer(result, path)
            written.append(str(path))
    if not args.quiet:
        print(format_summary(result))
        if written:
            print("wrote " + ", ".join(written))
    return EXIT_OK


def cmd_show(args: argparse.Namespace) -> int:
    """``drainage show``: validate a scenario, print it in SI with its dimensionless groups."""
    from .scenario.toml_io import scenario_to_toml

    scenario = _load(args.scenario)
    d = scenario.dimensionless()
    print(scenario_to_toml(scenario), end="")
    print(f"# r_max = {scenario.outer_radius!r} m")
    for key, value in d.as_dict().items():
        print(f"# {key} = {'none' if value is None else f'{value:.6g}'}")
    return EXIT_OK


def cmd_build_fmus(args: argparse.Namespace) -> int:
    """``drainage build-fmus``: build the three FMI 2.0 co-simulation FMUs with pythonfmu."""
    from .cosim.fmu_build import build_fmus

    paths = build_fmus(args.output)
    if not args.quiet:
        for path in paths:
            print(f"wrote {path}")
    return EXIT_OK


def _require(module: str, command: str) -> None:
    """Exit 2 with an install hint if an optional dependency is missing."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise CommandError(f"'drainage {command}' needs the Python package {module!r}: "
                           "pip install 'drainage-model[science]'")


def cmd_figures(args: argparse.Namespace) -> int:
    """``drainage figures``: draw the paper's figures (model counterparts) as PNGs."""
    _require("matplotlib", "figures")
    from .science.figures import facts_json, make_figures
    from .solver.stepper import DrainageSolverError

    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    log = None if args.quiet else print
    try:
        fs = make_figures(out, args.only or None, radial_nodes=args.radial_nodes, log=log)
    except DrainageSolverError as exc:
        raise CommandError(f"solver failed: {exc}", EXIT_SOLVER_FAILED) from None
    if args.facts is not None:
        Path(args.facts).write_text(facts_json(fs.facts) + "\n", encoding="utf-8")
    if not args.quiet:
        f = fs.facts
        for key, label in (("fig3b_wimple_onset_hs35_s", "wimple onset, T = 0.28, hs = 35 nm"),
                           ("fig3b_wimple_onset_noslip_s", "wimple onset, T = 0.28, no slip"),
                           ("fig3b_dimple_onset_noslip_s", "dimple onset, half-space, no slip"),
                           ("fig3b_dimple_onset_hs35_s", "dimple onset, half-space, hs = 35 nm")):
            if f.get(key) is not None:
                print(f"  {label}: {f[key]:.2f} s")
        for key in ("fig6a_T0.3", "fig6a_T1.6"):
            if key in f:
                print(f"  Stefan-Reynolds tau ({key[6:]}): {f[key]['tau_s']:.1f} s")
        print(f"{len(fs.paths)} figure(s) in {out} ({fs.simulation_time:.1f} s of simulation)")
    return EXIT_OK


def cmd_fit(args: argparse.Namespace) -> int:
    """``drainage fit``: fit the shifted plane (and optionally E) to measured curves."""
    from .scenario.units import to_si
    from .science.fitting import (
        FitError,
        ModelRunError,
        fit_curves,
        parse_initial,
        plot_fit,
        read_curve,
        write_fit_json,
    )

    out_dir = Path(args.output) if args.output is not None else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
    try:
        curves = [read_curve(p) for p in args.data]
        if args.scenario:
            if len(args.scenario) not in (1, len(curves)):
                raise FitError(f"{len(args.scenario)} --scenario options for {len(curves)} "
                               "data files: give one for all files or one per file")
            scenarios = [_load(p) for p in args.scenario]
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
        result = fit_curves(curves, scenarios, args.fit or ["shifted_plane"], initial=initial,
                            radial_nodes=args.radial_nodes, rtol=args.rtol,
                            use_force=args.use_force, sigma_gap=sigma_gap,
                            sigma_force=sigma_force, log=log)
    except ModelRunError as exc:
        raise CommandError(str(exc), EXIT_SOLVER_FAILED) from None
    except FitError as exc:
        raise CommandError(str(exc)) from None
    written = []
    if out_dir is not None:
        written.append(str(write_fit_json(result, out_dir / "fit.json")))
        written.append(str(plot_fit(result, out_dir / "fit.png")))
    if not args.quiet:
        print(result.summary())
        if written:
            print("wrote " + ", ".join(written))
    return EXIT_OK


def cmd_sweep(args: argparse.Namespace) -> int:
    """``drainage sweep``: run a parameter grid or list on Dask, gather one table."""
    for module in ("distributed", "xarray", "netCDF4", "tqdm"):
        _require(module, "sweep")
    from .science.sweep import (
        SchedulerError,
        load_sweep,
        run_sweep,
        summary_text,
        write_netcdf,
        write_table,
    )

    spec = load_sweep(args.sweep)
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    if not args.quiet:
        print(f"sweep {spec.name!r}: {len(spec.scenarios)} scenarios, swept "
              f"{', '.join(spec.swept) or 'nothing'}")
    try:
        result = run_sweep(spec, workers=args.workers, scheduler=args.scheduler,
                           progress=False if args.quiet else None)
    except SchedulerError as exc:
        raise CommandError(str(exc)) from None
    paths = [write_table(result, out / "sweep.csv"), write_netcdf(result, out / "sweep.nc")]
    if not args.quiet:
        print(summary_text(result))
        print("wrote " + ", ".join(str(p) for p in paths))
    return EXIT_SOLVER_FAILED if result.n_failed else EXIT_OK


def cmd_build_ssp(args: argparse.Namespace) -> int:
    """``drainage build-ssp``: pack the SSP systems (building missing FMUs first)."""
    from .cosim.ssp_build import build_ssp

    try:
        paths = build_ssp(args.output, args.fmu_dir)
    except RuntimeError as exc:
        raise CommandError(str(exc).splitlines()[0], EXIT_SOLVER_FAILED) from None
    if not args.quiet:
        for path in paths:
            print(f"wrote {path}")
    return EXIT_OK


def cmd_cosim(args: argparse.Namespace) -> int:
    """``drainage cosim``: run an SSP system on a co-simulation engine."""
    from .cosim.ssp_run import EngineUnavailable, SystemInputError, read_system, run_system
    from .scenario.units import to_si

    step = to_si(args.step, "time", "--step") if args.step is not None else None
    if step is not None and not step > 0:
        raise CommandError(f"--step = {args.step!r} is invalid: must be > 0 s")
    stop = to_si(args.stop_time, "time", "--stop-time") if args.stop_time is not None else None
    out_dir = Path(args.output) if args.output is not None else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)  # fail before a long run, not after
    try:
        if step is None:
            step = read_system(args.ssp, args.parameter_set).step_hint or 0.1
        result = run_system(args.ssp, args.engine, step, args.parameter_set, stop)
    except (SystemInputError, EngineUnavailable) as exc:
        raise CommandError(str(exc).splitlines()[0]) from None
    except Exception as exc:  # EngineError and anything the engine raised
        raise CommandError(f"co-simulation failed: {str(exc).splitlines()[0]}",
                           EXIT_SOLVER_FAILED) from None
    written = []
    if out_dir is not None:
        from .scenario.csv_io import write_timeseries

        path = out_dir / "timeseries.csv"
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


def _positive_int(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid integer {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {n}")
    return n


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with one subparser per command."""
    try:
        from importlib.metadata import version

        ver = version("drainage-model")
    except Exception:
        ver = "unknown"
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Stratified elastohydrodynamic drainage of a soft, slippery contact "
                    "(Wang & Frechette 2018).",
    )
    parser.add_argument("--version", action="version", version=f"drainage-model {ver}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="simulate a scenario and print a summary",
                         description="Simulate SCENARIO.toml (default: the built-in Fig. 4b "
                                     "scenario) and print a summary in user units.")
    run.add_argument("scenario", nargs="?", metavar="SCENARIO.toml",
                     help="scenario file (default: built-in Fig. 4b scenario)")
    run.add_argument("-o", "--output", metavar="DIR",
                     help="write DIR/timeseries.csv and DIR/profiles.csv (SI units)")
    run.add_argument("-q", "--quiet", action="store_true",
                     help="print nothing on success (no summary, no progress bar)")
    run.set_defaults(func=cmd_run)

    show = sub.add_parser("show", help="validate a scenario and print it in SI units",
                          description="Validate SCENARIO.toml (default: built-in Fig. 4b) and "
                                      "print it as TOML in SI units with its dimensionless "
                                      "groups.")
    show.add_argument("scenario", nargs="?", metavar="SCENARIO.toml")
    show.set_defaults(func=cmd_show)

    fmus = sub.add_parser("build-fmus", help="build the FMI 2.0 co-simulation FMUs",
                          description="Build SoftContactDrainage.fmu, DriveMotor.fmu and "
                                      "CantileverSpring.fmu (pythonfmu, state handling on) "
                                      "into DIR and validate them with fmpy.")
    fmus.add_argument("-o", "--output", metavar="DIR", default="build/fmu",
                      help="output folder (default: build/fmu)")
    fmus.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    fmus.set_defaults(func=cmd_build_fmus)

    from .science.figures import FIGURES  # light: matplotlib is imported only when drawing

    figs = sub.add_parser("figures", help="draw the paper's figures (model counterparts)",
                          description="Simulate the cases of Wang & Frechette (2018) Figs. 3a, "
                                      "3b, 4a, 4b, 5a, 5b, 6a and S4 and write one PNG per "
                                      "figure to DIR.")
    figs.add_argument("-o", "--output", metavar="DIR", required=True,
                      help="directory for the PNGs (created)")
    figs.add_argument("--only", action="append", choices=list(FIGURES), metavar="NAME",
                      help="draw only this figure (repeatable): " + ", ".join(FIGURES))
    figs.add_argument("--radial-nodes", type=_positive_int, metavar="N",
                      help="radial grid size of every run (default: the scenarios' 200)")
    figs.add_argument("--facts", metavar="FILE.json",
                      help="write the measured numbers (onset times, tau, gaps) as JSON")
    figs.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    figs.set_defaults(func=cmd_figures)

    fit = sub.add_parser("fit", help="fit the shifted plane (and E) to measured curves",
                         description="Least-squares fit of parameters shared by all data "
                                     "files (columns time, central_gap, optional "
                                     "hydrodynamic_force; our timeseries.csv in SI or a CSV "
                                     "with units in the header such as 'time [s],"
                                     "central_gap [nm]').")
    fit.add_argument("data", nargs="+", metavar="DATA.csv", help="measured drainage curves")
    fit.add_argument("-s", "--scenario", action="append", metavar="S.toml",
                     help="scenario of the experiment: once for all files or once per file "
                          "(default: the scenario in a timeseries.csv header)")
    fit.add_argument("--fit", action="append", choices=["shifted_plane", "youngs_modulus"],
                     help="parameter to fit (repeatable; default shifted_plane)")
    fit.add_argument("--initial", action="append", metavar="NAME=VALUE",
                     help="starting value, e.g. shifted_plane='10 nm' (default: the "
                          "scenario's value)")
    fit.add_argument("--use-force", action="store_true",
                     help="fit the hydrodynamic_force column too")
    fit.add_argument("--sigma-gap", default="1 nm", metavar="LENGTH",
                     help="weight of the gap residuals (default 1 nm)")
    fit.add_argument("--sigma-force", default="1 uN", metavar="FORCE",
                     help="weight of the force residuals (default 1 uN)")
    fit.add_argument("--radial-nodes", type=_positive_int, default=120, metavar="N",
                     help="radial nodes of the inner simulations (default 120)")
    fit.add_argument("--rtol", type=float, default=1e-6,
                     help="solver tolerance of the inner simulations (default 1e-6)")
    fit.add_argument("-o", "--output", metavar="DIR",
                     help="write DIR/fit.json (SI) and DIR/fit.png")
    fit.add_argument("-v", "--verbose", action="store_true",
                     help="print every model evaluation")
    fit.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    fit.set_defaults(func=cmd_fit)

    sweep = sub.add_parser("sweep", help="run a parameter sweep on Dask",
                           description="Run the scenarios of SWEEP.toml ([grid] and/or "
                                       "[[cases]]) in parallel on Dask and write "
                                       "DIR/sweep.csv and DIR/sweep.nc.")
    sweep.add_argument("sweep", metavar="SWEEP.toml")
    sweep.add_argument("-o", "--output", metavar="DIR", required=True)
    sweep.add_argument("-w", "--workers", type=_positive_int, metavar="N",
                       help="worker processes of the local cluster (default: CPU count)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="use a running Dask scheduler, e.g. tcp://host:8786 "
                            "(instead of a local cluster)")
    sweep.add_argument("-q", "--quiet", action="store_true",
                       help="print nothing on success (no progress bar)")
    sweep.set_defaults(func=cmd_sweep)

    bssp = sub.add_parser("build-ssp", help="pack the SSP systems (.ssp) with the FMUs",
                          description="Pack ConstantVelocityApproach.ssp and "
                                      "ConstantForceDrainage.ssp (SSP 1.0, one variant .ssd per "
                                      "parameter set) into DIR; the FMUs come from --fmu-dir "
                                      "and are built there if missing.")
    bssp.add_argument("-o", "--output", metavar="DIR", default="build/ssp",
                      help="output folder (default: build/ssp)")
    bssp.add_argument("--fmu-dir", metavar="DIR",
                      help="folder of the FMUs (default: DIR/../fmu, i.e. build/fmu)")
    bssp.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    bssp.set_defaults(func=cmd_build_ssp)

    cosim = sub.add_parser("cosim", help="run an SSP system on a co-simulation engine",
                           description="Run SYSTEM.ssp on libcosim, fmpy or OMSimulator with a "
                                       "fixed communication step and write DIR/timeseries.csv "
                                       "(the columns of 'drainage run').")
    cosim.add_argument("ssp", metavar="SYSTEM.ssp")
    cosim.add_argument("--engine", choices=("libcosim", "fmpy", "omsimulator"),
                       default="libcosim", help="co-simulation engine (default: libcosim)")
    cosim.add_argument("--step", metavar="TIME",
                       help="communication step, e.g. 0.1s (default: the system's step hint)")
    cosim.add_argument("--parameter-set", metavar="NAME",
                       help="variant NAME.ssd of the archive (default: SystemStructure.ssd)")
    cosim.add_argument("--stop-time", metavar="TIME",
                       help="end time (default: the DefaultExperiment stop time)")
    cosim.add_argument("-o", "--output", metavar="DIR", help="write DIR/timeseries.csv (SI)")
    cosim.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    cosim.set_defaults(func=cmd_cosim)
    return parser


def _error(message: str) -> None:
    print(f"{PROG}: error: {' '.join(str(message).split())}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``drainage`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except ParameterError as exc:  # includes ScenarioFileError
        _error(str(exc))
        return EXIT_USAGE
    except OSError as exc:
        _error(_os_error_text(exc))
        return EXIT_USAGE
    except CommandError as exc:
        _error(str(exc))
        return exc.status
    except KeyboardInterrupt:
        print(f"\n{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    finally:
        try:
            sys.stdout.flush()
        except (OSError, ValueError):
            pass


if __name__ == "__main__":
    sys.exit(main())
