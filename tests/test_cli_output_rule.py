"""One output-directory rule for every command that writes files: a failed command removes what
it created (its files and the directories it made) and nothing that was there before.

Each command fails here once with ``--output out/a/b`` (after the directory would have been made
where the command gets that far) and must leave no ``out``. ``drainage sweep`` keeps the cases it
finished for ``--resume`` (tests/science/test_sweep_resume.py); a sweep that fails before any
case leaves nothing either.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from drainage_model import cli

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _writes_then_fails(exc: BaseException, name: str = "partial.bin"):
    """A stand-in for a library writer: puts a file (in a subfolder too) into every directory
    it is given, then fails as the real one might half-way."""

    def writer(*dirs, **kwargs):
        for d in dirs:
            if isinstance(d, Path):  # the directories the command hands over
                Path(d, "sub").mkdir(parents=True, exist_ok=True)
                Path(d, name).write_bytes(b"x")
                Path(d, "sub", name).write_bytes(b"x")
        raise exc

    return writer


@pytest.fixture
def target(tmp_path):
    return tmp_path / "out" / "a" / "b"


def _assert_clean(target: Path, status: int, expected: int, capsys) -> None:
    err = capsys.readouterr().err
    assert status == expected, err
    assert not target.parents[1].exists(), sorted(target.parents[1].rglob("*"))
    assert err.count("\n") == 1 and err.startswith("drainage: error: "), err


def test_run(monkeypatch, target, capsys):
    import drainage_model.solver.simulation as simulation
    from drainage_model.solver.stepper import DrainageSolverError

    monkeypatch.setattr(simulation, "simulate",
                        _writes_then_fails(DrainageSolverError("numerics.max_steps = 3 reached")))
    _assert_clean(target, cli.main(["run", "-q", "-o", str(target)]), 1, capsys)


def test_fit_missing_data(target, capsys):
    _assert_clean(target, cli.main(["fit", "missing.csv", "--output", str(target)]), 2, capsys)


def test_indent_missing_data(target, capsys):
    status = cli.main(["indent", "missing.csv", "--radius", "3 mm", "--thickness", "54 um",
                       "-o", str(target)])
    _assert_clean(target, status, 2, capsys)


def test_dynamic_bad_distances(target, capsys):
    status = cli.main(["dynamic", str(EXAMPLES / "fig4b.toml"), "--frequency", "10 Hz",
                       "--amplitude", "0.5 nm", "--distances", "-1 nm", "-o", str(target)])
    _assert_clean(target, status, 2, capsys)


def test_sweep_missing_file(target, capsys):
    _assert_clean(target, cli.main(["sweep", "missing.toml", "-o", str(target)]), 2, capsys)


def test_cosim_missing_system(target, capsys):
    _assert_clean(target, cli.main(["cosim", "missing.ssp", "-o", str(target)]), 2, capsys)


def test_cosim_engine_failure(monkeypatch, target, capsys):
    import drainage_model.cosim.ssp_run as ssp_run

    monkeypatch.setattr(ssp_run, "run_system", _writes_then_fails(RuntimeError("engine died")))
    status = cli.main(["cosim", "x.ssp", "--engine", "fmpy", "--step", "0.1s", "-o",
                       str(target)])
    _assert_clean(target, status, 1, capsys)


def test_figures_solver_failure(monkeypatch, target, capsys):
    import drainage_model.science.figures as figures
    from drainage_model.solver.stepper import DrainageSolverError

    monkeypatch.setattr(figures, "make_figures",
                        _writes_then_fails(DrainageSolverError("max_steps reached")))
    status = cli.main(["figures", "-q", "-o", str(target), "--only", "fig4b"])
    _assert_clean(target, status, 1, capsys)


def test_figures_keeps_what_was_there(monkeypatch, tmp_path, capsys):
    import drainage_model.science.figures as figures
    from drainage_model.solver.stepper import DrainageSolverError

    mine = tmp_path / "mine"
    (mine / "old").mkdir(parents=True)
    (mine / "notes.txt").write_text("keep")
    (mine / "old" / "fig.png").write_text("keep")
    monkeypatch.setattr(figures, "make_figures",
                        _writes_then_fails(DrainageSolverError("max_steps reached")))
    assert cli.main(["figures", "-q", "-o", str(mine)]) == 1
    assert sorted(p.relative_to(mine).as_posix() for p in mine.rglob("*")) == [
        "notes.txt", "old", "old/fig.png"]
    capsys.readouterr()


def test_examples_failed_copy(monkeypatch, target, tmp_path, capsys):
    import drainage_model.scenario.bundled as bundled

    real = bundled.example_files()
    monkeypatch.setattr(bundled, "example_files", lambda: [*real, tmp_path / "vanished.toml"])
    _assert_clean(target, cli.main(["examples", "-q", "-o", str(target)]), 2, capsys)


def test_build_fmus_failure(monkeypatch, target, capsys):
    import drainage_model.cosim.fmu_build as fmu_build

    monkeypatch.setattr(fmu_build, "build_fmus",
                        _writes_then_fails(OSError(28, "No space left on device", "x.fmu")))
    _assert_clean(target, cli.main(["build-fmus", "-q", "-o", str(target)]), 2, capsys)


def test_build_ssp_failure_removes_the_fmu_folder_it_made(monkeypatch, target, capsys):
    import drainage_model.cosim.ssp_build as ssp_build

    monkeypatch.setattr(ssp_build, "build_ssp", _writes_then_fails(RuntimeError("no fmpy")))
    _assert_clean(target, cli.main(["build-ssp", "-q", "-o", str(target)]), 1, capsys)
    assert not (target.parent / "fmu").exists()
