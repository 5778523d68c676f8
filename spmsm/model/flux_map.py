"""The finite-element motor as a flux map: its grid, checks and interpolant.

A flux map gives, on a regular grid of dq currents and rotor positions, the
flux linkages and the torque the finite-element model computed:

    psi_d(i_d, i_q, theta_e), psi_q(i_d, i_q, theta_e)   Wb (amplitude-invariant Park)
    T(i_d, i_q, theta_e)                                  N m (Arkkio)

``theta_e`` is the electrical rotor position over one period of the slot
ripple (60 deg electrical for 24 slots and 4 poles), periodic.  It replaces
Eq. 5-8's constants: the kernel's states become psi_d, psi_q (with theta),

    d psi_d / dt = u_d - Rs i_d + omega_e psi_q
    d psi_q / dt = u_q - Rs i_q - omega_e psi_d                 (Eq. 5-6 in flux form)
    J d omega_m / dt = T(i, theta_e) - T_L - B omega_m           (Eq. 8, T from the map)

and the currents come from the inverse of the map at the present theta_e.
With psi_d = Ld i_d + psi_f, psi_q = Lq i_q and T of Eq. 7 these are Eq. 5-8
exactly (:func:`flux_map_from_constants`).

Interpolation
-------------
Forward map: on each theta slice, bilinear in (i_d, i_q), extended beyond
the grid by the edge cells' own bilinear functions (linear extrapolation).
Over one cell the Jacobian d psi / d i of a bilinear interpolant is the
convex combination of its four corner values (the one-sided differences of
the grid), so the check that the symmetric part of those is positive
definite at every corner of every cell (:func:`check_invertible`) proves
the symmetric part positive definite over the whole interpolant: the map is
then strictly monotone, hence one-to-one and invertible (a magnetically
stable material gives such a map; a map that fails is refused).

The inverse map the kernel reads is :mod:`spmsm.model.flux_map_inverse`
(:func:`~spmsm.model.flux_map_inverse.inverse_of`), a skewed rotor's map :mod:`spmsm.model.skewed_map`,
and the map's files :mod:`spmsm.model.flux_map_files`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from spmsm.base.values import ParameterError

COLUMNS = ("id_A", "iq_A", "theta_e_deg", "psi_d_Wb", "psi_q_Wb", "T_Nm")
"""The columns of a map's file
(:data:`spmsm.model.flux_map_files.FLUX_MAP_FILE`), exactly and in this order; rows
sorted id-major, then iq, then theta."""
GRID_RTOL = 1e-6
"""Relative tolerance (of the axis span) within which a grid axis must be
evenly spaced."""
PERIOD_RTOL = 1e-6
"""Relative tolerance within which 360 deg / period must be a whole number."""
THETA_FINE_MIN = 120
"""Rotor positions per theta period that the plant reads, at least: the
map's positions are resampled band-limited (:func:`periodic_resample`) to the
smallest whole multiple of their number that reaches this, 120 for the
default 24 (0.5 deg electrical, one FE rotor step), before the kernel
interpolates linearly between them
(:func:`spmsm.model.flux_map_inverse.invert`, :func:`spmsm.model.skewed_map.skewed`)."""


@dataclass(frozen=True, eq=False)
class FluxMap:
    """A flux map on a regular grid (see the module text).

    Attributes
    ----------
    id_A, iq_A
        Current grid, A, increasing and evenly spaced: shapes (n_id,), (n_iq,).
    theta_e_deg
        Electrical rotor positions, deg, increasing and evenly spaced,
        shape (n_theta,); the map repeats with :attr:`period_deg`.
    psi_d_Wb, psi_q_Wb
        Flux linkages (amplitude-invariant Park), Wb, shape (n_id, n_iq, n_theta).
    T_Nm
        Torque, N m, shape (n_id, n_iq, n_theta).
    period_deg
        Electrical period of the theta dependence, deg: n_theta times the
        step (360 for a single slice).
    """

    id_A: np.ndarray
    iq_A: np.ndarray
    theta_e_deg: np.ndarray
    psi_d_Wb: np.ndarray
    psi_q_Wb: np.ndarray
    T_Nm: np.ndarray
    period_deg: float

    @property
    def shape(self) -> tuple[int, int, int]:
        """(n_id, n_iq, n_theta)."""
        return self.psi_d_Wb.shape  # type: ignore[return-value]

    def check_covers(self, iq_max: float) -> None:
        """The grid must cover the drive's current limit: i_q over
        [-iq_max, iq_max] and i_d over an interval around 0 (the controller
        holds i_d* = 0).  A one-line :class:`ParameterError` if not."""
        lo, hi = self.iq_A[0], self.iq_A[-1]
        if not (lo <= -iq_max and hi >= iq_max):
            raise ParameterError(f"flux map: the i_q grid [{lo:g}, {hi:g}] A does not cover "
                                 f"the current limit iq_max = {iq_max:g} A")
        if not (self.id_A[0] < 0.0 < self.id_A[-1]):
            raise ParameterError(f"flux map: the i_d grid [{self.id_A[0]:g}, "
                                 f"{self.id_A[-1]:g}] A does not contain 0 inside")


# ---------------------------------------------------------------------------
# building from a table, and back
# ---------------------------------------------------------------------------


def _axis(values: np.ndarray, name: str) -> np.ndarray:
    """The sorted distinct values of one grid column, checked evenly spaced."""
    axis = np.unique(values)
    if axis.size >= 2:
        steps = np.diff(axis)
        if np.ptp(steps) > GRID_RTOL * (axis[-1] - axis[0]):
            raise ParameterError(f"flux map: the {name} grid is not evenly spaced "
                                 f"(steps from {steps.min():g} to {steps.max():g})")
    return axis


def _period(theta: np.ndarray, psi_d: np.ndarray, psi_q: np.ndarray, T: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """Drop a last theta slice that repeats the first one period on (a grid
    written with both ends), and give the period, deg: n_theta steps, or 360
    for a single slice.  360 / period must be a whole number."""
    if theta.size == 1:
        return theta, psi_d, psi_q, T, 360.0
    step = theta[1] - theta[0]
    if theta.size > 2 and all(np.allclose(a[..., -1], a[..., 0], rtol=1e-9, atol=1e-12)
                              for a in (psi_d, psi_q, T)):
        span = theta[-1] - theta[0]
        if abs(360.0 / span - round(360.0 / span)) < PERIOD_RTOL * 360.0 / span:
            theta, psi_d, psi_q, T = theta[:-1], psi_d[..., :-1], psi_q[..., :-1], T[..., :-1]
    period = theta.size * step
    ratio = 360.0 / period
    if abs(ratio - round(ratio)) > PERIOD_RTOL * ratio:
        raise ParameterError(f"flux map: the theta grid ({theta.size} x {step:g} deg = "
                             f"{period:g} deg) is not a period that divides 360 deg")
    return theta, psi_d, psi_q, T, float(period)


def flux_map_from_table(table: np.ndarray) -> FluxMap:
    """A :class:`FluxMap` from the rows of :data:`COLUMNS` (shape (n, 6)),
    checked: finite, a full regular grid sorted id-major then iq then theta,
    at least 2 currents per axis, and invertible (:func:`check_invertible`).
    A one-line :class:`ParameterError` for each rule broken."""
    table = np.asarray(table, dtype=float)
    if table.ndim != 2 or table.shape[1] != len(COLUMNS) or table.shape[0] == 0:
        raise ParameterError(f"flux map: needs rows of the {len(COLUMNS)} columns "
                             f"{','.join(COLUMNS)}")
    bad = ~np.isfinite(table)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise ParameterError(f"flux map: {int(bad.sum())} values are not finite numbers "
                             f"(first: row {r + 1}, column {COLUMNS[c]})")
    i_d = _axis(table[:, 0], "id_A")
    i_q = _axis(table[:, 1], "iq_A")
    theta = _axis(table[:, 2], "theta_e_deg")
    shape = (i_d.size, i_q.size, theta.size)
    if i_d.size < 2 or i_q.size < 2:
        raise ParameterError(f"flux map: needs at least 2 values of id_A and of iq_A "
                             f"(got {i_d.size} x {i_q.size})")
    grid = np.stack(np.meshgrid(i_d, i_q, theta, indexing="ij"), axis=-1).reshape(-1, 3)
    if table.shape[0] != grid.shape[0] or not np.allclose(
            table[:, :3], grid, rtol=0, atol=GRID_RTOL * max(1.0, np.abs(grid).max())):
        raise ParameterError(f"flux map: the rows are not a full regular grid {shape[0]} x "
                             f"{shape[1]} x {shape[2]} (id_A, iq_A, theta_e_deg) sorted "
                             f"id-major, then iq, then theta ({table.shape[0]} rows)")
    psi_d, psi_q, T = (table[:, k].reshape(shape) for k in (3, 4, 5))
    theta, psi_d, psi_q, T, period = _period(theta, psi_d, psi_q, T)
    fmap = FluxMap(i_d, i_q, theta, np.ascontiguousarray(psi_d), np.ascontiguousarray(psi_q),
                   np.ascontiguousarray(T), period)
    check_invertible(fmap)
    return fmap


def flux_map_table(fmap: FluxMap) -> np.ndarray:
    """The rows of :data:`COLUMNS` of ``fmap`` (shape (n_id n_iq n_theta, 6)),
    sorted id-major, then iq, then theta."""
    grid = np.stack(np.meshgrid(fmap.id_A, fmap.iq_A, fmap.theta_e_deg, indexing="ij"),
                    axis=-1).reshape(-1, 3)
    return np.column_stack([grid, fmap.psi_d_Wb.ravel(), fmap.psi_q_Wb.ravel(),
                            fmap.T_Nm.ravel()])


def default_current_grid(iq_max: float, n_id: int = 7, n_iq: int = 13
                         ) -> tuple[np.ndarray, np.ndarray]:
    """The maps' default current grid: i_d from -iq_max to +0.5 iq_max, i_q from
    -1.2 iq_max to +1.2 iq_max (A), ``n_id`` x ``n_iq`` points."""
    return (np.linspace(-iq_max, 0.5 * iq_max, n_id),
            np.linspace(-1.2 * iq_max, 1.2 * iq_max, n_iq))


def flux_map_from_constants(params, n_id: int = 7, n_iq: int = 13,
                            theta_e_deg: tuple[float, ...] = (0.0,)) -> FluxMap:
    """The dq model as a flux map: psi_d = Ld i_d + psi_f, psi_q = Lq i_q
    (Wb) and T of Eq. 7 (N m), the same at every theta (``theta_e_deg``,
    evenly spaced), on :func:`default_current_grid`.  ``params``:
    :class:`spmsm.model.parameters.Parameters` (its motor values).  Through
    ``plant=fe`` it gives the dq plant's results (the check of the path)."""
    m = params.motor
    i_d, i_q = default_current_grid(m.iq_max, n_id, n_iq)
    theta = np.asarray(theta_e_deg, dtype=float)
    I_d, I_q, _ = np.meshgrid(i_d, i_q, theta, indexing="ij")
    psi_d = m.Ld * I_d + m.psi_f
    psi_q = m.Lq * I_q
    T = 1.5 * m.p * (m.psi_f * I_q + (m.Ld - m.Lq) * I_d * I_q)       # Eq. 7
    table = np.column_stack([np.stack([I_d, I_q, np.broadcast_to(theta, I_d.shape)],
                                      axis=-1).reshape(-1, 3),
                             psi_d.ravel(), psi_q.ravel(), T.ravel()])
    return flux_map_from_table(table)


