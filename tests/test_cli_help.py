"""``drainage <command> --help`` works for every command of the parser (nested ones too).

The commands are read from the parser itself (``drainage_model.cli.build_parser``), so a new
command is covered without editing this test; each help is requested through ``cli.main``
as the console script does, and must exit 0 with the command's usage line.
"""

from __future__ import annotations

import argparse

import pytest

from drainage_model import cli


def _commands(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()):
    """Every command path (``("run",)``, ``("cache", "clear")``, ...) under ``parser``."""
    for action in parser._actions:  # argparse has no public accessor for subparsers
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*prefix, name)
                yield from _commands(sub, (*prefix, name))


COMMANDS = sorted(set(_commands(cli.build_parser())))


def test_the_parser_has_commands():
    assert ("run",) in COMMANDS and len(COMMANDS) >= 5


@pytest.mark.parametrize("command", COMMANDS, ids=" ".join)
def test_help_of_every_command(command, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main([*command, "--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: drainage " + " ".join(command)), out[:200]
    assert "-h, --help" in out


def test_version_is_the_package_version(capsys):
    """``drainage --version`` reads the one version source (package metadata)."""
    from drainage_model.scenario.package_version import package_version

    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    out = capsys.readouterr()
    assert (out.out + out.err).strip() == f"drainage-model {package_version()}"
