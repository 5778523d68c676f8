"""A killed study never blocks the next (spmsm.studies.key_lock).

* a study killed mid-way, its worker processes included, leaves no process
  behind and no lock held: a second run of it completes;
* a process waiting for a key says once what it waits for and who holds it;
* a lock whose recorded holder has ended is taken over after the stated time.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import psutil
import pytest
from joblib import hash as joblib_hash

from spmsm.studies import key_lock as locks

ROOT = Path(__file__).resolve().parents[1]

MAP_STUDY = textwrap.dedent("""
    import sys
    from spmsm.fe.parameters import FEParams
    from spmsm.model.parameters import PAPER
    from spmsm.studies import cache
    data = cache.flux_maps(PAPER, FEParams(band_steps=120, mesh_scale=2.0, map_n_id=4,
                                           map_n_iq=5, map_n_theta=8), workers=2)
    print("done", data.psi_d.shape, flush=True)
""")
"""A flux map on a reduced grid with two worker processes: a few seconds of
FE, through the results cache (its key lock) as the book computes it."""


def _start(cache_dir: Path) -> subprocess.Popen:
    env = dict(os.environ, SPMSM_CACHE_DIR=str(cache_dir), PYTHONPATH=str(ROOT))
    return subprocess.Popen([sys.executable, "-c", MAP_STUDY], env=env, cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_a_study_killed_mid_way_leaves_nothing_behind(tmp_path: Path) -> None:
    first = _start(tmp_path)
    parent = psutil.Process(first.pid)
    workers: list[psutil.Process] = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and first.poll() is None:
        workers = [c for c in parent.children(recursive=True)
                   if c.status() != psutil.STATUS_ZOMBIE]
        if len(workers) >= 2:
            break
        time.sleep(0.05)
    if len(workers) < 2:
        first.kill()
        out, err = first.communicate()
        pytest.fail(f"the study's workers did not start: {out} {err[-2000:]}")
    locks = list((tmp_path / "results" / "locks").glob("*.lock"))
    assert locks, "the study holds no key lock"
    os.kill(first.pid, signal.SIGKILL)                   # mid-way: its workers are busy
    first.wait(timeout=30)
    gone, alive = psutil.wait_procs(workers, timeout=15)
    assert not alive, f"worker processes outlived the killed study: {[p.pid for p in alive]}"

    t0 = time.monotonic()
    second = _start(tmp_path)
    out, err = second.communicate(timeout=300)
    assert second.returncode == 0, err
    assert "done (4, 5, 8)" in out
    assert "waiting for" not in err, err                 # nothing held the lock any more
    assert time.monotonic() - t0 < 300


HOLDER = textwrap.dedent("""
    import fcntl, sys, time
    fh = open(sys.argv[1], "a+b")
    fcntl.lockf(fh.fileno(), fcntl.LOCK_EX)
    if len(sys.argv) > 2:                     # record a holder that is not this process
        fh.seek(0); fh.truncate(); fh.write(sys.argv[2].encode()); fh.flush()
    print("held", flush=True)
    time.sleep(60)
""")


def _hold(path: Path, recorded: int | None = None) -> subprocess.Popen:
    args = [sys.executable, "-c", HOLDER, str(path)] + ([str(recorded)] if recorded else [])
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def _ended_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_waiting_process_says_once_what_it_waits_for(tmp_path: Path, monkeypatch,
                                                       capsys) -> None:
    monkeypatch.setattr(locks, "LOCK_NOTE_AFTER_S", 0.2)
    monkeypatch.setattr(locks, "LOCK_POLL_S", 0.05)
    key = ("a study", 1)
    path = tmp_path / "locks" / f"{joblib_hash(key)}.lock"
    path.parent.mkdir()
    holder = _hold(path, recorded=None)
    try:
        path.write_text(str(holder.pid))
        t0 = time.monotonic()
        import threading
        threading.Timer(1.0, holder.kill).start()
        with locks.key_lock(str(tmp_path), joblib_hash(key), "spmsm.fe.maps.flux_maps"):
            waited = time.monotonic() - t0
    finally:
        holder.kill()
        holder.wait()
    err = capsys.readouterr().err.strip().splitlines()
    assert 0.9 < waited < 10
    assert len(err) == 1, err
    assert "waiting for spmsm.fe.maps.flux_maps" in err[0] and str(holder.pid) in err[0]


def test_a_lock_whose_holder_has_ended_is_taken_over(tmp_path: Path, monkeypatch,
                                                     capsys) -> None:
    """The file's recorded holder has ended, yet something still holds the
    file (it never computes the result): after LOCK_TAKEOVER_S the waiter
    replaces the file and goes on."""
    monkeypatch.setattr(locks, "LOCK_NOTE_AFTER_S", 0.1)
    monkeypatch.setattr(locks, "LOCK_POLL_S", 0.05)
    monkeypatch.setattr(locks, "LOCK_TAKEOVER_S", 0.5)
    key = ("another study", 2)
    path = tmp_path / "locks" / f"{joblib_hash(key)}.lock"
    path.parent.mkdir()
    ended = _ended_pid()
    squatter = _hold(path, recorded=ended)
    try:
        t0 = time.monotonic()
        with locks.key_lock(str(tmp_path), joblib_hash(key), "spmsm.fe.maps.flux_maps"):
            waited = time.monotonic() - t0
            assert path.read_text() == str(os.getpid())
    finally:
        squatter.kill()
        squatter.wait()
    err = capsys.readouterr().err
    assert 0.5 <= waited < 10
    assert f"taking over the lock of spmsm.fe.maps.flux_maps from ended process {ended}" in err


def test_the_lock_is_not_inherited_by_forked_workers(tmp_path: Path) -> None:
    """A forked child of the holder does not hold the key's lock: once the
    holder has left the block, another process takes the lock at once, even
    while the child lives on."""
    if not hasattr(os, "fork"):
        pytest.skip("no fork here")
    key = ("forked", 3)
    r, w = os.pipe()
    with locks.key_lock(str(tmp_path), joblib_hash(key), "x"):
        pid = os.fork()
        if pid == 0:                                    # the child: outlive the block
            os.close(r)
            os.write(w, b"up")
            time.sleep(5)
            os._exit(0)
    os.close(w)
    assert os.read(r, 2) == b"up"
    try:
        path = tmp_path / "locks" / f"{joblib_hash(key)}.lock"
        probe = subprocess.run(
            [sys.executable, "-c", "import fcntl, sys; fh = open(sys.argv[1], 'a+b'); "
             "fcntl.lockf(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB); print('free')",
             str(path)], capture_output=True, text=True, timeout=30)
        assert probe.stdout.strip() == "free", probe.stderr
    finally:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
