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
(:class:`spmsm.base.options.FieldWeakening`), both aiming |u| at
k u_max, k = ``fw_margin`` (0.95: the rest is what the current PIs need to
move the current without reaching the limit):

``feedforward``
    i_d* solves the steady state at the measured speed for the demanded
    i_q* (:func:`spmsm.model.steady_state.id_at_voltage_limit`, inlined: the
    quadratic in i_d of |u|^2 = (k u_max)^2, with Rs), 0 exactly while
    i_d = 0 fits; where that i_d and the demand together leave the current
    circle, the demand is lowered to the point where the voltage ellipse
    meets the circle (:func:`fw_feedforward`, by bisection in i_q).  It
    uses the controller's nominal Rs, Ld, Lq and psi_f on the dq plant.  With
    ``plant=fe`` the flux maps replace the constants: the controller holds a
    table of i_d* over speed and i_q* made from the map's position-mean flux
    linkages (with its nominal Rs), as a drive's field-weakening look-up
    table is made from FE or measured maps (:func:`feedforward_table`, read
    by :func:`fw_feedforward_table`: bilinear in speed and i_q); so the
    feedforward aims at the map motor's voltage, not the dq model's.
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

import numpy as np

from spmsm.model.envelope_points import MTPV_SPEED_SPAN
from spmsm.model.steady_state import id_at_voltage_limit
from spmsm.base.frames import u_max
from spmsm.base.jit import compiled
from spmsm.base.options import AntiWindup, Integrator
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


FW_TABLE_SPEEDS = 241
"""Speeds of :func:`feedforward_table`, from 0 to its top speed."""
FW_TABLE_CURRENTS = 161
"""i_q values of :func:`feedforward_table`, from -iq_max to iq_max (0.25 A
apart for the paper's motor)."""
FW_TABLE_TOP = 1.25
"""The table's top speed over :func:`design_speed` (the dq constants'
maximum speed, above the map motor's for the paper's motor); above it the
table's last row holds."""


def voltage_limit_id(flux, Rs: float, u_target: float, I_max: float, w_e: np.ndarray,
              i_q: np.ndarray) -> np.ndarray:
    """The i_d (A) in [-I_max, 0] whose steady state has |u| = ``u_target``
    (V) at each (``w_e`` rad/s, ``i_q`` A) (broadcast arrays), for the
    flux linkages ``flux`` ((i_d, i_q) -> (psi_d, psi_q, T),
    :data:`spmsm.model.steady_state.FluxFunction`) and ``Rs`` ohm: 0 where i_d = 0
    fits, -I_max where even that is above the target; else bisection (|u|
    falls as i_d goes negative while psi_d > 0), the feasible end."""
    def u(i_d):
        psi_d, psi_q, _ = flux(i_d, i_q + 0.0 * i_d)
        return np.hypot(Rs * i_d - w_e * psi_q, Rs * i_q + w_e * psi_d)   # Eq. 5-6, d/dt = 0
    shape = np.broadcast(w_e, i_q).shape
    lo, hi = np.full(shape, -float(I_max)), np.zeros(shape)   # lo: below target, hi: above
    for _ in range(FW_BISECTIONS):
        mid = 0.5 * (lo + hi)
        above = u(mid) > u_target
        hi, lo = np.where(above, mid, hi), np.where(above, lo, mid)
    out = np.where(u(np.zeros(shape)) <= u_target, 0.0, lo)
    return np.where(u(np.full(shape, -float(I_max))) > u_target, -float(I_max), out)


def feedforward_table(fmap, Rs_ohm: float, u_target_V: float, I_max_A: float,
                      w_top: float, n_w: int = FW_TABLE_SPEEDS,
                      n_q: int = FW_TABLE_CURRENTS) -> np.ndarray:
    """The feedforward's table for a flux map ``fmap``
    (:class:`spmsm.model.flux_map.FluxMap`), shape (``n_w``, ``n_q`` + 2):
    row k is the electrical speed w_top k/(n_w - 1) rad/s; columns 0 to
    n_q - 1 the i_d* (A) of i_q* = -I_max + 2 I_max j/(n_q - 1)
    (:func:`voltage_limit_id` on the map's position-mean psi_d, psi_q,
    :func:`spmsm.model.steady_state.map_flux`, with the controller's ``Rs_ohm``
    and |u| = ``u_target_V``); column n_q (n_q + 1) the largest positive
    (negative, as a magnitude) i_q on the current circle with its i_d, by
    bisection in |i_q| (0 where even i_q = 0 needs |i_d| > I_max)."""
    from spmsm.model.steady_state import map_flux
    flux = map_flux(fmap)
    I = float(I_max_A)
    w = np.linspace(0.0, float(w_top), n_w)[:, None]
    iq = np.linspace(-I, I, n_q)[None, :]
    table = np.empty((n_w, n_q + 2))
    table[:, :n_q] = voltage_limit_id(flux, Rs_ohm, u_target_V, I, w, iq)
    for col, sign in ((n_q, 1.0), (n_q + 1, -1.0)):
        lo, hi = np.zeros((n_w, 1)), np.full((n_w, 1), I)      # lo inside the circle
        for _ in range(FW_BISECTIONS):
            mid = 0.5 * (lo + hi)
            i_d = voltage_limit_id(flux, Rs_ohm, u_target_V, I, w, sign * mid)
            inside = i_d * i_d + mid * mid <= I * I
            lo, hi = np.where(inside, mid, lo), np.where(inside, hi, mid)
        beyond = voltage_limit_id(flux, Rs_ohm, u_target_V, I, w, np.zeros((n_w, 1))) <= -I
        table[:, col] = np.where(beyond, 0.0, lo)[:, 0]
    return table


