"""Fault trials of long work: sweeps interrupted, killed, starved of disk; runs killed while
they write; FMUs under long load. Writes the trials table to ``docs/reliability.md``.

Trials (each checks "nothing corrupt, nothing lost": every file under an output's name is
complete, the resumed sweep's ``sweep.csv``/``sweep.nc`` equal the uninterrupted sweep's
results bit for bit, order included, ``wall_time`` and the timing header excepted):

* ``interrupt``: ``drainage sweep`` sent Ctrl-C (SIGINT to its process group) or SIGTERM (to
  the process) at a uniformly random moment between its start and its uninterrupted end, then
  ``--resume``; ``--trials`` in all, half of each signal;
* ``worker``: a worker process SIGKILLed at a random moment while it runs a case (Dask
  reruns the lost task): every case recorded once, results equal;
* ``scheduler``: the ``dask scheduler`` of ``--scheduler`` SIGKILLed at a random moment: a
  one-line error, the finished cases kept, the resume (on another cluster) equal;
* ``disk``: the output on a small tmpfs that fills during the sweep (mounted here if this
  process may mount; otherwise an injected ``ENOSPC`` writer): the error names the file, no
  truncated file is left under an output's name, the resume (with space) equal;
* ``run``: ``drainage run -o DIR`` SIGKILLed at a random moment: any ``timeseries.csv`` /
  ``profiles.csv`` present is complete (all rows);
* ``fmu``: ``benchmarks/fmu_load_probe.py`` in a subprocess: 1e5 communication steps of one
  SoftContactDrainage instance, and 1000 instantiate/free cycles of the FMI 2.0 and of the
  FMI 3.0 FMU: resident memory flat within 10 % after warm-up, no file descriptor or
  temporary directory left.

The sweeps use a small grid (40 radial nodes, 40 s: ~0.3 s a case) and, for speed, one local
Dask cluster started here (a scheduler and two workers as subprocesses on 127.0.0.1) that the
interrupted and resumed sweeps name with ``--scheduler``; ``--local`` lets every sweep start
its own local cluster instead (Ctrl-C then reaches its workers too).

Usage::

    python benchmarks/bench_faults.py [--only interrupt worker scheduler disk run fmu]
        [--trials 20] [--seed 1] [--local] [--no-write]

The machine is shared and the timing of the faults is random by design; the table reports
counts, not speed. Leaves through ``os._exit`` (the FMU section loads pythonfmu FMUs only in
its subprocess, but the cluster's threads make a normal exit slow).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import os
import random
import shlex
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
TABLE = ROOT / "docs" / "reliability.md"
#: The trials of each section, from the run that last ran it (the table is made from these,
#: so that ``--only`` reruns some sections and keeps the others).
STORE = ROOT / "docs" / "reliability_trials.json"
SECTIONS = ("interrupt", "worker", "scheduler", "disk", "run", "fmu")

SWEEP = textwrap.dedent("""\
    name = "faults"
    [fixed]
    "numerics.radial_nodes" = 40
    "protocol.end_time" = "40 s"
    "protocol.output_interval" = "1 s"
    "protocol.profile_times" = ["20 s", "40 s"]
    [grid]
    coating.thickness = ["30 um", "54 um", "90 um", "147 um"]
    "fluid.shifted_plane" = ["0 nm", "20 nm", "35 nm"]
    """)
N_CASES = 12
RUN_SCENARIO = textwrap.dedent("""\
    [numerics]
    radial_nodes = 60
    [protocol]
    end_time = "100 s"
    output_interval = "0.05 s"
    profile_times = ["20 s", "40 s", "60 s", "80 s"]
    """)


@dataclass
class Trials:
    """One row of the table: a fault, how many trials, how many passed, what was lost."""

    fault: str
    how: str
    trials: int = 0
    passed: int = 0
    notes: list[str] = field(default_factory=list)
    lost: list[str] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)

    def add(self, ok: bool, note: str = "", failure: str = "", lost: str = "") -> None:
        """One trial: ``failure`` says why it failed, ``lost`` what was lost or corrupt
        (empty: nothing)."""
        self.trials += 1
        self.passed += bool(ok)
        if note:
            self.notes.append(note)
        if failure and not ok:
            self.failures.append(f"#{self.trials}: {failure}")
        if lost:
            self.lost.append(f"#{self.trials}: {lost}")
        print(f"  {self.fault} #{self.trials}: {'pass' if ok else 'FAIL'} {note} {failure} "
              f"{lost}", flush=True)


def env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH",
                                                                            ""))


def drainage(*args: str) -> list[str]:
    return [sys.executable, "-m", "drainage_model.cli", *args]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def cluster(n_workers: int = 2):
    """A ``dask scheduler`` and ``n_workers`` one-thread workers (subprocesses); yields
    ``(address, scheduler_process)``."""
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env())
    procs = [subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler",
                               "--host", "127.0.0.1", "--port", str(port),
                               "--dashboard-address", ":0"], **quiet)]
    procs.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker",
                                   address, "--nthreads", "1", "--nworkers", str(n_workers),
                                   "--no-dashboard", "--death-timeout", "60"], **quiet))
    try:
        from distributed import Client

        with Client(address, timeout="60s") as c:
            c.wait_for_workers(n_workers, timeout=120)
        yield address, procs[0]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait()


# ------------------------------------------------------------------------ comparisons
def results(directory: Path):
    """(rows of sweep.csv, sweep.nc) without the timing."""
    from drainage_model.science.sweep_store import timeless_results

    return timeless_results(directory)


def same_results(directory: Path, reference) -> bool:
    rows, data = results(directory)
    return rows == reference[0] and data.equals(reference[1])


def cases_intact(directory: Path) -> tuple[bool, int]:
    """Whether every case file in ``directory/cases`` loads and matches the manifest (no
    warning from :meth:`CaseStore.load`), and how many there are."""
    import warnings

    from drainage_model.science.sweep import load_sweep
    from drainage_model.science.sweep_store import CaseStore, manifest_of

    cases = directory / "cases"
    if not cases.is_dir():
        return True, 0
    spec = load_sweep(directory.parent / "faults.toml")
    n_files = len(list(cases.glob("case-*.npz")))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        found = CaseStore(cases, manifest_of(spec)).load()
    return not caught and len(found) == n_files, n_files


def no_partial_outputs(directory: Path) -> bool:
    """No truncated file under an output's name: sweep.csv/sweep.nc either absent or whole
    (both parse; the csv has every row)."""
    if not directory.exists():
        return True
    csv_path, nc_path = directory / "sweep.csv", directory / "sweep.nc"
    try:
        if csv_path.exists():
            rows = [line for line in csv_path.read_text().splitlines()
                    if not line.startswith("#")]
            if len(rows) != N_CASES + 1:
                return False
        if nc_path.exists():
            import xarray as xr

            with xr.open_dataset(nc_path) as ds:
                if ds.sizes["case"] != N_CASES:
                    return False
    except Exception:
        return False
    return True


def lost_text(intact: bool, whole: bool, equal: bool) -> str:
    """What a failed trial lost ("" = nothing)."""
    return ", ".join(t for t, bad in (("a case file unreadable", not intact),
                                      ("a truncated output", not whole),
                                      ("the resume differs", not equal)) if bad)


def resume(sweep: Path, out: Path, extra: list[str]) -> int:
    """``drainage sweep ... --resume`` in this process (no interpreter start-up to pay)."""
    from drainage_model import cli

    return cli.main(["sweep", str(sweep), "-o", str(out), "--resume", "-q", *extra])


# -------------------------------------------------------------------------- sections
def section_interrupt(work: Path, sweep: Path, reference, address: str | None,
                      n_trials: int, rng: random.Random) -> list[Trials]:
    rows = []
    extra = ["--scheduler", address] if address else ["-w", "2"]
    for j, (sig, name) in enumerate(((signal.SIGINT, "Ctrl-C"), (signal.SIGTERM, "SIGTERM"))):
        row = Trials(f"{name} at a random moment of a sweep",
                     "SIGINT to the process group" if sig == signal.SIGINT
                     else "SIGTERM to the process")
        t0 = time.perf_counter()
        subprocess.run(drainage("sweep", str(sweep), "-o", str(work / "timing"), "-q",
                                *extra), env=env(), check=True, capture_output=True)
        span = time.perf_counter() - t0
        shutil.rmtree(work / "timing")
        for k in range(n_trials // 2 + (n_trials % 2 if j == 0 else 0)):
            out = work / f"{name}-{k}"
            proc = subprocess.Popen(drainage("sweep", str(sweep), "-o", str(out), "-q",
                                             *extra), env=env(), stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True,
                                    start_new_session=True)
            delay = rng.uniform(0.0, span)
            started = time.perf_counter()
            while proc.poll() is None and time.perf_counter() - started < delay:
                time.sleep(0.02)
            if proc.poll() is None:
                if sig == signal.SIGINT:
                    os.killpg(proc.pid, sig)
                else:
                    os.kill(proc.pid, sig)
            else:  # it finished first: a load spike made the timing run slow; shorten
                span = min(span, time.perf_counter() - started)
            _, err = proc.communicate(timeout=300)
            intact, kept = cases_intact(out)
            whole = no_partial_outputs(out)
            expect = {signal.SIGINT: 130, signal.SIGTERM: 143}[sig]
            # a signal before the command's handlers are installed (interpreter start-up,
            # imports) or after the sweep is complete (interpreter exit) ends it the default
            # way; then nothing may have been created, or the outputs are complete
            complete = (out / "sweep.csv").is_file() and (out / "sweep.nc").is_file()
            status_ok = (proc.returncode in (0, expect) and (
                proc.returncode == 0 or err.count("\n") == 1)) or (
                kept == 0 and (not out.exists() or complete))
            status = resume(sweep, out, extra)
            equal = status == 0 and same_results(out, reference)
            ok = intact and whole and status_ok and equal
            row.add(ok, f"t = {delay:.1f} s of {span:.1f} s, exit {proc.returncode}, "
                        f"{kept} kept",
                    failure="" if status_ok else f"exit {proc.returncode}, stderr "
                                                 f"{err.strip()[:60]!r}...",
                    lost=lost_text(intact, whole, equal))
        rows.append(row)
    return rows


def section_worker(work: Path, sweep: Path, reference, n_trials: int,
                   rng: random.Random) -> list[Trials]:
    import threading

    from drainage_model.science.sweep import dask_client, load_sweep, run_sweep
    from drainage_model.science.sweep_store import CaseStore, manifest_of

    row = Trials("worker SIGKILLed in the middle of a case",
                 "local cluster of 2; Dask reruns the lost task")
    spec = load_sweep(sweep)
    for k in range(n_trials):
        with dask_client(workers=2) as client:  # fresh: a killed worker's restart is slow
            out = work / f"worker-{k}"
            store = CaseStore(out / "cases", manifest_of(spec))
            recorded: list[int] = []
            record = store.record
            store.record = lambda i, o, record=record, recorded=recorded: (
                recorded.append(i), record(i, o))[1]
            killed: list[int] = []
            wait = rng.uniform(0.0, 2.0)

            def killer(wait=wait, killed=killed) -> None:
                time.sleep(wait)
                pids = client.run(os.getpid)
                while not killed:
                    busy = [w for w, t in client.processing().items() if t and w in pids]
                    if busy:
                        os.kill(pids[busy[0]], signal.SIGKILL)
                        killed.append(pids[busy[0]])
                    time.sleep(0.01)

            thread = threading.Thread(target=killer, daemon=True)
            thread.start()
            with store.locked():
                result = run_sweep(spec, client=client, progress=False, store=store)
            thread.join(timeout=10)
            from drainage_model.science.sweep import write_netcdf, write_table

            write_table(result, out / "sweep.csv")
            write_netcdf(result, out / "sweep.nc")
            once = sorted(recorded) == list(range(N_CASES))
            equal = result.n_failed == 0 and same_results(out, reference)
            ok = bool(killed) and once and equal
            row.add(ok, f"kill after {wait:.1f} s",
                    failure="" if killed else "no worker was killed",
                    lost="" if once and equal else f"recorded {sorted(recorded)}, "
                                                    f"equal={equal}")
    return [row]


def section_scheduler(work: Path, sweep: Path, reference, address: str, n_trials: int,
                      rng: random.Random) -> list[Trials]:
    row = Trials("scheduler lost (--scheduler)", "SIGKILL to the dask scheduler at a "
                 "random moment; resume on another cluster")
    for k in range(n_trials):
        out = work / f"scheduler-{k}"
        with cluster(2) as (doomed, scheduler):
            proc = subprocess.Popen(drainage("sweep", str(sweep), "-o", str(out), "-q",
                                             "--scheduler", doomed), env=env(),
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                    text=True)
            delay = rng.uniform(1.5, 4.5)
            time.sleep(delay)
            scheduler.kill()
            _, err = proc.communicate(timeout=300)
        intact, kept = cases_intact(out)
        clear = proc.returncode == 0 or (
            err.startswith("drainage: error: lost the connection to the Dask scheduler")
            and err.count("\n") == 1) or (kept == 0 and err.count("\n") == 1)
        equal = resume(sweep, out, ["--scheduler", address]) == 0 and same_results(
            out, reference)
        ok = intact and clear and equal and no_partial_outputs(out)
        row.add(ok, f"t = {delay:.1f} s, exit {proc.returncode}, {kept} kept",
                failure="" if clear else f"stderr {err.strip()[:80]!r}...",
                lost=lost_text(intact, no_partial_outputs(out), equal))
    return [row]


def _mount_tmpfs(path: Path, size: str) -> bool:
    path.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                          capture_output=True, text=True)
    return proc.returncode == 0


def section_disk(work: Path, sweep: Path, reference, address: str | None,
                 n_trials: int) -> list[Trials]:
    extra = ["--scheduler", address] if address else ["-w", "2"]
    probe = work / "tmpfs-probe"
    mounted = _mount_tmpfs(probe, "64k")
    if mounted:
        subprocess.run(["umount", str(probe)], check=False)
    how = ("a tmpfs of 40-300 kB that fills during the sweep" if mounted else
           "an injected writer failing with ENOSPC (no permission to mount a tmpfs)")
    row = Trials("output disk full mid-write", how)
    sizes = [40 + 260 * k // max(1, n_trials - 1) for k in range(n_trials)]
    for k, kb in enumerate(sizes):
        mnt = work / f"disk-{k}"
        out = mnt / "out"
        if mounted:
            _mount_tmpfs(mnt, f"{kb}k")
            proc = subprocess.run(drainage("sweep", str(sweep), "-o", str(out), "-q", *extra),
                                  env=env(), capture_output=True, text=True)
        else:
            code = ("import sys, errno, os, numpy as np\n"
                    "from drainage_model import cli\n"
                    "from drainage_model.science import sweep_store\n"
                    f"n = [{k % 11}]\nreal = np.savez\n"
                    "def savez(fh, **a):\n"
                    "    n[0] -= 1\n"
                    "    if n[0] < 0:\n"
                    "        fh.write(b'PK' + bytes(100))\n"
                    "        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))\n"
                    "    return real(fh, **a)\n"
                    "sweep_store.np.savez = savez\n"
                    "if __name__ == '__main__':\n"
                    "    sys.exit(cli.main(sys.argv[1:]))\n")
            script = work / "enospc.py"
            script.write_text(code)
            proc = subprocess.run([sys.executable, str(script), "sweep", str(sweep), "-o",
                                   str(out), "-q", *extra], env=env(), capture_output=True,
                                  text=True)
        err = proc.stderr
        named = proc.returncode == 0 or (
            "No space left on device: " + str(out) in err and err.count("\n") == 1)
        whole = no_partial_outputs(out)
        kept_dir = work / f"disk-{k}-copy"
        if out.exists():
            shutil.copytree(out, kept_dir)
        if mounted:
            subprocess.run(["umount", str(mnt)], check=False)
        intact, kept = cases_intact(kept_dir) if kept_dir.exists() else (True, 0)
        equal = resume(sweep, kept_dir, extra) == 0 and same_results(kept_dir, reference)
        ok = named and whole and intact and equal
        what = "complete" if proc.returncode == 0 else f"{kept} kept"
        row.add(ok, f"{kb} kB: exit {proc.returncode}, {what}" if mounted else
                f"ENOSPC after {k % 11} cases: exit {proc.returncode}, {what}",
                failure="" if named else f"stderr {err.strip()[:80]!r}...",
                lost=lost_text(intact, whole, equal))
    return [row]


def section_run(work: Path, n_trials: int, rng: random.Random) -> list[Trials]:
    from drainage_model.scenario.csv_io import read_profiles, read_timeseries

    scen = work / "run.toml"
    scen.write_text(RUN_SCENARIO)
    row = Trials("drainage run -o killed while it writes", "SIGKILL at a random moment "
                 "of the run's last 40 % (its CSV writing included)")
    ref = work / "run-ref"
    t0 = time.perf_counter()
    subprocess.run(drainage("run", str(scen), "-o", str(ref), "-q"), env=env(), check=True)
    span = time.perf_counter() - t0
    n_rows = len(read_timeseries(ref / "timeseries.csv")["time"])
    n_prof = len(read_profiles(ref / "profiles.csv")["time"])
    for k in range(n_trials):
        out = work / f"run-{k}"
        proc = subprocess.Popen(drainage("run", str(scen), "-o", str(out), "-q"), env=env())
        delay = rng.uniform(0.6 * span, 1.05 * span)
        time.sleep(delay)
        proc.kill()
        proc.wait()
        present = sorted(p.name for p in out.iterdir()) if out.exists() else []
        ok = True
        try:
            if "timeseries.csv" in present:
                ok &= len(read_timeseries(out / "timeseries.csv")["time"]) == n_rows
            if "profiles.csv" in present:
                ok &= len(read_profiles(out / "profiles.csv")["time"]) == n_prof
        except Exception:
            ok = False
        visible = [p for p in present if not p.startswith(".")]
        row.add(ok, f"t = {delay:.1f} s of {span:.1f} s: {', '.join(visible) or 'no file'}",
                lost="" if ok else "a truncated CSV under its name")
    return [row]


def section_fmu(work: Path, steps: int, cycles: int) -> list[Trials]:
    from drainage_model.cosim.fmu_build import build_fmus

    fmu2 = build_fmus(work / "fmu", ["SoftContactDrainage"])[0]
    fmu3 = build_fmus(work / "fmu3", ["SoftContactDrainage"], fmi_version=3)[0]
    tmp = work / "fmu-tmp"
    tmp.mkdir()
    rows = []
    for what, fmu, args in (("steps", fmu2, ["--steps", str(steps), "--cycles", "0"]),
                            ("cycles", fmu2, ["--steps", "0", "--cycles", str(cycles)]),
                            ("cycles", fmu3, ["--steps", "0", "--cycles", str(cycles)])):
        proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "fmu_load_probe.py"),
                               str(fmu), *args], env={**env(), "TMPDIR": str(tmp)},
                              capture_output=True, text=True, timeout=1800)
        lines = proc.stdout.strip().splitlines()
        data = json.loads(lines[-1]) if lines else {"error": proc.stderr[-500:]}
        d = data.get(what, {})
        version, host = ("2.0", "FMU2Slave") if fmu is fmu2 else ("3.0", "FMU3Slave")
        title = (f"FMU run for {steps:,} communication steps" if what == "steps" else
                 f"FMU (FMI {version}) instantiated and freed {cycles:,} times")
        row = Trials(title, f"one process (fmpy {host}), SoftContactDrainage, 40 nodes")
        ok = (proc.returncode == 0 and d.get("flat") is True and
              d.get("fds_after") == d.get("fds_before") and data.get("tmp_left") == [])
        unit = "step" if what == "steps" else "cycle"
        note = (f"RSS {d.get('rss_after_warm_up_mb', float('nan')):.1f} -> "
                f"{d.get('rss_end_mb', float('nan')):.1f} MB "
                f"({100 * d.get('growth', float('nan')):+.1f} %, "
                f"{d.get('slope_bytes', float('nan')) / 1e3:.2f} kB per {unit}), fds "
                f"{d.get('fds_before')} -> {d.get('fds_after')}, temporary entries left "
                f"{len(data.get('tmp_left', [])) if 'tmp_left' in data else '?'}, "
                f"{d.get('wall_time', float('nan')):.0f} s")
        leaks = [t for t, bad in (
            (f"resident memory {100 * d.get('growth', float('nan')):+.1f} % after warm-up "
             f"({d.get('growth_per_unit_bytes', float('nan')) / 1e3:.0f} kB per {unit})",
             d.get("flat") is not True),
            ("file descriptors left", d.get("fds_after") != d.get("fds_before")),
            ("temporary entries left", data.get("tmp_left") != [])) if bad]
        row.add(ok, note, failure="; ".join(leaks) or data.get("error", ""))
        rows.append(row)
    return rows


# ------------------------------------------------------------------------------ table
#: The FMU section of ``docs/reliability.md`` (static: the analysis behind the FMU rows).
FMU_SECTION = """\
## FMUs under long load

