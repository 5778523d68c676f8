"""Figures and Table 3 of the chapter "The open finite-element check".

Every function takes an :class:`spmsm.fe.study.FEResult` and returns a
:class:`matplotlib.figure.Figure` (or a DataFrame); none shows, saves or
solves anything.  Figure numbers follow the paper's Figs. 1-5.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.tri import Triangulation

from spmsm.paper import inputs
from spmsm.report.figures import FIGURE_WIDTH_IN, legend_below

_REGION_COLOURS = {1: "#7d8a99", 2: "#e07b39", 3: "#f4f4f4", 4: "#dceefa", 5: "#dceefa",
                   6: "#9e9e9e", 7: "#f4f4f4", 8: "#d9a441"}
_REGION_NAMES = {1: "rotor iron", 2: "magnet", 3: "air", 6: "stator iron", 8: "coil sides"}


def _triangulation(result) -> Triangulation:
    f = result.field_plot
    return Triangulation(f["xy"][:, 0] * 1e3, f["xy"][:, 1] * 1e3, f["tris"])


def mesh_figure(result) -> Figure:
    """Fig. 1: the 90-degree sector and its mesh, with a zoom on the air gap
    (the sliding band is the middle third of the gap)."""
    pb = result.problem
    tri = _triangulation(result)
    colours = np.array([_REGION_COLOURS.get(r, "w") for r in pb.mesh.region])
    fig, axes = plt.subplots(1, 2, figsize=(FIGURE_WIDTH_IN, 3.6),
                             gridspec_kw={"width_ratios": [1.0, 1.0]})
    for ax in axes:
        ax.tripcolor(tri, facecolors=np.arange(len(colours)), cmap=None, alpha=0)
        ax.add_collection(_filled(tri, colours))
        ax.triplot(tri, color="k", lw=0.15)
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
    axes[0].set_ylabel("y (mm)")
    axes[0].set_title(f"sector: {pb.mesh.n_nodes} nodes, {pb.mesh.n_tris} triangles")
    r_si = pb.fe.Dsi / 2 * 1e3
    c, s = math.cos(math.radians(45)), math.sin(math.radians(45))
    axes[1].set_xlim(r_si * c - 2.5, r_si * c + 2.5)
    axes[1].set_ylim(r_si * s - 2.5, r_si * s + 2.5)
    axes[1].set_title("air gap, magnet edge region")
    from matplotlib.patches import Patch
    handles = [Patch(color=_REGION_COLOURS[k], label=v) for k, v in _REGION_NAMES.items()]
    fig.legend(handles=handles, loc="lower center", ncol=5, frameon=False)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig


def _filled(tri: Triangulation, colours: np.ndarray):
    from matplotlib.collections import PolyCollection
    verts = np.stack([tri.x[tri.triangles], tri.y[tri.triangles]], -1)
    return PolyCollection(verts, facecolors=colours, edgecolors="none")


def field_figure(result) -> Figure:
    """Fig. 2: no-load |B| with flux lines (contours of A_z), and the
    air-gap radial flux density with its fundamental."""
    tri = _triangulation(result)
    f = result.field_plot
    Bmag = np.hypot(*f["B"].T)
    fig = plt.figure(figsize=(FIGURE_WIDTH_IN, 4.4), layout="constrained")
    ax = fig.add_subplot(1, 2, 1)
    pc = ax.tripcolor(tri, facecolors=Bmag, cmap="viridis", vmin=0, vmax=max(2.0, Bmag.max()))
    ax.tricontour(tri, f["A"], levels=21, colors="w", linewidths=0.6, linestyles="solid")
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    fig.colorbar(pc, ax=ax, label="|B| (T)", shrink=0.85)
    s = result.scalars
    ax.set_title(f"|B| at no load\ntooth {s['B_tooth_T']:.2f} T, yoke {s['B_yoke_T']:.2f} T")
    ax2 = fig.add_subplot(1, 2, 2)
    g = result.gap_b
    th = np.radians(g["theta_deg"])
    p = result.problem.p
    ax2.plot(g["theta_deg"], g["B_r_T"], lw=1.0, label="FE, band circle")
    ax2.plot(g["theta_deg"], g["B1_T"] * np.cos(p * th + g["B1_phase"]), "--", lw=1.2,
             label=f"fundamental {g['B1_T']:.3f} T")
    ax2.set_xlabel("mechanical angle (deg)")
    ax2.set_ylabel(r"$B_r$ (T)")
    ax2.set_title("air-gap radial flux density\n(band circle, rotor side)")
    legend_below(fig, ax2)
    ax2.grid(alpha=0.3)
    return fig


def emf_figure(result) -> Figure:
    """Fig. 3: no-load back-EMF at rated speed, phases and line a-b."""
    e = result.emf
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH_IN, 3.6))
    for key, lab in (("e_a", "$e_a$"), ("e_b", "$e_b$"), ("e_c", "$e_c$")):
        ax.plot(e["angle_elec_deg"], e[key], lw=1.2, label=lab)
    ax.plot(e["angle_elec_deg"], e["e_ab"], "k", lw=1.0, label="$e_{ab}$ (line)")
    ax.set_xlabel("electrical angle (deg)")
    ax.set_ylabel("back-EMF (V)")
    ax.set_title(f"no load at {result.inputs['n_N_rpm']:g} r/min: E1 = {e['E1_rms_V']:.1f} V "
                 f"rms, THD {e['thd_pct']:.1f} %")
    ax.legend(ncol=4, loc="upper right")
    ax.grid(alpha=0.3)
    ax.set_xlim(0, 360)
    fig.tight_layout()
    return fig


def cogging_figure(result) -> Figure:
    """Fig. 4: cogging torque over one period (15 deg mechanical)."""
    c = result.cog
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH_IN, 3.4))
    ax.plot(c["angle_mech_deg"], c["torque_Nm"], "o-", ms=2.5, lw=1.0)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("rotor angle (deg mech)")
    ax.set_ylabel("cogging torque (N m)")
    ax.set_title(f"peak-to-peak {c['pp_Nm']:.2f} N m = {c['pct_rated']:.1f} % of rated (Eq. 4)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def inductance_figure(result) -> Figure:
    """Fig. 5: Ld, Lq against current on each axis, frozen permeability and
    apparent, with the paper's control and Maxwell values."""
    df = pd.DataFrame(result.inductance["rows"])
    fig, axes = plt.subplots(1, 2, figsize=(FIGURE_WIDTH_IN, 3.6), sharey=True)
    for ax, axis in zip(axes, ("d", "q")):
        d = df[df["axis"] == axis]
        ax.plot(d["i_A"], 1e3 * d["Ld_H"], "o-", label="$L_d$ frozen perm.")
        ax.plot(d["i_A"], 1e3 * d["Lq_H"], "s-", label="$L_q$ frozen perm.")
        ax.plot(d["i_A"], 1e3 * d["L_apparent_H"], "^--",
                label=r"apparent $(\psi - \psi_0)/i$, this axis")
        ax.axhline(1e3 * inputs.CONTROL_INDUCTANCE, color="k", ls=":", label="control 8.2 mH")
        ax.axhline(1e3 * inputs.MAXWELL_INDUCTANCE["Ld"], color="C0", ls=":", lw=0.8,
                   label="Maxwell $L_d$")
        ax.axhline(1e3 * inputs.MAXWELL_INDUCTANCE["Lq"], color="C1", ls=":", lw=0.8,
                   label="Maxwell $L_q$")
        ax.set_xlabel(f"$i_{axis}$ (A), other axis 0")
        ax.set_title(f"current on the {axis}-axis")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("inductance (mH)")
    axes[0].set_ylim(0, 1e3 * inputs.MAXWELL_INDUCTANCE["Lq"] * 1.15)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, frameon=False)
    fig.tight_layout(rect=(0, 0.17, 1, 1))
    return fig


