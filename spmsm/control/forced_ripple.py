"""The speed ripple a flux map forces at constant speed, from the linear loops.

With the flux-map plant (``plant=fe``) the rotor position modulates the
torque and the flux linkages, so a stable drive at constant speed does not
settle to a constant: its speed ripples at the harmonics of the map's theta
period, locked to the rotor position.  The oscillation test
(:mod:`spmsm.sim.oscillation`) must not call that ripple a loop oscillation;
:func:`forced_speed_ripple` bounds it before the run, from the map and the
linear loop models of :mod:`spmsm.control.loops`, as a sum of harmonics.

Operating point: the unloaded end of the run, omega_m = n_ref, i_d = 0 (with
field weakening above base speed the i_d it holds there,
:func:`spmsm.control.field_weakening.map_unloaded_id`: the back-EMF harmonics
and the inductances of the map at that current) and
i_q0 = B omega_m / K_t (the friction's current).  At that current the map
gives, over one electrical theta period P (deg; harmonic k has the
electrical order h = k 360/P and the frequency Omega_k = h omega_e), the
complex Fourier coefficients T_k, Psi_d,k, Psi_q,k of the torque and the flux
linkages (sampled on :data:`SAMPLES_PER_STEP` points per theta step of the
interpolant).  Linearised about it, with the controller's decoupling taken as
exact (:mod:`spmsm.control.loops`), the flux form of Eq. 5-6 reads

    L_d d(di_d)/dt = u_PI,d - R_s di_d + e_d,   e_d = omega_e (psi_q~ - d psi_d~/d theta_e)
    L_q d(di_q)/dt = u_PI,q - R_s di_q + e_q,   e_q = -omega_e (psi_d~ + d psi_q~/d theta_e)

(psi~ the map's position-dependent part at the operating point: the
back-EMF harmonics), so harmonic k of the voltage disturbance is
e_q,k = -omega_e (Psi_d,k + j h Psi_q,k) (and e_d,k alike), and the current
loop, sampled at Tsi with its PI and computation delay, answers

    di_k = Y(Omega_k) e_k,   Y = G(j Omega) / (1 + C(z) G_zoh(z)),  z = exp(j Omega Tsi),

G = 1/(L s + R_s) with L the map's incremental inductance there
(:func:`spmsm.model.flux_map.inductances`), C the PI times z^-d
(:func:`spmsm.control.loops.current_controller`).  The torque harmonic is
the map's own plus that of the currents, T_k + K_q di_q,k + K_d di_d,k
(K_q, K_d the map's position-mean dT/di_q, dT/di_d there).  On the inertia
it forces, with the speed loop open, dw_0,k = T_tot,k / (j Omega_k J + B)
(complex coefficients, as T_k: the amplitude of a harmonic is 2 |c_k|).

The speed loop (sampled at Tsw; its PI, delay, measurement and observer:
:func:`spmsm.control.loops.speed_open_loop`) sees the samples of that
ripple times the measurement's response H (1 for ``sample``, the mean over
Tsw otherwise); closed, its samples become S_w H dw_0,k, S_w = 1/(1 +
L_w(z_w)), z_w = exp(j Omega_k Tsw), so its i_q* samples are
u_k = (S_w - 1) H dw_0,k / P_w(z_w) (P_w: :func:`~spmsm.control.loops.speed_plant`,
i_q* to measured speed).  Held over Tsw, u_k is a staircase whose lines
are the images Omega_k,n = Omega_k + 2 pi n / Tsw (n = -:data:`IMAGES` ..
:data:`IMAGES`) with the hold's weight (1 - exp(-j Omega_k,n Tsw)) / (j
Omega_k,n Tsw); each reaches the speed through the speed loop's delay, the
closed current loop T_i (:func:`~spmsm.control.loops.current_closed_loop`,
at exp(j Omega_k,n Tsi)) and the inertia, as Q_k,n.  The speed ripple of
harmonic k is dw_0,k + sum_n Q_k,n, whose amplitude is at most
2 (|dw_0,k + Q_k,0| + sum_{n != 0} |Q_k,n|), and the speed's peak to peak
at most the sum over the harmonics of twice that:

    Delta n_forced = sum_k 4 (|dw_0,k + Q_k,0| + sum_{n != 0} |Q_k,n|)      (rad/s)

The images are checked against the lifted model: at the speed samples they
add up to S_w dw_0,k (``sample_residual``, the relative difference: 1.4-9 %
on the maps met, the current loop being taken between its samples as at
them).  ``triangle_pp_rpm`` is the cruder bound sum_k 4 |dw_0,k| (1 +
|S_w - 1| |H|) (the sampled correction added in amplitude), the same at
1500 r/min but up to 6 x above the ripple at 300 r/min, where the speed
loop rejects most of it.

For a pure cogging A sin(N theta_m) at a speed where the speed loop does not
act, this is 2 A / (J N omega_m) = W_pp / (J omega_m), the inertia's
bound of :func:`spmsm.model.flux_map.ripple_work`.  A loop that is not
linearly stable has no forced steady state: its part is left out (no
correction for the speed loop's, no current for the current loop's), and
the oscillation test then judges the ripple against the open loop's bound.

Not modelled: the decoupling's error (the controller's nominal inductances
and the sampled speed), the position dependence of the inductance, the
current loop between its samples and the load observer's i_q input.  The
oscillation test's margin covers them
(:data:`spmsm.sim.oscillation.OSC_FORCED_MARGIN`, where the measured ratios
are).
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np

from spmsm.control import loops
from spmsm.control.margins import response
from spmsm.control.tuning import Gains
from spmsm.model.flux_map import FluxMap, forward, inductances
from spmsm.base.frames import rpm_to_rad_s
from spmsm.model.parameters import Parameters

SAMPLES_PER_STEP = 16
"""Points per theta step of the map at which its interpolant is sampled
for the Fourier coefficients."""

HARMONICS = 40
"""Harmonics of the map's theta period summed (of the 16 n_theta/2 the
sampling resolves; beyond the 40th the map's coefficients and the loops'
responses are negligible: the inertia divides by Omega)."""

IMAGES = 40
"""Images Omega + 2 pi n / Tsw (n = -40..40) of the held i_q* summed."""

DIFF_A = 0.05
"""Half step (A) of the central differences for dT/di_q and dT/di_d."""


@dataclasses.dataclass(frozen=True)
class ForcedRipple:
    """The bound of :func:`forced_speed_ripple` and its parts, by harmonic
    k = 1.. of the map's theta period, each an amplitude (2 |c_k|):
    ``omega_rad_s`` (Omega_k), ``torque_map_Nm`` (the map's own torque at
    fixed current), ``iq_A`` and ``id_A`` (the current the EMF harmonics
    drive and the speed loop's i_q* at Omega_k), ``torque_Nm`` (the total
    torque at fixed i_q*), ``speed_open_rad_s`` (dw_0,k, the speed loop
    open), ``speed_rad_s`` (the bound of harmonic k's amplitude, images
    included) and ``speed_factor`` (their ratio); ``pp_rad_s`` and ``pp_rpm``
    the bound (twice the sum of ``speed_rad_s``), ``iq_pp_A`` twice the sum
    of ``iq_A``; ``sample_residual`` and ``triangle_pp_rpm`` (module text);
    ``current_stable``, ``speed_stable`` whether the linear loops are;
    ``iq_open_pp_A`` the bound of the i_q ripple with the current loop open,
    4 sum_k |e_q,k / (j Omega_k L_q + R_s)| (the back-EMF harmonics on the
    winding alone): what the currents ripple by while the voltage limit
    holds the current PIs, which the oscillation test's current floor
    covers (:mod:`spmsm.sim.oscillation`)."""

    omega_rad_s: np.ndarray
    torque_map_Nm: np.ndarray
    iq_A: np.ndarray
    id_A: np.ndarray
    torque_Nm: np.ndarray
    speed_open_rad_s: np.ndarray
    speed_factor: np.ndarray
    speed_rad_s: np.ndarray
    pp_rad_s: float
    pp_rpm: float
    iq_pp_A: float
    current_stable: bool
    speed_stable: bool
    sample_residual: np.ndarray
    triangle_pp_rpm: float
    iq_open_pp_A: float


def _fourier(fmap: FluxMap, i_d: float, i_q: float) -> tuple[np.ndarray, ...]:
    """Complex Fourier coefficients c_k (k = 0..M/2; x = sum c_k e^{j k 2 pi
    theta/P} over all k, real signal) of psi_d, psi_q, T at the currents,
    over one theta period of the interpolant."""
    n = fmap.theta_e_deg.size
    m = n * SAMPLES_PER_STEP
    th = fmap.theta_e_deg[0] + np.arange(m) * (fmap.period_deg / m)
    psi_d, psi_q, T = forward(fmap, i_d, i_q, th)
    return tuple(np.fft.rfft(x) / m for x in (psi_d, psi_q, T))


def _slope(fmap: FluxMap, i_d: float, i_q: float) -> tuple[float, float]:
    """Position-mean dT/di_d and dT/di_q (N m/A) of the map at the currents,
    by central differences of :data:`DIFF_A`."""
    n = fmap.theta_e_deg.size
    m = n * SAMPLES_PER_STEP
    th = fmap.theta_e_deg[0] + np.arange(m) * (fmap.period_deg / m)
    dd = np.array([DIFF_A, -DIFF_A, 0.0, 0.0])[:, None]
    dq = np.array([0.0, 0.0, DIFF_A, -DIFF_A])[:, None]
    T = forward(fmap, i_d + dd, i_q + dq, th[None, :])[2].mean(axis=1)
    return (T[0] - T[1]) / (2.0 * DIFF_A), (T[2] - T[3]) / (2.0 * DIFF_A)


def _current_open_loop(params: Parameters, gains: Gains, axis: str):
    """The current loop's gain C(z) z^-d G(z) of one axis
    (:func:`spmsm.control.loops.current_open_loop`), with the zero-order-hold
    plant written in closed form, G(z) = (1 - a) / (R_s (z - a)),
    a = exp(-R_s Tsi / L), instead of by ``c2d`` (the same transfer function,
    ten times faster: the bound is computed for every row of a batch)."""
    L = loops.axis_inductance(params.motor, axis)
    R, T = params.motor.Rs, params.timing.Tsi
    a = math.exp(-R * T / L)
    plant = ct.tf([(1.0 - a) / R], [1.0, -a], T)
    return loops.current_controller(params, gains) * plant


def _axis_admittance(params: Parameters, gains: Gains, axis: str, omega: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, bool]:
    """Y(Omega) = G(j Omega) / (1 + L_i(z)) of one current axis (A/V), the
    closed loop T_i = L_i / (1 + L_i) at ``omega`` and whether that loop is
    linearly stable."""
    L = loops.axis_inductance(params.motor, axis)
    G = 1.0 / (1j * omega * L + params.motor.Rs)
    open_loop = _current_open_loop(params, gains, axis)
    closed = ct.feedback(open_loop, 1)
    stable = loops.is_stable(closed)
    T_i = response(closed, omega)                   # (finite at z = 1, where L_i is not)
    return (G * (1.0 - T_i) if stable else np.zeros_like(G)), T_i, stable


def _measurement(params: Parameters, omega: np.ndarray) -> np.ndarray:
    """The speed measurement's response H to a speed sinusoid: 1 for the
    sampled speed, the mean over the last Tsw for ``average`` and
    ``encoder`` (a position difference over Tsw)."""
    if params.reading.speed_measurement == "sample":
        return np.ones_like(omega, dtype=complex)
    x = omega * params.timing.Tsw
    return (1.0 - np.exp(-1j * x)) / (1j * x)


def forced_speed_ripple(params: Parameters, gains: Gains, fmap: FluxMap,
                        n_ref_rpm: float | None = None,
                        harmonics: int = HARMONICS, i_d_A: float = 0.0) -> ForcedRipple:
    """The bound of the position-locked speed ripple (module text) of the
    flux-map plant ``fmap`` with ``gains``, at ``n_ref_rpm`` (default the
    scenario's reference) and no load, about the operating point i_d =
    ``i_d_A`` (A; 0 below base speed, the field-weakening current above it,
    :func:`spmsm.control.field_weakening.map_unloaded_id`).  ``params.motor``
    gives the plant's R_s, J, B and p (the inductances and K_t come from the
    map), its reading the loops' forms and delays."""
    m = params.motor
    p = m.p
    n_ref = params.scenario.n_ref if n_ref_rpm is None else float(n_ref_rpm)
    w_m = rpm_to_rad_s(n_ref)
    w_e = p * w_m
    i_d0 = float(i_d_A)
    # the operating point: i_d0, i_q0 the friction's current (K_t of the map)
    Kq = _slope(fmap, i_d0, 0.0)[1]
    iq0 = m.B * w_m / Kq if Kq > 0.0 else 0.0
    Kd, Kq = _slope(fmap, i_d0, iq0)
    cd, cq, cT = _fourier(fmap, i_d0, iq0)
    k = np.arange(1, min(harmonics, cT.size - 1) + 1)
    order = k * 360.0 / fmap.period_deg                 # electrical order h
    omega = order * abs(w_e)
    # the back-EMF harmonics and the currents they drive
    e_d = w_e * (cq[k] - 1j * order * cd[k])
    e_q = -w_e * (cd[k] + 1j * order * cq[k])
    ind = inductances(fmap, i_d0, iq0)
    plant = dataclasses.replace(params, motor=dataclasses.replace(
        m, Ld=ind["Ld_inc"], Lq=ind["Lq_inc"], psi_f=Kq / (1.5 * p)))
    if w_e != 0.0:
        Yd, _, ok_d = _axis_admittance(plant, gains, "d", omega)
        Yq, _, ok_q = _axis_admittance(plant, gains, "q", omega)
    else:
        Yd = Yq = np.zeros(k.shape, dtype=complex)
        ok_d = ok_q = True
    di_d, di_q = Yd * e_d, Yq * e_q
    iq_open = (np.abs(e_q / (1j * omega * ind["Lq_inc"] + m.Rs)) if w_e != 0.0
               else np.zeros(k.shape))                 # the current loop open
    T_tot = cT[k] + Kq * di_q + Kd * di_d
    if w_e != 0.0:
        w0 = T_tot / (1j * omega * m.J + m.B)
    else:                                               # at standstill the map's torque is
        w0 = np.zeros(k.shape, dtype=complex)           # static: nothing ripples
    # the speed loop's correction: i_q* held over Tsw, images Omega + 2 pi n / Tsw
    P_loop = loops.speed_plant(plant, gains)
    if plant.reading.speed_observer == "none":
        L_w = ct.series(loops.speed_controller(plant, gains), P_loop)
    else:
        L_w = loops.speed_open_loop(plant, gains)
    speed_stable = loops.is_stable(ct.feedback(L_w, 1))
    amp = np.abs(w0)
    iq_amp = np.abs(di_q)
    residual = np.zeros(k.shape)
    triangle = amp
    if speed_stable and w_e != 0.0:
        t = params.timing
        H = _measurement(plant, omega)
        S = 1.0 / (1.0 + response(L_w, omega))
        triangle = amp * (1.0 + np.abs(S - 1.0) * np.abs(H))
        P_w = response(P_loop, omega)
        u = (S - 1.0) * H * w0 / P_w                      # the i_q* samples, A
        n = np.arange(-IMAGES, IMAGES + 1)
        W = omega[:, None] + 2.0 * math.pi / t.Tsw * n[None, :]  # (harmonic, image)
        x = W * t.Tsw
        small = np.abs(x) < 1e-9
        zoh = np.where(small, 1.0, (1.0 - np.exp(-1j * x)) / np.where(small, 1.0, 1j * x))
        T_i = _axis_admittance(plant, gains, "q", W.ravel())[1].reshape(W.shape)
        i_n = T_i * np.exp(-1j * W * params.speed_delay_samples * t.Tsi) * zoh * u[:, None]
        Q = Kq * i_n / (1j * W * m.J + m.B)                    # speed of each image
        mid = IMAGES
        amp = np.abs(w0 + Q[:, mid]) + np.sum(np.abs(Q), axis=1) - np.abs(Q[:, mid])
        iq_amp = np.abs(di_q + i_n[:, mid])
        # at the speed samples the images add up to what the lifted model gives
        residual = np.abs(w0 + Q.sum(axis=1) - S * w0) / np.maximum(np.abs(w0), 1e-300)
    speed = 2.0 * amp                                   # amplitudes
    factor = amp / np.maximum(np.abs(w0), 1e-300)
    pp = 2.0 * float(np.sum(speed))
    return ForcedRipple(omega_rad_s=omega, torque_map_Nm=2.0 * np.abs(cT[k]),
                        iq_A=2.0 * iq_amp, id_A=2.0 * np.abs(di_d),
                        torque_Nm=2.0 * np.abs(T_tot), speed_open_rad_s=2.0 * np.abs(w0),
                        speed_factor=factor, speed_rad_s=speed, pp_rad_s=pp,
                        pp_rpm=pp * 30.0 / math.pi, iq_pp_A=4.0 * float(np.sum(iq_amp)), sample_residual=residual,
                        triangle_pp_rpm=4.0 * float(np.sum(triangle)) * 30.0 / math.pi,
                        current_stable=bool(ok_d and ok_q), speed_stable=speed_stable,
                        iq_open_pp_A=4.0 * float(np.sum(iq_open)))
