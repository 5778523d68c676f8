"""Figures and display tables of the chapter "Beyond the paper's grid".

Every plotting function takes DataFrames (of :mod:`spmsm.studies.stability_map`,
:mod:`spmsm.studies.optimize` or :mod:`spmsm.studies.robustness`) and returns a
:class:`matplotlib.figure.Figure`; none of them shows, saves or simulates
anything (same conventions as :mod:`spmsm.report.figures`).

* :func:`map_heatmaps` -- F, load drop and overshoot over a (speed scale x
  current scale) map, with the simulated stability boundary, phase-margin
  contours of both loops and the paper's 9 x 5 grid as a rectangle;
* :func:`pareto_figure` -- load drop against overshoot of the points that
  meet the constraints, coloured by the peak q-axis current, the Pareto
  front, the optima and the paper's chosen point;
* :func:`montecarlo_histograms` -- distributions of load drop and recovery
  time per scheme, with the nominal value and the paper's value.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib import patheffects
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from spmsm.paper import inputs
from spmsm.sim import status
from spmsm.report import figures
from spmsm.report.format import display_frame, rounded  # noqa: F401
from spmsm.report.labels import LABELS, label  # noqa: F401
from spmsm.paper import printed as reference
from spmsm.studies.pareto import PARETO_COLUMNS, pareto_front

MAP_PANELS = (
    ("F", "score F (Eq. 14, dimensionless)", "F (Eq. 14)"),
    ("load_drop_rpm", r"load drop $\Delta n_{load}$ (r/min)", "Load drop"),
    ("overshoot_pct", r"overshoot $M_p$ (%)", "Overshoot"),
)
"""(column, colour-bar label with unit, title) per panel."""

COLOUR_PERCENTILE = 90.0
"""The map's colours saturate at this percentile of each quantity (the few
very slow speed loops at the map's left edge would flatten the rest)."""

_OUTLINE = [patheffects.withStroke(linewidth=3.0, foreground="k")]

SPEED_AXIS = "speed-loop gain scale a (× matched Kpw, Kiw)"
CURRENT_AXIS = "current-loop gain scale b (× matched Kpi, Kii)"
PAPER_GRID_LABEL = "paper's 9×5 grid"


# -- the map ----------------------------------------------------------------------
def map_grid(df: pd.DataFrame, value: str) -> pd.DataFrame:
    """``value`` of a map as a grid: rows current scale, columns speed scale."""
    return df.pivot(index="current_scale", columns="speed_scale", values=value)


def cell_edges(values: np.ndarray, log: bool = False) -> np.ndarray:
    """Cell edges around grid centres: midpoints, or geometric midpoints
    with ``log``; the outer edges mirror the inner ones."""
    v = np.asarray(values, dtype=float)
    v = np.log(v) if log else v
    if len(v) == 1:
        e = np.array([v[0] - 0.05, v[0] + 0.05])
    else:
        mid = (v[1:] + v[:-1]) / 2
        e = np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])
    return np.exp(e) if log else e


def paper_grid_rectangle(speed_scales: Sequence[float] = inputs.SWEEP_SPEED_SCALES,
                         current_scales: Sequence[float] = inputs.SWEEP_CURRENT_SCALES,
                         **style) -> Rectangle:
    """The paper's sweep grid as a rectangle from its least to its greatest
    scales (0.6-1.4 x 0.8-1.2), labelled :data:`PAPER_GRID_LABEL`."""
    x0, x1 = min(speed_scales), max(speed_scales)
    y0, y1 = min(current_scales), max(current_scales)
    kw = dict(fill=False, edgecolor="red", linewidth=1.8, label=PAPER_GRID_LABEL, zorder=4)
    kw.update(style)
    return Rectangle((x0, y0), x1 - x0, y1 - y0, **kw)


def _levels_in(grid: np.ndarray, levels: Sequence[float]) -> list[float]:
    """The contour levels inside the range of the grid's finite values (so
    that matplotlib finds every level it is given)."""
    v = grid[np.isfinite(grid)]
    if v.size == 0:
        return []
    return [lv for lv in levels if v.min() < lv < v.max()]


