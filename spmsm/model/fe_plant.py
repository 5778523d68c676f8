"""The flux-map plant (``plant=fe``): Eq. 5-8 in flux form, compiled.

The state is ``(psi_d, psi_q, omega_m, theta_m)`` in Wb, Wb, mechanical
rad/s and mechanical rad.  The currents and the torque are read from the
inverse map of :class:`spmsm.model.flux_map.InverseMap` at the present
electrical position theta_e = p theta_m (:func:`lookup`: bilinear in
(psi_d, psi_q), linear and periodic in theta_e; linear extrapolation
outside the flux grid), and

    d psi_d / dt = u_d - Rs i_d + omega_e psi_q          (Eq. 5, flux form)
    d psi_q / dt = u_q - Rs i_q - omega_e psi_d          (Eq. 6, flux form)
    d omega_m / dt = (T - T_L - B omega_m) / J           (Eq. 8, T from the map)

with omega_e = p omega_m.  psi includes the theta-dependent part of the map,
so the EMF harmonics and cogging act through it and through T.

``inv`` below is the table (n_theta, n_psi_d, n_psi_q, 3) of i_d, i_q, T and
``g0..g5`` its grid: ``g0`` = psi_d0 (Wb), ``g1`` = 1/dpsi_d (1/Wb), ``g2`` =
psi_q0, ``g3`` = 1/dpsi_q, ``g4`` = theta0 (electrical rad), ``g5`` =
1/dtheta (1/rad), from the kernel's configuration values ``fe_*``
(:mod:`spmsm.sim.layout`; :func:`grid_args`), reciprocals so that a lookup
multiplies instead of divides.  A step starts from the currents and torque
of its initial state, which the kernel already has (from the previous
step's final lookup): four lookups per RK4 step.  :func:`lookup` and the two RK4 steps are
compiled once each and called (not inlined into the kernel at numba's
level, as the dq plant is): eleven inlined copies of the lookup tripled the
kernel's cold compile time.
"""

from __future__ import annotations

import math

from spmsm.model.frames import inverse_clarke, inverse_park_cs, park_cs
from spmsm.model.jit import compiled


@compiled(inline=True)
def grid_args(psi_d0, dpsi_d, psi_q0, dpsi_q, theta0, dtheta):
    """The grid arguments ``g0..g5`` of :func:`lookup` from the grid's first
    nodes and steps (Wb, electrical rad)."""
    return psi_d0, 1.0 / dpsi_d, psi_q0, 1.0 / dpsi_q, theta0, 1.0 / dtheta


@compiled(inline=True)
def _cell(x, n):
    """The cell index j in [0, n-2] of the grid coordinate ``x`` (in steps
    from the first node) and the fraction x - j (outside the grid the edge
    cell, so the fraction leaves [0, 1]: linear extrapolation; NaN gives
    cell 0 and a NaN fraction)."""
    if x >= n - 2:                   # (also +inf: no float-to-int overflow)
        j = n - 2
    elif x >= 1.0:
        j = int(x)
    else:
        j = 0
    return j, x - j


@compiled
def lookup(psi_d, psi_q, theta_m, p, inv, g0, g1, g2, g3, g4, g5):
    """``(i_d A, i_q A, T N m)`` at the flux linkages (Wb) and the mechanical
    angle ``theta_m`` (rad) of a motor of ``p`` pole pairs: trilinear in the
    inverse table ``inv``; ``g0..g5`` its grid (module text)."""
    n_th = inv.shape[0]
    jd, x = _cell((psi_d - g0) * g1, inv.shape[1])
    jq, y = _cell((psi_q - g2) * g3, inv.shape[2])
    u = (p * theta_m - g4) * g5
    if not (u >= 0.0 and u < n_th):              # periodic: into [0, n_th)
        u = u - n_th * math.floor(u * (1.0 / n_th))
    if u >= 0.0:
        k0 = min(int(u), n_th - 1)
    else:                                        # NaN
        k0 = 0
    w = u - k0
    k1 = k0 + 1 if k0 + 1 < n_th else 0
    v = 1.0 - w
    b00 = v * (1.0 - x) * (1.0 - y)              # the 8 corner weights
    b10 = v * x * (1.0 - y)
    b01 = v * (1.0 - x) * y
    b11 = v * x * y
    c00 = w * (1.0 - x) * (1.0 - y)
    c10 = w * x * (1.0 - y)
    c01 = w * (1.0 - x) * y
    c11 = w * x * y
    return (_corners(inv, 0, k0, k1, jd, jq, b00, b10, b01, b11, c00, c10, c01, c11),
            _corners(inv, 1, k0, k1, jd, jq, b00, b10, b01, b11, c00, c10, c01, c11),
            _corners(inv, 2, k0, k1, jd, jq, b00, b10, b01, b11, c00, c10, c01, c11))


