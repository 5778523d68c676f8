"""The inverse of a flux map, as the kernel reads it.

Precomputed once per map (:func:`inverse_of`): on a regular grid of
(psi_d, psi_q) spanning the map's flux range, for each theta slice of the
map, the currents are found by damped Newton on the forward interpolant
(converged to :data:`NEWTON_TOL_WB`), and the torque is the forward
interpolant at those currents.  The kernel (:mod:`spmsm.model.fe_plant`)
then reads i_d, i_q and T by trilinear interpolation: bilinear in
(psi_d, psi_q), linear and periodic in theta_e.  No iteration runs at run
time, which keeps a run within 2x of the dq plant's cost.  A linear map is
reproduced exactly by both steps (bilinear interpolation is exact for
bilinear functions), which is what makes the dq plant's numbers come back
to rounding through the whole ``plant=fe`` path.  For a nonlinear map the
error is the interpolation's, O(delta psi^2) and O(delta theta^2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from spmsm.model.flux_map import (FluxMap, bilinear, band_limited, fine_positions, forward,
                                  periodic_resample)
from spmsm.base.values import ParameterError

PSI_NODES = 81
"""Nodes of the inverse map's flux grid along psi_d and along psi_q."""
NEWTON_TOL_WB = 1e-12
"""Flux residual (Wb) the inverse map's Newton iteration must reach at every
node."""


@dataclass(frozen=True, eq=False)
class InverseMap:
    """The map inverted on a regular flux grid, as the kernel reads it.

    Attributes
    ----------
    table
        Shape (n_theta, n_psi_d, n_psi_q, 3): i_d (A), i_q (A), T (N m) at
        each theta slice and flux node; C-contiguous, the three values of a
        node side by side.
    psi_d0_Wb, dpsi_d_Wb, psi_q0_Wb, dpsi_q_Wb
        First node and step of the flux grid, Wb.
    theta0_rad, dtheta_rad
        First slice and step of theta, electrical rad (period n_theta
        dtheta_rad).
    psi_d_init_Wb, psi_q_init_Wb
        The flux linkages of zero current at theta_e = 0 (the run's
        initial state), Wb.
    """

    table: np.ndarray
    psi_d0_Wb: float
    dpsi_d_Wb: float
    psi_q0_Wb: float
    dpsi_q_Wb: float
    theta0_rad: float
    dtheta_rad: float
    psi_d_init_Wb: float
    psi_q_init_Wb: float


def invert(fmap: FluxMap, n_psi: int = PSI_NODES) -> InverseMap:
    """Invert ``fmap`` onto an ``n_psi`` x ``n_psi`` flux grid spanning the
    map's range of psi_d and psi_q, at :func:`fine_positions` theta slices:
    the map is read band-limited in theta (:func:`band_limited`; its own
    positions keep their values), which the kernel then interpolates
    linearly.  Damped Newton on the forward interpolant (module text), first
    at the map's own positions from a linear first guess, then at every fine
    slice from the band-limited resample of that solution (two or three
    steps).  A node that does not reach :data:`NEWTON_TOL_WB` raises a
    one-line :class:`ParameterError`."""
    pd_axis = np.linspace(fmap.psi_d_Wb.min(), fmap.psi_d_Wb.max(), n_psi)
    pq_axis = np.linspace(fmap.psi_q_Wb.min(), fmap.psi_q_Wb.max(), n_psi)
    n_th = fmap.theta_e_deg.size
    K, PD, PQ = np.meshgrid(np.arange(n_th), pd_axis, pq_axis, indexing="ij")
    # first guess: the map's mean inductances about its no-load point
    _, j0 = np.argmin(np.abs(fmap.id_A)), np.argmin(np.abs(fmap.iq_A))
    Ld = np.mean(np.diff(fmap.psi_d_Wb, axis=0)) / (fmap.id_A[1] - fmap.id_A[0])
    Lq = np.mean(np.diff(fmap.psi_q_Wb, axis=1)) / (fmap.iq_A[1] - fmap.iq_A[0])
    psi0 = np.mean(fmap.psi_d_Wb[:, j0, :]) - Ld * np.mean(fmap.id_A)
    i_d, i_q = _newton(fmap, PD, PQ, K, (PD - psi0) / Ld, PQ / Lq)
    n = fine_positions(n_th)
    if n > n_th:                                  # the band-limited slices between
        fine = band_limited(fmap, n)
        K, PD, PQ = np.meshgrid(np.arange(n), pd_axis, pq_axis, indexing="ij")
        i_d, i_q = _newton(fine, PD, PQ, K, periodic_resample(i_d, n, axis=0),
                           periodic_resample(i_q, n, axis=0))
        fmap = fine
    T = bilinear(fmap, i_d, i_q, K)[2]
    table = np.ascontiguousarray(np.stack([i_d, i_q, T], axis=-1))
    psi_init = forward(fmap, 0.0, 0.0, 0.0)
    return InverseMap(table, float(pd_axis[0]), float(pd_axis[1] - pd_axis[0]),
                      float(pq_axis[0]), float(pq_axis[1] - pq_axis[0]),
                      math.radians(fmap.theta_e_deg[0]), math.radians(fmap.period_deg / n),
                      float(psi_init[0]), float(psi_init[1]))


