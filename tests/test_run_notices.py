"""What ``drainage run`` says on stderr besides the summary: an accuracy miss (a warning, or an
error under ``numerics.on_accuracy_miss = "error"`` / ``--strict-accuracy``), the forecast of a
long or large run before it starts, and progress lines when stderr is not a terminal."""

from __future__ import annotations

import dataclasses as dc
import io
import textwrap

import pytest

from drainage_model import cli
from drainage_model.scenario.errors import ParameterError
from drainage_model.scenario.parameters import Numerics, Scenario
from drainage_model.solver.forecast import Forecast, forecast_run, output_rows
from drainage_model.solver.numerics_plan import plan_numerics
from drainage_model.solver.result import output_times
from drainage_model.solver.simulation import AccuracyNotMetError, simulate
from drainage_model.solver.stepper import DrainageSolver

# Fig. 4b to 20 s on 21 nodes: the estimate (a few nm) misses the default 0.1 nm; ~0.5 s
COARSE_TOML = textwrap.dedent("""\
    [protocol]
    end_time = "20 s"
    profile_times = []
    [numerics]
    radial_nodes = 21
    """)


@pytest.fixture
def coarse_file(tmp_path):
    path = tmp_path / "coarse.toml"
    path.write_text(COARSE_TOML)
    return path


def test_an_accuracy_miss_is_one_warning_line_on_stderr(coarse_file, capsys):
    """A missed accuracy target is "NOT met" in the summary and one warning line on stderr
    (exit 0)."""
    assert cli.main(["run", str(coarse_file)]) == 0
    out, err = capsys.readouterr()
    assert "NOT met" in out
    (line,) = err.splitlines()
    assert line.startswith("drainage: warning: numerics.accuracy = 0.10 nm NOT met: "
                           "estimated profile error ")
    assert "21 nodes" in line and "numerics.radial_nodes" in line
    assert 'on_accuracy_miss = "error"' in line


def test_strict_accuracy_makes_a_miss_an_error(coarse_file, capsys):
    assert cli.main(["run", "--strict-accuracy", str(coarse_file)]) == cli.EXIT_SOLVER_FAILED
    out, err = capsys.readouterr()
    assert out == ""
    (line,) = err.splitlines()
    assert line.startswith("drainage: error: numerics.accuracy = 0.10 nm NOT met")


def test_on_accuracy_miss_error_raises_with_the_result():
    s = Scenario.default()
    s = dc.replace(s, protocol=dc.replace(s.protocol, end_time=20.0, profile_times=()),
                   numerics=dc.replace(s.numerics, radial_nodes=21, on_accuracy_miss="error"))
    with pytest.raises(AccuracyNotMetError, match="NOT met") as info:
        simulate(s)
    assert not info.value.result.error_estimate.met
    met = dc.replace(s, numerics=dc.replace(s.numerics, accuracy=1e-6))  # 1 µm: met
    assert simulate(met).error_estimate.met


def test_on_accuracy_miss_is_validated():
    with pytest.raises(ParameterError, match="numerics.on_accuracy_miss"):
        Numerics(on_accuracy_miss="fail")


# --- forecast -------------------------------------------------------------------------------
def _long(**changes) -> Forecast:
    values = dict(nodes=2945, steps=1200, wall_time=176.0, memory=608e6, rows=242, columns=9)
    values.update(changes)
    return Forecast(**values)


def test_a_long_run_gets_one_note_line_before_it_starts():
    stream = io.StringIO()
    log = cli.ProgressLog(stream, 120.0, scenario=Scenario.default())
    log.forecast(_long())
    (line,) = stream.getvalue().splitlines()
    assert line.startswith("drainage: note: this run is forecast at ~3 min and ~608 MB "
                           "(2945 nodes, ~1200 steps")
    assert "to cheapen it: loosen numerics.accuracy" in line
    quiet = io.StringIO()
    cli.ProgressLog(quiet, 120.0, scenario=Scenario.default()).forecast(
        _long(wall_time=2.0, memory=5e6))
    assert quiet.getvalue() == ""


