"""Does the flux map's grid move the closed-loop results?  The grid density
is a choice, so it is stated and checked: doubling it must move the
closed-loop results below by less than :data:`CHANGE_LIMIT_PCT`.

The FE plant reads the flux maps of :func:`spmsm.fe.maps.flux_maps` by
interpolation (:mod:`spmsm.model.flux_map`: bilinear in the currents, linear
and periodic in the rotor position), so the grid's step is a modelling
error, O(h^2) for smooth maps.  Three grids of the same ranges are compared
(:mod:`spmsm.studies.map_grids` makes them):

* **default** -- the FE inputs' own grid (:class:`~spmsm.fe.parameters.FEParams`:
  7 i_d x 9 i_q x 24 positions over 60 deg electrical, 1512 solves);
* **doubled** -- 13 x 17 x 60 = 13 260 solves, computed once through the
  results cache (``cache.flux_maps``);
* **half** -- every other node of the default map (4 x 5 x 12), no FE
  solve: the converse check, and with the other two the order of
  convergence.

:func:`closed_loop_results` runs, on one unskewed map, what chapter 08b
shows (:mod:`spmsm.studies.fe_in_loop`): Table 5 on the FE plant without
and with skew, the low-speed ripple, the tuning from the FE inductances,
and the map's own numbers.  :func:`half_grid_check` compares half with
default (seconds); :func:`grid_convergence` compares all three on all but
the ripple (:data:`GRID_PARTS`), which has a check of its own on its own
map (:mod:`spmsm.studies.ripple_grid_check`).  :func:`largest_changes`
condenses either to one row per (result, metric, scheme);
:func:`axis_attribution` splits the doubled grid's change into its current
and its position part, and :func:`theta_interpolation_check` asks whether
the position part is the positions' or their linear interpolation's.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from spmsm.fe.parameters import FEParams
from spmsm.model.flux_map import FluxMap, flux_map_from_table, inductances
from spmsm.model.parameters import Parameters, ParameterError
from spmsm.model.rated import rated_iq
from spmsm.paper.compare import deviation_pct
from spmsm.sim.run import TABLE5_METRICS
from spmsm.studies import cache
from spmsm.studies import fe_in_loop as fl
from spmsm.studies import plant_maps
from spmsm.studies.map_grids import (doubled_grid, map_difference, shared_nodes, subsampled,
                                     theta_resampled)

CHANGE_LIMIT_PCT = 0.5
"""The bound on the relative change of a closed-loop result when the grid
is doubled, %."""

GRIDS = ("half", "default", "doubled")
"""The grids of :func:`grid_convergence`, coarse to fine."""

CLOSED_LOOP = ("table5", "ripple", "tuning")
"""The ``result`` groups of :func:`closed_loop_results` that are closed-loop
runs (the bound applies to these); ``map`` rows are the map's own numbers."""

PARTS = ("table5", "ripple", "tuning", "map")
"""The groups :func:`closed_loop_results` can run."""

GRID_PARTS = ("table5", "tuning", "map")
"""What :func:`grid_convergence` checks on the FE inputs' own grid; the
low-speed ripple runs on a map of its own positions
(:func:`~spmsm.studies.fe_in_loop.ripple_flux_map`) and has its own check,
:func:`~spmsm.studies.ripple_grid_check.ripple_grid_check`."""

RIPPLE_METRICS = ("pp_rpm", "rms_rpm")
"""The sizes of the low-speed ripple that are compared: peak to peak and rms
(:func:`~spmsm.studies.fe_in_loop.speed_ripple`)."""

RIPPLE_JUDGED = "rms_rpm"
"""The size of the ripple the grid check judges: the rms.  The p-p of a
ripple that the sampled speed loop folds onto other lines depends, at a
round speed, on their phase relation over the window (it moves by a few %
when the speed moves by 0.1 %); the rms adds their powers.  The p-p's
changes are given beside it."""

KEYS = ("result", "plant", "scheme", "case", "metric")
"""The columns that identify one number of :func:`closed_loop_results`."""


def default_and_half(params: Parameters, fe: FEParams | None = None
                     ) -> dict[str, FluxMap]:
    """``{"half": ..., "default": ...}``: ``fe``'s map (default
    :class:`FEParams`, through the results cache) and :func:`subsampled` of
    it."""
    flat = fl.fe_flux_map(params, fe)
    return {"half": subsampled(flat), "default": flat}


# -- what is compared --------------------------------------------------------------

