"""The dq model of the SPMSM (Eq. 5-8) and its analytic steady states.

The state is ``(i_d, i_q, omega_m)`` in A, A and mechanical rad/s.  The
reluctance term ``(Ld - Lq) i_d i_q`` of Eq. 7 is kept, so a salient machine
(Ld != Lq) is simulated correctly; for the paper's SPMSM it is zero.

:func:`derivatives` is compiled (numba) because the simulation kernel calls it
four times per step; it is an ordinary function from Python too.
"""

from __future__ import annotations

from dataclasses import dataclass

from numba import njit


@njit(cache=True, inline="always")
def derivatives(i_d, i_q, w, u_d, u_q, T_L, Rs, Ld, Lq, psi, J, B, p):
    """Time derivatives of the state under constant voltages and load.

    Parameters: currents in A, ``w`` mechanical speed in rad/s, voltages in V,
    load torque ``T_L`` in N m, motor values in SI, ``p`` pole pairs.
    Returns ``(di_d/dt, di_q/dt, domega_m/dt)`` in A/s, A/s, rad/s^2.
    """
    w_e = p * w                                                   # electrical rad/s
    did = (u_d - Rs * i_d + w_e * Lq * i_q) / Ld                  # Eq. 5
    diq = (u_q - Rs * i_q - w_e * (Ld * i_d + psi)) / Lq          # Eq. 6
    T_e = 1.5 * p * (psi * i_q + (Ld - Lq) * i_d * i_q)           # Eq. 7
    dw = (T_e - T_L - B * w) / J                                  # Eq. 8
    return did, diq, dw


@njit(cache=True, inline="always")
def torque(i_d, i_q, psi, Ld, Lq, p):
    """Electromagnetic torque of Eq. 7, N m."""
    return 1.5 * p * (psi * i_q + (Ld - Lq) * i_d * i_q)


@dataclass(frozen=True)
class SteadyState:
    """A constant-speed operating point: voltages in V, torque in N m."""

    u_d: float
    u_q: float
    T_e: float
    T_L: float


def steady_state(motor, w_m: float, i_d: float, i_q: float) -> SteadyState:
    """Voltages and load that hold ``(i_d, i_q, w_m)`` constant (Eq. 5-8 with
    all derivatives zero).  ``motor``: :class:`spmsm.model.parameters.Motor`."""
    w_e = motor.p * w_m
    u_d = motor.Rs * i_d - w_e * motor.Lq * i_q
    u_q = motor.Rs * i_q + w_e * (motor.Ld * i_d + motor.psi_f)
    T_e = torque(i_d, i_q, motor.psi_f, motor.Ld, motor.Lq, motor.p)
    return SteadyState(u_d, u_q, T_e, T_e - motor.B * w_m)


def electrical_time_constant(motor) -> tuple[float, float]:
    """``(L_d/R_s, L_q/R_s)``, s: the poles of Eq. 12."""
    return motor.Ld / motor.Rs, motor.Lq / motor.Rs


def mechanical_time_constant(motor) -> float:
    """``J/B``, s: the pole of K_t/(J s + B)."""
    return motor.J / motor.B
