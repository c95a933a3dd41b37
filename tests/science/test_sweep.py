"""``drainage sweep``: sweep files, one case on a worker, and a real 2-process LocalCluster.

The cluster tests start a ``LocalCluster`` of two worker processes (processes=True) and close it
through context managers; the scenarios are small (40 radial nodes, 40 s) so that the cluster
start-up dominates.
"""

from __future__ import annotations

import csv
import math
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from drainage_model import cli
from drainage_model.scenario.errors import ParameterError
from drainage_model.scenario.parameters import Scenario
from drainage_model.science.sweep import (
    SUMMARY_COLUMNS,
    dask_client,
    load_sweep,
    run_case,
    run_sweep,
    sweep_from_dict,
    to_dataset,
    write_netcdf,
    write_table,
)

ROOT = Path(__file__).resolve().parents[2]

SMALL = {"numerics.radial_nodes": 40, "protocol.end_time": "40 s",
         "protocol.profile_times": ["20 s", "40 s"], "protocol.output_interval": "1 s"}


def small_sweep_file(tmp_path: Path) -> Path:
    p = tmp_path / "small.toml"
    p.write_text(textwrap.dedent("""\
        name = "small"
        [fixed]
        "numerics.radial_nodes" = 40
        "protocol.end_time" = "40 s"
        "protocol.output_interval" = "1 s"
        "protocol.profile_times" = ["20 s", "40 s"]
        [grid]
        coating.thickness = ["30 um", "147 um"]
        "fluid.shifted_plane" = ["0 nm", "35 nm"]
        """))
    return p


# ----------------------------------------------------------------------------- sweep files
def test_grid_times_cases_with_units_and_nested_keys():
    spec = sweep_from_dict({
        "name": "t",
        "fixed": {"numerics": {"radial_nodes": 50}},
        "grid": {"coating": {"thickness": ["30 um", 54e-6]}, "fluid.shifted_plane": [0, "35 nm"]},
        "cases": [{"name": "a"}, {"name": "hs", "coating.model": "half_space"}],
    })
    assert len(spec.scenarios) == 2 * 2 * 2
    assert spec.swept == ["coating.model", "coating.thickness", "fluid.shifted_plane"]
    assert [s.name for s in spec.scenarios][:2] == ["a-000", "a-001"]
    assert all(s.numerics.radial_nodes == 50 for s in spec.scenarios)
    th = [s.coating.thickness for s in spec.scenarios[:4]]
    hs = [s.fluid.shifted_plane for s in spec.scenarios[:4]]
    assert th == [30e-6, 30e-6, 54e-6, 54e-6] and hs == [0.0, 35e-9, 0.0, 35e-9]
    assert {s.coating.model for s in spec.scenarios[4:]} == {"half_space"}
    assert spec.scenarios[0].geometry == Scenario.default().geometry


def test_cases_only_keep_their_names_and_base_is_relative(tmp_path):
    (tmp_path / "b.toml").write_text('[geometry]\nsphere_radius = "15.5 mm"\n')
    p = tmp_path / "s.toml"
    p.write_text('base = "b.toml"\n[[cases]]\nname = "one"\n"fluid.viscosity" = "0.1 Pa*s"\n'
                 '[[cases]]\n"fluid.viscosity" = 0.3\n')
    spec = load_sweep(p)
    assert spec.name == "s"
    assert [s.name for s in spec.scenarios] == ["one", "s-001"]
    assert [s.fluid.viscosity for s in spec.scenarios] == [0.1, 0.3]
    assert all(s.geometry.sphere_radius == 0.0155 for s in spec.scenarios)


@pytest.mark.parametrize("data, message", [
    ({"grids": {}}, "unknown key 'grids'"),
    ({"grid": {"coating.thicknes": [1e-5]}}, "did you mean 'coating.thickness'"),
    ({"grid": {"coating.thickness": []}}, "non-empty list"),
    ({"grid": {"coating.thickness": "54 um"}}, "non-empty list"),
    ({"grid": {"coating.thickness": ["54 um", "-1 um"]}}, "case 1"),
    ({"cases": []}, "'cases' is empty"),
    ({"base": "missing.toml"}, "base scenario file not found"),
])
def test_bad_sweep_files_name_the_problem(tmp_path, data, message):
    with pytest.raises(ParameterError, match=message):
        sweep_from_dict(data, root=tmp_path)


