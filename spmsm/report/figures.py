"""Figures and display tables of the report (Figures 7-11 and the audit).

Every plotting function takes results of :mod:`spmsm.simulate` or
:mod:`spmsm.studies` and returns a :class:`matplotlib.figure.Figure`; none of
them shows, saves or simulates anything.  Figures are opened through
``pyplot`` so that a notebook's ``plt.show()`` displays (and closes) them;
they draw under any backend, ``Agg`` included.  Outside a notebook, close a
figure with ``plt.close(fig)`` when done with it.

The table helpers turn a reproduced and a printed table into one frame with
readable headers (units included) and the deviation in %, and write a frame
as a CSV file for the book's download links.
"""

from __future__ import annotations

from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
import matplotlib.pyplot as plt
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from spmsm.model.rated import torque_constant
from spmsm.paper.compare import deviation_pct
from spmsm.report.format import flat_columns
from spmsm.report.labels import SCHEME_COLORS, SCHEME_LABELS, label
from spmsm.sim import status

ZOOM_BEFORE_S = 0.005
ZOOM_MIN_AFTER_S = 0.030

# -- the book's one figure style ---------------------------------------------------
FIGURE_WIDTH_IN = 6.5
"""Width of every figure of the book (in): the text column of the HTML book
(676 CSS px at a 1280 px wide window), so that a figure is shown at about its
own scale and its text keeps the size it was drawn at."""
FIGURE_DPI = 150
"""Resolution of the book's PNG figures (dots per inch)."""
MIN_FONT_PT = 9.5
"""Smallest text of a figure (pt).  At :data:`FIGURE_WIDTH_IN` in a 676 px
column, 1 pt of the figure is 676 / (6.5 x 72) = 1.44 px on the page, so
9.5 pt is 13.7 px: more than 80 % (12.8 px) of the book's 16 px body text,
with room for a figure whose labels reach a little past its width."""
BOOK_STYLE = {
    "figure.figsize": (FIGURE_WIDTH_IN, 4.2),
    "figure.dpi": FIGURE_DPI,
    "savefig.dpi": FIGURE_DPI,
    "font.size": 10.5,
    "axes.titlesize": 11.0,
    "axes.labelsize": 10.5,
    "xtick.labelsize": 10.0,
    "ytick.labelsize": 10.0,
    "legend.fontsize": MIN_FONT_PT,
    "legend.title_fontsize": MIN_FONT_PT,
    "figure.titlesize": 12.0,
    "figure.facecolor": "white",
    "savefig.facecolor": "white",
}
"""Matplotlib settings of every figure of the book (:func:`use_book_style`)."""


def legend_below(fig: Figure, ax=None, ncol: int = 2, **kw) -> None:
    """The legend of ``ax`` (default: the first axes) drawn under the
    figure's axes, outside them, so that it hides no data; the figure needs
    the constrained layout."""
    ax = fig.axes[0] if ax is None else ax
    handles, labels = kw.pop("handles", None), kw.pop("labels", None)
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    elif labels is None:
        labels = [h.get_label() for h in handles]
    fig.legend(handles, labels, loc="outside lower center", ncol=ncol, frameon=False, **kw)


def use_book_style() -> None:
    """Apply :data:`BOOK_STYLE` to matplotlib (the book's notebooks call it
    once, before their first figure)."""
    import matplotlib

    matplotlib.rcParams.update(BOOK_STYLE)


