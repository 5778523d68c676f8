"""How the report shows numbers: the decimals per quantity, rounding to the
digits a method supports, reproduced-beside-paper tables, and a table
fitted to the book's text column.  The display names and units are
:mod:`spmsm.report.labels`, a chapter's parameter table
:mod:`spmsm.report.parameter_table`.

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
from spmsm.report.labels import LABELS, label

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


def supported_digits(rel_spread: float, most: int = 5) -> int:
    """The significant digits a result known to ``rel_spread`` (relative,
    e.g. the spread of an optimiser's seeds) supports: as many as keep the
    last digit's place at or above the spread, so that a change of the
    result by the spread moves the last digit by at most one (0.4 % -> 2,
    2.5e-5 -> 4); at least 1 and at most ``most`` (also for a spread of 0
    or NaN)."""
    if not (math.isfinite(rel_spread) and rel_spread > 0):
        return most
    return max(1, min(most, math.floor(-math.log10(rel_spread))))


def display_frame(df: pd.DataFrame, digits: int = 5) -> pd.DataFrame:
    """``df`` with every float rounded to ``digits`` significant digits, in
    columns of dtype object, so that rows of very different magnitude share
    a column and each value shows as it is."""
    return pd.DataFrame({c: pd.Series([rounded(v, digits) for v in df[c]], index=df.index,
                                      dtype=object) for c in df.columns})


def display_rows(df: pd.DataFrame, digits: int, by_row: dict | None = None) -> pd.DataFrame:
    """:func:`display_frame` with ``digits`` significant digits, and those of
    ``by_row`` (index label -> digits) for the rows it names."""
    out = display_frame(df, digits)
    for row, d in (by_row or {}).items():
        if row in out.index:
            out.loc[row] = [rounded(v, d) for v in df.loc[row]]
    return out


def display_columns(df: pd.DataFrame, digits: int, by_column: dict | None = None
                    ) -> pd.DataFrame:
    """:func:`display_frame` with ``digits`` significant digits, and those of
    ``by_column`` (column -> digits) for the columns it names."""
    out = display_frame(df, digits)
    for col, d in (by_column or {}).items():
        if col in out.columns:
            out[col] = pd.Series([rounded(v, d) for v in df[col]], index=df.index, dtype=object)
    return out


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


UNSTABLE_MS = "– (unstable)"
"""What a table shows for the sensitivity peak of an unstable loop: M_s is
the peak of |1/(1 + L)|, a robustness figure of a *stable* loop; for an
unstable one it says nothing."""


def verdict_frame(df: pd.DataFrame, digits: int = 2) -> pd.DataFrame:
    """A table of loop figures (columns ``pm_*``, ``gm_*``, ``ms_*``, e.g.
    :func:`spmsm.studies.gains_to_ship.preset_margins`) rounded to
    ``digits`` for display, with the sensitivity peak of an unstable loop
    (NaN) shown as :data:`UNSTABLE_MS` rather than as a number or a dash."""
    out = df.copy()
    for c in out.columns:
        if str(c).startswith("ms_"):
            out[c] = [UNSTABLE_MS if not np.isfinite(v) else round(float(v), digits) + 0.0
                      for v in out[c].astype(float)]
        elif pd.api.types.is_float_dtype(out[c]):
            out[c] = out[c].round(digits) + 0.0
    return out


_LOOP_FIELDS = ("design_crossover_rad_s", "crossover_rad_s", "phase_margin_deg",
                "gain_margin_dB", "phase_crossover_rad_s", "bandwidth_rad_s", "bandwidth_Hz",
                "resonance_peak_dB", "nyquist_rad_s", "stable")


# -- what a reader sees: text of values, deviations, wide tables -------------------
MS_NAMES = frozenset({"start_time_s", "recovery_time_s", "manual_recovery_s",
                      "matched_recovery_s"})
"""Quantities in s that are shown in ms in the book's tables (they are
ms-sized: a start-up of about 0.1 s, recoveries of 5-15 ms)."""

COMPARISON_KINDS = ("reproduced", "paper", "deviation (%)")
"""Second-level column headers of :func:`side_by_side`."""

DEVIATION_HEADER = "deviation"
"""Header of a deviation column as shown (the text carries "%" or "×")."""

TABLE_WIDTH_PX = 630
"""Width a displayed table may take: the text column of the HTML book is
676 CSS px at a 1280 px window; the estimate of :func:`table_width_px` is
rough, so :func:`split_wide` keeps each part 46 px below that."""


def deviation_text(d: float) -> str:
    """A deviation in % as a reader needs it: ``+0.05 %`` and ``-1.4 %``
    below 100 %, and above as the ratio reproduced / paper (``×22.6``,
    ``×1,246``), since a thousand-fold deviation printed in % to two decimals
    ("124465.92 %") means nothing more than its ratio.  NaN is ``–``."""
    if d is None or not np.isfinite(d):
        return "–"
    d = float(d)
    if d >= 100.0:
        ratio = 1.0 + d / 100.0
        return f"×{ratio:,.0f}" if ratio >= 100 else f"×{significant(ratio, 3):g}"
    if d <= -100.0:
        return f"{d:,.0f} %"
    k = 2 if abs(d) < 10 else 1
    text = f"{round(d, k) + 0.0:+.{k}f} %"
    return "0 %" if text.lstrip("+-").startswith("0.00 ") else text


def value_text(v, decimals: int | None = None) -> str:
    """One table value as text: a whole number without decimals ("2", not
    "2.000"), other floats rounded to ``decimals`` decimals without trailing
    zeros (or, without ``decimals``, as rounded upstream, in the shortest
    form), non-finite as ``–``; anything else ``str``."""
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if not isinstance(v, (float, np.floating)):
        return "–" if v is None else str(v)
    v = float(v)
    if not math.isfinite(v):
        return "–"
    if decimals is not None:
        text = f"{round(v, decimals) + 0.0:.{decimals}f}"
        return text.rstrip("0").rstrip(".") if "." in text else text
    if v == round(v) and abs(v) < 1e15:
        return str(int(round(v)))
    return repr(significant(v, 6) + 0.0)


_NAME_OF_LABEL = {**{text.lower(): name for name, text in LABELS.items()},
                  **{text: name for name, text in LABELS.items()}}


def _shown_quantity(header: str) -> tuple[str, float, int | None]:
    """The shown header, the factor and the decimals of a column header
    made by :func:`label` (times in s that are ms-sized become ms)."""
    name = _NAME_OF_LABEL.get(header)
    if name in MS_NAMES:
        return header.replace("(s)", "(ms)"), 1e3, max(DECIMALS.get(name, 5) - 3, 0)
    return header, 1.0, (DECIMALS.get(name) if name is not None else None)


def _is_deviation(header: object) -> bool:
    text = str(header).lower()
    return "deviation" in text and "%" in text


def _as_number(v) -> float:
    """A deviation given as a number or as text ("+0.05", "12.3 %")."""
    if isinstance(v, (bool, np.bool_)):
        return np.nan
    if isinstance(v, (int, float, np.number)):
        return float(v)
    try:
        return float(str(v).replace("%", "").replace(",", "").strip())
    except ValueError:
        return np.nan


def _column_text(values: pd.Series, kind: str | None, factor: float,
                 decimals: int | None) -> pd.Series:
    if kind is not None and kind.startswith("deviation"):
        return values.map(lambda d: deviation_text(_as_number(d)))
    def one(v):
        if factor != 1.0 and isinstance(v, (float, np.floating, int, np.integer)) \
                and not isinstance(v, (bool, np.bool_)):
            v = float(v) * factor
        if kind == "paper" or not isinstance(v, (float, np.floating)):
            return value_text(v)            # the paper's values as printed
        return value_text(v, decimals)
    return values.map(one)


def shown(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` as the book shows it: every value as text (:func:`value_text`),
    deviation columns (second-level ``deviation (%)`` of :func:`side_by_side`,
    or a column ``deviation (%)``) as :func:`deviation_text`, and the times of
    :data:`MS_NAMES` in ms.  The frame is for reading only: the CSV files keep
    the numbers."""
    out = {}
    two_level = isinstance(df.columns, pd.MultiIndex)
    for col in df.columns:
        head = col[0] if two_level else col
        kind = col[1] if two_level and len(col) > 1 else None
        if _is_deviation(head) or (kind is not None and _is_deviation(kind)):
            # the deviation in % of a quantity: as text that says what it means
            header = (str(head).replace(" (%)", "") if _is_deviation(head)
                      else _shown_quantity(str(head))[0])
            sub = [str(k).replace(" (%)", "") for k in col[1:]] if two_level else []
            new_col = (header, *sub) if two_level else header
            out[new_col] = _column_text(df[col], "deviation", 1.0, None)
            continue
        header, factor, decimals = _shown_quantity(str(head))
        new_col = (header, *col[1:]) if two_level else header
        out[new_col] = _column_text(df[col], kind, factor, decimals)
    res = pd.DataFrame(out, index=df.index)
    if two_level:
        res.columns = pd.MultiIndex.from_tuples(res.columns, names=df.columns.names)
    return res


