"""The flux-map plant (``plant=fe``): Eq. 5-8 in flux form, compiled.

The state is ``(psi_d, psi_q, omega_m, theta_m)`` in Wb, Wb, mechanical
rad/s and mechanical rad.  The currents and the torque are read from the
inverse map of :class:`spmsm.model.flux_map_inverse.InverseMap` at the present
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
step's final read): four reads of the map per RK4 step.

Speed.  Within a step the four stage points almost always lie in one
interpolation cell (theta_e advances omega_e h = 0.36 deg per 20 us step at
1500 r/min against the 0.5 deg slice step of the band-limited inverse,
:data:`spmsm.model.flux_map.THETA_FINE_MIN`; psi moves less), and so do
the next step's.  So the RK4 steps read the map through a cell cache
(:data:`CELL_SIZE` floats the run owns, :func:`new_cell`): the cell's
origin and its trilinear interpolant as three polynomials in the fractions
(:func:`_fill_cell`), refilled only when a point leaves the cell.  A read
is then the fractions (the same, exactly, as :func:`lookup`'s), three
comparisons and the polynomials (:func:`_cell_values`): no float-to-int
conversions, no index arithmetic, no table loads.  The interpolant is
:func:`lookup`'s; the rounding differs (results move at 1e-12 relative in
Table 5, 1e-10 in a batch).  :func:`lookup` remains for the run's initial
state.  Two rules of numba shape the code: a function inlined at numba's
level costs compile time per copy (eleven inlined copies of the lookup
tripled the kernel's cold compile), so each RK4 step runs its stages as a
loop over one written-out copy of the read; and an inlined function that
takes an array, inside that loop, has numba count references to the array
with atomic operations at every stage (the cost of a whole lookup), so the
read's branch is written out in the loop and only the straight-line
:func:`_cell_values` and the refill are inlined functions; and divisions
by a variable are ``np.divide`` (no ZeroDivisionError check, hence no
raise inside the loop, which would keep numba from dropping the atomic
reference counting of ``inv`` and ``cell`` at each step, and across cores
in a batch).  The two RK4 steps are compiled once each and called from the
kernel.
"""

from __future__ import annotations

import math

import numpy as np

from spmsm.base.frames import inverse_clarke, inverse_park_cs, park_cs
from spmsm.base.jit import compiled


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
def lookup(psi_d, psi_q, theta_m, p, inv, g):
    """``(i_d A, i_q A, T N m)`` at the flux linkages (Wb) and the mechanical
    angle ``theta_m`` (rad) of a motor of ``p`` pole pairs: trilinear in the
    inverse table ``inv``; ``g`` = ``(g0, .., g5)`` its grid (module text)."""
    g0, g1, g2, g3, g4, g5 = g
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
    b = (b00, b10, b01, b11, c00, c10, c01, c11)
    return (_corners(inv, 0, k0, k1, jd, jq, b), _corners(inv, 1, k0, k1, jd, jq, b),
            _corners(inv, 2, k0, k1, jd, jq, b))


@compiled(inline=True)
def _corners(inv, m, k0, k1, jd, jq, b):
    """Quantity ``m`` (0: i_d, 1: i_q, 2: T) of the inverse table weighted
    by ``b`` over the 8 corners of a cell of slices k0, k1."""
    b00, b10, b01, b11, c00, c10, c01, c11 = b
    return (b00 * inv[k0, jd, jq, m] + b10 * inv[k0, jd + 1, jq, m]
            + b01 * inv[k0, jd, jq + 1, m] + b11 * inv[k0, jd + 1, jq + 1, m]
            + c00 * inv[k1, jd, jq, m] + c10 * inv[k1, jd + 1, jq, m]
            + c01 * inv[k1, jd, jq + 1, m] + c11 * inv[k1, jd + 1, jq + 1, m])


CELL_SIZE = 27
"""Length of the cell cache of :func:`fe_rk4_step` (float64): the cell's
origin in grid steps ``jd, jq, u0`` (``u0`` in unwrapped theta steps, NaN:
no cell yet), then for each of i_d, i_q, T the 8 coefficients of its
trilinear interpolant over the cell (:func:`_fill_cell`)."""


