"""Command line interface: ``drainage <command> ...``.

Commands:

* ``drainage run [SCENARIO.toml] [--output DIR] [--quiet]``: simulate a scenario (default: the
  built-in Fig. 4b scenario), print a summary in user units, optionally write
  ``DIR/timeseries.csv`` and ``DIR/profiles.csv``.
* ``drainage show [SCENARIO.toml]``: validate a scenario and print it (TOML, SI units) with its
  dimensionless groups.
* ``drainage examples [--output DIR] [--force]``: list the example scenario files shipped with
  the package, or copy them into DIR (:mod:`drainage_model.scenario.bundled`).
* ``drainage build-ssp [--output DIR] [--fmu-dir DIR]``: pack the SSP systems
  (:mod:`drainage_model.cosim.ssp_build`).
* ``drainage cosim SYSTEM.ssp --engine libcosim|fmpy|omsimulator --step 0.1s
  [--parameter-set NAME] [--output DIR]``: run an SSP system (:mod:`drainage_model.cosim.ssp_run`);
  ``--master jacobi|adaptive [--tolerance TOL]`` runs it on the package's own masters instead
  (:mod:`drainage_model.cosim.ssp_master`).

Exit status: 0 on success, 2 for invalid input (bad parameter, malformed scenario file,
unreadable file or unwritable output: one line ``drainage: error: <message>`` on stderr, no
traceback), 1 if the solver fails, 130 on Ctrl-C (one line ``drainage: interrupted``), 141
(128 + SIGPIPE, what a shell reports for a tool ended by a closed pipe) without a message when
stdout is closed early (``drainage run | head -1``). Warnings (legal but suspicious input, a
profile time the run did not reach) are one line ``drainage: warning: <message>`` on stderr,
also with ``--quiet``. An output directory is created only when there is something to write;
a failed or interrupted command removes the files and directories it created (never what was
there before), with one deliberate exception: ``drainage sweep`` keeps every case it finished
(``DIR/cases``), says how many, and ``--resume`` finishes the sweep (SIGTERM stops it like
Ctrl-C, exit 143). Every output file is written to a temporary file in its directory and renamed
into place, so no file under an output's name is ever truncated. One function per command
(``cmd_<name>``); new commands register in :func:`build_parser`.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

from .scenario.errors import DrainageWarning, ParameterError, RunWarning, plain_numbers
from .scenario.parameters import Scenario
from .scenario.units import format_quantity

#: How ``drainage run`` names an estimate that is not a Richardson pair.
_ESTIMATE_METHODS = {
    "exact_rigid_ode": "rigid wall: the exact scalar ODE",
    "rigid_first_order": "rigid-wall ODE: the coating's deformation is below the accuracy "
                         "(first-order bound)",
}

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


# ------------------------------------------------------------------------------- helpers
def _load(path: str | None) -> Scenario:
    if path is None:
        return Scenario.default()
    from .scenario.toml_io import load_scenario

    return load_scenario(path)


def _length_arg(text: str, option: str, *, positive: bool = True,
                like: str | None = None) -> float:
    """A command-line length (``"0.05 nm"``; a bare number is SI, metres, as in scenario
    files); with ``positive`` it must be finite and > 0 (the error names ``option``). ``like``
    (a dotted scenario parameter): a bare number outside its plausible band warns as it does
    in a scenario file (``--radius 3.175`` is 3.175 m)."""
    from .scenario.units import to_si

    value: Any = text
    try:
        value = float(text)
    except ValueError:
        pass
    v = to_si(value, "length", option)
    if positive and not (v > 0 and v < float("inf")):
        raise CommandError(f"{option} = {text!r} is invalid: must be a length > 0")
    if like is not None:
        _warn_bare(like, text, v, option)
    return v


def _warn_bare(dotted: str, text: str, value: float, option: str) -> None:
    """A :class:`PlausibilityWarning` for a bare number outside ``dotted``'s band."""
    from .scenario.errors import PlausibilityWarning
    from .scenario.toml_io import bare_number_message

    message = bare_number_message(dotted, text, value, label=option)
    if message:
        warnings.warn(PlausibilityWarning(message), stacklevel=3)


def _with_accuracy(scenario: Scenario, text: str) -> Scenario:
    """``scenario`` with ``numerics.accuracy`` from a command-line length (``"0.05 nm"``)."""
    import dataclasses as dc

    accuracy = _length_arg(text, "numerics.accuracy", positive=False)  # range: Numerics
    return dc.replace(scenario, numerics=dc.replace(scenario.numerics, accuracy=accuracy))


def _os_error_text(exc: OSError) -> str:
    if exc.strerror and exc.filename is not None:
        return f"{exc.strerror}: {exc.filename}"
    return " ".join(str(exc).split())