def comparison_long(table: pd.DataFrame, row_name: str | None = None) -> pd.DataFrame:
    """A table of :func:`side_by_side` turned so that it fits the page: one
    row per (quantity, row of ``table``), the columns reproduced, paper and
    deviation (those present), in the text of :func:`shown`."""
    text = shown(table)
    quantities = list(dict.fromkeys(text.columns.get_level_values(0)))
    index_name = row_name or table.index.name or "row"
    long = pd.concat({q: text[q] for q in quantities}, names=["quantity", index_name])
    long.columns.name = None
    return long


def _text_px(s: object) -> float:
    """A number does not wrap; a text of several words may, onto two lines."""
    text = str(s)
    if " " in text.strip() and not _looks_numeric(text):
        longest = max(len(w) for w in text.split())
        return 8.8 * max(longest, math.ceil(len(text) / 2)) + 16.0
    return 8.8 * len(text) + 16.0


def _looks_numeric(text: str) -> bool:
    return not any(ch.isalpha() for ch in text.replace("e-", "").replace("e+", ""))


def _head_px(s: object) -> float:
    """A header may wrap onto two lines (at spaces), a value does not."""
    text = str(s)
    longest = max((len(w) for w in text.split()), default=0)
    return 9.4 * max(longest, math.ceil(len(text) / 2)) + 16.0


