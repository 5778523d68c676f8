"""The compiled simulation kernel: plant, discrete controller, metrics, status.

One call simulates a batch of scenarios (one row of plant, controller and gain
values each) over the same time grid.  Each scenario runs in one thread from
start to end with nothing shared, so a result does not depend on the batch it
was in or on the number of threads.

The loop of :func:`_run_one` only sequences small compiled pieces.  Those of
the plant and the PI (:mod:`spmsm.model`, :mod:`spmsm.control`) are inlined
by numba into their callers; those of this layer (this module's sampled
loops, indicators and status, :mod:`spmsm.sim.inverter`,
:mod:`spmsm.sim.oscillation`) are compiled as functions of their own and
left to LLVM to inline: numba's inlining of them took half of the cold
compile (111-116 s against 56-64 s, one core).  The cost, measured with
``python -m spmsm bench`` in one sitting: the dq batch as fast, the FE
batch up to 6 % and the switching batch 7-14 % slower:

* :func:`spmsm.model.plant.rk4_step` — one RK4 step of Eq. 5-8 under the
  average inverter; with ``inverter=switching``,
  :func:`spmsm.sim.inverter.plan_carrier` lays out each carrier period's
  switching instants and :func:`spmsm.sim.inverter.switching_step` advances
  the plant over one plant step piece by piece between them.  With
  ``plant=fe`` the states are the flux linkages instead
  (:mod:`spmsm.model.fe_plant`: :func:`~spmsm.model.fe_plant.fe_rk4_step`,
  :func:`spmsm.sim.inverter.fe_switching_step`), and each step also gives
  the currents and the torque of its final state, read from the inverse
  flux map ``inv`` at that state's rotor angle (through the run's cell
  cache ``fe_cell``; :func:`spmsm.model.fe_plant.lookup` for the initial
  state);
* :func:`_speed_loop`, :func:`_current_loop` — the sampled cascade with its
  limits, built on :mod:`spmsm.control.pi`; the d-axis reference and the
  current circle of field weakening (:mod:`spmsm.control.field_weakening`);
* :func:`_startup_update`, :func:`_load_update`, :func:`_iq_error_update` —
  the streaming indicators of Section 4 and Eq. 15 (:mod:`spmsm.sim.metrics`);
* :func:`_limit_seen` and the swing tracker of :mod:`spmsm.sim.oscillation`
  — the evidence for the status;
* :func:`_decide_status` — the status of :mod:`spmsm.sim.status`.

numba is used because a fixed-step run of 30 000 plant steps with a
multi-rate controller cannot be vectorised over time; compiled, one run takes
about 2 ms and a batch uses every core.  The compiled code is cached on disk
keyed on the content of every module it is compiled from
(:mod:`spmsm.base.jit`), so an edit of any of them recompiles it.

Inputs and outputs are plain arrays whose layout :mod:`spmsm.sim.layout`
names: the kernel reads ``row[R.Kpi]``, ``cfg[C.h]``, ``opt[O.anti_windup]``
and writes ``metrics[M.load_drop_rpm]``, ``trace[k, T.n_rpm]``; an option is
compared with its code table (:mod:`spmsm.base.options`).  Under the
average inverter the stationary-frame trace columns (i_a, u_a) are left to
:func:`spmsm.sim.run.add_stationary_columns`, which derives them from the dq
columns after the run; under the switching inverter the kernel writes them.

Status rules
------------
Kernel codes ``CODE_*`` of :mod:`spmsm.sim.status`; the first match wins.

``unstable``
    the state diverged (|i_d| or |i_q| > 3 iq_max, |omega_m| > 3 omega_ref, or
    NaN; the run stops there), or it oscillates in a sustained way at the end
    of the run (*Oscillation test* below).  A speed beyond 3 omega_ref with
    bounded currents while the speed PI demands its full iq_max towards the
    reference is not a divergence: the load is beyond the drive's torque
    (T_L > K_t iq_max) and drives the motor backwards; the run goes on and is
    ``not_reached``.
``not_reached``
    at the end of a phase — the start-up window [0, t_load_on), the load
    window [t_load_on, t_load_off), the unloaded end [t_load_off, t_end] —
    the speed is below the band while a limit (the voltage limit
    |u| > Vdc/sqrt(3), or the iq_max clip of the speed PI) acted in the last
    quarter of that phase: the drive runs out of voltage or current, not of
    gain.  ``shortfall_rpm`` = n_ref - n at the end of the worst such phase
    (0 for every other bounded status).  With field weakening
    (``field_weakening`` not ``none``) a limit acts at every speed above
    base speed by design, so a phase counts only where the envelope also
    puts n_ref beyond the drive at that phase's load
    (:func:`spmsm.model.envelope.load_limit` of the plant: unloaded for
    start-up and the end, T_load for the load window; ``fw_beyond_*`` of
    the configuration); a run that falls short of a point within the
    envelope is the controller's failure, not the drive's, and is
    ``not_settled``.  The ``limit`` of such a ``not_reached`` run names
    the envelope's binding constraint (:func:`spmsm.sim.run.run_rows`).
``not_settled``
    no limit to blame, but the start or the recovery time is undefined (the
    speed does not stay in the band until the end of its window), or the
    speed leaves the band in the last quarter of the unloaded end.
``limited``
    settles like ``ok``, but a limit acted at some time of the run
    (``v_limit_time_s`` or ``i_limit_time_s`` > 0).
``ok``
    otherwise.

Oscillation test
----------------
The swing tracker of :mod:`spmsm.sim.oscillation` follows the speed error
and i_q over the second half of the unloaded end; its module text gives the
windows, floors and thresholds, and how they were checked; with
``plant=fe`` the speed floor also covers the ripple the map forces through
the position-locked torque and the back-EMF harmonics (``fe_forced_pp_rpm``,
bounded before the run from the linear loops:
:mod:`spmsm.control.forced_ripple`), which is locked to the rotor position,
so not an instability.

Bookkeeping
-----------
``v_limit_time_s`` is Tsi times the number of current samples whose voltage
command exceeded the limit (each holds for Tsi); ``i_limit_time_s`` is Tsw
times the number of speed samples whose unlimited current command exceeded
iq_max (with field weakening, the current circle's sqrt(iq_max^2 - i_d*^2)
at the latest i_d*).  The samples at t_end, which hold for no time inside the run, are not
counted.

The previous rule, kept as evidence so that a study can count what changed:
a run was unstable when it diverged, when any limit acted in the last quarter
of the unloaded end (``limit_in_final_quarter``) or when the speed left the
band there (``out_of_band_in_final_quarter``); else not settled when a start
or recovery time was undefined (``start_and_recovery_defined`` = 0).

Which metrics are written: the evidence (:data:`spmsm.sim.layout.EVIDENCE`) always, for an
unstable run up to its stop; the indicators (:data:`~spmsm.sim.layout.INDICATORS`) for every
status but ``unstable``, NaN where the indicator itself is undefined (a start
or recovery time that never came).
"""

