"""Stability and performance map: discrete-time margins of both loops over a
(speed scale x current scale) grid, next to the simulated metrics.

Why it is cheap
---------------
Both gains of a PI scaled by the same factor scale its transfer function by
that factor: C(z) = Kp + Ki T/(z - 1) (or the other integrator forms of
:func:`spmsm.control.loops.pi_controller`) is linear in (Kp, Ki).  Hence, with the
base gains (the matched ones by default) written C_1:

* current loop: L_b(z) = b C_1,i(z) z^-d G(z) = b L_1(z) -- the loop gain at
  current scale b is the base loop gain times b (G is Eq. 12 with a ZOH);
* speed loop: the plant P_b(z) seen by the speed PI (closed current loop and
  the mechanics of Eq. 8 and 11, lifted to Tsw) depends on the current scale
  b only, and the controller is a C_1,w(z), so L_ab(z) = a C_1,w(z) P_b(z).

Per current scale the frequency responses of L_1 and of C_1,w P_b are
evaluated once (:func:`spmsm.control.loops.response`) on a dense logarithmic grid up
to the Nyquist frequency pi/T; the margins for every scale factor then follow
from arrays:

* gain crossover of k H(w): where |H| falls through 1/k (log-magnitude and
  unwrapped phase interpolated linearly in log w between grid points); the
  phase margin is 180 deg + arg H there, wrapped to (-180, 180], the least
  over all such crossings (as :func:`spmsm.control.loops.stability_margins`);
* phase crossovers (H real and negative, including Nyquist itself) do not
  move with k > 0, so the gain margin is GM_1 - 20 log10 k dB.

The closed-loop poles (roots of den + k num of the loop's transfer function)
give a linear stability flag too.  All of it is a linear model: limits,
anti-windup and the back-EMF are not in it; the simulation's ``status`` is
the nonlinear verdict.

Units: frequencies in rad/s, phase margins in degrees, gain margins in dB.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import control as ct
import numpy as np
import pandas as pd

from spmsm.control import loops
from spmsm.studies import tables as studies
from spmsm.control import tuning
from spmsm.model.parameters import PAPER, Parameters
from spmsm.sim.run import simulate_batch

N_GRID = 6000
"""Points of the logarithmic frequency grid, from 1e-6 Nyquist to Nyquist."""

MARGIN_COLUMNS = ("pm_current_deg", "gm_current_dB", "wc_current_rad_s",
                  "pm_speed_deg", "gm_speed_dB", "wc_speed_rad_s", "linear_stable")
"""The columns :func:`margin_map` adds to the sweep."""

EXTRA_METRICS = ("start_time_s", "iq_peak_A", "u_peak_V", "itae_load")
"""Simulated metrics the map carries beyond those of :func:`studies.sweep`."""


@dataclass(frozen=True)
class FrequencyResponse:
    """A unit-gain loop H on a grid: ``omega`` (rad/s, ascending, last point
    the Nyquist frequency), complex ``h``, and the numerator and denominator
    of H(z) (descending powers of z) for its closed-loop poles."""

    omega: np.ndarray
    h: np.ndarray
    num: np.ndarray
    den: np.ndarray


def frequency_response(open_loop, n_grid: int = N_GRID) -> FrequencyResponse:
    """Frequency response of a discrete loop gain from 1e-6 Nyquist up to and
    including the Nyquist frequency pi/T (rad/s).

    The system is first converted to a transfer function, whose evaluation
    on the unit circle is fast; for the loops of :mod:`spmsm.loops` it agrees
    with the state-space response to about 1e-6 relative.
    """
    tf = ct.tf(open_loop)
    w_nyq = loops.nyquist_frequency(tf)
    omega = np.geomspace(w_nyq * 1e-6, w_nyq, n_grid)
    num = np.atleast_1d(np.squeeze(np.asarray(tf.num[0][0], dtype=float)))
    den = np.atleast_1d(np.squeeze(np.asarray(tf.den[0][0], dtype=float)))
    return FrequencyResponse(omega, loops.response(tf, omega), num, den)


def margins_from_response(fr: FrequencyResponse, k: Sequence[float] | np.ndarray
                          ) -> dict[str, np.ndarray]:
    """Margins of the loops k H for every positive factor in ``k``, vectorised.

    Returns arrays (one entry per factor) ``pm_deg`` (least phase margin over
    the points where |k H| falls through 1; NaN if it never does),
    ``wc_rad_s`` (that crossover), ``gm_dB`` (least gain margin over the
    phase crossovers, +inf if none) and ``wp_rad_s``.  Same definitions as
    :func:`spmsm.control.loops.stability_margins`, with the root search replaced by
    linear interpolation on the grid.
    """
    k = np.atleast_1d(np.asarray(k, dtype=float))
    logw = np.log(fr.omega)
    logm = np.log(np.abs(fr.h))
    phase = np.unwrap(np.angle(fr.h))
    # --- gain crossovers: log|H| falls through level -log k
    level = -np.log(k)[:, None]                                  # (nk, 1)
    m0, m1 = logm[None, :-1], logm[None, 1:]
    cross = (m0 >= level) & (m1 < level)                         # (nk, nw-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(cross, (m0 - level) / (m0 - m1), 0.0)
    ph = phase[:-1] + t * (phase[1:] - phase[:-1])
    pm_all = np.degrees(ph) + 180.0
    pm_all = -((-pm_all + 180.0) % 360.0 - 180.0)                # wrap to (-180, 180]
    pm_all = np.where(cross, pm_all, np.inf)
    idx = np.argmin(pm_all, axis=1)
    rows = np.arange(len(k))
    has = cross.any(axis=1)
    pm = np.where(has, pm_all[rows, idx], np.nan)
    wc_all = np.exp(logw[:-1] + t * (logw[1:] - logw[:-1]))
    wc = np.where(has, wc_all[rows, idx], np.nan)
    # --- phase crossovers: Im H changes sign with Re H < 0, and Nyquist
    im = fr.h.imag
    cand_w, cand_mag = [], []
    for j in np.nonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0)[0]:
        s = im[j] / (im[j] - im[j + 1])
        re = fr.h.real[j] + s * (fr.h.real[j + 1] - fr.h.real[j])
        if re < 0.0:
            cand_w.append(math.exp(logw[j] + s * (logw[j + 1] - logw[j])))
            cand_mag.append(math.exp(logm[j] + s * (logm[j + 1] - logm[j])))
    last = fr.h[-1]
    if last.real < 0.0 and abs(last.imag) <= 1e-6 * abs(last):
        cand_w.append(float(fr.omega[-1]))
        cand_mag.append(float(abs(last)))
    if cand_w:
        g1 = -20.0 * np.log10(np.array(cand_mag))
        j = int(np.argmin(g1))
        gm = g1[j] - 20.0 * np.log10(k)
        wp = np.full(len(k), cand_w[j])
    else:
        gm = np.full(len(k), np.inf)
        wp = np.full(len(k), np.nan)
    return {"pm_deg": pm, "wc_rad_s": wc, "gm_dB": gm, "wp_rad_s": wp}


def closed_loop_stable(fr: FrequencyResponse, k: Sequence[float] | np.ndarray) -> np.ndarray:
    """Whether 1 + k H(z) = 0 has all roots strictly inside the unit circle,
    for each factor in ``k`` (roots of den + k num)."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    n = max(len(fr.num), len(fr.den))
    num = np.pad(fr.num, (n - len(fr.num), 0))
    den = np.pad(fr.den, (n - len(fr.den), 0))
    out = np.empty(len(k), dtype=bool)
    for i, ki in enumerate(k):
        out[i] = bool(np.all(np.abs(np.roots(den + ki * num)) < 1.0))
    return out


