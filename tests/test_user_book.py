"""A user's re-run of the book with another motor: the book's tables follow
the user's parameter file and agree with the command line's tables.

The book is built at the reduced study budget (``--budget reduced``:
smaller map, optimiser, worst-case and Monte Carlo searches), which the
pages computed with it state; Tables 4-6 have no budget and are the
book's own.  Study results and executed notebooks come from the results
cache where their key (content) is unchanged.
"""

import os
import subprocess
import sys
from pathlib import Path

import nbformat
import pandas as pd
import pytest

from spmsm.paper import printed as reference

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "servo_1kw.yaml"


def _run(*args, cwd=ROOT):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "spmsm", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=900)


@pytest.fixture(scope="module")
def user_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("user")
    golden_before = {p.name: p.read_bytes() for p in (ROOT / "book").glob("*.ipynb")}
    r = _run("book", "-f", str(EXAMPLE), "--out", str(out / "book_run"), "--budget", "reduced")
    assert r.returncode == 0, r.stdout + r.stderr
    t = _run("tables", "-f", str(EXAMPLE), "--out", str(out / "tables"))
    assert t.returncode == 0, t.stderr
    golden_after = {p.name: p.read_bytes() for p in (ROOT / "book").glob("*.ipynb")}
    return out, golden_before, golden_after


def test_user_book_is_built_and_golden_files_untouched(user_run):
    out, before, after = user_run
    assert (out / "book_run" / "_build" / "html" / "index.html").exists()
    assert before == after and before


def _markdown_outputs(path: Path) -> str:
    nb = nbformat.read(path, as_version=4)
    return "\n".join("".join(o.get("data", {}).get("text/markdown", ""))
                     for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", []))


@pytest.mark.parametrize("chapter", ["07_beyond", "07b_optimum", "07c_robustness", "intro"])
def test_a_reduced_budget_is_stated_on_its_pages(user_run, chapter):
    """The chapters whose searches have a size say that they were computed at
    the reduced budget, with its sizes (and the golden ones do not)."""
    from spmsm.studies.budget import REDUCED

    shown = _markdown_outputs(user_run[0] / "book_run" / "book" / f"{chapter}.ipynb")
    assert "Reduced study budget" in shown and REDUCED.describe() in shown
    assert "Reduced study budget" not in _markdown_outputs(ROOT / "book" / f"{chapter}.ipynb")
    html = (user_run[0] / "book_run" / "_build" / "html" / "book" / f"{chapter}.html")
    assert "Reduced study budget" in html.read_text(encoding="utf-8")


@pytest.mark.parametrize("book_csv, cli_csv, pairs", [
    ("table5.csv", "table5.csv", {"Load drop (r/min): reproduced": "load_drop_rpm",
                                  "Overshoot (%): reproduced": "overshoot_pct",
                                  "Recovery time (s): reproduced": "recovery_time_s"}),
    ("table6.csv", "table6.csv", {"Manual PI drop (r/min): reproduced": "manual_drop_rpm",
                                  "Matched PI drop (r/min): reproduced": "matched_drop_rpm",
                                  "Matched PI recovery (s): reproduced": "matched_recovery_s"}),
])
def test_user_tables_agree_with_the_command_line_and_differ_from_the_paper(
        user_run, book_csv, cli_csv, pairs):
    out = user_run[0]
    book = pd.read_csv(out / "book_run" / "book" / "tables" / book_csv, index_col=0)
    cli = pd.read_csv(out / "tables" / cli_csv, index_col=0)
    for book_col, cli_col in pairs.items():
        ours = book[book_col].astype(float)
        assert ours.to_numpy() == pytest.approx(cli.loc[book.index, cli_col].astype(float).to_numpy(),
                                                rel=2e-3), book_col
        # the paper's printed values describe the paper's motor only: a
        # user's book shows none of them, and its own values differ from them
        assert not [c for c in book.columns if c.endswith(": paper") or "deviation" in c]
        # (not the overshoot: the matched rule puts every motor's speed loop at
        # the same crossover and damping, and the manual gains keep the paper's
        # ratios to them, so the start-up overshoot is the paper's to 0.4 %)
        if cli_col != "overshoot_pct":
            printed = getattr(reference, book_csv.split(".")[0].upper())
            theirs = printed.loc[book.index, cli_col].astype(float)
            assert ((ours - theirs).abs() / theirs > 0.03).any(), book_col
