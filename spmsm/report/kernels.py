"""One Jupyter kernel per executing process, handed from chapter to chapter.

A new kernel for every chapter costs its start and the imports of numpy,
scipy, matplotlib, python-control and the package: about 4 s of a core per
chapter, 70 s of the book's 17.  So each process that executes notebooks
(:func:`spmsm.report.notebooks.execute_all`: a pool worker, or the build's
own process) keeps one kernel and executes its chapters in it one after
another.

Every chapter starts from the same state (:data:`PREPARE`): the kernel's
namespace, output history and execution counter are cleared, its working
directory is the chapter's own folder, matplotlib's settings and the
warnings filters are those the kernel had before its first chapter, and no
figure is open.  What stays is what is keyed on content: the imported
modules and their caches (the compiled simulation kernel, a flux map read
once).  nbval re-executes every golden chapter in a fresh kernel of its own
(``tests/test_book.py``) and compares every output, so a chapter that drew
on another's state would fail the tests.

The kernel ends with its process (at exit, and through the kernel's own
watch on its parent when the process is killed).
"""

from __future__ import annotations

import atexit
from pathlib import Path
from typing import Any

START_TIMEOUT_S = 60.0
"""How long a kernel may take to start or to answer the preparation."""

BASELINE = """\
import sys, types, warnings
import matplotlib, matplotlib.pyplot
_state = types.ModuleType("_spmsm_kernel_state")
_state.rc = matplotlib.rcParams.copy()
_state.filters = list(warnings.filters)
sys.modules[_state.__name__] = _state
del sys, types, warnings, matplotlib, _state
"""
"""Run once in a new kernel: the settings every chapter starts from (those of
a kernel that has imported pyplot, as every chapter's first cell does)."""

PREPARE = """\
def _spmsm_prepare(folder):
    import os, sys, warnings, matplotlib, matplotlib.pyplot as plt
    os.chdir(folder)        # first: the last chapter's folder is gone
    get_ipython().reset(new_session=True)
    state = sys.modules["_spmsm_kernel_state"]
    plt.close("all")
    kept = ("backend", "interactive")
    matplotlib.rcParams.update({{k: v for k, v in state.rc.items() if k not in kept}})
    warnings.resetwarnings()
    warnings.filters[:] = state.filters
_spmsm_prepare({folder!r})
"""
"""Run before each chapter (``folder``: its working directory).  The reset
(namespace, output history, execution counter: a new history session)
removes the function itself from the namespace.  ``backend`` and
``interactive`` are the kernel's display of figures, not a chapter's
settings: the kernel keeps them as they are (restoring ``interactive``
from before the first figure would stop the figures being shown)."""


class KernelError(RuntimeError):
    """The kernel did not start, or did not take the preparation."""


_kernels: dict[str, Any] = {}
"""This process's kernel manager per kernel name."""


def _run_silently(km: Any, code: str) -> None:
    """Execute ``code`` in ``km``'s kernel without a history entry; raise
    :class:`KernelError` if it fails."""
    kc = km.client()
    kc.start_channels()
    try:
        kc.wait_for_ready(timeout=START_TIMEOUT_S)
        reply = kc.execute_interactive(code, silent=True, store_history=False,
                                       timeout=START_TIMEOUT_S, output_hook=lambda msg: None)
    finally:
        kc.stop_channels()
    content = reply["content"]
    if content.get("status") != "ok":
        raise KernelError(f"kernel preparation failed: {content.get('ename')}: "
                          f"{content.get('evalue')}")


def _started(kernel_name: str, folder: Path) -> Any:
    from jupyter_client import KernelManager

    km = KernelManager(kernel_name=kernel_name)
    km.start_kernel(cwd=str(folder))
    atexit.register(_shutdown, km)
    _run_silently(km, BASELINE)
    return km


def _shutdown(km: Any) -> None:
    try:
        if km.has_kernel:
            km.shutdown_kernel(now=True)
    except Exception:          # pragma: no cover (the kernel is gone already)
        pass


def prepared(kernel_name: str, folder: Path) -> Any:
    """This process's kernel of ``kernel_name`` (started on first use, again if
    it died), prepared for a chapter whose working directory is ``folder``:
    the kernel manager, to hand to papermill (``km=``)."""
    km = _kernels.get(kernel_name)
    if km is None or not km.is_alive():
        if km is not None:
            _shutdown(km)
        km = _kernels[kernel_name] = _started(kernel_name, folder)
    _run_silently(km, PREPARE.format(folder=str(folder)))
    return km


def shutdown_all() -> None:
    """End this process's kernels (the build's own process, when it has
    executed its chapters itself)."""
    while _kernels:
        _shutdown(_kernels.popitem()[1])
