"""Does the flux map's grid move the closed-loop results?  (Issue 15,
section 1: "You choose the grid density.  State it, and show that doubling
it moves the closed-loop results below by < 0.5 %.")

The FE plant reads the flux maps of :func:`spmsm.fe.maps.flux_maps` by
interpolation (:mod:`spmsm.model.flux_map`: bilinear in the currents, linear
and periodic in the rotor position), so the grid's step is a modelling
error, O(h^2) for smooth maps.  Three grids of the same ranges are compared:

* **default** -- the FE inputs' own grid (:class:`~spmsm.fe.parameters.FEParams`:
  7 i_d x 9 i_q x 24 positions over 60 deg electrical, 1512 solves);
* **doubled** -- :func:`doubled_grid`: each current axis with the
  midpoints inserted (2 n - 1 values: 13 x 17, the default a subset) and at
  least twice the positions, on whole rotor steps (the smallest divisor of
  ``band_steps / 3`` that is >= 2 n_theta: 60 for the default's 120 steps,
  since 48 would put positions between steps); 13 x 17 x 60 = 13 260 solves,
  computed once through the results cache (``cache.flux_maps``);
* **half** -- :func:`subsampled`: every other node of the default map along
  each axis (4 x 5 x 12), no FE solve: the converse check, and with the
  other two the order of convergence.

:func:`closed_loop_results` runs, on one unskewed map, what chapter 08b
shows (:mod:`spmsm.studies.fe_in_loop`): Table 5 (three schemes, five
metrics) on the FE plant without and with skew, the low-speed ripple
(50/100/300 r/min, average and switching inverter, without and with skew),
the tuning from the FE inductances, and the map's own numbers (cogging,
torque ripple, torque at the current limit, incremental inductances).
:func:`half_grid_check` compares half with default (seconds, live);
:func:`grid_convergence` compares all three on all but the ripple
(:data:`GRID_PARTS`; the doubled maps are about 7 min of FE the first time
on 2 cores; ``cache.fe_map_convergence``; its ``attrs['doubled_fe_s']`` is
the time measured).

The low-speed ripple runs on a map of its own positions
(:func:`~spmsm.studies.fe_in_loop.ripple_flux_map`, 7 x 9 x 60 for the
paper's motor: with skew the ripple is the cogging's remainder, which 24
positions alias), and :func:`ripple_grid_check` checks it the same way
against its own doubled grid (13 x 17 x 120, every FE rotor step), with
each run's own sensitivity to a 0.1 % change of speed beside it
(:func:`ripple_conditioning`, :func:`judge_ripple`): a size that moves by
more than :data:`CHANGE_LIMIT_PCT` under that change is irregular, and no
grid can show the bound on it.
:func:`largest_changes` condenses either to one row per (result, metric,
scheme) against :data:`CHANGE_LIMIT_PCT`; :func:`axis_attribution` splits
the doubled grid's change into its current and its position part, and
:func:`theta_interpolation_check` asks whether the position part is the
positions' or their linear interpolation's (:func:`theta_resampled`).
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from spmsm.fe.parameters import FEParams
from spmsm.model.flux_map import (FluxMap, check_invertible, flux_map_from_table, forward,
                                  inductances)
from spmsm.model.parameters import Parameters, ParameterError
from spmsm.model.rated import rated_iq
from spmsm.paper.compare import deviation_pct
from spmsm.sim.run import TABLE5_METRICS
from spmsm.studies import cache
from spmsm.studies import fe_in_loop as fl
from spmsm.studies import plant_maps

CHANGE_LIMIT_PCT = 0.5
"""Issue 15's bound on the relative change of a closed-loop result when the
grid is doubled, %."""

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
:func:`ripple_grid_check`."""

RIPPLE_METRICS = ("pp_rpm", "rms_rpm")
"""The sizes of the low-speed ripple that are compared: peak to peak and rms
(:func:`~spmsm.studies.fe_in_loop.speed_ripple`)."""

RIPPLE_JUDGED = "rms_rpm"
"""The size of the ripple the grid check judges: the rms.  The p-p of a
ripple that the sampled speed loop folds onto other lines depends, at a
round speed, on their phase relation over the window (it moves by a few %
when the speed moves by 0.1 %); the rms adds their powers.  The p-p's
changes are given beside it."""

DQ_RIPPLE_FLOOR_RPM = 1e-9
"""A dq-plant ripple below this (r/min) is rounding (the average inverter's):
its relative spread is left out (NaN)."""

CONDITIONING_REL = 1e-3
"""The relative change of the speed reference with which
:func:`ripple_grid_check` probes each ripple run's own sensitivity: a
result that moves by more than :data:`CHANGE_LIMIT_PCT` when the speed
moves by 0.1 % cannot show a grid change below that limit, whatever the
grid."""

