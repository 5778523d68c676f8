"""The switching two-level inverter: centre-aligned SVPWM with dead time.

The paper's inverter is an average model: the commanded dq voltage reaches the
motor unchanged.  This module is the switching alternative that the kernel
(:mod:`spmsm.sim.kernel`) uses with ``inverter=switching``:

* a two-level, three-phase bridge on a stiff DC link ``Vdc``; the pole
  voltage of phase x against the negative rail is ``s_x Vdc``, s_x = 1 when
  the upper device (or its diode) conducts;
* centre-aligned SVPWM by min-max zero-sequence injection
  (:func:`svpwm_duties`): in each carrier period of length ``Tp`` starting at
  ``t0`` the pole of phase x is high, without dead time, during
  [t0 + (1 - d_x) Tp/2, t0 + (1 + d_x) Tp/2) (:func:`carrier_edges`); the
  period starts and ends in the zero vector 000, the carrier's valley, where
  the controller samples the current (there it equals its period average);
* dead time ``t_dead`` after each commanded edge: both devices of the leg are
  off and the pole follows the current through a diode, low for i_x > 0
  (lower diode), high for i_x < 0 (upper diode) (:func:`pole_state`).  The
  high time of a leg is so shortened by t_dead per edge pair for i_x > 0 and
  lengthened for i_x < 0: a mean pole-voltage error of
  -sign(i_x) t_dead f_pwm Vdc.  The sign is that of the phase current at the
  start of the dead interval, latched for the interval (the kernel's
  ``latched_pole``): a current that crosses zero inside a dead interval of a
  few microseconds is not followed, and the result does not depend on the
  plant step;
* ``dead_time_comp = sign`` adds sign(i_x) t_dead / Tp to each duty, with the
  current sampled at the period start;
* the stationary-frame voltage of the pole states (:func:`alpha_beta`): the
  amplitude-invariant Clarke transform of the pole voltages, in which the
  common mode drops out, so that ``u_alpha`` is phase a's voltage against
  the motor's isolated neutral; the plant rotates it into dq with the rotor
  angle at each RK4 stage (:func:`spmsm.model.plant.rk4_step_stationary`,
  :func:`spmsm.model.fe_plant.fe_rk4_step_stationary` for the flux map).

The switching instants of a period are computed from the duties (no search):
:func:`piece_bounds` lists, in time order, those that fall inside one plant
step; the voltage is constant between two consecutive ones.

All functions are compiled with numba and called by the kernel (:mod:`spmsm.sim.kernel`
says why they are not inlined by numba).
"""

from __future__ import annotations

import math

import numpy as np
from spmsm.base.frames import clarke, dq_to_abc, inverse_clarke, inverse_park_cs
from spmsm.base.jit import compiled
from spmsm.model.fe_plant import fe_rk4_step_stationary
from spmsm.base.options import DeadTimeCompensation
from spmsm.model.plant import rk4_step_stationary

EDGES_PER_PERIOD = 12
"""Switching instants per carrier period: 3 legs x (on, off) x (commanded,
end of dead time)."""


@compiled
def svpwm_duties(u_alpha, u_beta, Vdc):
    """Duty cycles (0-1) of the three legs for the stationary-frame voltage
    command ``(u_alpha, u_beta)`` (V, amplitude-invariant): min-max
    zero-sequence injection, centred in the DC link.  Linear for
    |u| <= Vdc/sqrt(3); beyond it each duty is clipped to [0, 1].

    Returns ``(d_a, d_b, d_c)``.
    """
    v_a, v_b, v_c = inverse_clarke(u_alpha, u_beta)
    v_0 = -0.5 * (max(v_a, v_b, v_c) + min(v_a, v_b, v_c))     # zero sequence
    d_a = min(max(0.5 + (v_a + v_0) / Vdc, 0.0), 1.0)
    d_b = min(max(0.5 + (v_b + v_0) / Vdc, 0.0), 1.0)
    d_c = min(max(0.5 + (v_c + v_0) / Vdc, 0.0), 1.0)
    return d_a, d_b, d_c


@compiled
def compensate(d, i, t_dead, Tp):
    """A duty with the sign compensation of dead time: d + sign(i) t_dead/Tp,
    clipped to [0, 1] (no change for i = 0)."""
    if i > 0.0:
        d += t_dead / Tp
    elif i < 0.0:
        d -= t_dead / Tp
    return min(max(d, 0.0), 1.0)


@compiled
def carrier_edges(d, t0, Tp):
    """Commanded rising and falling edge (s) of one leg with duty ``d`` in the
    carrier period starting at ``t0`` (centre-aligned)."""
    return t0 + 0.5 * (1.0 - d) * Tp, t0 + 0.5 * (1.0 + d) * Tp


