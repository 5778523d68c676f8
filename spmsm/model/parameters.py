"""Every input of the study, with the paper's values as defaults.

The names of the fields below are the public parameter names of the project:
the same names are the keys of a parameter YAML file, the ``NAME`` of
``--set NAME=VALUE`` on the command line and the variables of each notebook's
``parameters`` cell.  Units are SI unless the name says otherwise
(``n_N`` and ``n_ref`` are in r/min, ``P_N`` in W, ``f_N`` in Hz).

Seven groups, one frozen dataclass each: the motor here, the reading in
:mod:`spmsm.model.reading`, the others in
:mod:`spmsm.model.parameter_groups` (all imported from here); the rules of
each value are :mod:`spmsm.model.parameter_rules`:

* :class:`Motor` — the machine and its inverter (Table 1 of the paper);
* :class:`Timing` — the sampling periods of the discrete controller and the
  fixed step of the plant integration (Section 4);
* :class:`Scenario` — the test: speed ramp, load step, evaluation band;
* :class:`Reading` — the discrete-implementation details the paper leaves
  unstated (integrator form, delays, anti-windup, speed measurement), kept
  selectable so that the book can report how much each one moves each result;
* :class:`ManualGains` — the "manual" gain set, if given as numbers;
* :class:`Inverter` — the inverter model: the paper's average model, or a
  switching two-level inverter with SVPWM and dead time;
* :class:`Plant` — the motor model: the paper's dq model (Eq. 5-8), or a
  finite-element flux map.

Rules.  Each group checks and converts its own fields when it is built
(:func:`spmsm.base.values.coerce` for each value, then the rules between
fields of the group), and :class:`Parameters` checks the rules between
groups, so every way of making parameters — direct construction,
:func:`from_flat`, :meth:`Parameters.updated`,
:func:`spmsm.model.parameter_files.load_parameters` — meets the same rules.
A broken rule raises :class:`ParameterError` with one line naming the
parameter and the rule.

Following the motor.  ``iq_max``, ``n_ref`` and ``T_load`` default to
``None``, "follow the motor": :class:`Parameters` replaces each ``None`` by
the value derived from the motor (see :data:`FOLLOWS_MOTOR`) and records the
name in :attr:`Parameters.derived`.  A derived value is derived again after
:meth:`Parameters.updated` changes the motor; a value that was set stays.
"""

from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any, Mapping

from spmsm.model.parameter_groups import (DEAD_TIME_OF_CARRIER_MAX, Inverter, ManualGains,
                                          Plant, Scenario, Timing)
from spmsm.model.parameter_rules import (FOLLOWS_MOTOR, READING_OPTIONS, READINGS,
                                         WHOLE_RATIO_RTOL, coerce_fields, whole_ratio_named)
from spmsm.model.rated import rated_iq, rated_torque
from spmsm.model.reading import (READING_PRESETS, Reading, delay_seconds, preset_values,
                                 speed_delay_samples)
from spmsm.base.values import ParameterError, ValueRules, coerce

__all__ = ["DEAD_TIME_OF_CARRIER_MAX", "DEFAULTS", "DESCRIPTIONS", "FOLLOWS_MOTOR", "GROUPS",
           "IQ_MAX_OVER_RATED", "Inverter", "LEGACY_NAMES", "ManualGains", "Motor", "NAMES",
           "PAPER", "ParameterError", "Parameters", "Plant", "READINGS", "READING_OPTIONS",
           "READING_PRESETS", "Reading", "Scenario", "Timing", "WHOLE_RATIO_RTOL",
           "delay_seconds", "from_flat", "from_namespace", "preset_values"]

IQ_MAX_OVER_RATED = 2.0
"""Default ``iq_max`` as a multiple of the rated-torque current T_N/K_t: the
short-time overload rating (about twice rated current) common for servo
inverters of this size."""


