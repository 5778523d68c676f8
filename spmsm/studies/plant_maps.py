"""The flux maps of ``plant=fe`` when the parameter ``fe_maps`` is left unset:
the finite-element model's own, solved once per set of FE inputs and kept
in the results cache.

The simulation layer (:func:`spmsm.sim.plant_map.resolve_flux_map`) needs a map or
a folder; the finite-element model sits beside it, not below it.  So the
entry points resolve an unset ``fe_maps`` here, above both: the command
line (:mod:`spmsm.cli`), the public :func:`simulate` and
:func:`simulate_batch` of ``import spmsm``, and the book's build with a
user's parameter file (:func:`spmsm.report.book.read_parameters`).

* :func:`fe_flux_map` -- the FE model's map for a motor, as the kernel reads it;
* :func:`maps_folder` -- the same map written once as a ``fe-maps`` folder
  (``flux_map.csv``, ``fe_maps.json``) under the cache folder, named by its
  content;
* :func:`with_fe_maps` -- ``params`` with ``fe_maps`` set to that folder when
  ``plant=fe`` leaves it unset, and with ``tuning_inductance=fe`` resolved
  (:func:`with_fe_tuning`: the controller's Ld, Lq from the map).

The map depends only on the motor's values (``p`` and ``psi_f`` for the
turns calibration, ``iq_max`` for the grid), the magnets' temperature and
the FE inputs; :func:`map_inputs` keeps only those, so that runs at other
speeds, loads or gains share one map.
"""

from __future__ import annotations

import functools
from dataclasses import fields
from pathlib import Path
from typing import Callable, Sequence

import pandas as pd
from joblib import hash as joblib_hash

from spmsm.control.tuning import Gains
from spmsm.fe.maps import FluxMapData, write_maps
from spmsm.fe.parameters import FEParams
from spmsm.base.caching import cache_root
from spmsm.model.flux_map import FluxMap, flux_map_from_table, inductances
from spmsm.model.parameters import PAPER, Motor, Parameters, from_flat
from spmsm.model.rated import rated_iq
from spmsm.sim import batch as sim_batch
from spmsm.sim import run as sim_run
from spmsm.studies import cache

MAPS_DIR = "flux_maps"
"""Folder of :func:`maps_folder`'s maps under :func:`spmsm.base.caching.cache_root`."""


def map_inputs(params: Parameters) -> Parameters:
    """The paper's parameters with only what a flux map depends on taken
    from ``params``: the motor values it sets and the magnets' ``T_magnet_C``
    and ``alpha_Br`` (a value derived from the motor, such as ``iq_max``,
    stays derived, so ``map_inputs(PAPER) == PAPER``)."""
    motor = {f.name for f in fields(Motor)} | {"T_magnet_C", "alpha_Br"}
    return from_flat({k: v for k, v in params.explicit().items() if k in motor})


def fe_map_data(params: Parameters, fe: FEParams | None = None,
                note: Callable[[str], None] | None = None) -> FluxMapData:
    """The FE model ``fe``'s flux maps (default :class:`FEParams`) for
    ``params``' motor and magnet temperature, through the results cache
    (:func:`spmsm.fe.maps.flux_maps`; about 1.5 min on two cores the first
    time, then a load).  ``note`` is told one line before the maps are
    solved (not when they are loaded).  A motor the FE model cannot build is
    a one-line ParameterError before anything is meshed."""
    fe = FEParams() if fe is None else fe
    inputs = map_inputs(params)
    if note is not None and not cache.flux_maps.in_cache(inputs, fe):
        fe.check(inputs.motor.p)
        fe.check_maps(inputs.motor.p)
        note("plant=fe: solving the FE model's flux maps for this motor (once per set of "
             "FE inputs, then cached; about 1.5 min)")
    return cache.flux_maps(inputs, fe)


def fe_flux_map(params: Parameters, fe: FEParams | None = None) -> FluxMap:
    """:func:`fe_map_data` as the kernel's :class:`~spmsm.model.flux_map.FluxMap`,
    one object per set of map inputs for the process (:func:`_process_map`),
    so that what the simulation keeps per map (its inverse, the forced-ripple
    bounds, the field-weakening table and load limits) is made once, not at
    every call."""
    return _process_map(map_inputs(params), FEParams() if fe is None else fe)


@functools.lru_cache(maxsize=4)
def _process_map(inputs: Parameters, fe: FEParams) -> FluxMap:
    return flux_map_from_table(fe_map_data(inputs, fe).table())


