"""Performance indicators of Section 4 and Eq. 14-15.

The simulation kernel evaluates the indicators while it runs (a batch of a
thousand runs cannot keep its time series), so every indicator is written
here as a small *streaming* update that sees one sample at a time.  The array
functions at the bottom feed a whole signal through the very same updates,
so that a recorded trace, a synthetic test signal and the kernel agree by
construction.

Definitions (n in r/min, t in s):

* start time — the instant from which the speed stays inside the band
  ``n_ref (1 +- band)`` for the rest of the start-up window [0, t_load_on)
  ("measured within a sustained +-2 % speed band", Section 4);
* maximum overshoot — ``(max n - n_ref) / n_ref * 100`` over [0, t_load_on);
* load drop — ``n_ref - min n`` over [t_load_on, t_load_off] (Eq. 15);
* recovery time — from t_load_on to the instant from which the speed stays
  inside the band until t_load_off;
* i_q tracking error — ``sqrt(mean((i_q - i_q*)^2))`` (Eq. 15), the mean
  taken over time over the whole run (the paper does not give the window);
* F — ``M_p + 0.01 dn_load + 100 t_rec + 2 e_iq`` (Eq. 14).

What the limits did, and the status these indicators are reported under
(``ok``, ``limited``, ``not_settled``, ``not_reached``, ``unstable``), is
decided by the kernel: ``shortfall_rpm`` (n_ref - n at the end of a phase the
drive could not finish within its limits), ``v_limit_time_s`` and
``i_limit_time_s`` (how long the voltage and the current limit acted); see
:mod:`spmsm.sim.kernel`.

A band entry instant is interpolated linearly between the two samples that
straddle the band edge, so that it does not jump by a whole step when the
step changes.
"""

from __future__ import annotations

import math

import numpy as np
from spmsm.base.jit import compiled

NAN = math.nan


@compiled
def band_entry_update(entry: float, t_prev: float, x_prev: float,
                      t: float, x: float, lo: float, hi: float) -> float:
    """One sample of a sustained-band tracker.

    ``entry`` is the instant from which the signal has stayed inside
    [lo, hi], or NaN while it is outside.  Pass ``t_prev = NaN`` for the first
    sample.  Returns the new ``entry``.
    """
    if x < lo or x > hi:
        return NAN
    if not math.isnan(entry):
        return entry
    if math.isnan(t_prev):
        return t
    edge = hi if x_prev > hi else lo
    dx = x - x_prev
    if dx == 0.0:
        return t
    return t_prev + (edge - x_prev) / dx * (t - t_prev)


@compiled
def level_crossing_update(crossed: float, t_prev: float, x_prev: float,
                          t: float, x: float, level: float) -> float:
    """First upward crossing of ``level`` (interpolated), NaN until it happens."""
    if not math.isnan(crossed) or x < level:
        return crossed
    if math.isnan(t_prev) or x == x_prev:
        return t
    return t_prev + (level - x_prev) / (x - x_prev) * (t - t_prev)


def sustained_band_entry(t: np.ndarray, x: np.ndarray, lo: float, hi: float) -> float:
    """Instant from which ``x`` stays inside [lo, hi] until the end of the
    signal, or NaN if its last sample is outside.  ``t``, ``x``: shape (n,)."""
    entry, tp, xp = NAN, NAN, NAN
    for ti, xi in zip(np.asarray(t, float), np.asarray(x, float)):
        entry = band_entry_update(entry, tp, xp, ti, xi, lo, hi)
        tp, xp = ti, xi
    return entry


def first_crossing(t: np.ndarray, x: np.ndarray, level: float) -> float:
    """First instant at which ``x`` rises through ``level``, NaN if never."""
    c, tp, xp = NAN, NAN, NAN
    for ti, xi in zip(np.asarray(t, float), np.asarray(x, float)):
        c = level_crossing_update(c, tp, xp, ti, xi, level)
        tp, xp = ti, xi
    return c


def start_time(t, n_rpm, n_ref: float, band: float, t_load_on: float) -> float:
    """Start time, s: sustained entry into n_ref(1 +- band) before t_load_on."""
    m = np.asarray(t) < t_load_on
    return sustained_band_entry(np.asarray(t)[m], np.asarray(n_rpm)[m],
                                n_ref * (1 - band), n_ref * (1 + band))


def overshoot_pct(t, n_rpm, n_ref: float, t_load_on: float) -> float:
    """Maximum overshoot over the start-up window, % of n_ref."""
    m = np.asarray(t) < t_load_on
    return (float(np.max(np.asarray(n_rpm)[m])) - n_ref) / n_ref * 100.0


def load_drop_rpm(t, n_rpm, n_ref: float, t_load_on: float, t_load_off: float) -> float:
    """Eq. 15: n_ref - min n over the load window, r/min."""
    t = np.asarray(t)
    m = (t >= t_load_on) & (t < t_load_off)
    return n_ref - float(np.min(np.asarray(n_rpm)[m]))


def recovery_time(t, n_rpm, n_ref: float, band: float,
                  t_load_on: float, t_load_off: float) -> float:
    """Time from t_load_on until the speed stays in the band up to t_load_off, s."""
    t = np.asarray(t)
    m = (t >= t_load_on) & (t < t_load_off)
    entry = sustained_band_entry(t[m], np.asarray(n_rpm)[m],
                                 n_ref * (1 - band), n_ref * (1 + band))
    return entry - t_load_on


def iq_error_rms(t, iq, iq_ref) -> float:
    """Eq. 15: root-mean-square q-axis current tracking error, A.

    The mean is a time average over [t[0], t[-1]]: ``iq_ref[k]`` is the
    reference held from ``t[k]`` to ``t[k+1]`` (a sampled controller's
    output), and the squared error is integrated by the trapezoidal rule over
    each such interval.  ``t``, ``iq``, ``iq_ref``: shape (n,).
    """
    t = np.asarray(t, float)
    iq = np.asarray(iq, float)
    r = np.asarray(iq_ref, float)[:-1]
    e0, e1 = iq[:-1] - r, iq[1:] - r
    sq = np.sum(0.5 * np.diff(t) * (e0 * e0 + e1 * e1))
    return float(np.sqrt(sq / (t[-1] - t[0])))


def cost_F(overshoot: float, load_drop: float, recovery: float, iq_error: float) -> float:
    """Eq. 14: F = M_p + 0.01 dn_load + 100 t_rec + 2 e_iq.

    Units as the paper tabulates them: M_p in %, dn_load in r/min, t_rec in s,
    e_iq in A.
    """
    return overshoot + 0.01 * load_drop + 100.0 * recovery + 2.0 * iq_error
