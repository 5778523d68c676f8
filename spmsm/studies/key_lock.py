"""One lock per cached result, so that two processes asking for the same
study compute it once (:mod:`spmsm.studies.cache`).

The lock is a POSIX record lock (``fcntl.lockf``) on ``<cache>/locks/NAME.lock``,
a file that also holds the holder's process id:

* it belongs to the process that took it: the worker processes it forks do
  not inherit it, and the kernel releases it when that process ends,
  however it ends (a study killed mid-way blocks nothing);
* a process that waits says once, on stderr, what it waits for and who
  holds it (not inside a notebook's kernel, where stderr is the page's
  output);
* if the recorded holder has ended and the file is still refused after
  :data:`LOCK_TAKEOVER_S`, the waiter replaces the file and goes on;
* threads of one process exclude each other through an in-process lock
  (a record lock does not).

Where ``fcntl`` is missing (not POSIX) there is no lock: two processes may
then compute the same study twice, nothing worse.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from pathlib import Path
from typing import Iterator

try:
    import fcntl
except ImportError:                    # pragma: no cover
    fcntl = None  # type: ignore[assignment]

LOCK_POLL_S = 0.5
"""How often a process waiting for a key's lock tries it again, s."""

LOCK_NOTE_AFTER_S = 2.0
"""A process that has waited this long for a key says once what it waits for, s."""

LOCK_TAKEOVER_S = 60.0
"""A lock still refused this long after its recorded holder process ended
is taken over (its file replaced), s: the holder is gone, whatever holds the
file now does not compute the result."""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:                # another user's process: alive
        return True
    return True


@contextlib.contextmanager
def key_lock(location: str, name: str, study: str = "a study") -> Iterator[None]:
    """Hold the exclusive lock ``NAME`` (a key's hash) in the cache folder
    ``location`` while its result is looked up or computed: a second
    process asking for the same key waits, then finds the result stored
    (``study`` names it in the waiter's note; the rules: the module text)."""
    if fcntl is None:                  # pragma: no cover
        yield
        return
    folder = Path(location) / "locks"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.lock"
    with _THREAD_LOCKS_GUARD:                  # a record lock does not exclude threads
        in_process = _THREAD_LOCKS.setdefault(str(path), threading.Lock())
    with in_process:
        yield from _process_lock(path, study)


_THREAD_LOCKS: dict[str, threading.Lock] = {}
_THREAD_LOCKS_GUARD = threading.Lock()


def _process_lock(path: Path, study: str) -> Iterator[None]:
    t0 = time.monotonic()
    noted = False
    gone_since: float | None = None
    while True:
        fh = open(path, "a+b")
        try:
            fcntl.lockf(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            holder = _holder(fh)
            fh.close()
            waited = time.monotonic() - t0
            if not noted and waited >= LOCK_NOTE_AFTER_S:
                noted = True
                _note(f"note: waiting for {study}, computed by process {holder or '?'} "
                      f"(lock {path})")
            if holder and not _alive(holder):
                gone_since = gone_since if gone_since is not None else time.monotonic()
                if time.monotonic() - gone_since >= LOCK_TAKEOVER_S:
                    _note(f"note: taking over the lock of {study} from ended process "
                          f"{holder} ({path})")
                    path.unlink(missing_ok=True)
                    continue
            time.sleep(LOCK_POLL_S)
            continue
        try:
            fh.seek(0)
            fh.truncate()
            fh.write(str(os.getpid()).encode())
            fh.flush()
            yield
        finally:
            fh.close()                 # closing releases the record lock
        return


def _note(line: str) -> None:
    """``line`` on stderr, unless this process is a notebook's kernel (its
    stderr is the page's output, which must not depend on who waited)."""
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None else None
    if type(shell).__name__ != "ZMQInteractiveShell":
        print(line, file=sys.stderr, flush=True)


def _holder(fh) -> int | None:
    """The process id written in a lock file, if any."""
    try:
        fh.seek(0)
        text = fh.read().decode().strip()
        return int(text) if text else None
    except (OSError, ValueError):
        return None
