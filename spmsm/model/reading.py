"""How the discrete controller is implemented: the reading.

The paper leaves the discrete implementation unstated (integrator form,
computation delays, anti-windup, speed measurement).  A *reading* is one
choice of those seven options
(:data:`~spmsm.model.parameter_rules.READING_OPTIONS`); the named readings
(:data:`READING_PRESETS`) set them at once, and each option set by hand
overrides its reading's value.  :class:`Reading` also holds the controller's
options no reading sets: the encoder, the load observer and field weakening.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from spmsm.model.parameter_rules import WHOLE_RATIO_RTOL, coerce_fields
from spmsm.base.values import ParameterError

if TYPE_CHECKING:
    from spmsm.model.parameter_groups import Timing

READING_PRESETS: dict[str, dict[str, Any]] = {
    "paper": {"current_integrator": "forward", "speed_integrator": "backward",
              "current_delay": 0, "speed_delay_s": 0.0, "anti_windup": "clamp",
              "speed_measurement": "sample", "voltage_limit": "vector"},
    "firmware": {"current_integrator": "forward", "speed_integrator": "backward",
                 "current_delay": 1, "speed_delay_s": "Tsi", "anti_windup": "clamp",
                 "speed_measurement": "encoder", "voltage_limit": "vector"},
    "practice": {"current_integrator": "forward", "speed_integrator": "backward",
                 "current_delay": 1, "speed_delay_s": "Tsw", "anti_windup": "clamp",
                 "speed_measurement": "encoder", "voltage_limit": "vector"},
}
"""The named readings, presets over the speed loop's delay.  ``paper``: the
reading that reproduces the paper's Tables 5 and 6 best (see
``spmsm.studies.tables.readings``): no computation delay, the instantaneous
speed.  ``firmware`` and ``practice``: what a digital drive has: one sample
of computation delay in the current loop (the voltage computed at one
sampling instant is applied at the next), the speed from an incremental
encoder's position difference over Tsw, quantised to ``encoder_counts`` per
revolution, and a delay of the speed loop's i_q*: one current sample
(``firmware``: the speed PI runs inside the current-loop interrupt and its
output is used at the next one) or one speed sample (``practice``: a
Simulink rate transition, or a speed task whose output is picked up at the
next speed instant).  A preset's ``speed_delay_s`` is written as the period
it lasts (``"Tsi"``, ``"Tsw"``) and resolved with the parameters' timing."""