KEYS = ("result", "plant", "scheme", "case", "metric")
"""The columns that identify one number of :func:`closed_loop_results`."""


# -- the grids ---------------------------------------------------------------------

def doubled_grid(fe: FEParams) -> FEParams:
    """``fe`` with its flux-map grid at twice the density over the same
    ranges: ``2 n - 1`` values of i_d and of i_q (the midpoints inserted, so
    ``fe``'s grid is a subset) and the smallest number of positions >= 2
    ``map_n_theta`` that divides ``band_steps / 3`` (the rotor steps in 60 deg
    electrical; :meth:`FEParams.check_maps`).  Default: 13 x 17 x 60."""
    steps_60 = fe.band_steps // 3
    n_theta = next(n for n in range(2 * fe.map_n_theta, steps_60 + 1) if steps_60 % n == 0) \
        if 2 * fe.map_n_theta <= steps_60 else None
    if n_theta is None:
        raise ParameterError(f"cannot double map_n_theta = {fe.map_n_theta}: there are only "
                             f"{steps_60} rotor steps in 60 electrical degrees")
    return fe.updated(map_n_id=2 * fe.map_n_id - 1, map_n_iq=2 * fe.map_n_iq - 1,
                      map_n_theta=n_theta)


def half_steps(fmap: FluxMap) -> tuple[int, int, int]:
    """The sub-sampling steps of :func:`subsampled` for ``fmap``: 2 along a
    current axis of odd length (both ends kept) and along theta when
    n_theta is even (periodic), 1 (the axis kept whole) otherwise."""
    n_id, n_iq, n_th = fmap.shape
    return (2 if n_id % 2 and n_id >= 3 else 1, 2 if n_iq % 2 and n_iq >= 3 else 1,
            2 if n_th % 2 == 0 and n_th >= 2 else 1)


def subsampled(fmap: FluxMap, steps: Sequence[int] | None = None) -> FluxMap:
    """``fmap`` on every ``steps[k]``-th node along axis k (i_d, i_q, theta;
    default :func:`half_steps`): the same ranges and period, a coarser grid,
    the values the nodes kept had (no FE solve).  A current axis must keep
    both its ends ((n - 1) divisible by the step), theta a whole number of
    steps per period (n divisible).  Checked invertible like every map."""
    sd, sq, st = half_steps(fmap) if steps is None else (int(s) for s in steps)
    n_id, n_iq, n_th = fmap.shape
    for name, n, s, rule in (("i_d", n_id - 1, sd, "n - 1"), ("i_q", n_iq - 1, sq, "n - 1"),
                             ("theta", n_th, st, "n")):
        if s < 1 or n % s:
            raise ParameterError(f"cannot sub-sample the {name} axis of a {fmap.shape} map by "
                                 f"{s}: {rule} = {n} must be a multiple of it")
    idx = np.ix_(np.arange(0, n_id, sd), np.arange(0, n_iq, sq), np.arange(0, n_th, st))
    out = FluxMap(fmap.id_A[::sd].copy(), fmap.iq_A[::sq].copy(), fmap.theta_e_deg[::st].copy(),
                  np.ascontiguousarray(fmap.psi_d_Wb[idx]),
                  np.ascontiguousarray(fmap.psi_q_Wb[idx]),
                  np.ascontiguousarray(fmap.T_Nm[idx]), fmap.period_deg)
    check_invertible(out)
    return out


def map_difference(coarse: FluxMap, fine: FluxMap) -> dict[str, float]:
    """The largest difference between ``coarse``'s interpolant and ``fine``
    at ``fine``'s nodes: ``psi_d_Wb``, ``psi_q_Wb`` (Wb), ``T_Nm`` (N m),
    and each relative to ``fine``'s range of that quantity (``*_rel``, 1).
    For a map sub-sampled from ``fine`` it is ``coarse``'s interpolation
    error; against a finer FE map, an estimate of it."""
    I, Q, TH = np.meshgrid(fine.id_A, fine.iq_A, fine.theta_e_deg, indexing="ij")
    out = {}
    for name, got, want in zip(("psi_d_Wb", "psi_q_Wb", "T_Nm"), forward(coarse, I, Q, TH),
                               (fine.psi_d_Wb, fine.psi_q_Wb, fine.T_Nm)):
        err = float(np.max(np.abs(got - want)))
        out[name] = err
        out[f"{name}_rel"] = err / float(np.ptp(want))
    return out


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


