"""``drainage show``: validate a scenario and print it in SI units with its groups."""

from __future__ import annotations

import argparse

from .common import EXIT_OK, scenario_arg
from .options import shared_options
from .summary import groups


def cmd_show(args: argparse.Namespace) -> int:
    """``drainage show``: validate a scenario, print it in SI with its dimensionless groups."""
    from ..scenario.toml_io import scenario_to_toml

    scenario = scenario_arg(args.scenario)
    d = groups(scenario)
    print(scenario_to_toml(scenario), end="")
    print(f"# r_max = {scenario.outer_radius!r} m")
    for key, value in d.as_dict().items():
        print(f"# {key} = {'none' if value is None else f'{value:.6g}'}")
    if scenario.surface_forces.active:
        from ..physics.surface_forces import disjoining_pressure_for

        for text in disjoining_pressure_for(scenario).summary():
            print(f"# surface forces: {text}")
    from ..physics.viscoelastic import rheology_lines

    for text in rheology_lines(scenario.coating):
        print(f"# {text}")
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``drainage show``."""
    options = shared_options(
        quiet=None)
    show = sub.add_parser("show", parents=[options],
                          help="validate a scenario and print it in SI units",
                          description="Validate SCENARIO.toml (default: built-in Fig. 4b) and "
                                      "print it as TOML in SI units with its dimensionless "
                                      "groups.")
    show.add_argument("scenario", nargs="?", metavar="SCENARIO.toml")
    show.set_defaults(func=cmd_show)
