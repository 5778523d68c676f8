"""The operating envelope by constrained maximisation, for the dq constants
(Ld != Lq allowed) or a flux map.

The steady-state equations of :mod:`spmsm.model.steady_state`, the torque
maximised at each speed over (i_d, i_q) under both limits (SLSQP from the
best point of a polar grid over the current disc).  The base speed is the
voltage-limit speed of the maximum-torque point at standstill (below it that
point is the answer: |u| of a fixed motoring point grows with speed), the
maximum speed the speed at which the largest torque reaches zero (bisection,
then Brent), the rated-torque speed likewise.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from spmsm.model.envelope_points import Envelope, envelope_point, region_of, speed_grid
from spmsm.model.flux_map import FluxMap
from spmsm.base.frames import rad_s_to_rpm, rpm_to_rad_s
from spmsm.model.rated import rated_torque
from spmsm.model.steady_state import FluxFunction, check_limits, dq_flux, map_flux, steady_motor
from spmsm.base.values import ParameterError

BINDING_RTOL = 1e-6
"""A limit binds where the point is within this fraction of it."""
FEASIBLE_RTOL = 1e-9
"""A numerical point may exceed a limit by at most this fraction."""
GRID_RADII, GRID_ANGLES = 25, 73
"""The polar grid over the current disc (radii from 0 to I_max, current
angles 0 to 180 deg from +d) that seeds the numerical maximisation."""
FD_STEP_A = 1e-6
"""Central-difference step (A) of the numerical gradients (exact for the
dq constants' quadratics up to rounding; a subgradient on a map's cell edge)."""
SPEED_RTOL = 1e-12
"""Relative width to which the numerical maximum speed is bisected."""


@dataclass(frozen=True)
class _Solution:
    T: float
    i_d: float
    i_q: float
    u: float
    feasible: bool


class _Steady:
    """The steady state at one motor: torque and the two limit margins."""

    def __init__(self, flux: FluxFunction, Rs: float, u_lim: float, I_lim: float) -> None:
        self.flux, self.Rs, self.u_lim, self.I_lim = flux, Rs, u_lim, I_lim
        self.T_scale = max(abs(float(flux(np.zeros(1), np.array([I_lim]))[2][0])), 1e-9)

    def evaluate(self, i_d, i_q, w_e):
        """T (N m), |u| (V) at arrays of currents (A), electrical speed (rad/s)."""
        psi_d, psi_q, T = self.flux(i_d, i_q)
        return T, np.hypot(self.Rs * i_d - w_e * psi_q, self.Rs * i_q + w_e * psi_d)

    def seed(self, w_e: float) -> np.ndarray:
        """The best point of the polar grid: the feasible one of largest
        torque, or the least infeasible."""
        r = np.linspace(0.0, self.I_lim, GRID_RADII)[:, None]
        g = np.linspace(0.0, math.pi, GRID_ANGLES)[None, :]
        i_d, i_q = (r * np.cos(g)).ravel(), (r * np.sin(g)).ravel()
        T, u = self.evaluate(i_d, i_q, w_e)
        ok = u <= self.u_lim
        k = int(np.argmax(np.where(ok, T, -np.inf))) if ok.any() else int(np.argmin(u))
        return np.array([i_d[k], i_q[k]])

    def maximise(self, w_e: float, starts: Sequence[np.ndarray] = (),
                 voltage: bool = True) -> _Solution:
        """Largest torque at ``w_e`` (rad/s) under the current limit and
        (``voltage``) the voltage limit: SLSQP from the grid's best point
        and each of ``starts``; the best feasible result."""
        from scipy.optimize import minimize

        h = FD_STEP_A
        offs_d = np.array([0.0, h, -h, 0.0, 0.0])
        offs_q = np.array([0.0, 0.0, 0.0, h, -h])

        memo: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = {}

        def parts(x):                    # T, |u| at x and its four neighbours, once per x
            key = (float(x[0]), float(x[1]))
            if key not in memo:
                memo.clear()
                memo[key] = self.evaluate(x[0] + offs_d, x[1] + offs_q, w_e)
            return memo[key]

        def grad(v):
            return np.array([(v[1] - v[2]) / (2 * h), (v[3] - v[4]) / (2 * h)])

        cons = [{"type": "ineq", "fun": lambda x: 1.0 - (x[0] ** 2 + x[1] ** 2) / self.I_lim ** 2,
                 "jac": lambda x: -2.0 * x / self.I_lim ** 2}]
        if voltage:
            cons.append({"type": "ineq",
                         "fun": lambda x: 1.0 - (parts(x)[1][0] / self.u_lim) ** 2,
                         "jac": lambda x: -grad((parts(x)[1] / self.u_lim) ** 2)})
        best: _Solution | None = None
        for x0 in (self.seed(w_e) if voltage else np.array([0.0, self.I_lim]), *starts):
            res = minimize(lambda x: -parts(x)[0][0] / self.T_scale, x0,
                           jac=lambda x: -grad(parts(x)[0]) / self.T_scale, method="SLSQP",
                           constraints=cons, options={"ftol": 1e-15, "maxiter": 300})
            x = res.x
            T, u = (float(v[0]) for v in self.evaluate(x[:1], x[1:], w_e))
            I = math.hypot(*x)
            feasible = (I <= self.I_lim * (1 + FEASIBLE_RTOL)
                        and (not voltage or u <= self.u_lim * (1 + FEASIBLE_RTOL)))
            sol = _Solution(T, float(x[0]), float(x[1]), u, feasible)
            if best is None or (sol.feasible, sol.T) > (best.feasible, best.T):
                best = sol
        return best  # type: ignore[return-value]

    def region(self, s: _Solution) -> str:
        return region_of(math.hypot(s.i_d, s.i_q) >= self.I_lim * (1 - BINDING_RTOL),
                       s.u >= self.u_lim * (1 - BINDING_RTOL))

    def limit_speed(self, i_d: float, i_q: float, w_hi: float) -> float:
        """Electrical speed (rad/s) at which the fixed point (i_d, i_q)
        reaches the voltage limit (root of |u| - u_max)."""
        from scipy.optimize import brentq
        f = lambda w: float(self.evaluate(np.array([i_d]), np.array([i_q]), w)[1][0]) - self.u_lim
        while f(w_hi) < 0:
            w_hi *= 2.0
        return brentq(f, 0.0, w_hi, xtol=1e-12, rtol=1e-15)


def numerical_envelope(params, flux_map: FluxMap | None = None,
                       speeds_rpm: Sequence[float] | None = None) -> Envelope:
    """The envelope by constrained maximisation of torque at each speed
    (module docstring): for the plant's dq constants of ``params`` (Ld != Lq
    allowed) or, with ``flux_map``, for its position-mean flux linkages and
    torque (Rs, p and the limits still from ``params``)."""
    mot = steady_motor(params)
    check_limits(mot)
    T_N = rated_torque(params.motor)
    if flux_map is not None:
        flux_map.check_covers(mot.I_max_A)
    flux = dq_flux(mot) if flux_map is None else map_flux(flux_map)
    st = _Steady(flux, mot.Rs_ohm, mot.u_max_V, mot.I_max_A)
    p = mot.p
    rpm = lambda w: rad_s_to_rpm(w / p)
    # base speed: the standstill maximum-torque point reaches the voltage limit
    s0 = st.maximise(0.0, voltage=False)
    w_guess = mot.u_max_V / max(abs(float(flux(np.array([0.0]), np.array([0.0]))[0][0])), 1e-6)
    w_b = st.limit_speed(s0.i_d, s0.i_q, w_guess)
    # rated torque at least current (MTPA), and its voltage-limit speed
    w_bN = math.nan
    if s0.T >= T_N:
        from scipy.optimize import minimize
        x0 = np.array([s0.i_d, s0.i_q]) * T_N / s0.T
        res = minimize(lambda x: (x[0] ** 2 + x[1] ** 2) / mot.I_max_A ** 2, x0,
                       jac=lambda x: 2 * x / mot.I_max_A ** 2, method="SLSQP",
                       constraints=[{"type": "eq", "fun": lambda x: (
                           float(flux(x[:1], x[1:])[2][0]) - T_N) / st.T_scale}],
                       options={"ftol": 1e-15, "maxiter": 300})
        w_bN = st.limit_speed(float(res.x[0]), float(res.x[1]), w_guess)

    def top(w_e: float, prev: _Solution | None) -> _Solution:
        starts = () if prev is None else (np.array([prev.i_d, prev.i_q]),)
        return st.maximise(w_e, starts)

    def first_below(level: float, w_lo: float, s_lo: _Solution, cap: float) -> float:
        """Bisect the speed above which the largest torque is below ``level``."""
        w_hi, prev = 2.0 * w_lo, s_lo
        while True:
            s = top(w_hi, prev)
            if not s.feasible or s.T <= level:
                break
            if w_hi > cap:
                return math.inf
            w_lo, prev, w_hi = w_hi, s, 2.0 * w_hi
        while not (s.feasible and s.T <= level):     # bisect until both ends are feasible
            w = 0.5 * (w_lo + w_hi)
            s_mid = top(w, prev)
            if s_mid.feasible and s_mid.T > level:
                w_lo, prev = w, s_mid
            else:
                w_hi, s = w, s_mid
            if w_hi - w_lo <= SPEED_RTOL * w_hi:
                return 0.5 * (w_lo + w_hi)
        from scipy.optimize import brentq
        return brentq(lambda w: top(w, prev).T - level, w_lo, w_hi, xtol=1e-12,
                      rtol=SPEED_RTOL)

    s_b = top(w_b, None)
    w_max = first_below(0.0, w_b, s_b, 64.0 * w_b)
    w_rN = first_below(T_N, w_b, s_b, 64.0 * w_b) if s0.T >= T_N else math.nan
    n_b, n_max = rpm(w_b), rpm(w_max)
    points, prev = [], None
    for n in speed_grid(speeds_rpm, n_b, n_max):
        w_e = p * rpm_to_rad_s(n)
        s = top(w_e, prev) if n > n_b else _Solution(s0.T, s0.i_d, s0.i_q, float(
            st.evaluate(np.array([s0.i_d]), np.array([s0.i_q]), w_e)[1][0]), True)
        if not s.feasible:
            raise ParameterError(f"envelope: no operating point within the limits at "
                                 f"{n:g} r/min")
        if n >= n_max:                     # the last point: zero torque at the voltage limit
            s = replace(s, T=max(s.T, 0.0))
        points.append(envelope_point(n, s.T, s.i_d, s.i_q, s.u,
                             "constant_torque" if n <= n_b else st.region(s)))
        prev = s
    return Envelope(tuple(points), n_b, rpm(w_bN), rpm(w_rN), n_max, T_N, mot.u_max_V,
                    mot.I_max_A, "dq" if flux_map is None else "fe", "numerical")



__all__ = ["numerical_envelope"]
