"""What every command of ``python -m spmsm`` shares: the parameter options,
the scale-out options, the checks of option values and output paths, and
all-or-nothing writing.

Bad input is reported as one line naming what is wrong, exit status 2, and
no output file: a :class:`UsageError` (bad option) or a
:class:`~spmsm.model.parameters.ParameterError` (bad parameter).  Anything
else is a bug and ends with a traceback (exit status 1).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import socket
import sys
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence
from urllib.parse import urlsplit

from spmsm.model.parameter_files import load_parameters, load_yaml, parse_assignment
from spmsm.base.values import ParameterError

if TYPE_CHECKING:
    import numpy as np
    import pandas as pd

    from spmsm.model.parameters import Parameters

# numpy, pandas and the simulation layers are imported inside the functions
# that use them: every command module imports this one, and the command line
# must start (``--help``, a one-line error) without loading them.


class UsageError(Exception):
    """Bad command-line input: reported in one line, exit status 2."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one :class:`UsageError` line."""

    def error(self, message: str) -> None:  # one line, no usage block
        raise UsageError(message)


# -- parameters ---------------------------------------------------------------------
def add_params_args(p: argparse.ArgumentParser, help: str | None = None) -> None:
    """``-f PARAMS.yaml`` and repeatable ``--set NAME=VALUE``; ``help``
    replaces the help text of ``-f`` (a command that reads more names)."""
    p.add_argument("-f", "--params", metavar="PARAMS.yaml",
                   help=help or "YAML file of parameter names and values "
                                "(the rest keep the paper's)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                   help="change one parameter (motor: plant and controller alike); repeatable")


def params_from_args(args) -> Parameters:
    """The paper's parameters, then the file, then the ``--set`` values.

    With ``plant=fe`` and ``fe_maps`` unset, the file and the ``--set``
    values may also give the finite-element model's names, and ``fe_maps``
    becomes the folder of that model's maps for this motor, solved once and
    kept in the results cache (:func:`spmsm.studies.plant_maps.with_fe_maps`);
    a motor the FE model cannot build is a one-line error before anything is
    meshed."""
    overrides = dict(parse_assignment(s) for s in args.sets)
    values = load_yaml(args.params) if args.params is not None else {}
    values.update(overrides)
    from spmsm.fe.parameters import FE_NAMES
    fe_names = [k for k in values if k in FE_NAMES]
    params = load_parameters({k: v for k, v in values.items() if k not in FE_NAMES})
    from spmsm.studies.plant_maps import with_fe_maps
    if not (params.plant.fe and params.plant.fe_maps is None):
        if fe_names:
            raise ParameterError(f"parameter '{fe_names[0]}' is a finite-element name: it is "
                                 f"read only with plant=fe and fe_maps unset (or by the fe "
                                 f"and fe-maps commands)")
        return with_fe_maps(params)              # tuning_inductance=fe from the folder's map
    from spmsm.fe.parameters import inputs_from_values
    params, fe = inputs_from_values(values)
    return with_fe_maps(params, fe, note=lambda line: print(line, file=sys.stderr))


# -- scale-out ----------------------------------------------------------------------
def add_scale_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", default=None, metavar="N",
                   help="kernel threads on this machine (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the chunks on this dask.distributed scheduler instead")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")


def scale_from_args(args) -> dict:
    """The options of :func:`spmsm.sim.scaleout.run_rows_chunked` given on the
    line, checked (a scheduler must answer now)."""
    from spmsm.sim.scaleout import available_workers
    workers = None
    if args.workers is not None:
        workers = whole_number(args.workers, "--workers", 1)
        if workers > available_workers():
            raise UsageError(f"option '--workers' must be between 1 and {available_workers()} "
                             f"(got {workers})")
    if workers is not None and args.scheduler:
        raise UsageError("options '--workers' and '--scheduler' exclude each other")
    check_scheduler(args.scheduler)
    return {"workers": workers, "scheduler": args.scheduler, "progress": args.progress}


def check_scheduler(address: str | None, timeout_s: float = 3.0) -> None:
    """A ``tcp://`` or ``tls://`` scheduler address must be well formed and
    accept a connection now; other protocols are left to dask."""
    if not address:
        return
    parts = urlsplit(address if "://" in address else f"tcp://{address}")
    if parts.scheme not in ("tcp", "tls"):
        return
    try:
        host, port = parts.hostname, parts.port
    except ValueError:
        host, port = None, None
    if not host or port is None:
        raise UsageError(f"option '--scheduler' must be an address like "
                         f"tcp://HOST:PORT (got '{address}')")
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        raise UsageError(f"option '--scheduler': cannot reach '{address}' "
                         f"({exc.strerror or exc})") from None


