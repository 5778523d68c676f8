"""The steady-state operating envelope: the largest torque the drive's
voltage and current limits allow at each speed.

Steady state of Eq. 5-6 (d/dt = 0), electrical speed omega_e = p omega_m:

    u_d = Rs i_d - omega_e psi_q,     u_q = Rs i_q + omega_e psi_d          (Eq. 5-6)

with psi_d = Ld i_d + psi_f, psi_q = Lq i_q for the dq constants, or the
position-mean psi_d(i_d, i_q), psi_q(i_d, i_q) of a flux map
(:mod:`spmsm.model.flux_map`), and the torque of Eq. 7 (the map's own mean
torque for a map).  The limits are the kernel's:

* voltage |u| <= u_max = Vdc/sqrt(3), the linear-region SVPWM limit
  (:func:`spmsm.model.frames.u_max`, the radius the kernel's current loop
  limits |u*| to);
* current |i| <= I_max = ``iq_max``, the speed loop's clip of i_q* (with
  i_d* = 0 today the same as a current circle; with field weakening the
  kernel clips i_q* to sqrt(iq_max^2 - i_d*^2)).

Rs stays in: at I_max the drop Rs I_max (57 V for the paper's motor) is
18 % of u_max (312 V).  The motor is the plant's: Rs at ``T_winding_C`` and,
on the dq plant, psi_f at ``T_magnet_C`` (as the kernel's input row).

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

Numerical envelope
------------------
The same steady-state equations, the torque maximised at each speed over
(i_d, i_q) under both limits (SLSQP from the best point of a polar grid
over the current disc), for the dq constants (Ld != Lq allowed) or a flux
map.  The base speed is the voltage-limit speed of the maximum-torque point
at standstill (below it that point is the answer: |u| of a fixed motoring
point grows with speed), the maximum speed the speed at which the largest
torque reaches zero (bisection, then Brent), the rated-torque speed likewise.

The torque is the electromagnetic torque (Eq. 7, or the map's); the shaft
gives B omega_m less (Eq. 8).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Sequence

import numpy as np

from spmsm.model.flux_map import FluxMap
from spmsm.model.flux_map_files import read_flux_map
from spmsm.model.frames import rad_s_to_rpm, rpm_to_rad_s, u_max
from spmsm.model.jit import compiled
from spmsm.model.rated import rated_torque
from spmsm.model.values import ParameterError

REGIONS = ("constant_torque", "field_weakening", "mtpv")
"""The regions of the envelope, by the limits that bind there."""
BINDING: dict[str, tuple[str, ...]] = {"constant_torque": ("current",),
                                       "field_weakening": ("current", "voltage"),
                                       "mtpv": ("voltage",)}
"""The limiting constraints of each region."""
COLUMNS = ("n_rpm", "T_max_Nm", "P_max_W", "id_A", "iq_A", "u_V", "region")
"""The columns of ``envelope.csv``, exactly and in this order."""
METHODS = ("closed_form", "textbook", "numerical")
"""``closed_form``: the SPMSM closed form with Rs; ``textbook``: the same
with Rs neglected; ``numerical``: constrained maximisation."""

N_SPEEDS = 41
"""Speeds of the default grid, 0 to the maximum speed (the base speed added)."""
MTPV_SPEED_SPAN = 3.0
"""Without a finite maximum speed (MTPV), the default grid ends at this
multiple of the base speed."""
BINDING_RTOL = 1e-6
"""A limit binds where the point is within this fraction of it."""
FEASIBLE_RTOL = 1e-9
"""A numerical point may exceed a limit by at most this fraction."""
GRID_RADII, GRID_ANGLES = 25, 73
"""The polar grid over the current disc (radii from 0 to I_max, current
angles 0 to 180 deg from +d) that seeds the numerical maximisation."""
FD_STEP_A = 1e-6
"""Central-difference step (A) of the numerical gradients (exact for the
dq constants' quadratics up to rounding; a subgradient on a map's cell edge)."""
SPEED_RTOL = 1e-12
"""Relative width to which the numerical maximum speed is bisected."""


# ---------------------------------------------------------------------------
# the motor and the limits
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class SteadyMotor:
    """What the steady state reads of a motor: pole pairs ``p``, ``Rs_ohm``,
    ``Ld_H``, ``Lq_H``, ``psi_f_Wb``, and the limits ``u_max_V`` (Vdc/sqrt(3))
    and ``I_max_A`` (``iq_max``)."""

    p: int
    Rs_ohm: float
    Ld_H: float
    Lq_H: float
    psi_f_Wb: float
    u_max_V: float
    I_max_A: float

    @property
    def I_char_A(self) -> float:
        """The characteristic current psi_f/Ld, A: field weakening reaches
        every speed (MTPV) only when it is below I_max (Rs neglected)."""
        return self.psi_f_Wb / self.Ld_H


def steady_motor(params) -> SteadyMotor:
    """The plant's :class:`SteadyMotor` of ``params``
    (:class:`spmsm.model.parameters.Parameters`): Table 1's values with Rs
    at ``T_winding_C`` and psi_f at ``T_magnet_C`` (as the kernel's input
    row, :func:`spmsm.sim.run.scenario_row`), u_max = Vdc/sqrt(3), I_max =
    ``iq_max``."""
    m, pl = params.motor, params.plant
    return SteadyMotor(p=int(m.p), Rs_ohm=m.Rs * pl.Rs_factor, Ld_H=m.Ld, Lq_H=m.Lq,
                       psi_f_Wb=m.psi_f * pl.Br_factor, u_max_V=float(u_max(m.Vdc)),
                       I_max_A=float(m.iq_max))


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class EnvelopePoint:
    """The maximum-torque point at one speed: ``n_rpm`` (r/min),
    ``T_max_Nm`` (electromagnetic torque, Eq. 7), ``P_max_W`` = T omega_m
    (W), the currents ``id_A``, ``iq_A``, the voltage ``u_V`` = |u_dq| (V)
    and the ``region`` (:data:`REGIONS`)."""

    n_rpm: float
    T_max_Nm: float
    P_max_W: float
    id_A: float
    iq_A: float
    u_V: float
    region: str

    @property
    def binding(self) -> tuple[str, ...]:
        """The limits that bind: ``current``, ``voltage`` or both."""
        return BINDING[self.region]


@dataclass(frozen=True)
class Envelope:
    """An operating envelope.

    ``points``: one :class:`EnvelopePoint` per speed, increasing;
    ``n_base_rpm``: the base (corner) speed at I_max, where constant torque
    ends; ``n_base_rated_rpm``: the speed at which the minimum-current
    (i_d = 0 for an SPMSM) rated-torque point reaches the voltage limit;
    ``n_rated_max_rpm``: the highest speed at which the envelope still
    gives rated torque (with field weakening); ``n_max_rpm``: the maximum
    speed (inf when MTPV carries the torque to every speed);
    ``T_rated_Nm``: rated torque (Eq. 1); ``u_max_V``, ``I_max_A``: the
    limits; ``plant``: ``dq`` or ``fe`` (a flux map); ``method``:
    :data:`METHODS`."""

    points: tuple[EnvelopePoint, ...]
    n_base_rpm: float
    n_base_rated_rpm: float
    n_rated_max_rpm: float
    n_max_rpm: float
    T_rated_Nm: float
    u_max_V: float
    I_max_A: float
    plant: str
    method: str

    def column(self, name: str) -> np.ndarray:
        """One of :data:`COLUMNS` over the speeds (``region`` as strings)."""
        if name not in COLUMNS:
            raise ParameterError(f"envelope: no column '{name}' (one of {', '.join(COLUMNS)})")
        return np.array([getattr(pt, name) for pt in self.points],
                        dtype=object if name == "region" else float)

    def columns(self) -> dict[str, np.ndarray]:
        """All :data:`COLUMNS`, in order (a ``pandas.DataFrame`` takes it)."""
        return {name: self.column(name) for name in COLUMNS}

    def summary(self) -> dict:
        """The speeds and limits as plain numbers (``envelope.json``)."""
        return {"plant": self.plant, "method": self.method, "u_max_V": self.u_max_V,
                "I_max_A": self.I_max_A, "T_rated_Nm": self.T_rated_Nm,
                "n_base_rpm": self.n_base_rpm, "n_base_rated_rpm": self.n_base_rated_rpm,
                "n_rated_max_rpm": self.n_rated_max_rpm, "n_max_rpm": self.n_max_rpm,
                "T_max_standstill_Nm": self.points[0].T_max_Nm,
                "binding": {r: list(b) for r, b in BINDING.items()}}


def _point(n_rpm: float, T: float, i_d: float, i_q: float, u: float, region: str
           ) -> EnvelopePoint:
    return EnvelopePoint(float(n_rpm), float(T), float(T * rpm_to_rad_s(n_rpm)), float(i_d),
                         float(i_q), float(u), region)


def _region(current_binds: bool, voltage_binds: bool) -> str:
    if voltage_binds:
        return "field_weakening" if current_binds else "mtpv"
    return "constant_torque"


def _speeds(n_rpm: Sequence[float] | None, n_base: float, n_max: float) -> np.ndarray:
    """The given speeds checked (finite, >= 0, <= n_max), sorted; or the
    default grid: :data:`N_SPEEDS` from 0 to n_max (or
    :data:`MTPV_SPEED_SPAN` n_base), with n_base added."""
    if n_rpm is None:
        top = n_max if math.isfinite(n_max) else MTPV_SPEED_SPAN * n_base
        return np.unique(np.append(np.linspace(0.0, top, N_SPEEDS), n_base))
    n = np.unique(np.asarray(n_rpm, dtype=float).ravel())
    if n.size == 0 or not np.all(np.isfinite(n)) or n[0] < 0:
        raise ParameterError("envelope: speeds must be finite numbers >= 0 r/min")
    if n[-1] > n_max * (1 + 1e-12):
        raise ParameterError(f"envelope: speed {n[-1]:g} r/min is beyond the maximum speed "
                             f"{n_max:.6g} r/min")
    return np.minimum(n, n_max)


def _check_limits(mot: SteadyMotor) -> None:
    for name in ("u_max_V", "I_max_A", "psi_f_Wb", "Ld_H", "Lq_H"):
        v = getattr(mot, name)
        if not (math.isfinite(v) and v > 0):
            raise ParameterError(f"envelope: {name} must be a finite number > 0 (got {v!r})")
    if mot.Rs_ohm * mot.I_max_A >= mot.u_max_V:
        raise ParameterError(f"envelope: Rs I_max = {mot.Rs_ohm * mot.I_max_A:.4g} V reaches "
                             f"the voltage limit u_max = {mot.u_max_V:.4g} V at standstill")


# ---------------------------------------------------------------------------
# closed form (Ld = Lq)
# ---------------------------------------------------------------------------


def voltage_limit_speed(Rs_ohm: float, psi_d_Wb: float, psi_q_Wb: float, T_over_15p: float,
                        I_A: float, u_max_V: float) -> float:
    """The electrical speed (rad/s) at which a fixed operating point reaches
    |u| = u_max: the positive root of Eq. 5-6 in steady state squared,
    omega^2 (psi_d^2 + psi_q^2) + 2 omega Rs (psi_d i_q - psi_q i_d) +
    Rs^2 |i|^2 - u_max^2 = 0, with ``T_over_15p`` = psi_d i_q - psi_q i_d
    (Wb A, Eq. 7's torque over 1.5 p) and ``I_A`` = |i|."""
    a = psi_d_Wb ** 2 + psi_q_Wb ** 2
    b = Rs_ohm * T_over_15p                      # half the linear coefficient
    c = (Rs_ohm * I_A) ** 2 - u_max_V ** 2
    return (-b + math.sqrt(b * b - a * c)) / a


def id0_limit_speed(mot: SteadyMotor, i_q_A: float, neglect_Rs: bool = False) -> float:
    """Electrical speed (rad/s) at which the i_d = 0 point with ``i_q_A``
    reaches the voltage limit: (Lq i_q)^2 + psi_f^2 = (u_max/omega_e)^2 with
    Rs neglected; with Rs the root of :func:`voltage_limit_speed`."""
    Rs = 0.0 if neglect_Rs else mot.Rs_ohm
    return voltage_limit_speed(Rs, mot.psi_f_Wb, mot.Lq_H * i_q_A, mot.psi_f_Wb * i_q_A,
                               abs(i_q_A), mot.u_max_V)


def voltage_circle(mot: SteadyMotor, w_e: float, neglect_Rs: bool = False
                   ) -> tuple[float, float, float]:
    """The voltage limit of an SPMSM (Ld = Lq = L) at electrical speed
    ``w_e`` (rad/s) as a circle in the current plane: centre (i_d, i_q) =
    -omega psi_f (omega L, Rs)/Z^2 and radius u_max/Z, A, with Z^2 = Rs^2 +
    (omega L)^2 (module text)."""
    Rs = 0.0 if neglect_Rs else mot.Rs_ohm
    L, psi = mot.Ld_H, mot.psi_f_Wb
    Z2 = Rs * Rs + (w_e * L) ** 2
    return -w_e * psi * w_e * L / Z2, -w_e * psi * Rs / Z2, mot.u_max_V / math.sqrt(Z2)


def field_weakening_currents(mot: SteadyMotor, w_e: float, I_A: float | None = None,
                             neglect_Rs: bool = False) -> tuple[float, float]:
    """The currents (i_d, i_q), A, of largest i_q on the current circle
    |i| = ``I_A`` (default I_max) at the voltage limit, at electrical speed
    ``w_e`` (rad/s), SPMSM (module text); NaN where the circles do not
    meet.  What a feedforward field weakening commands."""
    Rs = 0.0 if neglect_Rs else mot.Rs_ohm
    L, psi, u = mot.Ld_H, mot.psi_f_Wb, mot.u_max_V
    I = mot.I_max_A if I_A is None else I_A
    Z2 = Rs * Rs + (w_e * L) ** 2
    k = (u * u - (w_e * psi) ** 2 - Z2 * I * I) / (2.0 * w_e * psi)
    disc = Z2 * I * I - k * k
    if disc < 0:
        return math.nan, math.nan
    s = math.sqrt(disc)
    return (k * w_e * L - Rs * s) / Z2, (k * Rs + w_e * L * s) / Z2


def id_at_voltage_limit(Rs_ohm: float, Ld_H: float, Lq_H: float, psi_f_Wb: float,
                        w_e: float, i_q_A: float, u_V: float) -> tuple[float, bool]:
    """The d-axis current (A) that puts the steady state of Eq. 5-6 at
    |u| = ``u_V`` for a given ``i_q_A`` at electrical speed ``w_e`` (rad/s),
    dq constants (Ld != Lq allowed): 0 exactly while i_d = 0 stays within
    ``u_V``, else the larger (least negative) root of the quadratic in i_d

        (Rs^2 + (omega Ld)^2) i_d^2 + 2 (omega Ld (Rs i_q + omega psi_f)
        - Rs omega Lq i_q) i_d + |u(i_d = 0)|^2 - u_V^2 = 0.

    Returns ``(i_d, reached)``; where no i_d reaches ``u_V`` (``reached``
    False) the i_d of least |u|.  What a feedforward field weakening
    commands from i_q* and the measured speed (plain floats and ``math``
    only, so that a compiled kernel can inline a copy)."""
    a_ = w_e * Lq_H * i_q_A                      # -u_d at i_d = 0
    b_ = Rs_ohm * i_q_A + w_e * psi_f_Wb         # u_q at i_d = 0
    c = a_ * a_ + b_ * b_ - u_V * u_V
    if c <= 0.0:
        return 0.0, True
    A = Rs_ohm * Rs_ohm + (w_e * Ld_H) ** 2
    B = w_e * Ld_H * b_ - Rs_ohm * a_            # half the linear coefficient
    disc = B * B - A * c
    if disc < 0.0:
        return -B / A, False
    return (-B + math.sqrt(disc)) / A, True


def _steady_u(mot: SteadyMotor, i_d, i_q, w_e, Rs):
    """|u| (V) of Eq. 5-6 in steady state with the dq constants."""
    return np.hypot(Rs * i_d - w_e * mot.Lq_H * i_q,
                    Rs * i_q + w_e * (mot.Ld_H * i_d + mot.psi_f_Wb))


def closed_form_envelope(params=None, speeds_rpm: Sequence[float] | None = None,
                         neglect_Rs: bool = False, motor: SteadyMotor | None = None,
                         T_rated_Nm: float | None = None) -> Envelope:
    """The SPMSM envelope in closed form (module text) for the plant's
    constants of ``params`` (or ``motor``, then with ``T_rated_Nm``), at
    ``speeds_rpm`` (default: :func:`_speeds`).  ``neglect_Rs``: the
    textbook form.  Needs Ld = Lq (a one-line :class:`ParameterError`
    otherwise: use :func:`numerical_envelope`)."""
    mot = steady_motor(params) if motor is None else motor
    T_N = rated_torque(params.motor) if T_rated_Nm is None else T_rated_Nm
    _check_limits(mot)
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
    for n in _speeds(speeds_rpm, n_b, n_max):
        w_e = p * rpm_to_rad_s(n)
        i_d, i_q, region = at(w_e)
        if n >= n_max and psi > L * I:     # the last point, exactly: (-I_max, 0)
            i_d, i_q, region = -I, 0.0, "field_weakening"
        points.append(_point(n, Kt * i_q, i_d, i_q, float(_steady_u(mot, i_d, i_q, w_e, Rs)),
                             region))
    return Envelope(tuple(points), n_b, rpm(w_bN), rpm(w_rN), n_max, T_N, u, I,
                    "dq", "textbook" if neglect_Rs else "closed_form")


# ---------------------------------------------------------------------------
# numerical (dq constants, Ld != Lq allowed, or a flux map)
# ---------------------------------------------------------------------------

FluxFunction = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]
"""(i_d A, i_q A) -> (psi_d Wb, psi_q Wb, T N m), on arrays."""


