"""Fixtures of the SSP tests: FMUs built once per session from ``fmu_src/``, the two ``.ssp``
archives packed from the reviewed ``ssp/`` trees, a probe archive with one extra parameter set,
and a cache of engine runs.

Every engine run happens in a child process (:func:`drainage_model.cosim.ssp_run.run_system`), so a
pythonfmu crash at exit or in an FMU cannot take pytest down; up to two runs go in parallel.
"""

from __future__ import annotations

import dataclasses
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from ssp_helpers import PROBE_CHANGES, STEPS, SYSTEMS  # noqa: E402,F401


def pytest_collection_modifyitems(config, items):
    here = Path(__file__).parent
    for item in items:
        if here in Path(str(item.fspath)).parents:
            item.add_marker(pytest.mark.ssp)


def pytest_configure(config):
    config.addinivalue_line("markers", "ssp: packs SSP archives and runs co-simulation engines")


@pytest.fixture(scope="session")
def ssp_fmu_dir(tmp_path_factory) -> Path:
    """The FMUs, built from ``fmu_src/``; ``DRAINAGE_SSP_FMU_DIR=DIR`` uses prebuilt ones."""
    import os

    from drainage_model.cosim.fmu_build import FMU_NAMES, build_fmus

    given = os.environ.get("DRAINAGE_SSP_FMU_DIR")
    if given:
        missing = [n for n in FMU_NAMES if not (Path(given) / f"{n}.fmu").is_file()]
        assert not missing, f"DRAINAGE_SSP_FMU_DIR={given} lacks {missing}"
        return Path(given)
    out = tmp_path_factory.mktemp("ssp_fmu")
    build_fmus(out)
    return out


@pytest.fixture(scope="session")
def archives(ssp_fmu_dir, tmp_path_factory) -> dict[str, Path]:
    """``{system: path of the .ssp}`` packed from the reviewed ``ssp/`` trees."""
    from drainage_model.cosim.ssp_build import build_ssp, ssp_source_dir

    out = tmp_path_factory.mktemp("ssp")
    paths = build_ssp(out, ssp_fmu_dir, source_dir=ssp_source_dir())
    return {p.stem: p for p in paths}


#: A set that differs from "coarse" in one value per component (spring constant: contact and
#: spring; initial gap: contact; velocity: motor and contact).


@pytest.fixture(scope="session")
def probe_archives(ssp_fmu_dir, tmp_path_factory) -> dict[str, Path]:
    """Both systems with the sets ``coarse`` and ``probe`` (= coarse + PROBE_CHANGES)."""
    from drainage_model.cosim.ssp_build import PARAMETER_SETS, build_ssp

    coarse = PARAMETER_SETS["coarse"]
    probe = dataclasses.replace(coarse, name="probe", description="coarse, changed values",
                                values={**coarse.values, **PROBE_CHANGES})
    out = tmp_path_factory.mktemp("ssp_probe")
    paths = build_ssp(out, ssp_fmu_dir, parameter_sets=[coarse, probe], source_dir=None)
    return {p.stem: p for p in paths}


class Runs:
    """Engine runs by ``(archive, engine, step, parameter set)``, computed once, two at a time
    in child processes. :meth:`get` skips when an engine is not installed."""

    def __init__(self):
        self._pool = ThreadPoolExecutor(max_workers=2)
        self._futures = {}

    def submit(self, archive, engine, step, parameter_set="coarse"):
        from drainage_model.cosim.ssp_run import run_system

        key = (str(archive), engine, float(step), parameter_set)
        if key not in self._futures:
            self._futures[key] = self._pool.submit(run_system, archive, engine, step,
                                                   parameter_set, timeout=600)
        return key

    def get(self, archive, engine, step, parameter_set="coarse"):
        from drainage_model.cosim.ssp_run import EngineUnavailable, available_engines

        if engine not in available_engines():
            pytest.skip(f"engine {engine} is not installed")
        key = self.submit(archive, engine, step, parameter_set)
        try:
            return self._futures[key].result()
        except EngineUnavailable as exc:
            pytest.skip(str(exc).splitlines()[0])

    def close(self):
        self._pool.shutdown(wait=True, cancel_futures=True)


@pytest.fixture(scope="session")
def runs(archives):
    from drainage_model.cosim.ssp_run import available_engines

    r = Runs()
    engines = [e for e in ("libcosim", "fmpy") if e in available_engines()]
    # queue the convergence runs at once: the pool works on them while other tests run
    for system in SYSTEMS:
        for engine in engines:
            for step in STEPS:
                r.submit(archives[system], engine, step)
    yield r
    r.close()
