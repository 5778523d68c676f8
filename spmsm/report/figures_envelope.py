"""Figures of the chapter "The operating envelope"
(:mod:`spmsm.model.envelope`, :mod:`spmsm.studies.field_weakening`)."""

from __future__ import annotations

from typing import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from spmsm.model.envelope import Envelope
from spmsm.report.figures import FIGURE_WIDTH_IN, legend_below

ENVELOPE_STYLES = {"dq": ("tab:blue", "-", "dq constants (closed form, with Rs)"),
                   "fe": ("tab:red", "-", "FE flux map (numerical)"),
                   "textbook": ("0.45", "--", "textbook: Rs neglected (dq)")}
"""Colour, line style and label of each envelope of :func:`envelope_figure`."""
REGION_SHADES = {"constant_torque": ("#e8f1fa", "constant torque"),
                 "field_weakening": ("#fdf0e0", "field weakening"),
                 "mtpv": ("#eaf6ea", "MTPV")}
"""Background and label of each region of the dq envelope."""
METHOD_STYLES = {"none": ("0.35", ":", "none ($i_d$ = 0)"),
                 "feedforward": ("tab:blue", "-", "feedforward"),
                 "voltage_loop": ("tab:orange", "--", "voltage loop")}
"""Colour, line style and label of each field-weakening method."""


def _regions(env: Envelope) -> list[tuple[str, float, float]]:
    """The runs of one region along the envelope: (region, n from, n to), r/min."""
    n, reg = env.column("n_rpm"), env.column("region")
    out: list[tuple[str, float, float]] = []
    for i, r in enumerate(reg):
        if out and out[-1][0] == r:
            out[-1] = (r, out[-1][1], float(n[i]))
        else:
            out.append((r, float(n[i - 1]) if i else float(n[0]), float(n[i])))
    return out


def envelope_figure(envelopes: Mapping[str, Envelope], id0_rpm: np.ndarray,
                    id0_T_Nm: np.ndarray, point: tuple[float, float],
                    runs: Sequence[tuple[float, float]] = ()) -> Figure:
    """Largest torque (top, N m) and power (bottom, kW) against speed (r/min).

    ``envelopes``: name (``dq``, ``fe``, ``textbook``; :data:`ENVELOPE_STYLES`)
    -> :class:`~spmsm.model.envelope.Envelope`; the regions of ``dq`` are
    shaded, the base (circle) and maximum (cross) speeds of ``dq`` and
    ``fe`` marked.  ``id0_rpm``, ``id0_T_Nm``: the i_d = 0 limit curve
    (:func:`spmsm.studies.field_weakening.id0_limit_torque`); ``point``:
    the paper's operating point (r/min, N m), a star; ``runs``: further
    operating points (r/min, N m) of the chapter's closed-loop runs."""
    fig, (ax_t, ax_p) = plt.subplots(2, 1, figsize=(FIGURE_WIDTH_IN, 6.6), sharex=True,
                                     layout="constrained")
    dq = envelopes.get("dq")
    if dq is not None:
        seen = set()
        for region, n0, n1 in _regions(dq):
            shade, name = REGION_SHADES[region]
            for ax in (ax_t, ax_p):
                ax.axvspan(n0, n1, color=shade, zorder=0, lw=0,
                           label=None if region in seen or ax is ax_p else f"dq: {name}")
            seen.add(region)
    for name, env in envelopes.items():
        color, ls, label = ENVELOPE_STYLES.get(name, ("k", "-", name))
        n, T = env.column("n_rpm"), env.column("T_max_Nm")
        ax_t.plot(n, T, ls, color=color, lw=1.6, label=label)
        ax_p.plot(n, env.column("P_max_W") / 1e3, ls, color=color, lw=1.6)
        if name in ("dq", "fe"):
            T_b = np.interp(env.n_base_rpm, n, T)
            for ax, y in ((ax_t, T_b), (ax_p, T_b * env.n_base_rpm * np.pi / 30 / 1e3)):
                ax.plot(env.n_base_rpm, y, "o", color=color, ms=6, mfc="white", mew=1.5)
                ax.plot(env.n_max_rpm, 0.0, "x", color=color, ms=8, mew=2, clip_on=False)
    ok = np.isfinite(id0_T_Nm)
    ax_t.plot(id0_rpm[ok], id0_T_Nm[ok], ":", color="k", lw=1.6,
              label="$i_d$ = 0 limit (the paper's control, dq)")
    ax_p.plot(id0_rpm[ok], id0_T_Nm[ok] * id0_rpm[ok] * np.pi / 30 / 1e3, ":", color="k", lw=1.6)
    n_pt, T_pt = point
    for ax, y in ((ax_t, T_pt), (ax_p, T_pt * n_pt * np.pi / 30 / 1e3)):
        ax.plot(n_pt, y, "*", color="k", ms=13, zorder=5,
                label=f"the paper's test: {n_pt:g} r/min, {T_pt:g} N m" if ax is ax_t else None)
    for i, (n_r, T_r) in enumerate(runs):
        for ax, y in ((ax_t, T_r), (ax_p, T_r * n_r * np.pi / 30 / 1e3)):
            ax.plot(n_r, y, "s", color="tab:green", ms=6, zorder=5,
                    label="this chapter's closed-loop runs" if ax is ax_t and i == 0 else None)
    ax_t.plot([], [], "o", color="0.3", mfc="white", mew=1.5, label="base speed (at $I_{max}$)")
    ax_t.plot([], [], "x", color="0.3", mew=2, label="maximum speed")
    ax_t.set_ylabel("largest torque (N m)")
    ax_p.set_ylabel("largest power (kW)")
    ax_p.set_xlabel("speed n (r/min)")
    ax_t.set_ylim(0, None)
    ax_p.set_ylim(0, None)
    ax_p.set_xlim(0, None)
    for ax in (ax_t, ax_p):
        ax.grid(alpha=0.3)
    legend_below(fig, ax_t, ncol=2)
    return fig