def load_torque_figure(result) -> Figure:
    """Torque at rated i_q (i_d = 0) over the rotor positions, against Eq. 7."""
    ld = result.load
    s = result.scalars
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH_IN, 3.6))
    ax.plot(ld["angle_mech_deg"], ld["torque_Nm"], "o-", ms=3, label="FE (Arkkio)")
    ax.axhline(s["torque_eq7_Nm"], color="k", ls="--", label=r"Eq. 7: $1.5\,p\,\psi_f i_q$")
    ax.axhline(ld["mean_Nm"], color="C0", ls=":", label=f"FE mean {ld['mean_Nm']:.2f} N m")
    ax.set_xlabel("rotor angle (deg mech)")
    ax.set_ylabel("torque (N m)")
    ax.set_title(f"rated $i_q$ = {s['i_rated_A']:.2f} A: ripple {ld['ripple_pct']:.0f} % p-p")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=3, frameon=False)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def table3(result) -> pd.DataFrame:
    """Table 3 regenerated: the paper's value, the open FE value, what each
    is used for."""
    s = result.scalars
    rows = [
        ("Permanent-magnet flux linkage psi_f (Wb)", "0.32", f"{s['psi_f_Wb']:.3f}",
         "calibration target: turns per phase chosen so that the EMF fundamental gives it"),
        ("d-axis inductance L_d (mH)", "8.2; about 13.0", f"{1e3 * s['Ld_H']:.2f}",
         "prediction (frozen permeability, rated i_q); 8.2 mH stays the PI value"),
        ("q-axis inductance L_q (mH)", "8.2; about 14.1", f"{1e3 * s['Lq_H']:.2f}",
         "prediction (frozen permeability, rated i_q)"),
        ("No-load cogging torque, peak-to-peak (N m)", "qualitative only",
         f"{s['cogging_pp_Nm']:.2f}", "prediction; depends strongly on the assumed slot "
         "opening and pole arc"),
        ("Cogging torque / rated torque (%)", "no quantitative conclusion",
         f"{s['cogging_pct_rated']:.1f}", "Eq. 4 with T_N = 9.55 N m"),
        ("No-load EMF THD (%)", "not exported", f"{s['emf_thd_pct']:.1f}", "prediction"),
    ]
    return pd.DataFrame(rows, columns=["parameter", "paper (Table 3)", "open FE",
                                       "source and use"]).set_index("parameter")


