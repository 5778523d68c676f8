"""The kernel's shared configuration (:data:`spmsm.sim.layout.CFG`) and
options (:data:`~spmsm.sim.layout.OPT`) of one set of parameters, built by
name: the timing and scenario, the observer, the flux map's grid, the field
weakening with the envelope's verdict on the reference, and the bound of
the ripple a flux map forces on each row's gains."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from spmsm.control.tuning import Gains
from spmsm.base import options
from spmsm.model.flux_map import FluxMap
from spmsm.model.flux_map_inverse import InverseMap
from spmsm.model.parameters import Parameters
from spmsm.sim import layout
from spmsm.sim.plant_map import fe_config
from spmsm.sim.records import SwitchingValues


def observer_config(params: Parameters) -> dict[str, float]:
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


NO_FW_TABLE = np.zeros((2, 4))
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
    from spmsm.base.frames import u_max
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
    option as its code (:mod:`spmsm.base.options`); ``inverse`` the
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
        "encoder_counts": r.encoder_counts,
        "speed_delay_i": params.speed_delay_samples, **observer_config(params),
        **fe_config(inverse), **_fw_config(params, fw_limits, fw_table)})
    words = {**vars(r), **vars(inv), **vars(params.plant)}   # the options' fields, by name
    opt = layout.pack(layout.OPT, {
        name: options.code(name, words[name]) if name in options.OPTIONS else words[name]
        for name in layout.OPT}, dtype=np.int64)
    return cfg, opt


def switching_values(params: Parameters) -> SwitchingValues | None:
    """The switching inverter's values for the kernel (dead time, s, the code
    of its compensation, plant steps per carrier period), None for the
    average inverter: the kernel
    compiles the switching code only for a run that has them."""
    inv = params.inverter
    if not inv.switching:
        return None
    return SwitchingValues(inv.t_dead, options.code("dead_time_comp", inv.dead_time_comp),
                           params.steps_per_carrier)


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


__all__ = ["observer_config", "FieldWeakeningLimits", "field_weakening_limits",
           "NO_FW_TABLE", "map_feedforward_table", "kernel_config", "switching_values",
           "forced_floors"]