from __future__ import annotations

import math

from numba import prange

import numpy as np

from spmsm.control.field_weakening import fw_feedforward, fw_feedforward_table, fw_voltage_loop
from spmsm.control.pi import anti_windup, limit_voltage, pi_step
from spmsm.base.frames import dq_to_abc, rad_s_to_rpm, rpm_to_rad_s, u_max
from spmsm.base.jit import compiled
from spmsm.model.fe_plant import CELL_SIZE, fe_rk4_step, grid_args, lookup
from spmsm.base.options import (FieldWeakening, InverterModel, PlantModel, SpeedMeasurement,
                                 SpeedObserver)
from spmsm.model.plant import rk4_step
from spmsm.model.torque import torque
from spmsm.sim.inverter import (EDGES_PER_PERIOD, alpha_beta, fe_switching_step, plan_carrier,
                                poles, switching_step)
from spmsm.sim.layout import C, M, O, R, T
from spmsm.sim.metrics import band_entry_update, level_crossing_update
from spmsm.sim.oscillation import (OSC_ENCODER_STEPS, OSC_FLOOR_OF_BAND, OSC_FORCED_MARGIN,
                                   OSC_FLOOR_SWITCHING_OF_BAND, OSC_IQ_FLOOR_OF_MAX, OSC_WINDOWS,
                                   osc_close_window, osc_sample, osc_start, osc_verdict)
from spmsm.sim.status import (CODE_LIMITED, CODE_NOT_REACHED, CODE_NOT_SETTLED, CODE_OK,
                              CODE_UNSTABLE)

# ---------------------------------------------------------------------------
# controller
# ---------------------------------------------------------------------------


@compiled
def _speed_loop(w_ref, w_meas, I_w, e_prev, Kpw, KiT_w, form, aw, iq_max, i_ff):
    """One sample of the speed PI (rad/s in, A out) plus the feedforward
    ``i_ff`` (A; the load observer's, 0 without), with the iq_max clip and
    anti-windup on the PI's integrator.

    Returns ``(iq_cmd A, integrator, error rad/s, clipped)``.
    """
    e_w = w_ref - w_meas
    u_pi, I_next = pi_step(e_w, e_prev, I_w, Kpw, KiT_w, form)
    u_unl = u_pi + i_ff
    iq_cmd = min(max(u_unl, -iq_max), iq_max)                  # current limit
    clipped = abs(u_unl) > iq_max
    I_w = anti_windup(e_w, I_w, I_next, u_unl, iq_cmd, clipped, aw)
    return iq_cmd, I_w, e_w, clipped


