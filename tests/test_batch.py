"""A batch gives exactly the numbers of one-at-a-time runs, whatever its size,
order or thread count."""

import numba
import numpy as np
import pandas as pd
import pytest

from spmsm.control import tuning
from spmsm.model.parameters import PAPER
from spmsm.sim.batch import simulate_batch
from spmsm.sim.run import simulate


def _scenarios():
    g = tuning.matched(PAPER)
    gains = [tuning.manual(PAPER), g, g.scaled(1.4, 1.2), g.scaled(30, 1), g.scaled(1, 40),
             g.scaled(1e4, 1e3)]
    perturbs = [None, {"Rs": 1.2}, {"Ldq": 0.8, "J": 1.5}, None, {"psi_f": 0.9}, None]
    return gains, perturbs


def test_batch_equals_single_bit_for_bit():
    gains, perturbs = _scenarios()
    batch = simulate_batch(PAPER, gains, perturbs)
    for i, (g, p) in enumerate(zip(gains, perturbs)):
        single = simulate(PAPER, g, p).metrics
        for key, value in batch.iloc[i].items():
            if isinstance(value, float) and np.isnan(value):
                assert np.isnan(single[key]), (i, key)
            else:
                assert single[key] == value, (i, key)


def test_batch_order_and_threads_do_not_change_results():
    gains, perturbs = _scenarios()
    a = simulate_batch(PAPER, gains * 8, perturbs * 8)
    rev = simulate_batch(PAPER, gains[::-1], perturbs[::-1]).iloc[::-1].reset_index(drop=True)
    pd.testing.assert_frame_equal(a.iloc[:6], rev)
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = simulate_batch(PAPER, gains * 8, perturbs * 8)
    finally:
        numba.set_num_threads(before)
    pd.testing.assert_frame_equal(a, one)


def test_unstable_gains_are_reported_not_hidden():
    gains, perturbs = _scenarios()
    df = simulate_batch(PAPER, gains, perturbs)
    # manual never reaches a limit; matched (Rs + 20 %) and the optimized point
    # (L - 20 %, J + 50 %) touch the voltage limit at the load step
    assert list(df.status[:3]) == ["ok", "limited", "limited"]
    assert list(df.limit[:3]) == ["", "voltage", "voltage"]
    assert (df.status[3:] == "unstable").all()
    assert df.loc[3:, "load_drop_rpm"].isna().all()
    # they are limit cycles held by the limits: bounded, run to the end, oscillating
    assert (df.oscillating[3:] == 1.0).all() and (df.diverged[3:] == 0.0).all()
    run = simulate(PAPER, gains[3])
    assert not run.bounded and run.trace.t_s.iloc[-1] == pytest.approx(PAPER.scenario.t_end)
    # without the voltage limit the same current gains diverge, and the run stops early
    no_limit = PAPER.updated({"Vdc": 1e7})
    run = simulate(no_limit, gains[4])
    assert not run.bounded and run.metrics["diverged"] == 1.0
    assert run.trace.t_s.iloc[-1] < 0.01
    assert np.isfinite(run.trace.to_numpy()).all()