def shared_nodes(coarse: FluxMap, fine: FluxMap) -> dict[str, float]:
    """The nodes two FE maps of the same model share (equal currents and
    positions, to 1e-9 of each axis' span): ``nodes`` how many, and the
    largest difference of psi_d, psi_q (Wb) and T (N m) there, relative to
    ``fine``'s range (``*_rel``).  Solved from other warm starts, they agree
    to the Newton tolerance: the check that the finer grid is the same
    model, only sampled more densely."""
    picks = []
    for a, b in ((coarse.id_A, fine.id_A), (coarse.iq_A, fine.iq_A),
                 (coarse.theta_e_deg, fine.theta_e_deg)):
        tol = 1e-9 * max(float(np.ptp(b)), 1.0)
        ia, ib = np.nonzero(np.abs(a[:, None] - b[None, :]) <= tol)
        picks.append((ia, ib))
    ca = np.ix_(*(p[0] for p in picks))
    fb = np.ix_(*(p[1] for p in picks))
    out: dict[str, float] = {"nodes": int(np.prod([len(p[0]) for p in picks]))}
    for name in ("psi_d_Wb", "psi_q_Wb", "T_Nm"):
        x, y = getattr(coarse, name)[ca], getattr(fine, name)[fb]
        out[f"{name}_rel"] = (float(np.max(np.abs(x - y)) / np.ptp(getattr(fine, name)))
                              if x.size else math.nan)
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


def ripple_grid_check(params: Parameters, fe: FEParams | None = None,
                      skew_deg: float = fl.SKEW_ONE_SLOT_PITCH_DEG,
                      speeds_rpm: Sequence[float] = fl.LOW_SPEEDS_RPM,
                      inverters: Sequence[str] = ("average", "switching"),
                      workers: int | None = None) -> pd.DataFrame:
    """The grid check of the low-speed ripple, on the map it runs on
    (:func:`~spmsm.studies.fe_in_loop.ripple_flux_map`: ``fe``'s currents,
    :func:`~spmsm.studies.fe_in_loop.ripple_positions` positions; 7 x 9 x 60
    for the paper's motor): :func:`compare` of its half (:func:`subsampled`),
    itself and its :func:`doubled_grid` (13 x 17 x 120, every FE rotor step;
    through the results cache, 12.5 min of FE on 2 cores the first time)
    on the ripple runs, one row per (plant, case, metric: p-p and rms),
    plus the run's own sensitivity on the map itself:

    * ``conditioning_pct`` -- the largest |change| (%) of the ripple when
      the speed reference moves by +-:data:`CONDITIONING_REL`;
    * ``dq_conditioning_pct`` -- the same of the dq plant's ripple in the
      same runs (the dq plant has no map: its spread is the run's own);
    * ``regular`` -- ``conditioning_pct`` below :data:`CHANGE_LIMIT_PCT`;
    * ``below_limit`` -- for a regular run's :data:`RIPPLE_JUDGED` (rms),
      whether the change from this map to the doubled one is below
      :data:`CHANGE_LIMIT_PCT`; NA for the p-p and for an irregular run (no
      grid can show that bound on a number that moves by more when the
      speed moves by 0.1 %).

    ``attrs``: ``shapes``, ``map_difference`` (this map against the doubled
    one), ``shared_nodes``, ``doubled_fe_s``, ``doubled_solves``."""
    fe = FEParams() if fe is None else fe
    n_theta = fl.ripple_positions(fe, params.motor.p, skew_deg)
    own = fe.updated(map_n_theta=n_theta)
    base = fl.ripple_flux_map(params, fe, skew_deg)
    data = cache.flux_maps(plant_maps.map_inputs(params), doubled_grid(own), workers=workers)
    maps = {"half": subsampled(base), "default": base,
            "doubled": flux_map_from_table(data.table())}
    nominal = fl.low_speed_ripple(params, speeds_rpm=speeds_rpm, skews_deg=(0.0, skew_deg),
                                  inverters=inverters, flat=base)
    results = {k: closed_loop_results(params, v, skew_deg, speeds_rpm, inverters,
                                      parts=("ripple",))
               for k, v in maps.items() if k != "default"}
    results["default"] = pd.DataFrame(ripple_rows(nominal))       # the same runs, once
    out = compare({k: results[k] for k in maps})
    moved = [fl.low_speed_ripple(params, speeds_rpm=[n * (1 + e) for n in speeds_rpm],
                                 skews_deg=(0.0, skew_deg), inverters=inverters, flat=base)
             for e in (-CONDITIONING_REL, CONDITIONING_REL)]
    out = judge_ripple(out.join(ripple_conditioning(nominal, moved),
                                on=["plant", "case", "metric"]))
    out.attrs = {"shapes": {k: tuple(v.shape) for k, v in maps.items()},
                 "map_difference": {"default_to_doubled": map_difference(base, maps["doubled"])},
                 "shared_nodes": shared_nodes(base, maps["doubled"]),
                 "doubled_fe_s": float(data.timing["total_s"]),
                 "doubled_solves": int(data.solver["solves"])}
    return out