# ---------------------------------------------------------------------------
# invertibility, forward interpolant, resampling in theta
# ---------------------------------------------------------------------------


def _cell_jacobians(fmap: FluxMap) -> np.ndarray:
    """The Jacobian d psi / d i (H) of the bilinear interpolant at the four
    corners of every cell: shape (n_id-1, n_iq-1, n_theta, 4, 2, 2).  Over a
    cell the Jacobian is a convex combination of these four."""
    dd, dq = np.diff(fmap.id_A)[:, None, None], np.diff(fmap.iq_A)[None, :, None]
    out = []
    for a in (fmap.psi_d_Wb, fmap.psi_q_Wb):
        along_d = np.diff(a, axis=0) / dd             # (n_id-1, n_iq, n_theta)
        along_q = np.diff(a, axis=1) / dq             # (n_id, n_iq-1, n_theta)
        # corners (d0 q0), (d1 q0), (d0 q1), (d1 q1): d-slope on the cell's
        # bottom / top edge, q-slope on its left / right edge
        out.append(np.stack([np.stack([along_d[:, :-1], along_q[:-1]], -1),
                             np.stack([along_d[:, :-1], along_q[1:]], -1),
                             np.stack([along_d[:, 1:], along_q[:-1]], -1),
                             np.stack([along_d[:, 1:], along_q[1:]], -1)], axis=3))
    return np.stack(out, axis=-2)                     # rows psi_d, psi_q; columns d/di_d, d/di_q