# -- the inductance gap and the omitted geometry ---------------------------------------
def sensitivity_trend_figure(sens: pd.DataFrame, units: dict[str, tuple[float, str]],
                             base_values: dict[str, float] | None = None) -> Figure:
    """The turns-calibrated rated-point L_d against each varied input, one
    panel per input: the 2-D value and with the end-winding leakage added,
    beside the control value and Maxwell's L_d.  ``sens``: rows of
    :func:`spmsm.fe.study.sensitivity` with ``Ld_mH`` and ``Ld_ew_mH``
    columns; ``units``: input name -> (scale to the axis unit, unit);
    ``base_values``: the model's value of each input, marked."""
    names = [n for n in sens["parameter"].unique() if n != "base"]
    fig, axes = plt.subplots(1, len(names), figsize=(FIGURE_WIDTH_IN, 3.7), sharey=True,
                             layout="constrained")
    axes = np.atleast_1d(axes)
    for ax, name in zip(axes, names):
        d = sens[sens["parameter"] == name].sort_values("value")
        scale, unit = units[name]
        x = d["value"] * scale
        ax.plot(x, d["Ld_mH"], "o-", ms=3.5, label="$L_d$, 2-D FE")
        ax.plot(x, d["Ld_ew_mH"], "s--", ms=3.5, label="$L_d$ + end winding")
        ax.axhline(1e3 * inputs.CONTROL_INDUCTANCE, color="k", ls=":", lw=1.0,
                   label=f"control {1e3 * inputs.CONTROL_INDUCTANCE:.1f} mH")
        ax.axhline(1e3 * inputs.MAXWELL_INDUCTANCE["Ld"], color="C3", ls=":", lw=1.0,
                   label=f"Maxwell $L_d$ {1e3 * inputs.MAXWELL_INDUCTANCE['Ld']:.1f} mH")
        if base_values and name in base_values:
            ax.axvline(base_values[name] * scale, color="0.6", lw=0.8)
        ax.set_xlabel(f"{name} ({unit})" if unit else name)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("rated-point $L_d$ (mH)")
    legend_below(fig, axes[0], ncol=2)
    return fig


