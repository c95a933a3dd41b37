"""Sweeps that keep every finished case and resume: faults injected at known moments.

Each fault is triggered by an event, never by the clock: a subprocess runs ``drainage sweep``
with :meth:`CaseStore.record` wrapped so that, after the K-th case is on disk, it signals
"ready" (a file) and then waits (or kills the scheduler); the test sends its signal then. The
reference is one uninterrupted sweep on a module-wide two-worker cluster, which the resumes
also use (``--scheduler``), so the module starts few clusters. Results are compared bit for
bit (same machine, same code: the cases are deterministic), the ``wall_time`` column and the
timing header excepted. Random moments (20 trials per signal) are in
``benchmarks/bench_faults.py``.
"""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from drainage_model import cli
from drainage_model.science import sweep_store
from drainage_model.science.sweep import dask_client, load_sweep, run_case, run_sweep
from drainage_model.science.sweep_store import CaseStore, decode_case, encode_case, manifest_of

sys.path.insert(0, str(Path(__file__).parent))
from sweep_faults import (  # noqa: E402
    assert_same_results,
    env,
    finish,
    wait_for,
    wrapped_sweep,
)

N_CASES = 6

SWEEP = textwrap.dedent("""\
    name = "resume"
    [fixed]
    "numerics.radial_nodes" = 40
    "protocol.end_time" = "40 s"
    "protocol.output_interval" = "1 s"
    "protocol.profile_times" = ["20 s", "40 s"]
    [grid]
    coating.thickness = ["30 um", "54 um", "147 um"]
    "fluid.shifted_plane" = ["0 nm", "35 nm"]
    """)

@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("sweep") / "resume.toml"
    p.write_text(SWEEP)
    return p


@pytest.fixture(scope="module")
def cluster():
    with dask_client(workers=2) as client:
        yield client


@pytest.fixture(scope="module")
def reference(sweep_file, cluster, tmp_path_factory) -> Path:
    """The uninterrupted sweep's directory."""
    out = tmp_path_factory.mktemp("reference") / "out"
    assert cli.main(["sweep", str(sweep_file), "-o", str(out), "-q",
                     "--scheduler", cluster.scheduler.address]) == 0
    return out


def _resume(sweep_file: Path, out: Path, cluster) -> int:
    return cli.main(["sweep", str(sweep_file), "-o", str(out), "--resume", "-q",
                     "--scheduler", cluster.scheduler.address])


# ------------------------------------------------------------------------- case files
def test_a_case_file_gives_back_the_task_output_bit_for_bit(tmp_path, sweep_file):
    spec = load_sweep(sweep_file)
    store = CaseStore(tmp_path / "cases", manifest_of(spec))
    out = run_case(spec.scenarios[0])
    store.record(0, out)
    with pytest.raises(RuntimeError, match="case 0 was recorded twice"):
        store.record(0, out)
    with pytest.raises(sweep_store.SweepInUse, match="in use by another sweep"):
        CaseStore(tmp_path / "cases", manifest_of(spec)).lock()  # store holds the lock
    store.unlock()
    back = CaseStore(tmp_path / "cases", manifest_of(spec)).load()
    assert list(back) == [0]
    assert sweep_store.outputs_equal([back[0]], [out])
    # every summary value, wall_time too: floats round-trip exactly (repr; NaN as NaN)
    assert repr(back[0]["summary"]) == repr(out["summary"])
    for key, value in out["series"].items():
        assert back[0]["series"][key].dtype == value.dtype
        np.testing.assert_array_equal(back[0]["series"][key], value)
    assert back[0]["profiles"]["shape_class"] == out["profiles"]["shape_class"]
    failed = {"summary": {**out["summary"], "status": "failed: x"}, "series": None,
              "profiles": None, "notes": []}
    index, sha, back_failed = decode_case(encode_case(3, "s", failed))
    assert (index, sha) == (3, "s") and repr(sorted(back_failed.items())) == repr(
        sorted(failed.items()))


