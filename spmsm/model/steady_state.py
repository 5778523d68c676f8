"""The steady state of Eq. 5-6 (d/dt = 0) and the drive's limits: what the
operating envelope (:mod:`spmsm.model.envelope`) and the feedforward field
weakening (:mod:`spmsm.control.field_weakening`) read of a motor.

With electrical speed omega_e = p omega_m,

    u_d = Rs i_d - omega_e psi_q,     u_q = Rs i_q + omega_e psi_d          (Eq. 5-6)

with psi_d = Ld i_d + psi_f, psi_q = Lq i_q for the dq constants
(:func:`dq_flux`), or the position-mean psi_d(i_d, i_q), psi_q(i_d, i_q)
of a flux map (:func:`map_flux`), and the torque of Eq. 7 (the map's own
mean torque for a map).  The limits are the kernel's:

* voltage |u| <= u_max = Vdc/sqrt(3), the linear-region SVPWM limit
  (:func:`spmsm.base.frames.u_max`, the radius the kernel's current loop
  limits |u*| to);
* current |i| <= I_max = ``iq_max``, the speed loop's clip of i_q* (with
  i_d* = 0 the same as a current circle; with field weakening the kernel
  clips i_q* to sqrt(iq_max^2 - i_d*^2)).

Rs stays in: at I_max the drop Rs I_max (57 V for the paper's motor) is
18 % of u_max (312 V).  The motor is the plant's: Rs at ``T_winding_C`` and,
on the dq plant, psi_f at ``T_magnet_C`` (as the kernel's input row).  The
closed forms of the SPMSM (Ld = Lq) are derived in :mod:`spmsm.model.envelope`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from spmsm.model.flux_map import FluxMap
from spmsm.base.frames import u_max
from spmsm.base.jit import compiled
from spmsm.base.values import ParameterError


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


def check_limits(mot: SteadyMotor) -> None:
    """A one-line :class:`ParameterError` unless the limits and constants are
    finite and positive and Rs I_max stays below u_max."""
    for name in ("u_max_V", "I_max_A", "psi_f_Wb", "Ld_H", "Lq_H"):
        v = getattr(mot, name)
        if not (math.isfinite(v) and v > 0):
            raise ParameterError(f"envelope: {name} must be a finite number > 0 (got {v!r})")
    if mot.Rs_ohm * mot.I_max_A >= mot.u_max_V:
        raise ParameterError(f"envelope: Rs I_max = {mot.Rs_ohm * mot.I_max_A:.4g} V reaches "
                             f"the voltage limit u_max = {mot.u_max_V:.4g} V at standstill")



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
    (omega L)^2 (:mod:`spmsm.model.envelope`)."""
    Rs = 0.0 if neglect_Rs else mot.Rs_ohm
    L, psi = mot.Ld_H, mot.psi_f_Wb
    Z2 = Rs * Rs + (w_e * L) ** 2
    return -w_e * psi * w_e * L / Z2, -w_e * psi * Rs / Z2, mot.u_max_V / math.sqrt(Z2)


def field_weakening_currents(mot: SteadyMotor, w_e: float, I_A: float | None = None,
                             neglect_Rs: bool = False) -> tuple[float, float]:
    """The currents (i_d, i_q), A, of largest i_q on the current circle
    |i| = ``I_A`` (default I_max) at the voltage limit, at electrical speed
    ``w_e`` (rad/s), SPMSM (:mod:`spmsm.model.envelope`); NaN where the circles do not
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


def steady_u(mot: SteadyMotor, i_d, i_q, w_e, Rs):
    """|u| (V) of Eq. 5-6 in steady state with the dq constants."""
    return np.hypot(Rs * i_d - w_e * mot.Lq_H * i_q,
                    Rs * i_q + w_e * (mot.Ld_H * i_d + mot.psi_f_Wb))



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
        v = bilinear(cube, gd, gq, hd, hq, np.ascontiguousarray(i_d).ravel(),
                      np.ascontiguousarray(i_q).ravel())
        return v[0].reshape(i_d.shape), v[1].reshape(i_d.shape), v[2].reshape(i_d.shape)
    return flux


@compiled
def bilinear(cube, gd, gq, hd, hq, i_d, i_q):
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
            out[c, k] = (cube[c, jd, jq] * ((1 - x) * (1 - y))
                         + cube[c, jd + 1, jq] * (x * (1 - y))
                         + cube[c, jd, jq + 1] * ((1 - x) * y) + cube[c, jd + 1, jq + 1] * (x * y))
    return out



__all__ = ["SteadyMotor", "steady_motor", "check_limits", "voltage_limit_speed",
           "id0_limit_speed", "voltage_circle", "field_weakening_currents",
           "id_at_voltage_limit", "steady_u", "FluxFunction", "dq_flux", "position_mean",
           "map_flux"]
