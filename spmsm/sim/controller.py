"""The sampled cascade of the kernel, one sample at a time: the speed
measurement and the speed PI every Tsw, field weakening and the current PIs
every Tsi, built on :mod:`spmsm.control.pi` and
:mod:`spmsm.control.field_weakening`.

Each piece takes the controller's constant values (a
:class:`~spmsm.sim.records.ControllerValues` ``c``) and its own state record,
and returns the next state: the kernel (:mod:`spmsm.sim.kernel`) only
sequences them.  They are inlined into the kernel (one call site each), but
:func:`field_sample`, which takes the feedforward's table (an array) and
runs only with field weakening.
"""

from __future__ import annotations

import math

from spmsm.base.jit import compiled
from spmsm.base.options import FieldWeakening, SpeedMeasurement
from spmsm.control.field_weakening import fw_feedforward, fw_feedforward_table, fw_voltage_loop
from spmsm.control.pi import anti_windup, limit_voltage, pi_step
from spmsm.sim.records import CurrentState, FieldState, SpeedState


@compiled(inline=True)
def measured_speed(c, theta_last, w, theta, k):
    """What the speed loop reads at step ``k``: the true speed (``sample``),
    or the position difference over Tsw (``average``; with ``encoder`` the
    angle quantised to whole counts, floor: the last edge passed).  Returns
    ``(speed rad/s, the angle kept for the next difference rad)``."""
    if c.smeas == SpeedMeasurement.sample:
        return w, theta_last
    theta_read = theta if c.smeas == SpeedMeasurement.average else \
        math.floor(theta / c.count_rad) * c.count_rad
    return ((theta_read - theta_last) / c.Tsw if k > 0 else 0.0), theta_read


@compiled(inline=True)
def delayed_reference(s):
    """One current sample of the speed loop's delay: the pending i_q* comes
    into use when its wait ends."""
    iq_wait = s.iq_wait
    iq_dem = s.iq_dem
    if iq_wait > 0:
        iq_wait -= 1
        if iq_wait == 0:
            iq_dem = s.iq_pending
    return SpeedState(s.I_w, s.e_w_prev, s.theta_last, s.w_meas, s.obs_w, s.obs_tl, s.obs_wf,
                      s.tl_est, iq_dem, s.iq_pending, iq_wait)


@compiled(inline=True)
def speed_sample(c, s, iq_lim, w, theta, i_q, t, k):
    """One sample of the speed loop at step ``k`` (time ``t``): measurement,
    the load observer's correction (its estimate is the PI's feedforward),
    the PI with the clip at ``iq_lim`` (A) and anti-windup, the observer's
    prediction, and the delay of the i_q* it gives.  Returns ``(state,
    clipped, clipped towards the reference)``."""
    w_meas, theta_last = measured_speed(c, s.theta_last, w, theta, k)
    w_ref = c.w_ref_final * min(t / c.t_ramp, 1.0)
    obs_w, obs_tl, obs_wf, tl_est = s.obs_w, s.obs_tl, s.obs_wf, s.tl_est
    i_ff = 0.0
    if c.observe:                                 # correct the prediction with the measurement
        innov = w_meas - obs_w
        obs_wf = obs_w + c.obs_m1 * innov
        tl_est = obs_tl + c.obs_m2 * innov
        i_ff = tl_est / c.obs_kt
    e_w = w_ref - w_meas
    u_pi, I_next = pi_step(e_w, s.e_w_prev, s.I_w, c.Kpw, c.KiT_w, c.form_w)
    u_unl = u_pi + i_ff
    iq_cmd = min(max(u_unl, -iq_lim), iq_lim)     # current limit
    clipped = abs(u_unl) > iq_lim
    I_w = anti_windup(e_w, s.I_w, I_next, u_unl, iq_cmd, clipped, c.aw)
    if c.observe:                                 # predict the next sample, i_q held
        obs_w = c.obs_a * obs_wf + c.obs_b * (c.obs_kt * i_q - tl_est)
        obs_tl = tl_est
    iq_dem, iq_pending, iq_wait = s.iq_dem, s.iq_pending, s.iq_wait
    if c.sdel_i == 0:
        iq_dem = iq_cmd
    else:                                         # used sdel_i current samples from now
        iq_pending = iq_cmd
        iq_wait = c.sdel_i
    state = SpeedState(I_w, e_w, theta_last, w_meas, obs_w, obs_tl, obs_wf, tl_est, iq_dem,
                       iq_pending, iq_wait)
    return state, clipped, clipped and e_w * iq_cmd > 0.0


