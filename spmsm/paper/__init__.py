"""The paper, as data: its inputs (:mod:`~spmsm.paper.inputs`) and its printed
results (:mod:`~spmsm.paper.printed`, for comparison only).  The bottom layer:
it imports nothing of the package."""

from . import inputs, printed

__all__ = ["inputs", "printed"]
