"""The dq model of the SPMSM (Eq. 5-8) and its analytic steady states.

The state is ``(i_d, i_q, omega_m)`` in A, A and mechanical rad/s.  The
reluctance term ``(Ld - Lq) i_d i_q`` of Eq. 7 is kept, so a salient machine
(Ld != Lq) is simulated correctly; for the paper's SPMSM it is zero.

:func:`derivatives` is compiled (numba) because the simulation kernel calls it
four times per step; it is an ordinary function from Python too.
:func:`rk4_step` is the integrator of the project under dq voltages held
constant (the average inverter): the closed-loop kernel
(:mod:`spmsm.sim.kernel`) and the open-loop checks
(:func:`spmsm.studies.dq_checks.open_loop_run`) both advance the plant with it.
:func:`rk4_step_stationary` is the same RK4 under a voltage held constant in
the stationary frame, between two switching instants of the switching
inverter (:mod:`spmsm.sim.inverter`).
"""

from __future__ import annotations

import math
from collections import namedtuple
from dataclasses import dataclass

import numpy as np

from spmsm.base.frames import inverse_clarke, inverse_park_cs, park_cs
from spmsm.base.jit import compiled
from spmsm.model.torque import torque


DqMotor = namedtuple("DqMotor", "Rs Ld Lq psi J B p")
"""The plant's motor values: ohm, H, H, Wb, kg m^2, N m s and pole pairs
(a float).  The flux-map plant reads Rs, J, B and p of it."""


def dq_motor(motor, J: float | None = None) -> DqMotor:
    """The :class:`DqMotor` of a :class:`~spmsm.model.parameters.Motor`
    (``J`` instead of its inertia when given: ``inf`` locks the rotor)."""
    return DqMotor(motor.Rs, motor.Ld, motor.Lq, motor.psi_f, motor.J if J is None else J,
                   motor.B, float(motor.p))


@compiled(inline=True)
def derivatives(m, i_d, i_q, w, u_d, u_q, T_L):
    """Time derivatives of the state of the motor ``m`` (a :class:`DqMotor`)
    under constant voltages and load.

    Parameters: currents in A, ``w`` mechanical speed in rad/s, voltages in V,
    load torque ``T_L`` in N m.
    Returns ``(di_d/dt, di_q/dt, domega_m/dt)`` in A/s, A/s, rad/s^2.
    """
    Rs, Ld, Lq, psi, J, B, p = m
    w_e = p * w                                                   # electrical rad/s
    did = (u_d - Rs * i_d + w_e * Lq * i_q) / Ld                  # Eq. 5
    diq = (u_q - Rs * i_q - w_e * (Ld * i_d + psi)) / Lq          # Eq. 6
    T_e = torque(i_d, i_q, psi, Ld, Lq, p)                        # Eq. 7
    dw = (T_e - T_L - B * w) / J                                  # Eq. 8
    return did, diq, dw


@compiled(inline=True)
def rk4_step(m, x, u_d, u_q, T_L, h):
    """Advance Eq. 5-8 of the motor ``m`` from the state ``x`` = ``(i_d,
    i_q, omega_m, theta)`` (A, A, rad/s, rad) by one classical fourth-order
    Runge-Kutta step of ``h``.

    The voltages ``u_d, u_q`` (V) and the load ``T_L`` (N m) are held
    constant over the step, as the sampled controller and the load step hold
    them.  ``theta`` is the mechanical rotor angle (rad); it has no influence
    on Eq. 5-8 and is integrated with the same stages (d theta/dt = omega_m),
    so a speed measured from angle differences sees the same step; ``h``
    in s.

    Returns ``(i_d, i_q, omega_m, theta)`` after the step (A, A, rad/s, rad).
    The local error is O(h^5), the global error over a fixed time O(h^4).
    """
    i_d, i_q, w, theta = x
    a1, b1, c1 = derivatives(m, i_d, i_q, w, u_d, u_q, T_L)
    a2, b2, c2 = derivatives(m, i_d + 0.5 * h * a1, i_q + 0.5 * h * b1, w + 0.5 * h * c1,
                             u_d, u_q, T_L)
    a3, b3, c3 = derivatives(m, i_d + 0.5 * h * a2, i_q + 0.5 * h * b2, w + 0.5 * h * c2,
                             u_d, u_q, T_L)
    a4, b4, c4 = derivatives(m, i_d + h * a3, i_q + h * b3, w + h * c3, u_d, u_q, T_L)
    theta_next = theta + h / 6.0 * (w + 2.0 * (w + 0.5 * h * c1) + 2.0 * (w + 0.5 * h * c2)
                                    + (w + h * c3))
    i_d_next = i_d + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    i_q_next = i_q + h / 6.0 * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    w_next = w + h / 6.0 * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
    return i_d_next, i_q_next, w_next, theta_next