def map_heatmaps(df: pd.DataFrame, pm_levels: Sequence[float] = (30.0, 45.0),
                 paper_grid: tuple[Sequence[float], Sequence[float]] | None = (
                     inputs.SWEEP_SPEED_SCALES, inputs.SWEEP_CURRENT_SCALES),
                 log_axes: bool = False) -> Figure:
    """F, load drop and overshoot over a :func:`spmsm.studies.stability_map.stability_map`.

    One panel per quantity of :data:`MAP_PANELS`, speed-loop scale on x and
    current-loop scale on y (both logarithmic); points that did not settle
    are blank.  On every panel: the simulation's stability boundary (contour
    of ``stable``, black), the ``pm_levels`` contours (deg) of the speed
    loop's phase margin (white) and of the current loop's (cyan; it depends
    on the current scale only, so it is a horizontal line) where they lie
    inside the map, and ``paper_grid`` (speed scales, current scales) as a
    red rectangle.  Colours run from the least value to the
    :data:`COLOUR_PERCENTILE` percentile (the colour bar's arrow).
    """
    xs = np.sort(df["speed_scale"].unique())
    ys = np.sort(df["current_scale"].unique())
    xe, ye = cell_edges(xs, log_axes), cell_edges(ys, log_axes)
    stable = map_grid(df.assign(stable=df["stable"].astype(float)), "stable").to_numpy()
    pm_w = map_grid(df, "pm_speed_deg").to_numpy(dtype=float)
    pm_i = map_grid(df, "pm_current_deg").to_numpy(dtype=float)
    settled = status.is_valid(df["status"])
    styles = ("--", ":", "-.", (0, (5, 1, 1, 1)))
    fig = plt.figure(figsize=(figures.FIGURE_WIDTH_IN, 3.6 * len(MAP_PANELS) + 1.2),
                     layout="constrained")
    axes = fig.subplots(len(MAP_PANELS), 1)
    handles: list = []
    for k, (ax, (col, cbar_label, title)) in enumerate(zip(axes, MAP_PANELS)):
        z = map_grid(df.assign(**{col: df[col].where(settled)}), col).to_numpy(dtype=float)
        fin = z[np.isfinite(z)]
        vmin, vmax = ((float(fin.min()), float(np.percentile(fin, COLOUR_PERCENTILE)))
                      if fin.size else (None, None))
        mesh = ax.pcolormesh(xe, ye, z, cmap="viridis_r", vmin=vmin, vmax=vmax, shading="flat")
        fig.colorbar(mesh, ax=ax, label=cbar_label, location="right", pad=0.02,
                     extend="max")
        if 0.0 < np.nanmean(stable) < 1.0:
            ax.contour(xs, ys, stable, levels=[0.5], colors="k", linewidths=2.0)
            if k == 0:
                handles.append(Line2D([], [], color="k", lw=2.0,
                                      label="stability boundary (simulation)"))
        for lv, ls in zip(pm_levels, styles):
            if _levels_in(pm_w, [lv]):
                cs = ax.contour(xs, ys, np.nan_to_num(pm_w, nan=-180.0), levels=[lv],
                                colors="w", linestyles=[ls], linewidths=1.4)
                cs.set_path_effects(_OUTLINE)
                if k == 0:
                    handles.append(Line2D([], [], color="w", ls=ls, lw=1.4,
                                          path_effects=_OUTLINE,
                                          label=f"speed-loop PM = {lv:g}°"))
            if _levels_in(pm_i, [lv]):
                cs = ax.contour(xs, ys, pm_i, levels=[lv], colors="c", linestyles=[ls],
                                linewidths=1.4)
                cs.set_path_effects(_OUTLINE)
                if k == 0:
                    handles.append(Line2D([], [], color="c", ls=ls, lw=1.4,
                                          path_effects=_OUTLINE, label=f"current-loop PM = {lv:g}°"))
        if paper_grid is not None:
            ax.add_patch(paper_grid_rectangle(*paper_grid))
            if k == 0:
                handles.append(Patch(fill=False, edgecolor="red", lw=1.8,
                                     label=PAPER_GRID_LABEL))
        if log_axes:
            ax.set_xscale("log")
            ax.set_yscale("log")
            ticks_x = [t for t in (0.2, 0.5, 1, 2, 4) if xe[0] <= t <= xe[-1]]
            ticks_y = [t for t in (0.4, 0.6, 1, 1.5, 2, 3) if ye[0] <= t <= ye[-1]]
            ax.set_xticks(ticks_x, [f"{t:g}" for t in ticks_x])
            ax.set_xticks([], minor=True)
            ax.set_yticks(ticks_y, [f"{t:g}" for t in ticks_y])
            ax.set_yticks([], minor=True)
        ax.set_xlim(xe[0], xe[-1])
        ax.set_ylim(ye[0], ye[-1])
        ax.set_xlabel(SPEED_AXIS)
        ax.set_ylabel(CURRENT_AXIS)
        ax.set_title(title)
        ax.set_facecolor("0.85")
    handles.append(Patch(color="0.85", label="did not settle (blank)"))
    fig.legend(handles=handles, loc="outside upper center", ncol=2, frameon=False)
    return fig


