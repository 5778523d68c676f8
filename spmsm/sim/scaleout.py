"""Many scenarios in chunks: all local cores, or an existing Dask cluster.

Sweeps, Monte Carlo and worst-case searches hand their kernel rows (see
:func:`spmsm.sim.run.scenario_row`) to :func:`run_rows_chunked`.  The rows
are cut into fixed chunks; each chunk is one call of the compiled kernel,
which runs its scenarios in parallel threads.  Locally, ``workers`` sets the
number of those threads (default: all cores).  With ``scheduler`` (the
address of a running ``dask.distributed`` scheduler, e.g.
``tcp://10.0.0.5:8786``) the chunks are submitted to that cluster instead.
Every scenario is independent and the chunks are put back in order, so the
result is the same, bit for bit, whatever the chunk size, the number of
workers or where they ran.
"""

from __future__ import annotations

import sys
import time
from typing import Callable

import numba
import numpy as np
import pandas as pd

from spmsm.model.parameters import Parameters
from spmsm.base.processes import CONNECT_TIMEOUT_S
from spmsm.sim.run import run_rows

DEFAULT_CHUNK = 256


def available_workers() -> int:
    """Threads the kernel may use here (all cores)."""
    return numba.config.NUMBA_NUM_THREADS


def check_workers(workers: int | None) -> int:
    """``workers`` or all cores; raises ValueError naming the option."""
    if workers is None:
        return available_workers()
    if workers < 1 or workers > available_workers():
        raise ValueError(f"option '--workers' must be between 1 and {available_workers()} "
                         f"(got {workers})")
    return workers


class Progress:
    """A one-line progress bar on stderr, only where stderr is a terminal
    (or when forced), so that logs and notebooks stay clean."""

    def __init__(self, total: int, label: str, enabled: bool | None = None):
        self.total, self.label, self.done = total, label, 0
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.t0 = time.perf_counter()

    def update(self, n: int) -> None:
        self.done += n
        if not self.enabled:
            return
        frac = self.done / max(self.total, 1)
        bar = "#" * int(30 * frac)
        rate = self.done / max(time.perf_counter() - self.t0, 1e-9)
        sys.stderr.write(f"\r{self.label} [{bar:<30}] {self.done}/{self.total} "
                         f"({rate:.0f} scenarios/s)")
        if self.done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _run_chunk(params: Parameters, rows: np.ndarray, flux_map=None) -> pd.DataFrame:
    frame, _ = run_rows(params, rows, flux_map=flux_map)
    return frame


def run_rows_chunked(params: Parameters, rows: np.ndarray, *, workers: int | None = None,
                     scheduler: str | None = None, chunk_size: int = DEFAULT_CHUNK,
                     progress: bool | None = None, label: str = "simulating",
                     flux_map=None) -> pd.DataFrame:
    """Metrics of every row of ``rows`` (shape (n, len(layout.ROW)), :mod:`spmsm.sim.layout`), in order.
    ``flux_map``: the :class:`~spmsm.model.flux_map.FluxMap` of ``plant=fe``
    when not read from ``fe_maps``."""
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    n = rows.shape[0]
    chunks = [rows[i:i + chunk_size] for i in range(0, n, chunk_size)] or [rows]
    bar = Progress(n, label, progress)
    if scheduler:
        frames = _run_on_dask(params, chunks, scheduler, bar.update, flux_map)
    else:
        threads = check_workers(workers)
        before = numba.get_num_threads()
        numba.set_num_threads(threads)
        try:
            frames = []
            for chunk in chunks:
                frames.append(_run_chunk(params, chunk, flux_map))
                bar.update(len(chunk))
        finally:
            numba.set_num_threads(before)
    return pd.concat(frames, ignore_index=True)



def _run_on_dask(params: Parameters, chunks: list[np.ndarray], address: str,
                 on_done: Callable[[int], None], flux_map=None) -> list[pd.DataFrame]:
    try:
        from distributed import Client
    except ImportError:                                   # pragma: no cover
        raise ValueError("option '--scheduler' needs dask.distributed installed") from None
    try:
        client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise ValueError(f"option '--scheduler': cannot reach '{address}' ({exc})") from None
    try:
        futures = client.map(_run_chunk, [params] * len(chunks), chunks,
                             [flux_map] * len(chunks), pure=False)
        frames = []
        for chunk, future in zip(chunks, futures):      # in order; the rest run meanwhile
            frames.append(client.gather(future))
            on_done(len(chunk))
        return frames
    finally:
        client.close()