@compiled
def pole_state(t, rise, fall, t_dead, i):
    """Pole state (1.0 high, 0.0 low) of one leg at time ``t`` (s) for the
    commanded edges ``rise``, ``fall`` and the phase current ``i`` (A).

    Inside a dead interval [edge, edge + t_dead) the pole follows the
    current's diode: low for i >= 0, high for i < 0.  Otherwise high from the
    end of the rise's dead interval to the fall.
    """
    if (rise <= t < rise + t_dead) or (fall <= t < fall + t_dead):
        return 1.0 if i < 0.0 else 0.0
    if rise + t_dead <= t < fall:
        return 1.0
    return 0.0


@compiled
def dead_interval_start(t, rise, fall, t_dead):
    """Start (s) of the dead interval of one leg that contains ``t``, or NaN
    when ``t`` is in none."""
    if rise <= t < rise + t_dead:
        return rise
    if fall <= t < fall + t_dead:
        return fall
    return math.nan


@compiled
def alpha_beta(s_a, s_b, s_c, Vdc):
    """Stationary-frame voltage (V) of the pole states: the Clarke transform
    of the pole voltages s_x Vdc against the negative rail.  Their common
    mode drops out, so this is also the transform of the phase voltages
    against the isolated neutral, v_x = Vdc (s_x - (s_a + s_b + s_c)/3), and
    ``u_alpha`` is v_a.  Returns ``(u_alpha, u_beta)``."""
    return clarke(Vdc * s_a, Vdc * s_b, Vdc * s_c)


@compiled
def piece_bounds(edges, t_a, t_b, out):
    """The instants of ``edges`` (the 6 commanded edges of a period; each is
    also followed by the end of its dead interval, passed as edges[6:12])
    strictly inside (t_a, t_b), sorted, written into ``out`` between
    ``out[0] = t_a`` and the returned end ``out[n] = t_b``.

    Returns ``n``, the number of constant-voltage pieces of [t_a, t_b].
    """
    n = 1
    out[0] = t_a
    for j in range(EDGES_PER_PERIOD):
        e = edges[j]
        if t_a < e < t_b:
            # insertion into the sorted part out[1:n]
            m = n
            while m > 1 and out[m - 1] > e:
                out[m] = out[m - 1]
                m -= 1
            out[m] = e
            n += 1
    out[n] = t_b
    return n


# ---------------------------------------------------------------------------
# what the kernel calls: one carrier period's plan, one plant step
# ---------------------------------------------------------------------------


@compiled
def plan_carrier(edges, u_d, u_q, iq_ref, w, theta, p, Vdc, t0, Tp, t_dead, comp):
    """Lay out the 12 switching instants of the carrier period starting at
    ``t0`` into ``edges`` (rises a, b, c, falls a, b, c, then each plus
    t_dead).  The held dq command is rotated to the stationary frame at the
    angle the rotor will have at the period's centre, p (theta + w Tp/2): the
    period's mean voltage then is the dq command to second order in the
    angle the rotor turns in a period.  The sign compensation (``comp`` = 1)
    takes the signs of the reference currents (i_d* = 0, i_q*) at that
    angle: the measured current's ripple straddles zero at light load and
    its sign would chatter.  Returns the reference u_alpha (V), which is the
    phase-a voltage asked for."""
    th_c = p * (theta + 0.5 * Tp * w)
    c = math.cos(th_c)
    s = math.sin(th_c)
    u_alpha, u_beta = inverse_park_cs(u_d, u_q, c, s)
    d_a, d_b, d_c = svpwm_duties(u_alpha, u_beta, Vdc)
    if comp == DeadTimeCompensation.sign:          # sign compensation, reference currents
        i_alpha, i_beta = inverse_park_cs(0.0, iq_ref, c, s)
        i_a, i_b, i_c = inverse_clarke(i_alpha, i_beta)
        d_a = compensate(d_a, i_a, t_dead, Tp)
        d_b = compensate(d_b, i_b, t_dead, Tp)
        d_c = compensate(d_c, i_c, t_dead, Tp)
    edges[0], edges[3] = carrier_edges(d_a, t0, Tp)
    edges[1], edges[4] = carrier_edges(d_b, t0, Tp)
    edges[2], edges[5] = carrier_edges(d_c, t0, Tp)
    for j in range(6):
        edges[6 + j] = edges[j] + t_dead
    return u_alpha


@compiled
def poles(t, edges, t_dead, i_a, i_b, i_c):
    """The three pole states at ``t`` for the planned period, with the
    currents ``i_a, i_b, i_c`` deciding any dead interval (for the trace)."""
    return (pole_state(t, edges[0], edges[3], t_dead, i_a),
            pole_state(t, edges[1], edges[4], t_dead, i_b),
            pole_state(t, edges[2], edges[5], t_dead, i_c))