def save_table(df: pd.DataFrame, name: str, folder: str | Path = "tables") -> str:
    """Write ``df`` as ``folder/name`` (CSV, six significant digits) and return
    a Markdown link to it, relative to the working directory."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    flat_columns(df).to_csv(folder / name, float_format="%.6g")
    rel = (folder / name).as_posix()
    return f"Download this table: [{name}]({rel})"


def audit_table(reproduced: Mapping[str, pd.DataFrame],
                paper: Mapping[str, pd.DataFrame],
                compare, threshold_pct: float = 3.0) -> pd.DataFrame:
    """One long table of every printed number: table, row, quantity, paper,
    reproduced, deviation (%) and whether |deviation| exceeds ``threshold_pct``.

    ``compare`` is :func:`spmsm.studies.tables.compare`; ``reproduced`` and ``paper``
    map a table name ("Table 4", ...) to its frames.  Values are unrounded.
    """
    frames = []
    for name, theirs in paper.items():
        long = compare(reproduced[name], theirs)
        long.insert(0, "table", name)
        frames.append(long)
    out = pd.concat(frames, ignore_index=True)
    out["outside"] = ~(out["deviation_pct"].abs() <= threshold_pct)
    return out


def reading_changes(readings: pd.DataFrame,
                    metrics: Sequence[str] = ("start_time_s", "overshoot_pct",
                                              "load_drop_rpm", "recovery_time_s",
                                              "iq_error_A")) -> pd.DataFrame:
    """Change of each metric in % relative to the default reading.

    ``readings`` is :func:`spmsm.studies.tables.readings` (index detail, value,
    scheme, the default as detail ``default``).  Returns one row per
    (detail, value, scheme) other than the default, with the ``status`` of
    the run and the unrounded % changes (NaN where a run did not settle).
    """
    base = readings.xs("default", level="detail").droplevel("value")
    rows = readings.drop(index="default", level="detail")
    schemes = rows.index.get_level_values("scheme")
    ref = base.loc[schemes, list(metrics)].to_numpy()
    change = deviation_pct(rows[list(metrics)].to_numpy(), ref)
    out = pd.DataFrame(change, index=rows.index, columns=list(metrics))
    out.insert(0, "status", rows["status"].to_numpy())
    return out


# -- time windows ---------------------------------------------------------------
def zoom_window(runs: Mapping[str, object] | Sequence[object]) -> tuple[float, float]:
    """The window around the load step a reader needs, s.

    From ``ZOOM_BEFORE_S`` before ``t_load_on`` to the later of
    ``ZOOM_MIN_AFTER_S`` after it and twice the longest recovery time of the
    runs (so a slow motor's recovery still fits), never past ``t_load_off``.
    """
    runs = list(runs.values()) if isinstance(runs, Mapping) else list(runs)
    s = runs[0].params.scenario
    rec = [r.metrics.get("recovery_time_s", np.nan) for r in runs]
    rec = [x for x in rec if x is not None and np.isfinite(x)]
    after = max([ZOOM_MIN_AFTER_S] + [2.0 * x for x in rec])
    return (s.t_load_on - ZOOM_BEFORE_S, min(s.t_load_on + after, s.t_load_off))


def _window(trace: pd.DataFrame, window: tuple[float, float]) -> pd.DataFrame:
    t = trace["t_s"]
    return trace[(t >= window[0]) & (t <= window[1])]


def _mark_load(ax, scenario, window=None) -> None:
    for t in (scenario.t_load_on, scenario.t_load_off):
        if window is None or window[0] <= t <= window[1]:
            ax.axvline(t, color="0.5", lw=0.8, ls=":")


def _two_panels(title: str) -> tuple[Figure, object, object]:
    fig = plt.figure(figsize=(FIGURE_WIDTH_IN, 6.8), layout="constrained")
    ax_full, ax_zoom = fig.subplots(2, 1)
    fig.suptitle(title)
    return fig, ax_full, ax_zoom


def _finish_panels(ax_full, ax_zoom, window: tuple[float, float], t_load_on: float,
                   ylabel: str) -> None:
    """Common labelling of a whole-run / load-step-zoom pair of axes."""
    ax_zoom.set_xlim(window)
    ax_full.set_title("whole run")
    ax_zoom.set_title(f"load step at {t_load_on:g} s")
    for ax in (ax_full, ax_zoom):
        ax.set_xlabel("time t (s)")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)


# -- Figures 7-9 --------------------------------------------------------------
def speed_figure(runs: Mapping[str, object],
                 paper_drop: Mapping[str, float] | None = None,
                 window: tuple[float, float] | None = None) -> Figure:
    """Figure 7: speed of each scheme, whole run (top) and load step (bottom).

    ``runs`` maps a scheme name to its :class:`~spmsm.sim.run.Run`.  The
    +-band around n_ref is shaded; ``paper_drop`` (scheme -> r/min), if
    given, is drawn on the zoom as dashed lines at n_ref - drop.
    """
    window = zoom_window(runs) if window is None else window
    first = next(iter(runs.values()))
    s = first.params.scenario
    fig, ax_full, ax_zoom = _two_panels("Speed response")
    lo, hi = s.n_ref * (1 - s.band), s.n_ref * (1 + s.band)
    for ax in (ax_full, ax_zoom):
        ax.axhspan(lo, hi, color="0.85", zorder=0)
        _mark_load(ax, s, None if ax is ax_full else window)
    ax_full.plot(first.trace["t_s"], first.trace["n_ref_rpm"], color="k", lw=1,
                 ls="--", label="reference")
    for name, run in runs.items():
        kw = dict(color=SCHEME_COLORS.get(name), lw=1.3, label=SCHEME_LABELS.get(name, name))
        ax_full.plot(run.trace["t_s"], run.trace["n_rpm"], **kw)
        z = _window(run.trace, window)
        ax_zoom.plot(z["t_s"], z["n_rpm"], **kw)
        if paper_drop is not None and name in paper_drop:
            ax_zoom.axhline(s.n_ref - paper_drop[name], color=SCHEME_COLORS.get(name),
                            lw=1, ls="--")
    _finish_panels(ax_full, ax_zoom, window, s.t_load_on, "speed n (r/min)")
    handles, labels = ax_full.get_legend_handles_labels()
    handles.append(Patch(color="0.85", label=f"±{s.band * 100:g} % band"))
    ax_full.legend(handles=handles, loc="lower right")
    if paper_drop is not None:
        ax_zoom.legend(handles=[Line2D([], [], color="0.3", ls="--",
                                       label=r"$n_{ref}$ − paper's load drop")],
                       loc="lower right")
    return fig


def torque_figure(runs: Mapping[str, object],
                  window: tuple[float, float] | None = None) -> Figure:
    """Figure 8: electromagnetic torque of each scheme and the load torque,
    whole run (top) and load step (bottom)."""
    window = zoom_window(runs) if window is None else window
    first = next(iter(runs.values()))
    s = first.params.scenario
    fig, ax_full, ax_zoom = _two_panels("Electromagnetic torque")
    for ax, sel in ((ax_full, lambda tr: tr), (ax_zoom, lambda tr: _window(tr, window))):
        for name, run in runs.items():
            z = sel(run.trace)
            ax.plot(z["t_s"], z["Te_Nm"], color=SCHEME_COLORS.get(name), lw=1.2,
                    label=SCHEME_LABELS.get(name, name))
        z = sel(first.trace)
        ax.plot(z["t_s"], z["T_L_Nm"], color="k", lw=1, ls="--", label=r"load torque $T_L$")
    _finish_panels(ax_full, ax_zoom, window, s.t_load_on, r"torque $T_e$ (N m)")
    legend_below(fig, ax_full)
    return fig


def currents_figure(run, window: tuple[float, float] | None = None,
                    name: str = "matched") -> Figure:
    """Figure 9: d- and q-axis currents of one run, with the q-axis reference
    and the current the load torque needs by Eq. 11 (T_L / K_t)."""
    window = zoom_window([run]) if window is None else window
    s = run.params.scenario
    iq_load = s.T_load / torque_constant(run.params.motor)
    fig, ax_full, ax_zoom = _two_panels(f"dq-axis currents, {SCHEME_LABELS.get(name, name)}")
    for ax, z in ((ax_full, run.trace), (ax_zoom, _window(run.trace, window))):
        ax.plot(z["t_s"], z["iq_ref_A"], color="0.4", lw=1, ls="--", label=r"$i_q^*$ (reference)")
        ax.plot(z["t_s"], z["iq_A"], color="#1f77b4", lw=1.2, label=r"$i_q$")
        ax.plot(z["t_s"], z["id_A"], color="#ff7f0e", lw=1.2, label=r"$i_d$")
        ax.axhline(iq_load, color="k", lw=0.8, ls=":",
                   label=rf"$T_L/K_t$ = {iq_load:.2f} A (Eq. 11)")
    _finish_panels(ax_full, ax_zoom, window, s.t_load_on, "current (A)")
    legend_below(fig, ax_full)
    return fig


# -- Figure 10 and the combined case ---------------------------------------
def perturbation_bars(table6: pd.DataFrame, paper: pd.DataFrame | None = None) -> Figure:
    """Figure 10: load drop (top) and recovery time (bottom, ms) per perturbation
    case, manual against matched PI; the paper's values as black markers."""
    cases = list(table6.index)
    x = np.arange(len(cases))
    w = 0.38
    fig = plt.figure(figsize=(FIGURE_WIDTH_IN, 7.6), layout="constrained")
    axes = fig.subplots(2, 1)
    panels = (("drop_rpm", r"load drop $\Delta n_{load}$ (r/min)", "Load drop"),
              ("recovery_s", r"recovery time $t_{rec}$ (ms)", "Recovery time"))
    for ax, (suffix, ylabel, title) in zip(axes, panels):
        scale = 1e3 if suffix == "recovery_s" else 1.0      # recoveries in ms
        for k, scheme in enumerate(("manual", "matched")):
            col = f"{scheme}_{suffix}"
            pos = x + (k - 0.5) * w
            ax.bar(pos, table6[col] * scale, w, color=SCHEME_COLORS[scheme],
                   label=SCHEME_LABELS[scheme] + " (reproduced)")
            if paper is not None:
                ax.plot(pos, paper.reindex(cases)[col] * scale, ls="none", marker="D",
                        ms=5, color="k", label="paper" if k == 0 else None)
        ax.set_xticks(x, cases, rotation=30, ha="right")
        ax.set_xlabel("perturbation case")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
    axes[0].legend(loc="lower left")
    return fig


def combined_scatter(cases: pd.DataFrame, paper_row: pd.Series | None = None,
                     chosen: str | None = None) -> Figure:
    """Drop against recovery time of every combination of
    :func:`spmsm.studies.tables.combined_cases`, manual (top) and matched (bottom);
    the paper's combined row as a star and the ``chosen`` case ringed."""
    fig = plt.figure(figsize=(FIGURE_WIDTH_IN, 7.0), layout="constrained")
    axes = fig.subplots(2, 1)
    for ax, scheme in zip(axes, ("manual", "matched")):
        d, r = cases[f"{scheme}_drop_rpm"], cases[f"{scheme}_recovery_s"] * 1e3   # ms
        ax.scatter(d, r, s=18, color=SCHEME_COLORS[scheme], alpha=0.7,
                   label="one combination (reproduced)")
        if chosen is not None:
            ax.scatter([d[chosen]], [r[chosen]], s=140, facecolors="none",
                       edgecolors="k", linewidths=1.5, label="our combined case")
        if paper_row is not None:
            ax.scatter([paper_row[f"{scheme}_drop_rpm"]],
                       [paper_row[f"{scheme}_recovery_s"] * 1e3],
                       marker="*", s=160, color="gold", edgecolors="k", zorder=3,
                       label="paper's combined row")
        ax.set_xlabel(r"load drop $\Delta n_{load}$ (r/min)")
        ax.set_ylabel(r"recovery time $t_{rec}$ (ms)")
        ax.set_title(SCHEME_LABELS[scheme])
        ax.grid(alpha=0.3)
    axes[0].legend(loc="center left")
    return fig


# -- Figure 11 ----------------------------------------------------------------------
def _edges(values: np.ndarray) -> np.ndarray:
    v = np.asarray(values, float)
    if len(v) == 1:
        return np.array([v[0] - 0.05, v[0] + 0.05])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])