def margin_map(params: Parameters = PAPER, speed_scales: Sequence[float] = (1.0,),
               current_scales: Sequence[float] = (1.0,), base: tuning.Gains | None = None,
               n_grid: int = N_GRID) -> pd.DataFrame:
    """Margins of both loops on the grid ``speed_scales x current_scales``
    (same order as :func:`spmsm.studies.tables.sweep`: speed scale outer).

    Columns: ``speed_scale``, ``current_scale`` and :data:`MARGIN_COLUMNS`:
    phase margins (deg), gain margins (dB) and gain-crossover frequencies
    (rad/s) of the current loop (q axis) and of the speed loop (current loop
    closed), and ``linear_stable`` (all closed-loop poles of both loops
    inside the unit circle).  One response evaluation per current scale.
    """
    base = tuning.matched(params) if base is None else base
    a = np.asarray(speed_scales, dtype=float)
    b = np.asarray(current_scales, dtype=float)
    fr_i = frequency_response(loops.current_open_loop(params, base), n_grid)
    mi = margins_from_response(fr_i, b)
    stable_i = closed_loop_stable(fr_i, b)
    blocks = []
    for j, bj in enumerate(b):
        fr_w = frequency_response(loops.speed_open_loop(params, base.scaled(1.0, bj)), n_grid)
        mw = margins_from_response(fr_w, a)
        stable_w = closed_loop_stable(fr_w, a)
        blocks.append(pd.DataFrame({
            "speed_scale": a, "current_scale": bj,
            "pm_current_deg": mi["pm_deg"][j], "gm_current_dB": mi["gm_dB"][j],
            "wc_current_rad_s": mi["wc_rad_s"][j],
            "pm_speed_deg": mw["pm_deg"], "gm_speed_dB": mw["gm_dB"],
            "wc_speed_rad_s": mw["wc_rad_s"],
            "linear_stable": stable_w & stable_i[j],
            "_order": np.arange(len(a)) * len(b) + j}))
    out = pd.concat(blocks, ignore_index=True).sort_values("_order")
    return out.drop(columns="_order").reset_index(drop=True)