@compiled
def _current_loop(i_d, i_q, w, id_ref, iq_ref, I_d, I_q, ed_prev, eq_prev, Kpi, KiT_i, form,
                  aw, p, Ld_c, Lq_c, psi_c, u_limit, vlim):
    """One sample of the two current PIs (A in, V out) with dq decoupling
    (the cross terms of Eq. 5-6 with the controller's nominal values) and the
    voltage limit ``u_limit`` (V, Vdc/sqrt(3)); i_d* = ``id_ref`` (0.0
    without field weakening).

    Returns ``(u_d V, u_q V, I_d, I_q, e_d A, e_q A, limited, |u_ss| V)``,
    |u_ss| the command without its proportional part, |(I_d + dec_d, I_q +
    dec_q)| after this sample: the steady-state voltage the loops hold
    (equal to |u*| once the current errors are zero), which the voltage
    loop of field weakening regulates.  The proportional part is the
    transient voltage that moves the current; at a current step it is large
    at any speed (Kpi x 20 A = 820 V at the paper's start), so regulating the
    whole command would weaken the field below base speed at every step.
    """
    w_e = p * w
    e_d = id_ref - i_d
    e_q = iq_ref - i_q
    vd_unl, Id_next = pi_step(e_d, ed_prev, I_d, Kpi, KiT_i, form)
    vq_unl, Iq_next = pi_step(e_q, eq_prev, I_q, Kpi, KiT_i, form)
    dec_d = -w_e * Lq_c * i_q                         # Eq. 5 cross term
    dec_q = w_e * (Ld_c * i_d + psi_c)                # Eq. 6 cross term + EMF
    ud_c, uq_c, limited = limit_voltage(vd_unl + dec_d, vq_unl + dec_q, u_limit, vlim)
    I_d = anti_windup(e_d, I_d, Id_next, vd_unl, ud_c - dec_d, limited, aw)
    I_q = anti_windup(e_q, I_q, Iq_next, vq_unl, uq_c - dec_q, limited, aw)
    u_ss = math.sqrt((I_d + dec_d) ** 2 + (I_q + dec_q) ** 2)
    return ud_c, uq_c, I_d, I_q, e_d, e_q, limited, u_ss


# ---------------------------------------------------------------------------
# metrics (Section 4, Eq. 15) and status evidence
# ---------------------------------------------------------------------------


@compiled
def _startup_update(start_entry, first_band, rise10, rise90, n_max,
                    t_prev, n_prev, t, n, lo, hi, n_ref):
    """One sample of the start-up window: start time (sustained band entry),
    first band entry, 10 % and 90 % crossings (s) and the maximum speed
    (r/min)."""
    start_entry = band_entry_update(start_entry, t_prev, n_prev, t, n, lo, hi)
    first_band = level_crossing_update(first_band, t_prev, n_prev, t, n, lo)
    rise10 = level_crossing_update(rise10, t_prev, n_prev, t, n, 0.1 * n_ref)
    rise90 = level_crossing_update(rise90, t_prev, n_prev, t, n, 0.9 * n_ref)
    if n > n_max:
        n_max = n
    return start_entry, first_band, rise10, rise90, n_max


@compiled
def _load_update(rec_entry, n_min, itae, t_prev, n_prev, t, n, lo, hi, n_ref, t_on, h):
    """One sample of the load window: sustained band entry (s; pass
    ``t_prev`` = NaN at the load step), minimum speed (r/min) and the ITAE of
    the speed error, sum of (t - t_on)|n_ref - n| h (r/min s^2)."""
    rec_entry = band_entry_update(rec_entry, t_prev, n_prev, t, n, lo, hi)
    if n < n_min:
        n_min = n
    itae += (t - t_on) * abs(n_ref - n) * h
    return rec_entry, n_min, itae


@compiled
def _iq_error_update(sq_all, sq_load, sq_steady, err0, err1, h, k, k_on, k_off, k_steady0):
    """Eq. 15 error as a time integral over one plant step (trapezoid of the
    squared error between its two ends, A^2 s; the reference is constant
    within the step, so this converges as h^2), into the whole-run, the load
    window and the pre-load steady-state sums."""
    sq_step = 0.5 * h * (err0 * err0 + err1 * err1)
    sq_all += sq_step
    if k >= k_on and k < k_off:
        sq_load += sq_step
    if k >= k_steady0 and k < k_on:
        sq_steady += sq_step
    return sq_all, sq_load, sq_steady


@compiled
def _limit_seen(k, k_q0, k_on, k_q1, k_off, k_q2, seen0, seen1, seen2):
    """Record that a limit acted at step ``k``: in the last quarter of the
    start-up window [k_q0, k_on), of the load window [k_q1, k_off) or of the
    unloaded end [k_q2, n_steps]."""
    if k >= k_q0 and k < k_on:
        seen0 = True
    elif k >= k_q1 and k < k_off:
        seen1 = True
    elif k >= k_q2:
        seen2 = True
    return seen0, seen1, seen2


@compiled
def _decide_status(diverged, oscillating, short0, short1, short2, unsettled, limited):
    """The status code (module text).  ``short*``: the shortfall of each
    phase in r/min, NaN where the phase reached its reference or no limit is
    to blame.  Returns ``(code, shortfall_rpm)``."""
    if diverged or oscillating:
        return CODE_UNSTABLE, math.nan
    worst = -1.0
    for s in (short0, short1, short2):
        if not math.isnan(s) and s > worst:
            worst = s
    if worst >= 0.0:
        return CODE_NOT_REACHED, worst
    if unsettled:
        return CODE_NOT_SETTLED, 0.0
    if limited:
        return CODE_LIMITED, 0.0
    return CODE_OK, 0.0