@compiled(inline=True)
def field_off(f, iq_dem):
    """i_q* = the speed loop's i_q* without field weakening (i_d* stays 0)."""
    return FieldState(f.id_ref, f.iq_lim, iq_dem, f.fw_I, f.fw_sat, f.u_ss)


@compiled
def field_sample(c, f, iq_dem, w_meas, fwt):
    """i_d* and i_q* on the current circle, every Tsi, with field weakening
    (:mod:`spmsm.control.field_weakening`; ``fwt`` the flux map's
    feedforward table, read when ``c.fw_tab``)."""
    fw_I = f.fw_I
    if c.fw == FieldWeakening.feedforward and c.fw_tab:
        id_ref, iq_lim = fw_feedforward_table(iq_dem, c.p * w_meas, fwt, c.fw_w_top, c.iq_max)
    elif c.fw == FieldWeakening.feedforward:
        id_ref, iq_lim = fw_feedforward(iq_dem, c.p * w_meas, c.Rs_c, c.Ld_c, c.Lq_c, c.psi_c,
                                        c.u_fw, c.iq_max)
    else:
        id_ref, fw_I, iq_lim = fw_voltage_loop(f.u_ss, c.u_fw, fw_I, c.fw_Kp, c.fw_KiT,
                                               c.iq_max)
    iq_ref = min(max(iq_dem, -iq_lim), iq_lim)
    return FieldState(id_ref, iq_lim, iq_ref, fw_I, f.fw_sat, f.u_ss)


@compiled(inline=True)
def current_sample(c, q, f, i_d, i_q, w):
    """One sample of the two current PIs (A in, V out) with dq decoupling
    (the cross terms of Eq. 5-6 with the controller's nominal values), the
    voltage limit and the computation delay.  Returns ``(current state,
    field state, limited)``.

    The field state takes |u_ss|, the command without its proportional
    part, |(I_d + dec_d, I_q + dec_q)| after this sample: the steady-state
    voltage the loops hold (|u*| once the current errors are zero), which
    the voltage loop of field weakening regulates.  The proportional part is
    the transient voltage that moves the current; at a current step it is
    large at any speed (Kpi x 20 A = 820 V at the paper's start), so
    regulating the whole command would weaken the field below base speed at
    every step.  At the limit the anti-windup holds the integrators, so u_ss
    stops growing; a saturation that starts within the margin of the target
    is the flux's, and until it ends the voltage loop reads the limit itself.
    """
    w_e = c.p * w
    e_d = f.id_ref - i_d
    e_q = f.iq_ref - i_q
    vd_unl, Id_next = pi_step(e_d, q.e_d_prev, q.I_d, c.Kpi, c.KiT_i, c.form)
    vq_unl, Iq_next = pi_step(e_q, q.e_q_prev, q.I_q, c.Kpi, c.KiT_i, c.form)
    dec_d = -w_e * c.Lq_c * i_q                       # Eq. 5 cross term
    dec_q = w_e * (c.Ld_c * i_d + c.psi_c)            # Eq. 6 cross term + EMF
    ud_c, uq_c, limited = limit_voltage(vd_unl + dec_d, vq_unl + dec_q, c.u_limit, c.vlim)
    I_d = anti_windup(e_d, q.I_d, Id_next, vd_unl, ud_c - dec_d, limited, c.aw)
    I_q = anti_windup(e_q, q.I_q, Iq_next, vq_unl, uq_c - dec_q, limited, c.aw)
    u_ss = math.sqrt((I_d + dec_d) ** 2 + (I_q + dec_q) ** 2)
    fw_sat = limited and (f.fw_sat or u_ss >= 2.0 * c.u_fw - c.u_limit)
    if fw_sat:
        u_ss = max(u_ss, c.u_limit)
    if c.cdel == 1:
        state = CurrentState(I_d, I_q, e_d, e_q, q.ud_pending, q.uq_pending, ud_c, uq_c)
    else:
        state = CurrentState(I_d, I_q, e_d, e_q, ud_c, uq_c, q.ud_pending, q.uq_pending)
    return state, FieldState(f.id_ref, f.iq_lim, f.iq_ref, f.fw_I, fw_sat, u_ss), limited
