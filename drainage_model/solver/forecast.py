"""What a run will cost, from its plan, before it starts: nodes, wall time, memory, output size.

A step of the stepping solver costs a fixed overhead (Python, the N^2 residual and
triangular solves: ``STEP_OVERHEAD``) plus, at the steps that refactorise, an LU of the dense
N x N Newton matrix and the N^3 product that assembles it (measured: one such event costs
``LU_EVENT_FACTOR`` LU factorisations). The LU's time is measured on this machine when a
forecast is made (:func:`lu_seconds`, one factorisation of ``CALIBRATION_NODES`` nodes, scaled
as N^3). The step count and the share of steps that refactorise come from the pilot run of the
plan (41 nodes at rtol 1e-3): the step count hardly depends on the grid and grows slowly as
the tolerance tightens, as ``(rtol_pilot / rtol)^STEP_EXPONENT``.

Measured (OPENBLAS_NUM_THREADS=1, shared 2-core machine, Fig. 4b at rtol 1e-5, 124 steps,
0.33 LU per step): 1.4 ms per step at 41 nodes, 2.2 at 201, 8.3 at 401, 51 at 801 nodes;
an LU of 512 nodes 20 ms, so an LU event at 801 nodes 150 ms = 2.0 LUs. Memory: the solver
holds ``DENSE_MATRICES`` dense N x N float64 matrices at its peak (the cached elastic operator,
the model's copy, the gap map, the Newton matrix factorised in place, and the dense Jacobian
up to ~1000 nodes; the fine run's are freed before the companion's are built): 304 MB
measured at 2593 nodes on a fixed grid, of which ~55 MB is the interpreter and libraries
(``benchmarks/bench_step_cost.py --memory-nodes 2593``), i.e. 4.6 matrices of 54 MB.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

__all__ = ["Forecast", "forecast_run", "lu_seconds", "output_rows", "output_warning"]

#: Per-step cost besides the LU events (s): Python overhead and the N^2 work of a step.
STEP_OVERHEAD = 1.4e-3
#: An LU event (the factorisation and the N^3 assembly of the Newton matrix) in LUs.
LU_EVENT_FACTOR = 2.0
#: Steps grow as (rtol_pilot / rtol) ** STEP_EXPONENT (measured 0.16 on Fig. 4b with a thin
#: coating from rtol 1e-3 to 3.3e-5, 0.33 under prescribed motion from 1e-3 to 2.3e-6;
#: variable-order BDF steps scale as rtol^(1/(q+1)), q ~ 2-5).
STEP_EXPONENT = 0.3
#: Dense N x N float64 matrices held at the peak of a run (see the module doc).
DENSE_MATRICES = 5
#: Nodes of the LU timed by :func:`lu_seconds`.
CALIBRATION_NODES = 300
#: Bytes per row and column of the in-memory time series, and per node of the states kept
#: at each output time (the fine run and its companion keep the state and the gaps).
ROW_BYTES_PER_NODE = 8 * 3


@dataclass(frozen=True)
class Forecast:
    """A run's forecast cost (SI: seconds, bytes): ``nodes`` of the run, its ``steps``, the
    ``wall_time`` of the run and its companion, the peak ``memory`` (dense matrices and the
    outputs kept in memory) and the output ``rows`` x ``columns`` of the time series."""

    nodes: int
    steps: int
    wall_time: float
    memory: float
    rows: int
    columns: int
    #: 0 for the planned run; k for its k-th repetition on twice the panels after a miss
    refinement: int = 0
    #: the pilot pair's predicted error of the run (m) where it exceeds the accuracy (the
    #: automatic grid at its limit): the run will likely miss; None otherwise
    predicted_miss: float | None = None

    def is_long(self, seconds: float = 10.0, memory: float = 1e9,
                rows: int = 1_000_000) -> bool:
        """True for a run worth a notice: over ``seconds``, ``memory`` bytes or ``rows``
        output rows."""
        return (self.wall_time > seconds or self.memory > memory or self.rows > rows
                or self.predicted_miss is not None)

    def message(self, scenario) -> str:
        """One line: what the run will cost and how to cheapen it."""
        nm = scenario.numerics
        from ..scenario.units import format_quantity

        cheaper = []
        if nm.radial_nodes is None:
            cheaper.append("loosen numerics.accuracy (now "
                           f"{format_quantity(nm.accuracy, 'nm', digits=2)})")
        else:
            cheaper.append(f"fewer numerics.radial_nodes (now {nm.radial_nodes})")
        cheaper.append("shorten protocol.end_time")
        if getattr(scenario.protocol, "oscillation", None) is not None:
            cheaper.append("fewer periods of protocol.oscillation (each takes its own steps)")
        if self.rows > 100_000:
            cheaper.append("raise protocol.output_interval")
        what = ("this run is" if not self.refinement else
                "the estimate missed the accuracy: the repeated run on twice the panels is")
        miss = ""
        if self.predicted_miss is not None:
            miss = (f"; the pilot predicts an error of "
                    f"{format_quantity(self.predicted_miss, 'nm', digits=2)} on this grid, above "
                    f"the {format_quantity(nm.accuracy, 'nm', digits=2)} asked: the run will "
                    "likely miss it")
        return (f"{what} forecast at ~{_duration(self.wall_time)} and ~"
                f"{_bytes(self.memory)} ({self.nodes} nodes, ~{self.steps} steps, "
                f"{self.rows} output rows x {self.columns} columns){miss}; to cheapen it: "
                + ", ".join(cheaper))


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min"


def _bytes(n: float) -> str:
    return f"{n / 1e6:.0f} MB" if n < 1e9 else f"{n / 1e9:.1f} GB"


def lu_seconds(nodes: int) -> float:
    """Time of one dense LU of ``nodes`` unknowns on this machine: one factorisation of
    CALIBRATION_NODES timed (best of 3, ~10 ms) and scaled as N^3."""
    from scipy.linalg import lu_factor

    n = CALIBRATION_NODES
    rng = np.random.default_rng(0)
    a = rng.random((n, n)) + n * np.eye(n)
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        lu_factor(a)
        best = min(best, time.perf_counter() - t0)
    return best * (nodes / n) ** 3


def output_rows(scenario) -> int:
    """Rows of the time series: one per output time, as
    :func:`~drainage_model.solver.result.output_times` makes them (without the array)."""
    pr = scenario.protocol
    n = int(math.floor(pr.end_time / pr.output_interval * (1 + 1e-12)))
    return n + 1 + int(pr.end_time - n * pr.output_interval > 1e-9 * pr.output_interval)


#: Output rows above which a run is warned about before it starts (:func:`output_warning`).
MAX_QUIET_ROWS = 1_000_000
#: Characters per value in the time-series CSV (``%.10g`` and a separator, about).
CSV_BYTES_PER_VALUE = 18


def output_warning(scenario) -> str | None:
    """One line when the time series would have more than MAX_QUIET_ROWS rows (the output
    interval far below the run's time scale), else None: the rows, columns and CSV size."""
    rows = output_rows(scenario)
    if rows <= MAX_QUIET_ROWS:
        return None
    from ..scenario.units import format_quantity

    pr = scenario.protocol
    columns = 9
    return (f"protocol.output_interval = {pr.output_interval:g} s: {rows} "
            f"output rows x {columns}+ columns over {format_quantity(pr.end_time, 's')} "
            f"(~{_bytes(rows * columns * CSV_BYTES_PER_VALUE)} as CSV, the states of every "
            "row in memory during the run); raise protocol.output_interval")


def forecast_run(scenario, plan, *, companion: bool = True, lu_time: float | None = None,
                 refinement: int = 0) -> Forecast:
    """The cost of running ``scenario`` on ``plan`` (a
    :class:`~drainage_model.solver.numerics_plan.NumericsPlan`), and its ``companion`` run
    (module doc). ``lu_time``: the seconds of one LU at the plan's nodes (measured if
    None); ``refinement``: which repetition after a miss this is (0: the planned run)."""
    n = plan.grid.n_nodes
    steps = _steps(scenario, plan)
    lu_share = plan.pilot_lu_share if plan.pilot_lu_share is not None else 0.33
    lu_n = lu_seconds(n) if lu_time is None else lu_time
    wall = steps * (STEP_OVERHEAD + lu_share * LU_EVENT_FACTOR * lu_n)
    dense = DENSE_MATRICES * 8.0 * n * n
    if companion:  # half the nodes (an eighth of the LU), a bit fewer steps at 4 rtol
        wall += steps * 4.0 ** -STEP_EXPONENT * (STEP_OVERHEAD + lu_share * LU_EVENT_FACTOR
                                                 * lu_n / 8.0)
    rows = output_rows(scenario)
    surface = getattr(getattr(scenario, "surface_forces", None), "active", False)
    columns = 9 + (1 if surface else 0)
    memory = dense + rows * (8.0 * columns + ROW_BYTES_PER_NODE * n)
    return Forecast(nodes=n, steps=int(steps), wall_time=float(wall), memory=float(memory),
                    rows=rows, columns=columns, refinement=refinement,
                    predicted_miss=_predicted_miss(scenario, plan))


def _predicted_miss(scenario, plan) -> float | None:
    """The plan's predicted error where it exceeds the accuracy (else None)."""
    predicted = getattr(plan, "predicted_error", None)
    accuracy = scenario.numerics.accuracy
    return float(predicted) if predicted is not None and predicted > accuracy else None


def _steps(scenario, plan) -> float:
    """Forecast steps of the run: the pilot's, scaled to the run's tolerance, and at least
    the plan's step cap (end_time / max_step)."""
    floor = scenario.protocol.end_time / plan.max_step if plan.max_step else 0.0
    if plan.pilot_steps is None or plan.pilot_rtol is None:
        return max(floor, 100.0)
    ratio = max(1.0, plan.pilot_rtol / plan.rtol)
    return max(floor, plan.pilot_steps * ratio ** STEP_EXPONENT)
