"""The generated ``parameters`` cell of the book's notebooks: one line per
parameter name with the paper's value, its unit and meaning, from the
parameter definitions, so that a notebook run with papermill (``-p NAME
VALUE``, ``-f my_motor.yaml``) takes the same flat names as ``import spmsm``
and ``python -m spmsm``.  :func:`sync_parameter_cells` writes it into the
source notebooks (``python -m spmsm book --sync-parameters``).
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any

from spmsm.report.notebooks import BookError, source_notebooks

PARAMETERS_TAG = "parameters"
"""Tag of the cell papermill injects the parameters after."""


FE_NOTEBOOKS = ("fe_check", "08b_fe_in_loop", "08c_envelope")
"""Chapters whose parameters cell also holds the finite-element model's names
(:data:`spmsm.fe.parameters.NOTEBOOK_NAMES`)."""

BUDGET_NOTEBOOKS = ("07_beyond", "07b_optimum", "07c_robustness", "intro", "fe_check",
                    "08b_fe_in_loop")
"""Chapters whose parameters cell also holds :data:`BUDGET_NAME`: their
searches have a size (:mod:`spmsm.studies.budget`)."""

BUDGET_NAME = "study_budget"
"""The notebook parameter that names the study budget."""


def _parameter_line(name: str, default: Any, unit: str, meaning: str) -> str:
    value = f'"{default}"' if isinstance(default, str) else repr(default)
    note = f"{unit}, {meaning}" if unit else meaning
    return f"{name} = {value}".ljust(29) + f"  # {note}"


def parameters_cell_source(notebook: str | None = None) -> str:
    """The ``parameters`` cell of every notebook, generated from the parameter
    definitions (:data:`spmsm.model.parameters.DEFAULTS` and
    :data:`~spmsm.model.parameters.DESCRIPTIONS`): one line per name with the
    paper's value, its unit and meaning.  ``None`` follows the motor.  For
    the chapters of :data:`FE_NOTEBOOKS` (by file stem) the finite-element
    model's names follow (:mod:`spmsm.fe.parameters`), for those of
    :data:`BUDGET_NOTEBOOKS` the study budget's name."""
    from spmsm.model import parameters as spar

    groups = {"motor": "Motor and inverter (Table 1)", "timing": "Timing (Section 4)",
              "scenario": "Test scenario (Section 4)",
              "reading": "Reading of the discrete controller (not stated in the paper)",
              "manual": "Manual scheme gains (Table 4 for the paper's motor)",
              "inverter": "Inverter model: the paper's average model, or switching SVPWM",
              "plant": "Motor model: the paper's dq model, or a finite-element flux map"}
    lines = ["# The paper's values; None follows the motor. Units and rules: spmsm.Parameters."]
    for group_field, group in spar.GROUPS.items():
        lines.append(f"# {groups[group_field]}")
        for f in fields(group):
            lines.append(_parameter_line(f.name, spar.DEFAULTS[f.name],
                                         *spar.DESCRIPTIONS[f.name]))
    if notebook in FE_NOTEBOOKS:
        from spmsm.fe import parameters as fepar
        lines.append("# Finite-element model: geometry, materials, winding, mesh (spmsm.fe)")
        for name in fepar.NOTEBOOK_NAMES:
            lines.append(_parameter_line(name, fepar.FE_DEFAULTS[name],
                                         *fepar.FE_DESCRIPTIONS[name]))
    if notebook in BUDGET_NOTEBOOKS:
        from spmsm.studies import budget
        lines.append("# Size of the searches behind this page (spmsm.studies.budget)")
        lines.append(_parameter_line(BUDGET_NAME, budget.FULL.name, "",
                                     " or ".join(budget.BUDGETS)
                                     + " (a quick look, stated on the page)"))
    return "\n".join(lines)


def sync_parameter_cells(root: Path) -> list[Path]:
    """Write :func:`parameters_cell_source` into the ``parameters`` cell of
    each source notebook of ``root``; returns the notebooks changed."""
    import nbformat

    changed = []
    for path in source_notebooks(root):
        text = parameters_cell_source(path.stem)
        nb = nbformat.read(path, as_version=4)
        cells = [c for c in nb.cells if PARAMETERS_TAG in c.get("metadata", {}).get("tags", [])]
        if len(cells) != 1:
            raise BookError(f"{path.name} must have exactly one cell tagged '{PARAMETERS_TAG}'")
        if cells[0].source != text:
            cells[0].source = text
            nbformat.write(nb, path)
            changed.append(path)
    return changed
