"""The drainage FMU under long load, shortened (the full 1e5 steps and 1000 cycles are in
``benchmarks/bench_faults.py --only fmu``): ``benchmarks/fmu_load_probe.py`` in a subprocess
(it leaves through ``os._exit``) with its own ``TMPDIR``.

What must hold at any length: no file descriptor and no temporary file or directory left
behind, resident memory flat (within 10 %) over a long run of one instance after warm-up.
Repeated instantiate/free cycles grow the resident memory by tens of kB per cycle: the
FMU script's module is executed again by each ``fmi2Instantiate`` (pythonfmu) and the new
class objects are kept; that test is an expected failure until the leak is gone.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
PROBE = ROOT / "benchmarks" / "fmu_load_probe.py"


def probe(fmu: Path, tmp_path: Path, *args: str) -> dict:
    tmp = tmp_path / "tmpdir"
    tmp.mkdir()
    env = dict(os.environ, TMPDIR=str(tmp),
               PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, str(PROBE), str(fmu), *args], env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    data = json.loads(proc.stdout.strip().splitlines()[-1])
    assert data["tmp_left"] == [] and list(tmp.iterdir()) == []
    return data


def test_a_long_run_and_repeated_instances_leave_nothing_behind(fmus, tmp_path):
    data = probe(fmus["SoftContactDrainage"], tmp_path, "--steps", "3000", "--cycles", "30",
                 "--samples", "10")
    run, cycles = data["steps"], data["cycles"]
    assert run["fds_after"] == run["fds_before"]
    assert cycles["fds_after"] == cycles["fds_before"]
    assert run["flat"], run
    assert 0 < run["final_central_gap"] < 1.974e-6  # the film drained: the steps did work


@pytest.mark.xfail(strict=True, reason="each fmi2Instantiate executes the FMU's module "
                   "again (pythonfmu) and keeps ~20-80 kB per cycle")
def test_instantiate_and_free_keep_memory_flat(fmus, tmp_path):
    data = probe(fmus["SoftContactDrainage"], tmp_path, "--steps", "0", "--cycles", "40",
                 "--samples", "5")
    per_cycle = data["cycles"]["growth_per_unit_bytes"]
    # flat within 10 % over 1000 cycles of a ~60 MB process: <= 6 kB a cycle
    assert per_cycle <= 6e3, f"{per_cycle / 1e3:.1f} kB per cycle"
