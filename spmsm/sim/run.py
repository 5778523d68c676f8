"""Run the closed loop: one scenario with its time series, or a batch.

A *scenario* is a gain set and a plant perturbation under one set of
:class:`~spmsm.model.parameters.Parameters`.  The controller always uses the
nominal motor values of ``params`` for its decoupling; a perturbation
multiplies the plant's values only, so it is a true mismatch.  A change of the
motor itself (``--set`` on the command line) goes into ``params`` and so into
plant and controller alike.

Single runs and batches go through the same compiled kernel
(:mod:`spmsm.sim.kernel`), so a scenario gives the same numbers in either.
Each run has one status of :mod:`spmsm.sim.status` (``ok``, ``limited``,
``not_settled``, ``not_reached``, ``unstable``); the kernel decides it (its
module text gives the rules) and :func:`previous_rule_status` gives what the
project's earlier, coarser rule would have said.

With ``plant=fe`` the plant is a flux map (:mod:`spmsm.model.flux_map`):
either given to :func:`simulate`, :func:`run_rows` (and
:func:`spmsm.sim.batch.simulate_batch`) as a
:class:`~spmsm.model.flux_map.FluxMap`, or read from the folder of the
parameter ``fe_maps`` (:func:`resolve_flux_map`).  Its inverse is computed
once per map and shared by every scenario of a batch.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from spmsm.control.tuning import Gains, check_tuning_resolved
from spmsm.model import options
from spmsm.model.flux_map import FluxMap
from spmsm.model.flux_map_files import read_flux_map, recorded_magnet_temperature
from spmsm.model.flux_map_inverse import InverseMap, inverse_of
from spmsm.model.frames import inverse_park_cs
from spmsm.model.parameters import PAPER, ParameterError, Parameters
from spmsm.model.temperature import T_REF_C
from spmsm.sim import kernel, layout, status
from spmsm.sim.metrics import cost_F

PLANT_NAMES = ("Rs", "Ld", "Lq", "psi_f", "J", "B")
"""Motor values a perturbation may scale."""
PERTURB_ALIASES = {"Ldq": ("Ld", "Lq")}
"""``Ldq`` scales both inductances, as in Table 6."""

TABLE5_METRICS = ("start_time_s", "overshoot_pct", "load_drop_rpm",
                  "recovery_time_s", "iq_error_A")
REPORTED_METRICS = (*TABLE5_METRICS, "iq_peak_A", "u_peak_V", "itae_load", "F")
"""The metrics the studies beyond the paper report per scenario: Table 5's
five (s, %, r/min, s, A), the peak |i_q| (A), the peak |u| (V), the ITAE of
the speed error over the load window (r/min s^2) and F of Eq. 14."""
LIMIT_METRICS = ("shortfall_rpm", "v_limit_time_s", "i_limit_time_s")
"""What the limits did: the speed missing at the end of a phase the drive
could not finish (r/min, 0 when reached) and how long the voltage and the
current limit acted (s)."""

JSON_METRICS = ("status", *TABLE5_METRICS, "F", "limit", *LIMIT_METRICS)
"""The metrics of one run that the ``simulate`` command prints."""
TRACE_COLUMNS = ("t_s", "n_rpm", "n_ref_rpm", "id_A", "iq_A", "iq_ref_A", "Te_Nm", "ud_V", "uq_V")
"""The trace columns a run's CSV keeps (s, r/min, r/min, A, A, A, N m, V, V)."""


Perturbation = Mapping[str, float]

FE_FIXED = ("Ld", "Lq", "psi_f")
"""Plant values a flux map replaces: with ``plant=fe`` they cannot be
perturbed (the controller's nominal values still come from the motor)."""
FE_SKIP_REASON = ("plant=fe: the flux map replaces Ld, Lq and psi_f, and scaling a "
                  "saturating, position-dependent map by a factor is not the motor the FE "
                  "gives, so these perturbations are not run")