@dataclass(frozen=True)
class Reading:
    """How the discrete controller is implemented (the paper does not say).

    The defaults are the reading that reproduces the paper's Tables 5 and 6
    best among those tried (see ``spmsm.studies.tables.readings``); the others stay
    selectable.

    Attributes
    ----------
    current_integrator, speed_integrator
        Integrator of the current and the
        speed PI: ``forward`` Euler (the default of Simulink's discrete PID
        block), ``backward`` Euler or ``trapezoidal``.
    current_delay
        Samples of computation delay of the current loop (0 or 1):
        with 1, the voltage computed at one sampling instant is applied at the
        next, as in a real digital drive.
    speed_delay_s
        Delay of the speed loop's current reference, s: from the speed
        sampling instant to the current sample that first uses its i_q*.
        From 0 to one Tsw, a whole number of current samples Tsi (0: used
        at once; Tsi: at the next current sample; Tsw: at the next speed
        sample).  The former parameter ``speed_delay`` (0 or 1 speed
        samples) is still read: ``speed_delay: 1`` is ``speed_delay_s`` = Tsw.
    anti_windup
        ``clamp`` (conditional integration), ``backcalc`` (the
        integrator tracks the realised, limited output) or ``none``.
    speed_measurement
        ``sample`` (the instantaneous speed at each speed-loop
        instant), ``average`` (mean speed over the last Tsw, as from an
        ideal encoder's position difference) or ``encoder`` (the same from
        an encoder of ``encoder_counts`` per revolution).
    voltage_limit
        How ``|u| <= Vdc/sqrt(3)`` is enforced: ``vector`` (shrink
        the voltage vector, keeping its angle) or ``d_priority`` (limit u_d
        first, give u_q what is left).
    reading
        The named set of the seven options above (:data:`READING_PRESETS`):
        ``paper`` (the default), ``firmware`` or ``practice``.  Each option left ``None``
        (the default) takes the reading's value; one that is set stays.
        Resolved by :class:`Parameters`.
    encoder_counts
        Counts per revolution of the encoder of ``speed_measurement =
        encoder`` (10 000: a 2 500-line encoder read in quadrature, common on
        servo motors of this size); the measured speed is the difference of
        the quantised angle over Tsw, so it moves in steps of
        2 pi / (encoder_counts Tsw) rad/s (6 r/min at 1 ms).
    speed_observer
        ``none`` (the default, the paper's PI alone) or ``load``: a
        load-torque observer at the speed samples (states: speed and load
        torque, the controller's nominal K_t, J and B, the measured i_q as
        its input) whose estimate, T_L / K_t, is added to the speed PI's
        output (:mod:`spmsm.control.observer`).  Not one of the seven options
        a reading sets.
    observer_bandwidth
        Where the observer's two error poles are placed, rad/s: both at
        z = exp(-observer_bandwidth Tsw) (1000 rad/s: above the speed loop's
        crossover of a few hundred rad/s, below the Nyquist frequency
        pi/Tsw = 3142 rad/s of the paper's Tsw).
    field_weakening
        Where i_d* comes from (:mod:`spmsm.control.field_weakening`):
        ``none`` (the default: i_d* = 0, the paper's control, which stops
        at the voltage limit), ``feedforward`` (i_d* from the steady-state
        voltage ellipse of Eq. 5-6 with the controller's nominal constants
        at the measured speed, on the current circle; with ``plant=fe`` from
        a table of the flux map's steady state instead, as a drive's
        field-weakening table is made from its maps) or ``voltage_loop``
        (a PI on ``fw_margin u_max - |u*|`` that drives i_d* negative, never
        positive).  With either, i_q* is clipped to the current circle
        sqrt(iq_max^2 - i_d*^2).  Not one of the seven options a reading
        sets.
    fw_margin
        The fraction k of the voltage limit u_max = Vdc/sqrt(3) that field
        weakening aims ``|u|`` at (0.95): both methods compute or regulate the
        steady state to k u_max, leaving (1 - k) u_max = 16 V for the paper's
        motor to the current PIs, which need voltage beyond the steady state
        to move the current (a load step, the ramp) without hitting the
        limit.  Within (0, 1].
    fw_bandwidth
        The crossover of the voltage loop, rad/s, at the motor's maximum
        speed, where its gain d|u|/di_d ~ omega_e Ld is largest (500 rad/s:
        a tenth of the matched current loop's Kpi/Ls = 0.5/Tsi = 5000
        rad/s, Eq. 13, so that the voltage loop sees the current loop as
        done; below the maximum speed the loop is slower in proportion to
        speed).  Must stay below 0.5/Tsi.
    """

    reading: str = "paper"
    current_integrator: str | None = None
    speed_integrator: str | None = None
    current_delay: int | None = None
    speed_delay_s: float | None = None
    anti_windup: str | None = None
    speed_measurement: str | None = None
    voltage_limit: str | None = None
    encoder_counts: int = 10000
    speed_observer: str = "none"
    observer_bandwidth: float = 1000.0
    field_weakening: str = "none"
    fw_margin: float = 0.95
    fw_bandwidth: float = 500.0

    def __post_init__(self) -> None:
        coerce_fields(self)
        if not self.fw_margin <= 1.0:
            raise ParameterError(f"parameter 'fw_margin' must be within (0, 1], the fraction of "
                                 f"the voltage limit field weakening aims at "
                                 f"(got {self.fw_margin:g})")

    @property
    def name(self) -> str:
        """The named reading (``paper`` or ``practice``): the flat parameter
        ``reading``."""
        return self.reading


def delay_seconds(value: float | str, timing: Timing) -> float:
    """A delay written as a period of ``timing`` (``"Tsi"``: one current
    sample, ``"Tsw"``: one speed sample) or in seconds, in seconds."""
    return {"Tsi": timing.Tsi, "Tsw": timing.Tsw}.get(value, value)  # type: ignore[arg-type]


def preset_values(reading: str, timing: Timing) -> dict[str, Any]:
    """The seven options of the named ``reading`` (:data:`READING_PRESETS`)
    with its ``speed_delay_s`` in seconds for ``timing`` (a preset writes it
    as the period it lasts, :func:`delay_seconds`)."""
    return {name: delay_seconds(value, timing) if name == "speed_delay_s" else value
            for name, value in READING_PRESETS[reading].items()}


def speed_delay_samples(delay_s: float, timing: Timing) -> int:
    """``delay_s`` / Tsi, which must be a whole number from 0 to Tsw/Tsi (to
    :data:`WHOLE_RATIO_RTOL`); a one-line :class:`ParameterError` if not."""
    n = round(delay_s / timing.Tsi)
    if abs(delay_s - n * timing.Tsi) > WHOLE_RATIO_RTOL * timing.Tsi:
        raise ParameterError(f"parameter 'speed_delay_s' must be a whole number of current "
                             f"samples (Tsi = {timing.Tsi:g} s; got {delay_s:g} s)")
    if n > timing.current_samples_per_speed_sample:
        raise ParameterError(f"parameter 'speed_delay_s' must be at most one speed sample "
                             f"(Tsw = {timing.Tsw:g} s; got {delay_s:g} s)")
    return int(n)
