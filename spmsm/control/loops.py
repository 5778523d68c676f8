"""Linear models of the two discrete loops and their figures (python-control).

The paper tunes its PI gains from the motor parameters (Eq. 12-13) but never
shows what bandwidth and stability margins they give in the *discrete*
controller it simulates.  This module computes them with python-control.

Current loop (one axis, sampled every Tsi)
    After ideal dq decoupling the plant of one axis is ``1/(L s + R)``
    (Eq. 12).  Between two current samples the inverter holds the voltage, so
    the plant seen by the discrete PI is its zero-order-hold equivalent at
    Tsi.  The PI is the one of :mod:`spmsm.control.pi` in the integrator form
    ``params.reading.current_integrator``, and ``current_delay = 1`` adds one
    sample of computation delay ``1/z``.

Speed loop (sampled every Tsw)
    The speed PI commands ``i_q*``; the closed current loop (at Tsi) drives
    ``K_t/(J s + B)`` (Eq. 8, 11).  The speed PI holds ``i_q*`` for
    ``N = Tsw/Tsi`` current samples, so the plant seen by the speed PI is the
    closed current loop and the mechanics *lifted* to Tsw: the exact
    sampled-data model, not a first-order approximation of the inner loop.
    The PI form is ``params.reading.speed_integrator``; its output i_q* is
    used ``speed_delay_s`` after the speed sample, a whole number d of
    current samples from 0 to N (d = N is ``1/z``), which the lifting
    represents exactly; ``speed_measurement = 'average'`` measures the mean speed
    over the last Tsw instead of the instantaneous one; ``'encoder'`` is the
    same in the linear model (its quantisation is not linear: the
    simulation has it).

Both are linear models: limits are not active, the decoupling is exact and
the speed is constant within the current loop's horizon (so the back-EMF is
compensated).  Margins are those of the open loop broken at the controller
output; the closed-loop bandwidth is the lowest frequency at which the gain
from reference to measured output has fallen 3 dB below its DC value.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass

import control as ct
import numpy as np
from scipy.optimize import brentq

from spmsm.control.margins import nyquist_frequency, response, stability_margins
from spmsm.control.tuning import Gains
from spmsm.model.parameters import Motor, Parameters
from spmsm.model.rated import torque_constant

# ---------------------------------------------------------------------------
# building blocks
# ---------------------------------------------------------------------------


def z_operator(T: float) -> ct.TransferFunction:
    """The shift operator ``z`` as a discrete transfer function of period T, s."""
    return ct.tf([1.0, 0.0], [1.0], T)


def pi_controller(Kp: float, Ki: float, T: float, form: str) -> ct.TransferFunction:
    """Discrete PI of :mod:`spmsm.control.pi` as a transfer function E -> U.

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
    return _sampled_current_plant(axis_inductance(params.motor, axis), params.motor.Rs,
                                  params.timing.Tsi)


@functools.lru_cache(maxsize=256)
def _sampled_current_plant(L: float, Rs: float, Tsi: float) -> ct.TransferFunction:
    """:func:`current_plant` by its values, sampled once per set of them (a
    margin search evaluates many gains on one plant)."""
    return ct.c2d(ct.tf([1.0], [L, Rs]), Tsi, "zoh")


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