"""The one line the studies print for the perturbations they leave out under
``plant=fe`` (Table 6's psi_f, Ldq and combined cases; the box's Ldq and
psi_f axes)."""


def replaced_by_map(perturb: Perturbation | None) -> bool:
    """Whether ``perturb`` moves a value the flux map replaces
    (:data:`FE_FIXED`, aliases expanded)."""
    return any(n in FE_FIXED for n in check_perturbation(perturb))


_NO_MAP = np.zeros((1, 2, 2, 3))
"""The kernel's flux-map argument with ``plant=dq`` (not read)."""


@functools.lru_cache(maxsize=8)
def _read_cached(folder: str, stamp: tuple[int, int]) -> FluxMap:
    """:func:`read_flux_map` once per file version (``stamp``: the CSV's
    mtime in ns and size), so that a study of many runs reads and inverts the
    map once."""
    return read_flux_map(folder)


def resolve_flux_map(params: Parameters, flux_map: FluxMap | None = None) -> FluxMap | None:
    """The flux map a run of ``params`` uses: ``None`` with ``plant=dq``;
    with ``plant=fe`` ``flux_map`` if given, else the one of the folder
    ``fe_maps``; checked to cover ``iq_max``.  A one-line
    :class:`ParameterError` when ``plant=fe`` has neither, or ``plant=dq``
    is given a map."""
    if not params.plant.fe:
        if flux_map is not None:
            raise ParameterError("a flux map was given but parameter 'plant' is dq "
                                 "(set plant=fe to simulate it)")
        return None
    if flux_map is None:
        folder = params.plant.fe_maps
        if folder is None:
            raise ParameterError("plant=fe needs fe_maps=FOLDER here (a folder with "
                                 "flux_map.csv, as `python -m spmsm fe-maps --out FOLDER` "
                                 "writes it); spmsm.simulate and the command line solve the "
                                 "FE model's maps themselves when it is unset")
        csv = Path(folder).expanduser() / "flux_map.csv"
        try:
            st = csv.stat()
            stamp = (st.st_mtime_ns, st.st_size)
        except OSError:
            stamp = (0, 0)                         # read_flux_map names what is missing
        flux_map = _read_cached(str(Path(folder).expanduser().resolve()), stamp) \
            if stamp != (0, 0) else read_flux_map(folder)
        check_magnet_temperature(params, folder)
    flux_map.check_covers(params.motor.iq_max)
    return flux_map


def check_magnet_temperature(params: Parameters, folder: str) -> None:
    """A flux map fixes the magnets' state: the folder ``folder`` must record
    the magnet temperature ``T_magnet_C`` of ``params`` (a folder without
    ``fe_maps.json`` is taken as at 20 deg C).  Else a one-line
    :class:`ParameterError`."""
    wanted = params.plant.T_magnet_C
    recorded = recorded_magnet_temperature(folder)
    if recorded is None and wanted != T_REF_C:
        raise ParameterError(f"parameter 'T_magnet_C': the flux map in '{folder}' records no "
                             f"magnet temperature (no fe_maps.json), so it cannot stand for "
                             f"magnets at {wanted:g} deg C; leave fe_maps unset to solve the "
                             f"FE maps at that temperature")
    if recorded is not None and abs(recorded - wanted) > 1e-9:
        raise ParameterError(f"parameter 'T_magnet_C': the flux map in '{folder}' was solved with "
                             f"magnets at {recorded:g} deg C, not {wanted:g} deg C (fe-maps "
                             f"--set T_magnet_C={wanted:g}, or leave fe_maps unset)")


