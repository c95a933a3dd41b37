"""The ``drainage`` command line: summaries, output files, one-line errors, exit status."""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import numpy as np
import pytest

from drainage_model import cli
from drainage_model.scenario.csv_io import read_profiles, read_scenario_header, read_timeseries
from drainage_model.scenario.parameters import Scenario
from drainage_model.scenario.toml_io import load_scenario, scenario_from_dict, tomllib

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture
def fake_simulate(monkeypatch, fake_result):
    """Replace ``drainage_model.solver.simulation`` by a stub module; returns the list of calls."""
    calls = []

    def simulate(scenario, *, progress=None):
        calls.append((scenario, progress))
        if progress is not None:
            progress(0.5 * scenario.protocol.end_time, scenario.protocol.end_time)
        return fake_result(scenario)

    module = types.ModuleType("drainage_model.solver.simulation")
    module.simulate = simulate
    monkeypatch.setitem(sys.modules, "drainage_model.solver.simulation", module)
    return calls


def run_module(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "drainage_model.cli", *args],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=600)


# ------------------------------------------------------------------------------- run (stub)
def test_run_default_scenario_prints_summary_in_user_units(fake_simulate, capsys):
    assert cli.main(["run"]) == 0
    out, err = capsys.readouterr()
    (scenario, progress), = fake_simulate
    assert scenario == Scenario.default()
    assert progress is None  # stderr is not a TTY under pytest
    assert err == ""
    assert out.startswith("scenario 'fig4b': layered coating, T = 0.2781")
    for fragment in ("central gap", " nm", "hydrodynamic force", " mN", "minimum gap",
                     " µm", "shape", "wimple", "dimple radii", "82.14 µm, 150.0 µm",
                     "contact ", "none", "wall time", "0.123 s", "321 steps", "3 rejected",
                     "654 Newton iterations", "12 LU decompositions", "error estimate 2.5e-07"):
        assert fragment in out


def test_run_scenario_file_with_output(fake_simulate, capsys, tmp_path):
    out_dir = tmp_path / "out" / "nested"
    assert cli.main(["run", str(EXAMPLES / "fig4a.toml"), "--output", str(out_dir)]) == 0
    out = capsys.readouterr().out
    (scenario, _), = fake_simulate
    assert scenario.name == "fig4a"
    assert f"wrote {out_dir / 'timeseries.csv'}, {out_dir / 'profiles.csv'}" in out
    ts = read_timeseries(out_dir / "timeseries.csv")
    assert ts["time"].size == 7
    assert read_profiles(out_dir / "profiles.csv")["r"].size == 22
    assert read_scenario_header(out_dir / "timeseries.csv") == scenario


def test_run_quiet_prints_nothing(fake_simulate, capsys, tmp_path):
    assert cli.main(["run", "--quiet", "-o", str(tmp_path)]) == 0
    assert capsys.readouterr() == ("", "")
    assert (tmp_path / "timeseries.csv").is_file() and (tmp_path / "profiles.csv").is_file()


def test_progress_bar_only_on_a_tty(fake_simulate, monkeypatch, capsys):
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    assert cli.main(["run"]) == 0
    (_, progress), = fake_simulate
    assert isinstance(progress, cli.ProgressBar)
    # the stub run lasts far less than 1 s: nothing drawn
    assert capsys.readouterr().err == ""


def test_progress_bar_draws_after_the_delay_and_erases():
    stream = io.StringIO()
    bar = cli.ProgressBar(stream, total=120.0, delay=0.0, interval=0.0, width=10)
    bar(60.0, 80.0)  # t_end of a segment: the bar still uses the protocol's end time
    assert "[#####.....]  50.0 %" in stream.getvalue() and "t = 60 / 120 s" in stream.getvalue()
    bar.close()
    assert stream.getvalue().endswith("\r")
    silent = io.StringIO()
    late = cli.ProgressBar(silent, total=120.0, delay=60.0)
    late(60.0, 120.0)
    late.close()
    assert silent.getvalue() == ""


def test_summary_with_contact(fake_result):
    result = fake_result(contact=True)
    text = cli.format_summary(result)
    assert "at t = 2.750 s, r = 61.00 µm" in text


def test_solver_failure_is_one_line_exit_1(monkeypatch, capsys):
    from drainage_model.solver.stepper import DrainageSolverError

    def simulate(scenario, *, progress=None):
        raise DrainageSolverError("numerics.max_steps = 10 reached at t = 1.5 s")

    module = types.ModuleType("drainage_model.solver.simulation")
    module.simulate = simulate
    monkeypatch.setitem(sys.modules, "drainage_model.solver.simulation", module)
    assert cli.main(["run"]) == 1
    err = capsys.readouterr().err
    assert err == "drainage: error: solver failed: numerics.max_steps = 10 reached at t = 1.5 s\n"