def new_cell():
    """An empty cell cache (:data:`CELL_SIZE`,): NaN origin, so that the
    first lookup fills it."""
    return np.full(CELL_SIZE, np.nan)


@compiled(inline=True)
def _fill_cell(cell, inv, x, y, u):
    """Fill ``cell`` with the interpolation cell of the grid coordinates
    ``x, y`` (psi_d, psi_q in steps from the first node) and ``u`` (theta_e
    in steps from the first slice, not wrapped), the cell :func:`lookup`
    takes at that point.  Called when a point leaves the cached cell (about
    when theta_e crosses a slice: every 1.4 steps at 1500 r/min on 0.5 deg
    slices).

    Per quantity m (0: i_d, 1: i_q, 2: T) with corners ``c[kk, dd, qq]``
    (slice k0 + kk, node jd + dd, jq + qq), the trilinear interpolant as a
    polynomial in the fractions x, y, w of the cell:

        f = (a0 + w a1) + x (b0 + w b1) + y [(c0 + w c1) + x (d0 + w d1)]

    stored as ``a0, a1, b0, b1, c0, c1, d0, d1`` at ``cell[3 + 8 m:]``: the
    same interpolant as :func:`lookup`'s weighted corners (the rounding
    differs), evaluated with a shorter chain of dependent operations from
    the flux linkages to the currents."""
    n_th = inv.shape[0]
    jd, _ = _cell(x, inv.shape[1])
    jq, _ = _cell(y, inv.shape[2])
    wraps = math.floor(np.divide(u, n_th))        # periods of the map below u
    uw = u - n_th * wraps                         # u wrapped into [0, n_th]
    if uw >= 0.0:
        k0 = min(int(uw), n_th - 1)
    else:                                         # NaN (u NaN or infinite): NaN fractions
        k0 = 0
    u0 = n_th * wraps + k0                        # slice k0 in unwrapped steps
    k1 = k0 + 1 if k0 + 1 < n_th else 0
    cell[0] = jd
    cell[1] = jq
    cell[2] = u0
    for m in range(3):
        c000 = inv[k0, jd, jq, m]
        c010 = inv[k0, jd + 1, jq, m]
        c001 = inv[k0, jd, jq + 1, m]
        c011 = inv[k0, jd + 1, jq + 1, m]
        c100 = inv[k1, jd, jq, m]
        c110 = inv[k1, jd + 1, jq, m]
        c101 = inv[k1, jd, jq + 1, m]
        c111 = inv[k1, jd + 1, jq + 1, m]
        b0 = c010 - c000                          # d/dx on slice k0
        c0 = c001 - c000                          # d/dy
        d0 = (c011 - c001) - b0                   # d2/dxdy
        o = 3 + 8 * m
        cell[o] = c000
        cell[o + 1] = c100 - c000
        cell[o + 2] = b0
        cell[o + 3] = (c110 - c100) - b0
        cell[o + 4] = c0
        cell[o + 5] = (c101 - c100) - c0
        cell[o + 6] = d0
        cell[o + 7] = ((c111 - c101) - (c110 - c100)) - d0


@compiled(inline=True)
def _cell_values(cell, x, y, w):
    """``(i_d A, i_q A, T N m)`` at the fractions ``x, y, w`` of the cell of
    ``cell`` (:func:`_fill_cell`): its three polynomials, each
    (a0 + w a1) + x (b0 + w b1) + y [(c0 + w c1) + x (d0 + w d1)]."""
    i_d = (cell[3] + w * cell[4]) + x * (cell[5] + w * cell[6]) \
        + y * ((cell[7] + w * cell[8]) + x * (cell[9] + w * cell[10]))
    i_q = (cell[11] + w * cell[12]) + x * (cell[13] + w * cell[14]) \
        + y * ((cell[15] + w * cell[16]) + x * (cell[17] + w * cell[18]))
    T_e = (cell[19] + w * cell[20]) + x * (cell[21] + w * cell[22]) \
        + y * ((cell[23] + w * cell[24]) + x * (cell[25] + w * cell[26]))
    return i_d, i_q, T_e


