"""Exit codes of separate processes that run a user script of the FMI 3.0 drainage FMU.

Builds the FMI 3.0 SoftContactDrainage FMU (``drainage build-fmus --fmi-version 3``), then runs
a plain user script (fmpy ``simulate_fmu`` over 2 s, profile outputs included; no ``os._exit``)
``--runs`` times as separate Python processes and counts the aborts (exit code 134 / SIGABRT,
or any other non-zero exit). pythonfmu3's native library shares the exit-time use-after-free of
upstream PythonFMU issue #228; this script measures how often it strikes here.

    python benchmarks/bench_fmi3_process_exits.py --runs 200 [--jobs 2]
"""

from __future__ import annotations

import argparse
import collections
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

USER_SCRIPT = """\
import sys
import numpy as np
from fmpy import simulate_fmu

result = simulate_fmu(sys.argv[1], stop_time=2.0, output_interval=0.5,
                      output=["central_gap", "hydrodynamic_force", "gap_profile"])
assert np.isfinite(result["central_gap"]).all() and result["hydrodynamic_force"][-1] > 0
print("ok", result["central_gap"][-1])
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--jobs", type=int, default=2, help="processes at a time")
    args = parser.parse_args(argv)

    from drainage_model.cosim.fmu_build import build_fmus

    with tempfile.TemporaryDirectory(prefix="fmi3_exits_") as tmp:
        fmu = build_fmus(tmp, ["SoftContactDrainage"], fmi_version=3)[0]
        script = Path(tmp) / "user_script.py"
        script.write_text(USER_SCRIPT)

        def run(_: int) -> tuple[int, bool]:
            proc = subprocess.run([sys.executable, str(script), str(fmu)],
                                  capture_output=True, text=True, timeout=300)
            return proc.returncode, proc.stdout.startswith("ok")

        t0 = time.perf_counter()
        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            results = list(pool.map(run, range(args.runs)))
        wall = time.perf_counter() - t0
    codes = collections.Counter(code for code, _ in results)
    worked = sum(ok for _, ok in results)
    aborts = sum(n for code, n in codes.items() if code in (134, -6))
    failures = sum(n for code, n in codes.items() if code != 0)
    print(f"runs: {args.runs}, work done in {worked}, exit codes {dict(sorted(codes.items()))}")
    print(f"aborts (134/SIGABRT): {aborts} ({100.0 * aborts / args.runs:.1f} %), "
          f"non-zero exits: {failures}, wall {wall:.0f} s ({args.jobs} at a time, "
          f"shared machine)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