def maps_folder(params: Parameters, fe: FEParams | None = None,
                note: Callable[[str], None] | None = None) -> Path:
    """A ``fe-maps`` folder of :func:`fe_map_data`, written once (atomically)
    under ``cache_root()/flux_maps/``, its name the hash of the map's table
    and inputs, so that the same maps always have the same folder."""
    data = fe_map_data(params, fe, note)
    key = joblib_hash((data.table(), data.inputs, data.skew))   # the timings left out
    folder = cache_root() / MAPS_DIR / str(key)
    if not (folder / "flux_map.csv").is_file():
        folder.parent.mkdir(parents=True, exist_ok=True)
        write_maps(data, folder)
    return folder


def fe_tuning_inductances(params: Parameters, flux_map: FluxMap) -> tuple[float, float]:
    """``(Ld, Lq)`` H that ``tuning_inductance=fe`` tunes with: the map's
    position-mean incremental inductances at the rated point, i_d = 0 and
    i_q = T_N / K_t (Eq. 1, 11; :func:`spmsm.model.flux_map.inductances`)."""
    L = inductances(flux_map, 0.0, rated_iq(params.motor))
    return L["Ld_inc"], L["Lq_inc"]


def with_fe_tuning(params: Parameters, flux_map: FluxMap | None = None) -> Parameters:
    """``params`` as given, unless ``tuning_inductance=fe``: then with Ld and
    Lq the :func:`fe_tuning_inductances` of ``flux_map`` (else of the
    ``fe_maps`` folder) and ``tuning_inductance`` ``control``, so that the
    parameters state the inductances the controller uses."""
    if params.plant.tuning_inductance != "fe":
        return params
    Ld, Lq = fe_tuning_inductances(params, sim_run.resolve_flux_map(params, flux_map))
    return params.updated({"Ld": Ld, "Lq": Lq, "tuning_inductance": "control"})


def with_fe_maps(params: Parameters, fe: FEParams | None = None,
                 note: Callable[[str], None] | None = None) -> Parameters:
    """``params`` as given, unless ``plant=fe``: then with ``fe_maps`` the
    folder of the FE model's maps (:func:`maps_folder`; ``note`` as
    :func:`fe_map_data` takes it) where it is unset, and the controller's
    inductances from the map where ``tuning_inductance=fe``
    (:func:`with_fe_tuning`)."""
    if not params.plant.fe:
        return params
    if params.plant.fe_maps is None:
        params = params.updated({"fe_maps": str(maps_folder(params, fe, note))})
    return with_fe_tuning(params)


def simulate(params: Parameters = PAPER, gains: Gains | None = None,
             perturb: sim_run.Perturbation | None = None, flux_map: FluxMap | None = None,
             fe: FEParams | None = None) -> sim_run.Run:
    """:func:`spmsm.sim.run.simulate`, with the FE model's maps (``fe``:
    its inputs, default :class:`FEParams`) when ``plant=fe`` gives neither
    ``fe_maps`` nor ``flux_map``."""
    if flux_map is None and params.plant.fe and params.plant.fe_maps is None:
        flux_map = fe_flux_map(params, fe)
    params = with_fe_tuning(params, flux_map)
    return sim_run.simulate(params, gains, perturb, flux_map)


def simulate_batch(params: Parameters, gains: Sequence[Gains],
                   perturbs: Sequence[sim_run.Perturbation | None] | None = None,
                   flux_map: FluxMap | None = None, fe: FEParams | None = None,
                   **scale) -> pd.DataFrame:
    """:func:`spmsm.sim.batch.simulate_batch`, with the FE model's maps as
    :func:`simulate` takes them."""
    if flux_map is None and params.plant.fe and params.plant.fe_maps is None:
        flux_map = fe_flux_map(params, fe)
    params = with_fe_tuning(params, flux_map)
    return sim_batch.simulate_batch(params, gains, perturbs, flux_map, **scale)


simulate.__doc__ = (simulate.__doc__ or "") + "\n\n" + (sim_run.simulate.__doc__ or "")
simulate_batch.__doc__ = (simulate_batch.__doc__ or "") + "\n\n" + (
    sim_batch.simulate_batch.__doc__ or "")

__all__ = ["map_inputs", "fe_map_data", "fe_flux_map", "maps_folder", "with_fe_maps",
           "fe_tuning_inductances", "with_fe_tuning",
           "simulate", "simulate_batch"]
