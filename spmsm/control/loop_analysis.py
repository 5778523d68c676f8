"""The loop figures a drive engineer reads beside the Bode plots: the
sensitivity |S(jw)| with its peak M_s, the dynamic stiffness from load
torque to speed (what the load drop measures), and the current loop's
small-signal step response.  Linear models of :mod:`spmsm.control.loops`
(no limits, exact decoupling).

Frequencies in rad/s up to each loop's Nyquist frequency pi/T.
"""

from __future__ import annotations

import control as ct
import numpy as np
import pandas as pd

from spmsm.control import loops
from spmsm.control.margins import N_GRID, nyquist_frequency, response
from spmsm.control.tuning import Gains
from spmsm.model.parameters import Parameters


def _grid(sys, n: int) -> np.ndarray:
    w_nyq = nyquist_frequency(sys)
    return np.geomspace(w_nyq * 1e-4, w_nyq, n)


def open_loop(params: Parameters, gains: Gains, loop: str):
    """The loop gain of ``loop`` (``current`` or ``speed``)."""
    if loop == "current":
        return loops.current_open_loop(params, gains)
    if loop == "speed":
        return loops.speed_open_loop(params, gains)
    raise ValueError(f"loop must be 'current' or 'speed' (got {loop!r})")


def sensitivity(params: Parameters, gains: Gains, loop: str, n: int = N_GRID) -> pd.DataFrame:
    """|S| = |1/(1 + L)| of ``loop``: columns ``omega_rad_s``,
    ``S_abs`` and ``S_dB``; ``attrs["stable"]``: whether the closed loop is
    stable, and ``attrs["Ms"]`` the peak of |S| over the grid when it is,
    NaN when it is not (a sensitivity peak measures the robustness of a
    stable loop; for an unstable one the number means nothing)."""
    L = open_loop(params, gains, loop)
    w = _grid(L, n)
    s_abs = 1.0 / np.abs(1.0 + response(L, w))
    df = pd.DataFrame({"omega_rad_s": w, "S_abs": s_abs, "S_dB": 20.0 * np.log10(s_abs)})
    stable = loops.is_stable(ct.feedback(L, 1))
    df.attrs["stable"] = stable
    df.attrs["Ms"] = float(s_abs.max()) if stable else float("nan")
    return df


def load_to_speed(params: Parameters, gains: Gains, omega: np.ndarray) -> np.ndarray:
    """Frequency response (complex, rad/s per N m) from the load torque T_L,
    held over each Tsw, to the measured speed, with both loops closed:
    G_L / (1 + C G_u) at z = exp(j omega Tsw), G_u and G_L the two inputs of
    :func:`spmsm.control.loops.speed_plant` (the i_q* input with the speed
    loop's delay) and C the speed PI."""
    plant = loops.speed_plant(params, gains, with_load=True)
    C = loops.speed_controller(params, gains)
    z = np.exp(1j * np.asarray(omega) * params.timing.Tsw)
    A, B, Cm, D = (np.asarray(m) for m in (plant.A, plant.B, plant.C, plant.D))
    eye = np.eye(A.shape[0])
    g = np.array([Cm @ np.linalg.solve(zi * eye - A, B) + D for zi in z])[:, 0, :]
    c = response(C, np.asarray(omega))
    return g[:, 1] / (1.0 + c * g[:, 0])


def dynamic_stiffness(params: Parameters, gains: Gains, n: int = 600) -> pd.DataFrame:
    """|T_L / omega| (N m per rad/s) of the closed speed loop: columns
    ``omega_rad_s``, ``stiffness_Nm_s_rad``; and ``attrs["min"]``, its
    least value over the grid (the frequency where a load disturbance moves
    the speed most), with ``attrs["omega_min_rad_s"]``."""
    L = loops.speed_open_loop(params, gains)
    w = _grid(L, n)
    stiff = 1.0 / np.abs(load_to_speed(params, gains, w))
    df = pd.DataFrame({"omega_rad_s": w, "stiffness_Nm_s_rad": stiff})
    k = int(np.argmin(stiff))
    df.attrs.update({"min": float(stiff[k]), "omega_min_rad_s": float(w[k])})
    return df


def current_step(params: Parameters, gains: Gains, n_samples: int = 40) -> pd.DataFrame:
    """Small-signal unit step of the current loop i/i* (q axis), sampled at
    Tsi: columns ``t_s``, ``i_per_iref``; ``attrs``: ``overshoot_pct``
    and ``t_90_s`` (first sample at or above 90 %)."""
    T = loops.current_closed_loop(params, gains)
    t = np.arange(n_samples + 1) * params.timing.Tsi
    resp = ct.step_response(T, T=t)
    y = np.squeeze(np.asarray(resp.outputs))
    df = pd.DataFrame({"t_s": t, "i_per_iref": y})
    above = np.nonzero(y >= 0.9)[0]
    df.attrs.update({"overshoot_pct": float(max(y.max() - 1.0, 0.0) * 100.0),
                     "t_90_s": float(t[above[0]]) if above.size else float("nan")})
    return df