@compiled
def fe_rk4_step(m, state, values, u_d, u_q, T_L, h, inv, cell, grid):
    """One classical RK4 step of ``h`` (s) of the flux-map plant from the
    ``state`` = ``(psi_d, psi_q, omega_m, theta_m)`` under dq voltages and
    a load held over the step, theta a state of the same RK4 (the map
    depends on it); ``m`` the motor (:class:`spmsm.model.plant.DqMotor`: its
    Rs, J, B, p); ``values`` = ``(i_d, i_q, T_e)`` (A, A, N m) the map's
    values at the initial state; ``cell`` the run's cell cache
    (:func:`new_cell`, updated in place), ``grid`` its ``g0..g5``.  Returns ``(state, (i_d, i_q, T_e))``
    after the step.

    The stages run as a loop over the three stage points and the final
    state, each read from the map by one copy of :func:`_cell_lookup`:
    numba inlines a function at a cost of compile time per copy, and four
    copies cost more than a second of the kernel's cold compile.  The loop
    does the same arithmetic as the textbook RK4 (:func:`fe_rk4_step_stationary`,
    :func:`spmsm.model.plant.rk4_step`), in the same order."""
    psi_d, psi_q, w, theta = state
    i_d, i_q, T_e = values
    Rs, J, B, p = m.Rs, m.J, m.B, m.p
    g0, g1, g2, g3, g4, g5 = grid
    g = h / 6.0
    a = u_d - Rs * i_d + p * w * psi_q           # stage 1: Eq. 5-6 in flux form, Eq. 8
    b = u_q - Rs * i_q - p * w * psi_d
    # np.divide, not /: numba's / checks for a zero divisor and may raise, and a
    # raise inside the loop keeps numba from dropping the reference counting
    # (atomic) of inv and cell at each call (J > 0 is checked upstream)
    c = np.divide(T_e - T_L - B * w, J)
    sum_a = a                                     # a1 + 2 a2 + 2 a3 + a4, and so on
    sum_b = b
    sum_c = c
    sum_w = w
    w_s = w                                       # the last stage's speed
    theta_next = theta
    for s in range(4):                            # stages 2, 3, 4, then the final state
        if s < 3:
            f = 0.5 * h if s < 2 else h
            th_s = theta + f * w_s
            w_s = w + f * c
            pd_s = psi_d + f * a
            pq_s = psi_q + f * b
        else:
            pd_s = psi_d + g * sum_a
            pq_s = psi_q + g * sum_b
            theta_next = theta + g * sum_w
            th_s = theta_next
        # the map at (pd_s, pq_s, th_s): the point's fractions in the cached
        # cell (exact, Sterbenz: the fractions lookup computes), the cell
        # refilled when the point is outside it, then its polynomials.  Written
        # out here, not an inlined function: numba would count references to
        # the arrays an inlined function takes, atomically, at every stage.
        x = (pd_s - g0) * g1
        y = (pq_s - g2) * g3
        u = (p * th_s - g4) * g5
        fx = x - cell[0]
        fy = y - cell[1]
        fw = u - cell[2]
        if not (0.0 <= fx < 1.0 and 0.0 <= fy < 1.0 and 0.0 <= fw < 1.0):
            _fill_cell(cell, inv, x, y, u)
            fx = x - cell[0]
            fy = y - cell[1]
            fw = u - cell[2]
        i_d, i_q, T_e = _cell_values(cell, fx, fy, fw)
        if s < 3:
            w_e = p * w_s
            a = u_d - Rs * i_d + w_e * pq_s
            b = u_q - Rs * i_q - w_e * pd_s
            c = np.divide(T_e - T_L - B * w_s, J)
            k = 2.0 if s < 2 else 1.0
            sum_a = sum_a + k * a
            sum_b = sum_b + k * b
            sum_c = sum_c + k * c
            sum_w = sum_w + k * w_s
    return (pd_s, pq_s, w + g * sum_c, theta_next), (i_d, i_q, T_e)


