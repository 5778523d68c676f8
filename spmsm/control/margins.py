"""Phase and gain margins of a discrete loop gain: one routine, vectorised
over a gain factor.

The loop gain of a sampled system is evaluated once on the unit circle, on a
logarithmic grid from 1e-6 of the Nyquist frequency pi/T up to and including
pi/T (:func:`frequency_response`).  :func:`margins_from_response` then gives
the margins of k·H for any number of positive factors k at once:

* gain crossover: where |k H| falls through 1 (log-magnitude and unwrapped
  phase interpolated linearly in log omega between grid points; with
  ``refine`` the crossing is then solved on the exact response); the phase
  margin is 180 deg + arg H there, wrapped to (-180, 180], the least over
  all crossings;
* phase crossovers: where H is real and negative, including the Nyquist
  frequency itself whenever H(-1) < 0 (an open loop of a sampled system is
  real there).  They do not move with k > 0, so the gain margin is
  GM_1 − 20 log10 k dB.

``control.margin`` is not used: it misses the crossing at Nyquist and
reports spurious ones at omega = 0 for loops with an integrator.  Scaling
both gains of a PI by one factor scales its transfer function by that
factor, which is why one response serves a whole row of a gain-scale map
(:mod:`spmsm.studies.stability_map`).

Units: omega in rad/s, phase margins in degrees, gain margins in dB.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import control as ct
import numpy as np
from scipy.optimize import brentq

N_GRID = 6000
"""Grid points of a response for the gain-scale map (6 decades)."""
N_GRID_FINE = 20000
"""Grid points for the margins of a single loop."""


def response(sys, omega: np.ndarray) -> np.ndarray:
    """Complex frequency response of a discrete system at ``omega`` (rad/s):
    ``sys(exp(j omega T))``, same shape as ``omega``."""
    omega = np.asarray(omega, dtype=float)
    z = np.exp(1j * omega * sys.dt)
    if isinstance(sys, ct.StateSpace) and sys.nstates > 1 and sys.ninputs == sys.noutputs == 1:
        try:
            return _state_space_response(sys, z.ravel()).reshape(omega.shape)
        except np.linalg.LinAlgError:
            pass                                    # a point on a pole: python-control's rule
    return np.asarray(sys(z), dtype=complex).reshape(omega.shape)


def _state_space_response(sys, z: np.ndarray) -> np.ndarray:
    """C (zI - A)^-1 B + D of a single-input single-output state space at each
    point of ``z`` (1-D), in one stacked solve.  python-control (without
    slycot) solves point by point in a Python loop, which took 60 % of the
    tuning chapter; each point here is the same LAPACK solve and product of
    the same numbers, so the values are the same to the last bit."""
    n = sys.nstates
    shifted = z[:, None, None] * np.eye(n) - sys.A                 # (k, n, n)
    x = np.linalg.solve(shifted, np.broadcast_to(sys.B, (len(z), n, 1)))
    return (sys.C @ x + sys.D)[:, 0, 0]


def nyquist_frequency(sys) -> float:
    """pi / T, rad/s."""
    return math.pi / sys.dt


@dataclass(frozen=True)
class FrequencyResponse:
    """A loop H on a grid: ``omega`` (rad/s, ascending, last point the Nyquist
    frequency), complex ``h`` (same shape), the transfer function ``tf`` and
    its numerator and denominator (descending powers of z) for the
    closed-loop poles."""

    omega: np.ndarray
    h: np.ndarray
    num: np.ndarray
    den: np.ndarray
    tf: object


def frequency_response(open_loop, n_grid: int = N_GRID) -> FrequencyResponse:
    """Frequency response of a discrete loop gain from 1e-6 Nyquist up to and
    including the Nyquist frequency pi/T.

    The system is first converted to a transfer function, whose evaluation
    on the unit circle is fast; for the loops of :mod:`spmsm.control.loops`
    it agrees with the state-space response to about 1e-6 relative.
    """
    tf = ct.tf(open_loop)
    w_nyq = nyquist_frequency(tf)
    omega = np.geomspace(w_nyq * 1e-6, w_nyq, n_grid)
    num = np.atleast_1d(np.squeeze(np.asarray(tf.num[0][0], dtype=float)))
    den = np.atleast_1d(np.squeeze(np.asarray(tf.den[0][0], dtype=float)))
    return FrequencyResponse(omega, response(tf, omega), num, den, tf)


def _wrap_deg(x):
    """Angles in degrees mapped to (-180, 180]."""
    return -((-np.asarray(x) + 180.0) % 360.0 - 180.0)


def margins_from_response(fr: FrequencyResponse, k: Sequence[float] | np.ndarray,
                          refine: bool = False) -> dict[str, np.ndarray]:
    """Margins of the loops k·H for every positive factor in ``k``.

    Returns arrays, one entry per factor: ``pm_deg`` (least phase margin over
    the gain crossovers; NaN if |k H| never falls through 1), ``wc_rad_s``
    (that crossover), ``gm_dB`` (least gain margin over the phase crossovers,
    +inf if none), ``wp_rad_s`` (that phase crossover) and ``ms``, the peak
    of the sensitivity |1/(1 + k H)| over the grid up to Nyquist (the
    inverse of the least distance of the Nyquist curve from -1).  With ``refine``
    each crossing found on the grid is solved on the exact response (Brent's
    method inside its grid interval), for single loops where the last digits
    matter; the map leaves it off.
    """
    k = np.atleast_1d(np.asarray(k, dtype=float))
    logw = np.log(fr.omega)
    logm = np.log(np.abs(fr.h))
    phase = np.unwrap(np.angle(fr.h))
    exact = (lambda x: complex(response(fr.tf, np.array([x]))[0])) if refine else None
    # --- gain crossovers: log|H| falls through the level -log k
    level = -np.log(k)[:, None]                                  # (nk, 1)
    m0, m1 = logm[None, :-1], logm[None, 1:]
    cross = (m0 >= level) & (m1 < level)                         # (nk, nw-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(cross, (m0 - level) / (m0 - m1), 0.0)
    ph = phase[:-1] + t * (phase[1:] - phase[:-1])
    wc_all = np.exp(logw[:-1] + t * (logw[1:] - logw[:-1]))
    if refine:
        for i, j in zip(*np.nonzero(cross)):
            lo, hi = fr.omega[j], fr.omega[j + 1]
            wc = brentq(lambda x: k[i] * abs(exact(x)) - 1.0, lo, hi, xtol=1e-12 * hi)
            wc_all[i, j] = wc
            ph[i, j] = math.atan2(exact(wc).imag, exact(wc).real)
    pm_all = np.where(cross, _wrap_deg(np.degrees(ph) + 180.0), np.inf)
    idx = np.argmin(pm_all, axis=1)
    rows = np.arange(len(k))
    has = cross.any(axis=1)
    pm = np.where(has, pm_all[rows, idx], np.nan)
    wc = np.where(has, wc_all[rows, idx], np.nan)
    # --- phase crossovers: Im H changes sign with Re H < 0, and Nyquist
    im = fr.h.imag
    cand_w, cand_mag = [], []
    for j in np.nonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0)[0]:
        s = im[j] / (im[j] - im[j + 1])
        re = fr.h.real[j] + s * (fr.h.real[j + 1] - fr.h.real[j])
        if re < 0.0:
            wp = math.exp(logw[j] + s * (logw[j + 1] - logw[j]))
            mag = math.exp(logm[j] + s * (logm[j + 1] - logm[j]))
            if refine:
                wp = brentq(lambda x: exact(x).imag, fr.omega[j], fr.omega[j + 1],
                            xtol=1e-12 * fr.omega[j + 1])
                mag = abs(exact(wp))
            cand_w.append(wp)
            cand_mag.append(mag)
    last = fr.h[-1]
    if last.real < 0.0 and abs(last.imag) <= 1e-6 * abs(last):
        cand_w.append(float(fr.omega[-1]))
        cand_mag.append(float(abs(last)))
    if cand_w:
        g1 = -20.0 * np.log10(np.array(cand_mag))
        j = int(np.argmin(g1))
        gm = g1[j] - 20.0 * np.log10(k)
        wp = np.full(len(k), cand_w[j])
    else:
        gm = np.full(len(k), np.inf)
        wp = np.full(len(k), np.nan)
    # --- sensitivity peak: max over the grid of |1 / (1 + k H)|
    ms = np.max(1.0 / np.abs(1.0 + k[:, None] * fr.h[None, :]), axis=1)
    return {"pm_deg": pm, "wc_rad_s": wc, "gm_dB": gm, "wp_rad_s": wp, "ms": ms}


def stability_margins(open_loop, n_grid: int = N_GRID_FINE) -> tuple[float, float, float, float]:
    """Margins of one loop gain: ``(crossover_rad_s, phase_margin_deg,
    phase_crossover_rad_s, gain_margin_dB)`` (NaN/inf where there is no
    crossing), by :func:`margins_from_response` with ``refine``."""
    m = margins_from_response(frequency_response(open_loop, n_grid), (1.0,), refine=True)
    return (float(m["wc_rad_s"][0]), float(m["pm_deg"][0]), float(m["wp_rad_s"][0]),
            float(m["gm_dB"][0]))


def closed_loop_stable(fr: FrequencyResponse, k: Sequence[float] | np.ndarray) -> np.ndarray:
    """Whether 1 + k H(z) = 0 has all roots strictly inside the unit circle,
    for each factor in ``k`` (roots of den + k num)."""
    k = np.atleast_1d(np.asarray(k, dtype=float))
    n = max(len(fr.num), len(fr.den))
    num = np.pad(fr.num, (n - len(fr.num), 0))
    den = np.pad(fr.den, (n - len(fr.den), 0))
    out = np.empty(len(k), dtype=bool)
    for i, ki in enumerate(k):
        out[i] = bool(np.all(np.abs(np.roots(den + ki * num)) < 1.0))
    return out
