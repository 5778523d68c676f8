"""The compiled kernel's cache cannot go stale (spmsm.base.jit).

numba keys a cached function on its own source file only; the kernel inlines
the plant, the PI, the inverter and more.  Here a temporary copy of the
package is run in a fresh process three times: unchanged (it must load the
machine code the checkout compiled: same content, same key), with one
constant of ``model/torque.py`` (Eq. 7, which the plant integrates) edited and
``sim/kernel.py`` untouched (it must compile anew and give another result), and restored (the first result
again, from the cache).  Cost: one cold compile of the kernel, about 45 s
of one core; it runs in a background process started when the tests are
collected (``tests/conftest.py``), beside the other tests on the second
core, so the test itself mostly waits for a finished result.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from spmsm.base import caching

ROOT = Path(__file__).resolve().parents[1]

PROBE = """
import json
from spmsm.base.jit import kernel_cache_dir
from spmsm.model.parameters import PAPER
from spmsm.sim import kernel
from spmsm.sim.run import simulate
run = simulate(PAPER)
stats = kernel.run_batch.stats
print(json.dumps({"load_drop_rpm": run.metrics["load_drop_rpm"],
                  "hits": sum(stats.cache_hits.values()),
                  "misses": sum(stats.cache_misses.values()),
                  "cache_dir": str(kernel_cache_dir())}))
"""

TORQUE = "return 1.5 * p * (psi * i_q + (Ld - Lq) * i_d * i_q)"
"""The line of Eq. 7 in model/torque.py that the test edits."""


def _env(root: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = str(root)
    return env


def _result(returncode: int, stdout: str, stderr: str) -> dict:
    assert returncode == 0, stderr
    return json.loads(stdout.strip().splitlines()[-1])


def _probe(root: Path) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE], cwd=root, env=_env(root), text=True,
                         capture_output=True, timeout=600)
    return _result(out.returncode, out.stdout, out.stderr)


def _copy_package(root: Path) -> Path:
    shutil.copytree(ROOT / "spmsm", root / "spmsm",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    return root


EDITED: dict = {}
"""The copy with Eq. 7 edited (``root``, the original ``text`` of its
torque.py) and its probe's process (``proc``), started by
:func:`start_edited_probe`."""


def start_edited_probe() -> None:
    """Copy the package, edit the torque constant of Eq. 7 in its
    model/torque.py (5/6 of it) and start the probe on it in a background
    process: its cold compile runs while other tests do."""
    if EDITED:
        return
    root = _copy_package(Path(tempfile.mkdtemp(prefix="spmsm-edited-")))
    plant = root / "spmsm" / "model" / "torque.py"
    text = plant.read_text(encoding="utf-8")
    assert text.count(TORQUE) == 1
    plant.write_text(text.replace(TORQUE, TORQUE.replace("1.5 *", "1.25 *")), encoding="utf-8")
    # a numba cache of its own: the edited kernel is compiled cold whatever an
    # interrupted earlier session left in the shared cache
    env = dict(_env(root), NUMBA_CACHE_DIR=tempfile.mkdtemp(prefix="spmsm-edited-numba-"))
    EDITED.update(root=root, text=text, proc=subprocess.Popen(
        [sys.executable, "-c", PROBE], cwd=root, env=env, text=True,
        stdout=subprocess.PIPE, stderr=subprocess.PIPE))


@pytest.fixture(scope="module")
def package_copy(tmp_path_factory) -> Path:
    return _copy_package(tmp_path_factory.mktemp("copy"))


def test_an_edit_of_the_plant_recompiles_the_kernel(package_copy: Path) -> None:
    from spmsm.model.parameters import PAPER
    from spmsm.sim.run import simulate
    here = simulate(PAPER).metrics["load_drop_rpm"]        # the checkout's kernel is compiled

    same = _probe(package_copy)
    assert same["load_drop_rpm"] == here
    assert same["hits"] >= 1 and same["misses"] == 0        # the checkout's machine code

    start_edited_probe()                 # in a serial session started at collection already
    root = EDITED["root"]
    try:
        out, err = EDITED["proc"].communicate(timeout=900)
        edited = _result(EDITED["proc"].returncode, out, err)
        kernel = (root / "spmsm" / "sim" / "kernel.py").read_bytes()
        assert kernel == (ROOT / "spmsm" / "sim" / "kernel.py").read_bytes()   # not touched
        assert edited["misses"] >= 1 and edited["hits"] == 0     # compiled anew
        assert edited["cache_dir"] != same["cache_dir"]
        # 5/6 of the torque per ampere: the load drop grows (by about 20 %)
        assert edited["load_drop_rpm"] > 1.1 * here

        (root / "spmsm" / "model" / "torque.py").write_text(EDITED["text"], encoding="utf-8")
        restored = _probe(root)
        assert restored["load_drop_rpm"] == here and restored["misses"] == 0
        shutil.rmtree(edited["cache_dir"], ignore_errors=True)  # the edited kernel is nobody's
    finally:
        shutil.rmtree(root, ignore_errors=True)


def test_the_key_covers_every_module_compiled_code_reaches() -> None:
    """The hashed modules are the kernel's whole import closure (so the
    plant, the PI, the inverter, the metrics, the oscillation test, the
    statuses, the frames and the option tables), and nothing of the layers
    above (a change there must not cost a recompile)."""
    names = {str(p.relative_to(caching.PACKAGE_DIR)) for p in caching.compiled_modules()}
    for module in ("sim/kernel.py", "sim/controller.py", "sim/evidence.py", "sim/records.py",
                   "model/plant.py", "model/torque.py", "control/pi.py", "sim/inverter.py",
                   "sim/metrics.py", "sim/oscillation.py", "sim/status.py", "base/frames.py",
                   "base/options.py", "sim/layout.py", "base/jit.py"):
        assert module in names, module
    assert not {n for n in names if n.startswith(("studies/", "report/", "cli/", "fe/"))}
    assert "sim/run.py" not in names and "__init__.py" not in names
    import spmsm.sim.kernel as kernel
    reached = {Path(m.__file__).resolve().relative_to(caching.PACKAGE_DIR).as_posix()
               for m in map(sys.modules.get, sorted(sys.modules))
               if m is not None and getattr(m, "__file__", None)
               and m.__name__.startswith("spmsm.")
               and any(getattr(kernel, n, None) is m or getattr(getattr(kernel, n, None),
                                                                "__module__", None) == m.__name__
                       for n in dir(kernel))}
    assert reached <= names, reached - names
