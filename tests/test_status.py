"""Each status of :mod:`spmsm.sim.status` on a run that is known to have it.

The rules are those of :mod:`spmsm.sim.kernel` (module text): unstable =
diverged or a sustained oscillation; not_reached = below the band at the end
of a phase with a limit acting; not_settled = a start or recovery time
undefined (or out of band at the end) with no limit to blame; limited =
settled with a limit acting somewhere; ok = the rest.
"""

import math

import numpy as np
import pytest

from spmsm.control import tuning
from spmsm.model.parameters import PAPER
from spmsm.sim import status
from spmsm.sim.layout import INDICATORS
from spmsm.sim.run import TABLE5_METRICS, simulate
from spmsm.studies import schemes

U_MAX = PAPER.motor.Vdc / math.sqrt(3)           # 311.77 V, linear-region SVPWM


def _matched(values=None, perturb=None):
    p = PAPER.updated(values or {})
    return p, simulate(p, tuning.matched(p), perturb)


# -- limited -------------------------------------------------------------------


def test_at_4640_rpm_and_light_load_the_drive_is_limited_with_every_metric():
    """4640 r/min needs more than Vdc/sqrt(3) with i_d = 0 (the EMF alone is
    311.0 V): the speed settles 0.53 % below n_ref, inside the +-2 % band, at
    |u| = 311.8 V, unloaded and under 0.5 N m."""
    p, run = _matched({"n_ref": 4640, "T_load": 0.5})
    m, tr = run.metrics, run.trace
    assert run.status == status.LIMITED
    assert all(np.isfinite(m[k]) for k in (*INDICATORS, "F")), m
    assert "voltage" in m["limit"]
    assert m["u_peak_V"] == pytest.approx(U_MAX, rel=1e-9)
    assert m["v_limit_time_s"] > 0.4                  # at the limit most of the run
    assert m["shortfall_rpm"] == 0.0
    n_end = tr.n_rpm.iloc[-1]
    assert n_end == pytest.approx(4640 * (1 - 0.0053), rel=5e-4)   # below n_ref, in band


def test_at_4400_rpm_the_reference_is_reached():
    p, run = _matched({"n_ref": 4400, "T_load": 2.0})
    assert status.is_valid(run.status)
    assert run.metrics["shortfall_rpm"] == 0.0
    assert run.trace.n_rpm.iloc[-1] == pytest.approx(4400.0, rel=1e-6)


# -- not reached -------------------------------------------------------------------


def test_at_4640_rpm_under_2_Nm_the_load_window_is_not_reached():
    """Under 2 N m the voltage limit holds the speed at 4441.7 r/min, 4.3 %
    below n_ref: the load window ends below the band with the limit acting.
    The unloaded phases end in the band; the load drop and the start time
    stay defined, the recovery time (and F) are not."""
    p, run = _matched({"n_ref": 4640, "T_load": 2.0})
    m, tr = run.metrics, run.trace
    assert run.status == status.NOT_REACHED
    k_off = round(p.scenario.t_load_off / p.timing.h)
    n_load_end = tr.n_rpm.iloc[k_off - 1]
    assert m["shortfall_rpm"] == pytest.approx(4640 - n_load_end, rel=1e-12)
    assert m["shortfall_rpm"] == pytest.approx(198.3, abs=0.1)
    assert math.isnan(m["recovery_time_s"]) and math.isnan(m["F"])
    assert np.isfinite(m["load_drop_rpm"]) and np.isfinite(m["start_time_s"])
    assert abs(tr.n_rpm.iloc[-1] / 4640 - 1) < p.scenario.band         # unloaded: in band
    assert m["limit"] == "voltage+current"


def test_6000_rpm_is_not_reached_with_its_shortfall():
    """6000 r/min needs an EMF of 402 V: never inside the band, at the
    voltage limit from the ramp on."""
    p, run = _matched({"n_ref": 6000, "T_load": 2.0})
    m = run.metrics
    assert run.status == status.NOT_REACHED
    assert m["shortfall_rpm"] > 1000.0
    assert math.isnan(m["start_time_s"]) and math.isnan(m["recovery_time_s"])
    assert np.isfinite(m["overshoot_pct"]) and m["overshoot_pct"] < -20.0
    assert m["u_peak_V"] == pytest.approx(U_MAX, rel=1e-9) and m["v_limit_time_s"] > 0.4


# -- not settled ---------------------------------------------------------------------


def test_a_very_slow_speed_loop_is_not_settled_and_no_limit_is_blamed():
    g = tuning.matched(PAPER).scaled(0.03, 1.0)
    run = simulate(PAPER, g)
    m = run.metrics
    assert run.status == status.NOT_SETTLED
    assert math.isnan(m["start_time_s"]) and math.isnan(m["recovery_time_s"])
    assert m["limit"] == "" and m["shortfall_rpm"] == 0.0
    assert m["oscillating"] == 0.0                # a slow ring, not a limit cycle
    assert np.isfinite(m["load_drop_rpm"])