def dq_flux(mot: SteadyMotor) -> FluxFunction:
    """psi_d = Ld i_d + psi_f, psi_q = Lq i_q and T of Eq. 7."""
    def flux(i_d, i_q):
        psi_d = mot.Ld_H * i_d + mot.psi_f_Wb
        psi_q = mot.Lq_H * i_q
        return psi_d, psi_q, 1.5 * mot.p * (psi_d * i_q - psi_q * i_d)      # Eq. 7
    return flux


def position_mean(fmap: FluxMap) -> FluxMap:
    """``fmap`` averaged over its rotor positions (one slice): the steady
    state's psi_d, psi_q and T.  The interpolant is linear and periodic in
    theta, so its mean over a period is the mean of its slices."""
    mean = lambda a: np.ascontiguousarray(a.mean(axis=2, keepdims=True))
    return FluxMap(fmap.id_A, fmap.iq_A, np.zeros(1), mean(fmap.psi_d_Wb),
                   mean(fmap.psi_q_Wb), mean(fmap.T_Nm), 360.0)


def map_flux(fmap: FluxMap) -> FluxFunction:
    """The position-mean flux linkages and torque of a flux map
    (:func:`position_mean`), bilinear in current with the edge cells'
    linear extrapolation: :func:`spmsm.model.flux_map.forward` of the mean
    map, evaluated here without its position interpolation."""
    mean = position_mean(fmap)
    gd, gq = np.asarray(mean.id_A, dtype=float), np.asarray(mean.iq_A, dtype=float)
    hd, hq = float(gd[1] - gd[0]), float(gq[1] - gq[0])
    cube = np.ascontiguousarray(
        np.stack([mean.psi_d_Wb[..., 0], mean.psi_q_Wb[..., 0], mean.T_Nm[..., 0]]), dtype=float)

    def flux(i_d, i_q):
        i_d, i_q = np.broadcast_arrays(np.asarray(i_d, dtype=float), np.asarray(i_q, dtype=float))
        v = _bilinear(cube, gd, gq, hd, hq, np.ascontiguousarray(i_d).ravel(),
                      np.ascontiguousarray(i_q).ravel())
        return v[0].reshape(i_d.shape), v[1].reshape(i_d.shape), v[2].reshape(i_d.shape)
    return flux


