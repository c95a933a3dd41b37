"""Helpers of the sweep fault tests: a ``drainage`` subprocess that signals an event after
its K-th finished case, and the comparison of two sweep directories' results."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

#: Runs ``drainage`` (argv[4:]) with CaseStore.record wrapped: after the case that brings the
#: store to argv[2] kept cases, write the file argv[1], then argv[3]: "wait" (sleep until a
#: signal arrives) or "kill:PID" (SIGKILL that process, e.g. the scheduler).
WRAPPER = textwrap.dedent("""\
    import os, signal, sys, time
    from pathlib import Path
    from drainage_model import cli
    from drainage_model.science import sweep_store

    record = sweep_store.CaseStore.record

    def wrapped(self, index, output):
        ready, after, action = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
        path = record(self, index, output)
        if self.n_kept == after:
            ready.write_text(str(index))
            if action == "wait":
                time.sleep(600)
            else:
                os.kill(int(action.split(":")[1]), signal.SIGKILL)
        return path


    if __name__ == "__main__":  # the local cluster's workers import this file again
        sweep_store.CaseStore.record = wrapped
        sys.exit(cli.main(sys.argv[4:]))
    """)


def env() -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))


def wait_for(path: Path, proc: subprocess.Popen, timeout: float = 180.0) -> None:
    """Wait for the event (``path`` written by the wrapper); fail if the process ends first."""
    deadline = time.monotonic() + timeout
    while not path.exists():
        if proc.poll() is not None:
            out, err = proc.communicate()
            pytest.fail(f"the sweep ended (exit {proc.returncode}) before the event: {err}")
        if time.monotonic() > deadline:
            pytest.fail("no event within the time limit")
        time.sleep(0.02)


def assert_same_results(directory: Path, reference: Path) -> None:
    from drainage_model.science.sweep_store import timeless_results

    rows, data = timeless_results(directory)
    ref_rows, ref_data = timeless_results(reference)
    assert rows == ref_rows  # order included
    assert data.equals(ref_data)  # values bit for bit (NaN padding equal to NaN)


def wrapped_sweep(tmp_path: Path, argv: list[str], after: int, action: str = "wait",
                   **popen) -> tuple[subprocess.Popen, Path]:
    wrapper = tmp_path / "wrapper.py"
    wrapper.write_text(WRAPPER)
    ready = tmp_path / "ready"
    proc = subprocess.Popen([sys.executable, str(wrapper), str(ready), str(after), action,
                             *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env(), **popen)
    return proc, ready


def finish(proc: subprocess.Popen, group: bool = False) -> tuple[str, str]:
    try:
        return proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            (os.killpg if group else os.kill)(proc.pid, signal.SIGKILL)
            proc.wait()