def test_an_unreadable_or_foreign_case_file_runs_again(tmp_path, sweep_file):
    import warnings

    spec = load_sweep(sweep_file)
    store = CaseStore(tmp_path / "cases", manifest_of(spec))
    with store.locked():
        store.record(1, run_case(spec.scenarios[1]))
    (tmp_path / "cases" / "case-000002.npz").write_bytes(b"PK\x03\x04 truncated")
    stale = tmp_path / "cases" / f".case-000003.npz.{2**22 + 7}.tmp"  # a killed writer's
    stale.write_bytes(b"half")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        found = CaseStore(tmp_path / "cases", manifest_of(spec)).load()
    assert list(found) == [1]
    assert any("case-000002.npz: unreadable" in str(w.message) for w in caught)
    assert not (tmp_path / "cases" / "case-000002.npz").exists() and not stale.exists()


# ------------------------------------------------------------------------------ resume
def test_resume_runs_only_the_missing_cases(tmp_path, sweep_file, cluster, reference,
                                            monkeypatch):
    """An interrupt (KeyboardInterrupt) raised right after the 2nd case is on disk: 2 kept,
    the resume runs the other 4 and writes the uninterrupted sweep's results."""
    out = tmp_path / "out"
    record = CaseStore.record

    def interrupting(self, index, output):
        path = record(self, index, output)
        if self.n_kept == 2:
            raise KeyboardInterrupt
        return path

    monkeypatch.setattr(CaseStore, "record", interrupting)
    assert _resume(sweep_file, out, cluster) == 130  # --resume of nothing: a fresh sweep
    assert len(list((out / "cases").glob("case-*.npz"))) == 2
    assert not (out / "sweep.csv").exists()
    monkeypatch.setattr(CaseStore, "record", record)
    submitted = []
    original_submit = type(cluster).submit
    monkeypatch.setattr(type(cluster), "submit", lambda self, fn, *a, **k: (
        submitted.append(a[0].name), original_submit(self, fn, *a, **k))[1])
    assert _resume(sweep_file, out, cluster) == 0
    assert len(submitted) == N_CASES - 2
    assert_same_results(out, reference)
    assert list((out / "cases").glob("case-*.npz")) == []  # complete: the case files go
    assert _resume(sweep_file, out, cluster) == 0  # nothing left to run
    assert len(submitted) == N_CASES - 2


def _partial(tmp_path: Path, text: str) -> tuple[Path, Path]:
    """A sweep file and an output directory holding its case 0 only."""
    p = tmp_path / "resume.toml"
    p.write_text(text)
    spec = load_sweep(p)
    out = tmp_path / "out"
    store = CaseStore(out / "cases", manifest_of(spec))
    with store.locked():
        store.record(0, run_case(spec.scenarios[0]))
    return p, out


@pytest.mark.parametrize("change, reason", [
    (('"147 um"', '"148 um"'),
     "case 4 (resume-004) changed: coating.thickness: 0.000147 -> 0.000148"),
    (('"54 um", ', ""), "the sweep now has 4 cases, the directory's has 6"),
    (('"protocol.end_time" = "40 s"', '"protocol.end_time" = "41 s"'),
     "the base scenario (with [fixed]) changed: protocol.end_time: 40.0 -> 41.0"),
    (('name = "resume"', 'name = "other"'), "it holds sweep 'resume', not 'other'"),
])
def test_a_resume_of_a_changed_sweep_is_refused_with_the_reason(tmp_path, capsys, change,
                                                                reason):
    p, out = _partial(tmp_path, SWEEP)
    p.write_text(SWEEP.replace(*change))
    assert cli.main(["sweep", str(p), "-o", str(out), "--resume", "-q"]) == 2
    err = capsys.readouterr().err
    assert err == (f"drainage: error: cannot resume the sweep in {out}: {reason}; run it into "
                   "another --output (or remove the directory)\n")
    assert len(list((out / "cases").glob("case-*.npz"))) == 1  # nothing touched


