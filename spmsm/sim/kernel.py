"""The compiled simulation kernel: one run as a sequence of small steps.

One call simulates a batch of scenarios (one row of plant, controller and gain
values each) over the same time grid.  Each scenario runs in one thread from
start to end with nothing shared, so a result does not depend on the batch it
was in or on the number of threads.

:func:`_run_one` builds the run's records (:mod:`spmsm.sim.records`) from
the input arrays (:mod:`spmsm.sim.layout`) and, at each plant step of h:

1. every Tsi, the controller (:mod:`spmsm.sim.controller`): the speed
   measurement and the speed PI every Tsw, field weakening, the current PIs
   with the voltage limit and the computation delay;
2. under ``inverter=switching``, at each carrier period, the switching
   instants (:func:`spmsm.sim.inverter.plan_carrier`);
3. the indicators, the limits' activity and the swings at t_k
   (:mod:`spmsm.sim.evidence`), and the trace row when recorded;
4. the plant over one step: one RK4 step of Eq. 5-8
   (:mod:`spmsm.model.plant`; the flux form of :mod:`spmsm.model.fe_plant`
   with ``plant=fe``), or under the switching inverter one per piece of
   constant voltage (:mod:`spmsm.sim.inverter`);
5. the divergence check, which ends the run early.

At the end the status and the metrics row (:mod:`spmsm.sim.status` states
the rules).  The pieces that take only scalars and records are inlined by
numba (one call site each); those that take arrays are compiled as functions
of their own and called from the loop itself, since an array passed into an
inlined piece, or through one more call, is reference counted, with atomic
operations, at every step.  The flux map and the switching inverter arrive
as arguments that are None when not used: numba then compiles a variant
without their code (:func:`run_batch`).  The compiled code is cached on disk keyed on the content of every module it
is compiled from (:mod:`spmsm.base.jit`).  Under the average inverter the
stationary-frame trace columns (i_a, u_a) are left to
:func:`spmsm.sim.run.add_stationary_columns`; under the switching inverter
the kernel writes them.
"""

from __future__ import annotations

import math

from numba import prange

import numpy as np

from spmsm.base.frames import dq_to_abc, rad_s_to_rpm
from spmsm.base.jit import compiled
from spmsm.model.fe_plant import CELL_SIZE, fe_rk4_step, grid_args, lookup
from spmsm.model.plant import rk4_step
from spmsm.model.torque import torque
from spmsm.base.options import FieldWeakening
from spmsm.sim.controller import (current_sample, delayed_reference, field_off, field_sample,
                                  speed_sample)
from spmsm.sim.evidence import (iq_error_step, metrics_sample, new_metrics, oscillation,
                                speed_limit, swing_sample, voltage_limit, voltage_peak,
                                write_metrics)
from spmsm.sim.inverter import EDGES_PER_PERIOD, alpha_beta, plan_carrier, poles, switching_step
from spmsm.sim.layout import C, M, R, T
from spmsm.sim.oscillation import osc_start
from spmsm.sim.records import (CurrentState, FieldState, LimitState, PlantState, SpeedState,
                               SwingState, controller_values, plant_values, run_schedule)


@compiled
def _initial_plant(m, cfg, inv, grid):
    """The plant at rest: zero currents and speed; with a flux map ``inv``
    (``plant=fe``) the initial flux linkages of the configuration and the
    map's currents and torque there."""
    psi_d, psi_q = cfg[C.fe_psi_d_init], cfg[C.fe_psi_q_init]
    if inv is None:
        return PlantState(0.0, 0.0, 0.0, 0.0, psi_d, psi_q, 0.0)
    i_d, i_q, T_e = lookup(psi_d, psi_q, 0.0, m.p, inv, grid)
    return PlantState(i_d, i_q, 0.0, 0.0, psi_d, psi_q, T_e)


@compiled(inline=True)
def _dq_step(e, m, x, u_d, u_q, T_L):
    """The dq plant over one step under the command (u_d, u_q) V held and the
    load T_L (N m): one RK4 step of Eq. 5-8."""
    i_d, i_q, w, theta = rk4_step(m, (x.i_d, x.i_q, x.w, x.theta), u_d, u_q, T_L, e.h)
    return PlantState(i_d, i_q, w, theta, x.psi_d, x.psi_q, x.T_e)


@compiled(inline=True)
def _states(x, fe):
    """The plant's state and the map's values as the plant steps take them:
    ``(i_d, i_q, omega_m, theta_m)``, or with the flux map (``fe``) the flux
    linkages for the currents, and ``(i_d, i_q, T_e)``."""
    if fe:
        return (x.psi_d, x.psi_q, x.w, x.theta), (x.i_d, x.i_q, x.T_e)
    return (x.i_d, x.i_q, x.w, x.theta), (x.i_d, x.i_q, x.T_e)


@compiled(inline=True)
def _stepped(x, state, values, fe):
    """The :class:`~spmsm.sim.records.PlantState` after a plant step that
    gave ``state`` and ``values`` (as :func:`_states`)."""
    if fe:
        return PlantState(values[0], values[1], state[2], state[3], state[0], state[1],
                          values[2])
    return PlantState(state[0], state[1], state[2], state[3], x.psi_d, x.psi_q, x.T_e)


