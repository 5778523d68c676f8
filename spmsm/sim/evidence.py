"""What the kernel measures of a run while it runs: the indicators of
Section 4 and Eq. 15, the limits' activity, the swings of the oscillation
test, and from them the status (:mod:`spmsm.sim.status`, whose module text
states the rules) and the metrics row (:data:`spmsm.sim.layout.METRICS`).

Each piece takes the run's :class:`~spmsm.sim.records.RunSchedule` ``e``
and a state record, and returns the next one; they are inlined into the
kernel (:mod:`spmsm.sim.kernel`), which calls each from one place.

Bookkeeping: ``v_limit_time_s`` is Tsi times the number of current samples
whose voltage command exceeded the limit (each holds for Tsi);
``i_limit_time_s`` is Tsw times the number of speed samples whose
unlimited current command exceeded the clip (with field weakening, the
current circle's sqrt(iq_max^2 - i_d*^2) at the latest i_d*).  The samples
at t_end, which hold for no time inside the run, are not counted.
"""

from __future__ import annotations

import math

from spmsm.base.frames import rad_s_to_rpm
from spmsm.base.jit import compiled
from spmsm.sim.layout import M
from spmsm.sim.metrics import band_entry_update, level_crossing_update
from spmsm.sim.oscillation import (OSC_WINDOWS, osc_close_window, osc_sample, osc_start,
                                   osc_verdict)
from spmsm.sim.records import LimitState, MetricsState, SwingState
from spmsm.sim.status import (CODE_LIMITED, CODE_NOT_REACHED, CODE_NOT_SETTLED, CODE_OK,
                              CODE_UNSTABLE)


@compiled(inline=True)
def new_metrics():
    """The indicators before the first step."""
    nan = math.nan
    return MetricsState(nan, nan, nan, nan, -1e300, 1e300, nan, nan, nan, 0.0, 0.0, 0.0, 0.0,
                        0.0, 0.0, nan, nan, False)


@compiled(inline=True)
def metrics_sample(e, m, k, t, w, i_q):
    """The indicators at step ``k`` (time ``t``, speed ``w`` rad/s): in the
    start-up window the start time (sustained band entry), the first band
    entry, the 10 % and 90 % crossings (s) and the highest speed; in the load
    window its band entry, the lowest speed (r/min) and the ITAE of the speed
    error, sum of (t - t_on)|n_ref - n| h (r/min s^2); the peak |i_q|, the
    last quarter of the unloaded end out of the band."""
    n = rad_s_to_rpm(w)
    start_entry, first_band, rise10, rise90 = m.start_entry, m.first_band, m.rise10, m.rise90
    n_max, n_min, rec_entry, itae = m.n_max, m.n_min, m.rec_entry, m.itae
    n_end0, n_end1 = m.n_end0, m.n_end1
    if k < e.k_on:
        start_entry = band_entry_update(start_entry, m.t_prev, m.n_prev, t, n, e.lo, e.hi)
        first_band = level_crossing_update(first_band, m.t_prev, m.n_prev, t, n, e.lo)
        rise10 = level_crossing_update(rise10, m.t_prev, m.n_prev, t, n, 0.1 * e.n_ref)
        rise90 = level_crossing_update(rise90, m.t_prev, m.n_prev, t, n, 0.9 * e.n_ref)
        if n > n_max:
            n_max = n
        n_end0 = n
    elif k < e.k_off:                             # the load step restarts the band entry
        rec_entry = band_entry_update(rec_entry, m.t_prev if k > e.k_on else math.nan,
                                      m.n_prev, t, n, e.lo, e.hi)
        if n < n_min:
            n_min = n
        itae += (t - e.t_on) * abs(e.n_ref - n) * e.h
        n_end1 = n
    iq_peak = m.iq_peak
    if abs(i_q) > iq_peak:
        iq_peak = abs(i_q)
    out_final = m.out_final or (k >= e.k_final0 and (n < e.lo or n > e.hi))
    return MetricsState(start_entry, first_band, rise10, rise90, n_max, n_min, rec_entry, t, n,
                        m.sq_all, m.sq_load, m.sq_steady, iq_peak, m.u_peak, itae, n_end0,
                        n_end1, out_final)


@compiled(inline=True)
def voltage_peak(m, u_d, u_q):
    """The peak |u| of the commands so far (V; |u| changes only at a current sample)."""
    u_now = math.sqrt(u_d * u_d + u_q * u_q)
    if not u_now > m.u_peak:
        return m
    return MetricsState(m.start_entry, m.first_band, m.rise10, m.rise90, m.n_max, m.n_min,
                        m.rec_entry, m.t_prev, m.n_prev, m.sq_all, m.sq_load, m.sq_steady,
                        m.iq_peak, u_now, m.itae, m.n_end0, m.n_end1, m.out_final)


