"""The compiled simulation kernel: plant, discrete controller and metrics.

One call simulates a batch of scenarios (one row of plant, controller and gain
values each) over the same time grid.  Each scenario runs in one thread from
start to end with nothing shared, so a result does not depend on the batch it
was in or on the number of threads.

This module is the hot path and is deliberately flat; the readable
equations are in :mod:`spmsm.plant` (Eq. 5-8), :mod:`spmsm.controller` (the
discrete PI) and :mod:`spmsm.metrics` (Eq. 14-15), which this loop calls.

numba is used because a fixed-step run of 30 000 plant steps with a
multi-rate controller cannot be vectorised over time; compiled, one run takes
about 3 ms and a batch uses every core.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from spmsm.control.pi import anti_windup, pi_step
from spmsm.sim.metrics import band_entry_update, level_crossing_update
from spmsm.model.plant import derivatives, torque

# -- scenario row: one float64 row per scenario --------------------------
ROW = ("Rs", "Ld", "Lq", "psi_f", "J", "B", "p",      # plant (true) values
       "Rs_c", "Ld_c", "Lq_c", "psi_c",                 # controller's nominal values
       "Kpi", "Kii", "Kpw", "Kiw",                      # PI gains
       "Vdc", "iq_max")                                 # limits

# -- shared configuration ---------------------------------------------------
CFG = ("h", "n_steps", "steps_per_i", "i_per_w", "n_ref_rpm", "t_ramp",
       "T_load", "k_on", "k_off", "band")
OPT = ("current_integrator", "current_delay", "speed_delay", "anti_windup",
       "speed_measurement", "speed_integrator", "voltage_limit")

# -- metrics out: one float64 row per scenario ------------------------------
METRICS = ("status", "start_time_s", "overshoot_pct", "load_drop_rpm",
           "recovery_time_s", "iq_error_A", "iq_error_load_A",
           "iq_error_steady_A", "rise_time_s", "t_first_band_s",
           "iq_peak_A", "u_peak_V", "itae_load")
STATUS_OK, STATUS_UNSTABLE = 0.0, 1.0

# -- trace columns -------------------------------------------------------------
TRACE = ("t_s", "n_rpm", "n_ref_rpm", "id_A", "iq_A", "iq_ref_A", "Te_Nm",
         "ud_V", "uq_V", "omega_m", "T_L_Nm")

RPM_PER_RAD_S = 30.0 / math.pi


@njit(cache=True)
def _run_one(row, cfg, opt, metrics, trace, record):
    Rs, Ld, Lq, psi, J, B, p = row[0], row[1], row[2], row[3], row[4], row[5], row[6]
    Rs_c, Ld_c, Lq_c, psi_c = row[7], row[8], row[9], row[10]
    Kpi, Kii, Kpw, Kiw = row[11], row[12], row[13], row[14]
    Vdc, iq_max = row[15], row[16]
    h = cfg[0]
    n_steps = int(cfg[1])
    Ni = int(cfg[2])
    Nw = int(cfg[3])
    n_ref = cfg[4]
    t_ramp = cfg[5]
    T_load = cfg[6]
    k_on = int(cfg[7])
    k_off = int(cfg[8])
    band = cfg[9]
    form, cdel, sdel, aw, smeas, form_w, vlim = opt[0], opt[1], opt[2], opt[3], opt[4], opt[5], opt[6]

    Tsi = Ni * h
    Tsw = Nw * Tsi
    KiT_i = Kii * Tsi
    KiT_w = Kiw * Tsw
    u_max = Vdc / math.sqrt(3.0)                  # linear-region SVPWM
    w_ref_final = n_ref / RPM_PER_RAD_S
    i_div = 3.0 * iq_max                          # divergence thresholds
    w_div = 3.0 * max(w_ref_final, 1.0)
    lo = n_ref * (1.0 - band)
    hi = n_ref * (1.0 + band)

    # plant state
    i_d = 0.0
    i_q = 0.0
    w = 0.0
    theta = 0.0
    # controller state
    I_w = 0.0
    e_w_prev = 0.0
    I_d = 0.0
    I_q = 0.0
    e_d_prev = 0.0
    e_q_prev = 0.0
    theta_last = 0.0
    iq_ref = 0.0
    iq_pending = 0.0
    u_d = 0.0
    u_q = 0.0
    ud_pending = 0.0
    uq_pending = 0.0

    # metrics state
    status = STATUS_OK
    start_entry = math.nan
    first_band = math.nan
    rise10 = math.nan
    rise90 = math.nan
    n_max = -1e300
    n_min = 1e300
    rec_entry = math.nan
    t_prev = math.nan
    n_prev = math.nan
    t_prev_load = math.nan
    sq_all = 0.0
    sq_load = 0.0
    sq_steady = 0.0
    iq_peak = 0.0
    u_peak = 0.0
    itae = 0.0
    k_steady0 = k_on - (k_on // 4)                # last quarter before the load
    k_final0 = n_steps - (n_steps - k_off) // 4   # last quarter after the load
    limit_cycle = False

    for k in range(n_steps + 1):
        t = k * h
        # ---------------- discrete controller -------------------------
        if k % Ni == 0:
            j = k // Ni
            if j % Nw == 0:
                # speed loop, every Tsw
                if smeas == 0:
                    w_meas = w
                else:
                    w_meas = (theta - theta_last) / Tsw if k > 0 else 0.0
                    theta_last = theta
                w_ref = w_ref_final * min(t / t_ramp, 1.0)
                e_w = w_ref - w_meas
                u_unl, I_next = pi_step(e_w, e_w_prev, I_w, Kpw, KiT_w, form_w)
                iq_cmd = min(max(u_unl, -iq_max), iq_max)   # current limit
                if k >= k_final0 and abs(u_unl) > iq_max:
                    limit_cycle = True
                I_w = anti_windup(e_w, I_w, I_next, u_unl, iq_cmd, abs(u_unl) > iq_max, aw)
                e_w_prev = e_w
                if sdel == 1:
                    iq_ref = iq_pending
                    iq_pending = iq_cmd
                else:
                    iq_ref = iq_cmd
            # current loops with dq decoupling, every Tsi
            w_e = p * w
            e_d = 0.0 - i_d
            e_q = iq_ref - i_q
            vd_unl, Id_next = pi_step(e_d, e_d_prev, I_d, Kpi, KiT_i, form)
            vq_unl, Iq_next = pi_step(e_q, e_q_prev, I_q, Kpi, KiT_i, form)
            dec_d = -w_e * Lq_c * i_q                         # Eq. 5 cross term
            dec_q = w_e * (Ld_c * i_d + psi_c)                # Eq. 6 cross term + EMF
            ud_c = vd_unl + dec_d
            uq_c = vq_unl + dec_q
            mag = math.sqrt(ud_c * ud_c + uq_c * uq_c)
            v_limited = mag > u_max                           # |u| <= Vdc/sqrt(3)
            if k >= k_final0 and v_limited:
                limit_cycle = True
            if v_limited:
                if vlim == 0:                                 # shrink the vector
                    scale = u_max / mag
                    ud_c *= scale
                    uq_c *= scale
                else:                                         # d-axis first
                    ud_c = min(max(ud_c, -u_max), u_max)
                    uq_lim = math.sqrt(u_max * u_max - ud_c * ud_c)
                    uq_c = min(max(uq_c, -uq_lim), uq_lim)
            I_d = anti_windup(e_d, I_d, Id_next, vd_unl, ud_c - dec_d, v_limited, aw)
            I_q = anti_windup(e_q, I_q, Iq_next, vq_unl, uq_c - dec_q, v_limited, aw)
            e_d_prev = e_d
            e_q_prev = e_q
            if cdel == 1:
                u_d = ud_pending
                u_q = uq_pending
                ud_pending = ud_c
                uq_pending = uq_c
            else:
                u_d = ud_c
                u_q = uq_c

        T_L = T_load if (k >= k_on and k < k_off) else 0.0

        # ---------------- metrics at t_k --------------------------------
        n = w * RPM_PER_RAD_S
        err_iq = i_q - iq_ref          # at t_k, with the reference held over [t_k, t_k+1)
        a_iq = abs(i_q)
        if a_iq > iq_peak:
            iq_peak = a_iq
        u_now = math.sqrt(u_d * u_d + u_q * u_q)
        if u_now > u_peak:
            u_peak = u_now
        if k < k_on:
            start_entry = band_entry_update(start_entry, t_prev, n_prev, t, n, lo, hi)
            first_band = level_crossing_update(first_band, t_prev, n_prev, t, n, lo)
            rise10 = level_crossing_update(rise10, t_prev, n_prev, t, n, 0.1 * n_ref)
            rise90 = level_crossing_update(rise90, t_prev, n_prev, t, n, 0.9 * n_ref)
            if n > n_max:
                n_max = n
        elif k < k_off:
            if k == k_on:
                rec_entry = t if (n >= lo and n <= hi) else math.nan
            else:
                rec_entry = band_entry_update(rec_entry, t_prev_load, n_prev, t, n, lo, hi)
            t_prev_load = t
            if n < n_min:
                n_min = n
            itae += (t - k_on * h) * abs(n_ref - n) * h
        if k >= k_final0 and (n < lo or n > hi):
            limit_cycle = True
        t_prev = t
        n_prev = n

        if record:
            trace[k, 0] = t
            trace[k, 1] = n
            trace[k, 2] = n_ref * min(t / t_ramp, 1.0)
            trace[k, 3] = i_d
            trace[k, 4] = i_q
            trace[k, 5] = iq_ref
            trace[k, 6] = torque(i_d, i_q, psi, Ld, Lq, p)
            trace[k, 7] = u_d
            trace[k, 8] = u_q
            trace[k, 9] = w
            trace[k, 10] = T_L

        if k == n_steps:
            break

        # ---------------- plant: one RK4 step of h -----------------------
        a1, b1, c1 = derivatives(i_d, i_q, w, u_d, u_q, T_L, Rs, Ld, Lq, psi, J, B, p)
        a2, b2, c2 = derivatives(i_d + 0.5 * h * a1, i_q + 0.5 * h * b1, w + 0.5 * h * c1,
                             u_d, u_q, T_L, Rs, Ld, Lq, psi, J, B, p)
        a3, b3, c3 = derivatives(i_d + 0.5 * h * a2, i_q + 0.5 * h * b2, w + 0.5 * h * c2,
                             u_d, u_q, T_L, Rs, Ld, Lq, psi, J, B, p)
        a4, b4, c4 = derivatives(i_d + h * a3, i_q + h * b3, w + h * c3,
                             u_d, u_q, T_L, Rs, Ld, Lq, psi, J, B, p)
        theta += h / 6.0 * (w + 2.0 * (w + 0.5 * h * c1) + 2.0 * (w + 0.5 * h * c2)
                            + (w + h * c3))
        i_d += h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        i_q += h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
        w += h / 6.0 * (c1 + 2.0 * c2 + 2.0 * c3 + c4)

        # Eq. 15 error as a time integral over the step (trapezoid; the
        # reference is constant within it, so this converges as h^2)
        err_next = i_q - iq_ref
        sq_step = 0.5 * h * (err_iq * err_iq + err_next * err_next)
        sq_all += sq_step
        if k >= k_on and k < k_off:
            sq_load += sq_step
        if k >= k_steady0 and k < k_on:
            sq_steady += sq_step

        if not (abs(i_d) < i_div and abs(i_q) < i_div and abs(w) < w_div):
            status = STATUS_UNSTABLE                 # diverged (or NaN): stop early
            if record:
                for kk in range(k + 1, n_steps + 1):
                    for c in range(trace.shape[1]):
                        trace[kk, c] = math.nan
            break

    # A stable drive ends the run at rest in its speed band, unloaded, with
    # neither limit acting; anything else is a limit cycle (or a collapse).
    if limit_cycle:
        status = STATUS_UNSTABLE
    metrics[0] = status
    if status != STATUS_OK:
        for c in range(1, metrics.shape[0]):
            metrics[c] = math.nan
        return
    metrics[1] = start_entry
    metrics[2] = (n_max - n_ref) / n_ref * 100.0
    metrics[3] = n_ref - n_min
    metrics[4] = rec_entry - k_on * h
    metrics[5] = math.sqrt(sq_all / (n_steps * h))
    metrics[6] = math.sqrt(sq_load / ((k_off - k_on) * h))
    metrics[7] = math.sqrt(sq_steady / ((k_on - k_steady0) * h))
    metrics[8] = rise90 - rise10
    metrics[9] = first_band
    metrics[10] = iq_peak
    metrics[11] = u_peak
    metrics[12] = itae


@njit(cache=True, parallel=True)
def run_batch(rows, cfg, opt, metrics, trace, n_record):
    """Simulate every row of ``rows`` (shape (n, len(ROW))).

    ``metrics`` (n, len(METRICS)) is filled in place; the first ``n_record``
    scenarios also fill ``trace[s]`` (shape (n_steps+1, len(TRACE))).
    """
    for s in prange(rows.shape[0]):
        if s < n_record:
            _run_one(rows[s], cfg, opt, metrics[s], trace[s], True)
        else:
            _run_one(rows[s], cfg, opt, metrics[s], trace[0], False)