@compiled
def _record(trace, k, t, e, c, m, x, spd, fs, cur, T_L):
    """Row ``k`` of the trace (:data:`spmsm.sim.layout.TRACE`) at time ``t``."""
    trace[k, T.t_s] = t
    trace[k, T.n_rpm] = rad_s_to_rpm(x.w)
    trace[k, T.n_ref_rpm] = e.n_ref * min(t / c.t_ramp, 1.0)
    trace[k, T.id_A] = x.i_d
    trace[k, T.iq_A] = x.i_q
    trace[k, T.iq_ref_A] = fs.iq_ref
    if e.fe:
        trace[k, T.Te_Nm] = x.T_e
        trace[k, T.psi_d_Wb] = x.psi_d
        trace[k, T.psi_q_Wb] = x.psi_q
    else:
        trace[k, T.Te_Nm] = torque(x.i_d, x.i_q, m.psi, m.Ld, m.Lq, m.p)
        trace[k, T.psi_d_Wb] = m.Ld * x.i_d + m.psi
        trace[k, T.psi_q_Wb] = m.Lq * x.i_q
    trace[k, T.ud_V] = cur.u_d
    trace[k, T.uq_V] = cur.u_q
    trace[k, T.omega_m] = x.w
    trace[k, T.T_L_Nm] = T_L
    trace[k, T.theta_m_rad] = x.theta
    trace[k, T.iq_int_A] = spd.I_w
    trace[k, T.TL_hat_Nm] = spd.tl_est
    trace[k, T.id_ref_A] = fs.id_ref


@compiled
def _record_switching(trace, k, t, m, Vdc, x, carrier, ua_ref):
    """The stationary-frame columns of trace row ``k`` under the switching
    inverter: i_a, u_a at the instant (the step's mean replaces it after the
    step) and the modulator's reference u_a*."""
    edges, _, t_dead, _, _ = carrier
    i_a, i_b, i_c = dq_to_abc(x.i_d, x.i_q, m.p * x.theta)
    s_a, s_b, s_c = poles(t, edges, t_dead, i_a, i_b, i_c)
    trace[k, T.ia_A] = i_a
    trace[k, T.ua_V] = alpha_beta(s_a, s_b, s_c, Vdc)[0]
    trace[k, T.ua_ref_V] = ua_ref


@compiled(inline=True)
def _diverged(e, x, i_clip_now):
    """Whether the state diverged (or is NaN): a current beyond 3 iq_max, or
    a speed beyond 3 omega_ref unless the speed PI demands all the current it
    may have towards the reference (a load beyond the drive's torque drives
    the motor backwards: the run goes on, and is not_reached)."""
    currents_bounded = abs(x.i_d) < e.i_div and abs(x.i_q) < e.i_div    # False for NaN
    runaway = not abs(x.w) < e.w_div
    return not currents_bounded or (runaway and not i_clip_now)