# -- the Pareto front ---------------------------------------------------------------
OPTIMUM_MARKERS = ("*", "P", "D", "X")


def pareto_figure(points: pd.DataFrame, optima: Mapping[str, Mapping] | None = None,
                  paper_point: Mapping | None = None,
                  front: pd.DataFrame | None = None,
                  paper_label: str = "paper's choice (Table 4 optimised)") -> Figure:
    """Load drop against overshoot of ``points`` (rows with the columns of
    :data:`spmsm.studies.optimize.PARETO_COLUMNS`, e.g. the map's points that meet
    the constraints), coloured by the peak q-axis current.

    The non-dominated points in (load drop, overshoot, peak current) --
    ``front``, or :func:`spmsm.studies.pareto.pareto_front` of ``points`` -- are
    drawn with a black edge; each of ``optima`` (label -> row) is a large
    marker with that label, ``paper_point`` (a row) a red ring.  The axes
    cover the front and the marked points; points outside are clipped.
    """
    drop, over, peak = PARETO_COLUMNS
    front = pareto_front(points) if front is None else front
    marked = list((optima or {}).values()) + ([paper_point] if paper_point is not None else [])
    fig = plt.figure(figsize=(figures.FIGURE_WIDTH_IN, 5.6), layout="constrained")
    ax = fig.subplots()
    allpk = pd.concat([points[peak], front[peak],
                       pd.Series([float(m[peak]) for m in marked], dtype=float)])
    norm = plt.Normalize(vmin=float(allpk.min()), vmax=float(allpk.max()))
    sc = ax.scatter(points[drop], points[over], c=points[peak], cmap="plasma", norm=norm,
                    s=10, alpha=0.45, linewidths=0, label="meets the constraints")
    ax.scatter(front[drop], front[over], c=front[peak], cmap="plasma", norm=norm, s=28,
               edgecolors="k", linewidths=0.7, label="Pareto front (drop, overshoot, peak i_q)")
    fig.colorbar(sc, ax=ax, label=r"peak q-axis current $|i_q|_{max}$ (A)")
    for k, ((name, row), mk) in enumerate(zip((optima or {}).items(), OPTIMUM_MARKERS)):
        xy = (float(row[drop]), float(row[over]))
        ax.plot([xy[0]], [xy[1]], ls="none", marker=mk, ms=17 - 4 * k,
                mfc=plt.get_cmap("plasma")(norm(float(row[peak]))), mec="k", mew=1.3,
                label=name, zorder=5 + k)
        ax.annotate(name, xy, xytext=(40, -22 + 30 * k), textcoords="offset points",
                    fontsize=figures.MIN_FONT_PT, va="center",
                    arrowprops=dict(arrowstyle="-", color="k", lw=0.8, shrinkB=8))
    if paper_point is not None:
        ax.plot([float(paper_point[drop])], [float(paper_point[over])], ls="none",
                marker="o", ms=18, mfc="none", mec="r", mew=2.2,
                label=paper_label, zorder=6)
    # show the front and the marked points, with a margin
    xs = np.concatenate([front[drop].to_numpy(float), [float(m[drop]) for m in marked]])
    ys = np.concatenate([front[over].to_numpy(float), [float(m[over]) for m in marked]])
    dx, dy = np.ptp(xs) or 1.0, np.ptp(ys) or 0.1
    ax.set_xlim(xs.min() - 0.15 * dx, xs.max() + 0.6 * dx)
    ax.set_ylim(ys.min() - 0.15 * dy, ys.max() + 0.6 * dy)
    ax.set_xlabel(r"load drop $\Delta n_{load}$ (r/min)")
    ax.set_ylabel(r"overshoot $M_p$ (%)")
    ax.set_title("Trade-off of the gain sets that meet the constraints")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    return fig


# -- Monte Carlo -----------------------------------------------------------------------
_SHORT = {"manual": "manual PI", "matched": "matched PI", "optimized": "optimised PI"}
"""Scheme names short enough for a panel title of half the text width."""

MC_METRICS = (("load_drop_rpm", r"load drop $\Delta n_{load}$ (r/min)"),
              ("recovery_time_s", r"recovery time $t_{rec}$ (ms)"))
