"""Figures of what the Table 5 metrics measure (:mod:`spmsm.studies.metric_anatomy`)
and of the voltage the controller asks for.

Each function returns a :class:`matplotlib.figure.Figure`; none shows,
saves or simulates anything.
"""

from __future__ import annotations

from typing import Mapping

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from spmsm.base.frames import u_max
from spmsm.model.parameters import Parameters
from spmsm.report.figures import FIGURE_WIDTH_IN, legend_below
from spmsm.report.labels import SCHEME_COLORS, SCHEME_LABELS
from spmsm.sim.run import Run



def voltage_figure(runs: Mapping[str, Run], params: Parameters,
                   span: tuple[float, float] = (-0.002, 0.012)) -> Figure:
    """|u| = sqrt(u_d^2 + u_q^2) the current controller applies (V), over
    the whole run (top) and around the load step (bottom), for each scheme,
    against the linear-range limit Vdc/sqrt(3)."""
    limit = u_max(params.motor.Vdc)
    t_on = params.scenario.t_load_on
    fig, (ax, ax_z) = plt.subplots(2, 1, figsize=(FIGURE_WIDTH_IN, 5.7), layout="constrained")
    for name, run in runs.items():
        tr = run.trace
        u = np.hypot(tr.ud_V, tr.uq_V)
        style = dict(color=SCHEME_COLORS.get(name, "k"), lw=1.0)
        ax.plot(tr.t_s, u, label=SCHEME_LABELS.get(name, name), **style)
        w = (tr.t_s >= t_on + span[0]) & (tr.t_s <= t_on + span[1])
        ax_z.plot((tr.t_s[w] - t_on) * 1e3, u[w], **style)
    for a in (ax, ax_z):
        a.axhline(limit, color="k", ls="--", lw=0.8)
        a.grid(alpha=0.3)
    ax.set(xlabel="t (s)", ylabel="|u| (V)", title="whole run")
    ax_z.set(xlabel="time after the load step (ms)", title=f"limit Vdc/√3 = {limit:.1f} V")
    legend_below(fig, ax, ncol=3)
    return fig


def drop_instant_figure(drops: pd.DataFrame, Tsw: float) -> Figure:
    """Load drop (r/min) of each scheme against the load instant's offset
    from a speed-sampling instant (fraction of Tsw), with the free-fall part
    T_L (t_w - t_L)/J as a dashed line (from
    :func:`spmsm.studies.metric_anatomy.drop_against_load_instant`)."""
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH_IN, 3.6), layout="constrained")
    for name, g in drops.groupby("scheme", sort=False):
        ax.plot(g.offset_s / Tsw, g.load_drop_rpm, "o-", ms=3,
                color=SCHEME_COLORS.get(name, "k"), label=SCHEME_LABELS.get(name, name))
    ff = drops.drop_duplicates("offset_s")
    ax.plot(ff.offset_s / Tsw, ff.free_fall_rpm, "k--", lw=1.0, label="free fall before the "
                                                                      "first speed sample")
    ax.set(xlabel="load instant after a speed sample (fraction of Tsw)",
           ylabel="load drop (r/min)")
    ax.set_ylim(bottom=0.0)
    legend_below(fig, ax)
    ax.grid(alpha=0.3)
    return fig
