"""spmsm: an open reproduction of parameter-matched PI tuning of an SPMSM.

The public API, for a user's own motor::

    import spmsm
    params = spmsm.load_parameters({"Rs": 1.2, "Ld": 4.6e-3, "Lq": 4.6e-3, "p": 4})
    run = spmsm.simulate(params, spmsm.schemes(params)["matched"])
    print(run.status, run.metrics["load_drop_rpm"])
    run.trace.plot(x="t_s", y="n_rpm")

The package is layered, each layer importing only those below it:

* :mod:`spmsm.paper` — what the paper gives: its inputs and, for
  comparison only, its printed results;
* :mod:`spmsm.model` — the parameters, the dq plant (Eq. 5-8), rated
  relations (Eq. 1, 2, 11), the steady-state operating envelope;
* :mod:`spmsm.control` — the discrete PI, the tuning rules (Eq. 13), the
  linear loop models and their margins;
* :mod:`spmsm.sim` — the compiled closed-loop kernel (with the average or a
  switching inverter), single runs and batches, the metrics (Eq. 14-15), the
  run statuses, scale-out;
* :mod:`spmsm.fe` — the open finite-element check of the motor (gmsh,
  scikit-fem);
* :mod:`spmsm.studies` — the paper's tables and sweep, the three schemes, and
  what goes beyond the paper (stability map, optimiser, robustness);
* :mod:`spmsm.report` — figures, book tables and the book build;
* :mod:`spmsm.cli` — ``python -m spmsm``.
"""

import importlib
from typing import Any

_API: dict[str, str] = {
    **dict.fromkeys(("Motor", "Timing", "Scenario", "Reading", "ManualGains", "Inverter",
                     "Parameters", "PAPER", "ParameterError"), "spmsm.model.parameters"),
    "load_parameters": "spmsm.model.parameter_files",
    **dict.fromkeys(("Gains", "matched", "manual"), "spmsm.control.tuning"),
    "designed": "spmsm.control.design",
    **dict.fromkeys(("optimized", "scheme", "schemes", "SCHEMES", "ALL_SCHEMES"),
                    "spmsm.studies.schemes"),
    **dict.fromkeys(("simulate", "simulate_batch", "with_fe_maps"), "spmsm.studies.plant_maps"),
    "Run": "spmsm.sim.run",
    "STATUSES": "spmsm.sim.status",
    **dict.fromkeys(("sweep", "sweep_best"), "spmsm.studies.sweep"),
    **dict.fromkeys(("table4", "table5", "table6"), "spmsm.studies.tables"),
    "Plant": "spmsm.model.parameters",
    **dict.fromkeys(("FluxMap", "flux_map_from_constants"), "spmsm.model.flux_map"),
    **dict.fromkeys(("read_flux_map", "write_flux_map"), "spmsm.model.flux_map_files"),
    "skewed": "spmsm.model.skewed_map",
    "flux_maps": "spmsm.fe.maps",
    "envelope": "spmsm.studies.envelope",
    "Envelope": "spmsm.model.envelope",
}
"""Each public name and the module it comes from.  They are imported on
first use (PEP 562), so that ``python -m spmsm --help`` or a one-line
parameter error does not wait for numba, pandas and scipy."""

__version__ = "0.1.0"

__all__ = [
    "Motor", "Timing", "Scenario", "Reading", "ManualGains", "Inverter", "Parameters", "PAPER",
    "ParameterError", "load_parameters",
    "Gains", "matched", "manual", "designed", "optimized", "scheme", "schemes", "SCHEMES",
    "ALL_SCHEMES",
    "simulate", "simulate_batch", "Run", "STATUSES",
    "sweep", "sweep_best", "table4", "table5", "table6",
    "Plant", "FluxMap", "read_flux_map", "write_flux_map", "flux_map_from_constants", "skewed",
    "flux_maps", "with_fe_maps",
    "envelope", "Envelope",
]


def __getattr__(name: str) -> Any:
    if name in _API:
        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'spmsm' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
