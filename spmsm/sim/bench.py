"""Benchmark of the simulation kernel (``python -m spmsm bench``).

Measures, in one process: the wall time of one nominal simulation once the
kernel is compiled and warm (median of ``repeats``), with and without the
time series kept, and the throughput of a batch of ``n_batch`` scenarios
(gain sets of the paper's sweep times plant perturbations) in
scenario-steps per second; then the same for the switching inverter, with
the ratios to the average model measured in the same run, and for the
flux-map plant (``plant=fe``, :func:`fe_bench_map`).  And, in fresh
processes (:func:`compile_times`), what the compiled cache
(:mod:`spmsm.base.jit`) saves: the first run of a process with an empty
cache (numba compiles the kernel) against the first run with the cache
(numba loads it).  Numbers only: the project never enforces them in a test,
since these machines are shared and their timings noisy.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

from spmsm.paper import inputs
from spmsm.control import tuning
from spmsm.model.flux_map import FluxMap, flux_map_from_constants
from spmsm.model.parameters import PAPER
from spmsm.sim.run import scenario_row, run_rows, simulate


FE_BENCH_THETA_STEP_DEG = 2.5
"""The theta step of :func:`fe_bench_map`, electrical deg: 24 slices over
the 60 deg slot-ripple period, the size a finite-element map has."""


def fe_bench_map(params) -> FluxMap:
    """The flux map of the ``plant=fe`` timings: the dq model's constants
    (:func:`spmsm.model.flux_map.flux_map_from_constants`) on the maps'
    default current grid and 24 positions over 60 deg electrical.  The kernel's
    work per step does not depend on the values, only on the grid's size,
    and the sim layer cannot reach the FE's own maps."""
    theta = tuple(np.arange(0.0, 60.0, FE_BENCH_THETA_STEP_DEG))
    return flux_map_from_constants(params, theta_e_deg=theta)


def _batch_rows(params, gains, n_batch: int) -> np.ndarray:
    """``n_batch`` scenarios: the paper's sweep gain sets times random plant
    perturbations (seed 0); with ``plant=fe``, of Rs and J only (the map
    replaces Ld, Lq and psi_f)."""
    rng = np.random.default_rng(0)
    grid = [(a, b) for a in inputs.SWEEP_SPEED_SCALES for b in inputs.SWEEP_CURRENT_SCALES]
    rows = []
    for i in range(n_batch):
        a, b = grid[i % len(grid)]
        f = rng.uniform([0.8, 0.8, 0.9, 1.0], [1.2, 1.2, 1.0, 1.5])
        perturb = {"Rs": f[0], "J": f[3]} if params.plant.fe else \
            {"Rs": f[0], "Ldq": f[1], "psi_f": f[2], "J": f[3]}
        rows.append(scenario_row(params, gains.scaled(a, b), perturb))
    return np.array(rows)


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(max(repeats, 1)):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


FE_BATCH_PAIRS = 5
"""Interleaved (dq, fe) batch pairs of :func:`run_benchmark`'s throughput ratio."""


def _paired_times(first, second, repeats: int) -> list[tuple[float, float]]:
    """``repeats`` pairs (time of ``first()``, time of ``second()``), s, run
    one right after the other so that both see the same load."""
    out = []
    for _ in range(max(repeats, 1)):
        t0 = time.perf_counter()
        first()
        t1 = time.perf_counter()
        second()
        out.append((t1 - t0, time.perf_counter() - t1))
    return out


def _batch_time(params, rows, flux_map=None) -> float:
    run_rows(params, rows[:2], flux_map=flux_map)             # compile / load cache
    t0 = time.perf_counter()
    run_rows(params, rows, flux_map=flux_map)
    return time.perf_counter() - t0


KERNEL_PATHS: tuple[tuple[str, str], ...] = (("dq", "average"), ("dq", "switching"),
                                             ("fe", "average"), ("fe", "switching"))
"""The kernel's compiled variants, (plant, inverter): each compiles apart
(:func:`spmsm.sim.kernel.run_batch`), the first a user runs first."""

_FIRST_RUN = """
import json, sys, time
t0 = time.perf_counter()
from spmsm.model.parameters import PAPER
from spmsm.sim.bench import fe_bench_map
from spmsm.sim.run import simulate
plant, inverter = sys.argv[1:3]
params = PAPER.updated({"plant": plant, "inverter": inverter})
fmap = fe_bench_map(params) if plant == "fe" else None
t1 = time.perf_counter()
simulate(params, flux_map=fmap)
t2 = time.perf_counter()
simulate(params, flux_map=fmap)
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_run_s": t2 - t1, "second_run_s": t3 - t2}))
"""


def _first_run(cache_dir: str, plant: str = "dq", inverter: str = "average") -> dict:
    """Import time, first and second run of the nominal scenario on one
    kernel path in a fresh process whose spmsm cache folder is ``cache_dir``."""
    env = dict(os.environ, SPMSM_CACHE_DIR=cache_dir)
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c", _FIRST_RUN, plant, inverter], env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def compile_times() -> dict:
    """For each path of :data:`KERNEL_PATHS`, the first run of a fresh
    process with an empty cache folder less its second run (numba compiles
    that path's kernel: ``cold_compile_s_<plant>_<inverter>``); then for the
    first path, with that folder filled, the first run (numba loads the
    machine code: ``kernel_warm_load_s``), without the imports
    (``import_s``, from the warm process)."""
    out = {}
    for plant, inverter in KERNEL_PATHS:
        with tempfile.TemporaryDirectory(prefix="spmsm-bench-") as folder:
            cold = _first_run(folder, plant, inverter)
            out[f"cold_compile_s_{plant}_{inverter}"] = cold["first_run_s"] - cold["second_run_s"]
            if (plant, inverter) == KERNEL_PATHS[0]:
                warm = _first_run(folder, plant, inverter)
                out["kernel_warm_load_s"] = warm["first_run_s"]
                out["import_s"] = warm["import_s"]
    return out


