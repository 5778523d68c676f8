"""The groups of parameters around the motor: the timing, the test, the
manual gains, the inverter and the plant model.

Each group is a frozen dataclass that checks and converts its own fields
when it is built (:func:`spmsm.model.parameter_rules.coerce_fields`, then
the rules between the fields of the group).  The seventh group, the
controller's implementation, is :class:`spmsm.model.reading.Reading`; the
motor itself and the rules between groups are in :mod:`spmsm.model.parameters`.
Units are SI unless the name says otherwise (``n_N`` and ``n_ref`` are in
r/min, ``P_N`` in W, ``f_N`` in Hz).
"""

from __future__ import annotations

from dataclasses import dataclass

from spmsm.model.parameter_rules import coerce_fields, in_range, whole_ratio
from spmsm.model.temperature import (ALPHA_BR_RANGE, ALPHA_BR_SMCO5, T_RANGE_C, T_REF_C,
                                     remanence_factor, resistance_factor)
from spmsm.base.values import ParameterError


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

    "Whole multiple" is to
    :data:`~spmsm.model.parameter_rules.WHOLE_RATIO_RTOL` relative: nothing rounds
    a period to make it fit (h = 30 us with Tsi = 100 us is an error).
    """

    Tsi: float = 100e-6
    Tsw: float = 1e-3
    h: float = 20e-6

    def __post_init__(self) -> None:
        coerce_fields(self)
        whole_ratio("Tsi", self.Tsi, "h", self.h)
        whole_ratio("Tsw", self.Tsw, "Tsi", self.Tsi)

    @property
    def steps_per_current_sample(self) -> int:
        """Tsi / h, a whole number."""
        return whole_ratio("Tsi", self.Tsi, "h", self.h)

    @property
    def current_samples_per_speed_sample(self) -> int:
        """Tsw / Tsi, a whole number."""
        return whole_ratio("Tsw", self.Tsw, "Tsi", self.Tsi)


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
        coerce_fields(self)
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
        coerce_fields(self)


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
        coerce_fields(self)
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
        coerce_fields(self)
        if self.tuning_inductance == "fe" and self.plant != "fe":
            raise ParameterError("parameter 'tuning_inductance' may be fe only with plant=fe "
                                 "(the FE's inductance is that of the flux-map plant; on the dq "
                                 "plant set Ld and Lq themselves)")
        for name in ("T_winding_C", "T_magnet_C"):
            in_range(name, getattr(self, name), T_RANGE_C, "deg C",
                      "where the linear temperature laws are used")
        in_range("alpha_Br", self.alpha_Br, ALPHA_BR_RANGE, "1/K",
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