def _fe_config(inverse: InverseMap | None) -> dict[str, float]:
    """The configuration's flux-map grid (:data:`spmsm.sim.layout.CFG`
    ``fe_*``): zeros, and steps of 1, without a map."""
    if inverse is None:
        return {"fe_psi_d0": 0.0, "fe_dpsi_d": 1.0, "fe_psi_q0": 0.0, "fe_dpsi_q": 1.0,
                "fe_theta0": 0.0, "fe_dtheta": 1.0, "fe_psi_d_init": 0.0,
                "fe_psi_q_init": 0.0}
    v = inverse
    return {"fe_psi_d0": v.psi_d0_Wb, "fe_dpsi_d": v.dpsi_d_Wb, "fe_psi_q0": v.psi_q0_Wb,
            "fe_dpsi_q": v.dpsi_q_Wb, "fe_theta0": v.theta0_rad, "fe_dtheta": v.dtheta_rad,
            "fe_psi_d_init": v.psi_d_init_Wb, "fe_psi_q_init": v.psi_q_init_Wb}


def check_perturbation(perturb: Perturbation | None) -> dict[str, float]:
    """Expand aliases and check a ``{name: factor}`` perturbation."""
    out: dict[str, float] = {}
    for name, factor in (perturb or {}).items():
        targets = PERTURB_ALIASES.get(name, (name,))
        for target in targets:
            if target not in PLANT_NAMES:
                raise ParameterError(
                    f"unknown perturbation '{name}' (known: "
                    f"{', '.join(PLANT_NAMES + tuple(PERTURB_ALIASES))})")
        try:
            f = float(factor)
        except (TypeError, ValueError):
            raise ParameterError(f"perturbation '{name}' must be a number "
                                 f"(got {factor!r})") from None
        if not math.isfinite(f) or f <= 0:
            raise ParameterError(f"perturbation '{name}' must be a positive "
                                 f"finite factor (got {factor!r})")
        for target in targets:
            out[target] = out.get(target, 1.0) * f
    return out


def check_gains(gains: Gains) -> Gains:
    """Gains must be finite and not negative (zero integral gain is allowed)."""
    for name, value in gains.as_dict().items():
        if not math.isfinite(value) or value < 0:
            raise ParameterError(f"gain '{name}' must be a finite number >= 0 "
                                 f"(got {value})")
    return gains


def scenario_row(params: Parameters, gains: Gains,
                 perturb: Perturbation | None = None) -> np.ndarray:
    """The kernel's input row, built by name (:data:`spmsm.sim.layout.ROW`):
    the plant's motor values times ``perturb`` (and, for the temperatures
    of ``params.plant``, Rs times its copper factor and, on the dq plant,
    psi_f times the magnets' remanence factor: :mod:`spmsm.model.temperature`),
    the controller's nominal ones, the gains, the limits."""
    m = params.motor
    check_tuning_resolved(params)                   # the decoupling's Ld, Lq
    f = check_perturbation(perturb)
    if params.plant.fe and any(n in f for n in FE_FIXED):
        raise ParameterError(f"plant=fe: the flux map replaces {', '.join(FE_FIXED)}; "
                             f"they cannot be perturbed (got {', '.join(sorted(f))})")
    values = {n: getattr(m, n) * f.get(n, 1.0) for n in PLANT_NAMES}
    values["Rs"] *= params.plant.Rs_factor          # the hot winding (model.temperature)
    if not params.plant.fe:                         # the hot magnets; a flux map has its own
        values["psi_f"] *= params.plant.Br_factor
    values.update(p=m.p, Rs_c=m.Rs, Ld_c=m.Ld, Lq_c=m.Lq, psi_c=m.psi_f, Vdc=m.Vdc,
                  iq_max=m.iq_max, fe_forced_pp_rpm=0.0, fe_forced_iq_pp_A=0.0,
                  **check_gains(gains).as_dict())
    return layout.pack(layout.ROW, values)


def _observer_config(params: Parameters) -> dict[str, float]:
    """The observer's coefficients for the configuration (zeros when
    ``speed_observer`` is ``none``: the kernel does not read them then)."""
    if params.reading.speed_observer == "none":
        return dict.fromkeys(("obs_a", "obs_b", "obs_kt", "obs_m1", "obs_m2"), 0.0)
    from spmsm.control.observer import observer_design
    d = observer_design(params)
    return {"obs_a": d.a, "obs_b": d.b, "obs_kt": d.Kt, "obs_m1": d.m1, "obs_m2": d.m2}


