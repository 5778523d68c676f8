"""Field weakening: the d-axis current reference above base speed.

With i_d* = 0 (the paper's control) the steady state of Eq. 5-6,

    u_d = Rs i_d - omega_e Lq i_q,     u_q = Rs i_q + omega_e (Ld i_d + psi_f),

reaches the voltage limit |u| = u_max = Vdc/sqrt(3) at the base speed, and
the drive can go no faster.  A negative i_d lowers u_q by omega_e Ld |i_d|,
so the same i_q fits under the limit at a higher speed; the current limit
becomes the circle i_d^2 + i_q^2 <= iq_max^2, so i_q* is clipped to
sqrt(iq_max^2 - i_d*^2).  (The characteristic current psi_f/Ld of the
paper's motor, 39 A, is above iq_max = 19.9 A: the weakening is bounded,
and the drive has a maximum speed, :mod:`spmsm.model.envelope`.)

Two ways to choose i_d*, the option ``field_weakening``
(:class:`spmsm.model.options.FieldWeakening`), both aiming |u| at
k u_max, k = ``fw_margin`` (0.95: the rest is what the current PIs need to
move the current without reaching the limit):

``feedforward``
    i_d* solves the steady state at the measured speed for the demanded
    i_q* (:func:`spmsm.model.envelope.id_at_voltage_limit`, inlined: the
    quadratic in i_d of |u|^2 = (k u_max)^2, with Rs), 0 exactly while
    i_d = 0 fits; where that i_d and the demand together leave the current
    circle, the demand is lowered to the point where the voltage ellipse
    meets the circle (:func:`fw_feedforward`, by bisection in i_q).  It
    uses the controller's nominal Rs, Ld, Lq and psi_f: with ``plant=fe`` the
    controller does not know the flux map (as a drive's controller does not),
    so its i_d* is the dq model's, and the voltage the map's motor needs
    differs by what the map and the constants disagree.
``voltage_loop``
    a PI on e_u = k u_max - |u*| whose output, clipped
    to [-iq_max, 0], is i_d* (:func:`fw_voltage_loop`): it drives i_d*
    negative while the command is above k u_max and never positive.  Its
    integrator is clamped at both bounds (conditional integration,
    whatever ``anti_windup`` says for the other PIs): at 0 that holds it at
    exactly 0 below base speed.  |u*| is the current loops' command of the
    previous current sample without its proportional part (the integrators
    plus the decoupling, :func:`spmsm.sim.kernel._current_loop`): equal to
    the command in steady state, but free of the transient voltage a
    current step asks of the proportional part at any speed (41 V/A x 20 A
    = 820 V at the paper's start), which would otherwise weaken the field
    below base speed at every load step.  While the voltage limit acts,
    the current PIs' anti-windup holds their integrators, so that signal
    would stop growing just when the field must weaken (the load step above
    base speed).  A saturation that starts while |u_ss| is within the
    margin of the target, |u_ss| >= k u_max - (1 - k) u_max (281 V for the
    paper's motor), is taken as the flux's: until the limit lets go the
    loop reads max(|u_ss|, u_max), so i_d* keeps falling (without holding
    it to the end, the falling decoupling voltage omega_e Ld i_d would pull
    |u_ss| below the threshold and leave the drive saturated, stuck there).  One far below it is a
    current step's transient, which the current loop finishes with the
    headroom it has (below base speed: |u_ss| = 110-160 V at 1500 r/min),
    and does not weaken the field.  Gains (:func:`voltage_loop_gains`): the
    plant from i_d* to |u| is the current loop, omega_ci/(s + omega_ci)
    with omega_ci = Kpi/Ls = 0.5/Tsi (the matched PI of Eq. 13), times
    d|u|/di_d ~ omega_e Ld; the PI's zero Ki/Kp is put on omega_ci, so the
    loop is the integrator omega_e Ld Ki / s, and Ki sets its crossover to
    ``fw_bandwidth`` at the maximum speed, where omega_e Ld is largest
    (below it the loop is slower, in proportion to speed).  Measuring the
    model-free |u*| makes it robust to a wrong Ld or psi_f, at the price
    of its bandwidth.

Both run at every current sample (Tsi), from the speed loop's latest
measured speed and i_q* demand; the speed loop's clip uses the circle of
the latest i_d*.  With ``field_weakening=none`` i_d* is 0.0 and the clip is
iq_max, as before, bit for bit.
"""

from __future__ import annotations

import math

from spmsm.model.envelope import MTPV_SPEED_SPAN, id_at_voltage_limit
from spmsm.model.frames import u_max
from spmsm.model.jit import compiled
from spmsm.model.options import AntiWindup, Integrator
from spmsm.control.pi import anti_windup, pi_step

FW_BISECTIONS = 52
"""Bisection steps of :func:`fw_feedforward` on the current circle: halves
the i_q interval (at most iq_max) to the last bit of a double."""

_id_at_voltage_limit = compiled(inline=True)(id_at_voltage_limit)
"""The envelope module's steady-state i_d, compiled to inline into the kernel."""


