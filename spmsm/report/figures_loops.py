"""Loop-analysis figures of the tuning chapter: Bode plots with the margins
marked, sensitivity with M_s, dynamic stiffness and the current loop's
step response, one curve per scheme (:mod:`spmsm.control.loop_analysis`).

Each function returns a :class:`matplotlib.figure.Figure`; none shows or
saves anything.
"""

from __future__ import annotations

from typing import Mapping

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from spmsm.control import loop_analysis, loops
from spmsm.control.margins import response
from spmsm.control.tuning import Gains
from spmsm.model.parameters import Parameters
from spmsm.report.figures import FIGURE_WIDTH_IN
from spmsm.report.labels import SCHEME_COLORS, SCHEME_LABELS



def _colour(name: str) -> str:
    return SCHEME_COLORS.get(name, "k")


def bode_with_margins(params: Parameters, gains: Mapping[str, Gains], loop: str) -> Figure:
    """Magnitude (dB) and phase (deg) of the loop gain of ``loop`` for each
    scheme, with each gain crossover and its phase margin (vertical bar
    from the phase to -180 deg) and each phase crossover and its gain margin
    (bar from the magnitude to 0 dB); the margins' values in the legend."""
    fig, (ax_m, ax_p) = plt.subplots(2, 1, sharex=True,
                                     figsize=(FIGURE_WIDTH_IN, 5.0 + 0.22 * len(gains)),
                                     layout="constrained")
    for name, g in gains.items():
        L = loop_analysis.open_loop(params, g, loop)
        w = loop_analysis._grid(L, 3000)
        h = response(L, w)
        mag, ph = 20 * np.log10(np.abs(h)), np.degrees(np.unwrap(np.angle(h)))
        c = _colour(name)
        m = loops.current_margins(params, g) if loop == "current" else \
            loops.speed_margins(params, g)
        ax_m.semilogx(w, mag, color=c, label=f"{SCHEME_LABELS.get(name, name)}: "
                                             f"PM {m.phase_margin_deg:.0f}°, "
                                             f"GM {m.gain_margin_dB:.1f} dB")
        ax_p.semilogx(w, ph, color=c)
        if np.isfinite(m.crossover_rad_s):
            ph_c = float(np.interp(np.log(m.crossover_rad_s), np.log(w), ph))
            ax_p.plot([m.crossover_rad_s] * 2, [ph_c, ph_c - m.phase_margin_deg], color=c,
                      lw=2.5, alpha=0.7)
        if np.isfinite(m.gain_margin_dB) and np.isfinite(m.phase_crossover_rad_s):
            ax_m.plot([m.phase_crossover_rad_s] * 2, [-m.gain_margin_dB, 0.0], color=c, lw=2.5,
                      alpha=0.7)
    ax_m.axhline(0.0, color="0.5", lw=0.8)
    ax_p.axhline(-180.0, color="0.5", lw=0.8)
    ax_m.set_ylabel("|L| (dB)")
    ax_p.set_ylabel("phase of L (deg)")
    ax_p.set_xlabel("ω (rad/s)")
    # below the axes: inside, it covers the low-frequency curves
    fig.legend(*ax_m.get_legend_handles_labels(), loc="outside lower center", ncol=1,
               frameon=False)
    for a in (ax_m, ax_p):
        a.grid(True, which="both", alpha=0.3)
    return fig


def loop_analysis_figure(params: Parameters, gains: Mapping[str, Gains]) -> Figure:
    """Four panels: the sensitivity |S| of the current and of the speed loop
    (dB; dashed: M_s = 2), the dynamic stiffness |T_L/ω| of the closed speed
    loop (N m per rad/s) and the current loop's small-signal step response,
    one curve per scheme."""
    fig, axes = plt.subplots(2, 2, figsize=(FIGURE_WIDTH_IN, 6.4), layout="constrained")
    for name, g in gains.items():
        c = _colour(name)
        label = SCHEME_LABELS.get(name, name)
        for ax, loop in ((axes[0, 0], "current"), (axes[0, 1], "speed")):
            s = loop_analysis.sensitivity(params, g, loop, n=1500)
            ax.semilogx(s.omega_rad_s, s.S_dB, color=c, label=label)
        d = loop_analysis.dynamic_stiffness(params, g)
        axes[1, 0].loglog(d.omega_rad_s, d.stiffness_Nm_s_rad, color=c, label=label)
        st = loop_analysis.current_step(params, g)
        axes[1, 1].step(st.t_s * 1e3, st.i_per_iref, where="post", color=c, label=label)
    for ax, loop in ((axes[0, 0], "current"), (axes[0, 1], "speed")):
        ax.axhline(20 * np.log10(2.0), color="0.5", lw=0.8, ls="--")
        ax.set(xlabel="ω (rad/s)", ylabel="|S| (dB)", title=f"{loop} loop |S|")
    axes[1, 0].set(xlabel="ω (rad/s)", ylabel="|$T_L$/ω| (N m s/rad)",
                   title="stiffness, load → speed")
    axes[1, 1].set(xlabel="t (ms)", ylabel="$i_q/i_q^*$", title="current step")
    handles, labels = axes[1, 1].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=1)
    for a in axes.flat:
        a.grid(True, which="both", alpha=0.3)
    return fig
