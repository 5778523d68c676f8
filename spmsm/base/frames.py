"""Reference frames and units: the one copy of Clarke and Park, of r/min and
rad/s, and of the linear-region voltage limit.

Conventions of the whole package (the kernel, the inverter, the FE model):

* amplitude-invariant Clarke: a balanced set of phase amplitude X gives a
  space vector of length X; ``alpha`` lies on phase a;
* Park at the electrical angle ``theta_e`` of the rotor's d axis from phase
  a (rad); with it the torque is T = 1.5 p (psi_d i_q - psi_q i_d), Eq. 7;
* speeds in mechanical rad/s inside the models, in r/min where a name says
  so (``n_rpm``);
* the largest phase voltage a two-level inverter gives in its linear range
  (SVPWM) is Vdc/sqrt(3) (peak, against the neutral).

The functions are compiled (:func:`spmsm.base.jit.compiled`, inlined into
the kernel) and work on floats and on numpy arrays alike.  Those that rotate
take the angle's cosine and sine where a caller rotates several vectors by
one angle (the kernel computes them once per step).
"""

from __future__ import annotations

import math

import numpy as np

from spmsm.base.jit import compiled

SQRT3 = math.sqrt(3.0)
"""sqrt(3)."""
RPM_PER_RAD_S = 30.0 / math.pi
"""r/min per rad/s (60 / 2 pi)."""


@compiled(inline=True)
def rpm_to_rad_s(n_rpm):
    """Speed in r/min -> mechanical rad/s."""
    return n_rpm / RPM_PER_RAD_S


@compiled(inline=True)
def rad_s_to_rpm(omega):
    """Mechanical rad/s -> r/min."""
    return omega * RPM_PER_RAD_S


@compiled(inline=True)
def u_max(Vdc):
    """The linear-region SVPWM limit Vdc/sqrt(3), V (phase peak, the radius
    of the circle the dq voltage vector must stay in)."""
    return Vdc / SQRT3


@compiled(inline=True)
def clarke(a, b, c):
    """Phase values -> (alpha, beta), amplitude-invariant; the zero sequence
    (a + b + c)/3 drops out."""
    return (2.0 * a - b - c) / 3.0, (b - c) / SQRT3


@compiled(inline=True)
def inverse_clarke(alpha, beta):
    """(alpha, beta) -> the phase values (a, b, c) of zero sequence 0."""
    return (alpha, -0.5 * alpha + 0.5 * SQRT3 * beta, -0.5 * alpha - 0.5 * SQRT3 * beta)


@compiled(inline=True)
def park_cs(alpha, beta, cos_th, sin_th):
    """(alpha, beta) -> (d, q) for a d axis at the angle whose cosine and
    sine are given."""
    return alpha * cos_th + beta * sin_th, -alpha * sin_th + beta * cos_th


@compiled(inline=True)
def inverse_park_cs(d, q, cos_th, sin_th):
    """(d, q) -> (alpha, beta) for a d axis at the angle whose cosine and
    sine are given."""
    return d * cos_th - q * sin_th, d * sin_th + q * cos_th


@compiled(inline=True)
def park(alpha, beta, theta_e):
    """(alpha, beta) -> (d, q) at the electrical angle ``theta_e`` (rad)."""
    return park_cs(alpha, beta, np.cos(theta_e), np.sin(theta_e))


@compiled(inline=True)
def inverse_park(d, q, theta_e):
    """(d, q) -> (alpha, beta) at the electrical angle ``theta_e`` (rad)."""
    return inverse_park_cs(d, q, np.cos(theta_e), np.sin(theta_e))


@compiled(inline=True)
def abc_to_dq(a, b, c, theta_e):
    """Phase values -> (d, q) at ``theta_e``: Clarke, then Park."""
    alpha, beta = clarke(a, b, c)
    return park(alpha, beta, theta_e)


@compiled(inline=True)
def dq_to_abc(d, q, theta_e):
    """(d, q) at ``theta_e`` -> phase values (a, b, c): inverse Park, then
    inverse Clarke."""
    alpha, beta = inverse_park(d, q, theta_e)
    return inverse_clarke(alpha, beta)