def speed_plant(params: Parameters, gains: Gains, with_load: bool = False,
                with_current: bool = False) -> ct.StateSpace:
    """What the speed PI sees, at Tsw: i_q* (A) -> measured speed (mech rad/s).

    With ``with_load`` the model has a second input, the load torque T_L
    (N m, held over each Tsw like i_q*), which enters Eq. 8 as -T_L/J.  With
    ``with_current`` it has a second output, i_q (A) at the speed sampling
    instant (what the load observer reads).

    The continuous q-axis and mechanics, with states (i_q, omega_m, q)
    where q' = omega_m integrates the speed for the averaged measurement:

        L di_q/dt = u - R_s i_q                  (Eq. 6, decoupled)
        J domega_m/dt = K_t i_q - B omega_m       (Eq. 8 with Eq. 11)

    are sampled with a ZOH at Tsi and closed by the current PI (with its
    delay); the result is lifted to Tsw with i_q* held for N = Tsw/Tsi
    current samples, of which the first d = speed_delay_s / Tsi still use
    the previous speed sample's i_q* (a state of the model when d > 0).  With ``speed_measurement = 'sample'`` the output is
    omega_m at the speed sampling instant; with ``'average'`` it is the mean
    of omega_m over the preceding Tsw.
    """
    m, t = params.motor, params.timing
    Ap, Bd = _sampled_mechanics(m.Lq, m.Rs, m.J, m.B, torque_constant(m), t.Tsi)
    Bp, Bp_load = Bd[:, :1], Bd[:, 1:]
    Ci = np.array([[1.0, 0.0, 0.0]])
    Ac, Bc, Cc, Dc = _ss_matrices(current_controller(params, gains))
    nc = Ac.shape[0]
    # current loop closed at Tsi; state (plant, controller), input i_q*
    A_cl = np.block([[Ap - Bp @ Dc @ Ci, Bp @ Cc],
                     [-Bc @ Ci, Ac]])
    B_cl = np.hstack([np.vstack([Bp @ Dc, Bc]),                    # i_q*
                      np.vstack([Bp_load, np.zeros((nc, 1))])])     # T_L
    if not with_load:
        B_cl = B_cl[:, :1]
    # lift to Tsw.  Of the N current samples of a speed period, the first d
    # (the speed loop's delay, speed_delay_s / Tsi) still use the i_q* of the
    # previous speed sample:
    #   x[m+1] = A_cl^N x[m] + B_new i_q*[m] + B_old i_q*[m-1] (+ B_load T_L[m]),
    #   B_new = sum_{k<N-d} A_cl^k B,  B_old = sum_{N-d<=k<N} A_cl^k B
    # (d = N is a whole speed sample of delay, z^-1; d = 0 none)
    N = params.current_samples_per_speed_sample
    d = params.speed_delay_samples
    powers = [np.linalg.matrix_power(A_cl, k) for k in range(N + 1)]
    Aw = powers[N]
    B_new = sum((powers[k] @ B_cl[:, :1] for k in range(N - d)), np.zeros((A_cl.shape[0], 1)))
    B_old = sum((powers[k] @ B_cl[:, :1] for k in range(N - d, N)), np.zeros((A_cl.shape[0], 1)))
    B_load = sum(powers[k] @ B_cl[:, 1:] for k in range(N)) if with_load else None
    # the integrator q (plant state 2) is not fed back: drop it; with a delay,
    # the previous speed sample's i_q* is a state of its own (last)
    keep = [0, 1] + [3 + j for j in range(nc)]
    n = len(keep)
    n_x = n + (1 if d else 0)
    Ak = np.zeros((n_x, n_x))
    Ak[:n, :n] = Aw[np.ix_(keep, keep)]
    Bk = np.zeros((n_x, 2 if with_load else 1))
    Bk[:n, :1] = B_new[keep]
    if d:
        Ak[:n, n:] = B_old[keep]
        Bk[n, 0] = 1.0                    # i_q*[m] is the next period's previous i_q*
    if with_load:
        Bk[:n, 1:] = B_load[keep]
    if params.reading.speed_measurement == "sample":
        Ck = np.zeros((2 if with_current else 1, n_x))
        Ck[0, 1] = 1.0
        if with_current:
            Ck[1, 0] = 1.0
        return ct.ss(Ak, Bk, Ck, np.zeros((Ck.shape[0], Bk.shape[1])), t.Tsw)
    # 'average': restart q at 0 each Tsw; its value at the end of the
    # interval divided by Tsw is the measurement available at the next instant
    row_x = np.zeros(n_x)
    row_x[:n] = Aw[2, keep]
    if d:
        row_x[n] = B_old[2, 0]
    row_u = np.zeros(Bk.shape[1])
    row_u[0] = B_new[2, 0]
    if with_load:
        row_u[1] = B_load[2, 0]
    A_avg = np.zeros((n_x + 1, n_x + 1))
    A_avg[:n_x, :n_x] = Ak
    A_avg[n_x, :n_x] = row_x / t.Tsw
    B_avg = np.vstack([Bk, row_u[None, :] / t.Tsw])
    C_avg = np.zeros((2 if with_current else 1, n_x + 1))
    C_avg[0, n_x] = 1.0
    if with_current:
        C_avg[1, 0] = 1.0
    return ct.ss(A_avg, B_avg, C_avg, np.zeros((C_avg.shape[0], B_avg.shape[1])), t.Tsw)