def test_a_changed_base_scenario_file_is_refused(tmp_path, capsys):
    (tmp_path / "b.toml").write_text('[fluid]\nviscosity = "0.2 Pa*s"\n')
    p, out = _partial(tmp_path, 'base = "b.toml"\n' + SWEEP)
    (tmp_path / "b.toml").write_text('[fluid]\nviscosity = "0.25 Pa*s"\n')
    assert cli.main(["sweep", str(p), "-o", str(out), "--resume", "-q"]) == 2
    assert "the base scenario (with [fixed]) changed: fluid.viscosity: 0.2 -> 0.25" in \
        capsys.readouterr().err


def test_unfinished_cases_are_never_overwritten_without_resume(tmp_path, capsys):
    p, out = _partial(tmp_path, SWEEP)
    assert cli.main(["sweep", str(p), "-o", str(out), "-q"]) == 2
    err = capsys.readouterr().err
    assert f"{out} holds an unfinished sweep (1 of 6 cases kept): finish it with " \
           f"'drainage sweep {p} --output {out} --resume'" in err
    assert len(list((out / "cases").glob("case-*.npz"))) == 1


# ------------------------------------------------------------------- faults: the disk
def _failing_after(n_ok: int):
    """An ``np.savez`` replacement that writes half a file and fails with ENOSPC from the
    (n_ok + 1)-th call on."""
    calls = []
    real = np.savez

    def savez(fh, **arrays):
        calls.append(1)
        if len(calls) > n_ok:
            fh.write(b"PK\x03\x04" + b"\0" * 100)
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fh, **arrays)

    return savez


def test_a_full_disk_names_the_file_and_keeps_the_finished_cases(tmp_path, sweep_file,
                                                                 cluster, reference, capsys,
                                                                 monkeypatch):
    out = tmp_path / "out"
    monkeypatch.setattr(sweep_store.np, "savez", _failing_after(3))
    assert _resume(sweep_file, out, cluster) == 2
    err = capsys.readouterr().err
    kept = sorted((out / "cases").glob("case-*.npz"))
    assert len(kept) == 3
    assert err.startswith("drainage: error: No space left on device: " + str(out / "cases"))
    assert "kept 3 of 6 cases" in err and err.count("\n") == 1
    assert [f.name for f in (out / "cases").iterdir() if f.name.endswith(".tmp")] == []
    monkeypatch.undo()
    assert _resume(sweep_file, out, cluster) == 0
    assert_same_results(out, reference)


def test_a_failing_final_write_leaves_no_sweep_csv_and_resumes(tmp_path, sweep_file, cluster,
                                                               reference, capsys,
                                                               monkeypatch):
    import drainage_model.science.sweep as sweep_module

    out = tmp_path / "out"
    real = sweep_module.atomic_open

    def read_only(path, *args, **kwargs):
        if Path(path).name == "sweep.csv":
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(path))
        return real(path, *args, **kwargs)

    monkeypatch.setattr(sweep_module, "atomic_open", read_only)
    assert _resume(sweep_file, out, cluster) == 2
    err = capsys.readouterr().err
    assert f"Read-only file system: {out / 'sweep.csv'}: kept 6 of 6 cases" in err
    assert not (out / "sweep.csv").exists() and not (out / "sweep.nc").exists()
    monkeypatch.undo()
    assert _resume(sweep_file, out, cluster) == 0  # nothing to run: writes the outputs
    assert_same_results(out, reference)


def test_a_write_interrupted_mid_file_leaves_no_file_under_its_name(tmp_path):
    from drainage_model.scenario.atomic import atomic_open

    target = tmp_path / "sweep.csv"
    target.write_text("old, complete\n")
    with pytest.raises(KeyboardInterrupt), atomic_open(target, "w") as fh:
        fh.write("new, half")
        raise KeyboardInterrupt
    assert target.read_text() == "old, complete\n"
    assert [p.name for p in tmp_path.iterdir()] == ["sweep.csv"]
    with pytest.raises(OSError, match=str(tmp_path / "missing" / "x.csv")):
        with atomic_open(tmp_path / "missing" / "x.csv", "w") as fh:
            fh.write("x")


