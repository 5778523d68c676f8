"""The compiled kernel's records: what a run is given and what it carries
from one step to the next, as namedtuples by name.

numba compiles a namedtuple of scalars to a plain structure: a record passed
to or returned from a compiled piece costs what its fields would, and the
pieces read ``c.Kpi`` instead of taking dozens of positional scalars.
Records that do not change during a run are built once from the kernel's
input arrays (:mod:`spmsm.sim.layout`); the states are rebuilt by the piece
that advances them, so each piece shows what it changes.

* :class:`~spmsm.model.plant.DqMotor` -- the plant's true values (SI, ``p``
  pole pairs), of :func:`plant_values`;
* :class:`ControllerValues` -- the sampled cascade's gains, limits, options
  and rates (:mod:`spmsm.sim.controller`);
* :class:`RunSchedule` -- the run's steps, phases, band and thresholds
  (:mod:`spmsm.sim.evidence`);
* the states :class:`SpeedState`, :class:`CurrentState`,
  :class:`FieldState`, :class:`PlantState`, :class:`MetricsState`,
  :class:`LimitState` and :class:`SwingState`.
"""

from __future__ import annotations

import math
from collections import namedtuple

from spmsm.base.frames import rad_s_to_rpm, rpm_to_rad_s, u_max
from spmsm.base.jit import compiled
from spmsm.base.options import FieldWeakening, InverterModel, PlantModel, SpeedMeasurement, SpeedObserver
from spmsm.model.plant import DqMotor
from spmsm.sim.layout import C, O, R
from spmsm.sim.oscillation import (OSC_ENCODER_STEPS, OSC_FLOOR_OF_BAND, OSC_FORCED_MARGIN,
                                   OSC_FLOOR_SWITCHING_OF_BAND, OSC_IQ_FLOOR_OF_MAX, OSC_WINDOWS)

ControllerValues = namedtuple("ControllerValues", (
    "p", "Rs_c", "Ld_c", "Lq_c", "psi_c", "Kpi", "KiT_i", "Kpw", "KiT_w", "iq_max",
    "u_limit", "u_fw", "form", "form_w", "cdel", "aw", "smeas", "vlim", "Tsw", "count_rad",
    "sdel_i", "observe", "obs_a", "obs_b", "obs_kt", "obs_m1", "obs_m2", "fw", "fw_Kp",
    "fw_KiT", "fw_tab", "fw_w_top", "w_ref_final", "t_ramp"))
"""The controller: its nominal motor values (``_c``), gains (Ki as Ki T),
limits (A, V; ``u_fw`` the voltage field weakening aims at), option codes
(:mod:`spmsm.base.options`), the speed period Tsw (s), one encoder count
(rad), the speed loop's delay in current samples, the load observer, field
weakening, and the speed reference's final value (rad/s) and ramp (s)."""

RunSchedule = namedtuple("RunSchedule", (
    "h", "n_steps", "Ni", "Nw", "k_on", "k_off", "t_on", "T_load", "n_ref", "lo", "hi",
    "k_steady0", "k_load_q", "k_final0", "k_obs0", "win_len", "k_last0", "delta_n", "delta_i",
    "delta_i_held", "i_div", "w_div", "beyond_u", "beyond_l", "switching", "fe"))
"""The run: plant step (s), steps, plant steps per current sample, current
samples per speed sample, the load steps,
the reference (r/min) and its band, the phases' last quarters and the
oscillation windows (steps), the swing floors (r/min, A), the divergence
thresholds (A, rad/s), whether the envelope puts n_ref beyond the drive
unloaded and loaded, and the inverter and plant models."""

SpeedState = namedtuple("SpeedState", (
    "I_w", "e_w_prev", "theta_last", "w_meas", "obs_w", "obs_tl", "obs_wf", "tl_est",
    "iq_dem", "iq_pending", "iq_wait"))
"""The speed loop: integrator (A), last error (rad/s), the angle of the last
speed sample (rad), the measured speed (rad/s), the load observer's
prediction, load and corrected speed, the load estimate in use (N m), the
i_q* in use and the one not yet in use (A), and the current samples until
it is."""

FieldState = namedtuple("FieldState", "id_ref iq_lim iq_ref fw_I fw_sat u_ss")
"""Field weakening: i_d* (A), the circle's i_q limit at i_d* (A), i_q* (A),
the voltage loop's integrator (A), whether a saturation it answers holds,
and the steady-state |u*| of the last current sample (V)."""

CurrentState = namedtuple("CurrentState", (
    "I_d", "I_q", "e_d_prev", "e_q_prev", "u_d", "u_q", "ud_pending", "uq_pending"))
"""The current loops: integrators (V), last errors (A), the voltage applied
(V) and the one computed but not yet applied (one sample of delay)."""

PlantState = namedtuple("PlantState", "i_d i_q w theta psi_d psi_q T_e")
"""The plant: currents (A), mechanical speed (rad/s) and angle (rad), and
with ``plant=fe`` its states, the flux linkages (Wb), and the map's torque
(N m)."""

MetricsState = namedtuple("MetricsState", (
    "start_entry", "first_band", "rise10", "rise90", "n_max", "n_min", "rec_entry", "t_prev",
    "n_prev", "sq_all", "sq_load", "sq_steady", "iq_peak", "u_peak", "itae", "n_end0",
    "n_end1", "out_final"))
"""The streaming indicators (:mod:`spmsm.sim.evidence`)."""

