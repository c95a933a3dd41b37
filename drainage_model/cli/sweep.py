"""``drainage sweep``: run a parameter grid or list on Dask and gather one table.

Unlike every other command, a failed or interrupted sweep keeps what it finished: every case is
stored in ``DIR/cases`` as it finishes, the command says how many, and ``--resume`` runs only the
missing cases (SIGTERM stops it like Ctrl-C, exit 143)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from ..scenario.errors import plain_numbers
from .common import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_SOLVER_FAILED,
    PROG,
    CommandError,
    os_error_text,
    positive_int,
    require,
)
from .options import shared_options
from .output import OutputDir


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
    from ..science.sweep_store import CASES_DIR, CaseStore, SweepInUse, SweepMismatch, manifest_of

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
        require(module, "sweep")
    from ..science.sweep import (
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
        raise CommandError(kept(os_error_text(exc))) from None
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


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``drainage sweep``."""
    options = shared_options(
        quiet="print nothing on success (no progress bar); failed cases are still named "
              "on stderr",
        required=True,
        output="")
    sweep = sub.add_parser("sweep", parents=[options],
                           help="run a parameter sweep on Dask",
                           description="Run the scenarios of SWEEP.toml ([grid] and/or "
                                       "[[cases]]) in parallel on Dask and write "
                                       "DIR/sweep.csv and DIR/sweep.nc. Finished cases "
                                       "are kept in DIR/cases as they finish: an "
                                       "interrupted sweep continues with --resume.")
    sweep.add_argument("sweep", metavar="SWEEP.toml")
    sweep.add_argument("-w", "--workers", type=positive_int, metavar="N",
                       help="worker processes of the local cluster (default: CPU count)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="use a running Dask scheduler, e.g. tcp://host:8786 "
                            "(instead of a local cluster)")
    sweep.add_argument("--resume", action="store_true",
                       help="finish the interrupted sweep in DIR: run only the cases it does "
                            "not hold (refused if SWEEP.toml or its base scenario changed)")
    sweep.set_defaults(func=cmd_sweep)