# -- option values ------------------------------------------------------------------
def whole_number(text: str, option: str, minimum: int) -> int:
    """``text`` as a whole number >= ``minimum``, or a one-line UsageError naming ``option``."""
    try:
        value = int(str(text).strip())
    except ValueError:
        raise UsageError(f"option '{option}' must be a whole number >= {minimum} "
                         f"(got '{text}')") from None
    if value < minimum:
        raise UsageError(f"option '{option}' must be a whole number >= {minimum} "
                         f"(got '{text}')")
    return value


def scales(text: str, option: str) -> np.ndarray:
    """``START:STOP:N`` as N evenly spaced positive scales."""
    import numpy as np
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, n = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise UsageError(f"option '{option}' must be START:STOP:N with numbers and a "
                         f"whole N (got '{text}')") from None
    if not (math.isfinite(start) and math.isfinite(stop)) or start <= 0 or stop <= 0:
        raise UsageError(f"option '{option}' needs positive finite scales (got '{text}')")
    if n < 1 or (n == 1 and start != stop):
        raise UsageError(f"option '{option}' needs N >= 1, and N = 1 only when "
                         f"START equals STOP (got '{text}')")
    return np.round(np.linspace(start, stop, n), 12)


# -- output paths -------------------------------------------------------------------
def output_path(text: str, option: str = "--out", kind: str = "file") -> Path:
    """Check, before anything is computed, that ``text`` can be written as a
    ``kind`` (``file`` or ``dir``); one-line UsageError naming it if not.

    The check creates the missing folders and a probe file, and removes them
    again, so a command that fails later leaves nothing behind.
    """
    path = Path(text)
    if kind == "file" and path.is_dir():
        raise UsageError(f"option '{option}' must be a file name ('{path}' is a folder)")
    if kind == "dir" and path.exists() and not path.is_dir():
        raise UsageError(f"option '{option}' must be a folder (a file '{path}' is in the way)")
    folder = path if kind == "dir" else (path.parent if str(path.parent) else Path("."))
    created: list[Path] = []
    try:
        missing = [p for p in (folder, *folder.parents) if not p.exists()]
        for p in reversed(missing):
            p.mkdir()
            created.append(p)
        fd, probe = tempfile.mkstemp(prefix=".probe-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise UsageError(f"option '{option}': cannot write '{path}' "
                         f"({exc.strerror or exc})") from None
    finally:
        for p in reversed(created):
            try:
                p.rmdir()
            except OSError:
                pass
    return path


def write_all(files: dict[Path, Callable[[Path], None]]) -> None:
    """Write every file through a temporary neighbour, then rename them all;
    a file that cannot be written is a one-line UsageError and none is left."""
    temps: list[tuple[Path, Path]] = []
    try:
        for path, writer in files.items():
            try:
                path.parent.mkdir(parents=True, exist_ok=True)
                fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
            except OSError as exc:
                raise UsageError(f"cannot write '{path}' ({exc.strerror or exc})") from None
            os.close(fd)
            temps.append((Path(tmp), path))
            writer(Path(tmp))
        for tmp, path in temps:
            os.replace(tmp, path)
    finally:
        for tmp, _ in temps:
            if tmp.exists():
                tmp.unlink()


def csv_writer(df: pd.DataFrame, **kw) -> Callable[[Path], None]:
    return lambda path: df.to_csv(path, float_format="%.10g", **kw)


def json_writer(doc: Any) -> Callable[[Path], None]:
    text = to_json(doc, indent=2) + "\n"
    return lambda path: path.write_text(text, encoding="utf-8")


# -- output values ------------------------------------------------------------------
def json_ready(value: Any) -> Any:
    """JSON-safe copy: NaN and inf become None, numpy scalars plain numbers,
    recursively through dicts, lists and tuples."""
    import numpy as np
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def to_json(value: Any, **kw) -> str:
    """:func:`json.dumps` of :func:`json_ready` (no NaN in the output)."""
    return json.dumps(json_ready(value), allow_nan=False, **kw)


def mark_undefined(df: pd.DataFrame, columns: Sequence[str], statuses: pd.Series) -> pd.DataFrame:
    """Metric cells that are undefined (NaN) carry the run's status instead
    (``unstable``, ``not_settled``, ``not_reached``), so that no table holds a
    bare NaN; an undefined cell of a valid run says ``undefined``."""
    from spmsm.sim import status
    out = df.copy()
    for col in columns:
        mask = out[col].isna()
        if mask.any():
            out[col] = out[col].astype(object)
            valid = status.is_valid(statuses[mask])
            out.loc[mask, col] = statuses[mask].where(~valid, "undefined")
    return out
