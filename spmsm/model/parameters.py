"""Every input of the study, with the paper's values as defaults.

The names of the fields below are the public parameter names of the project:
the same names are the keys of a parameter YAML file, the ``NAME`` of
``--set NAME=VALUE`` on the command line and the variables of each notebook's
``parameters`` cell.  Units are SI unless the name says otherwise
(``n_N`` and ``n_ref`` are in r/min, ``P_N`` in W, ``f_N`` in Hz).

Seven groups, one frozen dataclass each:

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
(:func:`spmsm.model.values.coerce` for each value, then the rules between
fields of the group),
and :class:`Parameters` checks the rules between groups, so every way of
making parameters — direct construction, :func:`from_flat`,
:meth:`Parameters.updated`, :func:`spmsm.model.parameter_files.load_parameters` — meets the same rules.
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

from spmsm.model.options import (AntiWindup, DeadTimeCompensation, FieldWeakening, Integrator,
                                 InverterModel, PlantModel, SpeedMeasurement, SpeedObserver,
                                 VoltageLimit, words)
from spmsm.model.rated import rated_iq, rated_torque
from spmsm.model.temperature import (ALPHA_BR_RANGE, ALPHA_BR_SMCO5, T_RANGE_C, T_REF_C,
                                     remanence_factor, resistance_factor)
from spmsm.model.values import ParameterError, ValueRules, coerce


IQ_MAX_OVER_RATED = 2.0
"""Default ``iq_max`` as a multiple of the rated-torque current T_N/K_t: the
short-time overload rating (about twice rated current) common for servo
inverters of this size."""

WHOLE_RATIO_RTOL = 1e-9
"""Relative tolerance within which Tsi/h and Tsw/Tsi must be whole numbers."""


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
        _coerce_fields(self)


@dataclass(frozen=True)
class Timing:
    """Sampling periods and integration step, s (Section 4).

    Attributes
    ----------
    Tsi
        Current-loop sampling period (100 us); a whole multiple of h.
    Tsw
        Speed-loop sampling period (1 ms); a whole multiple of Tsi.
    h
        Fixed plant integration step (20 us).

    "Whole multiple" is to :data:`WHOLE_RATIO_RTOL` relative: nothing rounds
    a period to make it fit (h = 30 us with Tsi = 100 us is an error).
    """

    Tsi: float = 100e-6
    Tsw: float = 1e-3
    h: float = 20e-6

    def __post_init__(self) -> None:
        _coerce_fields(self)
        _whole_ratio("Tsi", self.Tsi, "h", self.h)
        _whole_ratio("Tsw", self.Tsw, "Tsi", self.Tsi)

    @property
    def steps_per_current_sample(self) -> int:
        """Tsi / h, a whole number."""
        return _whole_ratio("Tsi", self.Tsi, "h", self.h)

    @property
    def current_samples_per_speed_sample(self) -> int:
        """Tsw / Tsi, a whole number."""
        return _whole_ratio("Tsw", self.Tsw, "Tsi", self.Tsi)


@dataclass(frozen=True)
class Scenario:
    """The test of Section 4.

    Attributes
    ----------
    n_ref
        Final speed reference, r/min, > 0.  ``None`` (the default)
        follows the motor: its rated speed ``n_N`` (1500 r/min).
    t_ramp
        Time at which the linear reference ramp from 0 reaches n_ref, s.
    T_load
        Load torque step, N m.  ``None`` (the default) follows the
        motor: its rated torque by Eq. 1, 9550 P_N[kW]/n_N (9.55 N m, the
        paper's load step).
    t_load_on, t_load_off
        Load applied at / removed at, s.
    t_end
        End of the simulation, s.
    band
        Half-width of the speed band for start and recovery times, as a
        fraction of n_ref (0.02 is the paper's +-2 %).

    ``n_ref`` and ``T_load`` are resolved by :class:`Parameters`.
    """

    n_ref: float | None = None
    t_ramp: float = 0.12
    T_load: float | None = None
    t_load_on: float = 0.2
    t_load_off: float = 0.4
    t_end: float = 0.6
    band: float = 0.02

    def __post_init__(self) -> None:
        _coerce_fields(self)
        if not self.band < 1:
            raise ParameterError(f"parameter 'band' must be below 1 (got {self.band:g})")
        if not self.t_ramp < self.t_load_on:
            raise ParameterError(f"parameter 't_ramp' must end before t_load_on "
                                 f"(t_ramp={self.t_ramp:g} s, t_load_on={self.t_load_on:g} s)")
        if not self.t_load_on < self.t_load_off:
            raise ParameterError(f"parameter 't_load_off' must come after t_load_on "
                                 f"(t_load_on={self.t_load_on:g} s, "
                                 f"t_load_off={self.t_load_off:g} s)")
        if not self.t_load_off < self.t_end:
            raise ParameterError(f"parameter 't_load_off' must lie inside the simulation "
                                 f"(t_load_off={self.t_load_off:g} s, t_end={self.t_end:g} s)")


PI_INTEGRATORS = words(Integrator)
ANTI_WINDUP = words(AntiWindup)
SPEED_MEASUREMENTS = words(SpeedMeasurement)
VOLTAGE_LIMITS = words(VoltageLimit)
SPEED_OBSERVERS = words(SpeedObserver)
FIELD_WEAKENING = words(FieldWeakening)
READINGS = ("paper", "firmware", "practice")
READING_OPTIONS = ("current_integrator", "speed_integrator", "current_delay", "speed_delay_s",
                   "anti_windup", "speed_measurement", "voltage_limit")
"""The seven options a ``reading`` sets at once."""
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
        _coerce_fields(self)
        if not self.fw_margin <= 1.0:
            raise ParameterError(f"parameter 'fw_margin' must be within (0, 1], the fraction of "
                                 f"the voltage limit field weakening aims at "
                                 f"(got {self.fw_margin:g})")

    @property
    def name(self) -> str:
        """The named reading (``paper`` or ``practice``): the flat parameter
        ``reading``."""
        return self.reading


@dataclass(frozen=True)
class ManualGains:
    """The "manual" gain set (Table 4), when given as numbers.

    Each ``None`` (the default) means "derived": :mod:`spmsm.control.tuning`
    takes the paper's manual-to-matched ratio times this motor's matched
    gain.  A number is used as it is; each must be finite and >= 0.

    Attributes
    ----------
    manual_Kpi
        Current-loop proportional gain, V/A.
    manual_Kii
        Current-loop integral gain, V/(A s).
    manual_Kpw
        Speed-loop proportional gain, A s/rad.
    manual_Kiw
        Speed-loop integral gain, A/rad.
    """

    manual_Kpi: float | None = None
    manual_Kii: float | None = None
    manual_Kpw: float | None = None
    manual_Kiw: float | None = None

    def __post_init__(self) -> None:
        _coerce_fields(self)


INVERTER_MODELS = words(InverterModel)
DEAD_TIME_COMPENSATIONS = words(DeadTimeCompensation)
DEAD_TIME_OF_CARRIER_MAX = 0.1
"""The largest dead time allowed, as a fraction of the carrier period: above
it the dead time is no longer a small distortion of the pulse pattern."""


@dataclass(frozen=True)
class Inverter:
    """The inverter between the current controller and the motor.

    The paper simulates an average-value inverter: the commanded dq voltage,
    limited to Vdc/sqrt(3), reaches the motor unchanged.  The switching model
    is a two-level, three-phase inverter on a stiff DC link with centre-aligned
    SVPWM (:mod:`spmsm.sim.inverter`).

    Attributes
    ----------
    inverter
        ``average`` (the paper's, the default) or ``switching``.
    f_pwm
        Carrier frequency, Hz.  The default 10 kHz gives one current-loop
        update per carrier period at the paper's Tsi = 100 us, the usual
        single-update arrangement of a drive (the paper gives no PWM
        frequency).  With ``switching``, f_pwm x Tsi must be a whole number
        (carrier periods per current update) and the carrier period a whole
        multiple of h.
    t_dead
        Dead time of each inverter leg, s (2 us, typical of IGBT modules of
        this power).  At most :data:`DEAD_TIME_OF_CARRIER_MAX` of the
        carrier period.
    dead_time_comp
        ``none``, or ``sign``: each duty is corrected by
        sign(i) t_dead f_pwm with the current sampled at the period start.
    """

    inverter: str = "average"
    f_pwm: float = 10e3
    t_dead: float = 2e-6
    dead_time_comp: str = "none"

    def __post_init__(self) -> None:
        _coerce_fields(self)
        if not self.t_dead <= DEAD_TIME_OF_CARRIER_MAX / self.f_pwm:
            raise ParameterError(
                f"parameter 't_dead' must be at most {DEAD_TIME_OF_CARRIER_MAX:g} of the "
                f"carrier period (t_dead={self.t_dead:g} s, 1/f_pwm={1 / self.f_pwm:g} s)")

    @property
    def model(self) -> str:
        """``average`` or ``switching``: the flat parameter ``inverter``."""
        return self.inverter

    @property
    def switching(self) -> bool:
        """The switching model is selected."""
        return self.inverter == "switching"


PLANT_MODELS = words(PlantModel)
TUNING_INDUCTANCES = ("control", "fe")
"""The values of ``tuning_inductance`` (:class:`Plant`)."""


@dataclass(frozen=True)
class Plant:
    """The motor model the simulation integrates.

    Attributes
    ----------
    plant
        ``dq`` (the default): the paper's constant-parameter model, Eq. 5-8,
        with the motor values above.  ``fe``: the flux linkages and torque
        of a finite-element flux map, psi_d, psi_q, T(i_d, i_q, theta_e)
        (:mod:`spmsm.model.flux_map`); its states are psi_d, psi_q, so
        saturation, cross-saturation, cogging and the EMF harmonics act in
        the loop.  Rs, J, B (and the controller's nominal Ld, Lq, psi_f)
        still come from the motor values.
    fe_maps
        With ``plant=fe``: the folder holding ``flux_map.csv`` (as
        ``python -m spmsm fe-maps --out DIR`` writes it).  ``None`` (the
        default) with ``plant=fe``: the maps of the finite-element model
        for this motor, computed once per set of FE inputs and kept in the
        results cache (:func:`spmsm.studies.plant_maps.with_fe_maps`, which
        the command line, the public :func:`spmsm.simulate` and the book
        call); the simulation layer itself needs the folder or a map.
        Ignored with ``plant=dq``.
    T_winding_C
        Winding temperature of the plant, deg C: 20 (the default) leaves
        Rs as Table 1 gives it; else Rs (1 + 0.00393 (T - 20))
        (:mod:`spmsm.model.temperature`).  On both plants.
    T_magnet_C
        Magnet temperature of the plant, deg C: 20 (the default) leaves the
        magnets as given; else their remanence is (1 + alpha_Br (T - 20))
        times its 20 deg C value: psi_f scaled so on the dq plant; with
        ``plant=fe`` the maps solved again at that remanence (a given
        ``fe_maps`` folder must record that magnet temperature).
    alpha_Br
        Reversible temperature coefficient of the magnets' remanence, 1/K:
        -0.0004, sintered SmCo5 (the FE model's XG196/96 grade;
        :mod:`spmsm.model.temperature` gives the source).  Sintered NdFeB:
        about -0.001.
    tuning_inductance
        The inductance the controller is tuned with (Eq. 13's L_s, the
        decoupling's Ld and Lq): ``control`` (the default) the motor's Ld and
        Lq above (Table 1's 8.2 mH); ``fe``, with ``plant=fe`` only, the
        flux map's position-mean *incremental* inductances at the rated
        point (i_d = 0, i_q of Eq. 1 and 11), the slope the current loop
        acts on.  Resolved above the simulation layer, where the map is
        known (:func:`spmsm.studies.plant_maps.with_fe_maps`, which the
        command line, the public :func:`spmsm.simulate` and the book call):
        the result has Ld and Lq set to the FE's values and
        ``tuning_inductance`` ``control``, so it states the inductances the
        run used; the simulation and tuning layers refuse an unresolved
        ``fe`` (a one-line error) rather than tune with Table 1 silently.

    The controller always keeps the motor's 20 deg C values (Table 1):
    the drive is tuned from the data sheet, the motor heats up.
    """

    plant: str = "dq"
    fe_maps: str | None = None
    T_winding_C: float = T_REF_C
    T_magnet_C: float = T_REF_C
    alpha_Br: float = ALPHA_BR_SMCO5
    tuning_inductance: str = "control"

    def __post_init__(self) -> None:
        _coerce_fields(self)
        if self.tuning_inductance == "fe" and self.plant != "fe":
            raise ParameterError("parameter 'tuning_inductance' may be fe only with plant=fe "
                                 "(the FE's inductance is that of the flux-map plant; on the dq "
                                 "plant set Ld and Lq themselves)")
        for name in ("T_winding_C", "T_magnet_C"):
            _in_range(name, getattr(self, name), T_RANGE_C, "deg C",
                      "where the linear temperature laws are used")
        _in_range("alpha_Br", self.alpha_Br, ALPHA_BR_RANGE, "1/K",
                  "a magnet's reversible remanence coefficient")

    @property
    def Rs_factor(self) -> float:
        """The plant's Rs over Table 1's (copper at ``T_winding_C``)."""
        return resistance_factor(self.T_winding_C)

    @property
    def Br_factor(self) -> float:
        """The magnets' remanence over its 20 deg C value (at ``T_magnet_C``)."""
        return remanence_factor(self.T_magnet_C, self.alpha_Br)

    @property
    def hot(self) -> bool:
        """A temperature other than the 20 deg C of Table 1 is set."""
        return self.T_winding_C != T_REF_C or self.T_magnet_C != T_REF_C

    @property
    def fe(self) -> bool:
        """The flux-map plant is selected."""
        return self.plant == "fe"


_GROUPS = (Motor, Timing, Scenario, Reading, ManualGains, Inverter, Plant)
_GROUP_FIELDS = ("motor", "timing", "scenario", "reading", "manual", "inverter", "plant")

FOLLOWS_MOTOR: dict[str, str] = {
    "iq_max": "2 x rated-torque current T_N/K_t (Eq. 1, 11)",
    "n_ref": "rated speed n_N",
    "T_load": "rated torque T_N (Eq. 1)",
}
"""Names whose ``None`` is replaced by a value derived from the motor."""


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
        for name, group in zip(_GROUP_FIELDS, _GROUPS):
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
        _speed_delay_samples(reading.speed_delay_s, self.timing)   # the rule, checked here
        if not reading.fw_bandwidth < 0.5 / self.timing.Tsi:
            raise ParameterError(f"parameter 'fw_bandwidth' must be below the matched current "
                                 f"loop's bandwidth 0.5/Tsi = {0.5 / self.timing.Tsi:g} rad/s "
                                 f"(Eq. 13; got {reading.fw_bandwidth:g} rad/s)")
        if not scenario.t_end > 2 * self.timing.Tsw:
            raise ParameterError(f"parameter 't_end' must exceed two speed samples "
                                 f"(t_end={scenario.t_end:g} s, Tsw={self.timing.Tsw:g} s)")
        if self.inverter.switching:
            # carrier periods per current update, plant steps per carrier period
            _whole_ratio_named("f_pwm", self.inverter.f_pwm * self.timing.Tsi,
                               "f_pwm x Tsi (carrier periods per current sample)")
            _whole_ratio_named("f_pwm", 1.0 / (self.inverter.f_pwm * self.timing.h),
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
        return _speed_delay_samples(self.reading.speed_delay_s, self.timing)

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


NAMES: tuple[str, ...] = tuple(f.name for g in _GROUPS for f in fields(g))
"""Every parameter name, in group order."""

DEFAULTS: dict[str, Any] = {f.name: f.default for g in _GROUPS for f in fields(g)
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


# -- the rules --------------------------------------------------------------
_CHOICES: dict[str, tuple] = {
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
_POSITIVE = frozenset({"P_N", "n_N", "f_N", "p", "Rs", "Ld", "Lq", "psi_f", "J", "Vdc",
                       "iq_max", "Tsi", "Tsw", "h", "n_ref", "t_ramp", "t_end", "band",
                       "f_pwm", "encoder_counts", "observer_bandwidth", "fw_margin",
                       "fw_bandwidth"})
_NON_NEGATIVE = frozenset({"B", "T_load", "t_load_on", "t_load_off", "t_dead", "speed_delay_s",
                           "manual_Kpi", "manual_Kii", "manual_Kpw", "manual_Kiw"})
_INTEGERS = frozenset({"p", "encoder_counts"})
_OPTIONAL = frozenset(FOLLOWS_MOTOR) | {f.name for f in fields(ManualGains)} \
    | frozenset(READING_OPTIONS) | {"fe_maps"}


_RULES = ValueRules(choices=_CHOICES, positive=_POSITIVE, non_negative=_NON_NEGATIVE,
                    integers=_INTEGERS, optional=_OPTIONAL, strings=frozenset({"fe_maps"}))
"""The rules of every name (:func:`spmsm.model.values.coerce` applies them)."""


def _in_range(name: str, value: float, bounds: tuple[float, float], unit: str,
              what: str) -> None:
    """A one-line :class:`ParameterError` when ``value`` is outside ``bounds``."""
    lo, hi = bounds
    if not lo <= value <= hi:
        raise ParameterError(f"parameter '{name}' must be within {lo:g} to {hi:g} {unit}, "
                             f"{what} (got {value:g})")


def _coerce_fields(group: Any) -> None:
    """Replace each field of a (frozen) group by its checked, converted value."""
    for f in fields(group):
        object.__setattr__(group, f.name, coerce(f.name, getattr(group, f.name), _RULES))


def _whole_ratio(name_a: str, a: float, name_b: str, b: float) -> int:
    """a / b, which must be a whole number >= 1 to :data:`WHOLE_RATIO_RTOL`
    relative; never rounds a value that is not."""
    n = round(a / b)
    if n < 1 or abs(a - n * b) > WHOLE_RATIO_RTOL * a:
        raise ParameterError(f"parameter '{name_a}' must be a whole multiple of {name_b} "
                             f"({name_a}/{name_b} = {a / b:.6g} with {name_a}={a:g} s, "
                             f"{name_b}={b:g} s)")
    return int(n)


def _whole_ratio_named(name: str, ratio: float, rule: str) -> int:
    """A derived ratio that must be a whole number >= 1 (to
    :data:`WHOLE_RATIO_RTOL`); the message names the parameter and the rule."""
    n = round(ratio)
    if n < 1 or abs(ratio - n) > WHOLE_RATIO_RTOL * ratio:
        raise ParameterError(f"parameter '{name}' must make {rule} a whole number "
                             f"(got {ratio:.6g})")
    return int(n)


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


def _speed_delay_samples(delay_s: float, timing: Timing) -> int:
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
    for attr, group in zip(_GROUP_FIELDS, _GROUPS):
        names = {f.name for f in fields(group)}
        groups[attr] = group(**{k: v for k, v in values.items() if k in names})
    return Parameters(**groups)


PAPER = Parameters()
"""The paper's parameters (Table 1, Sections 3.2 and 4)."""


def from_namespace(namespace: Mapping[str, Any]) -> Parameters:
    """Parameters from those variables of ``namespace`` that are parameter
    names (a notebook's ``globals()`` after its ``parameters`` cell)."""
    return from_flat({k: namespace[k] for k in NAMES if k in namespace})