#: Factor from each metric's unit to the one shown (recovery times in ms).
MC_SCALE = {"recovery_time_s": 1e3}


def montecarlo_histograms(frame: pd.DataFrame, nominal: pd.DataFrame | None = None,
                          paper: pd.DataFrame | None = reference.TABLE5,
                          schemes: Sequence[str] | None = None, bins: int = 40) -> Figure:
    """Histograms of load drop (left column) and recovery time (right column) of a
    Monte Carlo frame (:attr:`spmsm.studies.montecarlo.MonteCarlo.frame`), one
    row per scheme; runs where a metric is undefined are left out (the
    panel title says how many remain).  ``nominal`` and ``paper`` (index
    scheme, the metric columns) are drawn as vertical lines: solid black the
    nominal plant's value, dashed the paper's Table 5."""
    schemes = list(dict.fromkeys(frame["scheme"])) if schemes is None else list(schemes)
    fig = plt.figure(figsize=(figures.FIGURE_WIDTH_IN, 2.6 * len(schemes) + 0.6),
                     layout="constrained")
    axes = fig.subplots(len(schemes), len(MC_METRICS), squeeze=False)
    for j, scheme in enumerate(schemes):
        g = frame[frame["scheme"] == scheme]
        for i, (col, xlabel) in enumerate(MC_METRICS):
            ax = axes[j, i]
            k = MC_SCALE.get(col, 1.0)
            v = g[col].to_numpy(dtype=float) * k
            v = v[np.isfinite(v)]
            ax.hist(v, bins=bins, color=figures.SCHEME_COLORS.get(scheme, "0.5"), alpha=0.8,
                    label="random plants")
            if nominal is not None and scheme in nominal.index:
                ax.axvline(float(nominal.loc[scheme, col]) * k, color="k", lw=1.8,
                           label="nominal plant")
            if paper is not None and scheme in paper.index:
                ax.axvline(float(paper.loc[scheme, col]) * k, color="k", lw=1.5, ls="--",
                           label="paper (Table 5)")
            ax.set_xlabel(xlabel)
            ax.set_ylabel("plants (count)")
            ax.set_title(f"{_SHORT.get(scheme, scheme)}: {len(v)} of {len(g)} runs")
            ax.grid(alpha=0.3)
    handles = [Patch(color="0.55", alpha=0.8, label="random plants (scheme colour)")]
    if nominal is not None:
        handles.append(Line2D([], [], color="k", lw=1.8, label="nominal plant"))
    if paper is not None:
        handles.append(Line2D([], [], color="k", lw=1.5, ls="--", label="paper (Table 5)"))
    figures.legend_below(fig, handles=handles, ncol=len(handles))
    return fig


SHORT_NAMES = {"manual": "manual", "matched": "matched", "optimized": "optimised",
               "designed": "designed"}
"""Scheme names short enough for an axis of three or four groups."""


def fe_variant_bars(table5: pd.DataFrame, variants: Mapping[str, str]) -> Figure:
    """Load drop (left) and recovery time (right) of each scheme under each
    inductance variant of :func:`spmsm.studies.fe_inductance.fe_inductance_study`
    (``table5`` indexed by (variant, scheme); ``variants``: variant -> label),
    grouped by scheme, one bar per variant."""
    schemes_ = list(dict.fromkeys(table5.index.get_level_values(1)))
    fig, axes = plt.subplots(1, 2, figsize=(figures.FIGURE_WIDTH_IN, 3.6), layout="constrained")
    width = 0.8 / len(variants)
    shades = ("0.25", "#4c72b0", "#dd8452", "#55a868")
    for ax, metric, scale, unit in ((axes[0], "load_drop_rpm", 1.0, "load drop (r/min)"),
                                    (axes[1], "recovery_time_s", 1e3, "recovery (ms)")):
        for k, (v, name) in enumerate(variants.items()):
            values = [table5.loc[(v, s), metric] * scale for s in schemes_]
            ax.bar(np.arange(len(schemes_)) + (k - (len(variants) - 1) / 2) * width, values,
                   width, color=shades[k % len(shades)], label=name if ax is axes[0] else None)
        ax.set_xticks(range(len(schemes_)), [SHORT_NAMES.get(s, s) for s in schemes_])
        ax.set_ylabel(unit)
        ax.grid(axis="y", alpha=0.3)
    fig.legend(loc="outside lower center", ncol=1, frameon=False)
    return fig