def test_examples_are_valid():
    for name, n in (("sweep_thickness.toml", 12), ("sweep_cases.toml", 8)):
        spec = load_sweep(ROOT / "examples" / name)
        assert len(spec.scenarios) == n


# ------------------------------------------------------------------------------- one case
def test_run_case_summary_matches_the_simulation():
    from drainage_model.scenario.toml_io import scenario_from_flat
    from drainage_model.science.figures import OBSERVABLE_DEPTH
    from drainage_model.solver.simulation import simulate

    s = scenario_from_flat({**SMALL, "protocol.end_time": "100 s", "coating.model":
                            "half_space", "protocol.profile_times": ["100 s"]})
    out = run_case(s)
    ref = simulate(s, track_shape=True, min_dimple_depth=OBSERVABLE_DEPTH)
    summ = out["summary"]
    assert summ["status"] == "ok"
    assert summ["final_central_gap"] == ref.central_gap[-1]
    assert summ["max_force"] == ref.hydrodynamic_force.max()
    assert summ["min_gap"] == ref.minimum_gap.min()
    assert summ["shape_class"] == "dimple"
    first = ref.time[[c != "convex" for c in ref.shape_classes]][0]
    assert summ["dimple_onset_time"] == first
    assert 60.0 < first < 90.0
    assert math.isnan(summ["contact_time"])
    np.testing.assert_array_equal(out["series"]["central_gap"], ref.central_gap)
    np.testing.assert_array_equal(out["profiles"]["gap"][0], ref.profiles[0].gap)


def test_run_case_reports_solver_failure_without_raising():
    from drainage_model.scenario.toml_io import scenario_from_flat

    out = run_case(scenario_from_flat({**SMALL, "numerics.max_steps": 3}))
    assert out["summary"]["status"].startswith("failed: numerics.max_steps")
    assert math.isnan(out["summary"]["final_central_gap"])
    assert out["series"] is None


# --------------------------------------------------------------------------- Dask cluster
def _blas_threads() -> list[int]:
    from threadpoolctl import threadpool_info

    return [p["num_threads"] for p in threadpool_info() if p.get("user_api") == "blas"]


def test_local_cluster_two_processes_pinned_blas_and_outputs(tmp_path):
    spec = load_sweep(small_sweep_file(tmp_path))
    with dask_client(workers=2) as client:
        result = run_sweep(spec, client=client, progress=False)
        threads = client.run(_blas_threads)
    assert len(threads) == 2  # two worker processes
    assert all(n and all(t == 1 for t in n) for n in threads.values()), threads
    assert result.workers == 2 and result.n_failed == 0
    assert len(result.worker_pids) == 2  # both processes did work
    # results come back in case order and equal the in-process runs
    for scen, out in zip(spec.scenarios, result.outputs, strict=True):
        ref = run_case(scen)
        assert out["summary"]["final_central_gap"] == ref["summary"]["final_central_gap"]
    # thinner coating and shifted plane both thin the film (paper, Fig. 4)
    gaps = [o["summary"]["final_central_gap"] for o in result.outputs]
    assert gaps[1] < gaps[0] and gaps[3] < gaps[2] and gaps[0] < gaps[2]

    table = write_table(result, tmp_path / "sweep.csv")
    with open(table) as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    assert [r["name"] for r in rows] == [s.name for s in spec.scenarios]
    assert list(rows[0])[:4] == ["case", "name", "coating.thickness", "fluid.shifted_plane"]
    assert set(SUMMARY_COLUMNS) <= set(rows[0])
    assert [float(r["coating.thickness"]) for r in rows] == [30e-6, 30e-6, 147e-6, 147e-6]
    assert [float(r["final_central_gap"]) for r in rows] == gaps

    import xarray as xr

    path = write_netcdf(result, tmp_path / "sweep.nc")
    with xr.open_dataset(path) as ds:
        assert ds.sizes["case"] == 4 and ds.sizes["profile"] == 2 and ds.sizes["node"] == 40
        np.testing.assert_array_equal(ds["final_central_gap"].values, gaps)
        np.testing.assert_array_equal(ds["coating.thickness"].values,
                                      [30e-6, 30e-6, 147e-6, 147e-6])
        np.testing.assert_array_equal(ds["central_gap"].isel(case=2).values,
                                      result.outputs[2]["series"]["central_gap"])
        assert ds["profile_gap"].attrs["units"] == "m"
        assert "[coating]" in str(ds["scenario_toml"].values[0])


