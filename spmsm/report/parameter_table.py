"""The parameters of a chapter as the book shows them: the values that differ
from the paper's in a short table, and every parameter with its unit and
meaning in a table that opens on a click."""

from __future__ import annotations

import pandas as pd

from spmsm.model.parameters import PAPER, Parameters

PARAMETER_GROUP_TITLES = {
    "motor": "Motor and inverter (Table 1)",
    "timing": "Timing (Section 4)",
    "scenario": "Test scenario (Section 4)",
    "reading": "Reading of the discrete controller (not stated in the paper)",
    "manual": "Manual scheme gains (Table 4 for the paper's motor)",
    "plant": "Motor model (dq, or a finite-element flux map)",
}


def _parameter_value(value) -> str:
    if value is None:
        return "derived"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def parameter_rows(params: Parameters, reference: Parameters = PAPER) -> pd.DataFrame:
    """Every parameter of ``params`` (in the order of
    :data:`spmsm.model.parameters.NAMES`): group, value, unit, meaning, the
    reference's (paper's) value and whether it differs from it."""
    from dataclasses import fields

    from spmsm.model import parameters as spar

    ours, theirs = params.flat(), reference.flat()
    rows = []
    for group_field, group in spar.GROUPS.items():
        for f in fields(group):
            name = f.name
            unit, meaning = spar.DESCRIPTIONS[name]
            value = ours[name]
            shown_value = _parameter_value(value)
            if name in params.derived:
                shown_value += " (follows the motor)"
            rows.append({"group": PARAMETER_GROUP_TITLES.get(group_field, group_field),
                         "name": name, "value": shown_value, "unit": unit,
                         "meaning": meaning, "paper": _parameter_value(theirs[name]),
                         "changed": value != theirs[name]})
    return pd.DataFrame(rows)


class ParameterTable:
    """The parameters of a chapter as the book shows them (HTML): the ones
    that differ from the paper's in a short table, and every parameter in a
    table that opens on a click."""

    def __init__(self, params: Parameters, reference: Parameters = PAPER) -> None:
        self.rows = parameter_rows(params, reference)

    def summary(self) -> str:
        n, changed = len(self.rows), int(self.rows["changed"].sum())
        if not changed:
            return f"Parameters: all {n} are the paper's values."
        return f"Parameters: {changed} of {n} differ from the paper's values."

    def __repr__(self) -> str:
        lines = [self.summary()]
        for _, r in self.rows[self.rows["changed"]].iterrows():
            lines.append(f"  {r['name']} = {r['value']} {r['unit']} (paper: {r['paper']})")
        return "\n".join(lines)

    @staticmethod
    def _table(rows: pd.DataFrame, with_paper: bool) -> str:
        from html import escape as _escape

        def escape(text):
            return _escape(str(text), quote=False)

        head = ["name", "value", "unit", "meaning"] + (["paper's value"] if with_paper else [])
        out = ['<table class="dataframe spmsm-parameters">', "<thead><tr>"
               + "".join(f"<th>{escape(h)}</th>" for h in head) + "</tr></thead>", "<tbody>"]
        group = None
        for _, r in rows.iterrows():
            if r["group"] != group:
                group = r["group"]
                out.append(f'<tr><th colspan="{len(head)}" class="spmsm-group">'
                           f"{escape(group)}</th></tr>")
            cells = [f"<code>{escape(r['name'])}</code>", escape(r["value"]), escape(r["unit"]),
                     escape(r["meaning"])]
            if with_paper:
                cells.append(escape(r["paper"]) if r["changed"] else "same")
            style = ' class="spmsm-changed"' if r["changed"] else ""
            out.append(f"<tr{style}>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
        out.append("</tbody></table>")
        return "\n".join(out)

    def _repr_html_(self) -> str:
        from html import escape as _escape

        def escape(text):
            return _escape(str(text), quote=False)

        changed = self.rows[self.rows["changed"]]
        parts = ['<div class="spmsm-parameter-table">', f"<p><strong>{escape(self.summary())}"
                 "</strong> The names are those of <code>spmsm.Parameters</code> and of a "
                 "parameter file (<code>make book PARAMS=my_motor.yaml</code>).</p>"]
        if len(changed):
            parts.append(self._table(changed, with_paper=True))
        parts.append(f"<details><summary>All {len(self.rows)} parameters of this chapter "
                     "(click to open)</summary>")
        parts.append(self._table(self.rows, with_paper=bool(len(changed))))
        parts.append("</details></div>")
        return "\n".join(parts)


def parameters_table(params: Parameters, reference: Parameters = PAPER) -> ParameterTable:
    """The compact parameter table of a chapter (:class:`ParameterTable`),
    built from :data:`spmsm.model.parameters.NAMES` and
    :data:`~spmsm.model.parameters.DESCRIPTIONS`."""
    return ParameterTable(params, reference)