def run_benchmark(n_batch: int = 1000, repeats: int = 20, compile: bool = True) -> dict:
    """Times of the average model (the paper's), then of the switching
    inverter (``inverter=switching``, 10 kHz, 2 us dead time) on a quarter of
    the batch, and their ratios measured in this one run; then of the
    flux-map plant (``plant=fe`` on :func:`fe_bench_map`, a quarter of the
    batch) and its ratios to the dq plant on the same number of scenarios,
    dq and fe run alternately and the median taken of each pair's ratio
    (``fe_over_dq_time``, of ``repeats`` single runs: > 1 is slower;
    ``fe_over_dq_throughput``, of :data:`FE_BATCH_PAIRS` batches: < 1 is
    slower; the FE batch's first run, which pays the forced-ripple bound once
    per scenario, is timed apart: ``fe_batch_first_s`` and
    ``fe_new_scenario_once_s``, that cost per scenario); with ``compile``,
    the cold compile of each kernel path and the warm load of
    :func:`compile_times` too (about 2 min more)."""
    params = PAPER
    gains = tuning.matched(params)
    simulate(params, gains)                                   # compile / load cache
    row = scenario_row(params, gains)[None, :]
    single = _median_time(lambda: simulate(params, gains), repeats)
    metrics_only = _median_time(lambda: run_rows(params, row), repeats)
    t_batch = _batch_time(params, _batch_rows(params, gains, n_batch))
    steps = params.n_steps
    grid = [(a, b) for a in inputs.SWEEP_SPEED_SCALES for b in inputs.SWEEP_CURRENT_SCALES]
    sweep_rows = np.array([scenario_row(params, gains.scaled(a, b)) for a, b in grid])
    t0 = time.perf_counter()
    run_rows(params, sweep_rows)
    t_sweep = time.perf_counter() - t0

    sw = params.updated({"inverter": "switching"})
    run_rows(sw, row)                                         # compile / load cache
    sw_metrics_only = _median_time(lambda: run_rows(sw, row), repeats)
    n_sw = max(n_batch // 4, 2)
    t_sw_batch = _batch_time(sw, _batch_rows(sw, gains, n_sw))
    throughput = n_batch * steps / t_batch
    sw_throughput = n_sw * steps / t_sw_batch

    fe = params.updated({"plant": "fe"})
    fmap = fe_bench_map(params)
    run_rows(fe, row, flux_map=fmap)                          # inverts the map once
    # dq and fe interleaved, pair by pair, and the median of the pairs'
    # ratios: on a shared machine the load changes from one second to the next.
    # Once untimed first: the first 40 pairs of a process were measured to
    # spread from 0.7 to 2.8 (10th to 90th percentile), the next 40 from 1.6
    # to 1.8; why, not established
    _paired_times(lambda: run_rows(params, row), lambda: run_rows(fe, row, flux_map=fmap),
                  repeats)
    pairs = _paired_times(lambda: run_rows(params, row),
                          lambda: run_rows(fe, row, flux_map=fmap), repeats)
    fe_metrics_only = statistics.median(t for _, t in pairs)
    fe_over_dq_time = statistics.median(t / t0 for t0, t in pairs)
    n_fe = max(n_batch // 4, 2)
    dq_rows, fe_rows = _batch_rows(params, gains, n_fe), _batch_rows(fe, gains, n_fe)
    # the batch's first run pays, once per scenario and in Python, the bound of
    # the speed ripple the map forces (the run status's allowance): timed on its
    # own, so that the pairs time the kernel's repeated work only
    t0 = time.perf_counter()
    run_rows(fe, fe_rows, flux_map=fmap)
    t_fe_first = time.perf_counter() - t0
    pairs = _paired_times(lambda: run_rows(params, dq_rows),
                          lambda: run_rows(fe, fe_rows, flux_map=fmap), FE_BATCH_PAIRS)
    t_fe_batch = statistics.median(t for _, t in pairs)
    fe_over_dq_throughput = statistics.median(t0 / t for t0, t in pairs)
    fe_new_scenario = (t_fe_first - t_fe_batch) / n_fe
    fe_throughput = n_fe * steps / t_fe_batch
    out = {
        "single_run_s": single,
        "single_run_metrics_only_s": metrics_only,
        "steps_per_run": steps,
        "batch_scenarios": n_batch,
        "batch_s": t_batch,
        "batch_scenario_steps_per_s": throughput,
        "paper_grid_45_points_s": t_sweep,
        "switching_single_run_metrics_only_s": sw_metrics_only,
        "switching_batch_scenarios": n_sw,
        "switching_batch_s": t_sw_batch,
        "switching_batch_scenario_steps_per_s": sw_throughput,
        "switching_over_average_time": sw_metrics_only / metrics_only,
        "switching_over_average_throughput": sw_throughput / throughput,
        "fe_single_run_metrics_only_s": fe_metrics_only,
        "fe_batch_scenarios": n_fe,
        "fe_batch_s": t_fe_batch,
        "fe_batch_scenario_steps_per_s": fe_throughput,
        "fe_over_dq_time": fe_over_dq_time,
        "fe_over_dq_throughput": fe_over_dq_throughput,
        "fe_batch_first_s": t_fe_first,
        "fe_new_scenario_once_s": fe_new_scenario,
        "threads": int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count() or 1)),
        "peak_rss_MiB": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }
    if compile:
        out.update(compile_times())
    return out