`benchmarks/fmu_load_probe.py FMU --steps 0 --cycles 1000` instantiates, initialises, steps
twice, terminates and frees the SoftContactDrainage FMU (40 nodes) 1000 times in one process
(fmpy's `FMU2Slave`/`FMU3Slave`, the binary loaded once) and samples the resident memory; the
growth counts from the sample after the first 100 cycles. Measured on the shared 2-core
machine (pythonfmu 0.7.0, pythonfmu3 0.3.32, fmpy 0.3, Python 3.11):

| FMU | RSS before the fix | per cycle | RSS now | per cycle |
|---|---|---:|---|---:|
| FMI 2.0 (pythonfmu) | 56.2 -> 71.1 MB (+26.6 %) | 17.4 kB | 54.5 -> 56.3 MB (+3.4 %) | 2.2 kB |
| FMI 3.0 (pythonfmu3) | 55.6 -> 57.4 MB (+3.2 %) | 2.1 kB | 55.1 -> 55.1 MB (+0.05 %) | 0.04 kB |

What each instantiation kept (tracemalloc snapshots 100 cycles apart, `gc.get_objects()`
counted by type, `sys.path`, weak references to the instance):

1. **Two class objects and a module namespace (FMI 2.0).** pythonfmu's `findClass`
   (`PySlaveInstance.cpp`, the same in 0.6.5 to 0.7.0) imports the slave script, then
   compiles and executes the script's text a second time (module dictionary as globals, a
   new dictionary as locals) and, for each class that execution defines, takes
   `PySequence_List(cls.__mro__)` and never releases it: every class the second execution
   defines stays alive, and with it its methods' globals, the whole script module. A script
   that defines its slave class therefore keeps one class per instantiation (two with the
   script re-imported at each instantiation, which the FMUs need: a cached script would keep
   a `drainage_model` copy whose folder fmpy deleted). Measured: 2 `ABCMeta` objects, 1
   `ModuleSpec` and 1 `SourceFileLoader` per cycle, 16 kB a cycle by tracemalloc, 5 kB of it
   in `fmi2Instantiate` itself. Fixed: the slave scripts in `fmu_src/` define nothing; they
   import their class from `drainage_model.cosim.fmi2_slaves` (defined once per process), so
   the second execution defines no new class.
