"""A tight golden of Tables 5 and 6: the kernel's own numbers, stored.

``tests/test_fidelity.py`` checks the reproduction against the paper within
2 %; that leaves room for a regression of the kernel, the metrics or the
tuning that moves a number by less.  This test holds every number of
Table 5 (three schemes) and Table 6 (eight plants, two schemes) to the
values the code gave when the golden file was written, within 1e-9
relative: the kernel is deterministic (a scenario's result does not depend
on its batch or the thread count), so the numbers repeat to the last bits
and 1e-9 leaves room only for a change of the compiler or of numpy.  The
second test shows that the check can fail: a plant resistance larger by
1e-6 moves some stored number by far more than the tolerance.

The golden file is data written by this module, not typed in::

    python tests/test_golden.py        # rewrite tests/data/golden_tables.json

(only on purpose, after a change that is meant to move the results; say why
in the commit).  Cost: under 1 s with the kernel compiled.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path


GOLDEN = Path(__file__).resolve().parent / "data" / "golden_tables.json"
RTOL = 1e-9
"""Relative tolerance of every stored number."""


def current(perturb_Rs: float = 1.0) -> dict:
    """Tables 5 and 6 of the paper's parameters as plain numbers and statuses
    (``perturb_Rs`` scales the motor's resistance, for the anti-test)."""
    from spmsm.model.parameters import PAPER
    from spmsm.studies import tables

    params = PAPER if perturb_Rs == 1.0 else PAPER.updated({"Rs": PAPER.motor.Rs * perturb_Rs})
    t5, t6 = tables.table5(params), tables.table6(params)
    return {"table5": {s: {k: (v if isinstance(v, str) else float(v))
                           for k, v in row.items()} for s, row in t5.to_dict("index").items()},
            "table6": {c: {k: (v if isinstance(v, str) else float(v))
                           for k, v in row.items()} for c, row in t6.to_dict("index").items()}}


def differences(ours: dict, golden: dict, rtol: float = RTOL) -> list[str]:
    """One line per number or status of ``golden`` that ``ours`` does not
    repeat within ``rtol`` (NaN equals NaN)."""
    out = []
    for table, rows in golden.items():
        for row, values in rows.items():
            for key, want in values.items():
                got = ours[table][row][key]
                if isinstance(want, str) or isinstance(got, str):
                    if got != want:
                        out.append(f"{table} {row} {key}: {got!r} != {want!r}")
                elif math.isnan(want) != math.isnan(got) or (
                        not math.isnan(want) and abs(got - want) > rtol * abs(want)):
                    out.append(f"{table} {row} {key}: {got!r} != {want!r}")
    return out


def test_tables_5_and_6_repeat_the_golden_numbers():
    golden = json.loads(GOLDEN.read_text(encoding="utf-8"))
    ours = current()
    assert sum(len(r) for t in golden.values() for r in t.values()) >= 40
    diff = differences(ours, golden)
    assert not diff, "\n".join(diff)


def test_the_golden_check_sees_a_change_of_one_part_in_a_million():
    golden = json.loads(GOLDEN.read_text(encoding="utf-8"))
    moved = differences(current(perturb_Rs=1.0 + 1e-6), golden)
    assert len(moved) >= 10, moved


if __name__ == "__main__":
    sys.path.insert(0, str(GOLDEN.parents[2]))
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(json.dumps(current(), indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"wrote {GOLDEN}")