def closed_loop_results(params: Parameters, flat: FluxMap,
                        skew_deg: float = fl.SKEW_ONE_SLOT_PITCH_DEG,
                        speeds_rpm: Sequence[float] = fl.LOW_SPEEDS_RPM,
                        inverters: Sequence[str] = ("average", "switching"),
                        parts: Sequence[str] = PARTS) -> pd.DataFrame:
    """The numbers chapter 08b shows, run on the unskewed map ``flat`` (and
    on it skewed by ``skew_deg`` deg mechanical), one row each, columns
    :data:`KEYS`, ``status`` and ``value``; ``parts`` which of the groups
    below (:data:`PARTS`):

    * ``table5``: :func:`~spmsm.studies.fe_in_loop.table5_on_plants` on the
      plants ``fe`` and ``fe_skewed``, per scheme, the five Table 5 metrics
      (s, %, r/min, s, A);
    * ``ripple``: :func:`~spmsm.studies.fe_in_loop.low_speed_ripple` (matched
      scheme) at ``speeds_rpm`` (r/min) under ``inverters``, the metrics
      :data:`RIPPLE_METRICS` (r/min), case ``"<n> r/min, <inverter>"``;
    * ``tuning``: :func:`~spmsm.studies.fe_in_loop.tuning_from_fe` on ``fe``,
      the five metrics, case the inductance tuned with;
    * ``map``: the maps' cogging p-p, torque ripple at the rated current
      (mean N m, p-p N m, %), position-mean torque at the current limit
      (N m) and the incremental Ld, Lq at the rated point (H); status ``-``.
    """
    rows: list[dict] = []

    def add(result, plant, scheme, case, metric, status, value):
        rows.append({"result": result, "plant": plant, "scheme": scheme, "case": case,
                     "metric": metric, "status": str(status), "value": float(value)})

    unknown = sorted(set(parts) - set(PARTS))
    if unknown:
        raise ParameterError(f"closed_loop_results: unknown part(s) {unknown}; "
                             f"choose from {', '.join(PARTS)}")
    if "table5" in parts:
        t5 = fl.table5_on_plants(params, skew_deg=skew_deg, flat=flat)
        for (plant, scheme), r in t5.drop(index="dq", level="plant").iterrows():
            for m in TABLE5_METRICS:
                add("table5", plant, scheme, "paper scenario", m, r["status"], r[m])
    if "ripple" in parts:
        rows += ripple_rows(fl.low_speed_ripple(params, speeds_rpm=speeds_rpm,
                                                skews_deg=(0.0, skew_deg), inverters=inverters,
                                                flat=flat))
    if "tuning" in parts:
        tun = fl.tuning_from_fe(params, flat)
        for (tuning, scheme), r in tun.iterrows():
            for m in TABLE5_METRICS:
                add("tuning", "fe", scheme, tuning, m, r["status"], r[m])
    maps = fl.plant_maps(params, skew_deg=skew_deg, flat=flat) if "map" in parts else {}
    for plant in [k for k in ("fe", "fe_skewed") if k in maps]:
        fmap = maps[plant]
        add("map", plant, "-", "i = 0", "cogging_pp_Nm", "-", fl.cogging_pp(fmap))
        tr = fl.map_torque_ripple(params, fmap)
        for m in ("T_mean_Nm", "T_pp_Nm", "ripple_pct"):
            add("map", plant, "-", "rated i_q", m, "-", tr[m])
        tpa = fl.torque_per_ampere(params, fmap)
        add("map", plant, "-", "i_q = iq_max", "T_fe_Nm", "-", tpa["T_fe_Nm"].iloc[-1])
        L = inductances(fmap, 0.0, rated_iq(params.motor))
        for m in ("Ld_inc", "Lq_inc"):
            add("map", plant, "-", "rated i_q", f"{m}_H", "-", L[m])
    return pd.DataFrame(rows)


def ripple_case(n_rpm: float, inverter: str) -> str:
    """The ``case`` label of a ripple run: ``"<n> r/min, <inverter>"``."""
    return f"{n_rpm:g} r/min, {inverter}"


def ripple_rows(rip: pd.DataFrame) -> list[dict]:
    """The rows of :func:`closed_loop_results`' ``ripple`` group from a frame
    of :func:`~spmsm.studies.fe_in_loop.low_speed_ripple`: one per run and
    metric of :data:`RIPPLE_METRICS`."""
    return [{"result": "ripple", "plant": "fe_skewed" if r["skew_deg"] else "fe",
             "scheme": "matched", "case": ripple_case(r["n_rpm"], r["inverter"]), "metric": m,
             "status": str(r["status"]), "value": float(r[m])}
            for _, r in rip.iterrows() for m in RIPPLE_METRICS]


