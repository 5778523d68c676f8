"""Every input of the study, with the paper's values as defaults.

The names of the fields below are the public parameter names of the project:
the same names are the keys of a parameter YAML file, the ``NAME`` of
``--set NAME=VALUE`` on the command line and the variables of each notebook's
``parameters`` cell.  Units are SI unless the name says otherwise
(``n_N`` and ``n_ref`` are in r/min, ``P_N`` in W, ``f_N`` in Hz).

Three groups, one dataclass each:

* :class:`Motor` — the machine and its inverter (Table 1 of the paper);
* :class:`Timing` — the sampling periods of the discrete controller and the
  fixed step of the plant integration (Section 4);
* :class:`Scenario` — the test: speed ramp, load step, evaluation band;

plus :class:`Reading`, the discrete-implementation details the paper leaves
unstated (integrator form, delays, anti-windup, speed measurement), kept
selectable so that the book can report how much each one moves each result.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

import yaml


class ParameterError(ValueError):
    """A parameter value or file that breaks one of the rules below.

    The message is one line naming the parameter and the rule.
    """


@dataclass(frozen=True)
class Motor:
    """SPMSM and inverter (Table 1).

    Attributes
    ----------
    P_N : rated power, W.
    n_N : rated speed, r/min.
    f_N : rated electrical frequency, Hz.
    p : pole pairs (Eq. 2 gives 2 for 50 Hz and 1500 r/min).
    Rs : stator phase resistance, ohm.
    Ld, Lq : d- and q-axis inductance, H.
    psi_f : permanent-magnet flux linkage (peak, per phase), Wb.
    J : moment of inertia of motor and load, kg m^2.
    B : viscous friction coefficient, N m s/rad.
    Vdc : DC-link voltage, V.  The linear-region SVPWM limit is Vdc/sqrt(3).
    iq_max : limit of the q-axis current reference, A.  The paper does not
        give one.  We take 20 A: about twice the current of rated torque
        (9.95 A, Eq. 11), the short-time overload an industrial servo inverter
        of this size is commonly rated for.  It is high enough never to act in
        the paper's scenario (the load transients peak below 14 A), which is
        consistent with the paper never mentioning current limiting, and low
        enough to bound the current of an aggressive gain set.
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
    iq_max: float = 20.0


@dataclass(frozen=True)
class Timing:
    """Sampling periods and integration step, s (Section 4).

    Attributes
    ----------
    Tsi : current-loop sampling period (100 us).
    Tsw : speed-loop sampling period (1 ms); a whole multiple of Tsi.
    h : fixed plant integration step (20 us); Tsi is a whole multiple of h.
    """

    Tsi: float = 100e-6
    Tsw: float = 1e-3
    h: float = 20e-6


@dataclass(frozen=True)
class Scenario:
    """The test of Section 4.

    Attributes
    ----------
    n_ref : final speed reference, r/min.
    t_ramp : time at which the linear reference ramp from 0 reaches n_ref, s.
    T_load : load torque step, N m (the rated torque of Eq. 1).
    t_load_on, t_load_off : load applied at / removed at, s.
    t_end : end of the simulation, s.
    band : half-width of the speed band for start and recovery times, as a
        fraction of n_ref (0.02 is the paper's +-2 %).
    """

    n_ref: float = 1500.0
    t_ramp: float = 0.12
    T_load: float = 9.55
    t_load_on: float = 0.2
    t_load_off: float = 0.4
    t_end: float = 0.6
    band: float = 0.02


PI_INTEGRATORS = ("forward", "backward", "trapezoidal")
ANTI_WINDUP = ("clamp", "backcalc", "none")
SPEED_MEASUREMENTS = ("sample", "average")
VOLTAGE_LIMITS = ("vector", "d_priority")