@dataclass(frozen=True)
class Motor:
    """SPMSM and inverter (Table 1).

    Attributes
    ----------
    P_N
        Rated power, W.
    n_N
        Rated speed, r/min.
    f_N
        Rated electrical frequency, Hz.
    p
        Pole pairs (Eq. 2 gives 2 for 50 Hz and 1500 r/min).
    Rs
        Stator phase resistance, ohm.
    Ld, Lq
        The d- and q-axis inductances, H.
    psi_f
        Permanent-magnet flux linkage (peak, per phase), Wb.
    J
        Moment of inertia of motor and load, kg m^2.
    B
        Viscous friction coefficient, N m s/rad.
    Vdc
        DC-link voltage, V.  The linear-region SVPWM limit is Vdc/sqrt(3).
    iq_max
        Limit of the q-axis current reference, A.  The paper does not
        give one.  ``None`` (the default) follows the motor:
        :data:`IQ_MAX_OVER_RATED` (2) times the current of rated torque
        T_N/K_t (Eq. 1 and 11), 2 x 9.95 = 19.9 A for the paper's motor.
        Twice the rated current is the short-time overload an industrial
        servo inverter of this size is commonly rated for.  It is high enough
        never to act in the paper's scenario (the load transients peak below
        14 A), consistent with the paper never mentioning current limiting,
        and low enough to bound the current of an aggressive gain set.
        Resolved by :class:`Parameters`; a bare ``Motor()`` keeps ``None``.
    """

    P_N: float = 1500.0
    n_N: float = 1500.0
    f_N: float = 50.0
    p: int = 2
    Rs: float = 2.85
    Ld: float = 8.2e-3
    Lq: float = 8.2e-3
    psi_f: float = 0.32
    J: float = 0.0012
    B: float = 0.0008
    Vdc: float = 540.0
    iq_max: float | None = None

    def __post_init__(self) -> None:
        coerce_fields(self)


GROUPS: dict[str, type] = {"motor": Motor, "timing": Timing, "scenario": Scenario,
                           "reading": Reading, "manual": ManualGains, "inverter": Inverter,
                           "plant": Plant}
"""Each group of :class:`Parameters`: its attribute name and its class."""


@dataclass(frozen=True)
class Parameters:
    """All inputs: motor, timing, scenario, implementation reading, manual gains.

    Building one checks the rules between groups, replaces each ``None``
    of :data:`FOLLOWS_MOTOR` by the value derived from the motor, and each
    ``None`` of :data:`READING_OPTIONS` by the value of the named
    ``reading`` (:data:`READING_PRESETS`).

    Attributes
    ----------
    motor, timing, scenario, reading, manual, inverter, plant
        The groups, resolved: every
        value of ``motor``, ``timing``, ``scenario`` and ``reading`` is a plain
        float, int or str; ``manual`` values are floats or ``None`` (derived
        later, by :mod:`spmsm.control.tuning`).
    derived
        The names whose value was derived from the motor or the reading here (not an
        argument: set from which values were ``None``).  :meth:`updated`
        derives them again.  ``dataclasses.replace`` on a ``Parameters``
        passes the resolved groups, so their derived values become set
        values; use :meth:`updated` to change parameters.
    """

    motor: Motor = field(default_factory=Motor)
    timing: Timing = field(default_factory=Timing)
    scenario: Scenario = field(default_factory=Scenario)
    reading: Reading = field(default_factory=Reading)
    manual: ManualGains = field(default_factory=ManualGains)
    inverter: Inverter = field(default_factory=Inverter)
    plant: Plant = field(default_factory=Plant)
    derived: frozenset[str] = field(default=frozenset(), init=False)

    def __post_init__(self) -> None:
        for name, group in GROUPS.items():
            value = getattr(self, name)
            if not isinstance(value, group):
                raise ParameterError(f"parameter group '{name}' must be a {group.__name__} "
                                     f"(got {type(value).__name__})")
        motor, scenario = self.motor, self.scenario
        derived: set[str] = set()
        if motor.iq_max is None:
            motor = replace(motor, iq_max=IQ_MAX_OVER_RATED * rated_iq(motor))
            derived.add("iq_max")
        reading = self.reading
        preset = {name: value for name, value in preset_values(reading.name, self.timing).items()
                  if getattr(reading, name) is None}
        if preset:
            reading = replace(reading, **preset)
            derived.update(preset)
        follow: dict[str, float] = {}
        if scenario.n_ref is None:
            follow["n_ref"] = float(motor.n_N)
        if scenario.T_load is None:
            follow["T_load"] = rated_torque(motor)
        if follow:
            scenario = replace(scenario, **follow)
            derived.update(follow)
        object.__setattr__(self, "motor", motor)
        object.__setattr__(self, "scenario", scenario)
        object.__setattr__(self, "reading", reading)
        object.__setattr__(self, "derived", frozenset(derived))
        speed_delay_samples(reading.speed_delay_s, self.timing)   # the rule, checked here
        if not reading.fw_bandwidth < 0.5 / self.timing.Tsi:
            raise ParameterError(f"parameter 'fw_bandwidth' must be below the matched current "
                                 f"loop's bandwidth 0.5/Tsi = {0.5 / self.timing.Tsi:g} rad/s "
                                 f"(Eq. 13; got {reading.fw_bandwidth:g} rad/s)")
        if not scenario.t_end > 2 * self.timing.Tsw:
            raise ParameterError(f"parameter 't_end' must exceed two speed samples "
                                 f"(t_end={scenario.t_end:g} s, Tsw={self.timing.Tsw:g} s)")
        if self.inverter.switching:
            # carrier periods per current update, plant steps per carrier period
            whole_ratio_named("f_pwm", self.inverter.f_pwm * self.timing.Tsi,
                               "f_pwm x Tsi (carrier periods per current sample)")
            whole_ratio_named("f_pwm", 1.0 / (self.inverter.f_pwm * self.timing.h),
                               "1/(f_pwm x h) (plant steps per carrier period)")

    # -- flat views ------------------------------------------------------
    def flat(self) -> dict[str, Any]:
        """All parameters as one flat ``{name: value}`` dict, resolved
        (manual gains not given are ``None``)."""
        return {f.name: getattr(group, f.name)
                for group in (self.motor, self.timing, self.scenario, self.reading, self.manual,
                              self.inverter, self.plant)
                for f in fields(group)}

    def explicit(self) -> dict[str, Any]:
        """Only the parameters that were set: each name not in
        :attr:`derived` whose value differs from its default (the paper's
        value), for showing what changed from the paper.
        ``from_flat(p.explicit()) == p``."""
        return {name: value for name, value in self.flat().items()
                if name not in self.derived and value != DEFAULTS[name]}

    def updated(self, values: Mapping[str, Any]) -> "Parameters":
        """A copy with some parameters changed, checked like a file's.

        The values set before stay; the derived ones (:attr:`derived`) are
        derived again, from the updated motor.  ``None`` for a name of
        :data:`FOLLOWS_MOTOR` or a manual gain makes it derived again.
        """
        return from_flat({**self.explicit(), **values})

    # -- derived integer step counts ------------------------------------
    @property
    def steps_per_current_sample(self) -> int:
        """Tsi / h, a whole number (checked when the timing was built)."""
        return self.timing.steps_per_current_sample

    @property
    def current_samples_per_speed_sample(self) -> int:
        """Tsw / Tsi, a whole number (checked when the timing was built)."""
        return self.timing.current_samples_per_speed_sample

    @property
    def speed_delay_samples(self) -> int:
        """speed_delay_s / Tsi: the current samples from a speed sample to the
        first current sample that uses its i_q* (0 to Tsw/Tsi)."""
        return speed_delay_samples(self.reading.speed_delay_s, self.timing)

    @property
    def carriers_per_current_sample(self) -> int:
        """f_pwm x Tsi, carrier periods per current update (switching model)."""
        return int(round(self.inverter.f_pwm * self.timing.Tsi))

    @property
    def steps_per_carrier(self) -> int:
        """1/(f_pwm h), plant steps per carrier period (switching model)."""
        return int(round(1.0 / (self.inverter.f_pwm * self.timing.h)))

    @property
    def n_steps(self) -> int:
        """Plant steps in the run, round(t_end / h)."""
        return int(round(self.scenario.t_end / self.timing.h))