def check_invertible(fmap: FluxMap) -> None:
    """The symmetric part of d psi / d i must be positive definite at every
    corner of every cell (hence over the whole bilinear interpolant, see the
    module text).  A one-line :class:`ParameterError` naming the first
    place where it is not."""
    Jc = _cell_jacobians(fmap)
    a, d = Jc[..., 0, 0], Jc[..., 1, 1]
    b = 0.5 * (Jc[..., 0, 1] + Jc[..., 1, 0])
    bad = ~((a > 0) & (a * d - b * b > 0))
    if bad.any():
        i, j, k, _ = np.argwhere(bad)[0]
        raise ParameterError(
            f"flux map: not invertible, d psi/d i is not positive definite in the cell "
            f"i_d = {fmap.id_A[i]:g}..{fmap.id_A[i + 1]:g} A, i_q = {fmap.iq_A[j]:g}.."
            f"{fmap.iq_A[j + 1]:g} A, theta_e = {fmap.theta_e_deg[k]:g} deg")


def bilinear(fmap: FluxMap, i_d: np.ndarray, i_q: np.ndarray, k: np.ndarray):
    """The forward interpolant on theta slice ``k`` (integer array) at the
    currents ``i_d, i_q`` (A, same shape), with linear extrapolation by the
    edge cells.  Returns psi_d, psi_q (Wb), T (N m) and the Jacobian
    entries d psi_d/d i_d, d psi_d/d i_q, d psi_q/d i_d, d psi_q/d i_q (H)."""
    gd, gq = fmap.id_A, fmap.iq_A
    hd, hq = gd[1] - gd[0], gq[1] - gq[0]
    jd = np.clip(np.floor((i_d - gd[0]) / hd).astype(int), 0, gd.size - 2)
    jq = np.clip(np.floor((i_q - gq[0]) / hq).astype(int), 0, gq.size - 2)
    x = (i_d - gd[jd]) / hd
    y = (i_q - gq[jq]) / hq
    out = []
    for a in (fmap.psi_d_Wb, fmap.psi_q_Wb, fmap.T_Nm):
        f00, f10 = a[jd, jq, k], a[jd + 1, jq, k]
        f01, f11 = a[jd, jq + 1, k], a[jd + 1, jq + 1, k]
        val = (f00 * (1 - x) * (1 - y) + f10 * x * (1 - y) + f01 * (1 - x) * y + f11 * x * y)
        dx = ((f10 - f00) * (1 - y) + (f11 - f01) * y) / hd
        dy = ((f01 - f00) * (1 - x) + (f11 - f10) * x) / hq
        out.append((val, dx, dy))
    (pd_, pd_x, pd_y), (pq_, pq_x, pq_y), (T, _, _) = out
    return pd_, pq_, T, pd_x, pd_y, pq_x, pq_y


