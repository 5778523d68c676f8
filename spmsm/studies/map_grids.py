"""A flux map's grid, made finer or coarser: the grids the grid check of
:mod:`spmsm.studies.fe_map_convergence` compares, and how far two maps of
the same model differ.

* :func:`doubled_grid` -- the FE inputs with each current axis' midpoints
  inserted (2 n - 1 values, the default grid a subset) and at least twice
  the positions, on whole rotor steps;
* :func:`subsampled` -- every other node of a map (no FE solve);
* :func:`theta_resampled` -- a map read band-limited in the rotor position;
* :func:`map_difference`, :func:`shared_nodes` -- interpolation error and
  agreement at common nodes.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from spmsm.fe.parameters import FEParams
from spmsm.model.flux_map import FluxMap, check_invertible, forward
from spmsm.base.values import ParameterError


def doubled_grid(fe: FEParams) -> FEParams:
    """``fe`` with its flux-map grid at twice the density over the same
    ranges: ``2 n - 1`` values of i_d and of i_q (the midpoints inserted, so
    ``fe``'s grid is a subset) and the smallest number of positions >= 2
    ``map_n_theta`` that divides ``band_steps / 3`` (the rotor steps in 60 deg
    electrical; :meth:`FEParams.check_maps`).  Default: 13 x 17 x 60."""
    steps_60 = fe.band_steps // 3
    n_theta = next(n for n in range(2 * fe.map_n_theta, steps_60 + 1) if steps_60 % n == 0) \
        if 2 * fe.map_n_theta <= steps_60 else None
    if n_theta is None:
        raise ParameterError(f"cannot double map_n_theta = {fe.map_n_theta}: there are only "
                             f"{steps_60} rotor steps in 60 electrical degrees")
    return fe.updated(map_n_id=2 * fe.map_n_id - 1, map_n_iq=2 * fe.map_n_iq - 1,
                      map_n_theta=n_theta)


def half_steps(fmap: FluxMap) -> tuple[int, int, int]:
    """The sub-sampling steps of :func:`subsampled` for ``fmap``: 2 along a
    current axis of odd length (both ends kept) and along theta when
    n_theta is even (periodic), 1 (the axis kept whole) otherwise."""
    n_id, n_iq, n_th = fmap.shape
    return (2 if n_id % 2 and n_id >= 3 else 1, 2 if n_iq % 2 and n_iq >= 3 else 1,
            2 if n_th % 2 == 0 and n_th >= 2 else 1)


def subsampled(fmap: FluxMap, steps: Sequence[int] | None = None) -> FluxMap:
    """``fmap`` on every ``steps[k]``-th node along axis k (i_d, i_q, theta;
    default :func:`half_steps`): the same ranges and period, a coarser grid,
    the values the nodes kept had (no FE solve).  A current axis must keep
    both its ends ((n - 1) divisible by the step), theta a whole number of
    steps per period (n divisible).  Checked invertible like every map."""
    sd, sq, st = half_steps(fmap) if steps is None else (int(s) for s in steps)
    n_id, n_iq, n_th = fmap.shape
    for name, n, s, rule in (("i_d", n_id - 1, sd, "n - 1"), ("i_q", n_iq - 1, sq, "n - 1"),
                             ("theta", n_th, st, "n")):
        if s < 1 or n % s:
            raise ParameterError(f"cannot sub-sample the {name} axis of a {fmap.shape} map by "
                                 f"{s}: {rule} = {n} must be a multiple of it")
    idx = np.ix_(np.arange(0, n_id, sd), np.arange(0, n_iq, sq), np.arange(0, n_th, st))
    out = FluxMap(fmap.id_A[::sd].copy(), fmap.iq_A[::sq].copy(), fmap.theta_e_deg[::st].copy(),
                  np.ascontiguousarray(fmap.psi_d_Wb[idx]),
                  np.ascontiguousarray(fmap.psi_q_Wb[idx]),
                  np.ascontiguousarray(fmap.T_Nm[idx]), fmap.period_deg)
    check_invertible(out)
    return out


def map_difference(coarse: FluxMap, fine: FluxMap) -> dict[str, float]:
    """The largest difference between ``coarse``'s interpolant and ``fine``
    at ``fine``'s nodes: ``psi_d_Wb``, ``psi_q_Wb`` (Wb), ``T_Nm`` (N m),
    and each relative to ``fine``'s range of that quantity (``*_rel``, 1).
    For a map sub-sampled from ``fine`` it is ``coarse``'s interpolation
    error; against a finer FE map, an estimate of it."""
    I, Q, TH = np.meshgrid(fine.id_A, fine.iq_A, fine.theta_e_deg, indexing="ij")
    out = {}
    for name, got, want in zip(("psi_d_Wb", "psi_q_Wb", "T_Nm"), forward(coarse, I, Q, TH),
                               (fine.psi_d_Wb, fine.psi_q_Wb, fine.T_Nm)):
        err = float(np.max(np.abs(got - want)))
        out[name] = err
        out[f"{name}_rel"] = err / float(np.ptp(want))
    return out


def shared_nodes(coarse: FluxMap, fine: FluxMap) -> dict[str, float]:
    """The nodes two FE maps of the same model share (equal currents and
    positions, to 1e-9 of each axis' span): ``nodes`` how many, and the
    largest difference of psi_d, psi_q (Wb) and T (N m) there, relative to
    ``fine``'s range (``*_rel``).  Solved from other warm starts, they agree
    to the Newton tolerance: the check that the finer grid is the same
    model, only sampled more densely."""
    picks = []
    for a, b in ((coarse.id_A, fine.id_A), (coarse.iq_A, fine.iq_A),
                 (coarse.theta_e_deg, fine.theta_e_deg)):
        tol = 1e-9 * max(float(np.ptp(b)), 1.0)
        ia, ib = np.nonzero(np.abs(a[:, None] - b[None, :]) <= tol)
        picks.append((ia, ib))
    ca = np.ix_(*(p[0] for p in picks))
    fb = np.ix_(*(p[1] for p in picks))
    out: dict[str, float] = {"nodes": int(np.prod([len(p[0]) for p in picks]))}
    for name in ("psi_d_Wb", "psi_q_Wb", "T_Nm"):
        x, y = getattr(coarse, name)[ca], getattr(fine, name)[fb]
        out[f"{name}_rel"] = (float(np.max(np.abs(x - y)) / np.ptp(getattr(fine, name)))
                              if x.size else math.nan)
    return out


def theta_resampled(fmap: FluxMap, n_theta: int) -> FluxMap:
    """``fmap`` resampled band-limited in theta: at each current node the
    psi_d, psi_q and T over one period are the trigonometric interpolant of
    the ``fmap.shape[2]`` positions (FFT, zero-padded spectrum:
    :func:`scipy.signal.resample`), evaluated at ``n_theta`` positions over
    the same period, from the same first one.  With ``n_theta`` a multiple
    of the map's, the map's own positions keep their values (to rounding);
    the plant then interpolates linearly between closer positions, which
    approximates trigonometric interpolation of the FE samples.  An
    experiment of this study (the plant does not do it): what the FE
    positions already hold, read without the linear interpolation's error."""
    from scipy.signal import resample

    n0 = fmap.shape[2]
    if n_theta < n0:
        raise ParameterError(f"theta_resampled: n_theta = {n_theta} below the map's {n0}")
    th = fmap.theta_e_deg[0] + np.arange(n_theta) * (fmap.period_deg / n_theta)
    r = [np.ascontiguousarray(resample(a, n_theta, axis=2))
         for a in (fmap.psi_d_Wb, fmap.psi_q_Wb, fmap.T_Nm)]
    out = FluxMap(fmap.id_A, fmap.iq_A, th, *r, fmap.period_deg)
    check_invertible(out)
    return out


__all__ = ["doubled_grid", "half_steps", "subsampled", "map_difference", "shared_nodes",
           "theta_resampled"]
