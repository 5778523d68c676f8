"""A skewed rotor's flux map from the unskewed one (multi-slice 2-D)."""

from __future__ import annotations

import math

import numpy as np

from spmsm.model.flux_map import FluxMap, band_limited, forward
from spmsm.base.values import ParameterError


def slice_offsets_deg(skew_deg: float, slices: int) -> np.ndarray:
    """Axial slice offsets of a rotor skewed by ``skew_deg`` (deg mechanical)
    in ``slices`` slices: ((k + 1/2)/n - 1/2) x skew, deg mechanical, the
    same as the FE model's multi-slice skew (:mod:`spmsm.fe.skew`)."""
    n = int(slices)
    if n < 1:
        raise ParameterError(f"parameter 'skew_slices' must be a whole number >= 1 (got {slices!r})")
    if not (math.isfinite(skew_deg) and skew_deg >= 0):
        raise ParameterError(f"parameter 'skew_deg' must be >= 0 deg (got {skew_deg!r})")
    return ((np.arange(n) + 0.5) / n - 0.5) * float(skew_deg)


def skewed(fmap: FluxMap, skew_deg: float, slices: int, p: int) -> FluxMap:
    """The flux map of the same motor with its rotor skewed by ``skew_deg``
    (deg mechanical) in ``slices`` axial slices, from the unskewed map
    ``fmap`` of a machine of ``p`` pole pairs, on ``fmap``'s own grid.

    Multi-slice 2-D: slice k is the unskewed 2-D machine with its rotor
    turned by delta_k (:func:`slice_offsets_deg`), alpha_k = p delta_k
    electrical.  All slices carry the same stator currents; in slice k's
    own rotor frame they are the dq currents turned by -alpha_k, its flux
    linkages are the unskewed map's there, at the position theta_e + alpha_k,
    turned back by +alpha_k, and the machine's flux linkage and torque are
    the means over the slices:

        i^k   = R(-alpha_k) i,      psi = (1/n) sum_k R(alpha_k) psi0(i^k, theta_e + alpha_k)
        T     = (1/n) sum_k T0(i^k, theta_e + alpha_k)

    with R(a) the rotation by a.  This is what the FE model's multi-slice
    skew solves (each slice is an independent 2-D problem), evaluated on the
    unskewed map instead of by new FE solutions, so its only error is the
    map's interpolation (bilinear in current, linear extrapolation where a
    turned current leaves the grid; in theta the map read band-limited,
    :func:`band_limited`, so that the turned positions, whole FE rotor steps,
    fall on its nodes).
    At i = 0 it gives psi_d = psi_f times the n-slice skew factor of the
    fundamental."""
    offsets = slice_offsets_deg(skew_deg, slices)
    coarse = fmap
    fmap = band_limited(fmap)            # the turned positions read band-limited in theta
    I_d, I_q, TH = np.meshgrid(fmap.id_A, fmap.iq_A, fmap.theta_e_deg, indexing="ij")
    psi_d = np.zeros_like(I_d)
    psi_q = np.zeros_like(I_d)
    T = np.zeros_like(I_d)
    for delta in offsets:
        a = math.radians(p * delta)
        c, s = math.cos(a), math.sin(a)
        i_dk, i_qk = c * I_d + s * I_q, -s * I_d + c * I_q
        pd_k, pq_k, T_k = forward(fmap, i_dk, i_qk, TH + p * delta)
        psi_d += c * pd_k - s * pq_k
        psi_q += s * pd_k + c * pq_k
        T += T_k
    n = len(offsets)
    every = fmap.shape[2] // coarse.shape[2]         # back to the map's own positions
    return FluxMap(coarse.id_A, coarse.iq_A, coarse.theta_e_deg,
                   *(np.ascontiguousarray(a[:, :, ::every] / n) for a in (psi_d, psi_q, T)),
                   coarse.period_deg)