def gain_margins(params: Parameters, gains: tuning.Gains, n_grid: int = N_GRID) -> dict[str, float]:
    """The margin columns of :func:`margin_map` for one arbitrary gain set
    (any ratio Ki/Kp): phase margins deg, gain margins dB, crossovers rad/s,
    ``linear_stable``.  A few ms (two loop builds and two responses)."""
    fr_i = frequency_response(loops.current_open_loop(params, gains), n_grid)
    fr_w = frequency_response(loops.speed_open_loop(params, gains), n_grid)
    mi, mw = margins_from_response(fr_i, (1.0,)), margins_from_response(fr_w, (1.0,))
    stable = bool(closed_loop_stable(fr_i, (1.0,))[0] and closed_loop_stable(fr_w, (1.0,))[0])
    return {"pm_current_deg": float(mi["pm_deg"][0]), "gm_current_dB": float(mi["gm_dB"][0]),
            "wc_current_rad_s": float(mi["wc_rad_s"][0]),
            "pm_speed_deg": float(mw["pm_deg"][0]), "gm_speed_dB": float(mw["gm_dB"][0]),
            "wc_speed_rad_s": float(mw["wc_rad_s"][0]), "linear_stable": stable}


def simulated_grid(params: Parameters, speed_scales: Sequence[float],
                   current_scales: Sequence[float], base: tuning.Gains | None = None,
                   **scale) -> pd.DataFrame:
    """The rows of :func:`spmsm.studies.tables.sweep` (which carry every metric,
    :data:`EXTRA_METRICS` among them)."""
    return studies.sweep(params, [float(a) for a in speed_scales],
                         [float(b) for b in current_scales], base, **scale)


def stability_map(params: Parameters = PAPER, speed_scales: Sequence[float] = (1.0,),
                  current_scales: Sequence[float] = (1.0,), base: tuning.Gains | None = None,
                  n_grid: int = N_GRID, **scale) -> pd.DataFrame:
    """The sweep of :func:`spmsm.studies.tables.sweep` on the grid, with the extra
    metrics :data:`EXTRA_METRICS` and the margins :data:`MARGIN_COLUMNS`.

    ``stable`` is the simulation's (not ``unstable``); ``linear_stable`` and
    the margins are those of the linear discrete loops.  ``scale``: workers /
    scheduler / progress of :mod:`spmsm.scaleout` (never change a result).
    """
    sim = simulated_grid(params, speed_scales, current_scales, base, **scale)
    mm = margin_map(params, speed_scales, current_scales, base, n_grid)
    return pd.concat([sim, mm.drop(columns=["speed_scale", "current_scale"])], axis=1)


def summary(df: pd.DataFrame) -> dict[str, float]:
    """Counts and ranges of a :func:`stability_map`: points, shares stable in
    simulation / settled / linearly stable, and min/max of both phase
    margins (deg) over the grid and over the simulated-stable points."""
    st = df[df["stable"]]
    out: dict[str, float] = {
        "points": int(len(df)),
        "stable_share": float(df["stable"].mean()),
        "settled_share": float((df["status"] == "ok").mean()),
        "linear_stable_share": float(df["linear_stable"].mean()),
    }
    for col in ("pm_current_deg", "pm_speed_deg"):
        out[f"{col}_min"] = float(df[col].min())
        out[f"{col}_max"] = float(df[col].max())
        out[f"{col}_min_stable"] = float(st[col].min()) if len(st) else math.nan
    return out