@compiled(inline=True)
def _corners(inv, m, k0, k1, jd, jq, b00, b10, b01, b11, c00, c10, c01, c11):
    """Quantity ``m`` (0: i_d, 1: i_q, 2: T) of the inverse table weighted
    over the 8 corners of a cell of slices k0, k1."""
    return (b00 * inv[k0, jd, jq, m] + b10 * inv[k0, jd + 1, jq, m]
            + b01 * inv[k0, jd, jq + 1, m] + b11 * inv[k0, jd + 1, jq + 1, m]
            + c00 * inv[k1, jd, jq, m] + c10 * inv[k1, jd + 1, jq, m]
            + c01 * inv[k1, jd, jq + 1, m] + c11 * inv[k1, jd + 1, jq + 1, m])


@compiled(inline=True)
def fe_derivatives(psi_d, psi_q, w, theta, u_d, u_q, T_L, Rs, J, B, p, inv,
                   g0, g1, g2, g3, g4, g5):
    """Time derivatives of the flux-map plant under dq voltages (V) and a
    load (N m): ``(dpsi_d/dt V, dpsi_q/dt V, domega_m/dt rad/s^2, i_d A,
    i_q A, T N m)``, the last three at the given state."""
    i_d, i_q, T_e = lookup(psi_d, psi_q, theta, p, inv, g0, g1, g2, g3, g4, g5)
    w_e = p * w
    dpd = u_d - Rs * i_d + w_e * psi_q                 # Eq. 5, flux form
    dpq = u_q - Rs * i_q - w_e * psi_d                 # Eq. 6, flux form
    dw = (T_e - T_L - B * w) / J                       # Eq. 8
    return dpd, dpq, dw, i_d, i_q, T_e


@compiled
def fe_rk4_step(psi_d, psi_q, w, theta, i_d, i_q, T_e, u_d, u_q, T_L, Rs, J, B, p, h, inv,
                g0, g1, g2, g3, g4, g5):
    """One classical RK4 step of ``h`` (s) of the flux-map plant under dq
    voltages and a load held over the step, theta a state of the same RK4
    (the map depends on it); ``i_d, i_q, T_e`` (A, A, N m) are the map's
    values at the initial state.  Returns ``(psi_d, psi_q, omega_m,
    theta_m, i_d, i_q, T_e)`` after the step."""
    w_e = p * w
    a1 = u_d - Rs * i_d + w_e * psi_q
    b1 = u_q - Rs * i_q - w_e * psi_d
    c1 = (T_e - T_L - B * w) / J
    w2 = w + 0.5 * h * c1
    th2 = theta + 0.5 * h * w
    a2, b2, c2, _, _, _ = fe_derivatives(psi_d + 0.5 * h * a1, psi_q + 0.5 * h * b1, w2, th2,
                                         u_d, u_q, T_L, Rs, J, B, p, inv, g0, g1, g2, g3, g4, g5)
    w3 = w + 0.5 * h * c2
    th3 = theta + 0.5 * h * w2
    a3, b3, c3, _, _, _ = fe_derivatives(psi_d + 0.5 * h * a2, psi_q + 0.5 * h * b2, w3, th3,
                                         u_d, u_q, T_L, Rs, J, B, p, inv, g0, g1, g2, g3, g4, g5)
    w4 = w + h * c3
    th4 = theta + h * w3
    a4, b4, c4, _, _, _ = fe_derivatives(psi_d + h * a3, psi_q + h * b3, w4, th4,
                                         u_d, u_q, T_L, Rs, J, B, p, inv, g0, g1, g2, g3, g4, g5)
    g = h / 6.0
    psi_d = psi_d + g * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    psi_q = psi_q + g * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
    theta_next = theta + g * (w + 2.0 * w2 + 2.0 * w3 + w4)
    w = w + g * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
    i_d, i_q, T_e = lookup(psi_d, psi_q, theta_next, p, inv, g0, g1, g2, g3, g4, g5)
    return psi_d, psi_q, w, theta_next, i_d, i_q, T_e