@compiled
def latched_pole(x, t_mid, edges, t_dead, i_now, latch_edge, latch_i):
    """Pole state of leg ``x`` over a piece with midpoint ``t_mid``: inside a
    dead interval the current is the one latched at the interval's start
    (``i_now``, the current at this piece's start, when the piece is the
    interval's first)."""
    start = dead_interval_start(t_mid, edges[x], edges[3 + x], t_dead)
    if not math.isnan(start):
        if latch_edge[x] != start:
            latch_edge[x] = start
            latch_i[x] = i_now
        return pole_state(t_mid, edges[x], edges[3 + x], t_dead, latch_i[x])
    return pole_state(t_mid, edges[x], edges[3 + x], t_dead, i_now)


@compiled
def switching_step(m, state, values, T_L, Vdc, t_a, h, carrier, inv, cell, grid):
    """Advance the plant of the motor ``m`` (:class:`spmsm.model.plant.DqMotor`)
    over one plant step [t_a, t_a + h] under the switching inverter on the
    DC link ``Vdc`` (V): one RK4 step under a stationary-frame voltage over
    each piece between consecutive switching instants; in a dead interval a
    pole follows the current latched at the interval's start.  ``carrier`` =
    ``(edges, bounds, t_dead, latch_edge, latch_i)``: the period's switching
    instants, room for a step's piece bounds, the dead time (s), and per
    leg the last dead interval's start (s) and the current latched there
    (A), kept across steps.

    The dq plant (``inv`` None): ``state`` = ``(i_d, i_q, omega_m, theta_m)``,
    each piece one step of :func:`spmsm.model.plant.rk4_step_stationary`.
    The flux-map plant: ``state`` = ``(psi_d, psi_q, omega_m, theta_m)``,
    each piece one step of :func:`spmsm.model.fe_plant.fe_rk4_step_stationary`
    on the inverse map ``inv`` (its ``cell`` cache and ``grid``), ``values``
    = ``(i_d, i_q, T_e)`` the map's at the initial state.  (numba compiles
    one variant per plant: a None ``inv`` drops the map's branch.)

    Returns ``(state, values, (e_dc, e_cu, q_w2, u_a))``: after the step,
    the map's values there (``values`` as given for the dq plant), and the
    step's DC-link energy Vdc sum s_x int i_x (J), its copper loss (J), int
    omega_m^2 (rad^2/s) and the mean phase-a voltage (V).  (int omega_m over
    the step is the change of theta.)
    """
    edges, bounds, t_dead, latch_edge, latch_i = carrier
    n = piece_bounds(edges, t_a, t_a + h, bounds)
    e_dc = 0.0
    e_cu = 0.0
    q_w2 = 0.0
    va_int = 0.0
    for j in range(n):
        t0 = bounds[j]
        dt = bounds[j + 1] - t0
        if dt <= 0.0:
            continue
        if inv is None:
            i_d, i_q = state[0], state[1]
        else:
            i_d, i_q = values[0], values[1]
        i_a, i_b, i_c = dq_to_abc(i_d, i_q, m.p * state[3])
        t_mid = t0 + 0.5 * dt
        s_a = latched_pole(0, t_mid, edges, t_dead, i_a, latch_edge, latch_i)
        s_b = latched_pole(1, t_mid, edges, t_dead, i_b, latch_edge, latch_i)
        s_c = latched_pole(2, t_mid, edges, t_dead, i_c, latch_edge, latch_i)
        u_alpha, u_beta = alpha_beta(s_a, s_b, s_c, Vdc)
        if inv is None:
            state, (q_a, q_b, q_c, cu, w2) = rk4_step_stationary(m, state, u_alpha, u_beta,
                                                                 T_L, dt)
        else:
            state, (q_a, q_b, q_c, cu, w2), values = fe_rk4_step_stationary(
                m, state, values, u_alpha, u_beta, T_L, dt, inv, cell, grid)
        e_dc += Vdc * (s_a * q_a + s_b * q_b + s_c * q_c)
        e_cu += cu
        q_w2 += w2
        va_int += u_alpha * dt                    # phase a against the neutral
    return state, values, (e_dc, e_cu, q_w2, va_int / h)


def period_edges(u_alpha: float, u_beta: float, Vdc: float, t0: float, Tp: float,
                 t_dead: float, iq_ref: float = 0.0, comp: bool = False) -> np.ndarray:
    """The 12 switching instants (s) of one carrier period starting at
    ``t0`` for the stationary-frame command ``(u_alpha, u_beta)`` (V), laid
    out by the kernel's own :func:`plan_carrier`: a rotor standing at angle
    0 turns the dq command into that stationary one unchanged.  With
    ``comp`` the sign compensation takes the reference currents (0,
    ``iq_ref``) at that angle.  For tests and plots."""
    edges = np.empty(EDGES_PER_PERIOD)
    plan_carrier(edges, u_alpha, u_beta, iq_ref, 0.0, 0.0, 1, Vdc, t0, Tp, t_dead,
                 int(DeadTimeCompensation.sign if comp else DeadTimeCompensation.none))
    return edges
