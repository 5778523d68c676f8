"""Benchmark of the simulation kernel (``python -m spmsm bench``).

Measures, in one process: the wall time of one nominal simulation once the
kernel is compiled and warm (median of ``repeats``), with and without the
time series kept, and the throughput of a batch of ``n_batch`` scenarios
(gain sets of the paper's sweep times plant perturbations) in
scenario-steps per second.  Numbers only: the project never enforces them in
a test, since these machines are shared and their timings noisy.
"""

from __future__ import annotations

import os
import resource
import statistics
import time

import numpy as np

from spmsm.paper import inputs
from spmsm.control import tuning
from spmsm.model.parameters import PAPER
from spmsm.sim.run import scenario_row, run_rows, simulate


def run_benchmark(n_batch: int = 1000, repeats: int = 20) -> dict:
    params = PAPER
    gains = tuning.matched(params)
    simulate(params, gains)                                   # compile / load cache
    single = []
    for _ in range(max(repeats, 1)):
        t0 = time.perf_counter()
        simulate(params, gains)
        single.append(time.perf_counter() - t0)
    row = scenario_row(params, gains)[None, :]
    metrics_only = []
    for _ in range(max(repeats, 1)):
        t0 = time.perf_counter()
        run_rows(params, row)
        metrics_only.append(time.perf_counter() - t0)

    rng = np.random.default_rng(0)
    grid = [(a, b) for a in inputs.SWEEP_SPEED_SCALES for b in inputs.SWEEP_CURRENT_SCALES]
    rows = []
    for i in range(n_batch):
        a, b = grid[i % len(grid)]
        f = rng.uniform([0.8, 0.8, 0.9, 1.0], [1.2, 1.2, 1.0, 1.5])
        rows.append(scenario_row(params, gains.scaled(a, b),
                                 {"Rs": f[0], "Ldq": f[1], "psi_f": f[2], "J": f[3]}))
    rows = np.array(rows)
    run_rows(params, rows[:2])
    t0 = time.perf_counter()
    run_rows(params, rows)
    t_batch = time.perf_counter() - t0
    steps = params.n_steps
    sweep_rows = np.array([scenario_row(params, gains.scaled(a, b)) for a, b in grid])
    t0 = time.perf_counter()
    run_rows(params, sweep_rows)
    t_sweep = time.perf_counter() - t0
    return {
        "single_run_s": statistics.median(single),
        "single_run_metrics_only_s": statistics.median(metrics_only),
        "steps_per_run": steps,
        "batch_scenarios": n_batch,
        "batch_s": t_batch,
        "batch_scenario_steps_per_s": n_batch * steps / t_batch,
        "paper_grid_45_points_s": t_sweep,
        "threads": int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count() or 1)),
        "peak_rss_MiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }
