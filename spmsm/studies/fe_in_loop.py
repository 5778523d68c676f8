"""The finite-element motor in the closed loop (chapter 08b): the
paper's test on the flux-map plant (``plant=fe``) instead of Eq. 5-8's
constants, with and without rotor skew, and what the constant-parameter
dq model cannot show: the speed ripple the cogging torque forces at low
speed, the torque ripple under load, and the torque per ampere as the iron
saturates.

The flux maps come from the open FE model (:func:`spmsm.fe.maps.flux_maps`
through the results cache, once per set of FE inputs); the controllers keep
the motor's nominal constants (Table 1), as a drive tuned from the data
sheet would.

* :func:`fe_flux_map` -- the FE model's map as the kernel's
  :class:`~spmsm.model.flux_map.FluxMap`;
* :func:`table5_on_plants` -- Table 5 on the dq plant and on the FE plant
  without and with skew, with the deviation from the dq plant;
* :func:`ranking_holds` -- the paper's ranking (manual > matched >
  optimised on load drop and recovery) on each plant;
* :func:`ripple_positions`, :func:`ripple_flux_map` -- the map's rotor
  positions the low-speed ripple needs, and that map;
* :func:`low_speed_ripple` -- speed ripple at no load at low speeds;
* :func:`torque_per_ampere` -- position-mean torque against Eq. 7's line;
* :func:`map_torque_ripple` -- the map's torque ripple at a current;
* :func:`tuning_from_fe` -- the matched gains from the FE's inductances;
* :func:`hot_motor` -- Table 5 with the winding and the magnets hot;
* :func:`table6_as_temperatures` -- Table 6's Rs and psi_f cases as temperatures.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from spmsm.fe.parameters import FEParams
from spmsm.fe.skew import skew_factor_slices
from spmsm.model.flux_map import FluxMap, flux_map_from_table, forward, inductances
from spmsm.model.skewed_map import skewed, slice_offsets_deg
from spmsm.model.parameters import Parameters
from spmsm.model import temperature
from spmsm.model.rated import rated_iq
from spmsm.paper.compare import deviation_pct
from spmsm.sim import status
from spmsm.sim.batch import simulate_batch
from spmsm.sim.run import TABLE5_METRICS, simulate
from spmsm.studies import cache
from spmsm.studies import plant_maps as plant_maps_mod
from spmsm.studies.schemes import ALL_SCHEMES, SCHEMES, scheme

SKEW_ONE_SLOT_PITCH_DEG = 15.0
"""One cogging period of skew for 24 slots (360/24 deg mechanical): the
skew of the chapter's skewed plant."""

SKEW_SLICES = 5
"""Axial slices of the skewed rotor (the FE model's default)."""

PLANTS = ("dq", "fe", "fe_skewed")
"""The three plants of :func:`table5_on_plants`."""

LOW_SPEEDS_RPM = (50.0, 100.0, 300.0)
"""The speeds of the low-speed ripple study, r/min."""


def fe_flux_map(params: Parameters, fe: FEParams | None = None) -> FluxMap:
    """The flux map of the FE model ``fe`` (default :class:`FEParams`, no
    skew) for ``params``' motor and magnet temperature, as the kernel reads
    it.  Computed once per set of FE inputs and FE code
    (:func:`spmsm.studies.plant_maps.fe_flux_map`)."""
    return plant_maps_mod.fe_flux_map(params, fe)