2. **A reference taken from the script module's dictionary (FMI 2.0).** The same function
   ends with `Py_DECREF(pGlobals)` on the dictionary of `PyModule_GetDict`, a borrowed
   reference: one reference too few per instantiation. A script that defines functions hides
   it (their globals hold references that are never released); a script that only imports
   crashes at the second `fmi2Instantiate` (segmentation fault, reproduction below). Fixed:
   the script ends with `balance_script_globals(globals(), locals())`
   (`drainage_model.cosim.fmu_process`), which gives the dictionary one reference in the
   second execution only (`locals()` is not `globals()` there).
3. **A `sys.path` entry (both versions).** The `PySlaveInstance` constructor inserts the
   resources folder at `sys.path[0]` at every instantiation. Fixed:
   `drop_repeated_resources_path` removes the repeats at instantiation.
4. **The freed instance itself, until a full garbage collection (both versions).** The
   getters and setters of the FMU variables were closures over the instance, which put it in
   reference cycles: at `fmi2FreeInstance` pythonfmu drops its one reference, but the instance,
   its solver and its matrices lived on until the cyclic garbage collector ran (a weak
   reference to the instance was still alive after `fmi2FreeInstance`, dead after
   `gc.collect()`). Over the first 200 cycles this garbage made up most of the growth (FMI 3.0:
   8 kB a cycle). Fixed: the closures hold a weak proxy of the instance; the instance and its
   solver are now freed inside `fmi2FreeInstance`/`fmi3FreeInstance` (checked by weak
   reference for all seven FMUs).