@compiled(inline=True)
def iq_error_step(e, m, k, err0, err1):
    """Eq. 15 error as a time integral over step ``k`` (trapezoid of the
    squared error between its two ends, A^2 s; the reference is constant
    within the step, so this converges as h^2), into the whole-run, the load
    window and the pre-load steady-state sums."""
    sq_step = 0.5 * e.h * (err0 * err0 + err1 * err1)
    sq_load = m.sq_load + sq_step if (k >= e.k_on and k < e.k_off) else m.sq_load
    sq_steady = m.sq_steady + sq_step if (k >= e.k_steady0 and k < e.k_on) else m.sq_steady
    return MetricsState(m.start_entry, m.first_band, m.rise10, m.rise90, m.n_max, m.n_min,
                        m.rec_entry, m.t_prev, m.n_prev, m.sq_all + sq_step, sq_load, sq_steady,
                        m.iq_peak, m.u_peak, m.itae, m.n_end0, m.n_end1, m.out_final)


@compiled(inline=True)
def _phase_quarter(e, lim, k):
    """(lim0, lim1, lim2) with the phase whose last quarter holds step ``k``
    marked: start-up [k_steady0, k_on), the load window [k_load_q, k_off),
    the unloaded end [k_final0, n_steps]."""
    lim0, lim1, lim2 = lim.lim0, lim.lim1, lim.lim2
    if k >= e.k_steady0 and k < e.k_on:
        lim0 = True
    elif k >= e.k_load_q and k < e.k_off:
        lim1 = True
    elif k >= e.k_final0:
        lim2 = True
    return lim0, lim1, lim2


@compiled(inline=True)
def speed_limit(e, lim, k, clipped, towards):
    """The clip of the speed sample at step ``k`` (``towards``: pushing
    towards the reference), counted for its time and in its phase's last
    quarter."""
    if not clipped:
        return LimitState(lim.n_v_limited, lim.n_i_limited, lim.n_v_last, lim.lim0, lim.lim1,
                          lim.lim2, towards)
    lim0, lim1, lim2 = _phase_quarter(e, lim, k)
    n_i = lim.n_i_limited + 1 if k < e.n_steps else lim.n_i_limited
    return LimitState(lim.n_v_limited, n_i, lim.n_v_last, lim0, lim1, lim2, towards)


@compiled(inline=True)
def voltage_limit(e, lim, k, limited):
    """The voltage limit of the current sample at step ``k``, counted for its
    time, in the last oscillation window and in its phase's last quarter."""
    if not limited:
        return lim
    lim0, lim1, lim2 = _phase_quarter(e, lim, k)
    n_v = lim.n_v_limited + 1 if k < e.n_steps else lim.n_v_limited
    n_v_last = lim.n_v_last + 1 if k >= e.k_last0 else lim.n_v_last
    return LimitState(n_v, lim.n_i_limited, n_v_last, lim0, lim1, lim2, lim.i_clip_now)


@compiled(inline=True)
def swing_sample(e, s, k, n, i_q):
    """The oscillation windows over the second half of the unloaded end."""
    if k < e.k_obs0 or k < e.k_off:
        return s
    osc_n, osc_i, win_end, n_closed = s.osc_n, s.osc_i, s.win_end, s.n_closed
    if k == e.k_obs0:
        osc_n = osc_start(n)
        osc_i = osc_start(i_q)
    elif k == win_end and n_closed < OSC_WINDOWS - 1:
        osc_n = osc_close_window(osc_n, n_closed)
        osc_i = osc_close_window(osc_i, n_closed)
        n_closed += 1
        win_end += e.win_len
    return SwingState(osc_sample(osc_n, n, e.delta_n), osc_sample(osc_i, i_q, e.delta_i),
                      win_end, n_closed)