@functools.lru_cache(maxsize=256)
def _sampled_mechanics(L: float, R: float, J: float, B: float, Kt: float,
                       Tsi: float) -> tuple[np.ndarray, np.ndarray]:
    """The continuous q axis and mechanics of :func:`speed_plant` (states
    i_q, omega_m, q; inputs u, T_L) sampled with a ZOH at Tsi: ``(A, B)``,
    read-only, once per set of values."""
    A = np.array([[-R / L, 0.0, 0.0],
                  [Kt / J, -B / J, 0.0],      # Eq. 8, 11
                  [0.0, 1.0, 0.0]])
    Bu = np.array([[1.0 / L, 0.0], [0.0, -1.0 / J], [0.0, 0.0]])     # inputs u, T_L
    Pd = ct.c2d(ct.ss(A, Bu, np.eye(3), np.zeros((3, 2))), Tsi, "zoh")
    Ad, Bd = np.array(Pd.A, dtype=float), np.array(Pd.B, dtype=float)
    Ad.flags.writeable = False
    Bd.flags.writeable = False
    return Ad, Bd


def speed_controller(params: Parameters, gains: Gains) -> ct.TransferFunction:
    """Speed PI, A s/rad, at Tsw (its delay is part of :func:`speed_plant`,
    since it need not be a whole speed sample)."""
    T, r = params.timing.Tsw, params.reading
    return pi_controller(gains.Kpw, gains.Kiw, T, r.speed_integrator)


def speed_open_loop(params: Parameters, gains: Gains) -> ct.StateSpace:
    """Loop gain of the speed loop with the current loop closed,
    dimensionless, broken at the speed loop's output i_q*.  With the load
    observer (``speed_observer = load``) the controller has two inputs, the
    measured speed and i_q (:func:`spmsm.control.observer.observer_controller`),
    and the loop gain is -K P of that two-input controller K = [-C, 0] +
    observer and the plant P with both outputs."""
    if params.reading.speed_observer == "none":
        return ct.series(speed_controller(params, gains), speed_plant(params, gains))
    from spmsm.control.observer import observer_controller
    pi = ct.ss(speed_controller(params, gains))
    obs = observer_controller(params)
    Ap, Bp, Cp, Dp = _ss_matrices(pi)
    Ao, Bo, Co, Do = _ss_matrices(obs)
    n_p, n_o = Ap.shape[0], Ao.shape[0]
    # K: (measured speed, i_q) -> i_q*; the PI acts on the error 0 - speed
    A_K = np.block([[Ap, np.zeros((n_p, n_o))], [np.zeros((n_o, n_p)), Ao]])
    B_K = np.block([[-Bp, np.zeros((n_p, 1))], [Bo]])
    C_K = np.hstack([Cp, Co])
    D_K = np.hstack([-Dp, np.zeros((1, 1))]) + Do
    K = ct.ss(A_K, B_K, C_K, D_K, params.timing.Tsw)
    return -ct.series(speed_plant(params, gains, with_current=True), K)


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