NAMES: tuple[str, ...] = tuple(f.name for g in GROUPS.values() for f in fields(g))
"""Every parameter name, in group order."""

DEFAULTS: dict[str, Any] = {f.name: f.default for g in GROUPS.values() for f in fields(g)
                            if f.default is not MISSING}
"""The raw default of each name (``None``: derived)."""

DESCRIPTIONS: dict[str, tuple[str, str]] = {
    "P_N": ("W", "rated power"),
    "n_N": ("r/min", "rated speed"),
    "f_N": ("Hz", "rated electrical frequency"),
    "p": ("", "pole pairs"),
    "Rs": ("ohm", "stator phase resistance"),
    "Ld": ("H", "d-axis inductance"),
    "Lq": ("H", "q-axis inductance"),
    "psi_f": ("Wb", "permanent-magnet flux linkage"),
    "J": ("kg m^2", "moment of inertia"),
    "B": ("N m s/rad", "viscous friction"),
    "Vdc": ("V", "DC-link voltage"),
    "iq_max": ("A", "q-axis current limit (None: 2 x rated current)"),
    "Tsi": ("s", "current-loop sampling period"),
    "Tsw": ("s", "speed-loop sampling period"),
    "h": ("s", "plant integration step"),
    "n_ref": ("r/min", "speed reference (None: n_N)"),
    "t_ramp": ("s", "end of the reference ramp"),
    "T_load": ("N m", "load step (None: rated torque, Eq. 1)"),
    "t_load_on": ("s", "load applied at"),
    "t_load_off": ("s", "load removed at"),
    "t_end": ("s", "end of the run"),
    "band": ("", "speed band half-width, fraction of n_ref"),
    "reading": ("", "paper, firmware or practice (delays, encoder): sets the 7 below"),
    "current_integrator": ("", "current PI: forward, backward, trapezoidal"),
    "speed_integrator": ("", "speed PI: forward, backward, trapezoidal"),
    "current_delay": ("samples", "computation delay, current loop (0 or 1)"),
    "speed_delay_s": ("s", "delay of the speed loop's i_q*: 0 to Tsw, whole Tsi"),
    "anti_windup": ("", "clamp, backcalc or none"),
    "speed_measurement": ("", "sample, average over Tsw, or encoder"),
    "voltage_limit": ("", "vector, or d_priority"),
    "encoder_counts": ("counts/rev", "encoder resolution (2500 lines x 4)"),
    "speed_observer": ("", "none, or load: a load-torque observer's feedforward"),
    "observer_bandwidth": ("rad/s", "the observer's error poles at exp(-bandwidth Tsw)"),
    "field_weakening": ("", "i_d*: none (i_d = 0), feedforward or voltage_loop"),
    "fw_margin": ("", "field weakening aims |u| at fw_margin x Vdc/sqrt(3)"),
    "fw_bandwidth": ("rad/s", "voltage loop's crossover at the maximum speed"),
    "manual_Kpi": ("V/A", "manual scheme (None: paper's ratio x matched)"),
    "manual_Kii": ("V/(A s)", "manual scheme (None: paper's ratio x matched)"),
    "manual_Kpw": ("A s/rad", "manual scheme (None: paper's ratio x matched)"),
    "manual_Kiw": ("A/rad", "manual scheme (None: paper's ratio x matched)"),
    "inverter": ("", "average (the paper's) or switching (SVPWM)"),
    "f_pwm": ("Hz", "carrier frequency (switching)"),
    "t_dead": ("s", "dead time of each leg (switching)"),
    "dead_time_comp": ("", "dead-time compensation: none or sign"),
    "plant": ("", "motor model: dq (Eq. 5-8, the paper's) or fe (a flux map)"),
    "fe_maps": ("", "plant=fe: folder of flux_map.csv (None: the FE model's, cached)"),
    "T_winding_C": ("deg C", "winding temperature of the plant (Rs at 20 deg C)"),
    "T_magnet_C": ("deg C", "magnet temperature of the plant (psi_f at 20 deg C)"),
    "alpha_Br": ("1/K", "magnets' reversible Br coefficient (SmCo5: -0.0004)"),
    "tuning_inductance": ("", "tune with: control (Ld, Lq above) or fe (plant=fe only)"),
}
"""Unit and one-line meaning of every parameter name (for the notebooks'
parameter cells and the book's parameter tables)."""


