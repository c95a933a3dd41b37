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
    # stderr is not a TTY under pytest: a line every 10 s (none in this stub run)
    assert isinstance(progress, cli.ProgressLog)
    assert err == ""
    assert out.startswith("scenario 'fig4b': layered coating, T = 0.2781")
    for fragment in ("central gap", " nm", "hydrodynamic force", " mN", "minimum gap",
                     " µm", "shape", "wimple", "dimple radii", "82.14 µm, 150.0 µm",
                     "contact ", "none", "wall time", "0.123 s", "321 steps", "3 rejected",
                     "654 Newton iterations", "12 LU decompositions",
                     "largest local error 2.5e-07 of the tolerance"):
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
def test_end_to_end_rigid_run_writes_csv(tmp_path):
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


# ------------------------------------------------------------------- exits and outputs
def _popen_module(*args: str) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-m", "drainage_model.cli", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)


RIGID_CONTACT = """
    name = "rigid_contact"
    [coating]
    model = "rigid"
    [fluid]
    shifted_plane = "0 nm"
    [apparatus]
    spring_constant = "inf"
    [protocol]
    end_time = "60 s"
    profile_times = ["10 s", "40 s", "59 s"]
"""


@pytest.mark.parametrize("command", ["show", "run"])
def test_closed_stdout_exits_quietly_with_141(tmp_path, command):
    """`drainage run | head -1`: before, 'drainage: error: [Errno 32] Broken pipe' and exit 2.
    Now no message and 141 (128 + SIGPIPE, what the shell reports for `yes | head -1`)."""
    path = tmp_path / "rigid.toml"
    path.write_text(textwrap.dedent(RIGID_CONTACT).replace(', "40 s", "59 s"', ""),
                    encoding="utf-8")
    proc = _popen_module(command, str(path))
    proc.stdout.close()  # the reader goes away before the first line is written
    err = proc.stderr.read().decode()
    assert proc.wait(timeout=300) == 141, err
    assert err == ""


def test_broken_pipe_inside_a_command_is_quiet(monkeypatch, capsys):
    def broken(args):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(cli.show, "cmd_show", broken)
    assert cli.main(["show"]) == cli.EXIT_BROKEN_PIPE == 141
    assert capsys.readouterr().err == ""


def _failing_simulate(monkeypatch, exc: BaseException) -> None:
    def simulate(scenario, *, progress=None):
        raise exc

    module = types.ModuleType("drainage_model.solver.simulation")
    module.simulate = simulate
    monkeypatch.setitem(sys.modules, "drainage_model.solver.simulation", module)


@pytest.mark.parametrize("status", [1, 130], ids=["solver_failure", "ctrl_c"])
def test_failed_or_interrupted_run_leaves_no_output_directory(monkeypatch, tmp_path, capsys,
                                                              status):
    """A failed or interrupted run creates no `--output new/nested` folder (none is left empty)."""
    from drainage_model.solver.stepper import DrainageSolverError

    _failing_simulate(monkeypatch, DrainageSolverError("numerics.max_steps = 3 reached")
                      if status == 1 else KeyboardInterrupt())
    assert cli.main(["run", "--output", str(tmp_path / "new" / "nested")]) == status
    assert not (tmp_path / "new").exists()
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    if status == 130:
        assert err == "drainage: interrupted\n"  # no blank line when stderr is not a terminal
    mine = tmp_path / "mine"  # a user's directory and file survive a failed run untouched
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    assert cli.main(["run", "--output", str(mine)]) == status
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]


def test_failed_write_removes_only_what_it_created(monkeypatch, fake_simulate, tmp_path,
                                                   capsys):
    import drainage_model.scenario.csv_io as csv_io

    def fail(result, path):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(csv_io, "write_profiles", fail)
    out = tmp_path / "out"
    assert cli.main(["run", "-q", "--output", str(out)]) == 2
    assert not out.exists()  # timeseries.csv, written first, went with the directory
    assert capsys.readouterr().err.startswith("drainage: error: No space left on device")
    out.mkdir()
    (out / "timeseries.csv").write_text("old")  # existed before: overwritten, not deleted
    assert cli.main(["run", "-q", "--output", str(out)]) == 2
    assert sorted(p.name for p in out.iterdir()) == ["timeseries.csv"]


def test_error_lines_have_no_numpy_reprs(monkeypatch, capsys):
    def fails(args):
        raise cli.CommandError(f"x = {np.float64(-5e-09)!r} is invalid")

    monkeypatch.setattr(cli.show, "cmd_show", fails)
    assert cli.main(["show"]) == 2
    assert capsys.readouterr().err == "drainage: error: x = -5e-09 is invalid\n"


def test_run_on_a_sweep_file_says_use_drainage_sweep(capsys):
    """`drainage run` on a sweep file says it is one and names `drainage sweep` (one line)."""
    path = EXAMPLES / "sweep_cases.toml"
    assert cli.main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert err.startswith(f"drainage: error: {path}: this is a sweep file (top-level 'base'")
    assert "use 'drainage sweep SWEEP.toml --output DIR'" in err