@compiled
def _bilinear(cube, gd, gq, hd, hq, i_d, i_q):
    """The bilinear interpolant of :func:`map_flux` at each point of the 1-D
    arrays ``i_d``, ``i_q`` (A): ``cube`` (3, n_d, n_q) holds psi_d (Wb),
    psi_q (Wb) and T (N m) on the even grid ``gd`` x ``gq`` (A, steps ``hd``,
    ``hq``); the edge cells extend linearly.  Returns (3, n).  Compiled: the
    envelope's optimiser calls it tens of thousands of times on five points,
    where numpy's per-call cost was a third of chapter 08c's time; the arithmetic is
    numpy's, in the same order, so the values are the same to the last bit."""
    n = i_d.shape[0]
    out = np.empty((3, n))
    for k in range(n):
        jd = min(max(int(math.floor((i_d[k] - gd[0]) / hd)), 0), gd.size - 2)
        jq = min(max(int(math.floor((i_q[k] - gq[0]) / hq)), 0), gq.size - 2)
        x = (i_d[k] - gd[jd]) / hd
        y = (i_q[k] - gq[jq]) / hq
        for c in range(3):
            out[c, k] = (cube[c, jd, jq] * ((1 - x) * (1 - y)) + cube[c, jd + 1, jq] * (x * (1 - y))
                         + cube[c, jd, jq + 1] * ((1 - x) * y) + cube[c, jd + 1, jq + 1] * (x * y))
    return out