@dataclass(frozen=True)
class Reading:
    """How the discrete controller is implemented (the paper does not say).

    The defaults are the reading that reproduces the paper's Tables 5 and 6
    best among those tried (see ``spmsm.studies.tables.readings``); the others stay
    selectable.

    Attributes
    ----------
    current_integrator, speed_integrator : integrator of the current and the
        speed PI: ``forward`` Euler (the default of Simulink's discrete PID
        block), ``backward`` Euler or ``trapezoidal``.
    current_delay : samples of computation delay of the current loop (0 or 1):
        with 1, the voltage computed at one sampling instant is applied at the
        next, as in a real digital drive.
    speed_delay : the same for the speed loop's current reference (0 or 1).
    anti_windup : ``clamp`` (conditional integration), ``backcalc`` (the
        integrator tracks the realised, limited output) or ``none``.
    speed_measurement : ``sample`` (the instantaneous speed at each speed-loop
        instant) or ``average`` (mean speed over the last Tsw, as from an
        encoder's position difference).
    voltage_limit : how |u| <= Vdc/sqrt(3) is enforced: ``vector`` (shrink
        the voltage vector, keeping its angle) or ``d_priority`` (limit u_d
        first, give u_q what is left).
    """

    current_integrator: str = "forward"
    speed_integrator: str = "backward"
    current_delay: int = 0
    speed_delay: int = 0
    anti_windup: str = "clamp"
    speed_measurement: str = "sample"
    voltage_limit: str = "vector"


_CHOICES: dict[str, tuple] = {
    "current_integrator": PI_INTEGRATORS,
    "speed_integrator": PI_INTEGRATORS,
    "anti_windup": ANTI_WINDUP,
    "speed_measurement": SPEED_MEASUREMENTS,
    "voltage_limit": VOLTAGE_LIMITS,
    "current_delay": (0, 1),
    "speed_delay": (0, 1),
}

_POSITIVE = ("P_N", "n_N", "f_N", "p", "Rs", "Ld", "Lq", "psi_f", "J", "Vdc",
             "iq_max", "Tsi", "Tsw", "h", "t_ramp", "t_end", "band")
_NON_NEGATIVE = ("B", "T_load", "t_load_on", "t_load_off")
_INTEGERS = ("p",)
_GROUPS = (Motor, Timing, Scenario, Reading)


@dataclass(frozen=True)
class Parameters:
    """All inputs: motor, timing, scenario and implementation reading."""

    motor: Motor = field(default_factory=Motor)
    timing: Timing = field(default_factory=Timing)
    scenario: Scenario = field(default_factory=Scenario)
    reading: Reading = field(default_factory=Reading)

    # -- flat view -------------------------------------------------------
    def flat(self) -> dict[str, Any]:
        """All parameters as one flat ``{name: value}`` dict."""
        out: dict[str, Any] = {}
        for group in (self.motor, self.timing, self.scenario, self.reading):
            out.update(asdict(group))
        return out

    def updated(self, values: Mapping[str, Any]) -> "Parameters":
        """A copy with some parameters changed, checked like a file's."""
        flat = self.flat()
        for name, value in values.items():
            if name not in flat:
                raise ParameterError(f"unknown parameter '{name}' "
                                     f"(known: {', '.join(flat)})")
            flat[name] = _coerce(name, value)
        return from_flat(flat)

    # -- derived integer step counts ------------------------------------
    @property
    def steps_per_current_sample(self) -> int:
        """Tsi / h, a whole number (checked)."""
        return _ratio(self.timing.Tsi, self.timing.h)

    @property
    def current_samples_per_speed_sample(self) -> int:
        """Tsw / Tsi, a whole number (checked)."""
        return _ratio(self.timing.Tsw, self.timing.Tsi)

    @property
    def n_steps(self) -> int:
        """Plant steps in the run, round(t_end / h)."""
        return int(round(self.scenario.t_end / self.timing.h))


NAMES: tuple[str, ...] = tuple(f.name for g in _GROUPS for f in fields(g))


def _ratio(a: float, b: float) -> int:
    return int(round(a / b))


def _coerce(name: str, value: Any) -> Any:
    """Turn a raw value (from YAML, the command line or Python) into the
    parameter's type, or raise a one-line :class:`ParameterError`."""
    if name in _CHOICES and isinstance(_CHOICES[name][0], str):
        if not isinstance(value, str) or value not in _CHOICES[name]:
            raise ParameterError(f"parameter '{name}' must be one of "
                                 f"{', '.join(_CHOICES[name])} (got {value!r})")
        return value
    if isinstance(value, bool):
        raise ParameterError(f"parameter '{name}' must be a number (got {value!r})")
    if isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            raise ParameterError(f"parameter '{name}' must be a number "
                                 f"(got {value!r})") from None
    if not isinstance(value, (int, float)):
        raise ParameterError(f"parameter '{name}' must be a number (got {value!r})")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"parameter '{name}' must be finite (got {value})")
    if name in _INTEGERS or name in _CHOICES:
        if value != int(value):
            raise ParameterError(f"parameter '{name}' must be a whole number "
                                 f"(got {value})")
        value = int(value)
    return value