# --------------------------------------------------------------------------- warnings
def test_plausibility_warnings_are_one_line_each_and_the_run_goes_on(fake_simulate, tmp_path,
                                                                     capsys):
    path = tmp_path / "slip.toml"
    path.write_text('[coating]\nthickness = 54\n[protocol]\nmotor_stop_time = "200 s"\n',
                    encoding="utf-8")
    for args in (["run", str(path)], ["run", "-q", str(path)], ["show", str(path)]):
        assert cli.main(args) == 0
        err = capsys.readouterr().err
        lines = err.splitlines()
        assert len(lines) == 2 and err.endswith("\n"), err
        assert all(line.startswith(f"drainage: warning: {path}: ") for line in lines)
        assert "coating.thickness = 54 is a bare number, read in SI as 54.0 m" in lines[0]
        assert "protocol.motor_stop_time = 200.0 s is not before" in lines[1]
    (scenario, _), *_ = fake_simulate
    assert scenario.coating.thickness == 54.0  # legal: warned, not refused


def test_wimple_summary_names_both_radii(fake_result):
    """A wimple's summary names both dimple radii, outer and inner."""
    result = fake_result()
    result.dimple_radii = (1.5e-4,)
    result.secondary_radius = 4.2e-5
    assert "dimple radii        r_d1 = 150.0 µm (outer), r_d2 = 42.00 µm (inner)" in (
        cli.format_summary(result))


def test_profiles_after_contact_warn_on_stderr(tmp_path, capsys):
    path = tmp_path / "rigid.toml"
    path.write_text(textwrap.dedent(RIGID_CONTACT), encoding="utf-8")
    assert cli.main(["run", str(path), "-o", str(tmp_path / "out")]) == 0
    out, err = capsys.readouterr()
    assert err == ("drainage: warning: protocol.profile_times: no profile at 40 s, 59 s: the "
                   "run stopped at contact at t = 31.8387 s (numerics.on_contact = 'stop'); "
                   "the profile output has no rows for them\n")
    assert set(read_profiles(tmp_path / "out" / "profiles.csv")["time"]) == {10.0}


def test_contact_summary_prints_no_negative_gap(tmp_path, capsys):
    """A closing contact (k = inf) prints no negative minimum gap, even where the contact root
    falls a rounding below 0."""
    path = tmp_path / "closing.toml"
    path.write_text(textwrap.dedent("""
        [fluid]
        shifted_plane = "10 nm"
        [apparatus]
        spring_constant = "inf"
        [protocol]
        end_time = "60 s"
        [numerics]
        radial_nodes = 60
    """), encoding="utf-8")
    assert cli.main(["run", str(path), "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    rows = {line.split("  ")[1].strip(): line for line in out.splitlines()
            if line.startswith("  ")}
    assert "contact" in rows and rows["contact"].split()[1] == "at"
    # the contact time carries the run's own estimate of its error ("at t = 57.91 s ± 2.5 s")
    when = rows["contact"].split("at t =", 1)[1].split(",")[0].split()
    assert when[1] == "s" and when[2] == "±" and float(when[3]) > 0 and when[4] == "s", when
    # the value, not its "± error"; parsed as a number (an exponent's minus is no negative gap)
    for row in ("minimum gap", "central gap"):
        value = rows[row].split(row, 1)[1].split("±")[0].split(" at r")[0].split()
        assert value[1] == "nm" and float(value[0]) >= 0.0, rows[row]
    # at contact the gap is 0 (within rounding, stored as exactly 0): no "1.059e-13 nm"
    assert float(rows["minimum gap"].split("minimum gap", 1)[1].split()[0]) == 0.0
    ts = read_timeseries(tmp_path / "out" / "timeseries.csv")
    if "note" in rows:  # the contact root fell a rounding below 0 (depends on the last bits)
        assert "gaps below 0 at contact (down to -" in rows["note"]
        assert "nm, rounding) are reported as 0" in rows["note"]
    assert np.all(ts["central_gap"] >= 0) and np.all(ts["minimum_gap"] >= 0)


def test_default_run_keeps_its_profile_and_names_the_wimple_radii(capsys):
    assert cli.main(["run"]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert "  shape               wimple" in out
    assert "r_d1 = " in out and " (outer), r_d2 = " in out and " (inner)" in out


def test_show_groups_use_the_motor_programs_speed(tmp_path, capsys):
    """kappa and beta follow the program's speed (segments, a recorded trajectory), not the
    unused default drive_velocity (62 nm/s): the same groups as the shorthand at 1 um/s."""
    (tmp_path / "motor.csv").write_text("time [s],position [nm]\n0,0\n1,1000\n2,1500\n")
    files = {
        "short": '[protocol]\ndrive_velocity = "1 um/s"\nend_time = "2 s"\n',
        "segments": '[protocol]\nsegments = [{velocity = "1 um/s", duration = "1 s"}, '
                    '{velocity = "0.5 um/s", duration = "1 s"}]\nend_time = "2 s"\n',
        "trajectory": '[protocol]\ntrajectory = "motor.csv"\nend_time = "2 s"\n',
    }
    groups = {}
    for name, text in files.items():
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        assert cli.main(["show", str(path)]) == 0
        out = capsys.readouterr().out
        groups[name] = [line for line in out.splitlines()
                        if line.startswith(("# kappa", "# beta", "# time_scale"))]
        assert len(groups[name]) == 3
    assert groups["segments"] == groups["short"] == groups["trajectory"]