@compiled(inline=True)
def _fe_stationary_stage(psi_d, psi_q, w, theta, u_alpha, u_beta, T_L, Rs, J, B, p, inv,
                         g0, g1, g2, g3, g4, g5, known, i_d, i_q, T_e):
    """One RK4 stage under a stationary-frame voltage (as
    :func:`spmsm.model.plant.rk4_step_stationary`'s): the derivatives, the
    phase currents (A), the copper loss 3/2 Rs |i|^2 (W) and omega_m^2.
    With ``known`` the map's ``i_d, i_q, T_e`` at this state are given."""
    c = math.cos(p * theta)
    s = math.sin(p * theta)
    u_d, u_q = park_cs(u_alpha, u_beta, c, s)
    if not known:
        i_d, i_q, T_e = lookup(psi_d, psi_q, theta, p, inv, g0, g1, g2, g3, g4, g5)
    w_e = p * w
    dpd = u_d - Rs * i_d + w_e * psi_q                 # Eq. 5, flux form
    dpq = u_q - Rs * i_q - w_e * psi_d                 # Eq. 6, flux form
    dw = (T_e - T_L - B * w) / J                       # Eq. 8
    i_alpha, i_beta = inverse_park_cs(i_d, i_q, c, s)
    i_a, i_b, i_c = inverse_clarke(i_alpha, i_beta)
    return (dpd, dpq, dw, i_a, i_b, i_c, 1.5 * Rs * (i_d * i_d + i_q * i_q), w * w)


@compiled
def fe_rk4_step_stationary(psi_d, psi_q, w, theta, i_d, i_q, T_e, u_alpha, u_beta, T_L, Rs, J,
                           B, p, h, inv, g0, g1, g2, g3, g4, g5):
    """One RK4 step of the flux-map plant under a voltage held constant in
    the stationary frame (V, amplitude-invariant Clarke), as the switching
    inverter holds it between two switching instants; ``i_d, i_q, T_e`` the
    map's values at the initial state.  Returns the state after the step,
    the step's integrals by the RK4 weights of the phase currents (A s),
    the copper loss (J) and omega_m^2 (rad^2/s), as
    :func:`spmsm.model.plant.rk4_step_stationary`, and the map's i_d, i_q,
    T_e at the final state."""
    k1 = _fe_stationary_stage(psi_d, psi_q, w, theta, u_alpha, u_beta, T_L, Rs, J, B, p, inv,
                              g0, g1, g2, g3, g4, g5, True, i_d, i_q, T_e)
    th2 = theta + 0.5 * h * w
    w2 = w + 0.5 * h * k1[2]
    k2 = _fe_stationary_stage(psi_d + 0.5 * h * k1[0], psi_q + 0.5 * h * k1[1], w2, th2,
                              u_alpha, u_beta, T_L, Rs, J, B, p, inv, g0, g1, g2, g3, g4, g5,
                              False, 0.0, 0.0, 0.0)
    th3 = theta + 0.5 * h * w2
    w3 = w + 0.5 * h * k2[2]
    k3 = _fe_stationary_stage(psi_d + 0.5 * h * k2[0], psi_q + 0.5 * h * k2[1], w3, th3,
                              u_alpha, u_beta, T_L, Rs, J, B, p, inv, g0, g1, g2, g3, g4, g5,
                              False, 0.0, 0.0, 0.0)
    th4 = theta + h * w3
    w4 = w + h * k3[2]
    k4 = _fe_stationary_stage(psi_d + h * k3[0], psi_q + h * k3[1], w4, th4,
                              u_alpha, u_beta, T_L, Rs, J, B, p, inv, g0, g1, g2, g3, g4, g5,
                              False, 0.0, 0.0, 0.0)
    g = h / 6.0
    psi_d_next = psi_d + g * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
    psi_q_next = psi_q + g * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
    theta_next = theta + g * (w + 2.0 * w2 + 2.0 * w3 + w4)
    i_d, i_q, T_e = lookup(psi_d_next, psi_q_next, theta_next, p, inv, g0, g1, g2, g3, g4, g5)
    return (psi_d_next, psi_q_next,
            w + g * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
            theta_next,
            g * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
            g * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
            g * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
            g * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6]),
            g * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7]),
            i_d, i_q, T_e)