def ripple_conditioning(nominal: pd.DataFrame, moved: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """Each ripple run's own sensitivity: ``nominal`` a frame of
    :func:`~spmsm.studies.fe_in_loop.low_speed_ripple`, ``moved`` the same
    runs (same order) with the speed reference moved a little.  One row per
    (``plant``, ``case``, ``metric``) as :func:`closed_loop_results` names
    them (``metric`` of :data:`RIPPLE_METRICS`), with ``conditioning_pct``
    and ``dq_conditioning_pct``: the largest |change| (%) of the FE plant's
    and of the dq plant's ripple over ``moved`` (NaN where the dq ripple is
    below :data:`DQ_RIPPLE_FLOOR_RPM`)."""
    plant = np.where(nominal["skew_deg"].to_numpy() > 0, "fe_skewed", "fe")
    case = [ripple_case(n, i) for n, i in zip(nominal["n_rpm"], nominal["inverter"])]
    parts = []
    for metric in RIPPLE_METRICS:
        part = pd.DataFrame({"plant": plant, "case": case, "metric": metric})
        for col, name in ((metric, "conditioning_pct"), (f"dq_{metric}", "dq_conditioning_pct")):
            ref = nominal[col].to_numpy(float)
            spread = np.max([np.abs(deviation_pct(m[col].to_numpy(float), ref)) for m in moved],
                            axis=0)
            if col.startswith("dq_"):
                spread = np.where(ref < DQ_RIPPLE_FLOOR_RPM, np.nan, spread)
            part[name] = spread
        parts.append(part)
    return pd.concat(parts).set_index(["plant", "case", "metric"])


def judge_ripple(frame: pd.DataFrame) -> pd.DataFrame:
    """``frame`` (a :func:`compare` frame of ripple runs with ``metric`` and
    ``conditioning_pct``) with ``regular`` (the size's own sensitivity below
    :data:`CHANGE_LIMIT_PCT`) and ``below_limit``: for a regular row of
    :data:`RIPPLE_JUDGED`, whether ``change_pct_default_to_doubled`` is
    below the limit; NA for the other metric and for an irregular run."""
    out = frame.copy()
    out["regular"] = out["conditioning_pct"] < CHANGE_LIMIT_PCT
    change = out["change_pct_default_to_doubled"].abs()
    judged = out["regular"] & (out["metric"] == RIPPLE_JUDGED)
    out["below_limit"] = pd.Series(np.where(judged, change < CHANGE_LIMIT_PCT, pd.NA),
                                   index=out.index, dtype="object")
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


def theta_resampled(fmap: FluxMap, n_theta: int) -> FluxMap:
    """``fmap`` resampled band-limited in theta: at each current node the
    psi_d, psi_q and T over one period are the trigonometric interpolant of
    the ``fmap.shape[2]`` positions (FFT, zero-padded spectrum:
    :func:`scipy.signal.resample`), evaluated at ``n_theta`` positions over
    the same period, from the same first one.  With ``n_theta`` a multiple
    of the map's, the map's own positions keep their values (to rounding);
    the plant then interpolates linearly between closer positions, which
    approximates trigonometric interpolation of the FE samples.  An
    experiment of this study (the plant does not do it): what the FE
    positions already hold, read without the linear interpolation's error."""
    from scipy.signal import resample

    n0 = fmap.shape[2]
    if n_theta < n0:
        raise ParameterError(f"theta_resampled: n_theta = {n_theta} below the map's {n0}")
    th = fmap.theta_e_deg[0] + np.arange(n_theta) * (fmap.period_deg / n_theta)
    r = [np.ascontiguousarray(resample(a, n_theta, axis=2))
         for a in (fmap.psi_d_Wb, fmap.psi_q_Wb, fmap.T_Nm)]
    out = FluxMap(fmap.id_A, fmap.iq_A, th, *r, fmap.period_deg)
    check_invertible(out)
    return out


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


__all__ = ["CHANGE_LIMIT_PCT", "GRIDS", "CLOSED_LOOP", "PARTS", "GRID_PARTS", "CONDITIONING_REL",
           "KEYS", "RIPPLE_METRICS", "RIPPLE_JUDGED", "DQ_RIPPLE_FLOOR_RPM", "ripple_case", "ripple_rows", "ripple_grid_check", "ripple_conditioning", "judge_ripple", "doubled_grid", "half_steps",
           "subsampled", "map_difference", "default_and_half", "closed_loop_results",
           "compare", "largest_changes", "half_grid_check", "shared_nodes",
           "grid_convergence", "axis_attribution", "theta_resampled", "THETA_RESAMPLED",
           "theta_interpolation_check"]