# --------------------------------------------------------------------------------- show
def test_show_prints_a_loadable_toml(capsys):
    assert cli.main(["show", str(EXAMPLES / "constant_force.toml")]) == 0
    out = capsys.readouterr().out
    s = scenario_from_dict(tomllib.loads(out))
    assert s == load_scenario(EXAMPLES / "constant_force.toml")
    assert "# T = 0.278102" in out and "# beta = 7.55401" in out


# ------------------------------------------------------------------------------- errors
BAD_FILES = [
    ("geometry.sphere_radius", '[geometry]\nsphere_radius = "0 mm"\n', ["0.0 m", "(0, inf)"]),
    ("geometry.sphere_radius", '[geometry]\nsphere_radius = "-1 mm"\n',
     ["-0.001 m", "(0, inf)"]),
    ("geometry.sphere_radius", '[geometry]\nsphere_radius = "inf"\n', ["inf m", "(0, inf)"]),
    ("geometry.sphere_radius", "[geometry]\nsphere_radius = nan\n", ["nan m", "(0, inf)"]),
    ("coating.youngs_modulus", '[coating]\nyoungs_modulus = "0 MPa"\n', ["0.0 Pa", "(0, inf)"]),
    ("coating.youngs_modulus", '[coating]\nyoungs_modulus = "-1 MPa"\n',
     ["-1000000.0 Pa", "(0, inf)"]),
    ("coating.thickness", '[coating]\nthickness = "54 Pa"\n',
     ["'54 Pa'", "expected a length [length]"]),
    ("coating.poisson_ratio", "[coating]\npoisson_ratio = 0.51\n", ["0.51", "[0, 0.5]"]),
    ("coating.poisson_ratio", "[coating]\npoisson_ratio = -0.1\n", ["-0.1", "[0, 0.5]"]),
    ("fluid.viscosity", '[fluid]\nviscosity = "0 Pa*s"\n', ["0.0 Pa*s", "(0, inf)"]),
    ("fluid.viscosity", '[fluid]\nviscosity = "-0.2 Pa*s"\n', ["-0.2 Pa*s", "(0, inf)"]),
    ("fluid.viscosity", "[fluid]\nviscosity = inf\n", ["inf Pa*s", "(0, inf)"]),
    ("apparatus.spring_constant", '[apparatus]\nspring_constant = "0 N/m"\n',
     ["0.0 N/m", "(0, inf]"]),
    ("apparatus.spring_constant", '[apparatus]\nspring_constant = "-165.3 N/m"\n',
     ["-165.3 N/m", "(0, inf]"]),
    ("apparatus.spring_constant", "[apparatus]\nspring_constant = nan\n",
     ["nan N/m", "(0, inf]"]),
    ("apparatus.initial_gap", '[apparatus]\ninitial_gap = "0 nm"\n', ["0.0 m", "(0, inf)"]),
    ("apparatus.initial_gap", '[apparatus]\ninitial_gap = "-1974 nm"\n',
     ["-1.974e-06 m", "(0, inf)"]),
    ("apparatus.initial_gap", '[apparatus]\ninitial_gap = "1974 um"\n',
     ["0.001974 m", "lubrication"]),
    ("protocol.end_time", '[protocol]\nend_time = "-1 s"\n', ["-1.0 s", "(0, inf)"]),
    ("protocol.profile_times[1]", '[protocol]\nprofile_times = ["80 s", "70 s"]\n',
     ["70.0 s", "strictly increasing"]),
    ("protocol.profile_times[0]", '[protocol]\nprofile_times = ["-5 s"]\n', ["-5.0 s", "[0, 120]"]),
    ("protocol.output_interval", '[protocol]\noutput_interval = "0 s"\n', ["0.0 s", "(0, 120]"]),
    ("coating.thicknes", '[coating]\nthicknes = "54 um"\n',
     ["unknown key 'coating.thicknes'", "did you mean 'thickness'?"]),
    ("malformed", "[coating\nthickness = 1\n", ["malformed TOML", "line 1"]),
]


@pytest.mark.parametrize(("name", "text", "fragments"), BAD_FILES,
                         ids=[f"{n}:{t.splitlines()[-1]}" for n, t, _ in BAD_FILES])