def periodic_resample(a: np.ndarray, n_out: int, axis: int) -> np.ndarray:
    """``a``, periodic along ``axis`` with its n samples evenly spaced over
    one period, at ``n_out`` >= n evenly spaced positions over the same
    period from the same first one: the trigonometric interpolant (the
    spectrum zero-padded; an even n's Nyquist line split evenly between its
    two frequencies, so the interpolant is real).  With ``n_out`` a multiple
    of n the samples keep their values to rounding.

    Why: the FE positions sample functions of theta that are periodic and
    smooth (cogging, slot harmonics), for which this interpolant converges
    far faster than a straight line between the samples: read linearly, the
    24 positions of the default grid move the closed-loop overshoot and i_q
    error by up to 0.9 % against a grid of 60 (the grid check of chapter 08b)."""
    n = a.shape[axis]
    if n_out < n:
        raise ValueError(f"periodic_resample: {n_out} positions below the {n} given")
    if n_out == n or n <= 1:
        return np.array(a, dtype=float, copy=True) if n_out == n else \
            np.repeat(np.asarray(a, dtype=float), n_out, axis=axis)
    spec = np.fft.rfft(np.asarray(a, dtype=float), axis=axis)
    shape = list(spec.shape)
    shape[axis] = n_out // 2 + 1
    out = np.zeros(shape, dtype=complex)
    keep = [slice(None)] * spec.ndim
    keep[axis] = slice(0, n // 2 + 1)
    out[tuple(keep)] = spec[tuple(keep)]
    if n % 2 == 0:                               # the Nyquist line, half at +-n/2
        nyq = [slice(None)] * spec.ndim
        nyq[axis] = n // 2
        out[tuple(nyq)] *= 0.5
    return np.fft.irfft(out, n=n_out, axis=axis) * (n_out / n)


def fine_positions(n_theta: int) -> int:
    """The positions the plant reads for a map of ``n_theta``
    (:data:`THETA_FINE_MIN`); 1 for a map without theta dependence."""
    if n_theta <= 1:
        return n_theta
    return n_theta * max(1, math.ceil(THETA_FINE_MIN / n_theta))


def band_limited(fmap: FluxMap, n_theta: int | None = None) -> FluxMap:
    """``fmap`` at ``n_theta`` positions (default :func:`fine_positions`)
    over its period, each of psi_d, psi_q and T the trigonometric
    interpolant of the map's positions (:func:`periodic_resample`)."""
    n_theta = fine_positions(fmap.shape[2]) if n_theta is None else n_theta
    if n_theta == fmap.shape[2]:
        return fmap
    th = fmap.theta_e_deg[0] + np.arange(n_theta) * (fmap.period_deg / n_theta)
    r = [np.ascontiguousarray(periodic_resample(a, n_theta, axis=2))
         for a in (fmap.psi_d_Wb, fmap.psi_q_Wb, fmap.T_Nm)]
    return FluxMap(fmap.id_A, fmap.iq_A, th, *r, fmap.period_deg)


def forward(fmap: FluxMap, i_d, i_q, theta_e_deg):
    """The forward interpolant at currents (A) and an electrical position
    (deg, any, reduced by the period): bilinear in current, linear and
    periodic in theta.  Returns ``(psi_d Wb, psi_q Wb, T N m)``, arrays of
    the broadcast shape.  (For tests and plots; the kernel reads the
    inverse.)"""
    i_d, i_q, th = np.broadcast_arrays(*(np.asarray(v, dtype=float)
                                         for v in (i_d, i_q, theta_e_deg)))
    n = fmap.theta_e_deg.size
    step = fmap.period_deg / n
    u = np.mod((th - fmap.theta_e_deg[0]) / step, n)
    k0 = np.minimum(np.floor(u).astype(int), n - 1)
    w = u - k0
    k1 = (k0 + 1) % n
    a = bilinear(fmap, i_d, i_q, k0)[:3]
    b = bilinear(fmap, i_d, i_q, k1)[:3]
    return tuple((1 - w) * x0 + w * x1 for x0, x1 in zip(a, b))


RIPPLE_SUBSTEPS = 16
"""Points per theta step at which :func:`ripple_work` integrates the map's
(piecewise linear) torque."""


def ripple_work(fmap: FluxMap, p: int) -> float:
    """Peak-to-peak over one period of the work W(theta_m) = int (T - mean T)
    d theta_m (J) of the map's torque at zero current (the cogging torque,
    and whatever else of the torque is locked to the rotor position there),
    for a motor of ``p`` pole pairs.

    Physically: at a speed omega_m, so fast that the speed loop does not
    act, the rotor's kinetic energy swings by this work, J omega_m
    d omega_m = (T - mean T) d theta_m, so the speed ripple the position
    torque forces on the inertia J is W_pp / (J omega_m) (rad/s, to first
    order in the ripple), whatever the torque's waveform.  For
    T = A sin(N theta_m): W_pp = 2 A / N.  Integrated by the trapezoid on
    :data:`RIPPLE_SUBSTEPS` points per theta step of the interpolant."""
    n = fmap.theta_e_deg.size
    th = fmap.theta_e_deg[0] + np.arange(n * RIPPLE_SUBSTEPS + 1) * (
        fmap.period_deg / (n * RIPPLE_SUBSTEPS))
    T = forward(fmap, 0.0, 0.0, th)[2]
    T = T - np.mean(T[:-1])
    dth_m = math.radians(fmap.period_deg / (n * RIPPLE_SUBSTEPS)) / p
    W = np.concatenate([[0.0], np.cumsum(0.5 * dth_m * (T[1:] + T[:-1]))])
    return float(np.ptp(W))


# ---------------------------------------------------------------------------
# inductances of a map at an operating point
# ---------------------------------------------------------------------------


def inductances(fmap: FluxMap, i_d: float, i_q: float) -> dict[str, float]:
    """Position-mean inductances (H) of the map at the operating point
    (``i_d``, ``i_q``) A:

    * ``Ld_inc``, ``Lq_inc`` -- incremental (differential) d psi_d / d i_d
      and d psi_q / d i_q, the slopes of the bilinear interpolant: what a
      current loop acting on small changes of current sees;
    * ``Lq_app`` -- apparent psi_q / i_q (when i_q != 0), and ``Ld_app``
      -- (psi_d - psi_d(0, 0)) / i_d (when i_d != 0; NaN otherwise): what a
      constant-inductance model with the magnet flux of no load would need to
      give the same flux linkage there.

    With psi_d = Ld i_d + psi_f and psi_q = Lq i_q (the dq model) both are
    Ld and Lq exactly."""
    k = np.arange(fmap.theta_e_deg.size)
    d = np.full(k.shape, float(i_d))
    q = np.full(k.shape, float(i_q))
    pd_, pq_, _, pd_x, _, _, pq_y = bilinear(fmap, d, q, k)
    pd0 = bilinear(fmap, np.zeros_like(d), np.zeros_like(q), k)[0]
    out = {"Ld_inc": float(np.mean(pd_x)), "Lq_inc": float(np.mean(pq_y)),
           "Ld_app": float(np.mean((pd_ - pd0) / i_d)) if i_d != 0 else math.nan,
           "Lq_app": float(np.mean(pq_ / i_q)) if i_q != 0 else math.nan}
    return out
