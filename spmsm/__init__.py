"""spmsm: an open reproduction of parameter-matched PI tuning of an SPMSM.

Modules, one concept each: :mod:`~spmsm.parameters` (every input, with the
paper's values), :mod:`~spmsm.rated` (Eq. 1, 2, 11), :mod:`~spmsm.plant`
(Eq. 5-8), :mod:`~spmsm.controller` (discrete PI, anti-windup),
:mod:`~spmsm.tuning` (Eq. 13 and the speed-loop rule, Table 4),
:mod:`~spmsm.metrics` (Eq. 14-15), :mod:`~spmsm.kernel` (the compiled
closed loop), :mod:`~spmsm.simulate` (single runs and batches),
:mod:`~spmsm.studies` (Tables 4-6, the sweep, the readings),
:mod:`~spmsm.reference` (the paper's printed values, for comparison only).
"""

__version__ = "0.1.0"
