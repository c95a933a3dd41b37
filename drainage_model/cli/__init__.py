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
traceback), 1 if the solver fails or an unexpected error occurs (one line; ``--debug``
prints its traceback first), 130 on Ctrl-C (one line ``drainage: interrupted``), 141
(128 + SIGPIPE, what a shell reports for a tool ended by a closed pipe) without a message when
stdout is closed early (``drainage run | head -1``). Warnings (legal but suspicious input, a
profile time the run did not reach) are one line ``drainage: warning: <message>`` on stderr,
also with ``--quiet``. An output directory is created only when there is something to write;
a failed or interrupted command removes the files and directories it created (never what was
there before), with one deliberate exception: ``drainage sweep`` keeps every case it finished
(``DIR/cases``), says how many, and ``--resume`` finishes the sweep (SIGTERM stops it like
Ctrl-C, exit 143). Every output file is written to a temporary file in its directory and renamed
into place, so no file under an output's name is ever truncated.

One module per command or group (``run``, ``show``, ``examples``, ``figures``, ``fit``,
``indent``, ``dynamic``, ``sweep``; ``cosim`` for build-fmus, build-ssp and cosim), each with its
``cmd_<name>`` and the ``add_parser`` that registers it (:mod:`.parser` lists them); the options
they share come from one parent parser (:mod:`.options`), the value parsing and exit statuses
from :mod:`.common`, the output directory from :mod:`.output`, the entry point from :mod:`.app`.
"""

from __future__ import annotations

from .app import main
from .common import (
    EXIT_BROKEN_PIPE,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_SOLVER_FAILED,
    EXIT_USAGE,
    PROG,
    CommandError,
)
from .output import OutputDir
from .parser import build_parser
from .progress import ProgressBar, ProgressLog
from .summary import format_summary

__all__ = [
    "EXIT_BROKEN_PIPE",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_SOLVER_FAILED",
    "EXIT_USAGE",
    "PROG",
    "CommandError",
    "OutputDir",
    "ProgressBar",
    "ProgressLog",
    "build_parser",
    "format_summary",
    "main",
]