def compare(results: Mapping[str, pd.DataFrame]) -> pd.DataFrame:
    """The frames of :func:`closed_loop_results` per grid (coarse to fine,
    names as keys) side by side: one row per number (:data:`KEYS`), a
    column of values and one of statuses (``status_<grid>``) per grid, and
    for each pair of neighbours ``change_pct_<coarse>_to_<fine>``, the
    relative change (fine - coarse) / |coarse| x 100 (NaN where a run has
    no value, e.g. unstable)."""
    names = list(results)
    wide = None
    for name, df in results.items():
        part = df.set_index(list(KEYS))[["value", "status"]].rename(
            columns={"value": name, "status": f"status_{name}"})
        wide = part if wide is None else wide.join(part, how="outer")
    wide = wide.reindex(pd.MultiIndex.from_frame(results[names[0]][list(KEYS)]))
    for a, b in zip(names, names[1:]):
        wide[f"change_pct_{a}_to_{b}"] = deviation_pct(wide[b], wide[a])
    return wide.reset_index()


def largest_changes(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per (``result``, ``metric``, ``scheme``) of a :func:`compare`
    frame: the largest |change| (%) of each ``change_pct_*`` column over the
    plants and cases (NaN-runs left out; ``runs`` how many had values), and
    for the closed-loop results (:data:`CLOSED_LOOP`) ``below_limit``:
    whether the finest pair's largest change is below
    :data:`CHANGE_LIMIT_PCT`."""
    cols = [c for c in frame.columns if c.startswith("change_pct_")]
    g = frame.groupby(["result", "metric", "scheme"], sort=False)
    out = g[cols].agg(lambda s: float(np.nanmax(np.abs(s))) if s.notna().any() else math.nan)
    out.columns = [f"max_abs_{c}" for c in cols]
    out["runs"] = g[cols[-1]].count()
    last = out[f"max_abs_{cols[-1]}"]
    closed = out.index.get_level_values("result").isin(CLOSED_LOOP)
    out["below_limit"] = pd.Series(np.where(closed, last < CHANGE_LIMIT_PCT, pd.NA),
                                   index=out.index, dtype="object")
    return out


# -- the checks ----------------------------------------------------------------------

def half_grid_check(params: Parameters, fe: FEParams | None = None,
                    skew_deg: float = fl.SKEW_ONE_SLOT_PITCH_DEG,
                    speeds_rpm: Sequence[float] = fl.LOW_SPEEDS_RPM,
                    inverters: Sequence[str] = ("average", "switching")) -> pd.DataFrame:
    """:func:`compare` of the half grid (:func:`subsampled`) and ``fe``'s
    own grid (the map through the results cache; no new FE solve): seconds
    once the map is there.  ``attrs``: the grid shapes and
    :func:`map_difference` of half against default."""
    maps = default_and_half(params, fe)
    out = compare({k: closed_loop_results(params, v, skew_deg, speeds_rpm, inverters)
                   for k, v in maps.items()})
    out.attrs = {"shapes": {k: tuple(v.shape) for k, v in maps.items()},
                 "map_difference": {"half_to_default": map_difference(maps["half"],
                                                                      maps["default"])}}
    return out


def grid_convergence(params: Parameters, fe: FEParams | None = None,
                     skew_deg: float = fl.SKEW_ONE_SLOT_PITCH_DEG,
                     fine: FEParams | None = None,
                     speeds_rpm: Sequence[float] = fl.LOW_SPEEDS_RPM,
                     inverters: Sequence[str] = ("average", "switching"),
                     workers: int | None = None) -> pd.DataFrame:
    """:func:`compare` of the three grids :data:`GRIDS`: half
    (:func:`subsampled`), ``fe``'s own (default :class:`FEParams`) and the
    finer grid ``fine`` (default :func:`doubled_grid` of ``fe``; its FE maps
    through ``cache.flux_maps``: for the default about 8.8 x the default's
    solves, 10-30 min on 2 cores the first time; ``workers`` its
    processes, result-neutral); ``speeds_rpm``, ``inverters`` those of the
    ripple runs (:func:`closed_loop_results`).  Columns of :func:`compare`
    (``change_pct_half_to_default``, ``change_pct_default_to_doubled``);
    ``attrs``: ``shapes`` per grid, ``map_difference`` (half against
    default, default against doubled), ``shared_nodes`` (default against
    doubled), ``doubled_fe_s`` the doubled maps' FE time (s, as measured
    when they were computed) and ``doubled_solves``."""
    fe = FEParams() if fe is None else fe
    maps = default_and_half(params, fe)
    data = cache.flux_maps(plant_maps.map_inputs(params),
                           doubled_grid(fe) if fine is None else fine,
                           workers=workers)
    maps["doubled"] = flux_map_from_table(data.table())
    out = compare({k: closed_loop_results(params, maps[k], skew_deg, speeds_rpm, inverters,
                                          parts=GRID_PARTS)
                   for k in GRIDS})
    out.attrs = {"shapes": {k: tuple(maps[k].shape) for k in GRIDS},
                 "map_difference": {
                     "half_to_default": map_difference(maps["half"], maps["default"]),
                     "default_to_doubled": map_difference(maps["default"], maps["doubled"])},
                 "shared_nodes": shared_nodes(maps["default"], maps["doubled"]),
                 "doubled_fe_s": float(data.timing["total_s"]),
                 "doubled_solves": int(data.solver["solves"])}
    return out


def axis_attribution(params: Parameters, fe: FEParams | None = None,
                     skew_deg: float = fl.SKEW_ONE_SLOT_PITCH_DEG,
                     speeds_rpm: Sequence[float] = fl.LOW_SPEEDS_RPM,
                     inverters: Sequence[str] = ("average", "switching")) -> pd.DataFrame:
    """Which axis of the grid moves the results: the doubled map
    (:func:`doubled_grid`, through the results cache; computed there if it
    is not yet: 10-30 min) against itself with every other current
    node (``currents_halved``: the default's 7 x 9 currents, the doubled
    positions), with every other position (``positions_halved``), and
    against ``fe``'s own grid (``default``).  :data:`KEYS`, a value column
    per map and ``change_pct_<variant>``, that variant's change relative to
    the doubled map, (doubled - variant) / |variant| x 100 (the sign
    of :func:`compare`)."""
    fe = FEParams() if fe is None else fe
    fine = flux_map_from_table(
        cache.flux_maps(plant_maps.map_inputs(params), doubled_grid(fe)).table())
    variants = {"default": fl.fe_flux_map(params, fe),
                "currents_halved": subsampled(fine, (2, 2, 1)),
                "positions_halved": subsampled(fine, (1, 1, 2)), "doubled": fine}
    wide = compare({k: closed_loop_results(params, v, skew_deg, speeds_rpm, inverters)
                    for k, v in variants.items()})
    wide = wide[[*KEYS, *variants, *(f"status_{k}" for k in variants)]].copy()
    for k in list(variants)[:-1]:
        wide[f"change_pct_{k}"] = deviation_pct(wide["doubled"], wide[k])
    wide.attrs = {"shapes": {k: tuple(v.shape) for k, v in variants.items()}}
    return wide


THETA_RESAMPLED = 120
"""Positions of :func:`theta_interpolation_check`'s resampled default map
(one per rotor step: 0.5 deg electrical)."""


def theta_interpolation_check(params: Parameters, fe: FEParams | None = None,
                              n_theta: int = THETA_RESAMPLED,
                              skew_deg: float = fl.SKEW_ONE_SLOT_PITCH_DEG,
                              speeds_rpm: Sequence[float] = fl.LOW_SPEEDS_RPM,
                              inverters: Sequence[str] = ("average", "switching"),
                              ) -> pd.DataFrame:
    """Is it the positions or their linear interpolation?  :func:`compare`
    of ``linear`` (``fe``'s map as the plant reads it), ``band_limited``
    (:func:`theta_resampled` to ``n_theta`` positions: the same FE solves)
    and ``doubled_band_limited`` (:func:`doubled_grid`'s maps, through the
    results cache, resampled to 2 ``n_theta``: the reference).
    ``change_pct_band_limited_to_doubled_band_limited`` is the grid check
    with band-limited reading in theta.  A few minutes (the inverse maps of
    120 and 240 positions) once the doubled maps are stored."""
    fe = FEParams() if fe is None else fe
    flat = fl.fe_flux_map(params, fe)
    fine = flux_map_from_table(
        cache.flux_maps(plant_maps.map_inputs(params), doubled_grid(fe)).table())
    maps = {"linear": flat, "band_limited": theta_resampled(flat, n_theta),
            "doubled_band_limited": theta_resampled(fine, 2 * n_theta)}
    out = compare({k: closed_loop_results(params, v, skew_deg, speeds_rpm, inverters)
                   for k, v in maps.items()})
    out.attrs = {"shapes": {k: tuple(v.shape) for k, v in maps.items()}}
    return out


__all__ = ["CHANGE_LIMIT_PCT", "GRIDS", "CLOSED_LOOP", "PARTS", "GRID_PARTS", "KEYS",
           "RIPPLE_METRICS", "RIPPLE_JUDGED", "ripple_case", "ripple_rows",
           "default_and_half", "closed_loop_results", "compare", "largest_changes",
           "half_grid_check", "grid_convergence", "axis_attribution", "THETA_RESAMPLED",
           "theta_interpolation_check"]