@dataclass(frozen=True)
class _Solution:
    T: float
    i_d: float
    i_q: float
    u: float
    feasible: bool


class _Steady:
    """The steady state at one motor: torque and the two limit margins."""

    def __init__(self, flux: FluxFunction, Rs: float, u_lim: float, I_lim: float) -> None:
        self.flux, self.Rs, self.u_lim, self.I_lim = flux, Rs, u_lim, I_lim
        self.T_scale = max(abs(float(flux(np.zeros(1), np.array([I_lim]))[2][0])), 1e-9)

    def evaluate(self, i_d, i_q, w_e):
        """T (N m), |u| (V) at arrays of currents (A), electrical speed (rad/s)."""
        psi_d, psi_q, T = self.flux(i_d, i_q)
        return T, np.hypot(self.Rs * i_d - w_e * psi_q, self.Rs * i_q + w_e * psi_d)

    def seed(self, w_e: float) -> np.ndarray:
        """The best point of the polar grid: the feasible one of largest
        torque, or the least infeasible."""
        r = np.linspace(0.0, self.I_lim, GRID_RADII)[:, None]
        g = np.linspace(0.0, math.pi, GRID_ANGLES)[None, :]
        i_d, i_q = (r * np.cos(g)).ravel(), (r * np.sin(g)).ravel()
        T, u = self.evaluate(i_d, i_q, w_e)
        ok = u <= self.u_lim
        k = int(np.argmax(np.where(ok, T, -np.inf))) if ok.any() else int(np.argmin(u))
        return np.array([i_d[k], i_q[k]])

    def maximise(self, w_e: float, starts: Sequence[np.ndarray] = (),
                 voltage: bool = True) -> _Solution:
        """Largest torque at ``w_e`` (rad/s) under the current limit and
        (``voltage``) the voltage limit: SLSQP from the grid's best point
        and each of ``starts``; the best feasible result."""
        from scipy.optimize import minimize

        h = FD_STEP_A
        offs_d = np.array([0.0, h, -h, 0.0, 0.0])
        offs_q = np.array([0.0, 0.0, 0.0, h, -h])

        memo: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = {}

        def parts(x):                    # T, |u| at x and its four neighbours, once per x
            key = (float(x[0]), float(x[1]))
            if key not in memo:
                memo.clear()
                memo[key] = self.evaluate(x[0] + offs_d, x[1] + offs_q, w_e)
            return memo[key]

        def grad(v):
            return np.array([(v[1] - v[2]) / (2 * h), (v[3] - v[4]) / (2 * h)])

        cons = [{"type": "ineq", "fun": lambda x: 1.0 - (x[0] ** 2 + x[1] ** 2) / self.I_lim ** 2,
                 "jac": lambda x: -2.0 * x / self.I_lim ** 2}]
        if voltage:
            cons.append({"type": "ineq",
                         "fun": lambda x: 1.0 - (parts(x)[1][0] / self.u_lim) ** 2,
                         "jac": lambda x: -grad((parts(x)[1] / self.u_lim) ** 2)})
        best: _Solution | None = None
        for x0 in (self.seed(w_e) if voltage else np.array([0.0, self.I_lim]), *starts):
            res = minimize(lambda x: -parts(x)[0][0] / self.T_scale, x0,
                           jac=lambda x: -grad(parts(x)[0]) / self.T_scale, method="SLSQP",
                           constraints=cons, options={"ftol": 1e-15, "maxiter": 300})
            x = res.x
            T, u = (float(v[0]) for v in self.evaluate(x[:1], x[1:], w_e))
            I = math.hypot(*x)
            feasible = (I <= self.I_lim * (1 + FEASIBLE_RTOL)
                        and (not voltage or u <= self.u_lim * (1 + FEASIBLE_RTOL)))
            sol = _Solution(T, float(x[0]), float(x[1]), u, feasible)
            if best is None or (sol.feasible, sol.T) > (best.feasible, best.T):
                best = sol
        return best  # type: ignore[return-value]

    def region(self, s: _Solution) -> str:
        return _region(math.hypot(s.i_d, s.i_q) >= self.I_lim * (1 - BINDING_RTOL),
                       s.u >= self.u_lim * (1 - BINDING_RTOL))

    def limit_speed(self, i_d: float, i_q: float, w_hi: float) -> float:
        """Electrical speed (rad/s) at which the fixed point (i_d, i_q)
        reaches the voltage limit (root of |u| - u_max)."""
        from scipy.optimize import brentq
        f = lambda w: float(self.evaluate(np.array([i_d]), np.array([i_q]), w)[1][0]) - self.u_lim
        while f(w_hi) < 0:
            w_hi *= 2.0
        return brentq(f, 0.0, w_hi, xtol=1e-12, rtol=1e-15)