def test_a_run_killed_while_writing_its_csv_leaves_no_truncated_file(tmp_path):
    """``drainage run -o DIR`` SIGKILLed in the middle of writing timeseries.csv (after a few
    rows reached the disk): no ``timeseries.csv`` exists, only a hidden temporary file."""
    scen = tmp_path / "s.toml"
    scen.write_text('[numerics]\nradial_nodes = 40\n[protocol]\nend_time = "20 s"\n'
                    'output_interval = "1 s"\nprofile_times = []\n')
    code = textwrap.dedent("""\
        import os, signal, sys
        import numpy as np
        from drainage_model import cli
        from drainage_model.scenario import csv_io

        real = np.savetxt

        def savetxt(fh, data, **kwargs):  # three rows reach the disk, then the kill
            real(fh, data[:3], **kwargs)
            fh.flush()
            os.fsync(fh.fileno())
            os.kill(os.getpid(), signal.SIGKILL)

        csv_io.np.savetxt = savetxt
        sys.exit(cli.main(["run", sys.argv[1], "-o", sys.argv[2], "-q"]))
        """)
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-c", code, str(scen), str(out)], env=env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    names = sorted(p.name for p in out.iterdir())
    assert "timeseries.csv" not in names and "profiles.csv" not in names
    assert len(names) == 1 and names[0].startswith(".timeseries.csv.") and \
        names[0].endswith(".tmp")