@compiled(inline=True)
def oscillation(e, s, lim, n_end):
    """The oscillation verdict at the end of a bounded run
    (:mod:`spmsm.sim.oscillation`).  Returns ``(oscillating, speed swing
    r/min, current swing A)``."""
    rep_n, halves_n, swing_n, _, _ = osc_verdict(osc_close_window(s.osc_n, s.n_closed))
    rep_i, _, _, last_i, swing_i = osc_verdict(osc_close_window(s.osc_i, s.n_closed))
    # a current-loop limit cycle is held by the voltage limit: it must act
    # on at least half of the current samples of the last window
    held = 2 * lim.n_v_last * e.Ni >= e.n_steps + 1 - e.k_last0
    # ... except, on the FE plant, in a run that ends short of its band: the
    # voltage limit then holds the PIs because the speed cannot be reached,
    # and the current ripples by what the back-EMF harmonics force through
    # the winding alone; only a swing beyond that is the loop's
    forced_i = e.fe and n_end < e.lo and swing_i <= e.delta_i_held
    oscillating = s.n_closed == OSC_WINDOWS - 1 and (
        (rep_n and halves_n) or (rep_i and last_i and held and not forced_i))
    return oscillating, swing_n, swing_i


@compiled(inline=True)
def _shortfall(e, n_end, limit_at_end):
    """n_ref - n_end (r/min) when the phase ended below the band with a limit
    acting in its last quarter, else NaN."""
    if limit_at_end and n_end < e.lo:
        return e.n_ref - n_end
    return math.nan


@compiled(inline=True)
def status_of(e, m, lim, diverged, oscillating):
    """The status code (:mod:`spmsm.sim.status`) and the shortfall (r/min;
    NaN when unstable, 0 for every other status but ``not_reached``).
    Returns ``(code, shortfall)``."""
    if diverged or oscillating:
        return CODE_UNSTABLE, math.nan
    worst = -1.0
    for s in (_shortfall(e, m.n_end0, lim.lim0 and e.beyond_u),
              _shortfall(e, m.n_end1, lim.lim1 and e.beyond_l),
              _shortfall(e, m.n_prev, lim.lim2 and e.beyond_u)):
        if not math.isnan(s) and s > worst:
            worst = s
    if worst >= 0.0:
        return CODE_NOT_REACHED, worst
    if math.isnan(m.start_entry) or math.isnan(m.rec_entry - e.t_on) or m.out_final:
        return CODE_NOT_SETTLED, 0.0
    if lim.n_v_limited > 0 or lim.n_i_limited > 0:
        return CODE_LIMITED, 0.0
    return CODE_OK, 0.0


@compiled(inline=True)
def _indicator(code, value):
    """An indicator as written: NaN for an unstable run."""
    return math.nan if code == CODE_UNSTABLE else value


@compiled(inline=True)
def write_metrics(metrics, e, m, lim, c, diverged, oscillating, swing_n, swing_i):
    """Fill one metrics row (:data:`spmsm.sim.layout.METRICS`) but the
    energies; ``c`` the :class:`~spmsm.sim.records.ControllerValues`."""
    code, shortfall = status_of(e, m, lim, diverged, oscillating)
    t_run = e.n_steps * e.h
    metrics[M.status] = code
    metrics[M.start_time_s] = _indicator(code, m.start_entry)
    metrics[M.overshoot_pct] = _indicator(code, (m.n_max - e.n_ref) / e.n_ref * 100.0)
    metrics[M.load_drop_rpm] = _indicator(code, e.n_ref - m.n_min)
    metrics[M.recovery_time_s] = _indicator(code, m.rec_entry - e.t_on)
    metrics[M.iq_error_A] = _indicator(code, math.sqrt(m.sq_all / t_run))        # Eq. 15, run
    metrics[M.iq_error_load_A] = _indicator(code, math.sqrt(m.sq_load / ((e.k_off - e.k_on)
                                                                          * e.h)))
    metrics[M.iq_error_steady_A] = _indicator(code, math.sqrt(
        m.sq_steady / ((e.k_on - e.k_steady0) * e.h)))
    metrics[M.rise_time_s] = _indicator(code, m.rise90 - m.rise10)
    metrics[M.t_first_band_s] = _indicator(code, m.first_band)
    metrics[M.iq_peak_A] = _indicator(code, m.iq_peak)
    metrics[M.u_peak_V] = _indicator(code, m.u_peak)
    metrics[M.itae_load] = _indicator(code, m.itae)
    metrics[M.shortfall_rpm] = _indicator(code, shortfall)
    metrics[M.v_limit_time_s] = lim.n_v_limited * (e.Ni * e.h)
    metrics[M.i_limit_time_s] = lim.n_i_limited * c.Tsw
    metrics[M.osc_speed_pp_rpm] = swing_n
    metrics[M.osc_iq_pp_A] = swing_i
    metrics[M.diverged] = 1.0 if diverged else 0.0
    metrics[M.oscillating] = 1.0 if oscillating else 0.0