@compiled(inline=True)
def _fe_stationary_stage(m, state, u_alpha, u_beta, T_L, values):
    """One RK4 stage of the motor ``m`` at ``state`` under a
    stationary-frame voltage (as :func:`spmsm.model.plant.rk4_step_stationary`'s),
    given the map's ``values`` = ``(i_d, i_q, T_e)`` (A, A, N m) there: the
    derivatives, the phase currents (A), the copper loss 3/2 Rs |i|^2 (W)
    and omega_m^2."""
    psi_d, psi_q, w, theta = state
    i_d, i_q, T_e = values
    Rs, J, B, p = m.Rs, m.J, m.B, m.p
    c = math.cos(p * theta)
    s = math.sin(p * theta)
    u_d, u_q = park_cs(u_alpha, u_beta, c, s)
    w_e = p * w
    dpd = u_d - Rs * i_d + w_e * psi_q                 # Eq. 5, flux form
    dpq = u_q - Rs * i_q - w_e * psi_d                 # Eq. 6, flux form
    dw = np.divide(T_e - T_L - B * w, J)               # Eq. 8 (np.divide: fe_rk4_step)
    i_alpha, i_beta = inverse_park_cs(i_d, i_q, c, s)
    i_a, i_b, i_c = inverse_clarke(i_alpha, i_beta)
    return (dpd, dpq, dw, i_a, i_b, i_c, 1.5 * Rs * (i_d * i_d + i_q * i_q), w * w)


@compiled
def fe_rk4_step_stationary(m, state, values, u_alpha, u_beta, T_L, h, inv, cell, grid):
    """One RK4 step of the flux-map plant under a voltage held constant in
    the stationary frame (V, amplitude-invariant Clarke), as the switching
    inverter holds it between two switching instants; the other arguments as
    :func:`fe_rk4_step`.  Returns ``(state, integrals, (i_d, i_q, T_e))``:
    the state after the step, the step's integrals by the RK4 weights of the
    phase currents (A s), the copper loss (J) and omega_m^2 (rad^2/s), as
    :func:`spmsm.model.plant.rk4_step_stationary`, and the map's values at
    the final state.  Stages as a loop, as in :func:`fe_rk4_step`."""
    psi_d, psi_q, w, theta = state
    p = m.p
    g0, g1, g2, g3, g4, g5 = grid
    g = h / 6.0
    k = _fe_stationary_stage(m, state, u_alpha, u_beta, T_L, values)   # stage 1
    sums = k                                      # k1 + 2 k2 + 2 k3 + k4, per entry
    sum_w = w
    w_s = w
    theta_next = theta
    for s in range(4):                            # stages 2, 3, 4, then the final state
        if s < 3:
            f = 0.5 * h if s < 2 else h
            th_s = theta + f * w_s
            w_s = w + f * k[2]
            pd_s = psi_d + f * k[0]
            pq_s = psi_q + f * k[1]
        else:
            pd_s = psi_d + g * sums[0]
            pq_s = psi_q + g * sums[1]
            theta_next = theta + g * sum_w
            th_s = theta_next
        x = (pd_s - g0) * g1                      # the map there, as in fe_rk4_step
        y = (pq_s - g2) * g3
        u = (p * th_s - g4) * g5
        fx = x - cell[0]
        fy = y - cell[1]
        fw = u - cell[2]
        if not (0.0 <= fx < 1.0 and 0.0 <= fy < 1.0 and 0.0 <= fw < 1.0):
            _fill_cell(cell, inv, x, y, u)
            fx = x - cell[0]
            fy = y - cell[1]
            fw = u - cell[2]
        values = _cell_values(cell, fx, fy, fw)
        if s < 3:
            k = _fe_stationary_stage(m, (pd_s, pq_s, w_s, th_s), u_alpha, u_beta, T_L, values)
            r = 2.0 if s < 2 else 1.0
            sums = (sums[0] + r * k[0], sums[1] + r * k[1], sums[2] + r * k[2],
                    sums[3] + r * k[3], sums[4] + r * k[4], sums[5] + r * k[5],
                    sums[6] + r * k[6], sums[7] + r * k[7])
            sum_w = sum_w + r * w_s
    return ((pd_s, pq_s, w + g * sums[2], theta_next),
            (g * sums[3], g * sums[4], g * sums[5], g * sums[6], g * sums[7]), values)