# ----------------------------------------------------------------- faults: processes
@pytest.mark.parametrize("sig, status, word", [(signal.SIGTERM, 143, "terminated")])
def test_sigterm_keeps_the_finished_cases_and_resume_completes(tmp_path, sweep_file, cluster,
                                                                reference, sig, status, word):
    out = tmp_path / "out"
    argv = ["sweep", str(sweep_file), "-o", str(out), "--scheduler",
            cluster.scheduler.address]
    proc, ready = wrapped_sweep(tmp_path, argv, after=2)
    try:
        wait_for(ready, proc)
        os.kill(proc.pid, sig)
    finally:
        stdout, stderr = finish(proc)
    assert proc.returncode == status, stderr
    assert stderr == (f"drainage: {word}: kept 2 of 6 cases in {out}; resume with: drainage "
                      f"sweep {sweep_file} --output {out} --resume --scheduler "
                      f"{cluster.scheduler.address}\n")
    assert len(list((out / "cases").glob("case-*.npz"))) == 2
    assert _resume(sweep_file, out, cluster) == 0
    assert_same_results(out, reference)


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_lost_scheduler_is_a_clear_error_and_resume_works(tmp_path, sweep_file, cluster,
                                                            reference):
    """A ``dask scheduler`` and a worker started here; the scheduler is SIGKILLed after the
    2nd case is on disk: exit 1, one line naming the scheduler, the 2 cases kept; the resume
    (on the module's cluster) writes the uninterrupted result."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env())
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler",
                                  "--host", "127.0.0.1", "--port", str(port),
                                  "--dashboard-address", ":0"], **quiet)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", address,
                               "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                               "--death-timeout", "30"], **quiet)
    out = tmp_path / "out"
    try:
        proc, ready = wrapped_sweep(tmp_path, ["sweep", str(sweep_file), "-o", str(out),
                                                "--scheduler", address],
                                     after=2, action=f"kill:{scheduler.pid}")
        stdout, stderr = finish(proc)
    finally:
        for p in (scheduler, worker):
            if p.poll() is None:
                p.kill()
            p.wait()
    assert proc.returncode == 1, stderr
    assert stderr == (f"drainage: error: lost the connection to the Dask scheduler at "
                      f"{address}: kept 2 of 6 cases in {out}; resume with: drainage sweep "
                      f"{sweep_file} --output {out} --resume --scheduler {address}\n")
    assert _resume(sweep_file, out, cluster) == 0
    assert_same_results(out, reference)


def test_a_worker_killed_mid_case_every_case_finishes_and_is_recorded_once(tmp_path,
                                                                           sweep_file,
                                                                           cluster,
                                                                           reference):
    """SIGKILL the worker process running a case (seen in the scheduler's ``processing``):
    Dask runs the lost task again on the restarted worker; every case is recorded once
    (:meth:`CaseStore.record` refuses a second record) and the results are the reference's."""
    spec = load_sweep(sweep_file)
    store = CaseStore(tmp_path / "out" / "cases", manifest_of(spec))
    recorded: list[int] = []
    record = store.record

    def counting(index, output):
        recorded.append(index)
        return record(index, output)

    store.record = counting
    killed: list[int] = []
    client = cluster  # its nanny restarts the killed worker
    pids = client.run(os.getpid)  # worker address -> process id

    def killer() -> None:
        while not killed:
            busy = [w for w, tasks in client.processing().items() if tasks]
            if busy and busy[0] in pids:
                time.sleep(0.05)  # inside the case (the task has started)
                os.kill(pids[busy[0]], signal.SIGKILL)
                killed.append(pids[busy[0]])
            time.sleep(0.01)

    thread = threading.Thread(target=killer, daemon=True)
    thread.start()
    with store.locked():
        result = run_sweep(spec, client=client, progress=False, store=store)
    thread.join(timeout=5)
    assert killed, "no worker was killed"
    assert sorted(recorded) == list(range(N_CASES))
    assert result.n_failed == 0
    from drainage_model.science.sweep import write_netcdf, write_table

    write_table(result, tmp_path / "out" / "sweep.csv")
    write_netcdf(result, tmp_path / "out" / "sweep.nc")
    assert_same_results(tmp_path / "out", reference)


def test_a_failing_netcdf_write_is_an_os_error_naming_the_file(tmp_path, sweep_file,
                                                              monkeypatch):
    """The netCDF library reports a failed write as ``RuntimeError("NetCDF: HDF error")``:
    it becomes an OSError naming ``sweep.nc`` (a full disk gives ENOSPC, see
    ``benchmarks/bench_faults.py --only disk``), and no ``sweep.nc`` is left."""
    import xarray as xr

    from drainage_model.science.sweep import SweepResult, write_netcdf

    spec = load_sweep(sweep_file)
    spec.scenarios, spec.values = spec.scenarios[:1], spec.values[:1]
    result = SweepResult(spec, [run_case(spec.scenarios[0])], workers=1, compute_time=1.0,
                         total_time=1.0)

    def broken(self, path, **kwargs):
        Path(path).write_bytes(b"\x89HDF\r\n half")
        raise RuntimeError("NetCDF: HDF error")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", broken)
    with pytest.raises(OSError) as info:
        write_netcdf(result, tmp_path / "sweep.nc")
    assert info.value.filename == str(tmp_path / "sweep.nc")
    assert "NetCDF: HDF error" in str(info.value) or info.value.errno == errno.ENOSPC
    assert list(tmp_path.iterdir()) == []


def test_a_closed_stream_to_the_scheduler_is_a_lost_scheduler(tmp_path, sweep_file, cluster,
                                                              capsys, monkeypatch):
    """The scheduler's loss can also reach a gather as CommClosedError ("Stream is closed",
    seen in 1 of 5 benchmark trials): the same one-line error, not an OSError text."""
    import distributed
    from distributed.comm.core import CommClosedError

    def closed(self, timeout=None):
        raise CommClosedError("in <TCP (closed) ConnectionPool.gather>: Stream is closed")

    monkeypatch.setattr(distributed.Future, "result", closed)
    out = tmp_path / "out"
    assert _resume(sweep_file, out, cluster) == 2  # no case kept: a usage-style error
    err = capsys.readouterr().err
    assert err == (f"drainage: error: lost the connection to the Dask scheduler at "
                   f"{cluster.scheduler.address}\n")
    assert not out.exists()
