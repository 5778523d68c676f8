"""A flux map's files: ``flux_map.csv`` and ``fe_maps.json`` in a maps folder.

``python -m spmsm fe-maps --out DIR`` writes them; ``plant=fe`` with
``fe_maps: DIR`` reads them.  The table's columns are
:data:`spmsm.model.flux_map.COLUMNS`, one row per grid point, sorted
id-major, then iq, then theta; every reading error is a one-line
:class:`~spmsm.base.values.ParameterError` naming the file.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from spmsm.model.flux_map import COLUMNS, FluxMap, flux_map_from_table, flux_map_table
from spmsm.base.values import ParameterError

FLUX_MAP_FILE = "flux_map.csv"
"""The map's file in a maps folder (written by ``python -m spmsm fe-maps``)."""
MAP_INFO_FILE = "fe_maps.json"
"""The map's description beside it (grid, turns, skew, every input, times)."""


def read_flux_map(folder: str | os.PathLike, iq_max: float | None = None) -> FluxMap:
    """The map of ``folder``/:data:`FLUX_MAP_FILE`, checked
    (:func:`flux_map_from_table`; with ``iq_max``, A, also
    :meth:`FluxMap.check_covers`).  A missing folder or file, other columns,
    text that is not a number: a one-line :class:`ParameterError`."""
    path = Path(folder).expanduser()
    if not path.is_dir():
        raise ParameterError(f"parameter 'fe_maps': no folder '{folder}'")
    csv = path / FLUX_MAP_FILE
    if not csv.is_file():
        raise ParameterError(f"parameter 'fe_maps': no {FLUX_MAP_FILE} in '{folder}'")
    with open(csv, encoding="utf-8") as fh:
        header = fh.readline().strip()
        if tuple(h.strip() for h in header.split(",")) != COLUMNS:
            raise ParameterError(f"{csv}: the columns must be exactly {','.join(COLUMNS)} "
                                 f"(got {header[:120]})")
        try:
            table = np.loadtxt(fh, delimiter=",", ndmin=2)
        except ValueError as exc:
            raise ParameterError(f"{csv}: not a table of numbers "
                                 f"({str(exc).splitlines()[0][:120]})") from None
    fmap = flux_map_from_table(table)
    if iq_max is not None:
        fmap.check_covers(iq_max)
    return fmap


def recorded_magnet_temperature(folder: str | os.PathLike) -> float | None:
    """The magnet temperature (deg C) that ``folder``/:data:`MAP_INFO_FILE`
    records the map was solved at (``inputs.T_magnet_C``, written by
    ``fe-maps``; 20 deg C for maps written before magnet temperatures
    existed); ``None`` without that file (a map from elsewhere).  A file that
    is not JSON: a one-line :class:`ParameterError`."""
    import json

    path = Path(folder).expanduser() / MAP_INFO_FILE
    if not path.is_file():
        return None
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ParameterError(f"{path}: not readable as JSON ({str(exc)[:100]})") from None
    inputs = info.get("inputs", {}) if isinstance(info, dict) else {}
    value = inputs.get("T_magnet_C", 20.0) if isinstance(inputs, dict) else 20.0
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{path}: inputs.T_magnet_C must be a number "
                             f"(got {value!r})") from None


def write_flux_map(fmap: FluxMap, folder: str | os.PathLike) -> Path:
    """Write ``fmap`` as ``folder``/:data:`FLUX_MAP_FILE` (the folder made if
    needed), atomically: a temporary file in the same folder, then renamed,
    so a reader never sees half a file.  Values to 17 digits (exact
    round trip).  Returns the file's path."""
    path = Path(folder)
    path.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=".flux_map-", suffix=".csv", dir=path)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            np.savetxt(fh, flux_map_table(fmap), delimiter=",", fmt="%.17g",
                       header=",".join(COLUMNS), comments="")
        os.replace(tmp, path / FLUX_MAP_FILE)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path / FLUX_MAP_FILE