def ripple_positions(fe: FEParams, p: int, skew_deg: float = SKEW_ONE_SLOT_PITCH_DEG,
                     slices: int = SKEW_SLICES) -> int:
    """Rotor positions per 60 deg electrical that the low-speed ripple's map
    needs, for the FE model ``fe`` of a motor of ``p`` pole pairs skewed by
    ``skew_deg`` (mechanical) in ``slices`` slices: ``fe.map_n_theta`` if it
    meets both rules below, else the smallest
    number of positions on whole FE rotor steps that does (the finest the
    FE's band has, one per rotor step, if none does).

    1. *The skew's slices fall on the map's positions*: the spacing divides
       each slice offset (:func:`spmsm.model.skewed_map.slice_offsets_deg`, in
       rotor steps), so the skewed map at its positions is the multi-slice
       sum of FE samples, with nothing interpolated in theta.
    2. *The skew's remainder is resolved*: with ``slices`` slices over one
       cogging period the cogging harmonics cancel except every
       ``slices``-th (slice factor 1, :func:`spmsm.fe.skew.skew_factor_slices`);
       the map holds the first two of those below its Nyquist order, so that
       neither folds onto the other.  A grid that aliases them moves the
       skewed ripple by tens of % (24 positions: the 7th cogging harmonic
       folds onto the 5th, which the skew keeps).

    For the paper's motor (24 slots, 4 poles, 0.5 deg electrical steps),
    15 deg in 5 slices: harmonics 10 and 20 of the 60 deg period survive,
    slice offsets 0, 12 and 24 steps, so 60 positions (2 steps apart)."""
    steps_60 = fe.band_steps // 3                       # rotor steps per 60 deg electrical
    step_e_deg = 60.0 / steps_60
    offsets = [int(round(p * o / step_e_deg)) for o in slice_offsets_deg(skew_deg, slices)]
    per_60 = math.lcm(int(fe.slots), 2 * p) // (6 * p)  # cogging periods per 60 deg electrical
    orders = per_60 * np.arange(1, 64)
    kept = orders[np.abs(_slice_factor(orders, p, skew_deg, slices)) > 0.5]
    second = int(kept[min(1, len(kept) - 1)]) if len(kept) else int(orders[0])

    def fits(n: int) -> bool:
        return (steps_60 % n == 0 and all(o % (steps_60 // n) == 0 for o in offsets)
                and n > 2 * second)

    if fits(fe.map_n_theta):
        return int(fe.map_n_theta)
    return next((n for n in range(1, steps_60 + 1) if fits(n)), steps_60)


def _slice_factor(orders: np.ndarray, p: int, skew_deg: float, slices: int) -> np.ndarray:
    """The slice factor of the harmonics of ``orders`` cycles per 60 deg
    electrical (6 p ``orders`` per mechanical turn) for ``skew_deg``
    (mechanical) in ``slices`` slices; 1 without skew."""
    if skew_deg <= 0:
        return np.ones(len(orders))
    return np.asarray(skew_factor_slices(6 * p * np.asarray(orders, float),
                                         math.radians(skew_deg), slices))


def ripple_flux_map(params: Parameters, fe: FEParams | None = None,
                    skew_deg: float = SKEW_ONE_SLOT_PITCH_DEG) -> FluxMap:
    """The unskewed flux map of the low-speed ripple study: ``fe``'s
    (default :class:`FEParams`) with :func:`ripple_positions` rotor
    positions, the same currents; through the results cache (for the
    paper's motor 7 x 9 x 60 points, about 2 min of FE the first time)."""
    fe = FEParams() if fe is None else fe
    n = ripple_positions(fe, params.motor.p, skew_deg)
    return fe_flux_map(params, fe if n == fe.map_n_theta else fe.updated(map_n_theta=n))


def skewed_map(params: Parameters, fmap: FluxMap, skew_deg: float = SKEW_ONE_SLOT_PITCH_DEG,
               slices: int = SKEW_SLICES) -> FluxMap:
    """``fmap`` with the rotor skewed by ``skew_deg`` (deg mechanical) in
    ``slices`` slices (:func:`spmsm.model.skewed_map.skewed`: the FE model's
    multi-slice skew evaluated on the unskewed map)."""
    return skewed(fmap, skew_deg, slices, params.motor.p)


def plant_maps(params: Parameters, fe: FEParams | None = None,
               skew_deg: float = SKEW_ONE_SLOT_PITCH_DEG,
               flat: FluxMap | None = None) -> dict[str, FluxMap | None]:
    """``{"dq": None, "fe": the FE map, "fe_skewed": it with ``skew_deg``
    of skew}``: the plants of :func:`table5_on_plants`.  ``flat``: the
    unskewed map to use instead of ``fe``'s (a map of another grid,
    :mod:`spmsm.studies.fe_map_convergence`)."""
    fmap = fe_flux_map(params, fe) if flat is None else flat
    return {"dq": None, "fe": fmap, "fe_skewed": skewed_map(params, fmap, skew_deg)}


def _on_plant(params: Parameters, fmap: FluxMap | None) -> Parameters:
    return params.updated({"plant": "dq" if fmap is None else "fe"})


TIMING_REPEATS = 5
"""Timed batches per plant in :func:`table5_on_plants`; the best is kept (the
others are what a shared machine added)."""


def table5_on_plants(params: Parameters, fe: FEParams | None = None,
                     skew_deg: float = SKEW_ONE_SLOT_PITCH_DEG,
                     names: Sequence[str] = SCHEMES,
                     flat: FluxMap | None = None) -> pd.DataFrame:
    """Table 5 (``status`` and the five metrics, s, %, r/min, s, A) of each
    scheme of ``names`` on each plant of :func:`plant_maps` (``flat``: its
    unskewed map instead of ``fe``'s), plus
    ``<metric>_vs_dq_pct``, the deviation from the dq plant (%), and
    the measured wall times per run of that plant (s, this machine):
    ``wall_s_per_run`` for a scenario met before (the best of
    :data:`TIMING_REPEATS` batches, after one that warms the caches: the
    kernel, the map's inverse, the forced-ripple bound), and
    ``wall_s_new_scenario`` for one met for the first time (a batch of the
    same gains scaled by 1 + 1e-6, whose results are not used: on the FE
    plant it also pays the Python bound of the forced ripple,
    :mod:`spmsm.control.forced_ripple`, once per scenario).  Index
    (``plant``, ``scheme``); the gains are the schemes' for ``params`` on
    every plant."""
    maps = plant_maps(params, fe, skew_deg, flat)
    gains = [scheme(n, params) for n in names]
    fresh = [g.scaled(1.0 + 1e-6, 1.0 + 1e-6) for g in gains]
    parts = {}
    for plant, fmap in maps.items():
        p = _on_plant(params, fmap)
        df = simulate_batch(p, gains, flux_map=fmap)            # compile / warm the caches
        t0 = time.perf_counter()
        simulate_batch(p, fresh, flux_map=fmap)
        new = (time.perf_counter() - t0) / len(gains)
        walls = []
        for _ in range(TIMING_REPEATS):
            t0 = time.perf_counter()
            simulate_batch(p, gains, flux_map=fmap)
            walls.append((time.perf_counter() - t0) / len(gains))
        df.index = pd.Index(list(names), name="scheme")
        df = df[["status", *TABLE5_METRICS]].copy()
        df["wall_s_per_run"] = min(walls)
        df["wall_s_new_scenario"] = new
        parts[plant] = df
    out = pd.concat(parts, names=["plant"])
    dq = out.xs("dq", level="plant")
    for m in TABLE5_METRICS:
        out[f"{m}_vs_dq_pct"] = [deviation_pct(out.loc[(pl, s), m], dq.loc[s, m])
                                 for pl, s in out.index]
    return out


def ranking_holds(t5: pd.DataFrame) -> pd.DataFrame:
    """For each plant of a :func:`table5_on_plants` frame: whether every run
    is valid and whether the paper's ranking holds (matched below manual and
    optimised below matched) on load drop and on recovery time.  Index
    ``plant``, boolean columns."""
    rows = {}
    for plant, g in t5.groupby(level="plant", sort=False):
        g = g.droplevel("plant")
        row = {"all valid": bool(status.is_valid(g["status"]).all())}
        for m in ("load_drop_rpm", "recovery_time_s"):
            row[f"matched < manual, {m}"] = bool(g.loc["matched", m] < g.loc["manual", m])
            row[f"optimized < matched, {m}"] = bool(g.loc["optimized", m] < g.loc["matched", m])
        rows[plant] = row
    return pd.DataFrame(rows).T.rename_axis("plant")


def speed_ripple(run_trace: pd.DataFrame, window: tuple[float, float],
                 f_line_Hz: float | None = None) -> dict[str, float]:
    """Speed ripple of a trace over ``window`` (s): peak-to-peak
    (``pp_rpm``) and rms (``rms_rpm``, of the speed less its mean) in
    r/min, the frequency of the largest spectral line of the speed less its
    mean (Hz, resolution 1 / window length) and, with ``f_line_Hz``, the
    amplitude (r/min) of the line nearest that frequency.

    The rms is the robust one of the two sizes: the ripple is the line the
    rotor position forces plus the lines the sampled speed loop folds it
    onto (at 300 r/min the 600 Hz line and, with the speed sampled at
    1 kHz, 400 Hz); at a round speed these are commensurate and the p-p over
    the window is that of one fixed phase relation, at a speed 0.1 % away
    they drift and the p-p over the same window differs by a few %, while
    the rms (the lines' powers added) does not."""
    t0, t1 = window
    w = run_trace[(run_trace["t_s"] >= t0) & (run_trace["t_s"] <= t1)]
    n = w["n_rpm"].to_numpy(float)
    t = w["t_s"].to_numpy(float)
    x = n - n.mean()
    f = np.fft.rfftfreq(len(x), d=float(np.mean(np.diff(t))))
    amp = np.abs(np.fft.rfft(x)) * 2 / len(x)
    k = int(np.argmax(amp[1:]) + 1)
    out = {"pp_rpm": float(np.ptp(n)), "rms_rpm": float(np.sqrt(np.mean(x ** 2))),
           "f_peak_Hz": float(f[k])}
    if f_line_Hz is not None:
        out["line_rpm"] = float(amp[int(np.argmin(np.abs(f - f_line_Hz)))])
    return out


def low_speed_ripple(params: Parameters, fe: FEParams | None = None,
                     speeds_rpm: Sequence[float] = LOW_SPEEDS_RPM,
                     skews_deg: Sequence[float] = (0.0, SKEW_ONE_SLOT_PITCH_DEG),
                     inverters: Sequence[str] = ("average", "switching"),
                     scheme_name: str = "matched", window_s: float = 0.2,
                     flat: FluxMap | None = None) -> pd.DataFrame:
    """Speed ripple at no load (T_load = 0) and constant speed: for each
    speed (r/min), skew (deg mechanical) and inverter model (the switching
    one with ``params``' dead time), the peak-to-peak and rms speed ripple
    (r/min, :func:`speed_ripple`) over the last ``window_s`` of the run and
    its main frequency against the
    cogging's, lcm(slots, poles) x the rotation frequency (24 x here), plus the
    dq plant's ripple for the same run (which has no position dependence).
    One row per (speed, skew, inverter).  ``flat``: the unskewed map to use
    instead of :func:`ripple_flux_map`'s (``fe``'s currents, the positions
    the skew needs)."""
    rows = []
    g = scheme(scheme_name, params)
    slots = (FEParams() if fe is None else fe).slots
    cogging_per_turn = math.lcm(int(slots), 2 * params.motor.p)   # cogging periods per turn
    skew_max = max(skews_deg, default=0.0)
    flat = ripple_flux_map(params, fe, skew_max) if flat is None else flat
    for skew in skews_deg:
        fmap = skewed_map(params, flat, skew) if skew else flat
        for inv in inverters:
            for n in speeds_rpm:
                base = params.updated({"n_ref": float(n), "T_load": 0.0, "inverter": inv})
                window = (base.scenario.t_end - window_s, base.scenario.t_end)
                run_fe = simulate(base.updated({"plant": "fe"}), g, flux_map=fmap)
                r = speed_ripple(run_fe.trace, window)
                r_dq = speed_ripple(simulate(base, g).trace, window)
                rows.append({"n_rpm": float(n), "skew_deg": float(skew), "inverter": inv,
                             "status": run_fe.status, "pp_rpm": r["pp_rpm"],
                             "rms_rpm": r["rms_rpm"], "f_peak_Hz": r["f_peak_Hz"],
                             "f_cogging_Hz": cogging_per_turn * n / 60.0,
                             "dq_pp_rpm": r_dq["pp_rpm"], "dq_rms_rpm": r_dq["rms_rpm"]})
    return pd.DataFrame(rows)


def torque_per_ampere(params: Parameters, fmap: FluxMap, n_points: int = 21) -> pd.DataFrame:
    """Position-mean torque of the map at i_d = 0 for i_q from 0 to the
    current limit (``n_points``), against Eq. 7's straight line
    1.5 p psi_f i_q (N m) with the motor's psi_f; ``ratio`` = FE / Eq. 7."""
    m = params.motor
    iq = np.linspace(0.0, m.iq_max, n_points)
    th = fmap.theta_e_deg
    T = np.array([np.mean(forward(fmap, np.zeros_like(th), np.full_like(th, q), th)[2])
                  for q in iq])
    eq7 = 1.5 * m.p * m.psi_f * iq
    with np.errstate(invalid="ignore", divide="ignore"):
        ratio = np.where(iq > 0, T / np.where(eq7 == 0, 1.0, eq7), np.nan)
    return pd.DataFrame({"iq_A": iq, "T_fe_Nm": T, "T_eq7_Nm": eq7, "ratio": ratio})


def map_torque_ripple(params: Parameters, fmap: FluxMap, i_q: float | None = None,
                      i_d: float = 0.0) -> dict[str, float]:
    """The map's torque over one slot-ripple period at (``i_d``, ``i_q``) A
    (default the rated current, Eq. 1): mean and peak-to-peak (N m) and the
    ripple p-p / mean (%)."""
    iq = rated_iq(params.motor) if i_q is None else float(i_q)
    th = np.linspace(fmap.theta_e_deg[0], fmap.theta_e_deg[0] + fmap.period_deg, 241)
    T = np.asarray(forward(fmap, np.full_like(th, i_d), np.full_like(th, iq), th)[2])
    return {"i_q_A": iq, "T_mean_Nm": float(T.mean()), "T_pp_Nm": float(np.ptp(T)),
            "ripple_pct": float(np.ptp(T) / abs(T.mean()) * 100)}


def cogging_pp(fmap: FluxMap) -> float:
    """Peak-to-peak torque of the map at zero current (N m): the cogging as
    the kernel sees it."""
    th = np.linspace(fmap.theta_e_deg[0], fmap.theta_e_deg[0] + fmap.period_deg, 241)
    z = np.zeros_like(th)
    return float(np.ptp(np.asarray(forward(fmap, z, z, th)[2])))


TUNING_INDUCTANCES = ("control", "fe_incremental", "fe_apparent")
"""The inductances the matched gains can be tuned with (:func:`tuning_from_fe`)."""


def tuning_from_fe(params: Parameters, fmap: FluxMap,
                   names: Sequence[str] = ("matched", "optimized")) -> pd.DataFrame:
    """Table 5 on the FE plant ``fmap`` with the controllers tuned from
    each inductance of :data:`TUNING_INDUCTANCES`: ``control`` the motor's
    Ld, Lq (Table 1); ``fe_incremental`` the map's position-mean incremental
    inductances at the rated operating point (i_d = 0, i_q of Eq. 1;
    :func:`spmsm.model.flux_map.inductances`); ``fe_apparent`` its apparent
    psi_q / i_q there (Ld the incremental one: at i_d = 0 no apparent value
    exists).  The inductance enters the current-loop gains (Eq. 13, the
    modulus optimum) and the decoupling; each scheme's rule is applied to the
    dq model with that inductance (the optimised one is its sweep's best
    there), and the plant is the map either way.
    Index (``tuning``, ``scheme``); columns ``Ld_H``, ``Lq_H``, ``Kpi``,
    ``Kii``, ``status`` and the Table 5 metrics."""
    L = inductances(fmap, 0.0, rated_iq(params.motor))
    values = {"control": (params.motor.Ld, params.motor.Lq),
              "fe_incremental": (L["Ld_inc"], L["Lq_inc"]),
              "fe_apparent": (L["Ld_inc"], L["Lq_app"])}
    parts = {}
    for tuning, (Ld, Lq) in values.items():
        tuned = params.updated({"Ld": float(Ld), "Lq": float(Lq), "plant": "dq"})
        gains = [scheme(n, tuned) for n in names]        # each scheme's rule on that model
        df = simulate_batch(tuned.updated({"plant": "fe"}), gains, flux_map=fmap)
        df.index = pd.Index(list(names), name="scheme")
        head = pd.DataFrame({"Ld_H": Ld, "Lq_H": Lq, "Kpi": [g.Kpi for g in gains],
                             "Kii": [g.Kii for g in gains]}, index=df.index)
        parts[tuning] = pd.concat([head, df[["status", *TABLE5_METRICS]]], axis=1)
    return pd.concat(parts, names=["tuning"])


HOT_WINDING_C = 120.0
"""Winding temperature of the hot motor, deg C (Table 5's test is repeated at 120 deg C
winding and 100 deg C magnets; below class F insulation's 155 deg C)."""

HOT_MAGNET_C = 100.0
"""Magnet temperature of the hot motor, deg C."""

HOT_CASES = ("cold", "winding", "magnets", "hot")
"""The motors of :func:`hot_motor`: Table 1's (20 deg C), the hot winding
only, the hot magnets only, both."""


def hot_motor(params: Parameters, fe: FEParams | None = None,
              T_winding_C: float = HOT_WINDING_C, T_magnet_C: float = HOT_MAGNET_C,
              names: Sequence[str] = SCHEMES) -> pd.DataFrame:
    """Table 5 (``status`` and the five metrics) of each scheme of ``names``
    on the dq plant and on the unskewed FE plant, for each motor of
    :data:`HOT_CASES`, the controllers tuned on Table 1 (20 deg C) in every
    case; plus ``<metric>_vs_cold_pct`` (%, against the same plant's cold
    motor), the plant's ``Rs_ohm`` and its no-load flux linkage ``psi_f_Wb``
    (on the FE plant the position mean of psi_d at zero current of the map
    solved at that magnet temperature).  Index (``plant``, ``motor``,
    ``scheme``)."""
    temps = {"cold": {}, "winding": {"T_winding_C": T_winding_C},
             "magnets": {"T_magnet_C": T_magnet_C},
             "hot": {"T_winding_C": T_winding_C, "T_magnet_C": T_magnet_C}}
    gains = [scheme(n, params) for n in names]
    parts = {}
    for plant in ("dq", "fe"):
        for case in HOT_CASES:
            p = params.updated({**temps[case], "plant": plant})
            fmap = None if plant == "dq" else fe_flux_map(p, fe)
            df = simulate_batch(p, gains, flux_map=fmap)
            df.index = pd.Index(list(names), name="scheme")
            df = df[["status", *TABLE5_METRICS]].copy()
            df["Rs_ohm"] = p.motor.Rs * p.plant.Rs_factor
            df["psi_f_Wb"] = (p.motor.psi_f * p.plant.Br_factor if fmap is None
                              else float(np.mean(forward(fmap, 0.0, 0.0, fmap.theta_e_deg)[0])))
            parts[(plant, case)] = df
    out = pd.concat(parts, names=["plant", "motor"])
    for m in TABLE5_METRICS:
        out[f"{m}_vs_cold_pct"] = [deviation_pct(out.loc[(pl, c, s), m],
                                                 out.loc[(pl, "cold", s), m])
                                   for pl, c, s in out.index]
    return out


def table6_as_temperatures(alpha_Br_ndfeb: float = -0.001) -> dict[str, float]:
    """Table 6's resistance and flux cases read as temperatures (deg C):
    Rs +20 % and -20 % as copper temperatures, psi_f -10 % as the
    temperature of this motor's SmCo5 magnets and of sintered NdFeB
    (``alpha_Br_ndfeb``, 1/K) on the dq plant (:mod:`spmsm.model.temperature`)."""
    return {"Rs +20 %": temperature.winding_temperature_for(1.2),
            "Rs -20 %": temperature.winding_temperature_for(0.8),
            "psi_f -10 %, SmCo5": temperature.magnet_temperature_for(0.9),
            "psi_f -10 %, NdFeB": temperature.magnet_temperature_for(0.9, alpha_Br_ndfeb)}


def fe_in_loop_study(params: Parameters, fe: FEParams | None = None,
                     skew_deg: float = SKEW_ONE_SLOT_PITCH_DEG) -> Mapping[str, object]:
    """Everything the chapter shows, in one cached call: ``table5``
    (:func:`table5_on_plants`), ``ranking`` (:func:`ranking_holds`),
    ``ripple`` (:func:`low_speed_ripple`), ``torque_per_ampere`` per FE
    plant, ``torque_ripple`` / ``cogging_pp_Nm`` per FE plant on the ripple
    map's positions (:func:`ripple_flux_map`: the skewed map's position
    dependence is the skew's remainder, which the Table 5 map's positions
    alias), and ``tuning`` (:func:`tuning_from_fe` on the unskewed map)."""
    maps = plant_maps(params, fe, skew_deg)
    t5 = table5_on_plants(params, fe, skew_deg)
    flat = ripple_flux_map(params, fe, skew_deg)          # positions that resolve the skew
    by_position = {"fe": flat, "fe_skewed": skewed_map(params, flat, skew_deg)}
    return {
        "table5": t5,
        "ranking": ranking_holds(t5),
        "ripple": low_speed_ripple(params, fe, skews_deg=(0.0, skew_deg)),
        "torque_per_ampere": {k: torque_per_ampere(params, v) for k, v in maps.items()
                              if v is not None},
        "torque_ripple": {k: map_torque_ripple(params, v) for k, v in by_position.items()},
        "cogging_pp_Nm": {k: cogging_pp(v) for k, v in by_position.items()},
        "tuning": tuning_from_fe(params, maps["fe"]),
    }