def validate(params: Parameters) -> Parameters:
    """Check every rule; return ``params`` or raise :class:`ParameterError`."""
    flat = params.flat()
    for name in _POSITIVE:
        if not flat[name] > 0:
            raise ParameterError(f"parameter '{name}' must be positive (got {flat[name]})")
    for name in _NON_NEGATIVE:
        if not flat[name] >= 0:
            raise ParameterError(f"parameter '{name}' must not be negative "
                                 f"(got {flat[name]})")
    for name, allowed in _CHOICES.items():
        if flat[name] not in allowed:
            raise ParameterError(f"parameter '{name}' must be one of "
                                 f"{', '.join(map(str, allowed))} (got {flat[name]!r})")
    t = params.timing
    if not _is_multiple(t.Tsi, t.h):
        raise ParameterError(f"parameter 'Tsi' must be a whole multiple of h "
                             f"(Tsi={t.Tsi:g} s, h={t.h:g} s)")
    if not _is_multiple(t.Tsw, t.Tsi):
        raise ParameterError(f"parameter 'Tsw' must be a whole multiple of Tsi "
                             f"(Tsw={t.Tsw:g} s, Tsi={t.Tsi:g} s)")
    s = params.scenario
    if not s.t_end > 2 * t.Tsw:
        raise ParameterError(f"parameter 't_end' must exceed two speed samples "
                             f"(t_end={s.t_end:g} s, Tsw={t.Tsw:g} s)")
    if not s.band < 1:
        raise ParameterError(f"parameter 'band' must be below 1 (got {s.band:g})")
    if not s.t_ramp < s.t_load_on:
        raise ParameterError(f"parameter 't_ramp' must end before t_load_on "
                             f"(t_ramp={s.t_ramp:g} s, t_load_on={s.t_load_on:g} s)")
    if not s.t_load_on < s.t_load_off:
        raise ParameterError(f"parameter 't_load_off' must come after t_load_on "
                             f"(t_load_on={s.t_load_on:g} s, t_load_off={s.t_load_off:g} s)")
    if not s.t_load_off < s.t_end:
        raise ParameterError(f"parameter 't_load_off' must lie inside the simulation "
                             f"(t_load_off={s.t_load_off:g} s, t_end={s.t_end:g} s)")
    return params


def _is_multiple(a: float, b: float) -> bool:
    n = round(a / b)
    return n >= 1 and abs(a - n * b) <= 1e-9 * a


def from_flat(values: Mapping[str, Any]) -> Parameters:
    """Build and validate :class:`Parameters` from a flat mapping; names not
    given keep the paper's defaults."""
    unknown = [k for k in values if k not in NAMES]
    if unknown:
        raise ParameterError(f"unknown parameter '{unknown[0]}' "
                             f"(known: {', '.join(NAMES)})")
    coerced = {k: _coerce(k, v) for k, v in values.items()}
    groups = []
    for group in _GROUPS:
        names = {f.name for f in fields(group)}
        groups.append(group(**{k: v for k, v in coerced.items() if k in names}))
    return validate(Parameters(*groups))


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a parameter file: a flat YAML mapping ``name: value`` (safe loader)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"parameter file '{path}': {exc.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else "invalid YAML"
        raise ParameterError(f"parameter file '{path}' is not valid YAML: {first}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParameterError(f"parameter file '{path}' must be a mapping of "
                             f"parameter names to values")
    return {str(k): v for k, v in data.items()}


def load(path: str | Path | None = None,
         overrides: Mapping[str, Any] | None = None) -> Parameters:
    """Paper defaults, then the file at ``path`` (if any), then ``overrides``."""
    values: dict[str, Any] = {}
    if path is not None:
        values.update(load_yaml(path))
    if overrides:
        values.update(overrides)
    return from_flat(values)


def parse_assignment(text: str) -> tuple[str, str]:
    """Split a command-line ``NAME=VALUE`` into its two halves."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise ParameterError(f"'{text}' is not of the form NAME=VALUE")
    return name, value.strip()


PAPER = Parameters()
"""The paper's parameters (Table 1, Sections 3.2 and 4)."""


def from_namespace(namespace: Mapping[str, Any]) -> Parameters:
    """Parameters from those variables of ``namespace`` that are parameter
    names (a notebook's ``globals()`` after its ``parameters`` cell)."""
    return from_flat({k: namespace[k] for k in NAMES if k in namespace})