@compiled(inline=True)
def _table_read(table, w_e, i_q, w_top, iq_max, col):
    """Bilinear read of :func:`feedforward_table`: column ``col`` (-1: the
    i_d* of ``i_q``; else that column, linear in speed only) at ``w_e``
    rad/s (clipped to [0, w_top]) and ``i_q`` A (clipped to +-iq_max)."""
    n_w = table.shape[0]
    n_q = table.shape[1] - 2
    x = min(max(w_e, 0.0), w_top) / w_top * (n_w - 1)
    k = min(int(x), n_w - 2)
    a = x - k
    if col >= 0:
        return (1.0 - a) * table[k, col] + a * table[k + 1, col]
    y = (min(max(i_q, -iq_max), iq_max) + iq_max) / (2.0 * iq_max) * (n_q - 1)
    j = min(int(y), n_q - 2)
    b = y - j
    return ((1.0 - a) * (1.0 - b) * table[k, j] + a * (1.0 - b) * table[k + 1, j]
            + (1.0 - a) * b * table[k, j + 1] + a * b * table[k + 1, j + 1])


@compiled(inline=True)
def fw_feedforward_table(iq_dem, w_e, table, w_top, iq_max):
    """The feedforward of a flux map (module text) at one current sample:
    :func:`fw_feedforward`'s rule with i_d* read from ``table``
    (:func:`feedforward_table`, top speed ``w_top`` rad/s): 0.0 exactly
    where the table's four neighbours are 0; where the demand and its i_d
    leave the circle, the point of the circle at the table's i_q limit of
    that sign (read linearly in speed).  Returns
    ``(id_ref A, iq_lim A)``."""
    i_d = _table_read(table, w_e, iq_dem, w_top, iq_max, -1)
    if i_d == 0.0:
        return 0.0, iq_max
    i_d = max(i_d, -iq_max)
    if i_d * i_d + iq_dem * iq_dem <= iq_max * iq_max:
        return i_d, math.sqrt(iq_max * iq_max - i_d * i_d)
    n_q = table.shape[1] - 2
    sign = 1.0 if iq_dem >= 0.0 else -1.0
    lim = _table_read(table, w_e, 0.0, w_top, iq_max, n_q if sign > 0.0 else n_q + 1)
    lim = min(max(lim, 0.0), iq_max)
    return -math.sqrt(iq_max * iq_max - lim * lim), lim     # on the circle


def map_unloaded_id(params, fmap, n_ref_rpm: float) -> float:
    """The i_d (A) field weakening holds on the flux-map plant ``fmap`` at
    ``n_ref_rpm`` without load: :func:`voltage_limit_id` of the map's
    position-mean flux linkages at fw_margin u_max for the friction's i_q
    (B omega_m / K_t, K_t = 1.5 p psi_f), with the plant's Rs; 0 where i_d =
    0 fits.  The operating point of the forced-ripple bound
    (:func:`spmsm.control.forced_ripple.forced_speed_ripple`) of a
    field-weakening run."""
    from spmsm.model.steady_state import map_flux, steady_motor
    mot = steady_motor(params)
    w_m = float(n_ref_rpm) * math.pi / 30.0
    i_q = params.motor.B * w_m / (1.5 * mot.p * mot.psi_f_Wb)
    return float(voltage_limit_id(map_flux(fmap), mot.Rs_ohm,
                                  params.reading.fw_margin * mot.u_max_V, mot.I_max_A,
                                  np.array([mot.p * w_m]), np.array([i_q]))[0])


def table_top_speed(params) -> float:
    """The top electrical speed (rad/s) of the feedforward's table:
    :data:`FW_TABLE_TOP` times :func:`design_speed`."""
    return FW_TABLE_TOP * design_speed(params)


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


__all__ = ["fw_feedforward", "fw_voltage_loop", "design_speed", "voltage_loop_gains",
           "feedforward_table", "fw_feedforward_table", "table_top_speed", "voltage_limit_id",
           "map_unloaded_id"]