What pythonfmu 0.7.0 still keeps per `fmi2Instantiate` (all in `findClass` and the
constructor, not reachable from Python; the slave class's reference count grows by one per
cycle): the list of the class's `__mro__` (9 entries, 136 bytes), `PyObject_Repr` of each
entry and its `PyUnicode_AsUTF8String` bytes (868 + 724 bytes), the UTF-8 bytes of the class
name (52 bytes) and the resources string given to `PyList_Insert`, which does not steal it
(75 bytes): 1.86 kB by `sys.getsizeof`; tracemalloc attributes 2.0 kB a cycle (24 blocks) to
the `fmi2Instantiate` call. pythonfmu3 keeps only the resources string. The fixes upstream
are `Py_DECREF` of the list, the two intermediates and the string, and no `Py_DECREF` of
`pGlobals`.

Minimal reproduction with pythonfmu 0.7.0 and fmpy (a slave script `Minimal.py`, built with
`python -m pythonfmu build -f Minimal.py`):

<!-- not-run: needs a built FMU; the measured output is given below -->
```python
from pythonfmu import Fmi2Slave


class Minimal(Fmi2Slave):
    def do_step(self, current_time, step_size):
        return True
```

and the host:

<!-- not-run: needs a built FMU; the measured output is given below -->
```python
import gc
import os
import sys

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

unzipdir = str(extract("Minimal.fmu"))
md = read_model_description(unzipdir, validate=False)
slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier="Minimal")
for n in range(1, 4):
    slave.instantiate()
    slave.freeInstance()
    gc.collect()
    classes = [o for o in gc.get_objects() if isinstance(o, type) and o.__name__ == "Minimal"]
    resources = sum(p.startswith(unzipdir) for p in sys.path)
    print(f"after {n} cycles: {len(classes)} classes named Minimal, "
          f"{resources} sys.path entries of the FMU")
sys.stdout.flush()
os._exit(0)
```

