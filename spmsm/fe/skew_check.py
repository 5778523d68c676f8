"""Rotor skew in the FE check: the FE model's multi-slice
solution beside what the skew factors predict from the unskewed solution.

The unskewed check (:func:`spmsm.fe.study.run_fe`) gives the no-load phase
back-EMF over one electrical period, the cogging torque over one cogging
period and the torque at the rated current.  A skewed rotor in n slices is
n unskewed machines turned by the offsets o_k (:mod:`spmsm.fe.skew`), so a
harmonic of nu cycles per mechanical turn is multiplied by the slice factor
k_sk,n(nu) = (1/n) sum_k cos(nu o_k), and by sin(x)/x, x = nu alpha / 2,
for a continuous skew alpha (the textbook factor):

* back-EMF: the phase EMF's electrical harmonic h has nu = h p, so
  E1 -> k(p) E1 and the THD follows from every harmonic scaled by its own
  factor;
* cogging: its line m of one cogging period has nu = m lcm(Q, 2p); for a
  skew of one cogging period every line has k_sk = 0 (continuous skew: no
  cogging) and k_sk,n = 0 except every n-th (the slices keep those);
* torque at the rated current: each slice sees the current turned by
  -p o_k against its own rotor, so the mean torque of an SPMSM falls by the
  fundamental's factor k(p).  The ripple under load has no such single
  factor (the slices see the slot harmonics at other current angles) and is
  given from the FE only.

:func:`skew_comparison` puts the two FE results and the two predictions side
by side; at no load the n-slice prediction is an identity of the model (the
FE's slices are the unskewed machine turned by whole rotor steps), so the
FE and it agree to the solver's tolerance, and any difference would be a
defect of the multi-slice code.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from spmsm.fe.skew import skew_factor, skew_factor_slices

QUANTITIES = {
    "E1_rms_V": "back-EMF fundamental at rated speed (V rms)",
    "emf_thd_pct": "back-EMF THD (%)",
    "cogging_pp_Nm": "cogging torque p-p (N m)",
    "torque_rated_Nm": "mean torque at rated current (N m)",
    "ripple_rated_pct": "torque ripple at rated current, p-p / mean (%)",
}
"""The rows of :func:`skew_comparison`: key of
:attr:`spmsm.fe.study.FEResult.scalars` -> label with its unit."""


def _factors(orders: np.ndarray, skew_deg: float, slices: int) -> tuple[np.ndarray, np.ndarray]:
    """(n-slice, continuous) skew factors of harmonics of ``orders`` cycles
    per mechanical turn."""
    a = math.radians(skew_deg)
    return (np.asarray(skew_factor_slices(orders, a, slices), float),
            np.asarray(skew_factor(orders, a), float))


def predicted_emf(e_a: np.ndarray, p: int, skew_deg: float, slices: int
                  ) -> dict[str, tuple[float, float]]:
    """From the unskewed phase EMF ``e_a`` (V, samples over one electrical
    period), with every harmonic h scaled by its factor (nu = h p): the
    fundamental's rms (V) and the THD (%), each as (n-slice, continuous)."""
    S = len(e_a)
    amp = 2 * np.abs(np.fft.rfft(np.asarray(e_a, float))) / S
    h = np.arange(len(amp))
    out = {}
    for name, k in zip(("slices", "continuous"), _factors(h * p, skew_deg, slices)):
        a = amp * np.abs(k)
        out[name] = (float(a[1] / math.sqrt(2)),
                     float(100 * math.sqrt(float(np.sum(a[2:] ** 2))) / a[1]))
    return {"E1_rms_V": (out["slices"][0], out["continuous"][0]),
            "emf_thd_pct": (out["slices"][1], out["continuous"][1])}


def predicted_cogging(torque_Nm: np.ndarray, per_turn: int, skew_deg: float, slices: int
                      ) -> tuple[np.ndarray, np.ndarray]:
    """From the unskewed cogging ``torque_Nm`` (N m, samples over one cogging
    period, ``per_turn`` periods per mechanical turn), with every line m
    scaled by its factor (nu = m ``per_turn``; the mean kept): the skewed
    cogging on the same angles (N m), (n-slice, continuous)."""
    T = np.asarray(torque_Nm, float)
    spec = np.fft.rfft(T)
    m = np.arange(len(spec))
    out = []
    for k in _factors(m * per_turn, skew_deg, slices):
        k = k.copy()
        k[0] = 1.0
        out.append(np.fft.irfft(spec * k, len(T)))
    return out[0], out[1]


def skew_comparison(flat, skewed, p: int, slots: int) -> pd.DataFrame:
    """The FE check without skew (``flat``) and with it (``skewed``), both
    :class:`~spmsm.fe.study.FEResult` of the same motor and FE inputs but the
    skew, for a machine of ``p`` pole pairs and ``slots`` slots.

    One row per :data:`QUANTITIES` (index: its label), columns ``no skew``
    and ``skewed (FE)`` (the FE's numbers), ``predicted, slices`` and
    ``predicted, continuous`` (the unskewed FE's with each harmonic times
    its n-slice or continuous skew factor; NaN for the ripple under load),
    and ``fe_vs_slices_pct`` (the FE against the n-slice prediction, %).
    ``attrs``: ``skew_deg``, ``slices``, ``k1_slices``, ``k1_continuous``
    (the fundamental's factors) and ``kept_cogging_lines`` (the lines of the
    cogging, in multiples of its fundamental up to the 12th, that the slices
    keep with a factor above 0.5)."""
    skew_deg = float(skewed.inputs["skew_deg"])
    slices = int(skewed.inputs["skew_slices"])
    if float(flat.inputs["skew_deg"]) != 0.0 or skew_deg <= 0:
        raise ValueError("skew_comparison: 'flat' must be the unskewed check and 'skewed' a "
                         f"skewed one (got skew_deg {flat.inputs['skew_deg']} and {skew_deg})")
    per_turn = math.lcm(int(slots), 2 * p)
    emf = predicted_emf(flat.emf["e_a"], p, skew_deg, slices)
    cog = tuple(float(np.ptp(c)) for c in
                predicted_cogging(flat.cog["torque_Nm"], per_turn, skew_deg, slices))
    k1 = _factors(np.array([p]), skew_deg, slices)
    T0 = flat.scalars["torque_rated_Nm"]
    pred = {**emf, "cogging_pp_Nm": cog,
            "torque_rated_Nm": (T0 * float(k1[0][0]), T0 * float(k1[1][0])),
            "ripple_rated_pct": (math.nan, math.nan)}
    rows = []
    for key, label in QUANTITIES.items():
        fe_sk = float(skewed.scalars[key])
        ps, pc = pred[key]
        rows.append({"quantity": label, "no skew": float(flat.scalars[key]),
                     "skewed (FE)": fe_sk, "predicted, slices": ps,
                     "predicted, continuous": pc,
                     "fe_vs_slices_pct": 100 * (fe_sk - ps) / abs(ps) if ps else math.nan})
    out = pd.DataFrame(rows).set_index("quantity")
    lines = np.arange(1, 13)
    k_lines = _factors(lines * per_turn, skew_deg, slices)[0]
    out.attrs = {"skew_deg": skew_deg, "slices": slices, "k1_slices": float(k1[0][0]),
                 "k1_continuous": float(k1[1][0]),
                 "kept_cogging_lines": [int(m) for m in lines[np.abs(k_lines) > 0.5]]}
    return out


__all__ = ["QUANTITIES", "predicted_emf", "predicted_cogging", "skew_comparison"]