def cogging_sweep_figure(rows: pd.DataFrame, default_pole_arc: float,
                         default_opening_m: float) -> Figure:
    """Cogging peak-to-peak against the pole arc, one curve per slot
    opening (rows of :func:`spmsm.fe.cogging_sweep.cogging_sweep`), the
    model's default geometry marked."""
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH_IN, 3.9), layout="constrained")
    groups = list(rows.groupby("slot_opening_m"))
    for k, (b0, d) in enumerate(groups):
        d = d.sort_values("pole_arc")
        ax.plot(d["pole_arc"], d["pp_Nm"], "o-", ms=3.5,
                color=plt.cm.viridis(0.9 * k / max(1, len(groups) - 1)),
                label=f"slot opening {1e3 * b0:.1f} mm")
    here = rows[np.isclose(rows["pole_arc"], default_pole_arc)
                & np.isclose(rows["slot_opening_m"], default_opening_m)]
    if len(here):
        ax.plot(here["pole_arc"], here["pp_Nm"], "*", ms=13, color="C3", mfc="none",
                label="the model's assumption")
    ax.set_xlabel("pole arc (fraction of the pole pitch)")
    ax.set_ylabel("cogging torque, peak to peak (N m)")
    ax.grid(alpha=0.3)
    ax.set_ylim(bottom=0)
    legend_below(fig, ax, ncol=3)
    return fig


def load_sampling_figure(sampling: dict) -> Figure:
    """The rated-load torque over the sweep sampled at each position count
    (:func:`spmsm.fe.load_sampling.load_sampling`), with its ripple."""
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH_IN, 3.9), layout="constrained")
    runs = sorted(sampling["by_positions"].items())
    for k, (n, r) in enumerate(runs[::-1]):
        step = r["angle_mech_deg"][1] - r["angle_mech_deg"][0]
        ax.plot(r["angle_mech_deg"], r["torque_Nm"], "-" if k == 0 else "o",
                ms=4 if k else 2, lw=1.0, color=f"C{k}",
                label=f"{n} positions, {step:.2f}° apart: ripple {r['ripple_pct']:.1f} %")
    ax.set_xlabel("rotor angle (deg mech)")
    ax.set_ylabel("torque at rated $i_q$ (N m)")
    ax.grid(alpha=0.3)
    legend_below(fig, ax, ncol=1)
    return fig


def skew_figure(flat, skewed, predicted_cogging: np.ndarray | None = None) -> Figure:
    """The FE check without and with skew (two :class:`~spmsm.fe.study.FEResult`):
    the cogging torque over one cogging period (left; ``predicted_cogging``,
    N m on the same angles, drawn dotted if given) and the phase back-EMF
    over one electrical period at rated speed (right)."""
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(FIGURE_WIDTH_IN, 3.4), layout="constrained")
    label = f"{skewed.inputs['skew_deg']:g}° skew, {skewed.inputs['skew_slices']} slices"
    for r, name, style in ((flat, "no skew", "-"), (skewed, label, "-")):
        a1.plot(r.cog["angle_mech_deg"], r.cog["torque_Nm"], style, lw=1.2, label=name)
        a2.plot(r.emf["angle_elec_deg"], r.emf["e_a"], style, lw=1.2, label=name)
    if predicted_cogging is not None:
        a1.plot(flat.cog["angle_mech_deg"], predicted_cogging, "k:", lw=1.4,
                label="unskewed FE × slice factors")
    a1.set_xlabel("rotor angle (deg mech)")
    a1.set_ylabel("cogging torque (N m)")
    a2.set_xlabel("rotor angle (deg elec)")
    a2.set_ylabel("phase back-EMF $e_a$ (V)")
    for ax in (a1, a2):
        ax.axhline(0, color="k", lw=0.6)
        ax.grid(alpha=0.3)
    legend_below(fig, a1, ncol=3)
    return fig