@compiled(inline=True)
def fw_feedforward(iq_dem, w_e, Rs, Ld, Lq, psi, u_target, iq_max):
    """The feedforward field weakening (module text) at one current sample:
    i_d* (A) for the demanded ``iq_dem`` (A) at electrical speed ``w_e``
    (rad/s) so that the steady state of Eq. 5-6 has |u| = ``u_target`` (V),
    0.0 exactly while i_d = 0 fits; and the i_q* limit (A) the current
    circle leaves, sqrt(iq_max^2 - i_d*^2) (``iq_max`` itself at i_d* = 0).

    Where the demand and its i_d leave the circle, the limit is the i_q of
    the point where the voltage ellipse meets the circle, found by
    bisection on [0, |iq_dem|] (the i_d the ellipse asks for grows with
    |i_q|); beyond the drive (even i_q = 0 needs |i_d| > iq_max) i_d* =
    -iq_max and the limit 0.  Returns ``(id_ref A, iq_lim A)``."""
    i_d, ok_d = _id_at_voltage_limit(Rs, Ld, Lq, psi, w_e, iq_dem, u_target)
    if i_d == 0.0:
        return 0.0, iq_max
    i_d = max(i_d, -iq_max)
    if i_d * i_d + iq_dem * iq_dem <= iq_max * iq_max:
        return i_d, math.sqrt(iq_max * iq_max - i_d * i_d)
    sign = 1.0 if iq_dem >= 0.0 else -1.0
    i0, ok_0 = _id_at_voltage_limit(Rs, Ld, Lq, psi, w_e, 0.0, u_target)
    if i0 <= -iq_max:                             # even i_q = 0 is beyond the circle
        return -iq_max, 0.0
    lo, hi = 0.0, abs(iq_dem)                     # inside the circle at lo, outside at hi
    for j in range(FW_BISECTIONS):
        mid = 0.5 * (lo + hi)
        i_m, ok_m = _id_at_voltage_limit(Rs, Ld, Lq, psi, w_e, sign * mid, u_target)
        if i_m * i_m + mid * mid <= iq_max * iq_max:
            lo = mid
        else:
            hi = mid
    i_d, ok_d = _id_at_voltage_limit(Rs, Ld, Lq, psi, w_e, sign * lo, u_target)
    i_d = max(i_d, -iq_max)
    return i_d, math.sqrt(max(iq_max * iq_max - i_d * i_d, 0.0))


@compiled(inline=True)
def fw_voltage_loop(u_cmd, u_target, integ, Kp, KiT, iq_max):
    """One sample of the voltage loop (module text): the PI (forward Euler,
    ``KiT`` = Ki Tsi in A/V, ``Kp`` in A/V) on e_u = ``u_target`` - ``u_cmd``
    (V; ``u_cmd`` the steady-state |u*| of the previous current sample), output
    clipped to [-iq_max, 0] A, integrator clamped at the bounds.  Returns
    ``(id_ref A, integrator A, iq_lim A)``, iq_lim = sqrt(iq_max^2 - i_d*^2)
    (``iq_max`` itself at i_d* = 0)."""
    e_u = u_target - u_cmd
    u_unl, I_next = pi_step(e_u, 0.0, integ, Kp, KiT, Integrator.forward)
    id_ref = min(max(u_unl, -iq_max), 0.0)
    limited = id_ref != u_unl
    integ = anti_windup(e_u, integ, I_next, u_unl, id_ref, limited, AntiWindup.clamp)
    if id_ref == 0.0:
        return 0.0, integ, iq_max
    return id_ref, integ, math.sqrt(max(iq_max * iq_max - id_ref * id_ref, 0.0))


def design_speed(params) -> float:
    """The electrical speed (rad/s) the voltage loop is designed at: the
    motor's maximum speed with the controller's nominal constants, where
    (-iq_max, 0) reaches u_max (Rs kept; :mod:`spmsm.model.envelope`),
    sqrt(u_max^2 - (Rs iq_max)^2) / (psi_f - Ld iq_max); where psi_f <=
    Ld iq_max (no finite maximum speed) :data:`MTPV_SPEED_SPAN` times the
    i_d = 0 base speed psi_f-limited, u_max / psi_f."""
    m = params.motor
    u, I = float(u_max(m.Vdc)), float(m.iq_max)
    if m.psi_f > m.Ld * I:
        return math.sqrt(max(u * u - (m.Rs * I) ** 2, 0.0)) / (m.psi_f - m.Ld * I)
    return MTPV_SPEED_SPAN * u / m.psi_f


def voltage_loop_gains(params) -> tuple[float, float]:
    """The voltage loop's PI gains ``(Kp A/V, Ki A/(V s))`` (module text):
    Ki = fw_bandwidth / (omega_e,max Ld) at the :func:`design_speed`, and
    Kp = Ki / omega_ci with the matched current loop's omega_ci = 0.5/Tsi
    (Eq. 13), the zero that cancels the current loop's pole."""
    w_e = design_speed(params)
    Ki = params.reading.fw_bandwidth / (w_e * params.motor.Ld)
    w_ci = 0.5 / params.timing.Tsi
    return Ki / w_ci, Ki


__all__ = ["fw_feedforward", "fw_voltage_loop", "design_speed", "voltage_loop_gains"]
