"""The paper, as data: its inputs (:mod:`~spmsm.paper.inputs`) and its printed
results (:mod:`~spmsm.paper.printed`, for comparison only).  The bottom layer:
it imports nothing of the package.  The two modules load when first used
(``spmsm.paper.printed`` needs pandas; the command line's start does not)."""

import importlib

__all__ = ["inputs", "printed"]


def __getattr__(name: str):
    if name in __all__:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
