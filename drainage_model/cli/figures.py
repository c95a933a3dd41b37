"""``drainage figures``: the paper's figures (model counterparts) as PNGs."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import EXIT_OK, EXIT_SOLVER_FAILED, CommandError, positive_int, require
from .options import shared_options
from .output import OutputDir


def cmd_figures(args: argparse.Namespace) -> int:
    """``drainage figures``: draw the paper's figures (model counterparts) as PNGs."""
    require("matplotlib", "figures")
    from ..science.figures import facts_json, make_figures
    from ..solver.stepper import DrainageSolverError

    log = None if args.quiet else print
    with OutputDir(args.output) as output:  # a failed or interrupted run leaves nothing
        out = output.make()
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


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``drainage figures``."""
    from ..science.figures import FIGURES  # light: matplotlib is imported only when drawing

    options = shared_options(
        output="directory for the PNGs (created)",
        required=True)
    figs = sub.add_parser("figures", parents=[options],
                          help="draw the paper's figures (model counterparts)",
                          description="Simulate the cases of Wang & Frechette (2018) Figs. 3a, "
                                      "3b, 4a, 4b, 5a, 5b, 6a and S4 and write one PNG per "
                                      "figure to DIR.")
    figs.add_argument("--only", action="append", choices=list(FIGURES), metavar="NAME",
                      help="draw only this figure (repeatable): " + ", ".join(FIGURES))
    figs.add_argument("--radial-nodes", type=positive_int, metavar="N",
                      help="radial grid size of every run (default: chosen by "
                           "numerics.accuracy)")
    figs.add_argument("--facts", metavar="FILE.json",
                      help="write the measured numbers (onset times, tau, gaps) as JSON")
    figs.set_defaults(func=cmd_figures)
