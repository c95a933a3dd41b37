"""Fixtures of the built-FMU tests: the three FMUs, built once per session by
:func:`drainage_model.cosim.fmu_build.build_fmus` (pythonfmu in a subprocess), and a factory of fmpy
slaves that are freed after each test.

The FMUs' own exit guard (:func:`drainage_model.cosim.fmi_support.guard_pythonfmu_exit`) makes
a process that instantiated them exit cleanly; ``test_fmus.py`` checks that in child processes
(``test_*_exits_cleanly``). The pytest process itself still leaves through ``os._exit``
(``tests/conftest.py``), for hosts without the guard.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from fmu_helpers import Slave  # noqa: E402


def pytest_collection_modifyitems(config, items):
    here = Path(__file__).parent
    for item in items:
        if here in Path(str(item.fspath)).parents:
            item.add_marker(pytest.mark.fmu)


def pytest_configure(config):
    config.addinivalue_line("markers", "fmu: builds and runs real FMUs (pythonfmu + fmpy)")


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """``{"SoftContactDrainage": path, "DriveMotor": path, "CantileverSpring": path}``, built
    by :func:`drainage_model.cosim.fmu_build.build_fmus` (pythonfmu in a subprocess) and
    validated."""
    from drainage_model.cosim.fmu_build import build_fmus

    out = tmp_path_factory.mktemp("fmu")
    paths = build_fmus(out)
    return {p.stem: p for p in paths}


@pytest.fixture
def slave(fmus):
    """Factory ``slave(name, instance_name="instance")`` -> :class:`Slave`; closed after."""
    made: list[Slave] = []

    def make(fmu_name: str, instance_name: str = "instance", logging: bool = True) -> Slave:
        s = Slave(fmus[fmu_name], instance_name, logging)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()
