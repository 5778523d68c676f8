"""The steady-state operating envelope: the largest torque the drive's
voltage and current limits allow at each speed, in closed form for an
SPMSM (:func:`closed_form_envelope`) or numerically
(:mod:`spmsm.model.envelope_numerical`), from the steady state of Eq. 5-6
and the limits of :mod:`spmsm.model.steady_state`.

Closed form (SPMSM, Ld = Lq = L)
--------------------------------
With Z^2 = Rs^2 + (omega_e L)^2, |u|^2 = u_max^2 is the circle

    (i_d + omega_e^2 L psi_f / Z^2)^2 + (i_q + omega_e Rs psi_f / Z^2)^2 = (u_max / Z)^2,

the current limit the circle i_d^2 + i_q^2 = I_max^2, and T = K_t i_q
(Eq. 11 exact for Ld = Lq), so the largest torque is the largest i_q in the
lens of the two discs:

* **constant torque**, omega_e <= omega_b: (0, I_max) inside the voltage
  circle.  For a fixed current the voltage is a quadratic in omega_e,

      omega_e^2 (psi_d^2 + psi_q^2) + 2 omega_e Rs (psi_d i_q - psi_q i_d) + Rs^2 |i|^2 = u_max^2,

  whose positive root (:func:`voltage_limit_speed`) at (0, I_max) is the
  base speed, and at (0, T_N/K_t) the i_d = 0 limit at rated torque;
* **field weakening**: the upper intersection of the two circles.  Their
  difference is the line omega_e L i_d + Rs i_q = k, k = (u_max^2 -
  omega_e^2 psi_f^2 - Z^2 I_max^2) / (2 omega_e psi_f), so with s =
  sqrt(Z^2 I_max^2 - k^2)

      i_d = (k omega_e L - Rs s) / Z^2,     i_q = (k Rs + omega_e L s) / Z^2;

* **MTPV**: the top of the voltage circle, when it lies inside the current
  circle (only possible when the characteristic current psi_f/L is below
  I_max);
* **maximum speed**: without MTPV, where the intersection reaches i_q = 0,
  i = (-I_max, 0):  omega_e,max = sqrt(u_max^2 - (Rs I_max)^2) / (psi_f - L I_max).

The textbook form neglects Rs: (L i_q)^2 + psi_f^2 = (u_max/omega_e)^2 at
i_d = 0, omega_e,max = u_max / (psi_f - L I_max); it is the same closed form
with Rs = 0 (``neglect_Rs=True``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from spmsm.model.envelope_numerical import numerical_envelope
from spmsm.model.envelope_points import (BINDING, COLUMNS, METHODS, MTPV_SPEED_SPAN, N_SPEEDS,
                                         REGIONS, Envelope, EnvelopePoint, envelope_point,
                                         speed_grid)
from spmsm.model.flux_map import FluxMap
from spmsm.model.flux_map_files import read_flux_map
from spmsm.base.frames import rad_s_to_rpm, rpm_to_rad_s
from spmsm.model.rated import rated_torque
from spmsm.model.steady_state import (SteadyMotor, check_limits, dq_flux,
                                      field_weakening_currents, id0_limit_speed,
                                      id_at_voltage_limit, map_flux, position_mean,
                                      steady_motor, steady_u, voltage_circle,
                                      voltage_limit_speed)
from spmsm.base.values import ParameterError


def closed_form_envelope(params=None, speeds_rpm: Sequence[float] | None = None,
                         neglect_Rs: bool = False, motor: SteadyMotor | None = None,
                         T_rated_Nm: float | None = None) -> Envelope:
    """The SPMSM envelope in closed form (module text) for the plant's
    constants of ``params`` (or ``motor``, then with ``T_rated_Nm``), at
    ``speeds_rpm`` (default: :func:`~spmsm.model.envelope_points.speed_grid`).  ``neglect_Rs``: the
    textbook form.  Needs Ld = Lq (a one-line :class:`ParameterError`
    otherwise: use :func:`numerical_envelope`)."""
    mot = steady_motor(params) if motor is None else motor
    T_N = rated_torque(params.motor) if T_rated_Nm is None else T_rated_Nm
    check_limits(mot)
    if mot.Ld_H != mot.Lq_H:
        raise ParameterError(f"envelope: the closed form needs Ld = Lq (got Ld = {mot.Ld_H:g} H, "
                             f"Lq = {mot.Lq_H:g} H); use the numerical envelope")
    Rs = 0.0 if neglect_Rs else mot.Rs_ohm
    L, psi, I, u, p = mot.Ld_H, mot.psi_f_Wb, mot.I_max_A, mot.u_max_V, mot.p
    Kt = 1.5 * p * psi                                       # Eq. 11 (exact for Ld = Lq)
    w_b = id0_limit_speed(mot, I, neglect_Rs)
    iq_N = T_N / Kt
    w_bN = id0_limit_speed(mot, iq_N, neglect_Rs) if iq_N <= I else math.nan
    # maximum speed: (-I_max, 0) on the voltage circle; with MTPV (psi_f < L I_max)
    # the top of the voltage circle reaches i_q = 0 only if Rs psi_f > u L
    if psi > L * I:
        w_max = math.sqrt(u * u - (Rs * I) ** 2) / (psi - L * I)
    elif Rs * psi > u * L:
        w_max = u * Rs / math.sqrt((psi * Rs) ** 2 - (u * L) ** 2)
    else:
        w_max = math.inf

    def at(w_e: float) -> tuple[float, float, str]:
        if w_e <= w_b:
            return 0.0, I, "constant_torque"
        c_d, c_q, r = voltage_circle(mot, w_e, neglect_Rs)
        if math.hypot(c_d, c_q + r) <= I:
            return c_d, max(c_q + r, 0.0), "mtpv"
        i_d, i_q = field_weakening_currents(mot, w_e, I, neglect_Rs)
        return i_d, max(i_q, 0.0), "field_weakening"

    # rated torque with field weakening: (-sqrt(I^2 - iq_N^2), iq_N) on the voltage limit
    if iq_N <= I:
        id_N = -math.sqrt(I * I - iq_N * iq_N)
        w_rN = voltage_limit_speed(Rs, L * id_N + psi, L * iq_N, psi * iq_N, I, u)
        if at(w_rN)[2] == "mtpv":      # there MTPV gives more: T_N is reached further on
            from scipy.optimize import brentq
            f = lambda w: Kt * at(w)[1] - T_N
            w_hi = 2.0 * w_rN
            while f(w_hi) > 0 and w_hi < w_max:
                w_hi *= 2.0
            w_rN = brentq(f, w_rN, min(w_hi, w_max), xtol=1e-12, rtol=1e-15)
    else:
        w_rN = math.nan
    rpm = lambda w: rad_s_to_rpm(w / p)
    n_b, n_max = rpm(w_b), rpm(w_max)
    points = []
    for n in speed_grid(speeds_rpm, n_b, n_max):
        w_e = p * rpm_to_rad_s(n)
        i_d, i_q, region = at(w_e)
        if n >= n_max and psi > L * I:     # the last point, exactly: (-I_max, 0)
            i_d, i_q, region = -I, 0.0, "field_weakening"
        u_V = float(steady_u(mot, i_d, i_q, w_e, Rs))
        points.append(envelope_point(n, Kt * i_q, i_d, i_q, u_V, region))
    return Envelope(tuple(points), n_b, rpm(w_bN), rpm(w_rN), n_max, T_N, u, I,
                    "dq", "textbook" if neglect_Rs else "closed_form")



def envelope(params, flux_map: FluxMap | None = None, speeds_rpm: Sequence[float] | None = None,
             method: str | None = None) -> Envelope:
    """The operating envelope of ``params``' plant (module text).

    ``flux_map``: a :class:`~spmsm.model.flux_map.FluxMap` to use (then
    numerical); without it, with ``plant=fe`` and ``fe_maps`` set, the map
    of that folder; else the dq constants.  ``method``: :data:`METHODS`;
    default ``closed_form`` for dq constants with Ld = Lq, ``numerical``
    otherwise.  ``speeds_rpm``: the speeds (r/min, within the maximum
    speed); default :data:`N_SPEEDS` from 0 to the maximum speed, with the
    base speed."""
    if flux_map is None and params.plant.fe:
        if params.plant.fe_maps is None:
            raise ParameterError("plant=fe needs fe_maps=FOLDER or a flux map here; "
                                 "spmsm.envelope and the command line solve the FE model's "
                                 "maps themselves when it is unset")
        flux_map = read_flux_map(params.plant.fe_maps, params.motor.iq_max)
    if method is None:
        method = ("closed_form" if flux_map is None and params.motor.Ld == params.motor.Lq
                  else "numerical")
    if method not in METHODS:
        raise ParameterError(f"envelope: method must be one of {', '.join(METHODS)} "
                             f"(got {method!r})")
    if method == "numerical":
        return numerical_envelope(params, flux_map, speeds_rpm)
    if flux_map is not None:
        raise ParameterError(f"envelope: the {method} form is for the dq constants, "
                             f"not a flux map")
    return closed_form_envelope(params, speeds_rpm, neglect_Rs=method == "textbook")


@dataclass(frozen=True)
class LoadLimit:
    """The highest steady speed at which the envelope holds a load torque.

    ``T_load_Nm``: the load; ``n_rpm``: the speed where the envelope's
    torque equals T_load + B omega_m (Eq. 8 in steady state), 0 when even
    standstill needs more than the current limit gives; ``T_Nm``: the
    electromagnetic torque there; ``region``: the envelope's region there
    (its :attr:`binding` names the limiting constraints); ``n_max_rpm``:
    the envelope's maximum speed."""

    T_load_Nm: float
    n_rpm: float
    T_Nm: float
    region: str
    n_max_rpm: float

    @property
    def binding(self) -> tuple[str, ...]:
        """The limits that stop the speed: ``current``, ``voltage`` or both."""
        return BINDING[self.region]


