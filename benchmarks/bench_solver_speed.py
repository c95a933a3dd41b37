"""Speed of the solver alone on the default scenario (the paper's Fig. 4b), with its error.

Run:  python benchmarks/bench_solver_speed.py [--repeat 5]

Reports the wall time of ``simulate(Scenario.default())`` at rtol = 1e-6 (BLAS on one thread;
elastic matrix build included and reported apart) and its maximum central-gap and force errors
over the run against a converged run of our own solver (800 nodes, rtol = 1e-10, Richardson-
extrapolated from 400/800 nodes in space). Machine noise: the minimum of several repeats.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import platform
import time

import numpy as np

from drainage_model.scenario.parameters import Scenario
from drainage_model.solver.simulation import simulate


def with_numerics(s: Scenario, **kw) -> Scenario:
    return dc.replace(s, numerics=dc.replace(s.numerics, **kw))


def converged_reference(s: Scenario):
    """Richardson extrapolation (order 2 in space) of 400/800-node runs at rtol 1e-10."""
    runs = {n: simulate(with_numerics(s, radial_nodes=n, rtol=1e-10, atol=1e-16))
            for n in (401, 801)}
    a, b = runs[401], runs[801]
    h = b.central_gap + (b.central_gap - a.central_gap) / 3.0
    f = b.hydrodynamic_force + (b.hydrodynamic_force - a.hydrodynamic_force) / 3.0
    est = np.max(np.abs(b.central_gap - a.central_gap)) / 3.0
    return b.time, h, f, est


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--rtol", type=float, default=1e-6)
    args = ap.parse_args(argv)
    s = with_numerics(Scenario.default(), rtol=args.rtol)
    walls, setups = [], []
    res = None
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        res = simulate(s)
        walls.append(time.perf_counter() - t0)
        setups.append(res.stats["setup_time"])
    t_ref, h_ref, f_ref, est = converged_reference(s)
    assert np.allclose(t_ref, res.time)
    eh = np.max(np.abs(res.central_gap - h_ref))
    ef = np.max(np.abs(res.hydrodynamic_force - f_ref)) / np.max(np.abs(f_ref))
    st = res.stats
    machine = platform.processor() or platform.machine()
    print(f"machine: {machine}, python {platform.python_version()}")
    print(f"default scenario (Fig. 4b, {st['radial_nodes']} nodes, rtol {args.rtol:g}): "
          f"wall {min(walls):.3f} s warm (min of {args.repeat}; elastic matrix from the "
          f"in-process cache), {walls[0]:.3f} s cold (first run, matrix build "
          f"{setups[0]:.3f} s)")
    print(f"  steps {st['steps']}, rejected {st['rejected_steps']}, Newton iterations "
          f"{st['newton_iterations']}, LU {st['lu_decompositions']}, Jacobians {st['njev']}")
    print(f"  max |central gap error| {eh * 1e9:.4f} nm, max force error {ef:.2e} of max F "
          f"(reference converged to ~{est * 1e9:.4f} nm)")


if __name__ == "__main__":
    main()