def test_invalid_input_exits_2_with_one_line(tmp_path, capsys, name, text, fragments):
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    assert cli.main(["run", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and err.endswith("\n")
    assert err.startswith(f"drainage: error: {path}: ")
    if name != "malformed":
        assert f" {name} = " in err or f"'{name}'" in err
    for fragment in fragments:
        assert fragment in err
    assert "Traceback" not in err


def test_missing_file_and_unwritable_output_exit_2(tmp_path, capsys, fake_simulate):
    assert cli.main(["run", str(tmp_path / "absent.toml")]) == 2
    assert capsys.readouterr().err == (
        f"drainage: error: No such file or directory: {tmp_path / 'absent.toml'}\n")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert cli.main(["run", "--output", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("drainage: error: ") and err.count("\n") == 1
    assert fake_simulate == []  # refused before the (long) run


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ('[coating]\nthickness = "54 Pa"\n', "coating.thickness = '54 Pa' is invalid"),
        ("[coating\n", "malformed TOML"),
    ],
)
def test_subprocess_error_is_one_line_no_traceback(tmp_path, text, fragment):
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    proc = run_module("run", str(path))
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("drainage: error: ")
    assert fragment in proc.stderr and "Traceback" not in proc.stderr


def test_usage_errors_exit_2():
    proc = run_module("frobnicate")
    assert proc.returncode == 2 and "invalid choice" in proc.stderr
    proc = run_module()
    assert proc.returncode == 2 and "usage: drainage" in proc.stderr


def test_help_lists_the_commands():
    proc = run_module("--help")
    assert proc.returncode == 0 and "run" in proc.stdout and "show" in proc.stdout


# ---------------------------------------------------------------- end to end (real solver)
def _simulation_module():
    # Skip ONLY while drainage_model.solver.simulation does not import (the solver core is being
    # written at the same time as the CLI). The lead removes this skip once it lands.
    return pytest.importorskip("drainage_model.solver.simulation")


def test_end_to_end_rigid_run_writes_csv(tmp_path):
    _simulation_module()
    scenario = tmp_path / "rigid.toml"
    scenario.write_text(textwrap.dedent("""
        name = "rigid_e2e"
        [coating]
        model = "rigid"
        [fluid]
        shifted_plane = "0 nm"
        [protocol]
        end_time = "20 s"
        output_interval = "1 s"
        profile_times = ["10 s"]
        [numerics]
        radial_nodes = 60
    """), encoding="utf-8")
    proc = run_module("run", str(scenario), "--output", str(tmp_path / "out"))
    assert proc.returncode == 0, proc.stderr
    assert "scenario 'rigid_e2e': rigid coating" in proc.stdout
    ts = read_timeseries(tmp_path / "out" / "timeseries.csv")
    np.testing.assert_allclose(ts["time"], np.arange(21.0))
    assert np.all(np.diff(ts["central_gap"]) < 0)  # approaching
    assert np.all(ts["hydrodynamic_force"][1:] > 0)
    prof = read_profiles(tmp_path / "out" / "profiles.csv")
    assert set(prof["time"]) == {10.0}


def test_end_to_end_default_layered_scenario_short(tmp_path, capsys):
    _simulation_module()
    path = tmp_path / "short.toml"
    path.write_text(textwrap.dedent("""
        [protocol]
        end_time = "10 s"
        output_interval = "1 s"
        profile_times = ["10 s"]
        [numerics]
        radial_nodes = 60
    """), encoding="utf-8")
    assert cli.main(["run", str(path), "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "scenario 'short': layered coating, T = 0.2781" in out
    ts = read_timeseries(tmp_path / "out" / "timeseries.csv")
    assert ts["time"][-1] == 10.0


# -------------------------------------------------------------------- conftest exit hook
@pytest.mark.parametrize(
    ("body", "status", "summary"),
    [
        ("def test_ok():\n    assert True\n", 0, "1 passed"),
        ("def test_bad():\n    assert False\n", 1, "1 failed"),
        ("", 5, "no tests ran"),
    ],
)
def test_os_exit_hook_keeps_summary_and_exit_status(tmp_path, body, status, summary):
    shutil.copy(Path(__file__).with_name("conftest.py"), tmp_path / "conftest.py")
    (tmp_path / "test_probe.py").write_text(body, encoding="utf-8")
    env = {k: v for k, v in os.environ.items() if k != "DRAINAGE_NO_OS_EXIT"}
    proc = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(tmp_path)],
        capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300,
    )
    assert proc.returncode == status, proc.stdout + proc.stderr
    last = proc.stdout.strip().splitlines()[-1]
    assert summary in last
