"""Figures of the chapter "The finite-element motor in the loop"
(:mod:`spmsm.studies.fe_in_loop`)."""

from __future__ import annotations

from typing import Mapping

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from spmsm.report.figures import FIGURE_WIDTH_IN, legend_below

PLANT_LABELS = {"dq": "dq model (Eq. 5-8)", "fe": "FE map, no skew",
                "fe_skewed": "FE map, 15° skew"}
"""Labels of the plants of :func:`spmsm.studies.fe_in_loop.plant_maps`."""


def low_speed_ripple_figure(ripple: pd.DataFrame) -> Figure:
    """Speed ripple p-p (r/min, log scale) against the speed (r/min) at no
    load, one line per skew and inverter model, with the dq plant's (which
    has no position dependence) for the switching inverter; from
    :func:`spmsm.studies.fe_in_loop.low_speed_ripple`."""
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH_IN, 3.8), layout="constrained")
    styles = {"average": "-", "switching": "--"}
    colors = {0.0: "tab:red", 15.0: "tab:blue"}
    for (skew, inv), g in ripple.groupby(["skew_deg", "inverter"], sort=False):
        ax.plot(g["n_rpm"], g["pp_rpm"], styles.get(inv, "-"), marker="o", ms=4,
                color=colors.get(float(skew), "0.4"),
                label=f"FE map, skew {skew:g}°, {inv} inverter")
    dq = ripple[(ripple["skew_deg"] == ripple["skew_deg"].iloc[0])
                & (ripple["inverter"] == "switching")]
    if len(dq):
        ax.plot(dq["n_rpm"], dq["dq_pp_rpm"], ":", marker="s", ms=4, color="k",
                label="dq model, switching inverter")
    ax.set_yscale("log")
    ax.set_xlabel("speed n (r/min), no load")
    ax.set_ylabel("speed ripple p-p (r/min)")
    ax.grid(alpha=0.3, which="both")
    legend_below(fig, ax, ncol=2)
    return fig


def torque_per_ampere_figure(curves: Mapping[str, pd.DataFrame]) -> Figure:
    """Position-mean torque at i_d = 0 against i_q up to the current limit
    (left, N m) and its ratio to Eq. 7's straight line (right), for each FE
    plant of ``curves`` (plant -> :func:`~spmsm.studies.fe_in_loop.torque_per_ampere`)."""
    fig, (ax, ax_r) = plt.subplots(1, 2, figsize=(FIGURE_WIDTH_IN, 3.4), layout="constrained")
    first = next(iter(curves.values()))
    ax.plot(first["iq_A"], first["T_eq7_Nm"], "k:", lw=1.2, label="Eq. 7, $1.5\\,p\\,\\psi_f i_q$")
    for name, c in curves.items():
        ax.plot(c["iq_A"], c["T_fe_Nm"], lw=1.3, label=PLANT_LABELS.get(name, name))
        ax_r.plot(c["iq_A"][1:], c["ratio"][1:], lw=1.3)
    ax.set(xlabel="$i_q$ (A), $i_d$ = 0", ylabel="mean torque (N m)")
    ax_r.set(xlabel="$i_q$ (A), $i_d$ = 0", ylabel="FE / Eq. 7")
    for a in (ax, ax_r):
        a.grid(alpha=0.3)
    legend_below(fig, ax, ncol=3)
    return fig
