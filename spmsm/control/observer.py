"""A load-torque observer for the speed loop (``speed_observer = load``).

The speed PI of the paper reacts to a load step only through the speed
error it causes.  A disturbance observer estimates the load torque from the
measured speed and the measured q-axis current, and its estimate, divided by
the torque constant, is added to the PI's output: the load is compensated
from the first speed samples on, and the PI is left to track the reference.
(The observer runs at the speed samples, so it cannot undo the free fall of
the first Tsw after a load step, T_L Tsw / J; a faster speed loop can.)

Model, with i_q and T_L held over one speed period Tsw (Eq. 8, 11, the
controller's nominal K_t = 1.5 p psi_f, J and B):

    omega[k+1] = a omega[k] + b (K_t i_q[k] - T_L[k]),   T_L[k+1] = T_L[k],
    a = exp(-B Tsw / J),  b = (1 - a) / B   (b = Tsw / J for B = 0),

the exact zero-order-hold discretisation of J domega/dt = K_t i_q - T_L -
B omega.  The observer is the *current* (filtered) estimator of this model
(Franklin, Powell and Workman, *Digital Control of Dynamic Systems*, 3rd ed.,
Sec. 8.2): at sample k the prediction x_hat = (omega_hat, T_hat) is
corrected with the measured speed y,

    x_bar = x_hat + M (y - omega_hat),

x_bar's load estimate is used at once (i_q* += T_bar / K_t), and the next
prediction is x_hat[k+1] = A x_bar + B_u i_q[k].  The estimation error obeys
e[k+1] = (A - A M C) e[k]; M = A^-1 L with L placing both poles of A - L C at
p = exp(-bandwidth Tsw) (Ackermann's formula for this 2 x 2 case, solved in
:func:`observer_design`).  The gains are computed here once per parameter
set; the compiled kernel (:mod:`spmsm.sim.kernel`) and the linear model
(:func:`observer_controller`, used by :mod:`spmsm.control.loops`) both use
them, so the margins are those of the algorithm that runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from spmsm.model.parameters import Parameters
from spmsm.model.rated import torque_constant


@dataclass(frozen=True)
class ObserverDesign:
    """The observer's discrete model and gains (SI; speeds mechanical).

    ``a``, ``b``: omega[k+1] = a omega[k] + b (K_t i_q - T_L); ``Kt``: the
    nominal torque constant, N m/A; ``pole``: where both error poles sit
    (z); ``l1``, ``l2``: the predictor gains L; ``m1``, ``m2``: the current
    estimator's M = A^-1 L."""

    a: float
    b: float
    Kt: float
    pole: float
    l1: float
    l2: float
    m1: float
    m2: float

    @property
    def A(self) -> np.ndarray:
        """State matrix of (omega, T_L)."""
        return np.array([[self.a, -self.b], [0.0, 1.0]])

    @property
    def B_u(self) -> np.ndarray:
        """Input matrix of i_q, (2, 1)."""
        return np.array([[self.b * self.Kt], [0.0]])


def observer_design(params: Parameters) -> ObserverDesign:
    """The observer of the module text for ``params`` (its motor's nominal
    values, Tsw and ``observer_bandwidth``)."""
    m, Tsw = params.motor, params.timing.Tsw
    a = math.exp(-m.B * Tsw / m.J)
    b = (1.0 - a) / m.B if m.B > 0.0 else Tsw / m.J
    p = math.exp(-params.reading.observer_bandwidth * Tsw)
    # A - L C with C = (1, 0): z^2 - (1 + a - l1) z + (a - l1) - b l2 = (z - p)^2
    l1 = 1.0 + a - 2.0 * p
    l2 = ((a - l1) - p * p) / b
    # M = A^-1 L, A^-1 = [[1/a, b/a], [0, 1]]
    m1 = (l1 + b * l2) / a
    m2 = l2
    return ObserverDesign(a=a, b=b, Kt=torque_constant(m), pole=p, l1=l1, l2=l2, m1=m1, m2=m2)


def observer_controller(params: Parameters) -> ct.StateSpace:
    """The observer's feedforward as a discrete system at Tsw: inputs the
    measured speed (rad/s) and the measured i_q (A) at the speed sample,
    output the added i_q* = T_bar / K_t (A); states the predictions
    (omega_hat, T_hat)."""
    d = observer_design(params)
    # innovation nu = y - omega_hat; x_bar = x_hat + M nu; u = T_bar / K_t;
    # x_hat+ = A x_bar + B_u i_q
    A, M = d.A, np.array([[d.m1], [d.m2]])
    C = np.array([[1.0, 0.0]])
    Ao = A @ (np.eye(2) - M @ C)
    Bo = np.hstack([A @ M, d.B_u])
    Co = np.array([[0.0, 1.0]]) @ (np.eye(2) - M @ C) / d.Kt
    Do = np.array([[d.m2 / d.Kt, 0.0]])
    return ct.ss(Ao, Bo, Co, Do, params.timing.Tsw)