def fw_traces_figure(runs: Mapping[str, object], u_max_V: float, fw_margin: float,
                     t_from_s: float = 0.0) -> Figure:
    """Time traces of one speed under each method: speed (r/min), i_d and
    i_q (A), and |u|/u_max, from ``t_from_s`` (s) to the end.  ``runs``:
    method -> :class:`spmsm.sim.run.Run` (:func:`spmsm.studies.
    field_weakening.closed_loop_runs`); the voltage panel marks the limit 1
    and the methods' target ``fw_margin``."""
    fig, axes = plt.subplots(4, 1, figsize=(FIGURE_WIDTH_IN, 7.6), sharex=True,
                             layout="constrained")
    first = next(iter(runs.values()))
    sc = first.params.scenario
    for method, run in runs.items():
        color, ls, label = METHOD_STYLES.get(method, ("k", "-", method))
        tr = run.trace[run.trace["t_s"] >= t_from_s]
        t = tr["t_s"].to_numpy()
        u = np.hypot(tr["ud_V"], tr["uq_V"]).to_numpy() / u_max_V
        for ax, y in zip(axes, (tr["n_rpm"], tr["id_A"], tr["iq_A"], u)):
            ax.plot(t, y, ls, color=color, lw=1.3, label=label)
    axes[0].plot(first.trace["t_s"], first.trace["n_ref_rpm"], color="k", lw=0.8, alpha=0.6,
                 label="reference")
    axes[3].axhline(1.0, color="k", lw=0.9, label="limit $V_{dc}/\\sqrt{3}$")
    axes[3].axhline(fw_margin, color="k", lw=0.9, ls="-.", label=f"target {fw_margin:g}")
    for ax in axes:
        for t_l in (sc.t_load_on, sc.t_load_off):
            ax.axvline(t_l, color="0.6", lw=0.7)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("n (r/min)")
    axes[1].set_ylabel("$i_d$ (A)")
    axes[2].set_ylabel("$i_q$ (A)")
    axes[3].set_ylabel("|u| / $u_{max}$")
    axes[3].set_ylim(0.8, 1.03)           # the limit and the target; transients dip below
    axes[3].set_xlabel("time (s); the load acts between the grey lines")
    handles, labels = axes[0].get_legend_handles_labels()
    h3, l3 = axes[3].get_legend_handles_labels()
    extra = [(h, lab) for h, lab in zip(h3, l3) if lab not in labels]
    legend_below(fig, axes[0], ncol=3, handles=handles + [h for h, _ in extra],
                 labels=labels + [lab for _, lab in extra])
    return fig


__all__ = ["ENVELOPE_STYLES", "REGION_SHADES", "METHOD_STYLES", "envelope_figure",
           "fw_traces_figure"]
