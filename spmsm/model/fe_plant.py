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
``g`` the grid: (psi_d0, dpsi_d, psi_q0, dpsi_q, theta0, dtheta) in Wb and
electrical rad, the kernel's configuration values ``fe_*``
(:mod:`spmsm.sim.layout`).  Everything is inlined into the kernel.
"""

from __future__ import annotations

import math

from spmsm.model.frames import inverse_clarke, inverse_park_cs, park_cs
from spmsm.model.jit import compiled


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


@compiled(inline=True)
def lookup(psi_d, psi_q, theta_m, p, inv, g0, g1, g2, g3, g4, g5):
    """``(i_d A, i_q A, T N m)`` at the flux linkages (Wb) and the mechanical
    angle ``theta_m`` (rad) of a motor of ``p`` pole pairs: trilinear in the
    inverse table ``inv``; ``g0..g5`` its grid (module text)."""
    n_th = inv.shape[0]
    jd, x = _cell((psi_d - g0) / g1, inv.shape[1])
    jq, y = _cell((psi_q - g2) / g3, inv.shape[2])
    u = (p * theta_m - g4) / g5
    u = u - n_th * math.floor(u / n_th)          # periodic: [0, n_th)
    if u >= 0.0:
        k0 = min(int(u), n_th - 1)
    else:                                        # NaN
        k0 = 0
    w = u - k0
    k1 = k0 + 1 if k0 + 1 < n_th else 0
    a00 = (1.0 - x) * (1.0 - y)
    a10 = x * (1.0 - y)
    a01 = (1.0 - x) * y
    a11 = x * y
    out0 = 0.0
    out1 = 0.0
    out2 = 0.0
    for s in range(2):
        k = k0 if s == 0 else k1
        ws = 1.0 - w if s == 0 else w
        c00 = inv[k, jd, jq]
        c10 = inv[k, jd + 1, jq]
        c01 = inv[k, jd, jq + 1]
        c11 = inv[k, jd + 1, jq + 1]
        out0 += ws * (a00 * c00[0] + a10 * c10[0] + a01 * c01[0] + a11 * c11[0])
        out1 += ws * (a00 * c00[1] + a10 * c10[1] + a01 * c01[1] + a11 * c11[1])
        out2 += ws * (a00 * c00[2] + a10 * c10[2] + a01 * c01[2] + a11 * c11[2])
    return out0, out1, out2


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


@compiled(inline=True)
def fe_rk4_step(psi_d, psi_q, w, theta, u_d, u_q, T_L, Rs, J, B, p, h, inv,
                g0, g1, g2, g3, g4, g5):
    """One classical RK4 step of ``h`` (s) of the flux-map plant under dq
    voltages and a load held over the step, theta a state of the same RK4
    (the map depends on it).  Returns ``(psi_d, psi_q, omega_m, theta_m)``
    after the step."""
    a1, b1, c1, _, _, _ = fe_derivatives(psi_d, psi_q, w, theta, u_d, u_q, T_L, Rs, J, B, p,
                                         inv, g0, g1, g2, g3, g4, g5)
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
    return (psi_d + g * (a1 + 2.0 * a2 + 2.0 * a3 + a4),
            psi_q + g * (b1 + 2.0 * b2 + 2.0 * b3 + b4),
            w + g * (c1 + 2.0 * c2 + 2.0 * c3 + c4),
            theta + g * (w + 2.0 * w2 + 2.0 * w3 + w4))


@compiled(inline=True)
def _fe_stationary_stage(psi_d, psi_q, w, theta, u_alpha, u_beta, T_L, Rs, J, B, p, inv,
                         g0, g1, g2, g3, g4, g5):
    """One RK4 stage under a stationary-frame voltage (as
    :func:`spmsm.model.plant.rk4_step_stationary`'s): the derivatives, the
    phase currents (A), the copper loss 3/2 Rs |i|^2 (W) and omega_m^2."""
    c = math.cos(p * theta)
    s = math.sin(p * theta)
    u_d, u_q = park_cs(u_alpha, u_beta, c, s)
    dpd, dpq, dw, i_d, i_q, _ = fe_derivatives(psi_d, psi_q, w, theta, u_d, u_q, T_L, Rs, J, B,
                                               p, inv, g0, g1, g2, g3, g4, g5)
    i_alpha, i_beta = inverse_park_cs(i_d, i_q, c, s)
    i_a, i_b, i_c = inverse_clarke(i_alpha, i_beta)
    return (dpd, dpq, dw, i_a, i_b, i_c, 1.5 * Rs * (i_d * i_d + i_q * i_q), w * w)


@compiled(inline=True)
def fe_rk4_step_stationary(psi_d, psi_q, w, theta, u_alpha, u_beta, T_L, Rs, J, B, p, h, inv,
                           g0, g1, g2, g3, g4, g5):
    """One RK4 step of the flux-map plant under a voltage held constant in
    the stationary frame (V, amplitude-invariant Clarke), as the switching
    inverter holds it between two switching instants.  Returns the state
    after the step and the step's integrals by the RK4 weights of the phase
    currents (A s), the copper loss (J) and omega_m^2 (rad^2/s), as
    :func:`spmsm.model.plant.rk4_step_stationary`."""
    k1 = _fe_stationary_stage(psi_d, psi_q, w, theta, u_alpha, u_beta, T_L, Rs, J, B, p, inv,
                              g0, g1, g2, g3, g4, g5)
    th2 = theta + 0.5 * h * w
    w2 = w + 0.5 * h * k1[2]
    k2 = _fe_stationary_stage(psi_d + 0.5 * h * k1[0], psi_q + 0.5 * h * k1[1], w2, th2,
                              u_alpha, u_beta, T_L, Rs, J, B, p, inv, g0, g1, g2, g3, g4, g5)
    th3 = theta + 0.5 * h * w2
    w3 = w + 0.5 * h * k2[2]
    k3 = _fe_stationary_stage(psi_d + 0.5 * h * k2[0], psi_q + 0.5 * h * k2[1], w3, th3,
                              u_alpha, u_beta, T_L, Rs, J, B, p, inv, g0, g1, g2, g3, g4, g5)
    th4 = theta + h * w3
    w4 = w + h * k3[2]
    k4 = _fe_stationary_stage(psi_d + h * k3[0], psi_q + h * k3[1], w4, th4,
                              u_alpha, u_beta, T_L, Rs, J, B, p, inv, g0, g1, g2, g3, g4, g5)
    g = h / 6.0
    return (psi_d + g * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            psi_q + g * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            w + g * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
            theta + g * (w + 2.0 * w2 + 2.0 * w3 + w4),
            g * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
            g * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
            g * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
            g * (k1[6] + 2.0 * k2[6] + 2.0 * k3[6] + k4[6]),
            g * (k1[7] + 2.0 * k2[7] + 2.0 * k3[7] + k4[7]))