def test_a_slowly_decaying_ring_is_not_an_oscillation():
    """Speed gains x 0.1: the speed still rings by 14 r/min at the end of the
    run, but its swings shrink window after window."""
    run = simulate(PAPER, tuning.matched(PAPER).scaled(0.1, 1.0))
    assert run.metrics["osc_speed_pp_rpm"] > 5.0
    assert run.metrics["oscillating"] == 0.0
    assert run.status == status.OK


# -- unstable --------------------------------------------------------------------------


def test_a_speed_loop_limit_cycle_is_unstable_by_oscillation_not_divergence():
    """Speed gains x 3 with one sample of speed-loop delay: a bounded limit
    cycle of about 430 r/min held by both limits, to the end of the run."""
    p = PAPER.updated({"speed_delay": 1})
    run = simulate(p, tuning.matched(p).scaled(3.0, 1.0))
    m = run.metrics
    assert run.status == status.UNSTABLE and not run.bounded
    assert m["oscillating"] == 1.0 and m["diverged"] == 0.0
    assert m["osc_speed_pp_rpm"] > 100.0
    assert run.trace.t_s.iloc[-1] == pytest.approx(p.scenario.t_end)   # ran to the end
    last = run.trace[run.trace.t_s >= 0.55]
    assert last.n_rpm.max() - last.n_rpm.min() > 100.0                # and it is there
    assert all(math.isnan(m[k]) for k in INDICATORS)
    assert m["limit"] == "voltage+current"


def test_a_current_loop_limit_cycle_is_unstable_through_its_small_ripple():
    """Current gains x 10: the current loop oscillates at the voltage limit;
    through the inertia the speed moves by only 0.007 r/min, the current by
    0.03 A, while the speed loop still recovers from the load step."""
    run = simulate(PAPER, tuning.matched(PAPER).scaled(1.0, 10.0))
    m = run.metrics
    assert run.status == status.UNSTABLE
    assert m["oscillating"] == 1.0 and m["diverged"] == 0.0
    assert 0.003 < m["osc_speed_pp_rpm"] < 0.02
    assert 0.02 < m["osc_iq_pp_A"] < 0.05
    assert m["v_limit_time_s"] > 0.5 and m["limit"] == "voltage"
    last = run.trace[run.trace.t_s >= 0.575]
    assert (np.hypot(last.ud_V, last.uq_V) > U_MAX * (1 - 1e-9)).mean() > 0.9


def test_a_divergent_run_is_unstable_and_stops():
    p = PAPER.updated({"Vdc": 1e7})                 # no voltage limit to hold it
    run = simulate(p, tuning.matched(p).scaled(1.0, 40.0))
    m = run.metrics
    assert run.status == status.UNSTABLE
    assert m["diverged"] == 1.0 and m["oscillating"] == 0.0
    assert run.trace.t_s.iloc[-1] < 0.01
    assert math.isnan(m["osc_speed_pp_rpm"])


# -- the paper's runs ----------------------------------------------------------------


@pytest.mark.parametrize("scheme", schemes.SCHEMES)
def test_the_papers_nominal_runs_are_valid_and_settled(scheme):
    run = simulate(PAPER, schemes.scheme(scheme, PAPER))
    m = run.metrics
    assert status.is_valid(run.status)
    assert all(np.isfinite(m[k]) for k in TABLE5_METRICS)
    assert m["oscillating"] == 0.0 and m["osc_speed_pp_rpm"] == 0.0 and m["osc_iq_pp_A"] == 0.0
    if scheme == "manual":
        assert run.status == status.OK and m["u_peak_V"] < 0.6 * U_MAX
    else:
        # matched and optimized touch the voltage limit for a few current
        # samples at the load step: limited, and honestly so
        assert run.status == status.LIMITED and m["limit"] == "voltage"
        assert 0.0 < m["v_limit_time_s"] <= 1e-3
        assert m["u_peak_V"] == pytest.approx(U_MAX, rel=1e-9)


def test_a_load_beyond_the_current_limit_is_not_reached_not_unstable():
    """T_L = 30 N m needs 31 A of i_q; iq_max is 19.9 A.  The load drives the
    motor backwards (a hoist overload), its currents stay bounded, and it
    runs back up once the load is removed: not a loop going unstable."""
    p, run = _matched({"T_load": 30.0})
    m, tr = run.metrics, run.trace
    assert run.status == status.NOT_REACHED and "current" in m["limit"]
    window = tr[(tr.t_s > 0.35) & (tr.t_s < 0.4)]
    assert window.n_rpm.max() < 0.0                               # driven backwards
    assert tr.iq_A.abs().max() < 3 * p.motor.iq_max                # bounded currents
    assert m["shortfall_rpm"] == pytest.approx(1500.0 - tr[tr.t_s < 0.4].n_rpm.iloc[-1], rel=1e-3)
    assert tr.n_rpm.iloc[-1] == pytest.approx(1500.0, rel=0.02)    # back once unloaded