@dataclass(frozen=True)
class FieldWeakeningLimits:
    """What the envelope says of a field-weakening run's reference
    (:func:`spmsm.model.envelope.load_limit`): the highest steady speed
    unloaded (``unloaded``, friction only: the start-up window and the
    unloaded end) and under ``T_load`` (``loaded``, the load window), and
    whether n_ref is beyond each (the ``not_reached`` a field-weakening run
    may have, :mod:`spmsm.sim.kernel`)."""

    unloaded: object
    loaded: object
    n_ref_rpm: float

    @property
    def beyond_unloaded(self) -> bool:
        return self.n_ref_rpm > self.unloaded.n_rpm

    @property
    def beyond_loaded(self) -> bool:
        return self.n_ref_rpm > self.loaded.n_rpm

    def limit(self) -> str:
        """The constraint that stops the drive, as a ``limit`` name
        (``voltage``, ``current``, ``voltage+current``): the envelope's
        binding limits where it stops the loaded run if it does, else the
        unloaded one."""
        binding = set((self.loaded if self.beyond_loaded else self.unloaded).binding)
        return "+".join(n for n in ("voltage", "current") if n in binding)


_FW_LIMITS: dict = {}


def field_weakening_limits(params: Parameters, flux_map: FluxMap | None = None
                           ) -> FieldWeakeningLimits:
    """The :class:`FieldWeakeningLimits` of ``params``' plant: the envelope
    of the dq constants, or of ``flux_map`` with ``plant=fe`` (the plant's
    physics, not the controller's nominal model).  Each of the two load
    limits is kept for the process per what the envelope reads
    (:func:`_load_limit`), so runs at other speeds, gains, readings or
    loads share them (the unloaded one is the same for every load)."""
    return FieldWeakeningLimits(_load_limit(params, 0.0, flux_map),
                                _load_limit(params, params.scenario.T_load, flux_map),
                                float(params.scenario.n_ref))


def _load_limit(params: Parameters, T_load_Nm: float, flux_map: FluxMap | None):
    """:func:`spmsm.model.envelope.load_limit` of ``params`` under
    ``T_load_Nm``, kept per what the envelope reads of ``params`` (the motor
    values, the plant's temperature factors, the plant and its maps folder)
    and per map (by identity; the map is held with the result, so its
    identity cannot be reused while the entry lives)."""
    from spmsm.model.envelope import load_limit
    pl = params.plant
    key = (params.motor, pl.Rs_factor, pl.Br_factor, pl.plant, pl.fe_maps, float(T_load_Nm),
           None if flux_map is None else id(flux_map))
    if key not in _FW_LIMITS:
        if len(_FW_LIMITS) > 256:
            _FW_LIMITS.clear()
        _FW_LIMITS[key] = (flux_map, load_limit(params, T_load_Nm, flux_map))
    return _FW_LIMITS[key][1]


def _fw_config(params: Parameters, limits: FieldWeakeningLimits | None,
               table: bool = False) -> dict[str, float]:
    """The configuration's field weakening (:data:`spmsm.sim.layout.CFG`
    ``fw_*``): zeros with ``field_weakening=none`` (not read); else the
    margin, the voltage loop's gains (:func:`spmsm.control.field_weakening.
    voltage_loop_gains`), whether the envelope puts n_ref beyond the
    drive (``limits``, default the dq constants' :func:`field_weakening_limits`)
    and whether the feedforward reads a flux map's table (``table``) with
    its top speed."""
    r = params.reading
    if r.field_weakening == "none":
        return dict.fromkeys(("fw_margin", "fw_Kp", "fw_KiT", "fw_beyond_unloaded",
                              "fw_beyond_loaded", "fw_table", "fw_w_top"), 0.0)
    from spmsm.control.field_weakening import table_top_speed, voltage_loop_gains
    Kp, Ki = voltage_loop_gains(params)
    lim = field_weakening_limits(params) if limits is None else limits
    return {"fw_margin": r.fw_margin, "fw_Kp": Kp, "fw_KiT": Ki * params.timing.Tsi,
            "fw_beyond_unloaded": float(lim.beyond_unloaded),
            "fw_beyond_loaded": float(lim.beyond_loaded),
            "fw_table": float(table), "fw_w_top": table_top_speed(params) if table else 0.0}


