"""A study result as data: a JSON tree beside named arrays, in one ``.npz``
file, read back without pickle.

The shipped finite-element results (:mod:`spmsm.studies.fe_data`) are
package data that anyone may replace, so reading one must never run code:
``numpy.load(..., allow_pickle=False)`` and a decoder that builds only

* ``None``, ``bool``, ``int``, ``float``, ``str`` (JSON as it is);
* ``list``, ``tuple``, ``dict`` (any hashable keys, in their order), ``set``,
  ``frozenset``;
* NumPy arrays of numbers or booleans (one ``.npz`` member each) and NumPy
  scalars (their dtype kept);
* pandas ``DataFrame``, ``Series`` and ``Index`` (columns by dtype, object
  columns as JSON lists, ``attrs`` kept);
* SciPy sparse matrices (CSR, CSC, COO);
* dataclasses of the ``spmsm`` package, by the values of their fields
  (a class outside the package is refused).

Each array is listed in the header with its dtype, shape and SHA-256, and
:func:`read` checks all three: a corrupt, truncated or wrong-shaped file is
a :class:`CodecError` of one line naming the file, never a silent result.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import json
import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

HEADER = "__header__"
"""The ``.npz`` member that holds the JSON header (UTF-8 bytes as uint8)."""

PACKAGE = "spmsm"
"""The only package whose dataclasses :func:`decode` builds."""

FORMAT = 1
"""The layout version written into every header."""


class CodecError(ValueError):
    """A file or value that cannot be written or read as data (one line)."""


class _Writer:
    def __init__(self) -> None:
        self.arrays: dict[str, np.ndarray] = {}

    def array(self, value: np.ndarray) -> dict:
        value = np.ascontiguousarray(value)
        if value.dtype.kind not in "biufcmMUS?" or value.dtype.hasobject:
            if value.dtype.kind == "O":
                return {"__objarray__": [self.encode(v) for v in value.ravel().tolist()],
                        "shape": list(value.shape)}
            raise CodecError(f"cannot store an array of dtype {value.dtype}")
        name = f"a{len(self.arrays)}"
        self.arrays[name] = value
        return {"__array__": name}

    def encode(self, value: Any) -> Any:
        import pandas as pd
        import scipy.sparse as sp

        if value is None or isinstance(value, (bool, str)):
            return value
        if isinstance(value, int) and not isinstance(value, np.integer):
            return value
        if isinstance(value, float) and not isinstance(value, np.floating):
            return {"__float__": repr(value)} if not np.isfinite(value) else value
        if isinstance(value, np.generic):
            return {"__scalar__": value.dtype.str, "value": self.encode(value.item())}
        if isinstance(value, np.ndarray):
            return self.array(value)
        if isinstance(value, pd.DataFrame):
            return {"__dataframe__": [self._column(value.iloc[:, i])
                                      for i in range(value.shape[1])],
                    "columns": self._index(value.columns), "index": self._index(value.index),
                    "attrs": self.encode(dict(value.attrs))}
        if isinstance(value, pd.Series):
            return {"__series__": self._column(value), "name": self.encode(value.name),
                    "index": self._index(value.index), "attrs": self.encode(dict(value.attrs))}
        if isinstance(value, pd.Index):
            return self._index(value)
        if sp.issparse(value):
            coo = value.tocoo()
            return {"__sparse__": value.format, "shape": list(value.shape),
                    "row": self.array(coo.row), "col": self.array(coo.col),
                    "data": self.array(coo.data)}
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            cls = type(value)
            if not cls.__module__.split(".")[0] == PACKAGE:
                raise CodecError(f"cannot store a {cls.__module__}.{cls.__qualname__}")
            return {"__dataclass__": f"{cls.__module__}:{cls.__qualname__}",
                    "fields": {f.name: self.encode(getattr(value, f.name))
                               for f in dataclasses.fields(value)}}
        if isinstance(value, (set, frozenset)):
            return {"__set__": [self.encode(v) for v in sorted(value, key=repr)],
                    "frozen": isinstance(value, frozenset)}
        if isinstance(value, tuple):
            return {"__tuple__": [self.encode(v) for v in value]}
        if isinstance(value, list):
            return [self.encode(v) for v in value]
        if isinstance(value, dict):
            if all(isinstance(k, str) and not k.startswith("__") for k in value):
                return {k: self.encode(v) for k, v in value.items()}
            return {"__items__": [[self.encode(k), self.encode(v)] for k, v in value.items()]}
        raise CodecError(f"cannot store a value of type {type(value).__module__}."
                         f"{type(value).__qualname__}")

    def _column(self, series) -> dict:
        values = series.to_numpy()
        if values.dtype.kind in "biufcM?" and not values.dtype.hasobject:
            return {"dtype": str(series.dtype), "values": self.array(values)}
        return {"dtype": str(series.dtype),
                "values": {"__list__": [self.encode(_plain(v)) for v in values.tolist()]}}

    def _index(self, index) -> dict:
        import pandas as pd
        if isinstance(index, pd.RangeIndex):
            return {"__range__": [index.start, index.stop, index.step],
                    "name": self.encode(index.name)}
        if isinstance(index, pd.MultiIndex):
            return {"__multi__": [self._index(index.get_level_values(i))
                                  for i in range(index.nlevels)],
                    "names": [self.encode(n) for n in index.names]}
        return {"__index__": self._column(pd.Series(index)), "name": self.encode(index.name)}


def _plain(value: Any) -> Any:
    """A pandas missing value as None (NaN stays a float)."""
    try:
        import pandas as pd
        if value is pd.NA or value is pd.NaT:
            return None
    except ImportError:                       # pragma: no cover
        pass
    return value


class _Reader:
    def __init__(self, arrays: dict[str, np.ndarray]) -> None:
        self.arrays = arrays

    def decode(self, node: Any) -> Any:
        if node is None or isinstance(node, (bool, int, float, str)):
            return node
        if isinstance(node, list):
            return [self.decode(v) for v in node]
        if not isinstance(node, dict):
            raise CodecError(f"unexpected node of type {type(node).__name__}")
        if "__array__" in node:
            return self.arrays[node["__array__"]]
        if "__objarray__" in node:
            out = np.empty(len(node["__objarray__"]), dtype=object)
            out[:] = [self.decode(v) for v in node["__objarray__"]]
            return out.reshape(node["shape"])
        if "__float__" in node:
            return float(node["__float__"])
        if "__scalar__" in node:
            return np.dtype(node["__scalar__"]).type(self.decode(node["value"]))
        if "__tuple__" in node:
            return tuple(self.decode(v) for v in node["__tuple__"])
        if "__set__" in node:
            items = [_hashable(self.decode(v)) for v in node["__set__"]]
            return frozenset(items) if node["frozen"] else set(items)
        if "__items__" in node:
            return {_hashable(self.decode(k)): self.decode(v) for k, v in node["__items__"]}
        if "__dataframe__" in node:
            import pandas as pd
            cols = [self._column(c) for c in node["__dataframe__"]]
            columns = self._index(node["columns"])
            index = self._index(node["index"])
            frame = pd.DataFrame({i: c for i, c in enumerate(cols)}, index=index)
            frame.columns = columns
            frame.attrs.update(self.decode(node["attrs"]))
            return frame
        if "__series__" in node:
            import pandas as pd
            s = pd.Series(self._column(node["__series__"]), index=self._index(node["index"]),
                          name=self.decode(node["name"]))
            s.attrs.update(self.decode(node["attrs"]))
            return s
        if "__range__" in node or "__multi__" in node or "__index__" in node:
            return self._index(node)
        if "__sparse__" in node:
            import scipy.sparse as sp
            coo = sp.coo_matrix((self.decode(node["data"]),
                                 (self.decode(node["row"]), self.decode(node["col"]))),
                                shape=tuple(node["shape"]))
            return coo.asformat(node["__sparse__"])
        if "__dataclass__" in node:
            return self._dataclass(node)
        return {k: self.decode(v) for k, v in node.items()}

    def _column(self, node: dict):
        import pandas as pd
        if "__array__" in node["values"]:
            values = self.decode(node["values"])
            if str(values.dtype) == node["dtype"]:
                return values
            return pd.array(values, dtype=node["dtype"])
        values = [self.decode(v) for v in node["values"]["__list__"]]
        if node["dtype"] == "object":
            out = np.empty(len(values), dtype=object)
            out[:] = values
            return out
        return pd.array(values, dtype=node["dtype"])

    def _index(self, node: dict):
        import pandas as pd
        if "__range__" in node:
            return pd.RangeIndex(*node["__range__"], name=self.decode(node["name"]))
        if "__multi__" in node:
            return pd.MultiIndex.from_arrays([self._index(n) for n in node["__multi__"]],
                                             names=[self.decode(n) for n in node["names"]])
        return pd.Index(self._column(node["__index__"]), name=self.decode(node["name"]))

    def _dataclass(self, node: dict) -> Any:
        module, _, qualname = node["__dataclass__"].partition(":")
        if module.split(".")[0] != PACKAGE:
            raise CodecError(f"refusing to build {module}.{qualname}: not a class of {PACKAGE}")
        obj: Any = importlib.import_module(module)
        for part in qualname.split("."):
            obj = getattr(obj, part)
        if not (isinstance(obj, type) and dataclasses.is_dataclass(obj)):
            raise CodecError(f"{module}.{qualname} is not a dataclass")
        values = {k: self.decode(v) for k, v in node["fields"].items()}
        known = {f.name: f for f in dataclasses.fields(obj)}
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise CodecError(f"{module}.{qualname} has no field {unknown[0]!r}")
        init = {k: v for k, v in values.items() if known[k].init}
        try:
            out = obj(**init)
        except TypeError as exc:
            raise CodecError(f"cannot build {module}.{qualname}: {exc}") from None
        for k, v in values.items():
            if not known[k].init:
                object.__setattr__(out, k, v)
        return out


def _hashable(value: Any) -> Any:
    return tuple(_hashable(v) for v in value) if isinstance(value, list) else value


def encode(value: Any) -> tuple[Any, dict[str, np.ndarray]]:
    """``value`` as ``(tree, arrays)``: a JSON-ready tree whose arrays are
    named references into ``arrays``."""
    w = _Writer()
    return w.encode(value), w.arrays


def decode(tree: Any, arrays: dict[str, np.ndarray]) -> Any:
    """The value :func:`encode` made ``(tree, arrays)`` of."""
    return _Reader(arrays).decode(tree)


def _digest(a: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()


def write(path: str | os.PathLike, header: dict, parts: dict[str, Any]) -> Path:
    """Write ``parts`` (name -> value) and ``header`` (JSON-ready) to
    ``path`` (``.npz``), atomically: a reader sees the old file or the whole
    new one."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {}
    trees = {}
    for name, value in parts.items():
        w = _Writer()
        w.arrays = arrays
        trees[name] = w.encode(value)
    meta = dict(header, format=FORMAT, trees=trees,
                arrays={k: [a.dtype.str, list(a.shape), _digest(a)] for k, a in arrays.items()})
    blob = np.frombuffer(json.dumps(meta, sort_keys=False).encode(), dtype=np.uint8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.part")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez_compressed(fh, **{HEADER: blob}, **arrays)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)          # mkstemp's 0600 is no mode for package data
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def read_header(path: str | os.PathLike) -> dict:
    """The header of a file :func:`write` made (the arrays not read)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(z[HEADER].tobytes().decode())
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
        raise CodecError(f"{path}: not a readable data file ({type(exc).__name__})") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise CodecError(f"{path}: not a data file of format {FORMAT}")
    return meta


def read(path: str | os.PathLike) -> tuple[dict, dict[str, Any]]:
    """``(header, parts)`` of a file :func:`write` made, every array checked
    against the header (dtype, shape, SHA-256); :class:`CodecError` naming
    the file otherwise."""
    meta = read_header(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {}
            for name, (dtype, shape, digest) in meta["arrays"].items():
                a = z[name]
                if a.dtype.str != dtype or list(a.shape) != shape:
                    raise CodecError(f"{path}: array {name} is {a.dtype.str} {list(a.shape)}, "
                                     f"the header says {dtype} {shape}")
                if _digest(a) != digest:
                    raise CodecError(f"{path}: array {name} does not match its checksum")
                arrays[name] = a
        parts = {k: decode(t, arrays) for k, t in meta["trees"].items()}
    except CodecError:
        raise
    except (OSError, ValueError, KeyError, TypeError, zipfile.BadZipFile, EOFError) as exc:
        raise CodecError(f"{path}: corrupt data file ({type(exc).__name__}: {exc})") from None
    return meta, parts