class OutputDir:
    """An output directory (``--output DIR``) that exists only if something was written.

    :meth:`check` (before a long run) refuses a path that cannot become a writable directory
    (a file in the way, no permission) without creating anything; :meth:`file` creates the
    missing directories on the first write and records the files that did not exist;
    :meth:`rollback` (after a failure or Ctrl-C) removes those files and the directories this
    object created, innermost first, and never anything that existed before. ``None`` as the
    path: no output (every method is a no-op).
    """

    def __init__(self, path: str | os.PathLike[str] | None) -> None:
        self.root = Path(path) if path is not None else None
        self._made_dirs: list[Path] = []
        self._new_files: list[Path] = []

    def check(self) -> None:
        """Raise :class:`OSError` (reported as exit 2) if ``root`` cannot be written."""
        if self.root is None:
            return
        existing = self.root
        while not existing.exists() and existing != existing.parent:
            existing = existing.parent
        if not existing.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), str(existing))
        if not os.access(existing, os.W_OK | os.X_OK):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(existing))

    def file(self, name: str) -> Path:
        """``root / name``, creating ``root`` (and its missing parents) first."""
        assert self.root is not None
        missing = []
        d = self.root
        while not d.exists() and d != d.parent:
            missing.append(d)
            d = d.parent
        for d in reversed(missing):
            d.mkdir()
            self._made_dirs.append(d)
        target = self.root / name
        if not target.exists():
            self._new_files.append(target)
        return target

    def rollback(self) -> None:
        """Remove what this object created (files first, then empty directories)."""
        for f in reversed(self._new_files):
            try:
                f.unlink()
            except OSError:
                pass
        for d in reversed(self._made_dirs):
            try:
                d.rmdir()
            except OSError:  # not empty: something else wrote there
                pass
        self._new_files.clear()
        self._made_dirs.clear()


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
        self.scenario: Scenario | None = None

    def forecast(self, forecast: Any) -> None:
        """A run forecast to be long: its one-line note, before the bar is drawn."""
        _forecast_note(self.stream, forecast, self.scenario)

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


def _forecast_note(stream: TextIO, forecast: Any, scenario: Scenario | None) -> None:
    """Print the one-line note of a run forecast to last long, take much memory or write
    many rows (:class:`~drainage_model.solver.forecast.Forecast`), before it starts."""
    if scenario is not None and forecast.is_long():
        stream.write(f"{PROG}: note: {forecast.message(scenario)}\n")
        stream.flush()


class ProgressLog:
    """Progress callback ``f(t_current, t_end)`` for a stream that is not a terminal (a log
    file, a CI job): one line ``drainage: progress: ...`` every ``interval`` seconds, the first
    after ``interval`` (short runs stay silent); ``clock`` is the time source (tests)."""

    def __init__(self, stream: TextIO, total: float, *, interval: float = 10.0,
                 clock=time.monotonic, scenario: Scenario | None = None) -> None:
        self.stream, self.total, self.interval, self.clock = stream, float(total), interval, clock
        self.scenario = scenario
        self._start = clock()
        self._last = self._start

    def forecast(self, forecast: Any) -> None:
        _forecast_note(self.stream, forecast, self.scenario)

    def __call__(self, t_current: float, t_end: float) -> None:
        now = self.clock()
        if now - self._last < self.interval:
            return
        self._last = now
        total = max(self.total, float(t_end)) or 1.0
        frac = min(max(float(t_current) / total, 0.0), 1.0)
        elapsed = now - self._start
        self.stream.write(f"{PROG}: progress: {100 * frac:.1f} %, t = {t_current:.4g} / "
                          f"{total:.4g} s ({elapsed:.0f} s elapsed)\n")
        self.stream.flush()

    def close(self) -> None:
        """Nothing to erase (the lines stay in the log)."""


def _fmt_radii(radii: Sequence[float]) -> str:
    if not radii:
        return "none"
    return ", ".join(format_quantity(r, "um") for r in radii)


def _fmt_dimple_radii(result: Any) -> str:
    """The dimple radii; a wimple's two with their names (the paper's Fig. 3a): r_d1, the
    outer (primary) dimple radius, and r_d2, the inner (secondary) one (see
    :mod:`drainage_model.physics.morphology`)."""
    radii = tuple(result.dimple_radii)
    inner = getattr(result, "secondary_radius", None)
    if result.shape_class == "wimple" and radii and inner is not None:
        return (f"r_d1 = {format_quantity(radii[-1], 'um')} (outer), "
                f"r_d2 = {format_quantity(inner, 'um')} (inner)")
    return _fmt_radii(radii)


def _fmt_rebound(rb: Any) -> str:
    """A free sphere's impact: turning point, apparent contact, exit and restitution."""
    if not rb.rebounded:
        return "none: the sphere did not turn within the run"
    parts = [f"turned at t = {format_quantity(rb.turning_time, 'ms')}, D = "
             f"{format_quantity(rb.least_separation, 'nm')}",
             f"least film {format_quantity(rb.minimum_gap, 'nm')}"]
    if math.isfinite(rb.contact_time):
        parts.append(f"apparent contact (D < 0) {format_quantity(rb.contact_time, 'ms')}")
    if math.isfinite(rb.restitution):
        parts.append(f"restitution {rb.restitution:.4g} (at the starting gap)")
    else:
        parts.append("not back at the starting gap by the end (no restitution)")
    return ", ".join(parts)