_NO_FW_TABLE = np.zeros((2, 4))
_FW_TABLES: dict = {}


def map_feedforward_table(params: Parameters, flux_map: FluxMap | None) -> np.ndarray | None:
    """The table the feedforward field weakening reads with ``plant=fe``
    (:func:`spmsm.control.field_weakening.feedforward_table` of
    ``flux_map`` with the controller's nominal Rs and fw_margin u_max), or
    ``None`` (another method, or the dq plant: the closed form of the
    constants).  Kept per map (by identity, the map held with it) and per
    those values; about 1 s to make."""
    if flux_map is None or params.reading.field_weakening != "feedforward":
        return None
    from spmsm.control.field_weakening import feedforward_table, table_top_speed
    from spmsm.model.frames import u_max
    m = params.motor
    u_target = params.reading.fw_margin * float(u_max(m.Vdc))
    key = (id(flux_map), m.Rs, u_target, float(m.iq_max), table_top_speed(params))
    if key not in _FW_TABLES:
        if len(_FW_TABLES) > 8:
            _FW_TABLES.clear()
        _FW_TABLES[key] = (flux_map, np.ascontiguousarray(
            feedforward_table(flux_map, m.Rs, u_target, m.iq_max, key[-1])))
    return _FW_TABLES[key][1]


