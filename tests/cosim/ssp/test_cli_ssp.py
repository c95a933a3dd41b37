"""``drainage build-ssp`` and ``drainage cosim`` as a user runs them (subprocesses)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from drainage_model.cosim.ssp_run import available_engines
from drainage_model.scenario.csv_io import TIMESERIES_COLUMNS, read_scenario_header, read_timeseries


def _drainage(*args, timeout=300):
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-m", "drainage_model.cli", *map(str, args)],
                          capture_output=True, text=True, env=env, timeout=timeout)


def test_build_ssp_command(tmp_path, ssp_fmu_dir):
    proc = _drainage("build-ssp", "--output", tmp_path / "ssp", "--fmu-dir", ssp_fmu_dir)
    assert proc.returncode == 0, proc.stderr
    assert sorted(p.name for p in (tmp_path / "ssp").iterdir()) == [
        "ConstantForceDrainage.ssp", "ConstantVelocityApproach.ssp", "OscillatoryProbe.ssp"]
    assert proc.stdout.count("wrote ") == 3


@pytest.mark.parametrize("engine", ["fmpy", "libcosim"])
def test_cosim_command_writes_the_run_columns(archives, tmp_path, engine):
    if engine not in available_engines():
        pytest.skip(f"engine {engine} is not installed")
    out = tmp_path / "out"
    proc = _drainage("cosim", archives["ConstantForceDrainage"], "--engine", engine,
                     "--step", "0.5s", "--parameter-set", "coarse", "--stop-time", "80 s",
                     "--output", out)
    assert proc.returncode == 0, proc.stderr
    assert "motor stop" in proc.stdout and "wrote" in proc.stdout
    cols = read_timeseries(out / "timeseries.csv")
    with open(out / "timeseries.csv") as fh:
        header = next(line for line in fh if not line.startswith("#")).strip()
    assert header == ",".join(TIMESERIES_COLUMNS)
    t = cols["time"]
    assert t[-1] == 80.0 and np.allclose(np.diff(t), 0.5)
    assert t[0] == (0.0 if engine == "libcosim" else 0.5)  # fmpy has no t = 0 row
    s = read_scenario_header(out / "timeseries.csv")
    assert s.geometry.sphere_radius == 15.5e-3 and s.numerics.radial_nodes == 80
    assert s.protocol.motor_stop_time is not None and 68 < s.protocol.motor_stop_time < 72
    h0 = s.apparatus.initial_gap
    np.testing.assert_allclose(cols["motor_position"],
                               h0 + cols["spring_deflection"] - cols["separation"],
                               rtol=0, atol=1e-20)
    assert np.all(np.diff(cols["motor_position"]) >= 0)
    assert cols["hydrodynamic_force"].max() > 150e-6


@pytest.mark.parametrize("args,message", [
    (["/no/such.ssp", "--step", "0.5s"], "no such file"),
    (["{ssp}", "--parameter-set", "nope"], "no parameter set 'nope' (available: coarse"),
    (["{ssp}", "--step", "0.3 s", "--parameter-set", "coarse"], "not a whole number of steps"),
    (["{ssp}", "--step", "2 m"], "--step = '2 m' is invalid"),
    (["{ssp}", "--step=-1s"], "must be > 0"),
])
def test_cosim_bad_input_exits_2_with_one_line(archives, args, message):
    args = [a.format(ssp=archives["ConstantForceDrainage"]) for a in args]
    proc = _drainage("cosim", *args, "--engine", "fmpy")
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("drainage: error: ") and message in lines[0]
    assert "Traceback" not in proc.stderr


def test_cosim_missing_engine_exits_2(archives):
    if "omsimulator" in available_engines():
        pytest.skip("OMSimulator is installed")
    proc = _drainage("cosim", archives["ConstantForceDrainage"], "--engine", "omsimulator")
    assert proc.returncode == 2
    assert proc.stderr.strip() == ("drainage: error: engine omsimulator needs the Python "
                                   "package 'OMSimulator': pip install OMSimulator")


def test_omsimulator_when_importable(archives):
    """OMSimulator (cannot be installed on the development machine: skipped there)."""
    pytest.importorskip("OMSimulator")
    from drainage_model.cosim.ssp_run import run_system

    res = run_system(archives["ConstantForceDrainage"], "omsimulator", 0.5, "coarse")
    assert res.motor_stop_time is not None and 68 < res.motor_stop_time < 72


def test_build_ssp_help_names_every_system(capsys):
    from drainage_model.cli import build_parser
    from drainage_model.cosim.ssp_build import SYSTEMS

    with pytest.raises(SystemExit):
        build_parser().parse_args(["build-ssp", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    missing = [name for name in SYSTEMS if f"{name}.ssp" not in text]
    assert not missing, text


@pytest.mark.parametrize("master", ["jacobi", "adaptive"])
def test_cosim_command_on_the_package_masters(archives, tmp_path, master):
    """`drainage cosim --master`: the constant-force system on the package's masters. The
    adaptive master stops the motor at the force set point, located inside a step, so the
    force never exceeds it (the peak lies between two rows, within 1 % of the set point);
    Jacobi stops two to three steps late and overshoots. Both write the run columns from
    t = 0."""
    out = tmp_path / master
    extra = ["--tolerance", "1e-3"] if master == "adaptive" else []
    proc = _drainage("cosim", archives["ConstantForceDrainage"], "--master", master,
                     "--step", "0.5s", "--parameter-set", "coarse", "--stop-time", "80 s",
                     "--output", out, *extra)
    assert proc.returncode == 0, proc.stderr
    assert f"engine {master}, communication step" in " ".join(proc.stdout.split())
    cols = read_timeseries(out / "timeseries.csv")
    assert cols["time"][0] == 0.0 and cols["time"][-1] == 80.0
    s = read_scenario_header(out / "timeseries.csv")
    assert s.protocol.motor_stop_time is not None and 68 < s.protocol.motor_stop_time < 72
    peak = cols["hydrodynamic_force"].max()
    if master == "adaptive":
        assert 0.99 * 150e-6 < peak <= 150e-6
    else:
        assert peak > 150e-6


def test_cosim_tolerance_needs_the_adaptive_master(archives):
    proc = _drainage("cosim", archives["ConstantForceDrainage"], "--master", "jacobi",
                     "--tolerance", "1e-3")
    assert proc.returncode == 2
    assert proc.stderr.strip() == "drainage: error: --tolerance needs --master adaptive"
