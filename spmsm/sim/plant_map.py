"""The flux map a run with ``plant=fe`` steps through: given to the run, or
read once per file version from the folder of the parameter ``fe_maps``,
checked to cover the current limit and to hold the magnets' temperature;
and the map's grid as the kernel's configuration reads it."""

from __future__ import annotations

import functools
from pathlib import Path

from spmsm.model.flux_map import FluxMap
from spmsm.model.flux_map_files import read_flux_map, recorded_magnet_temperature
from spmsm.model.flux_map_inverse import InverseMap
from spmsm.model.parameters import ParameterError, Parameters
from spmsm.model.temperature import T_REF_C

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


def fe_config(inverse: InverseMap | None) -> dict[str, float]:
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


__all__ = ["resolve_flux_map", "check_magnet_temperature", "fe_config"]