def kernel_config(params: Parameters, inverse: InverseMap | None = None,
                  fw_limits: FieldWeakeningLimits | None = None, fw_table: bool = False
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's shared configuration and option arrays, built by name
    (:data:`spmsm.sim.layout.CFG`, :data:`~spmsm.sim.layout.OPT`); each named
    option as its code (:mod:`spmsm.model.options`); ``inverse`` the
    inverse flux map of ``plant=fe`` (its grid goes into the configuration;
    the bound of the ripple it forces is per row, :func:`forced_floors`);
    ``fw_limits`` the envelope's verdict on the reference for field
    weakening (default: the dq constants', :func:`field_weakening_limits`);
    ``fw_table`` whether the feedforward reads a flux map's table
    (:func:`map_feedforward_table`)."""
    t, s, r, inv = params.timing, params.scenario, params.reading, params.inverter
    cfg = layout.pack(layout.CFG, {
        "h": t.h, "n_steps": params.n_steps, "steps_per_i": params.steps_per_current_sample,
        "i_per_w": params.current_samples_per_speed_sample, "n_ref_rpm": s.n_ref,
        "t_ramp": s.t_ramp, "T_load": s.T_load, "k_on": round(s.t_load_on / t.h),
        "k_off": round(s.t_load_off / t.h), "band": s.band,
        "steps_per_pwm": params.steps_per_carrier if inv.switching else 0,
        "t_dead": inv.t_dead, "encoder_counts": r.encoder_counts,
        "speed_delay_i": params.speed_delay_samples, **_observer_config(params),
        **_fe_config(inverse), **_fw_config(params, fw_limits, fw_table)})
    words = {**vars(r), **vars(inv), **vars(params.plant)}   # the options' fields, by name
    opt = layout.pack(layout.OPT, {
        name: options.code(name, words[name]) if name in options.OPTIONS else words[name]
        for name in layout.OPT}, dtype=np.int64)
    return cfg, opt


def forced_floors(params: Parameters, rows: np.ndarray, fmap: FluxMap) -> np.ndarray:
    """For each kernel row (``plant=fe``), shape (n, 2): the bound of the
    speed ripple (r/min p-p) that ``fmap`` forces at the end of the run,
    locked to the rotor position (:func:`spmsm.control.forced_ripple.forced_speed_ripple`
    with the row's gains and plant R_s, J, B), which the oscillation test's
    speed floor covers, and of the i_q ripple (A p-p) with the current loop
    open, which its current floor covers while the voltage limit holds the
    current PIs (:mod:`spmsm.sim.oscillation`).  Once per distinct row, and
    kept for the process (:func:`_forced_bound`: about 55 ms each)."""
    R = layout.R
    cols = [R.Rs, R.J, R.B, R.Kpi, R.Kii, R.Kpw, R.Kiw]
    keys = np.asarray(rows, dtype=np.float64)[:, cols]
    uniq, inverse_idx = np.unique(keys, axis=0, return_inverse=True)
    out = np.array([_forced_bound(params, fmap, *map(float, key)) for key in uniq])
    return out[np.asarray(inverse_idx).ravel()]           # (n, 2)


@functools.lru_cache(maxsize=4096)
def _forced_bound(params: Parameters, fmap: FluxMap, Rs: float, J: float, B: float,
                  Kpi: float, Kii: float, Kpw: float, Kiw: float) -> float:
    """:func:`forced_floors` of one row: ``params`` and ``fmap`` (hashed by
    identity) with the row's plant values and gains; about the operating
    point field weakening holds at the unloaded end
    (:func:`spmsm.control.field_weakening.map_unloaded_id`; i_d = 0 without
    field weakening or below base speed)."""
    from dataclasses import replace

    from spmsm.control.forced_ripple import forced_speed_ripple
    plant = replace(params, motor=replace(params.motor, Rs=Rs, J=J, B=B))
    i_d0 = 0.0
    if params.reading.field_weakening != "none":
        from spmsm.control.field_weakening import map_unloaded_id
        i_d0 = map_unloaded_id(plant, fmap, params.scenario.n_ref)
    bound = forced_speed_ripple(plant, Gains(Kpi, Kii, Kpw, Kiw), fmap, i_d_A=i_d0)
    return bound.pp_rpm, bound.iq_open_pp_A


_STATUS_NAMES = np.array(status.STATUSES, dtype=object)
_LIMIT_NAMES = np.array(["", "voltage", "current", "voltage+current"], dtype=object)


def limit_name(v_limit_time_s, i_limit_time_s):
    """Which limit acted: ``"voltage"``, ``"current"``, ``"voltage+current"``
    or ``""``, from the times (s) each one acted.  Scalars or arrays.  (With
    field weakening, :func:`run_rows` names a ``not_reached`` run's limit
    from the envelope instead: :meth:`FieldWeakeningLimits.limit`.)"""
    code = (np.asarray(v_limit_time_s) > 0).astype(int) + 2 * (np.asarray(i_limit_time_s) > 0)
    names = _LIMIT_NAMES[code]
    return str(names) if names.ndim == 0 else names


def _metrics_frame(raw: np.ndarray) -> pd.DataFrame:
    """The kernel's metrics rows (n, len(layout.METRICS)) as a frame: status
    name, the indicators with F (Eq. 14) before ``shortfall_rpm``, the name
    of the limit that acted and the status evidence (see
    :mod:`spmsm.sim.kernel`).  Built from one float block, which is what
    keeps a single run's Python overhead small."""
    n_ind = len(layout.INDICATORS)                  # raw: status, indicators, evidence, energies
    col = layout.METRICS.index
    block = np.empty((raw.shape[0], raw.shape[1]))  # indicators + F + evidence
    block[:, :n_ind - 1] = raw[:, 1:n_ind]
    block[:, n_ind - 1] = cost_F(raw[:, col("overshoot_pct")], raw[:, col("load_drop_rpm")],
                                 raw[:, col("recovery_time_s")], raw[:, col("iq_error_A")])
    block[:, n_ind:] = raw[:, n_ind:]
    df = pd.DataFrame(block, columns=[*layout.INDICATORS[:-1], "F", layout.INDICATORS[-1],
                                      *layout.EVIDENCE, *layout.ENERGIES])
    df.insert(0, "status", _STATUS_NAMES[raw[:, 0].astype(np.int64)])
    df.insert(n_ind + 2, "limit", limit_name(raw[:, col("v_limit_time_s")],
                                             raw[:, col("i_limit_time_s")]))
    return df


def previous_rule_status(metrics):
    """The status the project's earlier rule gave a run: ``unstable`` when it
    diverged, when a limit acted or the speed left the band in the last
    quarter of the unloaded end; else ``not_settled`` when a start or
    recovery time is undefined; else ``ok``.

    ``metrics``: a metrics frame (returns an array of names) or one run's
    metrics dict (returns a name).
    """
    def flag(name):
        return np.asarray(metrics[name], dtype=float) > 0.5
    old_unstable = flag("diverged") | flag("limit_in_final_quarter") | \
        flag("out_of_band_in_final_quarter")
    names = np.where(old_unstable, status.UNSTABLE,
                     np.where(flag("start_and_recovery_defined"), status.OK,
                              status.NOT_SETTLED)).astype(object)
    return str(names) if names.ndim == 0 else names


@dataclass
class Run:
    """One simulated scenario.

    ``trace``: one row per plant step (columns :data:`spmsm.sim.layout.TRACE`:
    t_s, n_rpm, n_ref_rpm, id_A, iq_A, iq_ref_A, Te_Nm, ud_V, uq_V, omega_m
    in rad/s, the load T_L_Nm, the rotor angle theta_m_rad and the phase-a
    columns ia_A, ua_V, ua_ref_V); the voltages of a row are those applied
    from that instant to the next.  ``metrics``: the indicators (NaN where
    undefined), ``status``, ``limit`` and the status evidence (columns of
    :func:`run_rows`).

    Whether a run "worked" has two answers: :attr:`bounded` (it neither
    diverged nor oscillated, so the loop is stable, though the drive may
    still miss its reference: ``not_settled``, ``not_reached``) and
    :attr:`valid` (``ok`` or ``limited``: it settled, and every metric is
    defined).
    """

    params: Parameters
    gains: Gains
    perturb: dict[str, float]
    trace: pd.DataFrame
    metrics: dict

    @property
    def status(self) -> str:
        """One of :data:`spmsm.sim.status.STATUSES`."""
        return self.metrics["status"]

    @property
    def bounded(self) -> bool:
        """Neither diverged nor oscillating (status is not ``unstable``).  True
        also for a ``not_settled`` or ``not_reached`` run: see :attr:`valid`."""
        return self.metrics["status"] != status.UNSTABLE

    @property
    def valid(self) -> bool:
        """``ok`` or ``limited``: bounded, settled, every metric defined."""
        return status.is_valid(self.metrics["status"])


def run_rows(params: Parameters, rows: np.ndarray, n_record: int = 0,
             flux_map: FluxMap | None = None) -> tuple[pd.DataFrame, np.ndarray]:
    """Low level: simulate kernel rows (n, len(layout.ROW)); ``flux_map``
    for ``plant=fe`` (:func:`resolve_flux_map`).

    Returns the metrics frame (one row per scenario: ``status``, the
    indicators of :data:`spmsm.sim.layout.INDICATORS` with ``F`` before
    ``shortfall_rpm``, ``limit`` and :data:`spmsm.sim.layout.EVIDENCE`) and
    the traces, shape (max(n_record, 1), n_steps+1 or 1, len(layout.TRACE)).
    """
    fmap = resolve_flux_map(params, flux_map)
    inverse = None if fmap is None else inverse_of(fmap)
    table = _NO_MAP if inverse is None else inverse.table
    fw_limits = None if params.reading.field_weakening == "none" else \
        field_weakening_limits(params, fmap)
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    metrics = np.zeros((rows.shape[0], len(layout.METRICS)))
    shape = (max(n_record, 1), params.n_steps + 1 if n_record else 1, len(layout.TRACE))
    trace = np.zeros(shape)
    if fmap is not None:                         # the forced ripple of each row's gains
        rows = rows.copy()
        rows[:, [layout.R.fe_forced_pp_rpm, layout.R.fe_forced_iq_pp_A]] = \
            forced_floors(params, rows, fmap)
    fw_table = map_feedforward_table(params, fmap)
    cfg, opt = kernel_config(params, inverse, fw_limits, fw_table is not None)
    kernel.run_batch(rows, cfg, opt, metrics, trace, n_record, table,
                     _NO_FW_TABLE if fw_table is None else fw_table)
    frame = _metrics_frame(metrics)
    if fw_limits is not None:      # not_reached with field weakening: the envelope's constraint
        frame.loc[frame["status"] == status.NOT_REACHED, "limit"] = fw_limits.limit()
    return frame, trace


def simulate(params: Parameters = PAPER, gains: Gains | None = None,
             perturb: Perturbation | None = None, flux_map: FluxMap | None = None) -> Run:
    """Simulate one scenario and keep its time series.

    ``gains`` defaults to the matched scheme of ``params``; ``flux_map``
    the plant of ``plant=fe`` when not read from ``fe_maps``
    (:func:`resolve_flux_map`).
    """
    from spmsm.control.tuning import matched
    gains = matched(params) if gains is None else gains
    row = scenario_row(params, gains, perturb)[None, :]
    frame, trace = run_rows(params, row, n_record=1, flux_map=flux_map)
    tr = trace[0]
    if not params.inverter.switching:
        add_stationary_columns(tr, params.motor.p)
    tr = pd.DataFrame(tr, columns=list(layout.TRACE), copy=False)   # the frame owns it
    if frame.loc[0, "status"] == status.UNSTABLE:
        tr = tr.dropna()
    return Run(params, gains, check_perturbation(perturb), tr, frame.iloc[0].to_dict())


def add_stationary_columns(trace: np.ndarray, p: int) -> None:
    """Fill the phase-a columns (:data:`spmsm.sim.layout.STATIONARY_TRACE`)
    of an average-inverter trace (shape (n, len(TRACE))) in place, from its dq
    columns at the electrical angle p theta_m: i_a and u_a by the inverse
    Park and Clarke transforms, and u_a* = u_a (the average inverter applies
    its command).  Vectorised over the run; the switching kernel writes these
    columns itself."""
    T = layout.T
    theta_e = p * trace[:, T.theta_m_rad]
    cos_th, sin_th = np.cos(theta_e), np.sin(theta_e)        # once for both vectors
    # phase a is alpha (inverse Clarke of a zero-sequence-free set)
    trace[:, T.ia_A] = inverse_park_cs(trace[:, T.id_A], trace[:, T.iq_A], cos_th, sin_th)[0]
    trace[:, T.ua_V] = inverse_park_cs(trace[:, T.ud_V], trace[:, T.uq_V], cos_th, sin_th)[0]
    trace[:, T.ua_ref_V] = trace[:, T.ua_V]


def scenario_rows(params: Parameters, gains: Sequence[Gains],
                  perturbs: Sequence[Perturbation | None] | None = None) -> np.ndarray:
    """Kernel rows of ``len(gains)`` scenarios; ``perturbs`` (same length) or none."""
    if perturbs is None:
        perturbs = [None] * len(gains)
    if len(perturbs) != len(gains):
        raise ValueError("gains and perturbs must have the same length")
    rows = np.array([scenario_row(params, g, p) for g, p in zip(gains, perturbs)])
    return rows.reshape(len(gains), len(layout.ROW))
