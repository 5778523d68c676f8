"""Discrete PI controllers with limits and anti-windup (Section 3.2, 4).

The cascaded i_d = 0 vector control is two current PI loops with dq
decoupling, sampled every Tsi, under a speed PI sampled every Tsw.  How each
discrete PI integrates and how it stops winding up under a limit the paper
does not say; the variants here are the ones a Simulink "Discrete PID
Controller" block offers.  The functions are compiled (numba) because the
kernel calls them every sample; they are ordinary functions from Python too.

Integrator forms (``form``, a code of :class:`~spmsm.base.options.Integrator`),
with T the sampling period and e the error:

* ``forward`` Euler   u[k] = Kp e[k] + I[k],  I[k+1] = I[k] + Ki T e[k]
* ``backward`` Euler  I[k] = I[k-1] + Ki T e[k],  u[k] = Kp e[k] + I[k]
* ``trapezoidal``     I[k] = I[k-1] + Ki T (e[k] + e[k-1])/2,  u[k] = Kp e[k] + I[k]

Anti-windup (``aw``, a code of :class:`~spmsm.base.options.AntiWindup`):
``clamp`` (conditional integration), ``backcalc`` (the integrator tracks the
realised, limited output), ``none``.

Voltage limit (:func:`limit_voltage`, a code of
:class:`~spmsm.base.options.VoltageLimit`): the linear-region SVPWM bound
|u| <= Vdc/sqrt(3), by shrinking the vector or d-axis first.
"""

from __future__ import annotations

import math

from spmsm.base.jit import compiled
from spmsm.base.options import AntiWindup, Integrator, VoltageLimit


@compiled(inline=True)
def pi_step(e, e_prev, integ, Kp, KiT, form):
    """One sample of a discrete PI.

    ``integ`` is the integrator state before this sample, ``KiT`` = Ki * T.
    Returns ``(u_unlimited, integ_next)``: the output before any limit and the
    integrator state after this sample if no limit acts.
    """
    if form == Integrator.forward:
        return Kp * e + integ, integ + KiT * e
    if form == Integrator.backward:
        nxt = integ + KiT * e
        return Kp * e + nxt, nxt
    nxt = integ + KiT * 0.5 * (e + e_prev)
    return Kp * e + nxt, nxt


@compiled(inline=True)
def anti_windup(e, integ, integ_next, u_unlimited, u_realised, limited, aw):
    """Integrator state after a sample whose output may have been limited.

    ``limited`` says whether the limit acted; ``u_realised`` is the output
    after the limit.  Clamping keeps ``integ`` when the error pushes further
    into the limit; back-calculation removes the excess from the integrator,
    so that ``Kp e + I`` equals the realised output.
    """
    if not limited:
        return integ_next
    excess = u_unlimited - u_realised
    if aw == AntiWindup.clamp:
        if e * excess > 0.0:
            return integ
        return integ_next
    if aw == AntiWindup.backcalc:
        return integ_next - excess
    return integ_next


@compiled(inline=True)
def limit_voltage(u_d, u_q, u_max, mode):
    """The inverter's voltage limit |u| <= u_max (linear-region SVPWM,
    u_max = Vdc/sqrt(3)), applied to a dq voltage command in V.

    ``mode`` ``vector`` shrinks the vector along its own direction;
    ``d_priority`` keeps u_d (clipped to +-u_max) and gives u_q what is
    left.  Returns ``(u_d, u_q, limited)``; ``limited`` says whether the
    command exceeded u_max (the commands come back unchanged if not).
    """
    mag = math.sqrt(u_d * u_d + u_q * u_q)
    if not mag > u_max:
        return u_d, u_q, False
    if mode == VoltageLimit.vector:
        scale = u_max / mag
        return u_d * scale, u_q * scale, True
    ud_lim = min(max(u_d, -u_max), u_max)
    uq_max = math.sqrt(u_max * u_max - ud_lim * ud_lim)
    return ud_lim, min(max(u_q, -uq_max), uq_max), True
