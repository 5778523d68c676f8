"""Figures of the chapter "Average against switching inverter".

Each function takes runs or frames of :mod:`spmsm.studies.inverter_check`
and returns a :class:`matplotlib.figure.Figure`; none shows, saves or
simulates anything.

* :func:`waveforms_figure` -- one carrier period and one electrical period
  of phase-a voltage and current;
* :func:`ripple_figure` -- the phase-current ripple at the rated point;
* :func:`load_step_overlay` -- the speed around the load step under each
  inverter model;
* :func:`dead_time_figure` -- the mean phase-voltage error per carrier
  period against the phase current, with and without compensation.
"""

from __future__ import annotations

from typing import Mapping

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from spmsm.model.parameters import Parameters
from spmsm.report.figures import FIGURE_WIDTH_IN
from spmsm.sim.run import Run
from spmsm.studies.inverter_check import Ripple, carrier_period_means


VARIANT_STYLES = {
    "average": dict(color="k", lw=2.2, ls="-"),
    "switching, no dead time": dict(color="tab:blue", lw=1.4, ls="--"),
    "switching, dead time": dict(color="tab:red", lw=1.4, ls="-"),
    "switching, compensated": dict(color="tab:green", lw=1.4, ls=":"),
}


def _slice(run: Run, t0: float, t1: float) -> pd.DataFrame:
    tr = run.trace
    return tr[(tr.t_s >= t0 - 1e-12) & (tr.t_s <= t1 + 1e-12)]


def waveforms_figure(params: Parameters, run: Run, t_carrier: float,
                     window: tuple[float, float]) -> Figure:
    """Top: one carrier period from ``t_carrier`` (s) of the phase-a voltage
    against the neutral (V) with the voltage asked for, and of the phase-a
    current (A).  Bottom: the electrical periods of ``window`` (s): the
    phase-a voltage averaged over each carrier period, and the current.
    ``run``: a fine-step run of the switching model (``params``)."""
    Tp = 1.0 / params.inverter.f_pwm
    fig, axes = plt.subplots(2, 2, figsize=(FIGURE_WIDTH_IN, 5.2), layout="constrained")
    w = _slice(run, t_carrier, t_carrier + Tp)
    t_us = (w.t_s - t_carrier) * 1e6
    ax = axes[0, 0]
    ax.step(t_us, w.ua_V, where="post", color="tab:blue", label="$u_a$")
    ax.plot(t_us, w.ua_ref_V, color="k", ls="--", label="asked for")
    ax.set(xlabel="t in the period (µs)", ylabel="phase-a voltage (V)",
           title="one carrier period")
    ax.legend(loc="lower center")
    ax = axes[0, 1]
    ax.plot(t_us, w.ia_A, color="tab:red")
    ax.set(xlabel="t in the period (µs)", ylabel="phase-a current (A)",
           title="one carrier period")
    t0, t1 = window
    u_mean = carrier_period_means(params, run, "ua_V", t0, t1)
    t_mid = t0 + (np.arange(len(u_mean)) + 0.5) * Tp
    wl = _slice(run, t0, t1)
    ax = axes[1, 0]
    ax.plot((t_mid - t0) * 1e3, u_mean, color="tab:blue", lw=1.0)
    ax.set(xlabel=f"t − {t0:g} s (ms)", ylabel="period-mean $u_a$ (V)",
           title="electrical periods")
    ax = axes[1, 1]
    ax.plot((wl.t_s - t0) * 1e3, wl.ia_A, color="tab:red", lw=0.8)
    ax.set(xlabel=f"t − {t0:g} s (ms)", ylabel="phase-a current (A)",
           title="electrical periods")
    for a in axes.flat:
        a.grid(alpha=0.3)
    return fig


ZOOM_CARRIER_PERIODS = 4
"""Carrier periods the zoom of :func:`ripple_figure` shows at full resolution."""