def _groups(s: Scenario):
    """The scenario's dimensionless groups at its motor's speed (a recorded trajectory's
    fastest segment: the file is read here, not by Scenario)."""
    if s.protocol.trajectory is not None:
        from .scenario.motor_program import motor_program_for

        speed = max(abs(float(v)) for v in motor_program_for(s.protocol).velocities)
        return s.dimensionless(speed=speed)
    return s.dimensionless()


def _describe_scenario(s: Scenario) -> str:
    d = _groups(s)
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
    est = getattr(result, "error_estimate", None)

    def pm(value: float, unit: str, error: float | None) -> str:
        """``value ± error`` in one unit (the estimate of the largest error over the run)."""
        text = format_quantity(value, unit)
        return text if error is None else f"{text} ± {format_quantity(error, unit, digits=2)}"

    if len(result.time):
        i = -1
        f_err = None
        if est is not None and len(result.hydrodynamic_force):
            f_err = est.force * max(abs(float(f)) for f in result.hydrodynamic_force)
        rows += [
            ("final time", format_quantity(result.time[i], "s")),
            ("central gap", pm(result.central_gap[i], "nm",
                               None if est is None else est.central_gap)),
            ("hydrodynamic force", pm(result.hydrodynamic_force[i], "mN", f_err)),
        ]
        series = getattr(result, "series", None) or {}
        if "surface_force" in series:
            rows += [("surface force", format_quantity(series["surface_force"][i], "mN")
                      + " (the spring reads "
                      + format_quantity(result.hydrodynamic_force[i] + series["surface_force"][i],
                                        "mN") + ")")]
        rows += [
            ("minimum gap", pm(result.minimum_gap[i], "nm",
                               None if est is None else est.minimum_gap)
             + f" at r = {format_quantity(result.minimum_gap_radius[i], 'um')}"),
        ]
        if "sphere_velocity" in series:
            rows.append(("sphere velocity", format_quantity(series["sphere_velocity"][i],
                                                            "um/s")))
    rows.append(("shape", str(result.shape_class)))
    rows.append(("dimple radii", _fmt_dimple_radii(result)))
    contact = result.contact
    kind = getattr(contact, "kind", "closed")
    kind = "" if kind == "closed" else f" ({kind})"
    dt_contact = None if est is None else getattr(est, "contact_time", None)
    when = "" if contact is None else format_quantity(contact.time, "s")
    if contact is not None and dt_contact is not None:
        when += f" ± {format_quantity(dt_contact, 's', digits=2)}"
    rows.append(("contact", "none" if contact is None else
                 f"at t = {when}, r = {format_quantity(contact.radius, 'um')}{kind}"))
    rebound = getattr(result, "rebound", None)
    if rebound is not None:
        rows.append(("rebound", _fmt_rebound(rebound)))
    if s is not None and getattr(s, "surface_forces", None) is not None \
            and s.surface_forces.active:
        from .physics.surface_forces import disjoining_pressure_for

        for text in disjoining_pressure_for(s).summary():
            rows.append(("surface forces", text))
    clamped = (getattr(result, "extra", None) or {}).get("clamped_gap")
    if clamped is not None:
        rows.append(("note", f"gaps below 0 at contact (down to "
                             f"{format_quantity(clamped, 'nm')}, rounding) are reported as 0"))
    stats = dict(result.stats or {})
    if est is not None:
        numerics = (f"{stats['radial_nodes']} nodes, rtol {stats['rtol']:.2g}"
                    if "radial_nodes" in stats and "rtol" in stats
                    else _ESTIMATE_METHODS.get(est.method, est.method))
        asked = f"{format_quantity(est.accuracy, 'nm', digits=2)} asked, "
        if getattr(est, "compared", True):
            verdict = "met" if est.met else "NOT met"
            rows.append(("accuracy", f"{asked}{verdict}: profile error <= "
                                     f"{format_quantity(est.profile, 'nm', digits=2)} in the "
                                     f"contact zone ({numerics})"))
        else:
            rows.append(("accuracy", f"{asked}not estimated: the run and its companion "
                                     f"share no sample after t = 0 ({numerics})"))
    if "wall_time" in stats:
        rows.append(("wall time", f"{stats['wall_time']:.3g} s"))
    solver = []
    if stats.get("method") == "rigid_scalar":  # no time steps of the PDE solver
        solver.append(f"scalar ODE of the rigid wall, {stats.get('nfev', 0)} evaluations")
    for key, label in (("steps", "steps"), ("rejected_steps", "rejected"),
                       ("newton_iterations", "Newton iterations"),
                       ("lu_decompositions", "LU decompositions")):
        if key in stats and stats.get("method") != "rigid_scalar":
            solver.append(f"{stats[key]} {label}")
    if "error_estimate" in stats:
        solver.append(f"largest local error {float(stats['error_estimate']):.2g} of the tolerance")
    if solver:
        rows.append(("solver", ", ".join(solver)))
    width = max(len(label) for label, _ in rows)
    lines = [_describe_scenario(s)] if s is not None else []
    lines += [f"  {label.ljust(width)}  {value}" for label, value in rows]
    return "\n".join(lines)