LEGACY_NAMES: dict[str, str] = {
    "speed_delay": "speed_delay_s",
}
"""Former parameter names still read, and the name that replaced each:
``speed_delay`` (0 or 1 speed samples) is ``speed_delay_s`` = 0 or Tsw."""


def _translate_legacy(values: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` with each former name of :data:`LEGACY_NAMES` replaced by
    its successor (a one-line :class:`ParameterError` if both are given)."""
    out = dict(values)
    if "speed_delay" in out:
        legacy = out.pop("speed_delay")
        if out.get("speed_delay_s") is not None:
            raise ParameterError("parameters 'speed_delay' (its former name, in speed samples) "
                                 "and 'speed_delay_s' exclude each other")
        samples = coerce("speed_delay", legacy, _LEGACY_RULES)
        if samples is not None:
            out["speed_delay_s"] = samples * Timing(
                **{k: out[k] for k in ("Tsi", "Tsw", "h") if k in out}).Tsw
    return out


_LEGACY_RULES = ValueRules(choices={"speed_delay": (0, 1)}, optional=frozenset({"speed_delay"}))


# -- building ----------------------------------------------------------------
def from_flat(values: Mapping[str, Any]) -> Parameters:
    """Build :class:`Parameters` from a flat ``{name: value}`` mapping; names
    not given keep their defaults (the paper's, or derived from the motor).
    A former name (:data:`LEGACY_NAMES`) is read as its successor."""
    unknown = [k for k in values if k not in NAMES and k not in LEGACY_NAMES]
    if unknown:
        raise ParameterError(f"unknown parameter '{unknown[0]}' "
                             f"(known: {', '.join(NAMES)})")
    values = _translate_legacy(values)
    groups = {}
    for attr, group in GROUPS.items():
        names = {f.name for f in fields(group)}
        groups[attr] = group(**{k: v for k, v in values.items() if k in names})
    return Parameters(**groups)


PAPER = Parameters()
"""The paper's parameters (Table 1, Sections 3.2 and 4)."""


def from_namespace(namespace: Mapping[str, Any]) -> Parameters:
    """Parameters from those variables of ``namespace`` that are parameter
    names (a notebook's ``globals()`` after its ``parameters`` cell)."""
    return from_flat({k: namespace[k] for k in NAMES if k in namespace})
