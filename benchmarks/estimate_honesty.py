"""Is a run's own error estimate honest on scenarios nobody tuned it for?

Run:  python benchmarks/estimate_honesty.py [--seeds 7,11] [--cases 10] [--accuracy 0.2]

Random points of the stability envelope (tests/stress/envelope.py: T in [0.03, 30], kappa in
[1e-5, 1], beta in [0.1, 1000], hs/h0 in {0, 0.005, 0.02, 0.1}, nu in {0.3, 0.5}, approach to
V t / h0 in [0.5, 2]; the Fig. 4b R, h0, V, eta), each at ``numerics.accuracy`` = A nm x h0 /
1974 nm with 100 output times: ``simulate`` (shortcuts allowed), then a reference of the full
model (no shortcut) on 801 nodes at rtol 1e-9 (its own error ~0.004 nm). Printed per case: the
method, the nodes, and for h(0) and h_min the estimate, the measured difference from the
reference (times before a contact window of 100 x the two runs' contact-time difference) and
their ratio. The issue asks for measured / estimate <= 1.5 and estimate / measured <= 10 where
the measured error exceeds 1e-3 nm.

Measured (seeds 7 and 11, 0.2 nm): all 20 cases within the bounds, ratios 0.39-1.30,
median 0.95. Before the step cap of the accuracy plan (numerics_plan.MIN_STEPS_PER_RUN) two were
outside, 1.57 (T = 11.9, beta = 0.38, no slip) and 1.55 (T = 0.118, beta = 0.13): runs of ~32
large steps whose early-time time error (2.3 rtol h) did not scale with the tolerance, so the 4
rtol companion did not carry four times the run's time error. (An accuracy-driven reference is
no reference for this: it shares the mechanism.)
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses as dc  # noqa: E402
import random  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import scipy.linalg  # noqa: E402,F401  (load scipy's BLAS before limiting it)
from threadpoolctl import threadpool_limits  # noqa: E402

threadpool_limits(limits=1, user_api="blas")
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "stress"))

from envelope import FIG4B, Case  # noqa: E402

from drainage_model.solver.simulation import simulate  # noqa: E402

#: Nodes of the reference runs (the classic sinh grid; rtol 1e-9).
REF_NODES = 801


def random_case(rng: random.Random, accuracy_hat: float) -> Case:
    return Case(accuracy_hat=accuracy_hat, T=10**rng.uniform(-1.5, 1.5),
                kappa=10**rng.uniform(-5, 0), beta=10**rng.uniform(-1, 3),
                hs_hat=rng.choice([0.0, 0.005, 0.02, 0.1]), nu=rng.choice([0.3, 0.5]),
                end_tau=rng.uniform(0.5, 2.0))


def measure(case: Case) -> dict:
    s = case.scenario()
    s = dc.replace(s, protocol=dc.replace(s.protocol, output_interval=s.protocol.end_time / 100))
    t0 = time.perf_counter()
    res = simulate(s)
    wall = time.perf_counter() - t0
    nm = s.numerics
    # the full model (a shortcut's reference must not be the same shortcut) on 801 nodes at
    # rtol 1e-9: its own error ~0.004 nm (README, Verification), and no estimate of its own
    # in the loop (an accuracy-driven reference would test the estimate with itself)
    ref = simulate(dc.replace(s, numerics=dc.replace(nm, radial_nodes=REF_NODES, rtol=1e-9,
                                                     atol=1e-16)),
                   shortcuts=False, error_estimate=False)
    t, a, b = np.intersect1d(res.time, ref.time, return_indices=True)
    keep = np.ones(t.size, bool)
    if res.contact is not None and ref.contact is not None:
        first = min(res.contact.time, ref.contact.time)
        keep = t < first - 100 * abs(res.contact.time - ref.contact.time)
    est = res.error_estimate
    out = dict(case=case, method=est.method, nodes=res.stats.get("radial_nodes"), wall=wall,
               contact=res.contact is not None)
    for name, e in (("central_gap", est.central_gap), ("minimum_gap", est.minimum_gap)):
        d = np.abs(getattr(res, name)[a][keep] - getattr(ref, name)[b][keep])
        m = float(d.max()) if d.size else 0.0
        out[name] = (e, m, m / e if e > 0 else float("inf"))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="7,11")
    ap.add_argument("--cases", type=int, default=10, help="per seed")
    ap.add_argument("--accuracy", type=float, default=0.2, help="nm at h0 = 1974 nm")
    args = ap.parse_args(argv)
    accuracy_hat = args.accuracy * 1e-9 / FIG4B["h0"]
    ratios, dishonest = [], 0
    for seed in (int(x) for x in args.seeds.split(",")):
        rng = random.Random(seed)
        for _ in range(args.cases):
            r = measure(random_case(rng, accuracy_hat))
            e0, m0, q0 = r["central_gap"]
            em, mm, qm = r["minimum_gap"]
            ratios += [q0, qm]
            bad = max(q0, qm) > 1.5 or any(e > 10 * m and m > 1e-12 for e, m, _ in
                                           (r["central_gap"], r["minimum_gap"]))
            dishonest += bad
            print(f"seed {seed} {r['case'].label()[:64]:64s} {r['method']:17s} N {r['nodes']}: "
                  f"h(0) est {e0 * 1e9:.4f} meas {m0 * 1e9:.4f} ({q0:.2f}), h_min est "
                  f"{em * 1e9:.4f} meas {mm * 1e9:.4f} ({qm:.2f}){'  <-- ' if bad else ''}",
                  flush=True)
    print(f"\n{len(ratios) // 2} cases: measured / estimate max {max(ratios):.2f}, median "
          f"{float(np.median(ratios)):.2f}; outside the issue's bounds: {dishonest}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