def sweep_grid(sweep: pd.DataFrame, value: str = "F") -> pd.DataFrame:
    """A sweep's ``value`` as a grid: rows current scale, columns speed scale."""
    return sweep.pivot(index="current_scale", columns="speed_scale", values=value)


def sweep_heatmap(sweep: pd.DataFrame, best: pd.Series | None = None,
                  paper_best: Mapping[str, float] | None = None,
                  annotate: bool | None = None) -> Figure:
    """Figure 11: F (Eq. 14) over the sweep grid, speed-loop scale on x and
    current-loop scale on y; ``best`` (a row of the sweep) marked with a
    white cross, ``paper_best`` (speed_scale, current_scale) ringed.
    Points that did not settle are left blank."""
    settled = sweep.assign(F=sweep["F"].where(status.is_valid(sweep["status"])))
    grid = sweep_grid(settled)
    xs, ys = grid.columns.to_numpy(float), grid.index.to_numpy(float)
    fig = plt.figure(figsize=(FIGURE_WIDTH_IN, 5.2), layout="constrained")
    ax = fig.subplots()
    mesh = ax.pcolormesh(_edges(xs), _edges(ys), grid.to_numpy(), cmap="viridis_r",
                         shading="flat")
    fig.colorbar(mesh, ax=ax, label="F (Eq. 14), lower is better")
    if annotate is None:
        annotate = grid.size <= 60
    if annotate:
        vmid = np.nanmean(grid.to_numpy())
        for i, y in enumerate(ys):
            for j, x in enumerate(xs):
                v = grid.iat[i, j]
                if np.isfinite(v):
                    ax.text(x, y, f"{v:.2f}", ha="center", va="center", fontsize=MIN_FONT_PT,
                            color="k" if v < vmid else "w")
    if best is not None:
        ax.plot([best["speed_scale"]], [best["current_scale"]], ls="none",
                marker="X", ms=13, mfc="w", mec="k", label="lowest F (reproduced)")
    if paper_best is not None:
        ax.plot([paper_best["speed_scale"]], [paper_best["current_scale"]], ls="none",
                marker="o", ms=22, mfc="none", mec="r", mew=2, label="paper's choice")
    ax.set_xticks(xs, [f"{x:g}" for x in xs], rotation=90 if len(xs) > 12 else 0)
    ax.set_yticks(ys, [f"{y:g}" for y in ys])
    ax.set_xlabel("speed-loop gain scale (× matched Kpw, Kiw)")
    ax.set_ylabel("current-loop gain scale (× matched Kpi, Kii)")
    ax.set_title("Local gain sweep: score F")
    if best is not None or paper_best is not None:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2,
                  frameon=False)
    return fig


