"""The kernel a process hands from chapter to chapter
(:mod:`spmsm.report.kernels`): a chapter executed after another in the same
kernel gives the outputs it gives in a kernel of its own, whatever the one
before it left behind."""

from __future__ import annotations

import json
import signal
import time

import nbformat
import pytest

from spmsm.report import kernels
from spmsm.report.notebooks import KERNEL, run_notebook, tool_versions

MESSY = [
    "import os, warnings\nimport matplotlib, matplotlib.pyplot as plt\nleft_behind = 1",
    "matplotlib.rcParams['lines.linewidth'] = 7.0\nwarnings.simplefilter('ignore')\n"
    "os.chdir('/')\nfig = plt.figure()   # never shown",
    "import sys; sys.modules['__main__'].__dict__['also_left'] = 2",
]
"""A chapter that leaves names, settings, a warnings filter, another working
directory and an open figure behind."""

CHECKED = [
    "import os, sys, warnings\nimport matplotlib, matplotlib.pyplot as plt\n"
    "print(sorted(n for n in ('left_behind', 'also_left', 'fig') if n in globals()))",
    "print(matplotlib.rcParams['lines.linewidth'], len(plt.get_fignums()))",
    "warnings.warn('shown', UserWarning)",
    "open('here.txt', 'w').write(os.path.basename(os.getcwd()))",
    "fig, ax = plt.subplots(figsize=(2, 1))\nax.plot([0, 1])",
]
"""A chapter that shows what it finds: names, a setting, the open figures,
whether a warning is shown, its working directory, and an implicit figure."""


def _notebook(cells: list[str]) -> str:
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell(c) for c in cells]
    nb.metadata["kernelspec"] = {"name": KERNEL, "display_name": "Python 3",
                                 "language": "python"}
    return nbformat.writes(nb)


def _outputs(text: str) -> list[tuple[int | None, list[tuple[str, ...]]]]:
    """Each cell's execution count and its outputs (type, stream text or the
    kinds of data), without the figures' bytes."""
    out = []
    for cell in json.loads(text)["cells"]:
        shown = []
        for o in cell["outputs"]:
            if o["output_type"] == "stream":        # a warning's file is the kernel's own
                text = "".join(o["text"])
                shown.append((o["name"], text.split("Warning: ")[-1].splitlines()[0]))
            else:
                shown.append((o["output_type"], *sorted(o.get("data", {}))))
        out.append((cell["execution_count"], shown))
    return out


@pytest.fixture
def fresh_kernels():
    kernels.shutdown_all()
    yield
    kernels.shutdown_all()


def test_a_chapter_after_another_gives_what_it_gives_in_a_kernel_of_its_own(fresh_kernels):
    alone = run_notebook(_notebook(CHECKED), "checked.ipynb", {}, KERNEL, tool_versions())
    kernels.shutdown_all()
    run_notebook(_notebook(MESSY), "messy.ipynb", {}, KERNEL, tool_versions())
    after = run_notebook(_notebook(CHECKED), "checked.ipynb", {}, KERNEL, tool_versions())
    assert _outputs(after.notebook) == _outputs(alone.notebook)
    got = _outputs(after.notebook)
    assert got[0] == (1, [("stdout", "[]")])                  # no name, counted from 1
    assert got[1][1] == [("stdout", f"{1.5} 0")]              # matplotlib's default, no figure
    assert got[2][1] == [("stderr", "shown")]                 # the filters of a new kernel
    assert got[4][1][-1] == ("display_data", "image/png", "text/plain")   # shown at the cell's end
    assert after.files == {"here.txt": b"run"}                # its own working directory
    assert len(kernels._kernels) == 1


def test_a_kernel_that_died_is_started_again(fresh_kernels, tmp_path):
    first = kernels.prepared(KERNEL, tmp_path)
    first.signal_kernel(signal.SIGKILL)
    deadline = time.monotonic() + 10
    while first.is_alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    second = kernels.prepared(KERNEL, tmp_path)
    assert second is not first and second.is_alive()
    assert not first.is_alive()
