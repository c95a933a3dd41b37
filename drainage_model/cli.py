"""Command line interface: ``drainage <command> ...``.

Commands:

* ``drainage run [SCENARIO.toml] [--output DIR] [--quiet]``: simulate a scenario (default: the
  built-in Fig. 4b scenario), print a summary in user units, optionally write
  ``DIR/timeseries.csv`` and ``DIR/profiles.csv``.
* ``drainage show [SCENARIO.toml]``: validate a scenario and print it (TOML, SI units) with its
  dimensionless groups.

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

from .errors import ParameterError
from .parameters import Scenario
from .units import format_quantity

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
    from .scenario_io import load_scenario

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
    """Multi-line summary of a :class:`~drainage_model.simulation.Result` in user units."""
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
    from .simulation import simulate
    from .stepper import DrainageSolverError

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
        from .output_csv import write_profiles, write_timeseries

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
    from .scenario_io import scenario_to_toml

    scenario = _load(args.scenario)
    d = scenario.dimensionless()
    print(scenario_to_toml(scenario), end="")
    print(f"# r_max = {scenario.outer_radius!r} m")
    for key, value in d.as_dict().items():
        print(f"# {key} = {'none' if value is None else f'{value:.6g}'}")
    return EXIT_OK


def cmd_build_fmus(args: argparse.Namespace) -> int:
    """``drainage build-fmus``: build the three FMI 2.0 co-simulation FMUs with pythonfmu."""
    from .fmu_build import build_fmus

    paths = build_fmus(args.output)
    if not args.quiet:
        for path in paths:
            print(f"wrote {path}")
    return EXIT_OK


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