def test_cli_sweep_on_two_workers(tmp_path, capsys):
    p = small_sweep_file(tmp_path)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(p), "-o", str(out), "-w", "2"]) == 0
    text = capsys.readouterr().out
    assert "4 scenarios on 2 worker(s)" in text and "scenarios/s" in text
    assert (out / "sweep.csv").is_file() and (out / "sweep.nc").is_file()


def test_cli_sweep_bad_file_is_one_line_exit_2(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text('[grid]\n"coating.thicknes" = ["30 um"]\n')
    assert cli.main(["sweep", str(p), "-o", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("drainage: error: ") and err.count("\n") == 1
    assert "did you mean 'coating.thickness'" in err


def test_dataset_pads_runs_of_different_length():
    """A failed case and a shorter run sit in the same arrays, NaN-padded."""
    from drainage_model.scenario.toml_io import scenario_from_flat
    from drainage_model.science.sweep import SweepResult, SweepSpec

    a = scenario_from_flat({**SMALL, "name": "a"})
    b = scenario_from_flat({**SMALL, "name": "b", "protocol.end_time": "30 s",
                            "protocol.profile_times": ["30 s"]})
    c = scenario_from_flat({**SMALL, "name": "c", "numerics.max_steps": 3})
    spec = SweepSpec("pad", Scenario.default(), [a, b, c], [{}, {}, {}], [])
    res = SweepResult(spec, [run_case(s) for s in (a, b, c)], workers=1, compute_time=1.0,
                      total_time=1.0)
    ds = to_dataset(res)
    assert ds.sizes["sample"] == 41 and ds.sizes["profile"] == 2
    times_b = ds["time"].values[1]
    assert np.isnan(times_b[31:]).all() and not np.isnan(times_b[:31]).any()
    assert np.isnan(ds["central_gap"].values[2]).all()
    assert list(ds["status"].values[:2]) == ["ok", "ok"] and ds["status"].values[2].startswith(
        "failed")
    assert res.n_failed == 1


# ------------------------------------------------------------------ defaults and profiles
def test_default_base_fits_any_end_time_and_a_base_file_keeps_its_profiles(tmp_path):
    """A sweep without ``base`` may shorten the run: the built-in scenario's profile time
    (71.2 s) does not make ``protocol.end_time = 10 s`` invalid; a base file keeps its profiles."""
    spec = sweep_from_dict({"fixed": {"protocol.end_time": "10 s"}}, root=tmp_path)
    p = spec.scenarios[0].protocol
    assert (p.end_time, p.profile_times) == (10.0, ())
    (tmp_path / "b.toml").write_text('[protocol]\nprofile_times = ["71.2 s"]\n')
    with pytest.raises(ParameterError, match=r"protocol\.profile_times\[0\] = 71\.2 s"):
        sweep_from_dict({"base": "b.toml", "fixed": {"protocol.end_time": "10 s"}},
                        root=tmp_path)  # asked for by the user's base: still an error


def _plausibility(data: dict, tmp_path: Path) -> list[str]:
    import warnings

    from drainage_model.scenario.errors import PlausibilityWarning

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sweep_from_dict(data, root=tmp_path, source="s.toml")
    return [str(w.message) for w in caught if issubclass(w.category, PlausibilityWarning)]


def test_sweep_slips_warn_once_and_design_choices_do_not(tmp_path):
    msgs = _plausibility({"grid": {"coating.thickness": [54, 60e-6],
                                   "fluid.shifted_plane": ["0 nm", "35 nm"]}}, tmp_path)
    assert len(msgs) == 1, msgs  # two scenarios have thickness 54: one warning
    assert msgs[0].startswith("s.toml: coating.thickness = 54 is a bare number")
    msgs = _plausibility({"cases": [{"name": "hs", "coating.model": "half_space",
                                     "coating.thickness": "54 um"}]}, tmp_path)
    assert msgs == ["s.toml: coating.thickness = '54 um' is ignored by coating.model = "
                    "'half_space' (an elastic half-space has no thickness; the key is used "
                    "only by 'layered'): remove it or change the model"]
    # a thickness for every case, some of them half-spaces: a normal design, no warning
    assert _plausibility({"fixed": {"coating.thickness": "30 um"},
                          "cases": [{"name": "a"}, {"name": "b", "coating.model": "half_space"}]},
                         tmp_path) == []
    # ignored by every case: said, whether it comes from [fixed] or [grid]
    msgs = _plausibility({"fixed": {"surface_forces.retardation_length": "100 nm"},
                          "grid": {"fluid.shifted_plane": ["0 nm", "35 nm"]}}, tmp_path)
    assert len(msgs) == 1 and msgs[0].startswith(
        "s.toml: surface_forces.retardation_length = '100 nm' is ignored with"), msgs
    msgs = _plausibility({"cases": [{"coating.model": "half_space"}],
                          "grid": {"coating.thickness": ["30 um", "54 um"]}}, tmp_path)
    assert len(msgs) == 2 and all("is ignored by coating.model = 'half_space'" in m
                                  for m in msgs), msgs
    msgs = _plausibility({"grid": {"protocol.end_time": ["30 s", "120 s"]},
                          "fixed": {"protocol.motor_stop_time": "50 s"}}, tmp_path)
    assert len(msgs) == 1 and "protocol.motor_stop_time = 50.0 s is not before" in msgs[0]


def test_the_thickness_example_reaches_its_profile_times():
    """Shipped examples never warn: the case of ``sweep_thickness.toml`` that closes first
    (30 um, 110 nm plane: contact at ~57 s) reaches both profile times (before: 71.2 s and
    120 s, and five 'no profile at ...' warnings)."""
    spec = load_sweep(ROOT / "examples" / "sweep_thickness.toml")
    first = min(range(len(spec.scenarios)), key=lambda i: (
        spec.scenarios[i].coating.thickness, -spec.scenarios[i].fluid.shifted_plane))
    out = run_case(spec.scenarios[first])
    assert out["summary"]["status"] == "ok" and out["notes"] == []
    assert out["summary"]["contact_time"] < 60.0  # it is the case that closes first
    assert len(out["profiles"]["time"]) == 2


def test_case_notes_become_one_warning_per_case():
    """A profile time after the contact that ended a case: noted by the worker, warned about
    in the main process (before: dropped without a word)."""
    import dataclasses as dc
    import warnings

    from drainage_model.scenario.errors import RunWarning
    from drainage_model.science.sweep import SweepSpec, _issue_notes

    s = Scenario.default()
    rigid = dc.replace(s, coating=dc.replace(s.coating, model="rigid", thickness=None,
                                             youngs_modulus=None, poisson_ratio=None),
                       fluid=dc.replace(s.fluid, shifted_plane=0.0),
                       apparatus=dc.replace(s.apparatus, spring_constant=math.inf),
                       protocol=dc.replace(s.protocol, end_time=60.0, profile_times=(50.0,)),
                       name="closing")
    out = run_case(rigid)
    assert out["summary"]["status"] == "ok"
    assert out["notes"] == ["protocol.profile_times: no profile at 50 s: the run stopped at "
                            "contact at t = 31.8387 s (numerics.on_contact = 'stop'); the "
                            "profile output has no rows for them"]
    spec = SweepSpec("n", s, [rigid], [{}], [])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        _issue_notes(spec, [out])
    assert [str(w.message) for w in caught if w.category is RunWarning] == [
        "case 0 (closing): " + out["notes"][0]]


def test_cli_interrupted_sweep_leaves_no_output_directory(tmp_path, capsys, monkeypatch):
    import drainage_model.science.sweep as sweep_module

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_module, "run_sweep", interrupted)
    out = tmp_path / "out"
    assert cli.main(["sweep", str(small_sweep_file(tmp_path)), "-o", str(out), "-q"]) == 130
    assert capsys.readouterr().err == "drainage: interrupted\n"
    assert not out.exists()


def test_ctrl_c_during_a_sweep_prints_one_line(tmp_path):
    """SIGINT to the whole process group (what Ctrl-C in a terminal does) while the workers
    run: one line, which says how many cases were kept and how to resume (the workers start
    with SIGINT blocked: no worker tracebacks). The signal is sent on an event (the first
    case is on disk and the sweep's main thread waits), not after a guessed delay: under
    load the cluster start-up alone can take longer than any fixed sleep."""
    import os
    import signal

    sys.path.insert(0, str(Path(__file__).parent))
    from sweep_faults import finish, wait_for, wrapped_sweep

    p = tmp_path / "long.toml"
    p.write_text(textwrap.dedent("""\
        name = "long"
        [fixed]
        "numerics.radial_nodes" = 40
        "protocol.end_time" = "40 s"
        "protocol.output_interval" = "1 s"
        [grid]
        "coating.thickness" = ["30 um", "40 um", "54 um", "70 um", "90 um", "147 um"]
        "fluid.shifted_plane" = ["0 nm", "10 nm", "20 nm", "35 nm", "50 nm", "70 nm"]
        """))
    out = tmp_path / "out"
    proc, ready = wrapped_sweep(tmp_path, ["sweep", str(p), "-o", str(out), "-w", "2"],
                                after=1, start_new_session=True)
    try:
        assert proc.stdout.readline().startswith("sweep 'long': 36 scenarios")
        wait_for(ready, proc)
        os.killpg(proc.pid, signal.SIGINT)
    finally:
        stdout, stderr = finish(proc, group=True)
    assert proc.returncode == 130, stderr
    assert stderr == (f"drainage: interrupted: kept 1 of 36 cases in {out}; resume with: "
                      f"drainage sweep {p} --output {out} --resume --workers 2\n")
    assert len(list((out / "cases").glob("case-*.npz"))) == 1


def test_quiet_sweep_names_a_failed_case_on_stderr(tmp_path, capsys):
    p = tmp_path / "f.toml"
    p.write_text(textwrap.dedent("""\
        name = "f"
        [fixed]
        "numerics.radial_nodes" = 40
        "protocol.end_time" = "40 s"
        [[cases]]
        name = "ok"
        [[cases]]
        name = "short"
        "numerics.max_steps" = 3
        """))
    assert cli.main(["sweep", str(p), "-o", str(tmp_path / "o"), "-q", "-w", "1"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1 and lines[0].startswith(
        "drainage: warning: case 1 (short): failed: numerics.max_steps"), captured.err


# ---------------------------------------------------------------------------- scaling
def test_sweep_csv_has_the_error_estimate_columns(tmp_path):
    """``sweep.csv`` gains ``error_estimate.{central_gap,minimum_gap,profile,force}`` (SI;
    force relative to max |F|): the run's own estimate, NaN for a failed case."""
    from drainage_model.scenario.toml_io import scenario_from_flat
    from drainage_model.science.figures import OBSERVABLE_DEPTH
    from drainage_model.science.sweep import SUMMARY_UNITS, SweepResult, SweepSpec
    from drainage_model.solver.simulation import simulate

    ok = scenario_from_flat({**SMALL, "name": "ok"})
    bad = scenario_from_flat({**SMALL, "name": "bad", "numerics.max_steps": 3})
    spec = SweepSpec("est", Scenario.default(), [ok, bad], [{}, {}], [])
    outs = [run_case(ok), run_case(bad)]
    est = simulate(ok, track_shape=True, min_dimple_depth=OBSERVABLE_DEPTH).error_estimate
    columns = [f"error_estimate.{k}" for k in ("central_gap", "minimum_gap", "profile", "force")]
    assert list(SUMMARY_COLUMNS[-4:]) == columns
    assert [SUMMARY_UNITS[c] for c in columns] == ["m", "m", "m", ""]
    table = write_table(SweepResult(spec, outs, workers=1, compute_time=1.0, total_time=1.0),
                        tmp_path / "sweep.csv")
    lines = table.read_text().splitlines()
    assert "error_estimate.central_gap [m]" in lines[1]
    assert "error_estimate.force" not in lines[1]  # dimensionless: no unit
    rows = list(csv.DictReader(line for line in lines if not line.startswith("#")))
    for col, want in zip(columns, (est.central_gap, est.minimum_gap, est.profile, est.force),
                         strict=True):
        assert float(rows[0][col]) == want
        assert math.isnan(float(rows[1][col]))
    assert 0 < est.central_gap < 1e-6 and 0 <= est.force < 1  # plausible SI / relative values


def _plain(value) -> bool:
    """Only builtins and numpy arrays of numbers (what pickles small and fast)."""
    if isinstance(value, dict):
        return all(isinstance(k, str) and _plain(v) for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return all(_plain(v) for v in value)
    if isinstance(value, np.ndarray):
        return value.dtype.kind in "fiu"
    return value is None or isinstance(value, (bool, int, float, str))


def test_task_result_is_small_and_plain():
    """A task sends back plain numbers and arrays (no Result, scenario or statistics): a
    Fig. 4b-sized case pickles to well under 100 kB."""
    import pickle

    spec = load_sweep(ROOT / "examples" / "sweep_thickness.toml")
    out = run_case(spec.scenarios[4])
    assert out["summary"]["status"] == "ok" and _plain(out)
    assert len(pickle.dumps(out)) < 100_000
    assert 0 < out["task_cpu_time"] and out["summary"]["wall_time"] <= out["task_time"]


def test_submission_order_interleaves_coatings():
    """Cases sharing an elastic matrix do not start together; outputs keep file order."""
    from drainage_model.science.sweep import submission_order

    spec = load_sweep(ROOT / "examples" / "sweep_thickness.toml")  # 4 thicknesses x 3 planes
    order = submission_order(spec.scenarios)
    assert order == [0, 3, 6, 9, 1, 4, 7, 10, 2, 5, 8, 11]
    thick = [spec.scenarios[i].coating.thickness for i in order]
    assert len(set(thick[:4])) == 4
    hs = sweep_from_dict({"cases": [{"coating.model": "half_space"}, {}],
                          "grid": {"fluid.shifted_plane": ["0 nm", "35 nm"]}})
    assert submission_order(hs.scenarios) == [0, 2, 1, 3]
    assert submission_order([]) == []


def _page_faults_of_large_temporaries() -> int:
    """Minor page faults of this thread while it allocates, fills and frees 200 arrays of
    300 kB (a 200-node Jacobian): ~15 000 when every one is a fresh mmap, ~0 otherwise."""
    import resource

    before = resource.getrusage(resource.RUSAGE_THREAD).ru_minflt
    for _ in range(200):
        np.ones(300_000 // 8).sum()
    return resource.getrusage(resource.RUSAGE_THREAD).ru_minflt - before


def _worker_state() -> dict:
    import os

    import dask
    from threadpoolctl import threadpool_info

    return {"blas": [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"],
            "trim_env": os.environ.get("MALLOC_TRIM_THRESHOLD_"),
            "profile": dask.config.get("distributed.worker.profile.enabled"),
            "tick": dask.config.get("distributed.admin.tick.interval"),
            "faults": _page_faults_of_large_temporaries()}


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc malloc (Linux)")
def test_a_worker_runs_like_an_ordinary_process(monkeypatch):
    """Inside a task on a local-cluster worker: BLAS on one thread, no
    ``MALLOC_TRIM_THRESHOLD_`` from the nanny, no statistical profiler, and large numpy
    temporaries reuse heap memory instead of faulting in fresh pages each time (before: ~16x
    the page faults of an ordinary process and a case 1.5x slower in a worker)."""
    import os

    from drainage_model.science.sweep import PinBlasPlugin, _tune_malloc

    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    with dask_client(workers=1) as client:
        client.register_plugin(PinBlasPlugin(), name=PinBlasPlugin.name)
        state = client.submit(_worker_state, pure=False).result()
    assert state["blas"] and all(t == 1 for t in state["blas"]), state
    assert state["trim_env"] is None and "MALLOC_TRIM_THRESHOLD_" not in os.environ
    assert state["profile"] is False and state["tick"] == "1s"
    assert state["faults"] < 2_000, state
    # a worker started elsewhere (--scheduler) with the nanny's variable is fixed at run time
    assert _tune_malloc() is True


def test_local_cluster_does_not_fight_over_the_dashboard_port(tmp_path):
    """Another Dask cluster (a notebook's) holding :8787 must not put a warning on stderr."""
    import socket
    import subprocess
    import sys

    holder = socket.socket()
    holder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        holder.bind(("0.0.0.0", 8787))
    except OSError:
        pytest.skip("port 8787 is taken by something else already")
    holder.listen()
    try:
        proc = subprocess.run(
            [sys.executable, "-W", "always", "-c",
             "from drainage_model.science.sweep import dask_client\n"
             "with dask_client(workers=1) as c:\n"
             "    print('workers', len(c.scheduler_info()['workers']))\n"],
            capture_output=True, text=True, timeout=120, cwd=tmp_path)
    finally:
        holder.close()
    assert proc.returncode == 0, proc.stderr
    assert "workers 1" in proc.stdout
    assert "8787" not in proc.stderr and "already in use" not in proc.stderr, proc.stderr