def _newton(fmap: FluxMap, PD: np.ndarray, PQ: np.ndarray, K: np.ndarray,
            i_d: np.ndarray, i_q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The currents (A) at which ``fmap``'s slices ``K`` give the flux
    linkages ``PD``, ``PQ`` (Wb), by damped Newton from ``i_d``, ``i_q``
    (the step halved where the residual grew), to :data:`NEWTON_TOL_WB`;
    each step only on the nodes not yet there."""
    shape = np.shape(PD)
    PD, PQ, K = (np.ravel(x) for x in (PD, PQ, K))
    i_d, i_q = np.ravel(i_d).astype(float), np.ravel(i_q).astype(float)

    def residual(idx, i_d, i_q):
        pd_, pq_, _, a, b, c, d = bilinear(fmap, i_d, i_q, K[idx])
        return pd_ - PD[idx], pq_ - PQ[idx], a, b, c, d

    idx = np.arange(PD.size)
    rd, rq, a, b, c, d = residual(idx, i_d, i_q)
    for _ in range(60):
        norm = np.hypot(rd, rq)
        todo = norm >= NEWTON_TOL_WB
        if not todo.any():
            break
        idx, norm = idx[todo], norm[todo]
        rd, rq, a, b, c, d = (x[todo] for x in (rd, rq, a, b, c, d))
        det = a * d - b * c
        sd = -(d * rd - b * rq) / det
        sq = -(-c * rd + a * rq) / det
        step = np.ones_like(norm)
        x_d, x_q = i_d[idx], i_q[idx]
        new = residual(idx, x_d + sd, x_q + sq)
        for _ in range(8):                       # halve where the residual grew
            worse = np.hypot(new[0], new[1]) > norm
            if not worse.any():
                break
            step = np.where(worse, 0.5 * step, step)
            new = residual(idx, x_d + step * sd, x_q + step * sq)
        i_d[idx], i_q[idx] = x_d + step * sd, x_q + step * sq
        rd, rq, a, b, c, d = new
    worst = float(np.hypot(rd, rq).max()) if np.size(rd) else 0.0
    if not worst < NEWTON_TOL_WB:
        raise ParameterError(f"flux map: not invertible, Newton left a flux residual of "
                             f"{worst:.3g} Wb")
    return i_d.reshape(shape), i_q.reshape(shape)


def inverse_of(fmap: FluxMap) -> InverseMap:
    """The inverse map of ``fmap`` (:func:`invert`), computed once per map
    and kept on it: not a field of the map (its cache key stays its data),
    but pickled with it, so that a map sent to a worker process takes its
    inverse along."""
    inverse = vars(fmap).get(_KEPT)
    if inverse is None:
        inverse = invert(fmap)
        object.__setattr__(fmap, _KEPT, inverse)      # FluxMap is frozen
    return inverse


_KEPT = "_inverse"
"""The attribute of a :class:`~spmsm.model.flux_map.FluxMap` that keeps its
inverse (:func:`inverse_of`)."""
