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
evaluated once on a dense logarithmic grid up to the Nyquist frequency pi/T;
the margins for every scale factor then follow from arrays, by the one
margins routine of the project
(:func:`spmsm.control.margins.margins_from_response`).

The closed-loop poles (roots of den + k num of the loop's transfer function)
give a linear stability flag too.  All of it is a linear model: limits,
anti-windup and the back-EMF are not in it; the simulation's ``status`` is
the nonlinear verdict.

Units: frequencies in rad/s, phase margins in degrees, gain margins in dB.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import pandas as pd

from spmsm.control import loops
from spmsm.control.margins import (N_GRID, closed_loop_stable, frequency_response,
                                   margins_from_response)
from spmsm.studies import tables
from spmsm.control import tuning
from spmsm.model.parameters import PAPER, Parameters
from spmsm.sim import status

MARGIN_COLUMNS = ("pm_current_deg", "gm_current_dB", "wc_current_rad_s", "ms_current",
                  "pm_speed_deg", "gm_speed_dB", "wc_speed_rad_s", "ms_speed", "linear_stable")
"""The columns :func:`margin_map` adds to the sweep."""

EXTRA_METRICS = ("start_time_s", "iq_peak_A", "u_peak_V", "itae_load")
"""Simulated metrics the map carries beyond those of :func:`tables.sweep`."""


def margin_map(params: Parameters = PAPER, speed_scales: Sequence[float] = (1.0,),
               current_scales: Sequence[float] = (1.0,), base: tuning.Gains | None = None,
               n_grid: int = N_GRID) -> pd.DataFrame:
    """Margins of both loops on the grid ``speed_scales x current_scales``
    (same order as :func:`spmsm.studies.tables.sweep`: speed scale outer).

    Columns: ``speed_scale``, ``current_scale`` and :data:`MARGIN_COLUMNS`:
    phase margins (deg), gain margins (dB), gain-crossover frequencies
    (rad/s) and sensitivity peaks M_s of the current loop (q axis) and of the
    speed loop (current loop closed), and ``linear_stable`` (all closed-loop poles of both loops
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
            "wc_current_rad_s": mi["wc_rad_s"][j], "ms_current": mi["ms"][j],
            "pm_speed_deg": mw["pm_deg"], "gm_speed_dB": mw["gm_dB"],
            "wc_speed_rad_s": mw["wc_rad_s"], "ms_speed": mw["ms"],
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
            "wc_current_rad_s": float(mi["wc_rad_s"][0]), "ms_current": float(mi["ms"][0]),
            "pm_speed_deg": float(mw["pm_deg"][0]), "gm_speed_dB": float(mw["gm_dB"][0]),
            "wc_speed_rad_s": float(mw["wc_rad_s"][0]), "ms_speed": float(mw["ms"][0]),
            "linear_stable": stable}


def simulated_grid(params: Parameters, speed_scales: Sequence[float],
                   current_scales: Sequence[float], base: tuning.Gains | None = None,
                   **scale) -> pd.DataFrame:
    """The rows of :func:`spmsm.studies.tables.sweep` (which carry every metric,
    :data:`EXTRA_METRICS` among them)."""
    return tables.sweep(params, [float(a) for a in speed_scales],
                         [float(b) for b in current_scales], base, **scale)


def stability_map(params: Parameters = PAPER, speed_scales: Sequence[float] = (1.0,),
                  current_scales: Sequence[float] = (1.0,), base: tuning.Gains | None = None,
                  n_grid: int = N_GRID, **scale) -> pd.DataFrame:
    """The sweep of :func:`spmsm.studies.tables.sweep` on the grid, with the extra
    metrics :data:`EXTRA_METRICS` and the margins :data:`MARGIN_COLUMNS`.

    ``stable`` is the simulation's (not ``unstable``); ``linear_stable`` and
    the margins are those of the linear discrete loops.  ``scale``: workers /
    scheduler / progress of :mod:`spmsm.sim.scaleout` (never change a result).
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
        "settled_share": float(status.is_valid(df["status"]).mean()),
        "linear_stable_share": float(df["linear_stable"].mean()),
    }
    for col in ("pm_current_deg", "pm_speed_deg"):
        out[f"{col}_min"] = float(df[col].min())
        out[f"{col}_max"] = float(df[col].max())
        out[f"{col}_min_stable"] = float(st[col].min()) if len(st) else math.nan
    return out
