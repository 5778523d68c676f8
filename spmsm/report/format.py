"""How the report shows numbers: the one table of display names with units,
the decimals per quantity, rounding, and reproduced-beside-paper tables.

Nothing here computes a result; everything takes frames of
:mod:`spmsm.studies` or :mod:`spmsm.sim` and returns frames to display.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np
import pandas as pd

from spmsm.model.parameters import PAPER, Parameters
from spmsm.paper.compare import deviation_pct

# -- names, colours, units ------------------------------------------------------
SCHEME_LABELS = {
    "manual": "Manual PI",
    "matched": "Parameter-matched PI",
    "optimized": "Matched + local optimisation",
}
SCHEME_COLORS = {"manual": "#d62728", "matched": "#1f77b4", "optimized": "#2ca02c"}

LABELS = {
    "start_time_s": "Start time (s)",
    "overshoot_pct": "Overshoot (%)",
    "load_drop_rpm": "Load drop (r/min)",
    "recovery_time_s": "Recovery time (s)",
    "iq_error_A": "i_q error (A)",
    "manual_drop_rpm": "Manual PI drop (r/min)",
    "matched_drop_rpm": "Matched PI drop (r/min)",
    "manual_recovery_s": "Manual PI recovery (s)",
    "matched_recovery_s": "Matched PI recovery (s)",
    "Kpi": "Kpi (V/A)",
    "Kii": "Kii (V/(A s))",
    "Kpw": "Kpw (A s/rad)",
    "Kiw": "Kiw (A/rad)",
    "F": "F (Eq. 14)",
    "speed_scale": "Speed-loop scale (x matched)",
    "current_scale": "Current-loop scale (x matched)",
    # beyond the paper's metrics
    "iq_peak_A": "Peak |i_q| (A)",
    "u_peak_V": "Peak voltage |u| (V)",
    "itae_load": "ITAE, load window (r/min s^2)",
    "current_ratio": "Current-loop Ki/Kp ratio (x matched)",
    "speed_ratio": "Speed-loop Ki/Kp ratio (x matched)",
    "pm_current_deg": "Phase margin, current loop (deg)",
    "pm_speed_deg": "Phase margin, speed loop (deg)",
    "gm_current_dB": "Gain margin, current loop (dB)",
    "gm_speed_dB": "Gain margin, speed loop (dB)",
    "wc_current_rad_s": "Crossover, current loop (rad/s)",
    "wc_speed_rad_s": "Crossover, speed loop (rad/s)",
    "linear_stable": "Linearly stable",
    "feasible": "Meets the constraints",
    "status": "Status",
    "Rs": "Rs factor", "Ldq": "Ldq factor", "psi_f": "psi_f factor", "J": "J factor",
    # loop figures (fields of spmsm.control.loops.LoopMargins)
    "design_crossover_rad_s": "design crossover (rad/s)",
    "crossover_rad_s": "crossover (rad/s)",
    "phase_margin_deg": "phase margin (deg)",
    "gain_margin_dB": "gain margin (dB)",
    "phase_crossover_rad_s": "phase crossover (rad/s)",
    "bandwidth_rad_s": "-3 dB bandwidth (rad/s)",
    "bandwidth_Hz": "-3 dB bandwidth (Hz)",
    "resonance_peak_dB": "closed-loop peak (dB)",
    "nyquist_rad_s": "Nyquist (rad/s)",
    "stable": "stable",
}
"""Display header (with unit) of each column name used by the package: the
one label table of the report."""

QUANTITY_LABELS = LABELS

DECIMALS = {
    "start_time_s": 5, "overshoot_pct": 3, "load_drop_rpm": 2,
    "recovery_time_s": 5, "iq_error_A": 5,
    "manual_drop_rpm": 2, "matched_drop_rpm": 2,
    "manual_recovery_s": 5, "matched_recovery_s": 5,
    "Kpi": 2, "Kii": 1, "Kpw": 4, "Kiw": 2, "F": 4,
    "speed_scale": 2, "current_scale": 2,
}
"""Decimals shown per quantity: as many as the paper prints (or one more)."""

DEVIATION_DECIMALS = 2


MARGIN_DIGITS = {"phase_margin_deg": 1, "gain_margin_dB": 2, "resonance_peak_dB": 2,
                 "bandwidth_Hz": 1}
"""Decimals of the loop figures (frequencies in rad/s to whole numbers)."""


def label(name: str) -> str:
    """Display header of a column name (the name itself if unknown)."""
    return QUANTITY_LABELS.get(name, name)


def significant(x: float, digits: int = 5) -> float:
    """``x`` rounded to ``digits`` significant digits (NaN stays NaN)."""
    if x is None or not np.isfinite(x) or x == 0:
        return x
    return float(f"{x:.{digits}g}")


# -- tables ----------------------------------------------------------------
def parameter_differences(params: Parameters, reference: Parameters = PAPER) -> pd.DataFrame:
    """The parameters whose value differs from ``reference`` (the paper's):
    one row each, columns ``paper`` and ``used`` (empty if none differ)."""
    ours, theirs = params.flat(), reference.flat()
    rows = [(k, theirs[k], ours[k]) for k in ours if ours[k] != theirs[k]]
    return pd.DataFrame(rows, columns=["parameter", "paper", "used"]).set_index("parameter")


# -- comparison tables -----------------------------------------------------------------
def side_by_side(reproduced: pd.DataFrame, paper: pd.DataFrame,
                 columns: Sequence[str] | None = None, rounded: bool = True
                 ) -> pd.DataFrame:
    """Reproduced, paper and deviation (%) of each quantity, side by side.

    Rows: the paper's index.  Columns: a two-level index
    (quantity header with unit, ``reproduced`` / ``paper`` / ``deviation (%)``).
    With ``rounded`` the reproduced values get the decimals of
    :data:`DECIMALS` and the deviation two; the paper's values stay as printed.
    """
    columns = list(paper.columns if columns is None else columns)
    ours = reproduced.reindex(paper.index)
    parts = {}
    for col in columns:
        r = ours[col].astype(float)
        p = paper[col].astype(float)
        d = deviation_pct(r, p)
        if rounded:
            k = DECIMALS.get(col, 4)
            r, d = r.round(k), d.round(DEVIATION_DECIMALS) + 0.0  # no "-0.00"
        parts[(label(col), "reproduced")] = r
        parts[(label(col), "paper")] = p
        parts[(label(col), "deviation (%)")] = d
    out = pd.DataFrame(parts)
    out.columns = pd.MultiIndex.from_tuples(out.columns)
    return out


def flat_columns(df: pd.DataFrame) -> pd.DataFrame:
    """A copy whose two-level column headers are joined ("Overshoot (%): paper")
    — the form written to CSV."""
    out = df.copy()
    if isinstance(out.columns, pd.MultiIndex):
        out.columns = [": ".join(str(c) for c in col) for col in out.columns]
    return out


def rounded(value, digits: int = 5):
    """A float rounded to ``digits`` significant digits (``-0.0`` as ``0.0``);
    integers, booleans, strings and non-finite values unchanged: for tables
    whose rows mix magnitudes."""
    if isinstance(value, (bool, np.bool_, int, np.integer)) or not isinstance(
            value, (float, np.floating)):
        return value
    v = float(value)
    if not math.isfinite(v):
        return v
    return significant(v, digits) + 0.0


def display_frame(df: pd.DataFrame, digits: int = 5) -> pd.DataFrame:
    """``df`` with every float rounded to ``digits`` significant digits, in
    columns of dtype object, so that rows of very different magnitude share
    a column and each value shows as it is."""
    return pd.DataFrame({c: pd.Series([rounded(v, digits) for v in df[c]], index=df.index,
                                      dtype=object) for c in df.columns})


def rounded_frame(df: pd.DataFrame, digits: int | dict = 2) -> pd.DataFrame:
    """``df`` rounded to ``digits`` decimals, with negative zeros turned into
    zeros (so that a text comparison of outputs is stable)."""
    out = df.round(digits)
    num = out.select_dtypes("number").columns
    out[num] = out[num] + 0.0
    return out


def margins_display(df: pd.DataFrame, columns: Sequence[str] | None = None) -> pd.DataFrame:
    """A frame of loop figures (fields of :class:`spmsm.control.loops.LoopMargins`)
    rounded for display (frequencies to 1 rad/s, margins to 0.1 deg /
    0.01 dB) with unit-bearing headers."""
    cols = list(columns) if columns is not None else [
        c for c in LABELS if c in df.columns and c in _LOOP_FIELDS]
    out = df[cols].copy()
    for c in cols:
        if c != "stable":
            out[c] = out[c].astype(float).round(MARGIN_DIGITS.get(c, 0)) + 0.0
    return out.rename(columns=LABELS)


_LOOP_FIELDS = ("design_crossover_rad_s", "crossover_rad_s", "phase_margin_deg",
                "gain_margin_dB", "phase_crossover_rad_s", "bandwidth_rad_s", "bandwidth_Hz",
                "resonance_peak_dB", "nyquist_rad_s", "stable")