def _warn_gap_range(scenario, result) -> None:
    """A :class:`RunWarning` if the run's central gap left the lubrication range."""
    from .scenario.lubrication_range import gap_range_message

    text = gap_range_message(scenario, result.time, result.central_gap)
    if text:
        warnings.warn(RunWarning(text), stacklevel=2)


# ------------------------------------------------------------------------------ commands
def cmd_run(args: argparse.Namespace) -> int:
    """``drainage run``: simulate and summarise; warn about profile times not reached."""
    scenario = _load(args.scenario)
    if getattr(args, "accuracy", None) is not None:
        scenario = _with_accuracy(scenario, args.accuracy)
    if getattr(args, "strict_accuracy", False):
        import dataclasses as dc

        scenario = dc.replace(scenario, numerics=dc.replace(scenario.numerics,
                                                            on_accuracy_miss="error"))
    out = OutputDir(args.output)
    out.check()  # fail before a long run, not after; create the directory only to write
    from .solver.forecast import output_warning

    too_many_rows = output_warning(scenario)
    if too_many_rows:
        warnings.warn(RunWarning(too_many_rows), stacklevel=1)
    import importlib

    from .solver.stepper import DrainageSolverError

    simulation = importlib.import_module(".solver.simulation", __package__)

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
        from .scenario.csv_io import write_profiles, write_timeseries

        try:
            for name, writer in (("timeseries.csv", write_timeseries),
                                 ("profiles.csv", write_profiles)):
                path = out.file(name)
                writer(result, path)
                written.append(str(path))
        except BaseException:  # a failed or interrupted write leaves nothing of its own
            out.rollback()
            raise
    if not args.quiet:
        print(format_summary(result))
        if written:
            print("wrote " + ", ".join(written))
    return EXIT_OK


def cmd_show(args: argparse.Namespace) -> int:
    """``drainage show``: validate a scenario, print it in SI with its dimensionless groups."""
    from .scenario.toml_io import scenario_to_toml

    scenario = _load(args.scenario)
    d = _groups(scenario)
    print(scenario_to_toml(scenario), end="")
    print(f"# r_max = {scenario.outer_radius!r} m")
    for key, value in d.as_dict().items():
        print(f"# {key} = {'none' if value is None else f'{value:.6g}'}")
    if scenario.surface_forces.active:
        from .physics.surface_forces import disjoining_pressure_for

        for text in disjoining_pressure_for(scenario).summary():
            print(f"# surface forces: {text}")
    from .physics.viscoelastic import rheology_lines

    for text in rheology_lines(scenario.coating):
        print(f"# {text}")
    return EXIT_OK


def cmd_build_fmus(args: argparse.Namespace) -> int:
    """``drainage build-fmus``: build the co-simulation FMUs (the four FMI 2.0 FMUs with
    pythonfmu, or the three FMI 3.0 FMUs with pythonfmu3 for ``--fmi-version 3``)."""
    from .cosim.fmu_build import build_fmus

    paths = build_fmus(args.output, fmi_version=args.fmi_version)
    if not args.quiet:
        for path in paths:
            print(f"wrote {path}")
    return EXIT_OK


def cmd_examples(args: argparse.Namespace) -> int:
    """``drainage examples``: list the shipped example files (path and first comment line), or
    copy them into ``--output DIR`` so that an installed copy has files to run and edit."""
    from .scenario.bundled import example_files

    files = example_files()
    if args.output is None:
        for path in files:
            lines = path.read_text(encoding="utf-8").splitlines()
            about = next((ln.lstrip("# ").strip() for ln in lines if ln.startswith("#")), "")
            print(f"{path}  {about}".rstrip())
        return EXIT_OK
    out = Path(args.output)
    clashes = [out / p.name for p in files if (out / p.name).exists()
               and (out / p.name).read_bytes() != p.read_bytes()]
    if clashes and not args.force:
        raise CommandError(f"{clashes[0]} exists and differs from the shipped "
                           f"{clashes[0].name} ({len(clashes)} such file(s) in {out}); "
                           "use --force to overwrite")
    out.mkdir(parents=True, exist_ok=True)
    for path in files:
        (out / path.name).write_bytes(path.read_bytes())
        if not args.quiet:
            print(f"wrote {out / path.name}")
    return EXIT_OK


