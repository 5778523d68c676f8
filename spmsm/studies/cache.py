"""Study results kept on disk, keyed on everything they depend on
(:class:`joblib.Memory`).

The book's notebooks and its key findings call the studies that take time
through this module: ``cache.montecarlo(params, samples=2000, seed=2024)``
is :func:`spmsm.studies.montecarlo.montecarlo` with the same arguments,
computed the first time and loaded from disk after that, by this notebook,
another notebook of the same build, the next build or a test.  So a study
that two chapters show is computed once.

**The key** of a cached call (:func:`call_key`) is

* the study (its module and name);
* its arguments, defaults filled in, in a canonical form
  (:func:`canonical`): a dataclass such as
  :class:`~spmsm.model.parameters.Parameters` by the values of its fields,
  a set sorted, a mapping in its order, an array by its content;
* :func:`spmsm.base.caching.package_source_hash`, the hash of every file of
  the package: joblib sees only the arguments, not the code a study calls,
  so the code is an argument too, and an edit of any file misses; for the
  finite-element studies (:data:`CLOSURE_KEYED_MODULES`) the hash of their
  own import closure instead
  (:func:`spmsm.base.caching.closure_source_hash`), so that an edit outside
  the FE code does not recompute minutes of FE;
* :func:`environment`: Python's and the numerical libraries' versions.

Options that never change a result (:data:`RESULT_NEUTRAL`: ``workers``,
``scheduler``, ``chunk_size``, ``progress``) are passed on but are not part
of the key.

**Where**: ``cache_root() / "results"`` (:func:`results_dir`;
``$SPMSM_CACHE_DIR``, else ``~/.cache/spmsm``), kept below
:data:`SIZE_LIMIT` by :func:`trim` after each book build.  Deleting the
folder is always safe.  ``SPMSM_CACHE=off`` (or ``0``, ``no``, ``false``) switches
the cache off: every call computes.

**Once per build**: while one process computes a study, another that asks
for the same key waits for it (a lock per key,
:func:`spmsm.studies.key_lock.key_lock`: held by
the computing process alone, released when it ends, however it ends) and
then loads it, so notebooks executed side by side do not compute the same
study twice.

**Shipped FE results**: an FE study of the paper's motor whose FE inputs and
FE code are those of a file shipped with the package
(:mod:`spmsm.studies.fe_data`) returns that file's result before anything
else is looked up; any other call is computed and cached as above.

Everything the command line runs (``python -m spmsm montecarlo`` ...) calls
the studies directly and is not cached; only the book uses this module.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import importlib.metadata
import inspect
import os
import platform
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Callable, TypeVar

from joblib import Memory
from joblib import hash as joblib_hash

from spmsm.base.caching import cache_root, closure_source_hash, package_source_hash
from spmsm.studies import fe_data
from spmsm.studies.key_lock import key_lock

F = TypeVar("F", bound=Callable[..., Any])

ENV_SWITCH = "SPMSM_CACHE"
"""Environment variable: ``off`` (``0``, ``no``, ``false``) computes every call."""

OFF_VALUES = ("off", "0", "no", "false")

RESULT_NEUTRAL = frozenset({"workers", "scheduler", "chunk_size", "progress"})
"""Arguments that never change a result (how the runs are spread, a progress
bar): passed on, not part of the key."""

LIBRARIES = ("numpy", "scipy", "pandas", "numba", "control", "scikit-fem", "gmsh",
             "matplotlib", "joblib")
"""Libraries whose version is part of every key (:func:`environment`)."""

DEFAULT = "default"
"""``location`` of :func:`cached`: :func:`results_dir` at the time of the call."""

SIZE_LIMIT = "2G"
""":func:`trim` keeps the results cache below this size (each edit of the
package makes new entries; the old ones are only ever used again if the
edit is undone)."""


# -- where and whether ---------------------------------------------------------

def enabled() -> bool:
    """False when ``$SPMSM_CACHE`` is ``off`` (or ``0``, ``no``, ``false``)."""
    return os.environ.get(ENV_SWITCH, "on").strip().lower() not in OFF_VALUES


def results_dir() -> Path:
    """The folder of the cached results: ``cache_root() / "results"``."""
    return cache_root() / "results"


@functools.lru_cache(maxsize=None)
def environment() -> tuple[tuple[str, str], ...]:
    """``(name, version)`` of Python, the machine and :data:`LIBRARIES` (a
    library that is not installed is ``-``): part of every key, so that a
    result pickled by another pandas or computed by another numpy is not
    reused."""
    out = [("python", sys.version.split()[0]), ("machine", platform.machine())]
    for name in LIBRARIES:
        try:
            out.append((name, importlib.metadata.version(name)))
        except importlib.metadata.PackageNotFoundError:
            out.append((name, "-"))
    return tuple(out)


def trim(bytes_limit: int | str = SIZE_LIMIT) -> None:
    """Cut the results cache to ``bytes_limit`` (bytes, or ``"2G"``, ``"500M"``),
    deleting the entries used least recently first (the book build calls it
    when it is done)."""
    where = results_dir()
    if enabled() and where.is_dir():
        Memory(str(where), verbose=0).reduce_size(bytes_limit=bytes_limit)


# -- the key -------------------------------------------------------------------

def canonical(value: Any) -> Any:
    """``value`` in a form whose pickle depends only on its content, for the
    key: a dataclass as its class name and ``(field, value)`` pairs (the
    fields ``init=False`` included), a named tuple likewise, a set or
    frozenset sorted (its iteration order changes from one process to the
    next), a mapping as its ``(key, value)`` pairs in their order (the order
    of Table 6's cases is the order of its rows), a list or tuple item by
    item, a function or class by its name; arrays, numbers and strings as
    they are (joblib hashes an array by its dtype, shape and bytes)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return (_name(type(value)),
                tuple((f.name, canonical(getattr(value, f.name)))
                      for f in dataclasses.fields(value)))
    if isinstance(value, tuple) and hasattr(value, "_fields"):
        return (_name(type(value)), tuple((k, canonical(v)) for k, v in zip(value._fields, value)))
    if isinstance(value, (set, frozenset)):
        return ("set", tuple(sorted((canonical(v) for v in value), key=repr)))
    if isinstance(value, Mapping):
        return ("mapping", tuple((canonical(k), canonical(v)) for k, v in value.items()))
    if isinstance(value, (list, tuple)):
        return (type(value).__name__, tuple(canonical(v) for v in value))
    if inspect.isfunction(value) or inspect.isclass(value) or inspect.isbuiltin(value):
        return ("callable", _name(value))
    return value


def _name(obj: Any) -> str:
    return f"{obj.__module__}.{obj.__qualname__}"


def key_arguments(func: Callable, args: tuple, kwargs: dict) -> tuple[dict, dict]:
    """``(keyed, neutral)``: the call's arguments by name with the defaults
    filled in, and the :data:`RESULT_NEUTRAL` ones (``**scale`` included)."""
    bound = inspect.signature(func).bind(*args, **kwargs)
    bound.apply_defaults()
    keyed, neutral = {}, {}
    for name, value in bound.arguments.items():
        kind = bound.signature.parameters[name].kind
        if kind is inspect.Parameter.VAR_KEYWORD:
            for k, v in value.items():
                (neutral if k in RESULT_NEUTRAL else keyed)[k] = v
        elif name in RESULT_NEUTRAL:
            neutral[name] = value
        else:
            keyed[name] = value
    return keyed, neutral


def call_key(func: Callable, *args: Any, **kwargs: Any) -> tuple:
    """What identifies a call of ``func`` (see the module text): the study's
    name, the package's source hash, :func:`environment` and the
    :func:`canonical` arguments.  Two calls with the same key compute the same
    result."""
    return _key(func, key_arguments(func, args, kwargs)[0])


CLOSURE_KEYED_MODULES = ("spmsm.fe.study", "spmsm.fe.maps", "spmsm.fe.calibration",
                         "spmsm.fe.cogging_sweep", "spmsm.fe.load_sampling",
                         "spmsm.studies.optimize", "spmsm.studies.seed_study",
                         "spmsm.studies.stability_map", "spmsm.studies.montecarlo",
                         "spmsm.studies.worst_case")
"""Modules whose cached studies are keyed on the source of their own import
closure (:func:`spmsm.base.caching.closure_source_hash`) instead of the
whole package's: the finite-element model (tens of seconds to minutes; its
studies of the inductance gap, the cogging sweep and the load sampling too), the
optimiser and its seed study (chapter 07b's five seeds, about a minute), the stability map and
the Monte Carlo and worst-case searches (most of chapter 07c),
which depend on no code outside that closure, are then computed once per
set of inputs and of the code they run, not again after an edit of a
figure or another study.  A module may be here only if its closure does not
reach this module (which imports studies by name, so a closure through it
would miss their code): ``tests/test_cache.py`` checks it."""


FE_OPAQUE_MODULES = ("spmsm.model.parameters",)
"""Modules left out of the finite-element studies' closure
(:func:`spmsm.base.caching.import_closure`'s ``opaque``): the FE code sees
a :class:`~spmsm.model.parameters.Parameters` only through the values of
:func:`spmsm.fe.parameters.fe_motor_inputs` (the motor group, the magnets'
temperature and coefficient), and their key holds those values instead of
the whole Parameters (:func:`_fe_view`).  So a new parameter of the
controller, the scenario or the reading (a field of a group defined there
or in the modules reached only through it: reading, parameter_groups,
parameter_rules) leaves the FE maps where they are, while a changed motor value, FE input or FE code
misses them.  ``tests/test_cache.py`` checks that the FE code reads no
other part of a Parameters."""


def _fe_study(module: str) -> bool:
    return module.startswith("spmsm.fe.") and module in CLOSURE_KEYED_MODULES


def _source_key(func: Callable) -> str:
    module = getattr(func, "__module__", "")
    if _fe_study(module):
        return f"{module}:{closure_source_hash(module, opaque=FE_OPAQUE_MODULES)}"
    if module in CLOSURE_KEYED_MODULES:
        return f"{module}:{closure_source_hash(module)}"
    return package_source_hash()


def _fe_view(value: Any) -> Any:
    """A Parameters argument of an FE study as what the FE reads of it
    (:data:`FE_OPAQUE_MODULES`); any other argument as it is."""
    from spmsm.model.parameters import Parameters
    if isinstance(value, Parameters):
        from spmsm.fe.parameters import fe_motor_inputs
        return ("fe_motor_inputs", fe_motor_inputs(value))
    return value


def fe_inputs_view(func: Callable, keyed: dict) -> tuple:
    """The keyed arguments of a call as the key holds them: an FE study's
    Parameters as what the FE reads of it, every value :func:`canonical`."""
    if _fe_study(getattr(func, "__module__", "")):
        keyed = {k: _fe_view(v) for k, v in keyed.items()}
    return tuple((k, canonical(v)) for k, v in sorted(keyed.items()))


def _key(func: Callable, keyed: dict) -> tuple:
    return (_name(func), _source_key(func), environment(), fe_inputs_view(func, keyed))


def shipped_key(func: Callable, keyed: dict) -> fe_data.Key:
    """The key of an FE study's shipped result (:mod:`spmsm.studies.fe_data`):
    the study, its FE inputs and the FE code, not the library versions (an
    FE result is the same to the solver's tolerance under another NumPy)."""
    return fe_data.key_of(_name(func), fe_inputs_view(func, keyed),
                          _source_key(func).rpartition(":")[2])


# -- the cached call -------------------------------------------------------------

def _keyed_compute(func: Callable) -> Callable:
    """The function joblib memoises for ``func``: its first argument is the
    key (hashed), the others are the arguments themselves and the neutral
    options (not hashed: ``ignore``).  It carries ``func``'s module and name,
    so that each study has its own folder in the cache."""
    def compute(key: tuple, arguments: dict, neutral: dict) -> Any:
        return func(**arguments, **neutral)

    compute.__module__ = func.__module__
    compute.__name__ = func.__name__
    compute.__qualname__ = func.__qualname__
    compute.__doc__ = func.__doc__
    return compute


@functools.lru_cache(maxsize=None)
def _memorized(func: Callable, location: str) -> Any:
    return Memory(location, verbose=0).cache(_keyed_compute(func),
                                             ignore=["arguments", "neutral"])


def cached(func: F, *, location: str | Path | None = DEFAULT) -> F:
    """``func`` with its results kept on disk under its :func:`call_key`.

    ``location``: the folder (:data:`DEFAULT`: :func:`results_dir` at the
    time of each call); ``None`` computes every time, as
    ``SPMSM_CACHE=off`` does.  The result is the one ``func`` returns, or
    the one it returned for the same key before, loaded from disk (a new
    object: changing it changes nothing stored).  The cached function has
    ``in_cache(*args, **kwargs)`` (is that call's result stored?) and
    ``uncached`` (``func`` itself)."""
    if any(p.kind is inspect.Parameter.VAR_POSITIONAL
           for p in inspect.signature(func).parameters.values()):
        raise TypeError(f"cannot cache {_name(func)}: it takes *args")

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        where = results_dir() if location == DEFAULT else location
        if where is None or not enabled():
            return func(*args, **kwargs)
        keyed, neutral = key_arguments(func, args, kwargs)
        shipped = shipped_key(func, keyed) if _fe_study(func.__module__) else None
        if shipped is not None:
            found, result = fe_data.lookup(shipped)
            if found:
                fe_data.export(shipped, keyed, result, fe_inputs_view(func, keyed))
                return result
        key = _key(func, keyed)
        where = str(where)
        with key_lock(where, joblib_hash(key), _name(func)):
            result = _memorized(func, where)(key, keyed, neutral)
        if shipped is not None:
            fe_data.export(shipped, keyed, result, fe_inputs_view(func, keyed))
        return result

    def in_cache(*args: Any, **kwargs: Any) -> bool:
        """Whether the result of this call is stored (it would be loaded)."""
        where = results_dir() if location == DEFAULT else location
        if where is None or not enabled():
            return False
        keyed, neutral = key_arguments(func, args, kwargs)
        if _fe_study(func.__module__):
            shipped = shipped_key(func, keyed)
            if any(e.key == shipped for e in fe_data.entries()):
                return True
        return bool(_memorized(func, str(where)).check_call_in_cache(
            _key(func, keyed), keyed, neutral))

    wrapper.in_cache = in_cache  # type: ignore[attr-defined]
    wrapper.uncached = func  # type: ignore[attr-defined]
    return wrapper  # type: ignore[return-value]


# -- the studies the book caches ----------------------------------------------------

STUDIES: dict[str, tuple[str, str]] = {
    **{name: ("spmsm.studies.tables", name)
       for name in ("table4", "table5", "table6", "by_reading", "schemes_metrics", "combined_cases",
                    "readings", "start_time_readings", "iq_error_readings")},
    "sweep": ("spmsm.studies.sweep", "sweep"),
    "stability_map": ("spmsm.studies.stability_map", "stability_map"),
    "optimize": ("spmsm.studies.optimize", "optimize"),
    "optimize_seeds": ("spmsm.studies.seed_study", "optimize_seeds"),
    "worst_cases": ("spmsm.studies.worst_case", "worst_cases"),
    "montecarlo": ("spmsm.studies.montecarlo", "montecarlo"),
    "fe_inductance_study": ("spmsm.studies.fe_inductance", "fe_inductance_study"),
    "run_fe": ("spmsm.fe.study", "run_fe"),
    "table5_by_inverter": ("spmsm.studies.inverter_check", "table5_by_inverter"),
    **{name: ("spmsm.studies.gains_to_ship", name)
       for name in ("delay_sweep", "preset_margins", "preset_runs", "ship_table",
                    "free_fall_options")},
    "fe_sensitivity": ("spmsm.fe.study", "sensitivity"),
    "flux_maps": ("spmsm.fe.maps", "flux_maps"),
    "fe_inverse_calibration": ("spmsm.fe.calibration", "inverse_calibration"),
    "fe_sensitivity_ranges": ("spmsm.fe.calibration", "sensitivity_with_end_winding"),
    "fe_cogging_sweep": ("spmsm.fe.cogging_sweep", "cogging_sweep"),
    "fe_load_sampling": ("spmsm.fe.load_sampling", "load_sampling"),
    "fe_in_loop_study": ("spmsm.studies.fe_in_loop", "fe_in_loop_study"),
    "hot_motor": ("spmsm.studies.fe_in_loop", "hot_motor"),
    "fe_map_convergence": ("spmsm.studies.fe_map_convergence", "grid_convergence"),
    "fe_map_ripple_check": ("spmsm.studies.ripple_grid_check", "ripple_grid_check"),
    "fe_map_axes": ("spmsm.studies.fe_map_convergence", "axis_attribution"),
    "fe_map_theta_check": ("spmsm.studies.fe_map_convergence", "theta_interpolation_check"),
    "fe_closed_loop": ("spmsm.studies.field_weakening", "fe_closed_loop"),
    "envelope_check": ("spmsm.studies.envelope_check", "envelope_check"),
}
"""The studies the book caches: ``cache.NAME`` is the study ``module.function``
of ``STUDIES[NAME]``, :func:`cached` (see that function for its arguments and
result).  Each is imported on first use, so that a notebook importing this
module does not load the optimiser or the FE model it does not use."""


def __getattr__(name: str) -> Any:
    if name in STUDIES:
        module, function = STUDIES[name]
        study = cached(getattr(importlib.import_module(module), function))
        globals()[name] = study
        return study
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(STUDIES))