# -- audit ---------------------------------------------------------------------
def reading_heatmap(changes: pd.DataFrame, metrics: Sequence[str] | None = None) -> Figure:
    """The % change of each metric (columns) under each reading and scheme
    (rows) of :func:`reading_changes`, as a diverging colour map (clipped to
    +-50 %, values written in the cells)."""
    metrics = [c for c in changes.columns if c != "status"] if metrics is None else list(metrics)
    data = changes[metrics].to_numpy(float)
    rows = [f"{d} = {v}, {s}" for d, v, s in changes.index]
    fig = plt.figure(figsize=(FIGURE_WIDTH_IN, 0.3 * len(rows) + 2.2), layout="constrained")
    ax = fig.subplots()
    mesh = ax.imshow(np.clip(data, -50, 50), cmap="RdBu_r", vmin=-50, vmax=50, aspect="auto")
    fig.colorbar(mesh, ax=ax, label="change from the default reading (%), clipped to ±50")
    fig.suptitle("n/s: the run did not settle (or diverged)", fontsize=MIN_FONT_PT,
                 x=0.01, ha="left")
    for i in range(data.shape[0]):
        for j in range(data.shape[1]):
            v = data[i, j]
            text = "n/s" if not np.isfinite(v) else f"{round(v, 1) + 0.0:+.1f}"
            ax.text(j, i, text, ha="center", va="center", fontsize=MIN_FONT_PT,
                    color="w" if np.isfinite(v) and abs(v) > 30 else "k")
    ax.set_xticks(range(len(metrics)),
                  [label(m).split(" (")[0].replace(" ", "\n", 1) for m in metrics])
    ax.set_yticks(range(len(rows)), rows, fontsize=MIN_FONT_PT)
    ax.set_xlabel("Table 5 metric (change in %)")
    ax.set_ylabel("implementation detail = value, scheme")
    return fig


# -- loops ------------------------------------------------------------------------
def plot_bode(frames: dict[str, pd.DataFrame], title: str = "", axes=None):
    """Magnitude and phase of several responses on two shared axes.

    Returns the two axes.  Frequencies in rad/s on a log scale.
    """
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(FIGURE_WIDTH_IN, 5.5))
    ax_m, ax_p = axes
    for name, df in frames.items():
        ax_m.semilogx(df["omega_rad_s"], df["magnitude_dB"], label=name)
        ax_p.semilogx(df["omega_rad_s"], df["phase_deg"], label=name)
    ax_m.axhline(0.0, color="0.6", lw=0.8)
    ax_m.axhline(-3.0, color="0.6", lw=0.8, ls=":")
    ax_p.axhline(-180.0, color="0.6", lw=0.8)
    ax_m.set_ylabel("magnitude (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("angular frequency $\\omega$ (rad/s)")
    ax_m.set_title(title)
    ax_m.legend()
    ax_m.grid(True, which="both", alpha=0.3)
    ax_p.grid(True, which="both", alpha=0.3)
    return axes
