"""Linear analysis of the two loops, and open-loop checks of the plant.

The paper tunes its PI gains from the motor parameters (Eq. 12-13) but never
shows what bandwidth and stability margins they give in the *discrete*
controller it simulates.  This module computes them with python-control.

Current loop (one axis, sampled every Tsi)
    After ideal dq decoupling the plant of one axis is ``1/(L s + R)``
    (Eq. 12).  Between two current samples the inverter holds the voltage, so
    the plant seen by the discrete PI is its zero-order-hold equivalent at
    Tsi.  The PI is the one of :mod:`spmsm.controller` in the integrator form
    ``params.reading.current_integrator``, and ``current_delay = 1`` adds one
    sample of computation delay ``1/z``.

Speed loop (sampled every Tsw)
    The speed PI commands ``i_q*``; the closed current loop (at Tsi) drives
    ``K_t/(J s + B)`` (Eq. 8, 11).  The speed PI holds ``i_q*`` for
    ``N = Tsw/Tsi`` current samples, so the plant seen by the speed PI is the
    closed current loop and the mechanics *lifted* to Tsw: the exact
    sampled-data model, not a first-order approximation of the inner loop.
    The PI form is ``params.reading.speed_integrator``; ``speed_delay = 1``
    adds ``1/z``; ``speed_measurement = 'average'`` measures the mean speed
    over the last Tsw instead of the instantaneous one.

Both are linear models: limits are not active, the decoupling is exact and
the speed is constant within the current loop's horizon (so the back-EMF is
compensated).  Margins are those of the open loop broken at the controller
output; the closed-loop bandwidth is the lowest frequency at which the gain
from reference to measured output has fallen 3 dB below its DC value.

The last section simulates the plant alone (no controller) with RK4 on
:func:`spmsm.model.plant.derivatives`, for the open-loop checks of the dq model.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Iterable, Sequence

import control as ct
import numpy as np
import pandas as pd
from scipy.optimize import brentq

from spmsm.model.parameters import Motor, Parameters
from spmsm.model.plant import derivatives, steady_state, torque
from spmsm.model.rated import torque_constant
from spmsm.paper.printed import TABLE4
from spmsm.control.tuning import SCHEMES, Gains, scheme

# ---------------------------------------------------------------------------
# building blocks
# ---------------------------------------------------------------------------


def z_operator(T: float) -> ct.TransferFunction:
    """The shift operator ``z`` as a discrete transfer function of period T, s."""
    return ct.tf([1.0, 0.0], [1.0], T)


def pi_controller(Kp: float, Ki: float, T: float, form: str) -> ct.TransferFunction:
    """Discrete PI of :mod:`spmsm.controller` as a transfer function E -> U.

    ``Kp`` and ``Ki`` in the loop's units (e.g. V/A and V/(A s)), ``T`` the
    sampling period in s.  Integrator forms:

    * ``forward``:      C(z) = Kp + Ki T / (z - 1)
    * ``backward``:     C(z) = Kp + Ki T z / (z - 1)
    * ``trapezoidal``:  C(z) = Kp + Ki T (z + 1) / (2 (z - 1))
    """
    KiT = Ki * T
    if form == "forward":
        num = [Kp, KiT - Kp]
    elif form == "backward":
        num = [Kp + KiT, -Kp]
    elif form == "trapezoidal":
        num = [Kp + 0.5 * KiT, 0.5 * KiT - Kp]
    else:
        raise ValueError(f"unknown integrator form '{form}'")
    return ct.tf(num, [1.0, -1.0], T)


def delay(samples: int, T: float) -> ct.TransferFunction:
    """``z**-samples`` at period T (computation delay)."""
    return ct.tf([1.0], [1.0] + [0.0] * int(samples), T)


def axis_inductance(motor: Motor, axis: str) -> float:
    """``Ld`` or ``Lq``, H."""
    if axis not in ("d", "q"):
        raise ValueError(f"axis must be 'd' or 'q' (got {axis!r})")
    return motor.Ld if axis == "d" else motor.Lq


# ---------------------------------------------------------------------------
# current loop
# ---------------------------------------------------------------------------


def current_plant_continuous(params: Parameters, axis: str = "q") -> ct.TransferFunction:
    """Eq. 12: G_i(s) = 1 / (L s + R_s), A/V."""
    return ct.tf([1.0], [axis_inductance(params.motor, axis), params.motor.Rs])


def current_plant(params: Parameters, axis: str = "q") -> ct.TransferFunction:
    """Eq. 12 sampled with a zero-order hold at Tsi:
    G(z) = (1 - a) / (R_s (z - a)), a = exp(-R_s Tsi / L), A/V."""
    return ct.c2d(current_plant_continuous(params, axis), params.timing.Tsi, "zoh")


def current_controller(params: Parameters, gains: Gains) -> ct.TransferFunction:
    """Current PI times its computation delay, V/A, at Tsi."""
    T, r = params.timing.Tsi, params.reading
    return pi_controller(gains.Kpi, gains.Kii, T, r.current_integrator) * delay(r.current_delay, T)


def current_open_loop(params: Parameters, gains: Gains, axis: str = "q") -> ct.TransferFunction:
    """Loop gain of the current loop C(z) z^-d G(z), dimensionless."""
    return current_controller(params, gains) * current_plant(params, axis)


def current_closed_loop(params: Parameters, gains: Gains, axis: str = "q") -> ct.TransferFunction:
    """i / i* of the current loop at Tsi."""
    return ct.feedback(current_open_loop(params, gains, axis), 1)


def current_design_crossover(params: Parameters, gains: Gains, axis: str = "q") -> float:
    """Crossover the continuous design of Eq. 13 aims at, rad/s: Kpi / L
    (the PI zero cancels the plant pole, leaving Kpi/(L s))."""
    return gains.Kpi / axis_inductance(params.motor, axis)


# ---------------------------------------------------------------------------
# speed loop
# ---------------------------------------------------------------------------


def _ss_matrices(sys) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    s = ct.ss(sys)
    return (np.atleast_2d(s.A), np.atleast_2d(s.B), np.atleast_2d(s.C), np.atleast_2d(s.D))


def speed_plant(params: Parameters, gains: Gains) -> ct.StateSpace:
    """What the speed PI sees, at Tsw: i_q* (A) -> measured speed (mech rad/s).

    The continuous q-axis and mechanics, with states (i_q, omega_m, q)
    where q' = omega_m integrates the speed for the averaged measurement:

        L di_q/dt = u - R_s i_q                  (Eq. 6, decoupled)
        J domega_m/dt = K_t i_q - B omega_m       (Eq. 8 with Eq. 11)

    are sampled with a ZOH at Tsi and closed by the current PI (with its
    delay); the result is lifted to Tsw with i_q* held for N = Tsw/Tsi
    current samples.  With ``speed_measurement = 'sample'`` the output is
    omega_m at the speed sampling instant; with ``'average'`` it is the mean
    of omega_m over the preceding Tsw.
    """
    m, t = params.motor, params.timing
    L, R, J, B, Kt = m.Lq, m.Rs, m.J, m.B, torque_constant(m)
    A = np.array([[-R / L, 0.0, 0.0],
                  [Kt / J, -B / J, 0.0],      # Eq. 8, 11
                  [0.0, 1.0, 0.0]])
    Bu = np.array([[1.0 / L], [0.0], [0.0]])
    plant_c = ct.ss(A, Bu, np.eye(3), np.zeros((3, 1)))
    Pd = ct.c2d(plant_c, t.Tsi, "zoh")
    Ap, Bp = np.asarray(Pd.A), np.asarray(Pd.B)
    Ci = np.array([[1.0, 0.0, 0.0]])
    Ac, Bc, Cc, Dc = _ss_matrices(current_controller(params, gains))
    nc = Ac.shape[0]
    # current loop closed at Tsi; state (plant, controller), input i_q*
    A_cl = np.block([[Ap - Bp @ Dc @ Ci, Bp @ Cc],
                     [-Bc @ Ci, Ac]])
    B_cl = np.vstack([Bp @ Dc, Bc])
    # lift to Tsw: x[m+1] = A_cl^N x[m] + sum_k A_cl^k B_cl i_q*[m]
    N = params.current_samples_per_speed_sample
    Aw = np.linalg.matrix_power(A_cl, N)
    Bw = sum(np.linalg.matrix_power(A_cl, k) @ B_cl for k in range(N))
    # the integrator q (plant state 2) is not fed back: drop it
    keep = [0, 1] + [3 + j for j in range(nc)]
    Ak, Bk = Aw[np.ix_(keep, keep)], Bw[keep]
    if params.reading.speed_measurement == "sample":
        Ck = np.zeros((1, len(keep)))
        Ck[0, 1] = 1.0
        return ct.ss(Ak, Bk, Ck, [[0.0]], t.Tsw)
    # 'average': restart q at 0 each Tsw; its value at the end of the
    # interval divided by Tsw is the measurement available at the next instant
    row_q_x, row_q_u = Aw[2, keep], Bw[2]
    n = len(keep)
    A_avg = np.zeros((n + 1, n + 1))
    A_avg[:n, :n] = Ak
    A_avg[n, :n] = row_q_x / t.Tsw
    B_avg = np.vstack([Bk, row_q_u[None, :] / t.Tsw])
    C_avg = np.zeros((1, n + 1))
    C_avg[0, n] = 1.0
    return ct.ss(A_avg, B_avg, C_avg, [[0.0]], t.Tsw)


def speed_controller(params: Parameters, gains: Gains) -> ct.TransferFunction:
    """Speed PI times its delay, A s/rad, at Tsw."""
    T, r = params.timing.Tsw, params.reading
    return pi_controller(gains.Kpw, gains.Kiw, T, r.speed_integrator) * delay(r.speed_delay, T)


def speed_open_loop(params: Parameters, gains: Gains) -> ct.StateSpace:
    """Loop gain of the speed loop with the current loop closed, dimensionless."""
    return ct.series(speed_controller(params, gains), speed_plant(params, gains))


def speed_closed_loop(params: Parameters, gains: Gains) -> ct.StateSpace:
    """Measured speed / speed reference at Tsw."""
    return ct.feedback(speed_open_loop(params, gains), 1)


def speed_design_crossover(params: Parameters, gains: Gains) -> float:
    """Crossover of the ideal speed loop, rad/s: K_t Kpw / J (the plant taken
    as the integrator K_t/(J s), the current loop as ideal)."""
    return torque_constant(params.motor) * gains.Kpw / params.motor.J


# ---------------------------------------------------------------------------
# margins and bandwidth
# ---------------------------------------------------------------------------


def response(sys, omega: np.ndarray) -> np.ndarray:
    """Complex frequency response of a discrete system at ``omega`` (rad/s):
    ``sys(exp(j omega T))``."""
    omega = np.asarray(omega, dtype=float)
    return np.asarray(sys(np.exp(1j * omega * sys.dt)), dtype=complex).reshape(omega.shape)


def nyquist_frequency(sys) -> float:
    """pi / T, rad/s."""
    return math.pi / sys.dt


def bandwidth(closed_loop, drop_dB: float = -3.0, n_grid: int = 4000) -> float:
    """Lowest frequency (rad/s) at which |T| falls ``drop_dB`` below |T(1)|.

    Searched up to the Nyquist frequency; NaN if the gain never drops that far.
    """
    dc = abs(complex(closed_loop(1.0)))
    level = dc * 10.0 ** (drop_dB / 20.0)
    w_hi = nyquist_frequency(closed_loop)
    w = np.geomspace(w_hi * 1e-5, w_hi, n_grid)
    mag = np.abs(response(closed_loop, w))
    below = np.nonzero(mag < level)[0]
    if below.size == 0:
        return math.nan
    k = below[0]
    if k == 0:
        return float(w[0])
    f = lambda x: abs(response(closed_loop, np.array([x]))[0]) - level
    return float(brentq(f, w[k - 1], w[k], xtol=1e-9 * w[k]))


def resonance_peak_dB(closed_loop, n_grid: int = 4000) -> float:
    """Largest |T| up to Nyquist relative to |T(1)|, dB (0 if no peak)."""
    w_hi = nyquist_frequency(closed_loop)
    w = np.geomspace(w_hi * 1e-5, w_hi, n_grid)
    mag = np.abs(response(closed_loop, w))
    peak = float(20.0 * np.log10(max(mag.max(), 1e-300) / abs(complex(closed_loop(1.0)))))
    return max(peak, 0.0)


def is_stable(closed_loop) -> bool:
    """All poles strictly inside the unit circle."""
    return bool(np.all(np.abs(ct.poles(closed_loop)) < 1.0))


@dataclass(frozen=True)
class LoopMargins:
    """Frequency-domain figures of one loop (frequencies in rad/s)."""

    design_crossover_rad_s: float
    crossover_rad_s: float
    phase_margin_deg: float
    gain_margin_dB: float
    phase_crossover_rad_s: float
    bandwidth_rad_s: float
    bandwidth_Hz: float
    resonance_peak_dB: float
    nyquist_rad_s: float
    stable: bool

    def as_dict(self) -> dict:
        return asdict(self)


def _wrap_deg(x: float) -> float:
    """Angle in degrees mapped to (-180, 180]."""
    return float(-((-x + 180.0) % 360.0 - 180.0))


def stability_margins(open_loop, n_grid: int = 20000) -> tuple[float, float, float, float]:
    """Phase and gain margins of a discrete loop gain, from its response on
    the unit circle up to and including the Nyquist frequency.

    Returns ``(crossover_rad_s, phase_margin_deg, phase_crossover_rad_s,
    gain_margin_dB)``.  The gain crossover is where |L| falls through 1 (the
    lowest-margin one if several); a phase crossover is where L is real and
    negative, which includes the Nyquist frequency itself whenever
    L(-1) < 0 (an open loop of a sampled system is real there).  NaN/inf when
    there is no crossing.  Computed here rather than by ``control.margin``,
    which misses the crossing at Nyquist and reports spurious ones at
    omega = 0 for loops with an integrator.
    """
    w_nyq = nyquist_frequency(open_loop)
    w = np.geomspace(w_nyq * 1e-6, w_nyq, n_grid)
    h = response(open_loop, w)
    mag = np.abs(h)
    L1 = lambda x: response(open_loop, np.array([x]))[0]
    # gain crossovers
    pm, w_gc = math.nan, math.nan
    for k in np.nonzero((mag[:-1] >= 1.0) & (mag[1:] < 1.0))[0]:
        wc = brentq(lambda x: abs(L1(x)) - 1.0, w[k], w[k + 1], xtol=1e-10 * w[k + 1])
        margin = _wrap_deg(math.degrees(np.angle(L1(wc))) + 180.0)
        if math.isnan(pm) or margin < pm:
            pm, w_gc = margin, wc
    # phase crossovers: Im L changes sign where Re L < 0, and Nyquist itself
    gm_dB, w_pc = math.inf, math.nan
    candidates = []
    im = h.imag
    for k in np.nonzero(np.sign(im[:-1]) * np.sign(im[1:]) < 0)[0]:
        wp = brentq(lambda x: L1(x).imag, w[k], w[k + 1], xtol=1e-10 * w[k + 1])
        candidates.append(wp)
    candidates.append(w_nyq)
    for wp in candidates:
        val = L1(wp)
        if val.real < 0.0 and abs(val.imag) <= 1e-6 * abs(val):
            g = -20.0 * math.log10(abs(val))
            if g < gm_dB:
                gm_dB, w_pc = g, wp
    return float(w_gc), float(pm), float(w_pc), float(gm_dB)


def loop_margins(open_loop, design_crossover: float = math.nan) -> LoopMargins:
    """Margins of ``open_loop`` and bandwidth of its unity-feedback closure."""
    w_gc, pm, w_pc, gm_dB = stability_margins(open_loop)
    closed = ct.feedback(open_loop, 1)
    bw = bandwidth(closed)
    return LoopMargins(
        design_crossover_rad_s=float(design_crossover),
        crossover_rad_s=w_gc,
        phase_margin_deg=pm,
        gain_margin_dB=gm_dB,
        phase_crossover_rad_s=w_pc,
        bandwidth_rad_s=bw,
        bandwidth_Hz=bw / (2.0 * math.pi),
        resonance_peak_dB=resonance_peak_dB(closed),
        nyquist_rad_s=nyquist_frequency(open_loop),
        stable=is_stable(closed),
    )


def current_margins(params: Parameters, gains: Gains, axis: str = "q") -> LoopMargins:
    """Margins and bandwidth of the current loop."""
    return loop_margins(current_open_loop(params, gains, axis),
                        current_design_crossover(params, gains, axis))


def speed_margins(params: Parameters, gains: Gains) -> LoopMargins:
    """Margins and bandwidth of the speed loop (current loop closed)."""
    return loop_margins(speed_open_loop(params, gains), speed_design_crossover(params, gains))


def margins_table(params: Parameters, schemes: Iterable[str] = SCHEMES,
                  gains: dict[str, Gains] | None = None) -> pd.DataFrame:
    """One row per (scheme, loop) with the fields of :class:`LoopMargins`.

    ``gains`` maps names to gain sets; by default the Table 4 schemes of
    ``params`` (:func:`spmsm.control.tuning.scheme`).
    """
    if gains is None:
        gains = {name: scheme(name, params) for name in schemes}
    rows = []
    for name, g in gains.items():
        for loop, fn in (("current", current_margins), ("speed", speed_margins)):
            rows.append({"scheme": name, "loop": loop, **fn(params, g).as_dict()})
    return pd.DataFrame(rows).set_index(["scheme", "loop"])


def reading_table(params: Parameters, gains: Gains,
                  readings: Sequence[dict]) -> pd.DataFrame:
    """Margins of one gain set under several readings of the discrete PI.

    ``readings``: dicts of :class:`spmsm.model.parameters.Reading` fields to change,
    e.g. ``{"current_delay": 1}``.  One row per (reading, loop).
    """
    rows = []
    for change in readings:
        p = params.updated(change)
        label = ", ".join(f"{k}={v}" for k, v in change.items()) or "default"
        for loop, fn in (("current", current_margins), ("speed", speed_margins)):
            rows.append({"reading": label, "loop": loop, **fn(p, gains).as_dict()})
    return pd.DataFrame(rows).set_index(["reading", "loop"])


def perturbation_table(params: Parameters, gains: Gains,
                       perturbs: dict[str, dict[str, float]]) -> pd.DataFrame:
    """Margins of one gain set when the motor differs from its nominal values.

    ``perturbs`` maps a label to ``{motor field: factor}``, e.g.
    ``{"J+50%": {"J": 1.5}}``; ``Ldq`` scales both inductances (Table 6).
    The gains stay those given, so this is the linear counterpart of the
    paper's perturbation test.  (The decoupling is still taken as exact.)
    One row per (case, loop).
    """
    rows = []
    for label, factors in perturbs.items():
        expanded: dict[str, float] = {}
        for name, f in factors.items():
            for target in (("Ld", "Lq") if name == "Ldq" else (name,)):
                expanded[target] = getattr(params.motor, target) * f
        p = replace(params, motor=replace(params.motor, **expanded))
        for loop, fn in (("current", current_margins), ("speed", speed_margins)):
            rows.append({"case": label, "loop": loop, **fn(p, gains).as_dict()})
    return pd.DataFrame(rows).set_index(["case", "loop"])


def bode_frame(sys, omega: np.ndarray | None = None, n: int = 600) -> pd.DataFrame:
    """Magnitude (dB) and unwrapped phase (deg) of ``sys`` up to Nyquist."""
    if omega is None:
        w_hi = nyquist_frequency(sys)
        omega = np.geomspace(w_hi * 1e-4, w_hi * 0.999, n)
    h = response(sys, omega)
    return pd.DataFrame({"omega_rad_s": omega,
                         "magnitude_dB": 20.0 * np.log10(np.abs(h)),
                         "phase_deg": np.degrees(np.unwrap(np.angle(h)))})


def bode_frames(params: Parameters, loop: str, kind: str = "open",
                schemes: Iterable[str] = SCHEMES) -> dict[str, pd.DataFrame]:
    """Bode data of one loop (``current``/``speed``), ``open`` or ``closed``,
    for each scheme."""
    builders = {("current", "open"): current_open_loop, ("current", "closed"): current_closed_loop,
                ("speed", "open"): speed_open_loop, ("speed", "closed"): speed_closed_loop}
    if (loop, kind) not in builders:
        raise ValueError(f"unknown loop/kind {loop!r}/{kind!r}")
    fn = builders[(loop, kind)]
    return {name: bode_frame(fn(params, scheme(name, params))) for name in schemes}


def plot_bode(frames: dict[str, pd.DataFrame], title: str = "", axes=None):
    """Magnitude and phase of several responses on two shared axes.

    Returns the two axes.  Frequencies in rad/s on a log scale.
    """
    import matplotlib.pyplot as plt
    if axes is None:
        _, axes = plt.subplots(2, 1, sharex=True, figsize=(7.5, 5.5))
    ax_m, ax_p = axes
    for name, df in frames.items():
        ax_m.semilogx(df["omega_rad_s"], df["magnitude_dB"], label=name)
        ax_p.semilogx(df["omega_rad_s"], df["phase_deg"], label=name)
    ax_m.axhline(0.0, color="0.6", lw=0.8)
    ax_m.axhline(-3.0, color="0.6", lw=0.8, ls=":")
    ax_p.axhline(-180.0, color="0.6", lw=0.8)
    ax_m.set_ylabel("magnitude (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("angular frequency $\\omega$ (rad/s)")
    ax_m.set_title(title)
    ax_m.legend()
    ax_m.grid(True, which="both", alpha=0.3)
    ax_p.grid(True, which="both", alpha=0.3)
    return axes


# ---------------------------------------------------------------------------
# Table 4 and display
# ---------------------------------------------------------------------------


def gains_table(params: Parameters, schemes: Iterable[str] = SCHEMES,
                ref: pd.DataFrame = TABLE4) -> pd.DataFrame:
    """Table 4: the gains of each scheme beside the paper's, deviation in %.

    Columns ``(gain, 'reproduced' | 'paper' | 'deviation_pct')``.  The manual
    gains are the paper's input, so they agree by construction.
    """
    cols = {}
    for name in ("Kpi", "Kii", "Kpw", "Kiw"):
        ours = pd.Series({s: getattr(scheme(s, params), name) for s in schemes})
        theirs = ref.loc[list(schemes), name]
        cols[(name, "reproduced")] = ours
        cols[(name, "paper")] = theirs
        cols[(name, "deviation_pct")] = 100.0 * (ours - theirs) / theirs
    df = pd.DataFrame(cols)
    df.index.name = "scheme"
    return df


LABELS = {
    "design_crossover_rad_s": "design crossover (rad/s)",
    "crossover_rad_s": "crossover (rad/s)",
    "phase_margin_deg": "phase margin (deg)",
    "gain_margin_dB": "gain margin (dB)",
    "phase_crossover_rad_s": "phase crossover (rad/s)",
    "bandwidth_rad_s": "-3 dB bandwidth (rad/s)",
    "bandwidth_Hz": "-3 dB bandwidth (Hz)",
    "resonance_peak_dB": "closed-loop peak (dB)",
    "nyquist_rad_s": "Nyquist (rad/s)",
    "stable": "stable",
}
"""Column headers with units for :class:`LoopMargins` fields."""

DIGITS = {"phase_margin_deg": 1, "gain_margin_dB": 2, "resonance_peak_dB": 2,
          "bandwidth_Hz": 1}


def rounded(df: pd.DataFrame, digits: int | dict = 2) -> pd.DataFrame:
    """``df`` rounded for display, with negative zeros turned into zeros
    (so that a text comparison of outputs is stable)."""
    out = df.round(digits)
    num = out.select_dtypes("number").columns
    out[num] = out[num] + 0.0
    return out


def for_display(df: pd.DataFrame, columns: Sequence[str] | None = None) -> pd.DataFrame:
    """Margins frame rounded for display (frequencies to 1 rad/s, margins to
    0.1 deg / 0.01 dB) with unit-bearing headers."""
    cols = list(columns) if columns is not None else [c for c in LABELS if c in df.columns]
    out = df[cols].copy()
    for c in cols:
        if c != "stable":
            out[c] = out[c].astype(float).round(DIGITS.get(c, 0)) + 0.0
    return out.rename(columns=LABELS)


# ---------------------------------------------------------------------------
# open-loop checks of the plant (no controller)
# ---------------------------------------------------------------------------


def steady_state_table(motor: Motor, points: dict[str, tuple[float, float, float]]) -> pd.DataFrame:
    """Steady states of Eq. 5-8 (``spmsm.model.plant.steady_state``).

    ``points`` maps a label to ``(n_rpm, i_d A, i_q A)``.  Columns: the point,
    u_d, u_q, |u_dq| (V), its share of the SVPWM limit Vdc/sqrt(3) (%), the
    torque T_e (Eq. 7) and the load T_L = T_e - B omega_m that holds the
    speed (N m).
    """
    rows = []
    u_max = motor.Vdc / math.sqrt(3.0)
    for label, (n, i_d, i_q) in points.items():
        ss = steady_state(motor, n * math.pi / 30.0, i_d, i_q)
        u = math.hypot(ss.u_d, ss.u_q)
        rows.append({"operating point": label, "n_rpm": n, "i_d_A": i_d, "i_q_A": i_q,
                     "u_d_V": ss.u_d, "u_q_V": ss.u_q, "u_abs_V": u,
                     "u_of_limit_pct": 100.0 * u / u_max, "T_e_Nm": ss.T_e, "T_L_Nm": ss.T_L})
    return pd.DataFrame(rows).set_index("operating point")


def torque_constant_table(motor: Motor, i_q: float = 1.0, i_d: float = -5.0) -> pd.DataFrame:
    """Eq. 11 against Eq. 7: K_t, and the torque per ampere of i_q that the
    full Eq. 7 gives with i_d = 0 and with ``i_d`` (A) (only a salient
    machine, Ld != Lq, sees a difference)."""
    Kt = torque_constant(motor)
    T0 = steady_state(motor, 0.0, 0.0, i_q).T_e / i_q
    T1 = steady_state(motor, 0.0, i_d, i_q).T_e / i_q
    return pd.DataFrame(
        [("K_t = 1.5 p psi_f (Eq. 11)", Kt), ("T_e/i_q from Eq. 7, i_d = 0", T0),
         (f"T_e/i_q from Eq. 7, i_d = {i_d:g} A", T1)],
        columns=["quantity", "N m/A"]).set_index("quantity")



def time_constants(motor: Motor) -> pd.DataFrame:
    """Electrical, electromechanical and mechanical time constants, s.

    * L_d/R_s, L_q/R_s: the poles of Eq. 12;
    * J R_s / (K_t k_e), k_e = p psi_f (V s/rad, q-axis back-EMF per
      mechanical rad/s, Eq. 6): the speed time constant of a voltage-fed
      motor (neglecting L and B);
    * J/B: the mechanical pole of K_t/(J s + B) (Eq. 8).
    """
    Kt = torque_constant(motor)
    k_e = motor.p * motor.psi_f
    rows = [("electrical, d axis", "L_d/R_s", motor.Ld / motor.Rs),
            ("electrical, q axis", "L_q/R_s", motor.Lq / motor.Rs),
            ("electromechanical", "J R_s/(K_t p psi_f)", motor.J * motor.Rs / (Kt * k_e)),
            ("mechanical", "J/B", motor.J / motor.B)]
    df = pd.DataFrame(rows, columns=["time constant", "formula", "tau_s"])
    df["corner_rad_s"] = 1.0 / df["tau_s"]
    return df.set_index("time constant")


def back_emf(motor: Motor, n_rpm: np.ndarray) -> pd.DataFrame:
    """No-load back-EMF against speed (Eq. 6 with i = 0, Eq. 3).

    Amplitude-invariant Park transform: the phase EMF peak is
    omega_e psi_f; its RMS is that over sqrt(2); line-to-line RMS is
    sqrt(3) times the phase RMS.
    """
    n = np.asarray(n_rpm, dtype=float)
    w_e = motor.p * n * math.pi / 30.0
    e_pk = w_e * motor.psi_f                                   # Eq. 6, Eq. 3
    return pd.DataFrame({"n_rpm": n, "omega_e_rad_s": w_e, "E_phase_peak_V": e_pk,
                         "E_phase_rms_V": e_pk / math.sqrt(2.0),
                         "E_line_rms_V": e_pk * math.sqrt(1.5)})


def emf_limit_speed_rpm(motor: Motor) -> float:
    """Speed at which the no-load EMF peak reaches the linear SVPWM limit
    Vdc/sqrt(3), r/min."""
    return motor.Vdc / math.sqrt(3.0) / (motor.p * motor.psi_f) * 30.0 / math.pi


def open_loop_run(motor: Motor, u_d: float, u_q: float, T_L: float = 0.0,
                  t_end: float = 0.05, h: float = 2e-6,
                  state0: tuple[float, float, float] = (0.0, 0.0, 0.0),
                  locked_rotor: bool = False) -> pd.DataFrame:
    """Plant alone under constant dq voltages, fixed-step RK4 on Eq. 5-8.

    ``u_d, u_q`` in V, ``T_L`` in N m, ``t_end`` and step ``h`` in s,
    ``state0`` = (i_d A, i_q A, omega_m rad/s).  With ``locked_rotor`` the
    speed is held at its initial value.  Columns t_s, id_A, iq_A, omega_m,
    n_rpm, Te_Nm.
    """
    m = motor
    n = int(round(t_end / h))
    out = np.empty((n + 1, 4))
    x = np.array(state0, dtype=float)

    def f(s: np.ndarray) -> np.ndarray:
        d = derivatives(s[0], s[1], s[2], u_d, u_q, T_L,
                        m.Rs, m.Ld, m.Lq, m.psi_f, m.J, m.B, m.p)
        return np.array([d[0], d[1], 0.0 if locked_rotor else d[2]])

    for k in range(n + 1):
        out[k] = (k * h, x[0], x[1], x[2])
        if k == n:
            break
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    df = pd.DataFrame(out, columns=["t_s", "id_A", "iq_A", "omega_m"])
    df["n_rpm"] = df["omega_m"] * 30.0 / math.pi
    df["Te_Nm"] = torque(out[:, 1], out[:, 2], m.psi_f, m.Ld, m.Lq, m.p)        # Eq. 7
    return df


def locked_rotor_step_analytic(motor: Motor, u_q: float, t: np.ndarray) -> np.ndarray:
    """i_q(t) of a locked rotor (omega = 0) after a step u_q from rest, A:
    (u_q/R_s)(1 - exp(-t R_s/L_q)) (Eq. 6 with omega_e = 0)."""
    return u_q / motor.Rs * (1.0 - np.exp(-np.asarray(t) * motor.Rs / motor.Lq))
