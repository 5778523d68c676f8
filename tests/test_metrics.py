"""Metrics on synthetic signals with known answers, and against the kernel."""

import math

import numpy as np
import pytest

from spmsm.sim import metrics
from spmsm.control import tuning
from spmsm.studies import schemes
from spmsm.model.parameters import PAPER
from spmsm.sim.run import simulate


def test_sustained_band_entry_interpolates_the_last_crossing():
    t = np.linspace(0, 1, 1001)
    x = np.exp(-5 * t) * np.cos(40 * t)            # decaying oscillation
    lo, hi = -0.05, 0.05
    entry = metrics.sustained_band_entry(t, x, lo, hi)
    outside = np.flatnonzero((x < lo) | (x > hi))
    assert t[outside[-1]] < entry <= t[outside[-1] + 1]
    k = outside[-1]
    edge = hi if x[k] > hi else lo
    assert x[k] + (x[k + 1] - x[k]) * (entry - t[k]) / (t[k + 1] - t[k]) == pytest.approx(edge)


def test_band_entry_is_nan_when_the_signal_ends_outside():
    t = np.linspace(0, 1, 11)
    assert math.isnan(metrics.sustained_band_entry(t, t, -0.5, 0.5))
    assert metrics.sustained_band_entry(t, np.zeros(11), -0.5, 0.5) == 0.0


def test_ramp_first_crossing_and_start_time():
    t = np.linspace(0, 0.2, 2001)
    n = np.minimum(t / 0.1, 1.0) * 1000.0
    assert metrics.first_crossing(t, n, 980.0) == pytest.approx(0.098)
    assert metrics.start_time(t, n, 1000.0, 0.02, 0.2) == pytest.approx(0.098)


def test_overshoot_drop_and_recovery_of_a_synthetic_response():
    t = np.arange(0, 0.6, 1e-5)
    n = np.full_like(t, 1500.0)
    n[(t > 0.12) & (t < 0.2)] += 30 * np.exp(-(t[(t > 0.12) & (t < 0.2)] - 0.13) ** 2 / 1e-5)
    on = (t >= 0.2) & (t < 0.4)
    tau = t[on] - 0.2
    n[on] = 1500 - 100 * (tau / 0.002) * np.exp(1 - tau / 0.002)    # peak 100 at 2 ms
    assert metrics.overshoot_pct(t, n, 1500, 0.2) == pytest.approx(2.0, rel=1e-6)
    assert metrics.load_drop_rpm(t, n, 1500, 0.2, 0.4) == pytest.approx(100.0, rel=1e-6)
    rec = metrics.recovery_time(t, n, 1500, 0.02, 0.2, 0.4)
    # 100 x e^(1-x) = 30 on the falling side
    from scipy.optimize import brentq
    x = brentq(lambda x: 100 * x * math.exp(1 - x) - 30, 1.0, 20.0)
    assert rec == pytest.approx(x * 0.002, rel=1e-4)


def test_iq_error_of_known_signals():
    t = np.linspace(0, 1, 100001)
    assert metrics.iq_error_rms(t, np.sin(2 * np.pi * 5 * t), np.zeros_like(t)) == \
        pytest.approx(1 / math.sqrt(2), rel=1e-6)
    assert metrics.iq_error_rms(t, np.full_like(t, 3.0), np.ones_like(t)) == pytest.approx(2.0)


def test_cost_F_eq14():
    assert metrics.cost_F(1.0, 100.0, 0.01, 0.5) == pytest.approx(1 + 1 + 1 + 1)


@pytest.mark.parametrize("scheme", schemes.SCHEMES)
def test_kernel_metrics_equal_the_array_metrics_on_the_trace(scheme):
    run = simulate(PAPER, schemes.scheme(scheme, PAPER))
    tr, m, s = run.trace, run.metrics, PAPER.scenario
    t, n = tr.t_s.to_numpy(), tr.n_rpm.to_numpy()
    assert m["overshoot_pct"] == pytest.approx(metrics.overshoot_pct(t, n, s.n_ref, s.t_load_on), rel=1e-12)
    assert m["load_drop_rpm"] == pytest.approx(
        metrics.load_drop_rpm(t, n, s.n_ref, s.t_load_on, s.t_load_off), rel=1e-12)
    assert m["recovery_time_s"] == pytest.approx(
        metrics.recovery_time(t, n, s.n_ref, s.band, s.t_load_on, s.t_load_off), rel=1e-9)
    assert m["start_time_s"] == pytest.approx(
        metrics.start_time(t, n, s.n_ref, s.band, s.t_load_on), rel=1e-12)
    assert m["iq_error_A"] == pytest.approx(
        metrics.iq_error_rms(t, tr.iq_A.to_numpy(), tr.iq_ref_A.to_numpy()), rel=1e-9)
    assert m["F"] == pytest.approx(metrics.cost_F(m["overshoot_pct"], m["load_drop_rpm"],
                                                  m["recovery_time_s"], m["iq_error_A"]))


def _limit_counts(run, params):
    """Voltage- and current-limited samples counted on the trace (no delays:
    the trace's voltage and i_q* are the limited commands themselves)."""
    tr, m = run.trace, params.motor
    n_i = params.steps_per_current_sample
    n_w = n_i * params.current_samples_per_speed_sample
    k = np.arange(len(tr) - 1)                                 # samples at t_end hold for no time
    u = np.hypot(tr.ud_V.to_numpy(), tr.uq_V.to_numpy())[:-1]
    at_u = (k % n_i == 0) & (u >= m.Vdc / math.sqrt(3) * (1 - 1e-12))
    at_i = (k % n_w == 0) & (np.abs(tr.iq_ref_A.to_numpy()[:-1]) >= m.iq_max)
    return int(at_u.sum()), int(at_i.sum())


@pytest.mark.parametrize("values", [{}, {"iq_max": 10.5}, {"n_ref": 4400, "T_load": 2.0}],
                         ids=["paper", "iq_max_10.5A", "4400rpm"])
def test_limit_times_count_the_limited_samples_of_the_trace(values):
    p = PAPER.updated(values)
    run = simulate(p, tuning.matched(p))
    n_u, n_i = _limit_counts(run, p)
    assert n_u > 0                                 # the voltage limit acts in all three
    assert run.metrics["v_limit_time_s"] == pytest.approx(n_u * p.timing.Tsi, rel=1e-12)
    assert run.metrics["i_limit_time_s"] == pytest.approx(n_i * p.timing.Tsw, rel=1e-12, abs=0)
    assert (n_i > 0) == ("iq_max" in values)
    assert run.metrics["limit"] == ("voltage+current" if n_i else "voltage")


