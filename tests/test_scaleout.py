"""Chunked runs give the same numbers as one batch: any chunk size, any
number of threads, and on a Dask cluster."""

import numpy as np
import pandas as pd
import pytest

from spmsm.control import tuning
from spmsm.model.parameters import PAPER
from spmsm.sim.scaleout import Progress, check_workers, run_rows_chunked
from spmsm.sim.run import run_rows, scenario_rows


def _rows(n=40):
    rng = np.random.default_rng(1)
    g = tuning.matched(PAPER)
    gains = [g.scaled(a, b) for a, b in rng.uniform([0.3, 0.5], [3.0, 3.0], size=(n, 2))]
    perturbs = [{"Rs": f[0], "J": f[1]} for f in rng.uniform([0.8, 1.0], [1.2, 1.5], size=(n, 2))]
    return scenario_rows(PAPER, gains, perturbs)


def test_chunks_and_threads_do_not_change_results():
    rows = _rows()
    whole = run_rows(PAPER, rows)[0]
    for chunk, workers in ((7, 1), (16, 2), (1000, None)):
        pd.testing.assert_frame_equal(
            run_rows_chunked(PAPER, rows, chunk_size=chunk, workers=workers, progress=False), whole)


def test_workers_are_checked():
    with pytest.raises(ValueError, match="--workers"):
        check_workers(0)
    assert check_workers(None) >= 1


def test_progress_counts_to_the_total(capsys):
    bar = Progress(10, "x", enabled=True)
    bar.update(4)
    bar.update(6)
    err = capsys.readouterr().err
    assert "10/10" in err and err.endswith("\n")


def test_dask_local_cluster_gives_identical_results():
    distributed = pytest.importorskip("distributed")
    rows = _rows(24)
    local = run_rows_chunked(PAPER, rows, chunk_size=5, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        remote = run_rows_chunked(PAPER, rows, chunk_size=5, scheduler=cluster.scheduler_address,
                                  progress=False)
    pd.testing.assert_frame_equal(remote, local)


def test_unreachable_scheduler_is_a_clear_error(monkeypatch):
    from spmsm.sim import scaleout
    monkeypatch.setattr(scaleout, "CONNECT_TIMEOUT_S", 1.0)   # a refused port waits it out
    with pytest.raises(ValueError, match="cannot reach"):
        run_rows_chunked(PAPER, _rows(2), scheduler="tcp://127.0.0.1:9", progress=False)
