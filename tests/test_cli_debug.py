"""``--debug``: an unexpected error (an engine's own exception, a bug) prints its traceback
before the usual one-line message; without it the message stays one line, and expected errors
(bad input) stay one line either way. Accepted before the command and after it."""

from __future__ import annotations

import pytest

from drainage_model import cli


def _engine_dies(*args, **kwargs):
    raise RuntimeError("engine died\nfmi2DoStep returned fmi2Error")


@pytest.fixture
def dying_engine(monkeypatch):
    import drainage_model.cosim.ssp_run as ssp_run

    monkeypatch.setattr(ssp_run, "run_system", _engine_dies)


COSIM = ["cosim", "x.ssp", "--engine", "fmpy", "--step", "0.1s"]


def test_engine_failure_is_one_line_without_debug(dying_engine, capsys):
    assert cli.main(COSIM) == cli.EXIT_SOLVER_FAILED
    assert capsys.readouterr().err == "drainage: error: co-simulation failed: engine died\n"


@pytest.mark.parametrize("argv", [["--debug", *COSIM], [*COSIM, "--debug"]],
                         ids=["before", "after"])
def test_engine_failure_with_debug_prints_its_cause(dying_engine, capsys, argv):
    assert cli.main(argv) == cli.EXIT_SOLVER_FAILED
    err = capsys.readouterr().err
    assert err.startswith("Traceback (most recent call last):\n"), err
    assert "in _engine_dies" in err  # the engine's own frame: the cause, not the CLI's re-raise
    assert "RuntimeError: engine died\nfmi2DoStep returned fmi2Error\n" in err
    assert err.endswith("\ndrainage: error: co-simulation failed: engine died\n")


def _bug(args):
    raise TypeError("unsupported operand type(s) for +: 'float' and 'str'")


def test_unexpected_error_is_one_line_without_debug(monkeypatch, capsys):
    monkeypatch.setattr(cli.show, "cmd_show", _bug)
    assert cli.main(["show"]) == cli.EXIT_SOLVER_FAILED
    assert capsys.readouterr().err == (
        "drainage: error: unexpected TypeError: unsupported operand type(s) for +: 'float' and "
        "'str' (--debug prints the traceback)\n")


def test_unexpected_error_with_debug_prints_its_traceback(monkeypatch, capsys):
    monkeypatch.setattr(cli.show, "cmd_show", _bug)
    assert cli.main(["show", "--debug"]) == cli.EXIT_SOLVER_FAILED
    err = capsys.readouterr().err
    assert err.startswith("Traceback (most recent call last):\n") and "in _bug" in err
    assert err.endswith("\ndrainage: error: unexpected TypeError: unsupported operand type(s) "
                        "for +: 'float' and 'str'\n")


def test_expected_errors_stay_one_line_with_debug(tmp_path, capsys):
    assert cli.main(["--debug", "run", str(tmp_path / "absent.toml")]) == cli.EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("drainage: error: ") and "Traceback" not in err


@pytest.mark.parametrize("command", [[], ["run"], ["show"], ["cosim"]], ids=" ".join)
def test_help_lists_debug(command, capsys):
    with pytest.raises(SystemExit):
        cli.main([*command, "--help"])
    assert "--debug" in capsys.readouterr().out