@compiled
def _run_one(row, cfg, opt, metrics, trace, record, inv, fwt, pwm):
    """Simulate one scenario; fill ``metrics`` (len(METRICS),) and, when
    ``record``, ``trace`` (n_steps+1, len(TRACE)).  ``inv``: the inverse
    flux map (n_theta, n_psi_d, n_psi_q, 3) of ``plant=fe``
    (:class:`spmsm.model.flux_map_inverse.InverseMap`), None for the dq
    plant; ``fwt``: the field-weakening feedforward's table of the flux map
    (read only when the configuration's ``fw_table`` is 1); ``pwm``: the
    switching inverter's :class:`~spmsm.sim.records.SwitchingValues`, None
    for the average inverter.  numba compiles a variant per type of ``inv``
    and ``pwm`` and drops the branches of a None (:func:`run_batch`)."""
    motor = plant_values(row)
    Vdc = row[R.Vdc]
    c = controller_values(row, cfg, opt)
    e = run_schedule(row, cfg, opt, c)
    g = grid_args(cfg[C.fe_psi_d0], cfg[C.fe_dpsi_d], cfg[C.fe_psi_q0], cfg[C.fe_dpsi_q],
                  cfg[C.fe_theta0], cfg[C.fe_dtheta])
    x = _initial_plant(motor, cfg, inv, g)
    cell = np.full(CELL_SIZE, math.nan)           # the map's interpolation cell (NaN: none)
    edges = np.zeros(EDGES_PER_PERIOD)            # the carrier period's switching instants
    if pwm is None:
        t_dead = 0.0
    else:
        t_dead = pwm.t_dead
    carrier = (edges, np.zeros(EDGES_PER_PERIOD + 2), t_dead,
               np.full(3, -1.0), np.zeros(3))     # per leg: the last dead interval, its current
    spd = SpeedState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0)
    fs = FieldState(0.0, c.iq_max, 0.0, 0.0, False, 0.0)
    cur = CurrentState(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    m = new_metrics()
    lim = LimitState(0, 0, 0, False, False, False, False)
    sw = SwingState(osc_start(0.0), osc_start(0.0), e.k_obs0 + e.win_len, 0)
    energies = (0.0, 0.0, 0.0, 0.0)               # DC link, copper, load, friction, J
    ua_ref = 0.0
    diverged = False
    i_count = 0                                   # steps to the next current / speed sample
    w_count = 0
    pwm_count = 0                                 # steps to the next carrier period
    for k in range(e.n_steps + 1):
        t = k * e.h
        if i_count == 0:                          # 1. the controller, every Tsi
            i_count = e.Ni
            spd = delayed_reference(spd)
            if w_count == 0:
                w_count = e.Nw
                spd, clipped, towards = speed_sample(c, spd, fs.iq_lim, x.w, x.theta, x.i_q,
                                                     t, k)
                lim = speed_limit(e, lim, k, clipped, towards)
            w_count -= 1
            if c.fw == FieldWeakening.none:
                fs = field_off(fs, spd.iq_dem)
            else:
                fs = field_sample(c, fs, spd.iq_dem, spd.w_meas, fwt)
            cur, fs, limited = current_sample(c, cur, fs, x.i_d, x.i_q, x.w)
            lim = voltage_limit(e, lim, k, limited)
            m = voltage_peak(m, cur.u_d, cur.u_q)
        i_count -= 1
        if pwm is not None:                       # 2. a carrier period starts
            if pwm_count == 0:
                pwm_count = pwm.steps_per_period
                ua_ref = plan_carrier(edges, cur.u_d, cur.u_q, fs.iq_ref, x.w, x.theta, motor.p,
                                      Vdc, t, pwm.steps_per_period * e.h, t_dead, pwm.comp)
            pwm_count -= 1
        T_L = e.T_load if (k >= e.k_on and k < e.k_off) else 0.0
        err_iq = x.i_q - fs.iq_ref                # 3. at t_k, the reference held over the step
        m = metrics_sample(e, m, k, t, x.w, x.i_q)
        sw = swing_sample(e, sw, k, m.n_prev, x.i_q)
        if record:
            _record(trace, k, t, e, c, motor, x, spd, fs, cur, T_L)
            if pwm is not None:
                _record_switching(trace, k, t, motor, Vdc, x, carrier, ua_ref)
        if k == e.n_steps:
            break
        if pwm is not None:                       # 4. the plant over [t_k, t_k+1]
            theta0 = x.theta
            state, values = _states(x, e.fe)
            state, values, (de_dc, de_cu, q_w2, ua_mean) = switching_step(
                motor, state, values, T_L, Vdc, t, e.h, carrier, inv, cell, g)
            x = _stepped(x, state, values, e.fe)
            energies = (energies[0] + de_dc, energies[1] + de_cu,
                        energies[2] + T_L * (x.theta - theta0), energies[3] + motor.B * q_w2)
            if record:
                trace[k, T.ua_V] = ua_mean
        elif inv is not None:                     # called here: no wrapper to count the arrays
            state, values = _states(x, True)
            state, values = fe_rk4_step(motor, state, values, cur.u_d, cur.u_q, T_L, e.h, inv,
                                        cell, g)
            x = _stepped(x, state, values, True)
        else:
            x = _dq_step(e, motor, x, cur.u_d, cur.u_q, T_L)
        m = iq_error_step(e, m, k, err_iq, x.i_q - fs.iq_ref)
        if _diverged(e, x, lim.i_clip_now):       # 5. diverged (or NaN): stop early
            diverged = True
            if record:
                trace[k + 1:, :] = math.nan
            break
    oscillating, swing_n, swing_i = False, math.nan, math.nan
    if not diverged:
        oscillating, swing_n, swing_i = oscillation(e, sw, lim, m.n_prev)
    write_metrics(metrics, e, m, lim, c, diverged, oscillating, swing_n, swing_i)
    for j, name in enumerate((M.energy_dc_J, M.energy_copper_J, M.energy_load_J,
                              M.energy_friction_J)):
        metrics[name] = math.nan if pwm is None else energies[j]


@compiled(parallel=True)
def run_batch(rows, cfg, opt, metrics, trace, n_record, inv, fwt, pwm):
    """Simulate every row of ``rows`` (shape (n, len(ROW)), the layout of
    :mod:`spmsm.sim.layout`); ``inv`` the inverse flux map of ``plant=fe``
    (shared by the batch), None for the dq plant; ``fwt`` the feedforward's
    table of that map (any (2, 4) array when not read); ``pwm`` the
    switching inverter's :class:`~spmsm.sim.records.SwitchingValues`, None
    for the average inverter.  A None compiles a variant without the code
    of the map or of the switching inverter: a run compiles only its path.

    ``metrics`` (n, len(METRICS)) is filled in place; the first ``n_record``
    scenarios also fill ``trace[s]`` (shape (n_steps+1, len(TRACE))).
    """
    for s in prange(rows.shape[0]):
        record = s < n_record                     # a variable, not a literal: one compiled run
        j = np.int64(s) if record else np.int64(0)   # the trace written to, if any
        _run_one(rows[s], cfg, opt, metrics[s], trace[j], record, inv, fwt, pwm)
