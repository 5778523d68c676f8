"""Closed-form, delay-aware PI tuning: the ``designed`` scheme.

Both loops are tuned by the two classic rules of cascaded drive control,
each on the small time constants the implementation actually has (the
delays of ``params.reading``), not on a factor chosen to return a printed
table.  Nothing here is fitted: every constant below is derived from the
motor, the sampling periods and the reading.

Sources
-------
* Modulus (technical) optimum, "Betragsoptimum", and symmetric optimum,
  "symmetrisches Optimum", as used for cascaded drives:
  D. Schroeder, *Elektrische Antriebe - Regelung von Antriebssystemen*,
  Springer (the chapters on the optimisation of control loops: Betragsoptimum
  and symmetrisches Optimum); W. Leonhard, *Control of Electrical Drives*,
  3rd ed., Springer, 2001 (the design of cascaded loops).
* Symmetric optimum: C. Kessler, "Das symmetrische Optimum",
  Regelungstechnik 6, 1958.
* Both rules compared with other criteria: J. W. Umland and M. Safiuddin,
  "Magnitude and symmetric optimum criterion for the design of linear
  control systems: what is it and how does it compare with the others?",
  IEEE Trans. Industry Applications 26(3), 1990.
* The current loop's bandwidth form Kp = alpha L, Ki = alpha R
  (:func:`current_design` with alpha = 1/(2 T_sigma,i)): L. Harnefors and
  H.-P. Nee, "Model-based current control of AC machines using the internal
  model control method", IEEE Trans. Industry Applications 34(1), 1998.

Units as in :mod:`spmsm.control.tuning`: Kpi V/A, Kii V/(A s), Kpw A s/rad
(mechanical rad/s), Kiw A/rad; times in s, frequencies in rad/s.

Current loop: modulus optimum
-----------------------------
After decoupling, one axis is 1/(R + s L) (Eq. 12), with the large time
constant T_1 = L/R (2.88 ms for the paper's motor).  The small delays of the
loop are lumped into one first-order lag 1/(1 + s T_sigma,i):

    T_sigma,i = current_delay Tsi      (computation: the voltage computed at
                                        one sample is applied at the next)
              + Tsi / 2                (the zero-order hold: the voltage is
                                        held over Tsi, on average Tsi/2 late)

Nothing else is lumped in: the average inverter model applies the commanded
voltage at once (no PWM transport delay beyond the hold), and the current is
sampled without a filter.  The PI C(s) = Kpi (1 + s T_i)/(s T_i) with
T_i = T_1 = L/R cancels the plant pole, leaving the open loop

    L_o(s) = Kpi / (s L (1 + s T_sigma,i)),

and the modulus optimum, |T(j omega)| = 1 as flat as possible (the s^2 term
of |1 + L_o|^2 cancelled), asks for

    Kpi = L / (2 T_sigma,i),     Kii = Kpi / T_i = Kpi R / L.

The closed loop is then 1/(1 + 2 T_sigma,i s + 2 T_sigma,i^2 s^2): damping
1/sqrt(2), 4.3 % step overshoot, crossover at 0.455/T_sigma,i (from
4 x^2 (1 + x^2) = 1, x = omega T_sigma,i) and 65.5 deg phase margin in
continuous time.  For the outer loop it is close to the first-order lag
1/(1 + s T_eq,i) with T_eq,i = 2 T_sigma,i (the s^2 term dropped).

With current_delay = 1, T_sigma,i = 1.5 Tsi and Kpi = L/(3 Tsi)
(27.3 V/A for L = 8.2 mH, Tsi = 100 us); with current_delay = 0,
T_sigma,i = Tsi/2 and Kpi = L/Tsi (82 V/A).  The paper's Eq. 13,
Kpi = 0.5 L/Tsi, is this rule with T_sigma,i = Tsi.

Speed loop: symmetric optimum
-----------------------------
Above the mechanical corner B/J the plant from i_q* to speed is the
integrator K_t/(J s), K_t = 1.5 p psi_f (Eq. 11), behind the small time
constants of the speed loop, lumped into

    T_sigma,w = T_eq,i = 2 T_sigma,i   (the closed current loop)
              + speed_delay_s          (a speed sample's i_q* is first used
                                        this long after the sample)
              + Tsw / 2                (speed_measurement average or
                                        encoder: the mean over the last Tsw
                                        lags the speed by Tsw/2; 0 for
                                        sample)
              + Tsw / 2                (the speed PI's own hold: i_q* is
                                        held over Tsw).

A PI on an integrator with a lag cannot cancel a pole; the symmetric
optimum places the crossover at the geometric mean of the PI corner 1/T_i,w
and the lag corner 1/T_sigma,w, a factor a from each:

    omega_c = 1 / (a T_sigma,w),   T_i,w = a^2 T_sigma,w,
    Kpw = J / (a K_t T_sigma,w),   Kiw = Kpw / T_i,w = J / (a^3 K_t T_sigma,w^2).

Then |L_o(j omega_c)| = 1 exactly, and the phase margin, which is largest
there, is arctan(a) - arctan(1/a) = arctan((a^2 - 1)/(2 a)): 36.9 deg for
the classic a = 2 (Kessler's tuning, the closed loop's denominator
1 + 4 T s + 8 T^2 s^2 + 8 T^3 s^3), 45 deg for a = 1 + sqrt(2) = 2.414.
The design parameter a trades the load response (faster for small a) for
damping; a > 1 is required.

For the ``practice`` reading (current delay 1, speed delay one Tsw,
encoder): T_sigma,w = 0.3 + 1 + 0.5 + 0.5 = 2.3 ms and, with J = 0.0012
kg m^2, K_t = 0.96 N m/A, a = 2: Kpw = 0.272 A s/rad, Kiw = 29.5 A/rad.

Both rules are continuous-time approximations of the sampled loops; the
exact discrete margins of the result are those of
:mod:`spmsm.control.loops`.  The inductance is L_q (the torque axis; the d
axis uses the same gains, equal for an SPMSM), friction B is neglected in
the speed design (its corner B/J is far below omega_c).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from spmsm.control.tuning import Gains
from spmsm.model.parameters import Parameters
from spmsm.model.rated import torque_constant

SYMMETRIC_OPTIMUM_A = 2.0
"""The symmetric optimum's classic design parameter a (Kessler 1958):
crossover a factor a above the PI corner and below the lag corner."""

AVERAGED_MEASUREMENTS = ("average", "encoder")
"""Speed measurements that give the mean speed over the last Tsw (a lag of
Tsw/2); ``sample`` gives the instantaneous speed."""


@dataclass(frozen=True)
class CurrentDesign:
    """The modulus-optimum current loop and the time constants it rests on.

    Attributes
    ----------
    computation_delay_s
        current_delay x Tsi, s.
    hold_s
        Tsi/2, the zero-order hold's mean delay, s.
    T_sigma_s
        T_sigma,i, the lumped small time constant: the two above, s.
    T_i_s
        PI integral time = L/R (pole-zero cancellation), s.
    equivalent_s
        T_eq,i = 2 T_sigma,i, the first-order equivalent of the closed loop
        as the speed loop sees it, s.
    crossover_rad_s
        Kpi/L = 1/(2 T_sigma,i), the design crossover of the cancelled loop
        taken as an integrator, rad/s.
    Kpi, Kii
        V/A and V/(A s).
    """

    computation_delay_s: float
    hold_s: float
    T_sigma_s: float
    T_i_s: float
    equivalent_s: float
    crossover_rad_s: float
    Kpi: float
    Kii: float


@dataclass(frozen=True)
class SpeedDesign:
    """The symmetric-optimum speed loop and the time constants it rests on.

    Attributes
    ----------
    current_loop_s
        T_eq,i of the closed current loop, s.
    iq_delay_s
        speed_delay_s of the reading, s.
    measurement_s
        Tsw/2 for an averaged speed (``average``, ``encoder``), 0 for
        ``sample``, s.
    hold_s
        Tsw/2, the hold of the speed PI's output, s.
    T_sigma_s
        T_sigma,w: the sum of the four above, s.
    a
        The symmetric optimum's design parameter.
    K_t
        Torque constant 1.5 p psi_f, N m/A (Eq. 11).
    T_i_s
        PI integral time a^2 T_sigma,w, s.
    crossover_rad_s
        1/(a T_sigma,w), rad/s.
    phase_margin_deg
        arctan((a^2 - 1)/(2 a)), the continuous design's phase margin, deg.
    Kpw, Kiw
        A s/rad and A/rad.
    """

    current_loop_s: float
    iq_delay_s: float
    measurement_s: float
    hold_s: float
    T_sigma_s: float
    a: float
    K_t: float
    T_i_s: float
    crossover_rad_s: float
    phase_margin_deg: float
    Kpw: float
    Kiw: float


@dataclass(frozen=True)
class Design:
    """The ``designed`` gains with how they arise, for ``params.reading``.

    ``reading`` is the named preset; the design uses the options as resolved,
    including any set apart from the preset."""

    reading: str
    current: CurrentDesign
    speed: SpeedDesign

    @property
    def gains(self) -> Gains:
        return Gains(self.current.Kpi, self.current.Kii, self.speed.Kpw, self.speed.Kiw)

    @property
    def T_sigma_i_s(self) -> float:
        """T_sigma,i, s."""
        return self.current.T_sigma_s

    @property
    def T_sigma_w_s(self) -> float:
        """T_sigma,w, s."""
        return self.speed.T_sigma_s

    def as_dict(self) -> dict:
        return {"reading": self.reading, "current": asdict(self.current),
                "speed": asdict(self.speed), "gains": self.gains.as_dict()}


def current_design(params: Parameters) -> CurrentDesign:
    """Modulus optimum on 1/(R + s L_q) with T_sigma,i from the reading's
    computation delay and the hold (module text):
    Kpi = L/(2 T_sigma,i), Kii = Kpi R/L."""
    Tsi = params.timing.Tsi
    L, R = params.motor.Lq, params.motor.Rs
    computation = params.reading.current_delay * Tsi
    hold = 0.5 * Tsi
    T_sigma = computation + hold
    Kpi = L / (2.0 * T_sigma)
    T_i = L / R
    return CurrentDesign(computation_delay_s=computation, hold_s=hold, T_sigma_s=T_sigma,
                         T_i_s=T_i, equivalent_s=2.0 * T_sigma, crossover_rad_s=Kpi / L,
                         Kpi=Kpi, Kii=Kpi / T_i)


def speed_design(params: Parameters, current: CurrentDesign,
                 a: float = SYMMETRIC_OPTIMUM_A) -> SpeedDesign:
    """Symmetric optimum on K_t/(J s) with T_sigma,w from the closed current
    loop, the reading's i_q* delay, its speed measurement and the hold
    (module text): Kpw = J/(a K_t T_sigma,w), Kiw = Kpw/(a^2 T_sigma,w)."""
    if not (math.isfinite(a) and a > 1.0):
        raise ValueError(f"the symmetric optimum's a must be a number above 1 (got {a!r})")
    Tsw = params.timing.Tsw
    r = params.reading
    measurement = 0.5 * Tsw if r.speed_measurement in AVERAGED_MEASUREMENTS else 0.0
    hold = 0.5 * Tsw
    T_sigma = current.equivalent_s + r.speed_delay_s + measurement + hold
    K_t = torque_constant(params.motor)
    Kpw = params.motor.J / (a * K_t * T_sigma)
    T_i = a * a * T_sigma
    return SpeedDesign(current_loop_s=current.equivalent_s, iq_delay_s=r.speed_delay_s,
                       measurement_s=measurement, hold_s=hold, T_sigma_s=T_sigma, a=a,
                       K_t=K_t, T_i_s=T_i, crossover_rad_s=1.0 / (a * T_sigma),
                       phase_margin_deg=math.degrees(math.atan((a * a - 1.0) / (2.0 * a))),
                       Kpw=Kpw, Kiw=Kpw / T_i)


def design(params: Parameters, a: float = SYMMETRIC_OPTIMUM_A) -> Design:
    """The delay-aware design for ``params`` and its reading, with every
    intermediate time constant (module text)."""
    current = current_design(params)
    return Design(reading=params.reading.name, current=current,
                  speed=speed_design(params, current, a))


def designed(params: Parameters, a: float = SYMMETRIC_OPTIMUM_A) -> Gains:
    """The ``designed`` scheme: modulus optimum (current loop) and symmetric
    optimum with parameter ``a`` (speed loop) on the delays of
    ``params.reading`` (module text).

    The paper's Eq. 13, Kpi = 0.5 L/Tsi, is the modulus optimum with
    T_sigma,i = Tsi; here T_sigma,i = current_delay Tsi + Tsi/2 (27.3 V/A
    with one sample of computation delay, 82 V/A without, for the paper's
    motor)."""
    return design(params, a).gains