def numerical_envelope(params, flux_map: FluxMap | None = None,
                       speeds_rpm: Sequence[float] | None = None) -> Envelope:
    """The envelope by constrained maximisation of torque at each speed
    (module text): for the plant's dq constants of ``params`` (Ld != Lq
    allowed) or, with ``flux_map``, for its position-mean flux linkages and
    torque (Rs, p and the limits still from ``params``)."""
    mot = steady_motor(params)
    _check_limits(mot)
    T_N = rated_torque(params.motor)
    if flux_map is not None:
        flux_map.check_covers(mot.I_max_A)
    flux = dq_flux(mot) if flux_map is None else map_flux(flux_map)
    st = _Steady(flux, mot.Rs_ohm, mot.u_max_V, mot.I_max_A)
    p = mot.p
    rpm = lambda w: rad_s_to_rpm(w / p)
    # base speed: the standstill maximum-torque point reaches the voltage limit
    s0 = st.maximise(0.0, voltage=False)
    w_guess = mot.u_max_V / max(abs(float(flux(np.array([0.0]), np.array([0.0]))[0][0])), 1e-6)
    w_b = st.limit_speed(s0.i_d, s0.i_q, w_guess)
    # rated torque at least current (MTPA), and its voltage-limit speed
    w_bN = math.nan
    if s0.T >= T_N:
        from scipy.optimize import minimize
        x0 = np.array([s0.i_d, s0.i_q]) * T_N / s0.T
        res = minimize(lambda x: (x[0] ** 2 + x[1] ** 2) / mot.I_max_A ** 2, x0,
                       jac=lambda x: 2 * x / mot.I_max_A ** 2, method="SLSQP",
                       constraints=[{"type": "eq", "fun": lambda x: (
                           float(flux(x[:1], x[1:])[2][0]) - T_N) / st.T_scale}],
                       options={"ftol": 1e-15, "maxiter": 300})
        w_bN = st.limit_speed(float(res.x[0]), float(res.x[1]), w_guess)

    def top(w_e: float, prev: _Solution | None) -> _Solution:
        starts = () if prev is None else (np.array([prev.i_d, prev.i_q]),)
        return st.maximise(w_e, starts)

    def first_below(level: float, w_lo: float, s_lo: _Solution, cap: float) -> float:
        """Bisect the speed above which the largest torque is below ``level``."""
        w_hi, prev = 2.0 * w_lo, s_lo
        while True:
            s = top(w_hi, prev)
            if not s.feasible or s.T <= level:
                break
            if w_hi > cap:
                return math.inf
            w_lo, prev, w_hi = w_hi, s, 2.0 * w_hi
        while not (s.feasible and s.T <= level):     # bisect until both ends are feasible
            w = 0.5 * (w_lo + w_hi)
            s_mid = top(w, prev)
            if s_mid.feasible and s_mid.T > level:
                w_lo, prev = w, s_mid
            else:
                w_hi, s = w, s_mid
            if w_hi - w_lo <= SPEED_RTOL * w_hi:
                return 0.5 * (w_lo + w_hi)
        from scipy.optimize import brentq
        return brentq(lambda w: top(w, prev).T - level, w_lo, w_hi, xtol=1e-12,
                      rtol=SPEED_RTOL)

    s_b = top(w_b, None)
    w_max = first_below(0.0, w_b, s_b, 64.0 * w_b)
    w_rN = first_below(T_N, w_b, s_b, 64.0 * w_b) if s0.T >= T_N else math.nan
    n_b, n_max = rpm(w_b), rpm(w_max)
    points, prev = [], None
    for n in _speeds(speeds_rpm, n_b, n_max):
        w_e = p * rpm_to_rad_s(n)
        s = top(w_e, prev) if n > n_b else _Solution(s0.T, s0.i_d, s0.i_q, float(
            st.evaluate(np.array([s0.i_d]), np.array([s0.i_q]), w_e)[1][0]), True)
        if not s.feasible:
            raise ParameterError(f"envelope: no operating point within the limits at "
                                 f"{n:g} r/min")
        if n >= n_max:                     # the last point: zero torque at the voltage limit
            s = replace(s, T=max(s.T, 0.0))
        points.append(_point(n, s.T, s.i_d, s.i_q, s.u,
                             "constant_torque" if n <= n_b else st.region(s)))
        prev = s
    return Envelope(tuple(points), n_b, rpm(w_bN), rpm(w_rN), n_max, T_N, mot.u_max_V,
                    mot.I_max_A, "dq" if flux_map is None else "fe", "numerical")


# ---------------------------------------------------------------------------
# the entry point
# ---------------------------------------------------------------------------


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


__all__ = ["REGIONS", "BINDING", "COLUMNS", "METHODS", "SteadyMotor", "steady_motor",
           "EnvelopePoint", "Envelope", "voltage_limit_speed", "id0_limit_speed",
           "voltage_circle", "field_weakening_currents", "id_at_voltage_limit",
           "closed_form_envelope", "dq_flux", "position_mean", "map_flux", "numerical_envelope",
           "envelope", "LoadLimit", "load_limit", "torque_error"]
