"""Figures of the chapter "Which gains to ship": the speed loop's margins
against its delay, and the runs at the current limit under each
anti-windup strategy.  In the book's style (:mod:`spmsm.report.figures`)."""

from __future__ import annotations

from typing import Mapping

import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.figure import Figure

from spmsm.report.figures import FIGURE_WIDTH_IN
from spmsm.report.labels import SCHEME_COLORS
from spmsm.sim.run import Run
from spmsm.studies.gains_to_ship import SHIP_GM_DB, SHIP_PM_DEG

_EXTRA_COLORS = ("#8c564b", "#e377c2", "#7f7f7f", "#bcbd22")


def candidate_color(name: str, k: int) -> str:
    """A scheme's own colour (the book keeps one per scheme), else one of the
    others in order."""
    base = name.split(" ")[0]
    return SCHEME_COLORS.get(name, SCHEME_COLORS.get(base, _EXTRA_COLORS[k % len(_EXTRA_COLORS)]))


def delay_margin_figure(sweep: pd.DataFrame, readings: Mapping[str, float]) -> Figure:
    """Speed-loop phase margin (top) and gain margin (bottom) against the
    speed loop's delay (ms), one line per candidate of
    :func:`spmsm.studies.gains_to_ship.delay_sweep`; an unstable point
    hollow; the ship limits dashed; the delays of the named readings
    (``{name: delay_ms}``) as vertical lines."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(FIGURE_WIDTH_IN, 5.6), sharex=True,
                                   layout="constrained")
    for k, (name, g) in enumerate(sweep.groupby(level="candidate", sort=False)):
        c = candidate_color(name, k)
        for ax, col in ((ax1, "pm_speed_deg"), (ax2, "gm_speed_dB")):
            ax.plot(g["delay_ms"], g[col], "-", color=c, lw=1.4, label=name if ax is ax1 else None)
            st = g[g["stable"]]
            un = g[~g["stable"]]
            ax.plot(st["delay_ms"], st[col], "o", color=c, ms=4)
            ax.plot(un["delay_ms"], un[col], "o", mfc="white", mec=c, ms=4)
    for ax, limit in ((ax1, SHIP_PM_DEG), (ax2, SHIP_GM_DB)):
        ax.axhline(limit, color="k", ls="--", lw=0.9)
        ax.axhline(0.0, color="0.5", lw=0.6)
        for d in readings.values():
            ax.axvline(d, color="0.6", lw=0.8, ls=":")
        ax.grid(alpha=0.3)
    # the readings' delays named on an axis of their own above the plot; the
    # two near 0 pushed apart so that their names do not overlap
    top = ax1.secondary_xaxis("top")
    ticks = sorted(readings.items(), key=lambda kv: kv[1])
    top.set_xticks([d for _, d in ticks], [n for n, _ in ticks])
    span = max(d for _, d in ticks) - min(d for _, d in ticks) or 1.0
    labels = top.get_xticklabels()
    for k, lab in enumerate(labels):
        close_next = k + 1 < len(ticks) and ticks[k + 1][1] - ticks[k][1] < 0.2 * span
        close_prev = k > 0 and ticks[k][1] - ticks[k - 1][1] < 0.2 * span
        lab.set_horizontalalignment("right" if close_next else "left" if close_prev else "center")
    top.tick_params(length=0)
    ax1.set_ylabel("speed-loop PM (deg)")
    ax2.set_ylabel("speed-loop GM (dB)")
    ax2.set_xlabel("speed loop's i_q* delay (ms)")
    fig.legend(loc="outside lower center", ncol=3, frameon=False)
    return fig


def anti_windup_figure(runs: Mapping[str, Run], t_end: float = 0.1) -> Figure:
    """Speed (top) and the speed PI's integrator (bottom) after a speed step
    without ramp, one line per anti-windup strategy ``{name: run}``, over
    the first ``t_end`` s."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(FIGURE_WIDTH_IN, 5.0), sharex=True,
                                   layout="constrained")
    styles = {"clamp": ("#1f77b4", "-"), "backcalc": ("#2ca02c", "--"), "none": ("#d62728", ":")}
    for name, run in runs.items():
        tr = run.trace[run.trace.t_s <= t_end]
        c, ls = styles.get(name, ("0.3", "-"))
        ax1.plot(tr.t_s * 1e3, tr.n_rpm, color=c, ls=ls, lw=1.5, label=name)
        ax2.plot(tr.t_s * 1e3, tr.iq_int_A, color=c, ls=ls, lw=1.5)
    first = next(iter(runs.values()))
    ax1.axhline(first.params.scenario.n_ref, color="k", lw=0.8)
    for limit in (first.params.motor.iq_max, -first.params.motor.iq_max):
        ax2.axhline(limit, color="0.5", lw=0.8, ls="--")
    ax1.set_ylabel("speed (r/min)")
    ax2.set_ylabel("speed-PI integrator (A)")
    ax2.set_xlabel("time (ms)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    ax1.legend(loc="lower right", title="anti-windup")
    return fig