def _require(module: str, command: str, alternative: str = "") -> None:
    """Exit 2 with an install hint (and ``alternative``, a way around it) if an optional
    dependency is missing."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise CommandError(f"'drainage {command}' needs the Python package {module!r}: "
                           "pip install 'drainage-model[science]'" + alternative)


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
    """``drainage fit``: fit the shifted plane (and optionally E) to measured curves. A fit
    with warnings (:attr:`FitResult.warnings`: not converged, a parameter undetermined, a
    residual far above the data's scatter) prints and writes its result, then one
    ``drainage: warning:`` line per problem on stderr, and exits with status 1."""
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
        radial_nodes, rtol = args.radial_nodes, args.rtol
        if args.accuracy is not None:
            scenarios = [_with_accuracy(sc, args.accuracy) for sc in scenarios]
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
    if out_dir is not None:
        written.append(str(write_fit_json(result, out_dir / "fit.json")))
        written.append(str(plot_fit(result, out_dir / "fit.png")))
    if not args.quiet or result.warnings:
        print(result.summary())
        if written:
            print("wrote " + ", ".join(written))
    for warning in result.warnings:  # a poor fit is not a success: exit status 1
        print(f"{PROG}: warning: {' '.join(warning.split())}", file=sys.stderr)
    return EXIT_SOLVER_FAILED if result.warnings else EXIT_OK


def cmd_indent(args: argparse.Namespace) -> int:
    """``drainage indent``: the reduced modulus E* of a bonded coating from spherical
    indentation data with Shull's finite-thickness corrections (eq. S5 of Wang & Frechette
    2018's supplementary, :mod:`drainage_model.science.indentation`). Prints E*, E = E*(1 -
    nu^2), their standard errors, the number of points and the a/delta range (MPa); data beyond
    the calibrated a/delta range give a ``drainage: warning:`` line (exit status 0: the fit is
    made, its corrections extrapolated). ``--output DIR`` writes ``DIR/indent.json`` (SI) and
    ``DIR/indent.png``."""
    from .science.indentation import (
        IndentationFitError,
        plot_indentation,
        read_indentation_csv,
        write_indentation_json,
    )

    radius = _length_arg(args.radius, "--radius", like="geometry.sphere_radius")
    thickness = _length_arg(args.thickness, "--thickness", like="coating.thickness")
    out = OutputDir(args.output)
    out.check()
    if out.root is not None and args.plot:
        _require("matplotlib", "indent", ", or --no-plot")
    try:
        data = read_indentation_csv(args.data)
        result = data.fit(radius=radius, thickness=thickness, poisson=args.poisson,
                          friction=args.friction)
    except IndentationFitError as exc:
        raise CommandError(str(exc)) from None
    written = []
    if out.root is not None:
        try:
            written.append(str(write_indentation_json(result, out.file("indent.json"))))
            if args.plot:
                written.append(str(plot_indentation(result, out.file("indent.png"))))
        except BaseException:  # a failed or interrupted write leaves nothing of its own
            out.rollback()
            raise
    if not args.quiet:
        print(result.summary())
        if written:
            print("wrote " + ", ".join(written))
    for warning in result.warnings:
        print(f"{PROG}: warning: {' '.join(warning.split())}", file=sys.stderr)
    return EXIT_OK


def _dynamic_at(scenario, frequency: float, amplitude: float, distances, method: str):
    """One frequency of ``drainage dynamic`` (a Dask task: top level, picklable)."""
    from .science.dynamic import dynamic_response

    return dynamic_response(scenario, frequency=frequency, amplitude=amplitude,
                            distances=distances, method=method)


def _check_distances(scenario: Scenario, text: str, distances) -> None:
    """Each ``--distances`` value is the start gap of a run: bare numbers are warned about
    as ``apparatus.initial_gap`` is in a file, and a gap the scenario refuses is an error
    naming ``--distances`` (not the scenario's initial_gap, which the user did not set)."""
    import dataclasses as dc

    from .scenario.errors import PlausibilityWarning
    from .scenario.lubrication_range import initial_gap_message

    parts = [p.strip() for p in text.replace("..", ",").split(":")[0].split(",") if p.strip()]
    for part in parts:
        if _is_float(part):
            _warn_bare("apparatus.initial_gap", part, float(part), "--distances")
    for d in sorted(distances, reverse=True):
        try:
            held = dc.replace(scenario, apparatus=dc.replace(scenario.apparatus, initial_gap=d))
        except ParameterError as exc:
            if exc.name != "apparatus.initial_gap":
                raise
            bare = " (a bare number is metres: write the unit, e.g. \"50 nm\")" if any(
                _is_float(p) for p in parts) else ""
            raise CommandError(
                f"--distances = {text!r} is invalid: the distance {format_quantity(d, 'm')} "
                f"is the start gap of a run and {exc.requirement}{bare}") from None
        if d == max(distances):  # the largest distance has the largest lubrication error
            note = initial_gap_message(held)
            if note:
                warnings.warn(PlausibilityWarning(f"--distances: {note}"), stacklevel=2)


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def cmd_dynamic(args: argparse.Namespace) -> int:
    """``drainage dynamic``: G', G'' vs distance under a small oscillation; several
    frequencies run on Dask (``--workers``) like ``drainage sweep``."""
    from .scenario.errors import ParameterError
    from .scenario.units import to_si
    from .science.dynamic import parse_distances, plot_dynamic, write_dynamic_csv

    scenario = _load(args.scenario)
    try:
        freqs = [to_si(f.strip(), "Hz", "--frequency")
                 for f in args.frequency.split(",") if f.strip()]
        amplitude = _length_arg(args.amplitude, "--amplitude")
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
        _require("matplotlib", "dynamic", ", or --no-plot")  # before the runs, not after
    if len(freqs) > 1 and args.workers != 1:
        for module in ("distributed",):
            _require(module, "dynamic")
        from .science.sweep import dask_client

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
        try:
            for resp in responses:
                tag = "" if len(freqs) == 1 else f"_{resp.frequency:g}Hz"
                write_dynamic_csv(resp, out.file(f"dynamic{tag}.csv"))
                written.append(f"dynamic{tag}.csv")
                if args.plot:
                    plot_dynamic(resp, out.file(f"dynamic{tag}.png"))
                    written.append(f"dynamic{tag}.png")
        except BaseException:
            out.rollback()
            raise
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


def _resume_command(args: argparse.Namespace) -> str:
    """The command line that finishes an interrupted ``drainage sweep``."""
    import shlex

    words = [PROG, "sweep", args.sweep, "--output", args.output, "--resume"]
    if args.workers:
        words += ["--workers", str(args.workers)]
    if args.scheduler:
        words += ["--scheduler", args.scheduler]
    return " ".join(shlex.quote(str(w)) for w in words)


class _Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, a batch system ending a job): stops a sweep like Ctrl-C does."""


class _StopSignals:
    """SIGINT and SIGTERM handlers for the time of a sweep: each raises KeyboardInterrupt
    (:class:`_Terminated` for SIGTERM) and is remembered in :attr:`caught`, so that a signal
    whose exception was swallowed (raised inside a finalizer) still stops the sweep after
    the next case. Main thread only (elsewhere a no-op)."""

    def __init__(self) -> None:
        self.caught: list[int] = []
        self._previous: dict[int, Any] = {}

    def _handle(self, signum, frame):
        import signal

        self.caught.append(signum)
        raise _Terminated if signum == signal.SIGTERM else KeyboardInterrupt

    def __enter__(self) -> _StopSignals:
        import signal
        import threading

        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        import signal

        for sig, handler in self._previous.items():
            signal.signal(sig, handler)

    @property
    def terminated(self) -> bool:
        import signal

        return bool(self.caught) and self.caught[-1] == signal.SIGTERM


def _open_store(args: argparse.Namespace, spec):
    """The sweep's :class:`~drainage_model.science.sweep_store.CaseStore` in ``DIR/cases``:
    checked against what the directory holds (another sweep, or unfinished cases without
    ``--resume``: refused, with the reason)."""
    from .science.sweep_store import CASES_DIR, CaseStore, SweepInUse, SweepMismatch, manifest_of

    store = CaseStore(Path(args.output) / CASES_DIR, manifest_of(spec))
    try:
        store.lock()
        old = store.existing_manifest()
        if old is not None and not args.resume and not old.get("complete"):
            kept = len(list(store.root.glob("case-*.npz")))
            raise CommandError(f"{args.output} holds an unfinished sweep ({kept} of "
                               f"{len(old.get('cases', []))} cases kept): finish it with "
                               f"'{_resume_command(args)}', or choose another --output")
        if old is not None and args.resume:
            store.check(old)
    except SweepMismatch as exc:
        store.unlock()
        raise CommandError(f"cannot resume the sweep in {args.output}: {exc}; run it into "
                           "another --output (or remove the directory)") from None
    except SweepInUse as exc:
        raise CommandError(str(exc)) from None
    except BaseException:
        store.unlock()
        raise
    return store, old


def cmd_sweep(args: argparse.Namespace) -> int:
    """``drainage sweep``: run a parameter grid or list on Dask, gather one table. Every
    finished case is kept in ``DIR/cases`` as it finishes; an interrupted sweep (Ctrl-C,
    SIGTERM, a lost scheduler, a full disk) keeps them, says how many, and ``--resume``
    runs only the missing cases."""
    import signal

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
    OutputDir(args.output).check()  # fail before the sweep; create the directory only to write
    store, old = _open_store(args, spec)
    if old is not None and old.get("complete") and args.resume and all(
            (Path(args.output) / f).is_file() for f in ("sweep.csv", "sweep.nc")):
        store.unlock()
        if not args.quiet:
            print(f"sweep {spec.name!r}: complete already in {args.output}; nothing to run")
        return EXIT_OK
    if not args.quiet:
        print(f"sweep {spec.name!r}: {len(spec.scenarios)} scenarios, swept "
              f"{', '.join(spec.swept) or 'nothing'}", flush=True)

    def kept(reason: str) -> str:
        return (f"{reason}: kept {store.n_on_disk} of {store.n_cases} cases in "
                f"{args.output}; resume with: {_resume_command(args)}")

    signals = _StopSignals()
    try:
        with signals:
            result = run_sweep(spec, workers=args.workers, scheduler=args.scheduler,
                               progress=False if args.quiet else None, store=store,
                               stop=lambda: bool(signals.caught))
            paths = [write_table(result, Path(args.output) / "sweep.csv"),
                     write_netcdf(result, Path(args.output) / "sweep.nc")]
            store.finish()
    except SchedulerError as exc:
        if not store.n_on_disk:
            raise CommandError(str(exc)) from None
        raise CommandError(kept(str(exc)), EXIT_SOLVER_FAILED) from None
    except OSError as exc:  # a full or read-only disk: the path is in the message
        if not store.n_on_disk:
            raise
        raise CommandError(kept(_os_error_text(exc))) from None
    except KeyboardInterrupt as exc:
        term = isinstance(exc, _Terminated) or signals.terminated
        if not store.n_on_disk and not term:
            raise
        what = "terminated" if term else "interrupted"
        print(f"{PROG}: {kept(what) if store.n_on_disk else what}", file=sys.stderr)
        return 128 + signal.SIGTERM if term else EXIT_INTERRUPTED
    finally:
        store.unlock()
    for line in result.failed:  # also with --quiet: a failed case is never silent
        print(f"{PROG}: warning: {plain_numbers(line)}", file=sys.stderr)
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
    out_dir = Path(args.output) if args.output is not None else None
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)  # fail before a long run, not after
    try:
        if step is None:
            step = read_system(args.ssp, args.parameter_set).step_hint or 0.1
        if args.master is not None:
            from .cosim.ssp_master import run_master_system

            result = run_master_system(args.ssp, args.master, step, args.parameter_set, stop,
                                       tolerance=tolerance)
        else:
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


class _VersionAction(argparse.Action):
    """``--version``: the package's one version source, read only when asked (importing
    ``importlib.metadata`` costs every other command's start-up)."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS,
                 help="show the program's version number and exit"):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from .scenario.package_version import package_version

        parser.exit(message=f"drainage-model {package_version()}\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with one subparser per command."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Stratified elastohydrodynamic drainage of a soft, slippery contact "
                    "(Wang & Frechette 2018).",
    )
    parser.add_argument("--version", action=_VersionAction)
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
    run.add_argument("--accuracy", metavar="LENGTH",
                     help='target error of h(r, t) in the contact zone, e.g. "0.05 nm" '
                          "(overrides numerics.accuracy; a bare number is metres)")
    run.add_argument("--strict-accuracy", action="store_true",
                     help="exit with status 1 when the run's error estimate misses the "
                          'accuracy (numerics.on_accuracy_miss = "error"; default: a warning)')
    run.set_defaults(func=cmd_run)

    show = sub.add_parser("show", help="validate a scenario and print it in SI units",
                          description="Validate SCENARIO.toml (default: built-in Fig. 4b) and "
                                      "print it as TOML in SI units with its dimensionless "
                                      "groups.")
    show.add_argument("scenario", nargs="?", metavar="SCENARIO.toml")
    show.set_defaults(func=cmd_show)

    fmus = sub.add_parser("build-fmus", help="build the co-simulation FMUs (FMI 2.0 or 3.0)",
                          description="Build SoftContactDrainage.fmu, DriveMotor.fmu, "
                                      "CantileverSpring.fmu and SphereInertia.fmu (FMI 2.0, "
                                      "pythonfmu, state handling on) into DIR and validate "
                                      "them with fmpy; with --fmi-version 3 the first three "
                                      "as FMI 3.0 FMUs (pythonfmu3).")
    fmus.add_argument("-o", "--output", metavar="DIR", default="build/fmu",
                      help="output folder (default: build/fmu)")
    fmus.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    fmus.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                      help="FMI version: 2 (pythonfmu, default) or 3 (pythonfmu3: "
                           "SoftContactDrainage with profile arrays, DriveMotor, "
                           "CantileverSpring)")
    fmus.set_defaults(func=cmd_build_fmus)

    exa = sub.add_parser("examples", help="list or copy the shipped example scenario files",
                         description="Without --output: print the path and first comment "
                                     "line of each example file shipped with the package. "
                                     "With --output DIR: copy them into DIR (created).")
    exa.add_argument("-o", "--output", metavar="DIR",
                     help="copy the example files into DIR (created)")
    exa.add_argument("-f", "--force", action="store_true",
                     help="overwrite files in DIR that differ from the shipped ones")
    exa.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    exa.set_defaults(func=cmd_examples)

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
                      help="radial grid size of every run (default: chosen by "
                           "numerics.accuracy)")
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
    fit.add_argument("--radial-nodes", type=_positive_int, default=None, metavar="N",
                     help="radial nodes of the inner simulations (default 120; with "
                          "--accuracy: chosen from it)")
    fit.add_argument("--rtol", type=float, default=None,
                     help="solver tolerance of the inner simulations (default 1e-6; with "
                          "--accuracy: chosen from it)")
    fit.add_argument("--accuracy", metavar="LENGTH",
                     help='accuracy-driven inner simulations, e.g. "0.1 nm" (sets '
                          "numerics.accuracy; slower than the default 120 nodes)")
    fit.add_argument("-o", "--output", metavar="DIR",
                     help="write DIR/fit.json (SI) and DIR/fit.png")
    fit.add_argument("-v", "--verbose", action="store_true",
                     help="print every model evaluation")
    fit.add_argument("-q", "--quiet", action="store_true",
                     help="print nothing on success (a fit with warnings still prints)")
    fit.set_defaults(func=cmd_fit)

    indent = sub.add_parser("indent", help="coating modulus from spherical indentation data",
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
    indent.add_argument("-o", "--output", metavar="DIR",
                        help="write DIR/indent.json (SI) and DIR/indent.png")
    indent.add_argument("--no-plot", dest="plot", action="store_false",
                        help="with --output: write indent.json only")
    indent.add_argument("-q", "--quiet", action="store_true",
                        help="print nothing on success (warnings still go to stderr)")
    indent.set_defaults(func=cmd_indent)

    dyn = sub.add_parser("dynamic", help="G', G'' vs distance under a small oscillation",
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
    dyn.add_argument("-w", "--workers", type=_positive_int, metavar="N",
                     help="Dask worker processes for several frequencies (1: in this process)")
    dyn.add_argument("-o", "--output", metavar="DIR", help="write DIR/dynamic.csv and .png")
    dyn.add_argument("--no-plot", dest="plot", action="store_false",
                     help="with --output: write dynamic.csv only")
    dyn.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    dyn.set_defaults(func=cmd_dynamic)

    sweep = sub.add_parser("sweep", help="run a parameter sweep on Dask",
                           description="Run the scenarios of SWEEP.toml ([grid] and/or "
                                       "[[cases]]) in parallel on Dask and write "
                                       "DIR/sweep.csv and DIR/sweep.nc. Finished cases "
                                       "are kept in DIR/cases as they finish: an "
                                       "interrupted sweep continues with --resume.")
    sweep.add_argument("sweep", metavar="SWEEP.toml")
    sweep.add_argument("-o", "--output", metavar="DIR", required=True)
    sweep.add_argument("-w", "--workers", type=_positive_int, metavar="N",
                       help="worker processes of the local cluster (default: CPU count)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="use a running Dask scheduler, e.g. tcp://host:8786 "
                            "(instead of a local cluster)")
    sweep.add_argument("--resume", action="store_true",
                       help="finish the interrupted sweep in DIR: run only the cases it does "
                            "not hold (refused if SWEEP.toml or its base scenario changed)")
    sweep.add_argument("-q", "--quiet", action="store_true",
                       help="print nothing on success (no progress bar); failed cases are "
                            "still named on stderr")
    sweep.set_defaults(func=cmd_sweep)

    bssp = sub.add_parser("build-ssp", help="pack the SSP systems (.ssp) with the FMUs",
                          description="Pack ConstantVelocityApproach.ssp, "
                                      "ConstantForceDrainage.ssp and OscillatoryProbe.ssp (SSP "
                                      "1.0, one variant .ssd per parameter set) into DIR; the "
                                      "FMUs come from --fmu-dir and are built there if missing.")
    bssp.add_argument("-o", "--output", metavar="DIR", default="build/ssp",
                      help="output folder (default: build/ssp)")
    bssp.add_argument("--fmu-dir", metavar="DIR",
                      help="folder of the FMUs (default: DIR/../fmu, i.e. build/fmu)")
    bssp.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    bssp.set_defaults(func=cmd_build_ssp)

    cosim = sub.add_parser("cosim", help="run an SSP system on a co-simulation engine",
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
    cosim.add_argument("-o", "--output", metavar="DIR", help="write DIR/timeseries.csv (SI)")
    cosim.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    cosim.set_defaults(func=cmd_cosim)
    return parser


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


def _dispatch(args: argparse.Namespace) -> int:
    """Run the command; turn the expected failures into one line and an exit status."""
    try:
        return int(args.func(args))
    except BrokenPipeError:  # stdout closed by its reader (| head): quiet, as unix tools are
        _silence_stdout()
        return EXIT_BROKEN_PIPE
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
        newline = "\n" if sys.stderr.isatty() else ""  # end the "^C" the terminal echoed
        print(f"{newline}{PROG}: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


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


if __name__ == "__main__":
    sys.exit(main())