@compiled
def _shortfall(n_end, lo, n_ref, limit_at_end):
    """n_ref - n_end (r/min) when the phase ended below the band with a limit
    acting in its last quarter, else NaN."""
    if limit_at_end and n_end < lo:
        return n_ref - n_end
    return math.nan


@compiled
def _flag(b):
    """A boolean as the 1.0/0.0 of a metrics row."""
    return 1.0 if b else 0.0


@compiled
def _indicator(code, value):
    """An indicator as written: NaN for an unstable run."""
    return math.nan if code == CODE_UNSTABLE else value


# ---------------------------------------------------------------------------
# one run
# ---------------------------------------------------------------------------


@compiled
def _run_one(row, cfg, opt, metrics, trace, record, inv, fwt):
    """Simulate one scenario; fill ``metrics`` (len(METRICS),) and, when
    ``record``, ``trace`` (n_steps+1, len(TRACE)).  ``inv``: the inverse
    flux map (n_theta, n_psi_d, n_psi_q, 3) of ``plant=fe``
    (:class:`spmsm.model.flux_map_inverse.InverseMap`; not read with ``plant=dq``);
    ``fwt``: the field-weakening feedforward's table of the flux map
    (:func:`spmsm.control.field_weakening.feedforward_table`; read only when
    the configuration's ``fw_table`` is 1)."""
    # the plant (true values) and the controller's nominal ones (its R_s, Rs_c,
    # is used by the field-weakening feedforward only: the current PI's zero,
    # not the decoupling, holds it)
    Rs, Ld, Lq, psi, J, B, p = (row[R.Rs], row[R.Ld], row[R.Lq], row[R.psi_f], row[R.J],
                                row[R.B], row[R.p])
    Rs_c, Ld_c, Lq_c, psi_c = row[R.Rs_c], row[R.Ld_c], row[R.Lq_c], row[R.psi_c]
    Kpi, Kii, Kpw, Kiw = row[R.Kpi], row[R.Kii], row[R.Kpw], row[R.Kiw]
    Vdc, iq_max = row[R.Vdc], row[R.iq_max]
    h = cfg[C.h]
    n_steps = int(cfg[C.n_steps])
    Ni = int(cfg[C.steps_per_i])
    Nw = int(cfg[C.i_per_w])
    n_ref = cfg[C.n_ref_rpm]
    t_ramp = cfg[C.t_ramp]
    T_load = cfg[C.T_load]
    k_on = int(cfg[C.k_on])
    k_off = int(cfg[C.k_off])
    band = cfg[C.band]
    Np = int(cfg[C.steps_per_pwm])                # plant steps per carrier period
    t_dead = cfg[C.t_dead]
    count_rad = 2.0 * math.pi / cfg[C.encoder_counts]   # one encoder count, rad
    sdel_i = int(cfg[C.speed_delay_i])            # current samples until a new i_q* is used
    observe = opt[O.speed_observer] == SpeedObserver.load
    obs_a, obs_b, obs_kt = cfg[C.obs_a], cfg[C.obs_b], cfg[C.obs_kt]
    obs_m1, obs_m2 = cfg[C.obs_m1], cfg[C.obs_m2]
    form, form_w = opt[O.current_integrator], opt[O.speed_integrator]
    cdel = opt[O.current_delay]
    aw, smeas, vlim = opt[O.anti_windup], opt[O.speed_measurement], opt[O.voltage_limit]
    switching = opt[O.inverter] == InverterModel.switching
    comp = opt[O.dead_time_comp]
    fe = opt[O.plant] == PlantModel.fe
    fw = opt[O.field_weakening]                   # spmsm.control.field_weakening
    fw_Kp, fw_KiT = cfg[C.fw_Kp], cfg[C.fw_KiT]
    fw_tab = cfg[C.fw_table] > 0.5                # the feedforward reads the map's table
    fw_w_top = cfg[C.fw_w_top]
    # a field-weakening run is not_reached only where the envelope puts n_ref
    # beyond the drive (unloaded: start-up and end; loaded: the load window)
    beyond_u = fw == FieldWeakening.none or cfg[C.fw_beyond_unloaded] > 0.5
    beyond_l = fw == FieldWeakening.none or cfg[C.fw_beyond_loaded] > 0.5
    g0, g1, g2, g3, g4, g5 = grid_args(cfg[C.fe_psi_d0], cfg[C.fe_dpsi_d], cfg[C.fe_psi_q0],
                                       cfg[C.fe_dpsi_q], cfg[C.fe_theta0], cfg[C.fe_dtheta])

    Tsi = Ni * h
    Tsw = Nw * Tsi
    KiT_i = Kii * Tsi
    KiT_w = Kiw * Tsw
    u_limit = u_max(Vdc)                  # linear-region SVPWM
    u_fw = cfg[C.fw_margin] * u_limit     # what field weakening aims |u| at, V
    w_ref_final = rpm_to_rad_s(n_ref)
    i_div = 3.0 * iq_max                          # divergence thresholds
    w_div = 3.0 * max(w_ref_final, 1.0)
    lo = n_ref * (1.0 - band)
    hi = n_ref * (1.0 + band)
    t_on = k_on * h

    # phase quarters: last quarter of start-up, of the load window, of the end
    k_steady0 = k_on - (k_on // 4)
    k_load_q = k_off - (k_off - k_on) // 4
    k_final0 = n_steps - (n_steps - k_off) // 4
    # oscillation windows over the second half of the unloaded end
    k_obs0 = n_steps - (n_steps - k_off) // 2
    win_len = max((n_steps + 1 - k_obs0) // OSC_WINDOWS, 1)
    k_last0 = k_obs0 + (OSC_WINDOWS - 1) * win_len  # first sample of the last window
    delta_n = (OSC_FLOOR_SWITCHING_OF_BAND if switching else OSC_FLOOR_OF_BAND) \
        * band * n_ref                            # r/min
    if smeas == SpeedMeasurement.encoder:         # the encoder's dither is not an oscillation
        delta_n = max(delta_n, rad_s_to_rpm(OSC_ENCODER_STEPS * count_rad / Tsw))
    if fe:                                        # the map's position-locked ripple is not either
        delta_n = max(delta_n, OSC_FORCED_MARGIN * row[R.fe_forced_pp_rpm])
    delta_i = OSC_IQ_FLOOR_OF_MAX * iq_max          # A
    # plant=fe: while the voltage limit holds the current PIs of a run short of
    # its reference, the back-EMF harmonics drive the current through the
    # winding alone (forced_i, below)
    delta_i_held = delta_i
    if fe:
        delta_i_held = max(delta_i, OSC_FORCED_MARGIN * row[R.fe_forced_iq_pp_A])

    # plant state
    i_d = 0.0
    i_q = 0.0
    w = 0.0
    theta = 0.0
    psi_d = cfg[C.fe_psi_d_init]                  # plant=fe: the states, Wb ...
    psi_q = cfg[C.fe_psi_q_init]
    T_e = 0.0                                     # ... and the map's torque, N m
    # the map's interpolation cell the last lookup of fe_rk4_step used (NaN: none yet)
    fe_cell = np.full(CELL_SIZE, math.nan)
    if fe:
        i_d, i_q, T_e = lookup(psi_d, psi_q, theta, p, inv, g0, g1, g2, g3, g4, g5)
    # controller state
    I_w = 0.0
    e_w_prev = 0.0
    I_d = 0.0
    I_q = 0.0
    e_d_prev = 0.0
    e_q_prev = 0.0
    theta_last = 0.0
    iq_ref = 0.0
    iq_dem = 0.0                                  # the speed loop's i_q* before the circle
    id_ref = 0.0                                  # i_d*: 0 without field weakening
    iq_lim = iq_max                               # the circle's i_q limit at i_d*
    fw_I = 0.0                                    # the voltage loop's integrator, A
    u_ss = 0.0                                    # the steady-state |u*|, last current sample
    fw_sat = False                                # a saturation the voltage loop answers
    w_meas = 0.0
    iq_pending = 0.0                              # the speed PI's output not yet in use ...
    iq_wait = 0                                   # ... for this many more current samples
    obs_w = 0.0                                   # load observer: predicted speed, rad/s ...
    obs_tl = 0.0                                  # ... and load torque, N m
    obs_wf = 0.0                                  # ... the speed corrected by the measurement
    tl_est = 0.0                                  # the load estimate in use, N m
    u_d = 0.0
    u_q = 0.0
    ud_pending = 0.0
    uq_pending = 0.0
    i_count = 0                                   # samples to the next current / speed sample
    w_count = 0
    # switching inverter
    Tp = Np * h
    pwm_count = 0                                 # steps to the next carrier period
    edges = np.zeros(EDGES_PER_PERIOD)
    bounds = np.zeros(EDGES_PER_PERIOD + 2)
    latch_edge = np.full(3, -1.0)                 # per leg: start of the last dead interval
    latch_i = np.zeros(3)                         # ... and the current latched there
    ua_ref = 0.0
    e_dc = 0.0
    e_cu = 0.0
    e_load = 0.0
    e_fric = 0.0

    # metrics state
    start_entry = math.nan
    first_band = math.nan
    rise10 = math.nan
    rise90 = math.nan
    n_max = -1e300
    n_min = 1e300
    rec_entry = math.nan
    t_prev = math.nan
    n_prev = math.nan
    sq_all = 0.0
    sq_load = 0.0
    sq_steady = 0.0
    iq_peak = 0.0
    u_peak = 0.0
    itae = 0.0
    # status evidence
    diverged = False
    i_clip_now = False                            # the last speed sample was clipped
    n_v_limited = 0
    n_i_limited = 0
    lim0 = False                                  # a limit acted in the last quarter of ...
    lim1 = False                                  # ... start-up, the load window, the end
    lim2 = False
    out_final = False
    n_end0 = math.nan                             # speed at the end of start-up / load
    n_end1 = math.nan
    win_end = k_obs0 + win_len                    # first sample of the next window
    n_closed = 0                                  # windows closed so far
    n_v_last = 0                                  # voltage-limited samples in the last window
    osc_n = osc_start(0.0)                       # swing trackers of n and i_q
    osc_i = osc_start(0.0)

    for k in range(n_steps + 1):
        t = k * h
        # ---------------- discrete controller -------------------------
        if i_count == 0:
            i_count = Ni
            if iq_wait > 0:                     # the delayed i_q* of the speed loop
                iq_wait -= 1
                if iq_wait == 0:
                    iq_dem = iq_pending
            if w_count == 0:
                w_count = Nw
                # speed loop, every Tsw
                if smeas == SpeedMeasurement.sample:
                    w_meas = w
                else:
                    # position difference over Tsw; the encoder's angle is
                    # quantised to whole counts (floor: the last edge passed)
                    theta_read = theta if smeas == SpeedMeasurement.average else \
                        math.floor(theta / count_rad) * count_rad
                    w_meas = (theta_read - theta_last) / Tsw if k > 0 else 0.0
                    theta_last = theta_read
                w_ref = w_ref_final * min(t / t_ramp, 1.0)
                i_ff = 0.0
                if observe:                     # correct the prediction with the measurement
                    innov = w_meas - obs_w
                    obs_wf = obs_w + obs_m1 * innov
                    tl_est = obs_tl + obs_m2 * innov
                    i_ff = tl_est / obs_kt
                iq_cmd, I_w, e_w_prev, i_clip = _speed_loop(
                    w_ref, w_meas, I_w, e_w_prev, Kpw, KiT_w, form_w, aw, iq_lim, i_ff)
                if observe:                     # predict the next sample, i_q held
                    obs_w = obs_a * obs_wf + obs_b * (obs_kt * i_q - tl_est)
                    obs_tl = tl_est
                # at the limit and pushing towards the reference
                i_clip_now = i_clip and e_w_prev * iq_cmd > 0.0
                if i_clip:
                    if k < n_steps:
                        n_i_limited += 1
                    lim0, lim1, lim2 = _limit_seen(k, k_steady0, k_on, k_load_q, k_off,
                                                   k_final0, lim0, lim1, lim2)
                if sdel_i == 0:
                    iq_dem = iq_cmd
                else:                           # used sdel_i current samples from now
                    iq_pending = iq_cmd
                    iq_wait = sdel_i
            w_count -= 1
            # field weakening: i_d*, and i_q* on the current circle, every Tsi
            if fw == FieldWeakening.none:
                iq_ref = iq_dem
            else:
                if fw == FieldWeakening.feedforward and fw_tab:
                    id_ref, iq_lim = fw_feedforward_table(iq_dem, p * w_meas, fwt, fw_w_top,
                                                          iq_max)
                elif fw == FieldWeakening.feedforward:
                    id_ref, iq_lim = fw_feedforward(iq_dem, p * w_meas, Rs_c, Ld_c, Lq_c,
                                                    psi_c, u_fw, iq_max)
                else:
                    id_ref, fw_I, iq_lim = fw_voltage_loop(u_ss, u_fw, fw_I, fw_Kp, fw_KiT,
                                                           iq_max)
                iq_ref = min(max(iq_dem, -iq_lim), iq_lim)
            # current loops, every Tsi
            ud_c, uq_c, I_d, I_q, e_d_prev, e_q_prev, v_clip, u_ss = _current_loop(
                i_d, i_q, w, id_ref, iq_ref, I_d, I_q, e_d_prev, e_q_prev, Kpi, KiT_i, form,
                aw, p, Ld_c, Lq_c, psi_c, u_limit, vlim)
            # what the voltage loop reads: at the limit the anti-windup holds the
            # integrators, so u_ss stops growing; a saturation that starts within the
            # margin of the target is the flux's, and until it ends the loop reads
            # the limit itself
            fw_sat = v_clip and (fw_sat or u_ss >= 2.0 * u_fw - u_limit)
            if fw_sat:
                u_ss = max(u_ss, u_limit)
            if v_clip:
                if k >= k_last0:
                    n_v_last += 1
                if k < n_steps:
                    n_v_limited += 1
                lim0, lim1, lim2 = _limit_seen(k, k_steady0, k_on, k_load_q, k_off,
                                               k_final0, lim0, lim1, lim2)
            if cdel == 1:
                u_d = ud_pending
                u_q = uq_pending
                ud_pending = ud_c
                uq_pending = uq_c
            else:
                u_d = ud_c
                u_q = uq_c
            u_now = math.sqrt(u_d * u_d + u_q * u_q)   # |u| changes only here
            if u_now > u_peak:
                u_peak = u_now
        i_count -= 1
        if switching:
            if pwm_count == 0:                          # a carrier period starts
                pwm_count = Np
                ua_ref = plan_carrier(edges, u_d, u_q, iq_ref, w, theta, p, Vdc, t, Tp,
                                       t_dead, comp)
            pwm_count -= 1

        T_L = T_load if (k >= k_on and k < k_off) else 0.0

        # ---------------- metrics at t_k --------------------------------
        n = rad_s_to_rpm(w)
        err_iq = i_q - iq_ref          # at t_k, with the reference held over [t_k, t_k+1)
        a_iq = abs(i_q)
        if a_iq > iq_peak:
            iq_peak = a_iq
        if k < k_on:
            start_entry, first_band, rise10, rise90, n_max = _startup_update(
                start_entry, first_band, rise10, rise90, n_max, t_prev, n_prev, t, n,
                lo, hi, n_ref)
            n_end0 = n
        elif k < k_off:
            rec_entry, n_min, itae = _load_update(
                rec_entry, n_min, itae, t_prev if k > k_on else math.nan, n_prev, t, n,
                lo, hi, n_ref, t_on, h)
            n_end1 = n
        elif k >= k_obs0:                               # oscillation windows
            if k == k_obs0:
                osc_n = osc_start(n)
                osc_i = osc_start(i_q)
            elif k == win_end and n_closed < OSC_WINDOWS - 1:
                osc_n = osc_close_window(osc_n, n_closed)
                osc_i = osc_close_window(osc_i, n_closed)
                n_closed += 1
                win_end += win_len
            osc_n = osc_sample(osc_n, n, delta_n)
            osc_i = osc_sample(osc_i, i_q, delta_i)
        if k >= k_final0 and (n < lo or n > hi):
            out_final = True
        t_prev = t
        n_prev = n

        if record:                                      # one row of TRACE
            trace[k, T.t_s] = t
            trace[k, T.n_rpm] = n
            trace[k, T.n_ref_rpm] = n_ref * min(t / t_ramp, 1.0)
            trace[k, T.id_A] = i_d
            trace[k, T.iq_A] = i_q
            trace[k, T.iq_ref_A] = iq_ref
            if fe:
                trace[k, T.Te_Nm] = T_e
                trace[k, T.psi_d_Wb] = psi_d
                trace[k, T.psi_q_Wb] = psi_q
            else:
                trace[k, T.Te_Nm] = torque(i_d, i_q, psi, Ld, Lq, p)
                trace[k, T.psi_d_Wb] = Ld * i_d + psi
                trace[k, T.psi_q_Wb] = Lq * i_q
            trace[k, T.ud_V] = u_d
            trace[k, T.uq_V] = u_q
            trace[k, T.omega_m] = w
            trace[k, T.T_L_Nm] = T_L
            trace[k, T.theta_m_rad] = theta
            trace[k, T.iq_int_A] = I_w
            trace[k, T.TL_hat_Nm] = tl_est
            trace[k, T.id_ref_A] = id_ref
            if switching:                               # u_a instantaneous; the step's mean below
                i_a, i_b, i_c = dq_to_abc(i_d, i_q, p * theta)
                s_a, s_b, s_c = poles(t, edges, t_dead, i_a, i_b, i_c)
                trace[k, T.ia_A] = i_a
                trace[k, T.ua_V] = alpha_beta(s_a, s_b, s_c, Vdc)[0]
                trace[k, T.ua_ref_V] = ua_ref

        if k == n_steps:
            break

        # ---------------- plant: one RK4 step of h -----------------------
        if switching:                                   # ... one per piece of constant voltage
            theta0 = theta
            if fe:
                (psi_d, psi_q, w, theta, de_dc, de_cu, q_w2, ua_mean, i_d, i_q,
                 T_e) = fe_switching_step(psi_d, psi_q, w, theta, i_d, i_q, T_e, T_L, Rs, J, B,
                                          p, Vdc, t, h, edges, bounds, t_dead, latch_edge,
                                          latch_i, inv, fe_cell, g0, g1, g2, g3, g4, g5)
            else:
                i_d, i_q, w, theta, de_dc, de_cu, q_w2, ua_mean = switching_step(
                    i_d, i_q, w, theta, T_L, Rs, Ld, Lq, psi, J, B, p, Vdc, t, h, edges,
                    bounds, t_dead, latch_edge, latch_i)
            e_dc += de_dc
            e_cu += de_cu
            e_load += T_L * (theta - theta0)
            e_fric += B * q_w2
            if record:
                trace[k, T.ua_V] = ua_mean
        elif fe:                                        # with the map's i, T of the new state
            psi_d, psi_q, w, theta, i_d, i_q, T_e = fe_rk4_step(
                psi_d, psi_q, w, theta, i_d, i_q, T_e, u_d, u_q, T_L, Rs, J, B, p, h, inv,
                fe_cell, g0, g1, g2, g3, g4, g5)
        else:
            i_d, i_q, w, theta = rk4_step(i_d, i_q, w, theta, u_d, u_q, T_L,
                                          Rs, Ld, Lq, psi, J, B, p, h)
        sq_all, sq_load, sq_steady = _iq_error_update(
            sq_all, sq_load, sq_steady, err_iq, i_q - iq_ref, h, k, k_on, k_off, k_steady0)

        currents_bounded = abs(i_d) < i_div and abs(i_q) < i_div      # False for NaN
        # a speed running away while the speed PI asks for all the current it
        # may have, towards the reference, is a load beyond the drive's torque
        # (T_L > K_t iq_max), not a loop going unstable: the run goes on, and
        # the phases it cannot finish make it not_reached
        runaway = not abs(w) < w_div
        if not currents_bounded or (runaway and not i_clip_now):
            diverged = True                          # diverged (or NaN): stop early
            if record:
                for kk in range(k + 1, n_steps + 1):
                    for c in range(trace.shape[1]):
                        trace[kk, c] = math.nan
            break

    # ---------------- status ---------------------------------------------------
    oscillating = False
    swing_n = math.nan
    swing_i = math.nan
    if not diverged:
        rep_n, halves_n, swing_n, _, _ = osc_verdict(osc_close_window(osc_n, n_closed))
        rep_i, _, _, last_i, swing_i = osc_verdict(osc_close_window(osc_i, n_closed))
        # a current-loop limit cycle is held by the voltage limit: it must act
        # on at least half of the current samples of the last window
        held = 2 * n_v_last * Ni >= n_steps + 1 - k_last0
        # ... except, on the FE plant, in a run that ends short of its band: the
        # voltage limit then holds the PIs because the speed cannot be reached,
        # and the current ripples by what the back-EMF harmonics force through
        # the winding alone; only a swing beyond that is the loop's
        forced_i = fe and n_prev < lo and swing_i <= delta_i_held
        oscillating = n_closed == OSC_WINDOWS - 1 and (
            (rep_n and halves_n) or (rep_i and last_i and held and not forced_i))
    start_time = start_entry
    recovery_time = rec_entry - t_on
    n_end2 = n_prev
    times_defined = not (math.isnan(start_time) or math.isnan(recovery_time))
    unsettled = not times_defined or out_final
    code, shortfall = _decide_status(
        diverged, oscillating,
        _shortfall(n_end0, lo, n_ref, lim0 and beyond_u),
        _shortfall(n_end1, lo, n_ref, lim1 and beyond_l),
        _shortfall(n_end2, lo, n_ref, lim2 and beyond_u),
        unsettled, n_v_limited > 0 or n_i_limited > 0)

    metrics[M.status] = code
    metrics[M.start_time_s] = _indicator(code, start_time)
    metrics[M.overshoot_pct] = _indicator(code, (n_max - n_ref) / n_ref * 100.0)
    metrics[M.load_drop_rpm] = _indicator(code, n_ref - n_min)
    metrics[M.recovery_time_s] = _indicator(code, recovery_time)
    metrics[M.iq_error_A] = _indicator(code, math.sqrt(sq_all / (n_steps * h)))   # Eq. 15, run
    metrics[M.iq_error_load_A] = _indicator(code, math.sqrt(sq_load / ((k_off - k_on) * h)))
    metrics[M.iq_error_steady_A] = _indicator(code, math.sqrt(sq_steady / ((k_on - k_steady0) * h)))
    metrics[M.rise_time_s] = _indicator(code, rise90 - rise10)
    metrics[M.t_first_band_s] = _indicator(code, first_band)
    metrics[M.iq_peak_A] = _indicator(code, iq_peak)
    metrics[M.u_peak_V] = _indicator(code, u_peak)
    metrics[M.itae_load] = _indicator(code, itae)
    metrics[M.shortfall_rpm] = _indicator(code, shortfall)
    metrics[M.v_limit_time_s] = n_v_limited * Tsi
    metrics[M.i_limit_time_s] = n_i_limited * Tsw
    metrics[M.osc_speed_pp_rpm] = swing_n
    metrics[M.osc_iq_pp_A] = swing_i
    metrics[M.diverged] = _flag(diverged)
    metrics[M.oscillating] = _flag(oscillating)
    metrics[M.limit_in_final_quarter] = _flag(lim2)
    metrics[M.out_of_band_in_final_quarter] = _flag(out_final)
    metrics[M.start_and_recovery_defined] = _flag(times_defined)
    metrics[M.energy_dc_J] = e_dc if switching else math.nan
    metrics[M.energy_copper_J] = e_cu if switching else math.nan
    metrics[M.energy_load_J] = e_load if switching else math.nan
    metrics[M.energy_friction_J] = e_fric if switching else math.nan


@compiled(parallel=True)
def run_batch(rows, cfg, opt, metrics, trace, n_record, inv, fwt):
    """Simulate every row of ``rows`` (shape (n, len(ROW)), the layout of
    :mod:`spmsm.sim.layout`); ``inv`` the inverse flux map of ``plant=fe``
    (shared by the batch; any (1, 2, 2, 3) array with ``plant=dq``); ``fwt``
    the feedforward's table of that map (any (2, 4) array when not read).

    ``metrics`` (n, len(METRICS)) is filled in place; the first ``n_record``
    scenarios also fill ``trace[s]`` (shape (n_steps+1, len(TRACE))).
    """
    for s in prange(rows.shape[0]):
        if s < n_record:
            _run_one(rows[s], cfg, opt, metrics[s], trace[s], True, inv, fwt)
        else:
            _run_one(rows[s], cfg, opt, metrics[s], trace[0], False, inv, fwt)
