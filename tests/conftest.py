"""Test-session setup shared by all tests.

* BLAS pinned to one thread: the environment variables (inherited by subprocesses, e.g. CLI
  runs) are set before numpy is imported, and ``threadpool_limits(1)`` is held for the whole
  session for libraries already loaded (multithreaded BLAS makes the solver's small dense LUs
  up to 45x slower on small machines, NUMERICS.md).
* Floating-point hygiene: every test runs under ``np.seterr(all="raise", under="ignore")``; a
  test expecting an overflow wraps it in a local ``np.errstate``.
* Hypothesis: a deterministic ``ci`` profile is the default (``HYPOTHESIS_PROFILE=dev`` for
  random exploration).
* Elastic disk cache: ``DRAINAGE_CACHE_DIR`` is set, before anything is imported
  and for subprocesses too, to a fresh temporary directory removed at the end of the session,
  so the suite never reads or writes the user's real cache. A directory rather than ``off``:
  the suite then runs the disk path the way users do (each matrix built once is written, later
  processes -- CLI runs, FMU instances -- load it), a disk-cache bug cannot hide behind
  ``off``, and the in-process hit/miss counters tested in ``tests/solver/test_shortcuts.py``
  are unaffected (a disk hit counts as an in-process miss). Tests of the cache itself point the
  variable at their own ``tmp_path``.
* Process exit: pythonfmu 0.7.0's native library can abort a process at interpreter exit (a
  double release of a global ``shared_ptr``; upstream PythonFMU issue #228). This project's
  FMUs fix that themselves (``drainage_model.cosim.fmi_support.guard_pythonfmu_exit``, tested in
  child processes by ``tests/cosim/fmu/test_fmus.py``); the pytest process nevertheless leaves
  through ``os._exit(exitstatus)`` after pytest has printed its summary and the output is
  flushed, for FMUs or hosts without that guard. Set ``DRAINAGE_NO_OS_EXIT=1`` to exit normally
  (e.g. when pytest runs inside another Python program that must continue).
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

_SESSION_CACHE_DIR = tempfile.mkdtemp(prefix="drainage-test-cache-")
os.environ["DRAINAGE_CACHE_DIR"] = _SESSION_CACHE_DIR

import numpy as np  # noqa: E402
import pytest  # noqa: E402
import scipy.linalg  # noqa: E402,F401  (load scipy's BLAS before limiting the thread pools)
from hypothesis import HealthCheck, settings  # noqa: E402
from threadpoolctl import threadpool_limits  # noqa: E402

settings.register_profile(
    "ci", derandomize=True, deadline=None, max_examples=60,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("dev", deadline=None, max_examples=300)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))

_EXIT_STATUS_KEY = pytest.StashKey[int]()


@pytest.fixture(scope="session", autouse=True)
def _single_blas_thread():
    """Keep BLAS/OpenMP pools at one thread for the whole session."""
    with threadpool_limits(limits=1):
        yield


@pytest.fixture(autouse=True)
def _raise_on_floating_point_errors():
    """Every test raises on overflow, invalid and divide-by-zero; the previous state is restored.

    Gradual underflow to zero (e^{-2x} at large x, ``nextafter(0)``) is benign and ignored.
    """
    old = np.seterr(all="raise", under="ignore")
    try:
        yield
    finally:
        np.seterr(**old)


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    session.config.stash[_EXIT_STATUS_KEY] = int(exitstatus)
    shutil.rmtree(_SESSION_CACHE_DIR, ignore_errors=True)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    """Leave through ``os._exit`` (see module docstring) once everything has been reported.

    Runs after the terminal reporter printed the summary (that happens in
    ``pytest_sessionfinish``) and, being ``trylast``, after the other plugins' unconfigure.
    """
    if os.environ.get("DRAINAGE_NO_OS_EXIT") == "1":
        return
    status = config.stash.get(_EXIT_STATUS_KEY, None)
    if status is None:  # no session ran (e.g. usage error): exit normally
        return
    for stream in (sys.stdout, sys.stderr, sys.__stdout__, sys.__stderr__):
        try:
            if stream is not None:
                stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(status)


# ------------------------------------------------------------------ a stand-in simulation result
class FakeProfile:
    """Shape of ``drainage_model.solver.simulation.Profile`` as far as the output code uses it."""

    def __init__(self, time: float, r, gap, pressure, deformation) -> None:
        self.time = time
        self.r, self.gap, self.pressure, self.deformation = r, gap, pressure, deformation


class FakeContact:
    def __init__(self, time: float, radius: float) -> None:
        self.time, self.radius = time, radius


class FakeResult:
    """A tiny object with the fields of ``drainage_model.solver.simulation.Result`` (no solver)."""

    def __init__(self, scenario, n: int = 7, contact: bool = False) -> None:
        rng = np.random.default_rng(1234)
        t = 0.5 * np.arange(n)
        h0 = scenario.apparatus.initial_gap
        V = scenario.protocol.drive_velocity
        self.scenario = scenario
        self.time = t
        self.motor_position = V * t
        self.hydrodynamic_force = 1e-5 * t * (1 + 0.1 * rng.random(n))
        self.spring_deflection = self.hydrodynamic_force / scenario.apparatus.spring_constant
        self.separation = h0 - self.motor_position + self.spring_deflection
        self.central_deformation = 1e-9 * rng.random(n)
        self.central_gap = self.separation + self.central_deformation
        self.minimum_gap = self.central_gap * (1 - 0.01 * rng.random(n))
        self.minimum_gap_radius = 8.2e-5 * rng.random(n)
        r = np.linspace(0.0, 1.91e-3, 11)
        self.profiles = [
            FakeProfile(tp, r, h0 + r**2 / (2 * 0.0191) + rng.random(r.size) * 1e-9,
                        np.maximum(0.0, 1e3 * (1 - r / r[-1])), 1e-9 * rng.random(r.size))
            for tp in (1.0, 2.5)
        ]
        self.shape_class = "wimple"
        self.dimple_radii = (8.214e-5, 1.5e-4)
        self.contact = FakeContact(2.75, 6.1e-5) if contact else None
        self.stats = {"steps": 321, "newton_iterations": 654, "lu_decompositions": 12,
                      "rejected_steps": 3, "error_estimate": 2.5e-7, "wall_time": 0.123}


@pytest.fixture
def fake_result():
    """Factory ``fake_result(scenario=None, n=7, contact=False)`` of :class:`FakeResult`."""
    from drainage_model.scenario.parameters import Scenario

    def make(scenario=None, n: int = 7, contact: bool = False) -> FakeResult:
        return FakeResult(Scenario.default() if scenario is None else scenario, n, contact)

    return make
