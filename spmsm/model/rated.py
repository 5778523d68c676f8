"""Rated-point relations: Eq. 1, 2 and 11."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # parameters.py uses these relations to derive its defaults
    from spmsm.model.parameters import Motor


def rated_torque(motor: Motor) -> float:
    """Eq. 1: T_N = 9550 P_N[kW] / n_N[r/min], N m (9.55 N m for the paper).

    9550 is 60/(2 pi) * 1000 rounded as the paper does; the exact value is
    P_N / omega_N (9.549 N m).
    """
    return 9550.0 * (motor.P_N / 1000.0) / motor.n_N


def rated_torque_exact(motor: Motor) -> float:
    """P_N / omega_N with omega_N in rad/s, N m."""
    return motor.P_N / rated_speed_rad_s(motor)


def synchronous_speed(f_Hz: float, p: int) -> float:
    """Eq. 2: n_s = 60 f / p, r/min."""
    return 60.0 * f_Hz / p


def pole_pairs(f_Hz: float, n_rpm: float) -> float:
    """Eq. 2 solved for p: the pole pairs that make n_rpm synchronous at f_Hz."""
    return 60.0 * f_Hz / n_rpm


def torque_constant(motor: Motor) -> float:
    """Eq. 11: K_t = 1.5 p psi_f, N m/A (0.96 for the paper)."""
    return 1.5 * motor.p * motor.psi_f


def rated_iq(motor: Motor, T_load: float | None = None) -> float:
    """q-axis current for rated torque, A: T_N / K_t (about 9.95 A).

    With ``T_load`` given, the current for that torque instead.
    """
    T = rated_torque(motor) if T_load is None else T_load
    return T / torque_constant(motor)


def rated_speed_rad_s(motor: Motor) -> float:
    """Rated mechanical speed, rad/s."""
    from spmsm.base.frames import rpm_to_rad_s   # here: the parameter rules import this module
    return rpm_to_rad_s(motor.n_N)
