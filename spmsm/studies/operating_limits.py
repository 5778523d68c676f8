"""What a motor and its scenario ask of the drive's limits, before any run:
the q-axis current of the load step against ``iq_max``, and the speed the
voltage limit Vdc/sqrt(3) allows with i_d = 0 (Eq. 5-6 in steady state)
against ``n_ref``; and whether a parameter set is the paper's own, which
decides whether a comparison with the paper's printed tables means anything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq

from spmsm.base.frames import rad_s_to_rpm, rpm_to_rad_s, u_max
from spmsm.model.parameters import PAPER, Parameters
from spmsm.model.rated import torque_constant


@dataclass(frozen=True)
class OperatingLimits:
    """The limits of one parameter set.

    ``iq_load_A``: q-axis current that holds the load step at the reference
    speed, (T_load + B omega_ref)/K_t; ``iq_max_A``: the current limit;
    ``n_max_load_rpm`` / ``n_max_noload_rpm``: the highest steady speed with
    i_d = 0 whose voltage |u_dq| stays within Vdc/sqrt(3), with and without
    the load; ``n_ref_rpm``: the reference; ``u_max_V``: Vdc/sqrt(3).
    """

    iq_load_A: float
    iq_max_A: float
    n_max_load_rpm: float
    n_max_noload_rpm: float
    n_ref_rpm: float
    u_max_V: float

    @property
    def current_ok(self) -> bool:
        return self.iq_load_A <= self.iq_max_A

    @property
    def speed_ok(self) -> bool:
        return self.n_ref_rpm <= self.n_max_load_rpm


def steady_voltage(params: Parameters, w_m: float, T_L: float) -> float:
    """|u_dq| (V) of the i_d = 0 steady state at mechanical speed ``w_m`` (rad/s)
    under load ``T_L`` (N m): u_d = -omega_e L_q i_q, u_q = R_s i_q + omega_e psi_f
    (Eq. 5, 6), i_q = (T_L + B w_m)/K_t (Eq. 8, 11)."""
    m = params.motor
    i_q = (T_L + m.B * w_m) / torque_constant(m)
    w_e = m.p * w_m
    return math.hypot(-w_e * m.Lq * i_q, m.Rs * i_q + w_e * m.psi_f)


def max_speed_rpm(params: Parameters, T_L: float) -> float:
    """Highest steady speed (r/min) with i_d = 0 whose voltage stays within
    Vdc/sqrt(3) under load ``T_L``; 0 if even standstill needs more."""
    u_limit = u_max(params.motor.Vdc)
    f = lambda w: steady_voltage(params, w, T_L) - u_limit
    if f(0.0) >= 0.0:
        return 0.0
    hi = 1.0
    while f(hi) < 0.0:
        hi *= 2.0
    return rad_s_to_rpm(brentq(f, 0.0, hi, xtol=1e-9))


def operating_limits(params: Parameters) -> OperatingLimits:
    """The :class:`OperatingLimits` of ``params``."""
    m, s = params.motor, params.scenario
    w_ref = rpm_to_rad_s(s.n_ref)
    return OperatingLimits(
        iq_load_A=(s.T_load + m.B * w_ref) / torque_constant(m),
        iq_max_A=m.iq_max,
        n_max_load_rpm=max_speed_rpm(params, s.T_load),
        n_max_noload_rpm=max_speed_rpm(params, 0.0),
        n_ref_rpm=s.n_ref,
        u_max_V=u_max(m.Vdc))


def limit_warnings(params: Parameters) -> list[str]:
    """One sentence, with the numbers, per limit the scenario runs into
    (empty when it runs into none)."""
    lim = operating_limits(params)
    out = []
    if not lim.current_ok:
        out.append(f"The load step needs i_q = {lim.iq_load_A:.3g} A, more than "
                   f"iq_max = {lim.iq_max_A:.3g} A: the speed cannot recover under load.")
    if not lim.speed_ok:
        out.append(f"n_ref = {lim.n_ref_rpm:.5g} r/min is above the {lim.n_max_load_rpm:.5g} r/min "
                   f"that Vdc/sqrt(3) = {lim.u_max_V:.4g} V allows with i_d = 0 under the "
                   f"load ({lim.n_max_noload_rpm:.5g} r/min without it).")
    return out


def is_paper_setup(params: Parameters) -> bool:
    """Whether ``params`` has the paper's motor, timing, scenario and manual
    gains (the reading may differ): only then do the paper's printed results
    describe the same test."""
    return (params.motor == PAPER.motor and params.timing == PAPER.timing
            and params.scenario == PAPER.scenario and params.manual == PAPER.manual)
