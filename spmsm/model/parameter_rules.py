"""The rules every parameter value meets, and the checks the groups share.

Which words a choice takes (:data:`CHOICES`), which numbers must be
positive, non-negative or whole, and which may be ``None`` (derived later)
form :data:`RULES`; :func:`coerce_fields` applies them to each field of a
group when it is built (:func:`spmsm.base.values.coerce`).  The checks
between fields (:func:`whole_ratio`, :func:`in_range`) raise a
:class:`~spmsm.base.values.ParameterError` of one line that names the
parameter and the rule.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

from spmsm.base.options import (AntiWindup, DeadTimeCompensation, FieldWeakening, Integrator,
                                 InverterModel, PlantModel, SpeedMeasurement, SpeedObserver,
                                 VoltageLimit, words)
from spmsm.base.values import ParameterError, ValueRules, coerce

WHOLE_RATIO_RTOL = 1e-9
"""Relative tolerance within which Tsi/h and Tsw/Tsi must be whole numbers."""

PI_INTEGRATORS = words(Integrator)
ANTI_WINDUP = words(AntiWindup)
SPEED_MEASUREMENTS = words(SpeedMeasurement)
VOLTAGE_LIMITS = words(VoltageLimit)
SPEED_OBSERVERS = words(SpeedObserver)
FIELD_WEAKENING = words(FieldWeakening)
INVERTER_MODELS = words(InverterModel)
DEAD_TIME_COMPENSATIONS = words(DeadTimeCompensation)
PLANT_MODELS = words(PlantModel)
READINGS = ("paper", "firmware", "practice")
"""The named readings (:data:`spmsm.model.reading.READING_PRESETS`)."""
READING_OPTIONS = ("current_integrator", "speed_integrator", "current_delay", "speed_delay_s",
                   "anti_windup", "speed_measurement", "voltage_limit")
"""The seven options a ``reading`` sets at once."""
TUNING_INDUCTANCES = ("control", "fe")
"""The values of ``tuning_inductance`` (:class:`spmsm.model.parameter_groups.Plant`)."""
FOLLOWS_MOTOR: dict[str, str] = {
    "iq_max": "2 x rated-torque current T_N/K_t (Eq. 1, 11)",
    "n_ref": "rated speed n_N",
    "T_load": "rated torque T_N (Eq. 1)",
}
"""Names whose ``None`` is replaced by a value derived from the motor."""
MANUAL_GAINS = ("manual_Kpi", "manual_Kii", "manual_Kpw", "manual_Kiw")
"""The manual scheme's gains, each ``None`` when derived (Table 4)."""

CHOICES: dict[str, tuple] = {
    "current_integrator": PI_INTEGRATORS,
    "speed_integrator": PI_INTEGRATORS,
    "anti_windup": ANTI_WINDUP,
    "speed_measurement": SPEED_MEASUREMENTS,
    "voltage_limit": VOLTAGE_LIMITS,
    "speed_observer": SPEED_OBSERVERS,
    "field_weakening": FIELD_WEAKENING,
    "inverter": INVERTER_MODELS,
    "reading": READINGS,
    "dead_time_comp": DEAD_TIME_COMPENSATIONS,
    "plant": PLANT_MODELS,
    "tuning_inductance": TUNING_INDUCTANCES,
    "current_delay": (0, 1),
}
"""The words (or values) each choice takes."""
POSITIVE = frozenset({"P_N", "n_N", "f_N", "p", "Rs", "Ld", "Lq", "psi_f", "J", "Vdc",
                      "iq_max", "Tsi", "Tsw", "h", "n_ref", "t_ramp", "t_end", "band",
                      "f_pwm", "encoder_counts", "observer_bandwidth", "fw_margin",
                      "fw_bandwidth"})
NON_NEGATIVE = frozenset({"B", "T_load", "t_load_on", "t_load_off", "t_dead", "speed_delay_s",
                          *MANUAL_GAINS})
INTEGERS = frozenset({"p", "encoder_counts"})
OPTIONAL = frozenset(FOLLOWS_MOTOR) | frozenset(MANUAL_GAINS) | frozenset(READING_OPTIONS) \
    | {"fe_maps"}

RULES = ValueRules(choices=CHOICES, positive=POSITIVE, non_negative=NON_NEGATIVE,
                   integers=INTEGERS, optional=OPTIONAL, strings=frozenset({"fe_maps"}))
"""The rules of every name (:func:`spmsm.base.values.coerce` applies them)."""


def coerce_fields(group: Any) -> None:
    """Replace each field of a (frozen) group by its checked, converted value."""
    for f in fields(group):
        object.__setattr__(group, f.name, coerce(f.name, getattr(group, f.name), RULES))


def in_range(name: str, value: float, bounds: tuple[float, float], unit: str,
             what: str) -> None:
    """A one-line :class:`ParameterError` when ``value`` is outside ``bounds``."""
    lo, hi = bounds
    if not lo <= value <= hi:
        raise ParameterError(f"parameter '{name}' must be within {lo:g} to {hi:g} {unit}, "
                             f"{what} (got {value:g})")


def whole_ratio(name_a: str, a: float, name_b: str, b: float) -> int:
    """a / b, which must be a whole number >= 1 to :data:`WHOLE_RATIO_RTOL`
    relative; never rounds a value that is not."""
    n = round(a / b)
    if n < 1 or abs(a - n * b) > WHOLE_RATIO_RTOL * a:
        raise ParameterError(f"parameter '{name_a}' must be a whole multiple of {name_b} "
                             f"({name_a}/{name_b} = {a / b:.6g} with {name_a}={a:g} s, "
                             f"{name_b}={b:g} s)")
    return int(n)


def whole_ratio_named(name: str, ratio: float, rule: str) -> int:
    """A derived ratio that must be a whole number >= 1 (to
    :data:`WHOLE_RATIO_RTOL`); the message names the parameter and the rule."""
    n = round(ratio)
    if n < 1 or abs(ratio - n) > WHOLE_RATIO_RTOL * ratio:
        raise ParameterError(f"parameter '{name}' must make {rule} a whole number "
                             f"(got {ratio:.6g})")
    return int(n)