prints

```text
after 1 cycles: 2 classes named Minimal, 1 sys.path entries of the FMU
after 2 cycles: 3 classes named Minimal, 2 sys.path entries of the FMU
after 3 cycles: 4 classes named Minimal, 3 sys.path entries of the FMU
```

With the class moved to a module `minimal_impl.py` (built in with
`python -m pythonfmu build -f Minimal.py minimal_impl.py`) and `Minimal.py` reduced to
`from minimal_impl import Minimal`, the host prints the first line and dies with a
segmentation fault (exit code 139) in the second `instantiate()`: the script module's
dictionary was freed under the live module.
"""


def table(rows: list[Trials], commands: list[str]) -> str:
    lines = [
        "# Reliability: fault trials",
        "",
        "Long work is tested against the faults it meets: a sweep interrupted (Ctrl-C, "
        "SIGTERM), a Dask worker or the scheduler killed, the output disk full, a run killed "
        "while it writes, an FMU under long load. Each trial checks that nothing is corrupt "
        "and nothing finished is lost: every file under an output's name is complete, and "
        "the resumed sweep's `sweep.csv`/`sweep.nc` equal the uninterrupted sweep's results "
        "bit for bit, order included (the `wall_time` column and the timing header "
        "excepted). How it works: [sweeps that resume](#sweeps-that-resume).",
        "",
        "| fault | how | trials | passed | lost | failed trials |",
        "|---|---|---:|---:|---|---|",
    ]
    for r in rows:
        lost = "; ".join(r.lost) or "nothing"
        failed = "; ".join(r.failures) or "none"
        lines.append(f"| {r.fault} | {r.how} | {r.trials} | {r.passed} | {lost} | "
                     f"{failed} |")
    lines += ["", "Per trial:", ""]
    for r in rows:
        lines.append(f"- {r.fault}: " + "; ".join(r.notes))
    lines += [
        "",
        "Rerun (the whole script, or some sections with `--only`: the table keeps the other "
        "sections' last trials, stored in `docs/reliability_trials.json`; `--trials` sets "
        "the counts). The trials above came from:",
        "",
        "<!-- not-run: the trials take minutes; tests/science/test_sweep_resume.py runs "
        "short ones -->",
        "```sh",
        *commands,
        "```",
        "",
        "The machine was a shared 2-core one (other jobs running); the timing of the "
        "faults is random by design, so the table reports counts, not speed.",
        "",
        "What the FMU rows measure, what an instantiation used to keep and what pythonfmu "
        "still keeps: [FMUs under long load](#fmus-under-long-load).",
        "",
        "The fast versions of these faults run in the test suite "
        "(`tests/science/test_sweep_resume.py`, `tests/cosim/fmu/test_fmu_long_load.py`).",
        "",
        "## Sweeps that resume",
        "",
        "`drainage sweep SWEEP.toml --output DIR` writes each case to `DIR/cases/` as it "
        "finishes (one `case-NNNNNN.npz` per case, with `DIR/cases/manifest.json` naming the "
        "sweep's scenarios by their SHA-256). An interrupted sweep (Ctrl-C, SIGTERM, a lost "
        "scheduler, a full disk) keeps that directory, says how many cases it kept and "
        "prints the command that finishes it:",
        "",
        "```text",
        "drainage: interrupted: kept 7 of 12 cases in out; resume with: drainage sweep "
        "sweep.toml --output out --resume",
        "```",
        "",
        "This is the one deliberate exception to \"a failed or interrupted command removes "
        "what it created\": the finished cases of a sweep are kept. `--resume` runs only the "
        "missing cases and writes `sweep.csv`/`sweep.nc` as an uninterrupted sweep would. A "
        "resume is refused, with the reason, when the sweep file or its base scenario "
        "changed (the case count, a `[fixed]`/base value, a case's value, the sweep's name "
        "or the package version): results of different scenarios are never mixed. A sweep "
        "without `--resume` into a directory holding unfinished cases is refused as well "
        "(they would be lost), and two sweeps cannot write into one directory at the same "
        "time (a lock). When the sweep is complete the case files are deleted; the "
        "manifest stays (a repeated `--resume` has nothing to run).",
        "",
        "Every output file (`sweep.csv`, `sweep.nc`, each case file, `drainage run`'s "
        "`timeseries.csv` and `profiles.csv`) is written to a hidden temporary file in its "
        "own directory (`.NAME.PID.tmp`), synced to the disk and renamed over its name "
        "(`os.replace`, atomic): a file under an output's name is always complete. A write "
        "that fails (a full or read-only disk) removes its temporary file and names the "
        "output's path in its error; a process killed outright leaves at most the hidden "
        "temporary file, which the next resume removes.",
        "",
        "A Dask worker that dies in the middle of a case costs only that case's time: Dask "
        "reruns its task on another worker, and the sweep records each case once (a second "
        "record of a case is refused). A case whose workers keep dying (Dask's "
        "`allowed-failures`) is a failed case (its status says so). A lost scheduler ends "
        "the sweep with one line (exit 1) and the finished cases kept.",
        "",
        *FMU_SECTION.splitlines(),
        "",
    ]
    return "\n".join(lines)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=SECTIONS, default=list(SECTIONS))
    ap.add_argument("--trials", type=int, default=20, help="interrupt trials (half Ctrl-C, "
                    "half SIGTERM); half of it for the run kills, a quarter (at least 3) "
                    "for the others")
    ap.add_argument("--fmu-steps", type=int, default=100_000)
    ap.add_argument("--fmu-cycles", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--local", action="store_true",
                    help="every sweep starts its own local cluster (slower)")
    ap.add_argument("--no-write", action="store_true", help=f"do not write {TABLE}")
    ap.add_argument("--table-only", action="store_true",
                    help=f"rewrite {TABLE} from the stored trials, run nothing")
    args = ap.parse_args(argv)
    if args.table_only:
        rewrite_table()
        return
    rng = random.Random(args.seed)
    few = max(3, args.trials // 4)
    command = "python benchmarks/bench_faults.py " + " ".join(
        shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:]))
    command = command.strip()
    rows: list[Trials] = []
    with tempfile.TemporaryDirectory(prefix="bench_faults_") as tmp, \
            contextlib.ExitStack() as stack:
        work = Path(tmp)
        sweep = work / "faults.toml"
        sweep.write_text(SWEEP)
        needs_sweep = set(args.only) & {"interrupt", "worker", "scheduler", "disk"}
        address = None
        if needs_sweep:
            address, _ = stack.enter_context(cluster(2))
            subprocess.run(drainage("sweep", str(sweep), "-o", str(work / "ref"), "-q",
                                    "--scheduler", address), env=env(), check=True)
            reference = results(work / "ref")
        local = None if args.local else address
        t0 = time.perf_counter()
        runs = {
            "interrupt": lambda: section_interrupt(work, sweep, reference, local, args.trials,
                                                   rng),
            "worker": lambda: section_worker(work, sweep, reference, few, rng),
            "scheduler": lambda: section_scheduler(work, sweep, reference, address, few, rng),
            "disk": lambda: section_disk(work, sweep, reference, local, few),
            "run": lambda: section_run(work, max(3, args.trials // 2), rng),
            "fmu": lambda: section_fmu(work, args.fmu_steps, args.fmu_cycles),
        }
        for name in SECTIONS:
            if name in args.only:
                section_rows = runs[name]()
                rows += section_rows
                if not args.no_write:  # after each section: a later crash keeps it
                    store(name, section_rows, command)
        print(f"all sections: {time.perf_counter() - t0:.0f} s")
    if args.no_write:
        print(table(rows, [command]))


def store(section: str, rows: list[Trials], command: str) -> None:
    """Keep ``rows`` as the section's last trials and rewrite the table from all sections."""
    stored = json.loads(STORE.read_text()) if STORE.is_file() else {"sections": {}}
    stored["sections"][section] = {"command": command,
                                   "rows": [dataclasses.asdict(r) for r in rows]}
    STORE.write_text(json.dumps(stored, indent=1) + "\n")
    rewrite_table(stored)


def rewrite_table(stored: dict | None = None) -> None:
    """``docs/reliability.md`` from the stored trials (``--table-only``: without running)."""
    stored = stored if stored is not None else json.loads(STORE.read_text())
    ordered = [stored["sections"][n] for n in SECTIONS if n in stored["sections"]]
    text = table([Trials(**r) for sec in ordered for r in sec["rows"]],
                 list(dict.fromkeys(sec["command"] for sec in ordered)))
    TABLE.write_text(text)
    print(text)
    print(f"wrote {TABLE} and {STORE}", flush=True)


def _exit_on_sigterm(signum, frame):
    raise SystemExit(128 + signum)  # the clusters and temporary files are cleaned up


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, _exit_on_sigterm)
    main()
    sys.stdout.flush()
    os._exit(0)