def _per_period(values: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Least, mean and greatest of ``values`` over each run of ``steps``
    samples (a carrier period): three arrays of shape (periods,)."""
    chunks = values[: len(values) // steps * steps].reshape(-1, steps)
    return chunks.min(axis=1), chunks.mean(axis=1), chunks.max(axis=1)


def ripple_figure(ripple: Ripple) -> Figure:
    """The phase-a current minus its fundamental (A, top) and the q-axis
    current (A, bottom) at the rated point.  Left, over ``ripple.window``:
    the band each carrier period spans (shaded) and its mean (line), since a
    trace at 10 kHz switching is a solid band at this width.  Right: the
    first :data:`ZOOM_CARRIER_PERIODS` carrier periods at full resolution."""
    t0, t1 = ripple.window
    w = _slice(ripple.run, t0, t1 - 1e-9)
    i_a = w.ia_A.to_numpy()
    spec = np.fft.rfft(i_a) / len(i_a)
    n = np.arange(len(i_a))
    periods = int(round(np.argmax(np.abs(spec[1:])) + 1))
    fundamental = 2.0 * (spec[periods] * np.exp(2j * np.pi * periods * n / len(i_a))).real
    ripple_a = i_a - fundamental - spec[0].real
    steps = ripple.run.params.steps_per_carrier
    t_ms = (w.t_s.to_numpy() - t0) * 1e3
    t_period_ms = _per_period(t_ms, steps)[1]
    fig, axes = plt.subplots(2, 2, figsize=(FIGURE_WIDTH_IN, 4.8), layout="constrained",
                             gridspec_kw={"width_ratios": (2.2, 1.0)}, sharex="col")
    zoom = slice(0, ZOOM_CARRIER_PERIODS * steps)
    for row, (values, colour, ylabel) in enumerate((
            (ripple_a, "tab:red", "$i_a$ − fundamental (A)"),
            (w.iq_A.to_numpy(), "tab:purple", "$i_q$ (A)"))):
        lo, mean, hi = _per_period(values, steps)
        ax, ax_zoom = axes[row]
        ax.fill_between(t_period_ms, lo, hi, color=colour, alpha=0.25, lw=0,
                        label="range in each carrier period")
        ax.plot(t_period_ms, mean, color=colour, lw=1.0, label="carrier-period mean")
        ax.set_ylabel(ylabel)
        ax_zoom.plot(t_ms[zoom] * 1e3, values[zoom], color=colour, lw=0.9)
        ax_zoom.set_ylim(ax.get_ylim())
        ax_zoom.tick_params(labelleft=False)
        for a in (ax, ax_zoom):
            a.grid(alpha=0.3)
    axes[0, 0].set_title(f"phase current ripple, {ripple.i_ripple_pp_A:.2f} A p-p", fontsize=10)
    axes[0, 1].set_title(f"first {ZOOM_CARRIER_PERIODS} carrier periods", fontsize=10)
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside lower center", ncol=2,
               frameon=False)
    axes[1, 0].set_xlabel(f"t − {t0:g} s (ms)")
    axes[1, 1].set_xlabel(f"t − {t0:g} s (µs)")
    return fig


def load_step_overlay(runs: Mapping[str, Run], t_load_on: float,
                      span: tuple[float, float] = (-0.002, 0.02)) -> Figure:
    """Top: speed (r/min) around the load step for each inverter model
    (``runs``, the first is the reference); bottom: each model's speed minus
    the first's (r/min)."""
    fig, (ax, ax_d) = plt.subplots(2, 1, sharex=True, figsize=(FIGURE_WIDTH_IN, 5.4),
                                   layout="constrained")
    names = list(runs)
    ref = _slice(runs[names[0]], t_load_on + span[0], t_load_on + span[1])
    for name, run in runs.items():
        w = _slice(run, t_load_on + span[0], t_load_on + span[1])
        t_ms = (w.t_s - t_load_on) * 1e3
        style = VARIANT_STYLES.get(name, {})
        ax.plot(t_ms, w.n_rpm, label=name, **style)
        ax_d.plot(t_ms, w.n_rpm.to_numpy() - ref.n_rpm.to_numpy(), **style)
    for a in (ax, ax_d):
        a.axvline(0.0, color="0.5", lw=0.8)
        a.grid(alpha=0.3)
    ax_d.set_xlabel("time after the load step (ms)")
    ax.set_ylabel("speed (r/min)")
    ax_d.set_ylabel(f"speed − {names[0]} (r/min)")
    ax.legend()
    return fig


def dead_time_figure(distortion: pd.DataFrame) -> Figure:
    """Mean phase-a voltage error per carrier period (V) against the period's
    mean phase-a current (A), without and with sign compensation; the
    levels -(2/3) and -(4/3) t_dead f_pwm Vdc (and their negatives) that a
    phase sees when no current is near zero."""
    unit = distortion.attrs["unit_V"]
    fig, ax = plt.subplots(figsize=(FIGURE_WIDTH_IN, 3.6), layout="constrained")
    for comp, colour in (("none", "tab:red"), ("sign", "tab:green")):
        d = distortion[distortion.dead_time_comp == comp]
        ax.plot(d.i_a_A, d.error_V, ".", ms=3, color=colour,
                label=f"dead_time_comp = {comp}")
    for level in (2 / 3, 4 / 3):
        for sign in (1, -1):
            ax.axhline(sign * level * unit, color="0.6", lw=0.7, ls="--")
    ax.set(xlabel="period-mean phase-a current (A)",
           ylabel="mean phase-a voltage error (V)")
    ax.legend(markerscale=3)
    ax.grid(alpha=0.3)
    return fig