def table_width_px(df: pd.DataFrame) -> float:
    """Estimated width (CSS px) of ``df`` as the book renders it (16 px
    text): about 8.8 px per character of the widest value of each column, and
    9.4 px per character of a bold header, which may wrap onto two lines (so
    half its length, or its longest word), and 16 px padding per cell."""
    idx = df.index
    levels = [idx.get_level_values(i) for i in range(idx.nlevels)]
    names = list(idx.names)
    width = sum(max([_text_px(v) for v in lv] + [_head_px(n or "")]) for lv, n in zip(levels, names))
    if isinstance(df.columns, pd.MultiIndex):
        groups: dict = {}
        for col in df.columns:
            w = max([_text_px(v) for v in df[col]] + [_head_px(col[-1])])
            groups.setdefault(col[0], []).append(w)
        for head, ws in groups.items():
            width += max(sum(ws), _head_px(head))
    else:
        for col in df.columns:
            width += max([_text_px(v) for v in df[col]] + [_head_px(col)])
    return width


def split_wide(df: pd.DataFrame, width_px: float = TABLE_WIDTH_PX,
               index: bool = True) -> list[pd.DataFrame]:
    """``df`` in parts that each fit ``width_px`` (:func:`table_width_px`),
    every part with the full index; a two-level header is split between its
    first-level groups (within a group only if the group alone is too wide).
    A table that fits is one part.  ``index``:
    whether the index is shown (and takes width)."""
    if not index:
        width_px += table_width_px(df.iloc[:, :0])
    if table_width_px(df) <= width_px or df.shape[1] <= 1:
        return [df]
    if isinstance(df.columns, pd.MultiIndex):
        heads = list(dict.fromkeys(df.columns.get_level_values(0)))
        units = []
        for h in heads:
            group = [c for c in df.columns if c[0] == h]
            # a group too wide by itself is split too (its header repeats)
            units += [group] if table_width_px(df[group]) <= width_px else [[c] for c in group]
    else:
        units = [[c] for c in df.columns]
    parts, current = [], []
    for unit in units:
        trial = current + unit
        if current and table_width_px(df[trial]) > width_px:
            parts.append(df[current])
            current = list(unit)
        else:
            current = trial
    if current:
        parts.append(df[current])
    return parts


def show(obj, width_px: float = TABLE_WIDTH_PX) -> None:
    """Display a table the way the book shows tables: in the text of
    :func:`shown`, split by :func:`split_wide` so that no column scrolls off
    the page.  Anything that is not a DataFrame is displayed as it is."""
    from IPython.display import display

    if not isinstance(obj, pd.DataFrame):
        display(obj)
        return
    plain = isinstance(obj.index, pd.RangeIndex) and obj.index.name is None
    for part in split_wide(shown(obj), width_px, index=not plain):
        # whole texts: pandas cuts a cell at 50 characters by default
        with pd.option_context("display.max_colwidth", None):
            display(_NoIndex(part) if plain else part)


class _NoIndex:
    """A table shown without its row numbers (a 0, 1, 2, ... index says
    nothing and takes a column)."""

    def __init__(self, df: pd.DataFrame) -> None:
        self.df = df

    def _repr_html_(self) -> str:
        return self.df.to_html(index=False, classes="dataframe")

    def __repr__(self) -> str:
        return self.df.to_string(index=False)
