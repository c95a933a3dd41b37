"""The drainage FMU under long load, shortened (the full 1e5 steps and 1000 cycles are in
``benchmarks/bench_faults.py --only fmu``): ``benchmarks/fmu_load_probe.py`` in a subprocess
(it leaves through ``os._exit``) with its own ``TMPDIR``.

What must hold at any length: no file descriptor and no temporary file or directory left
behind, resident memory flat (within 10 %) over a long run of one instance after warm-up, and
over repeated instantiate/free cycles of the FMI 2.0 and the FMI 3.0 FMU. The cycles used to
grow by 17-24 kB each (pythonfmu 0.7.0 executes the slave script again at every
``fmi2Instantiate`` and keeps every class that execution defines); ``docs/reliability.md``
gives the analysis and what pythonfmu still keeps (about 2 kB a cycle).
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


@pytest.fixture(scope="module")
def drainage_fmu3(tmp_path_factory) -> Path:
    """The FMI 3.0 SoftContactDrainage FMU (pythonfmu3)."""
    pytest.importorskip("pythonfmu3")
    from drainage_model.cosim.fmu_build import build_fmus

    return build_fmus(tmp_path_factory.mktemp("fmu3"), ["SoftContactDrainage"],
                      fmi_version=3)[0]


#: cycles of the test (the first 10 % are the warm-up) and memory samples along them
CYCLES, SAMPLES = 200, 20
#: the target: resident memory within 10 % after the warm-up over 1000 cycles
TARGET_CYCLES, FLAT = 1000, 0.10


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_instantiate_and_free_keep_memory_flat(fmus, drainage_fmu3, tmp_path, fmi_version):
    fmu = fmus["SoftContactDrainage"] if fmi_version == 2 else drainage_fmu3
    data = probe(fmu, tmp_path, "--steps", "0", "--cycles", str(CYCLES),
                 "--samples", str(SAMPLES))
    cycles = data["cycles"]
    assert cycles["fds_after"] == cycles["fds_before"]
    # the least-squares growth per cycle after the warm-up, extrapolated over the 900 cycles
    # after a 1000-cycle warm-up, must stay within 10 % of the memory after the warm-up
    # (~55 MB: ~6 kB a cycle; measured 4 kB with FMI 2.0, 2 kB with FMI 3.0, 17-24 kB
    # before pythonfmu's per-instantiation classes were gone)
    budget = FLAT * cycles["rss_after_warm_up_mb"] * 2**20 / (0.9 * TARGET_CYCLES)
    assert cycles["slope_bytes"] <= budget, (
        f"{cycles['slope_bytes'] / 1e3:.1f} kB per cycle > {budget / 1e3:.1f} kB", cycles)