LimitState = namedtuple("LimitState", (
    "n_v_limited", "n_i_limited", "n_v_last", "lim0", "lim1", "lim2", "i_clip_now"))
"""The limits' activity: voltage-limited current samples, clipped speed
samples, voltage-limited samples of the last oscillation window, whether a
limit acted in the last quarter of each phase, and whether the last speed
sample was clipped pushing towards the reference."""

SwitchingValues = namedtuple("SwitchingValues", "t_dead comp steps_per_period")
"""The switching inverter: the dead time (s), the code of its compensation
(:class:`spmsm.base.options.DeadTimeCompensation`) and the plant steps per
carrier period."""

SwingState = namedtuple("SwingState", "osc_n osc_i win_end n_closed")
"""The swing trackers of n and i_q (:mod:`spmsm.sim.oscillation`), the first
step of the next window and the windows closed."""


@compiled
def plant_values(row):
    """The plant's :class:`~spmsm.model.plant.DqMotor` of a scenario row."""
    return DqMotor(row[R.Rs], row[R.Ld], row[R.Lq], row[R.psi_f], row[R.J], row[R.B], row[R.p])


@compiled
def controller_values(row, cfg, opt):
    """:class:`ControllerValues` of a scenario row, the configuration and the options."""
    h = cfg[C.h]
    Tsi = int(cfg[C.steps_per_i]) * h
    Tsw = int(cfg[C.i_per_w]) * Tsi
    u_limit = u_max(row[R.Vdc])                   # linear-region SVPWM
    return ControllerValues(
        row[R.p], row[R.Rs_c], row[R.Ld_c], row[R.Lq_c], row[R.psi_c],
        row[R.Kpi], row[R.Kii] * Tsi, row[R.Kpw], row[R.Kiw] * Tsw, row[R.iq_max],
        u_limit, cfg[C.fw_margin] * u_limit,
        opt[O.current_integrator], opt[O.speed_integrator], opt[O.current_delay],
        opt[O.anti_windup], opt[O.speed_measurement], opt[O.voltage_limit], Tsw,
        2.0 * math.pi / cfg[C.encoder_counts], int(cfg[C.speed_delay_i]),
        opt[O.speed_observer] == SpeedObserver.load,
        cfg[C.obs_a], cfg[C.obs_b], cfg[C.obs_kt], cfg[C.obs_m1], cfg[C.obs_m2],
        opt[O.field_weakening], cfg[C.fw_Kp], cfg[C.fw_KiT], cfg[C.fw_table] > 0.5,
        cfg[C.fw_w_top], rpm_to_rad_s(cfg[C.n_ref_rpm]), cfg[C.t_ramp])


@compiled
def run_schedule(row, cfg, opt, c):
    """:class:`RunSchedule` of a scenario row, the configuration, the options
    and the row's :class:`ControllerValues` ``c``."""
    h = cfg[C.h]
    n_steps = int(cfg[C.n_steps])
    Ni = int(cfg[C.steps_per_i])
    k_on = int(cfg[C.k_on])
    k_off = int(cfg[C.k_off])
    n_ref = cfg[C.n_ref_rpm]
    band = cfg[C.band]
    switching = opt[O.inverter] == InverterModel.switching
    fe = opt[O.plant] == PlantModel.fe
    # a field-weakening run is not_reached only where the envelope puts n_ref
    # beyond the drive (unloaded: start-up and end; loaded: the load window)
    fw_none = opt[O.field_weakening] == FieldWeakening.none
    beyond_u = fw_none or cfg[C.fw_beyond_unloaded] > 0.5
    beyond_l = fw_none or cfg[C.fw_beyond_loaded] > 0.5
    # oscillation windows over the second half of the unloaded end
    k_obs0 = n_steps - (n_steps - k_off) // 2
    win_len = max((n_steps + 1 - k_obs0) // OSC_WINDOWS, 1)
    delta_n = (OSC_FLOOR_SWITCHING_OF_BAND if switching else OSC_FLOOR_OF_BAND) \
        * band * n_ref                            # r/min
    if opt[O.speed_measurement] == SpeedMeasurement.encoder:   # the encoder's dither
        delta_n = max(delta_n, rad_s_to_rpm(OSC_ENCODER_STEPS * c.count_rad / c.Tsw))
    if fe:                                        # the map's position-locked ripple
        delta_n = max(delta_n, OSC_FORCED_MARGIN * row[R.fe_forced_pp_rpm])
    delta_i = OSC_IQ_FLOOR_OF_MAX * row[R.iq_max]    # A
    # plant=fe: while the voltage limit holds the current PIs of a run short of
    # its reference, the back-EMF harmonics drive the current through the
    # winding alone
    delta_i_held = delta_i
    if fe:
        delta_i_held = max(delta_i, OSC_FORCED_MARGIN * row[R.fe_forced_iq_pp_A])
    return RunSchedule(
        h, n_steps, Ni, int(cfg[C.i_per_w]), k_on, k_off,
        k_on * h, cfg[C.T_load], n_ref, n_ref * (1.0 - band), n_ref * (1.0 + band),
        k_on - (k_on // 4), k_off - (k_off - k_on) // 4, n_steps - (n_steps - k_off) // 4,
        k_obs0, win_len, k_obs0 + (OSC_WINDOWS - 1) * win_len, delta_n, delta_i,
        delta_i_held, 3.0 * row[R.iq_max], 3.0 * max(c.w_ref_final, 1.0), beyond_u, beyond_l,
        switching, fe)
