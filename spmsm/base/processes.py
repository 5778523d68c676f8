"""Worker processes that end with the process that started them.

A pool's worker blocked on its task queue does not notice that its parent
was killed: it lives on as an orphan, asleep, holding whatever it inherited
(open files, locks taken through them).  :func:`die_with_parent` is the
initializer of every process pool of the package (the FE flux maps, the
book's notebook runner): on Linux the kernel then sends the worker SIGTERM
when its parent ends, however it ends (``prctl(PR_SET_PDEATHSIG)``).
Elsewhere it is a no-op.
"""

from __future__ import annotations

import os
import signal
import sys

PR_SET_PDEATHSIG = 1
"""The ``prctl`` option that sets the signal sent at the parent's death (Linux)."""

CONNECT_TIMEOUT_S = 10.0
"""How long a client waits for a Dask scheduler before it gives up, s."""


def die_with_parent(parent: int) -> None:
    """In a worker process: be sent SIGTERM when the parent (``parent``, its
    pid as the parent saw it) ends, and exit at once if it already has (the
    race between the parent's death and this call)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):              # pragma: no cover
        return
    if os.getppid() != parent:
        os._exit(1)