def test_a_plan_that_predicts_a_miss_says_so_before_the_run():
    """The automatic grid at its limit with the pilot's prediction above the accuracy (Fig.
    4b at V = 1 m/s: 1601 nodes, 0.16 nm predicted for 0.1 nm): the note says the run will
    likely miss, however short the run."""
    f = _long(wall_time=2.0, memory=5e6, predicted_miss=0.16e-9)
    assert f.is_long()
    assert ("the pilot predicts an error of 0.16 nm on this grid, above the 0.10 nm asked: "
            "the run will likely miss it") in f.message(Scenario.default())


def test_the_output_size_is_forecast_and_guarded():
    """``output_interval = "1 us"`` over 120 s: 1.2e8 rows. Before: nothing said while the
    memory grew to 2.9 GB."""
    s = Scenario.default()
    tiny = dc.replace(s, protocol=dc.replace(s.protocol, output_interval=1e-6),
                      numerics=dc.replace(s.numerics, radial_nodes=101))
    assert output_rows(tiny) == 120_000_001  # k = 0 ... 1.2e8
    assert output_rows(s) == len(output_times(s.protocol.end_time, s.protocol.output_interval))
    plan = plan_numerics(tiny, DrainageSolver)  # explicit grid: no pilot
    f = forecast_run(tiny, plan, lu_time=0.0)
    assert f.rows == output_rows(tiny) and f.memory > 1e10 and f.is_long()
    assert "raise protocol.output_interval" in f.message(tiny)
    normal = forecast_run(dc.replace(tiny, protocol=s.protocol), plan, lu_time=0.0)
    assert not normal.is_long()


def test_too_many_output_rows_are_a_warning_before_the_run(tmp_path, capsys, monkeypatch):
    """Any path (here the rigid wall's ODE), also with --quiet: one warning line before the
    run starts (the run itself is stubbed: it would take the memory)."""
    import sys
    import types

    from drainage_model.solver.forecast import output_warning

    path = tmp_path / "fine.toml"
    path.write_text('[coating]\nmodel = "rigid"\n[protocol]\noutput_interval = "1 us"\n'
                    "profile_times = []\n")
    started = []
    stub = types.ModuleType("drainage_model.solver.simulation")

    def simulate(scenario, *, progress=None):
        started.append(capsys.readouterr().err)  # what was said before the run
        raise KeyboardInterrupt

    stub.simulate = simulate
    monkeypatch.setitem(sys.modules, "drainage_model.solver.simulation", stub)
    assert cli.main(["run", "-q", str(path)]) == cli.EXIT_INTERRUPTED
    (line,) = started[0].splitlines()
    assert line.startswith("drainage: warning: protocol.output_interval = 1e-06 s: "
                           "120000001 output rows")
    assert line.endswith("raise protocol.output_interval")
    assert output_warning(Scenario.default()) is None


def test_simulate_tells_a_progress_object_the_forecast_before_the_run():
    s = Scenario.default()
    s = dc.replace(s, protocol=dc.replace(s.protocol, end_time=20.0, profile_times=()),
                   numerics=dc.replace(s.numerics, accuracy=0.5e-9))
    events = []

    class Recorder:
        def forecast(self, forecast):
            events.append(forecast)

        def __call__(self, t, t_end):
            events.append(t)

    res = simulate(s, progress=Recorder())
    assert isinstance(events[0], Forecast) and len(events) > 1
    assert not any(isinstance(e, Forecast) for e in events[1:])
    assert events[0].nodes == res.stats["radial_nodes"]
    assert events[0].steps >= 64  # the plan's step cap (MIN_STEPS_PER_RUN)


# --- progress without a terminal ----------------------------------------------------------------
def test_progress_lines_without_a_terminal_every_interval():
    """Without a TTY a long run prints a progress line every interval."""
    now = [0.0]
    stream = io.StringIO()
    log = cli.ProgressLog(stream, 120.0, interval=10.0, clock=lambda: now[0])
    for t in (1.0, 5.0, 9.9):
        now[0] = t
        log(t, 120.0)
    assert stream.getvalue() == ""  # nothing in the first interval
    now[0] = 10.0
    log(30.0, 120.0)
    now[0] = 15.0
    log(40.0, 120.0)  # within the next interval: no line
    now[0] = 21.0
    log(60.0, 120.0)
    assert stream.getvalue().splitlines() == [
        "drainage: progress: 25.0 %, t = 30 / 120 s (10 s elapsed)",
        "drainage: progress: 50.0 %, t = 60 / 120 s (21 s elapsed)"]