@compiled(inline=True)
def _stationary_stage(m, i_d, i_q, w, theta, u_alpha, u_beta, T_L):
    """One RK4 stage under a stationary-frame voltage: the voltage rotated
    into dq at this stage's electrical angle p theta (Park, amplitude-
    invariant), the derivatives of Eq. 5-8, and the integrands the switching
    kernel accumulates: the phase currents i_a, i_b, i_c (A), the copper loss
    3/2 Rs (i_d^2 + i_q^2) (W) and omega_m^2."""
    c = math.cos(m.p * theta)
    s = math.sin(m.p * theta)
    u_d, u_q = park_cs(u_alpha, u_beta, c, s)
    did, diq, dw = derivatives(m, i_d, i_q, w, u_d, u_q, T_L)
    i_alpha, i_beta = inverse_park_cs(i_d, i_q, c, s)
    i_a, i_b, i_c = inverse_clarke(i_alpha, i_beta)
    return (did, diq, dw, i_a, i_b, i_c, 1.5 * m.Rs * (i_d * i_d + i_q * i_q), w * w)


@compiled(inline=True)
def rk4_step_stationary(m, x, u_alpha, u_beta, T_L, h):
    """One RK4 step of Eq. 5-8 under a voltage held constant in the
    *stationary* frame, ``(u_alpha, u_beta)`` (V, amplitude-invariant Clarke),
    as a switching inverter holds it between two switching instants.  The
    rotor turns during the step, so the dq voltage is recomputed at each stage
    from that stage's angle; the angle is a state of the same RK4 (d theta/dt
    = omega_m).  Other arguments as :func:`rk4_step`.

    Returns ``(state, integrals)``: the state ``(i_d, i_q, omega_m, theta)``
    after the step, and ``(q_a, q_b, q_c, e_cu, w2)``, the integrals over the
    step, by the same RK4 weights, of the phase currents (A s, for the
    DC-link energy), of the copper loss (J) and of omega_m^2 (rad^2/s, for
    friction).
    """
    i_d, i_q, w, theta = x
    k1 = _stationary_stage(m, i_d, i_q, w, theta, u_alpha, u_beta, T_L)
    th2 = theta + 0.5 * h * w
    w2 = w + 0.5 * h * k1[2]
    k2 = _stationary_stage(m, i_d + 0.5 * h * k1[0], i_q + 0.5 * h * k1[1], w2, th2,
                           u_alpha, u_beta, T_L)
    th3 = theta + 0.5 * h * w2
    w3 = w + 0.5 * h * k2[2]
    k3 = _stationary_stage(m, i_d + 0.5 * h * k2[0], i_q + 0.5 * h * k2[1], w3, th3,
                           u_alpha, u_beta, T_L)
    th4 = theta + h * w3
    w4 = w + h * k3[2]
    k4 = _stationary_stage(m, i_d + h * k3[0], i_q + h * k3[1], w4, th4, u_alpha, u_beta, T_L)
    g = h / 6.0
    theta_next = theta + g * (w + 2.0 * w2 + 2.0 * w3 + w4)
    return ((i_d + g * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
             i_q + g * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
             w + g * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
             theta_next),
            (g * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
            g * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
            g * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
            g * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6]),
            g * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7])))


@compiled
def rk4_run(m, i_d, i_q, w, u_d, u_q, T_L, h, n):
    """``n`` steps of :func:`rk4_step` of the motor ``m`` under constant
    voltages and load, from the state ``(i_d, i_q, w)`` (A, A, rad/s).
    Returns the states at t = 0, h, ..., n h, shape (n+1, 3): columns i_d,
    i_q, omega_m.  ``J = inf`` locks the rotor (d omega/dt is then exactly 0)."""
    out = np.empty((n + 1, 3))
    x = (i_d, i_q, w, 0.0)
    out[0, 0] = i_d
    out[0, 1] = i_q
    out[0, 2] = w
    for k in range(n):
        x = rk4_step(m, x, u_d, u_q, T_L, h)
        out[k + 1, 0] = x[0]
        out[k + 1, 1] = x[1]
        out[k + 1, 2] = x[2]
    return out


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