def load_limit(params, T_load_Nm: float, flux_map: FluxMap | None = None,
               method: str | None = None) -> LoadLimit:
    """The :class:`LoadLimit` of ``params``' envelope (:func:`envelope`'s
    ``flux_map`` and ``method``) under the load ``T_load_Nm`` (N m) and the
    friction B omega_m of Eq. 8: the root in speed of
    T_max(n) - T_load - B omega_m (Brent)."""
    if not (math.isfinite(T_load_Nm) and T_load_Nm >= 0):
        raise ParameterError(f"envelope: the load torque must be a finite number >= 0 N m "
                             f"(got {T_load_Nm!r})")
    B = params.motor.B
    env = envelope(params, flux_map, [0.0], method)
    margin = lambda pt: pt.T_max_Nm - T_load_Nm - B * rpm_to_rad_s(pt.n_rpm)
    at = lambda n: envelope(params, flux_map, [n], method).points[0]
    p0 = env.points[0]
    if margin(p0) < 0:
        return LoadLimit(float(T_load_Nm), 0.0, p0.T_max_Nm, p0.region, env.n_max_rpm)
    top = env.n_max_rpm if math.isfinite(env.n_max_rpm) else MTPV_SPEED_SPAN * env.n_base_rpm
    while not math.isfinite(env.n_max_rpm) and margin(at(top)) > 0:
        top *= 2.0
    from scipy.optimize import brentq
    n = brentq(lambda n: margin(at(n)), 0.0, top, xtol=1e-9, rtol=1e-13)
    pt = at(n)
    return LoadLimit(float(T_load_Nm), float(n), pt.T_max_Nm, pt.region, env.n_max_rpm)


def torque_error(reference: Envelope, other: Envelope) -> float:
    """The largest |T_other - T_reference| over the common speeds, as a
    fraction of the reference's largest torque (the two must share their
    speeds)."""
    a, b = reference.column("n_rpm"), other.column("n_rpm")
    if a.shape != b.shape or not np.allclose(a, b, rtol=1e-12, atol=1e-9):
        raise ParameterError("envelope: the two envelopes are not on the same speeds")
    Ta, Tb = reference.column("T_max_Nm"), other.column("T_max_Nm")
    return float(np.max(np.abs(Tb - Ta)) / np.max(Ta))


__all__ = ["REGIONS", "BINDING", "COLUMNS", "METHODS", "N_SPEEDS", "MTPV_SPEED_SPAN",
           "SteadyMotor", "steady_motor", "EnvelopePoint", "Envelope", "voltage_limit_speed",
           "id0_limit_speed", "voltage_circle", "field_weakening_currents",
           "id_at_voltage_limit", "closed_form_envelope", "dq_flux", "position_mean",
           "map_flux", "numerical_envelope", "envelope", "LoadLimit", "load_limit",
           "torque_error"]
