"""The results cache of the book (spmsm.studies.cache): a call with the same
key is loaded, not computed; a changed argument, a changed parameter or a
changed source file of the package is computed anew; the key is the same in
every process; two processes asking for one key compute it once."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from spmsm.base import caching
from spmsm.model.parameters import PAPER, Parameters
from spmsm.studies import cache

ROOT = Path(__file__).resolve().parents[1]


def _counted(log: Path):
    """A tiny study that notes each time it really computes."""
    def study(params: Parameters, factor: float = 2.0, workers: int | None = None) -> float:
        with open(log, "a", encoding="utf-8") as fh:
            fh.write("computed\n")
        return params.motor.Rs * factor
    study.__module__ = "tests.test_cache"
    study.__qualname__ = study.__name__ = f"study_{log.stem}"
    return study


def _computations(log: Path) -> int:
    return len(log.read_text(encoding="utf-8").splitlines()) if log.exists() else 0


def test_same_call_hits_changed_argument_or_parameter_misses(tmp_path: Path) -> None:
    log = tmp_path / "a.log"
    study = cache.cached(_counted(log), location=tmp_path / "results")
    assert study(PAPER) == pytest.approx(2 * 2.85)
    assert _computations(log) == 1
    # the same call, positional or by keyword, defaults filled in, and an option
    # that never changes a result: loaded
    assert study(PAPER, 2.0) == study(params=PAPER, factor=2.0, workers=1) == pytest.approx(5.7)
    assert study.in_cache(PAPER)
    assert _computations(log) == 1
    # an equal Parameters built another way is the same key
    assert study(PAPER.updated({"Rs": 2.85})) == pytest.approx(5.7)
    assert _computations(log) == 1
    # a changed argument and a changed parameter: computed
    assert study(PAPER, 3.0) == pytest.approx(3 * 2.85)
    assert _computations(log) == 2
    changed = PAPER.updated({"Rs": 3.0})
    assert not study.in_cache(changed)
    assert study(changed) == pytest.approx(6.0)
    assert _computations(log) == 3
    # a parameter that does not enter this study still changes the key: the
    # cache does not know what a study reads
    study(PAPER.updated({"J": 0.0024}))
    assert _computations(log) == 4


def test_changed_package_source_misses(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    log = tmp_path / "b.log"
    study = cache.cached(_counted(log), location=tmp_path / "results")
    study(PAPER)
    study(PAPER)
    assert _computations(log) == 1
    # the key holds the hash of every file of the package: another hash is
    # another key, the old one still hits
    original = caching.package_source_hash()
    monkeypatch.setattr(cache, "package_source_hash", lambda: "0" * 64)
    study(PAPER)
    assert _computations(log) == 2
    monkeypatch.setattr(cache, "package_source_hash", lambda: original)
    study(PAPER)
    assert _computations(log) == 2
    # and the library versions are part of it too
    monkeypatch.setattr(cache, "environment", lambda: (("numpy", "0.0"),))
    study(PAPER)
    assert _computations(log) == 3


def test_an_edited_file_changes_the_package_hash(tmp_path: Path) -> None:
    """What the key holds: an unchanged copy of the package has the
    checkout's hash (a wheel, a temporary copy find the same results), an
    edit of any one file, code or data, gives another."""
    copy = tmp_path / "spmsm"
    shutil.copytree(caching.PACKAGE_DIR, copy,
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc"))
    # lru-cached per folder: call the undecorated function
    hash_of = caching.package_source_hash.__wrapped__
    assert hash_of(copy) == hash_of(caching.PACKAGE_DIR)
    report = copy / "report" / "format.py"
    report.write_text(report.read_text(encoding="utf-8") + "\n# an edit\n", encoding="utf-8")
    edited = hash_of(copy)
    assert edited != hash_of(caching.PACKAGE_DIR)
    data = next((copy / "fe" / "data").glob("*.csv"))
    data.write_bytes(data.read_bytes() + b"\n")
    assert hash_of(copy) not in (edited, hash_of(caching.PACKAGE_DIR))


def test_the_fe_studies_are_keyed_on_their_own_code(tmp_path: Path) -> None:
    """The finite-element studies' key is the hash of their import closure:
    an edit outside it (a report module) leaves it, an edit of a file in it
    (the mesher) or of its B-H data changes it; the studies of the rest of
    the package keep the whole package's hash."""
    copy = tmp_path / "spmsm"
    shutil.copytree(caching.PACKAGE_DIR, copy,
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc"))
    hash_of = caching.closure_source_hash.__wrapped__
    names = {p.relative_to(copy).as_posix() for p in caching.import_closure("spmsm.fe.study", copy)}
    assert {"fe/study.py", "fe/mesh.py", "base/frames.py"} <= names
    assert not any(n.startswith(("report/", "studies/", "sim/", "cli/")) for n in names)
    before = hash_of("spmsm.fe.study", copy)
    assert before == hash_of("spmsm.fe.study", caching.PACKAGE_DIR)
    report = copy / "report" / "format.py"
    report.write_text(report.read_text(encoding="utf-8") + "\nAN_EDIT = 1\n", encoding="utf-8")
    assert hash_of("spmsm.fe.study", copy) == before
    mesh = copy / "fe" / "mesh.py"
    mesh.write_text(mesh.read_text(encoding="utf-8") + "\nAN_EDIT = 1\n", encoding="utf-8")
    edited = hash_of("spmsm.fe.study", copy)
    assert edited != before
    data = next((copy / "fe" / "data").glob("*.csv"))
    data.write_bytes(data.read_bytes() + b"\n")
    assert hash_of("spmsm.fe.study", copy) not in (edited, before)
    from spmsm.fe import study as fe_study
    from spmsm.studies import tables
    assert cache._source_key(fe_study.run_fe).endswith(
        caching.closure_source_hash("spmsm.fe.study", opaque=cache.FE_OPAQUE_MODULES))
    assert cache._source_key(tables.table5) == caching.package_source_hash()


def test_the_fe_studies_key_is_their_code_not_their_prose(tmp_path: Path) -> None:
    """Comments, docstrings (module, function and attribute ones) and blank
    lines of the FE code leave its key; a changed number, a changed error
    message or a new statement change it, and so does a changed string
    that is a value (an f-string statement is kept as code)."""
    copy = tmp_path / "spmsm"
    shutil.copytree(caching.PACKAGE_DIR, copy,
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc"))
    hash_of = caching.closure_source_hash.__wrapped__
    before = hash_of("spmsm.fe.study", copy)
    path = copy / "fe" / "parameters.py"
    text = path.read_text(encoding="utf-8")

    def hash_with(new_text: str) -> str:
        path.write_text(new_text, encoding="utf-8")
        return hash_of("spmsm.fe.study", copy)

    assert 'MU0 = 4e-7 * math.pi\n"""Vacuum permeability, H/m."""' in text
    prose = ('"""A new module text."""\n' + text.split('"""', 2)[2]
             .replace('"""Vacuum permeability, H/m."""', '"""mu_0, H/m:\n\n  the vacuum\'s."""')
             .replace("MU0 = 4e-7 * math.pi\n", "MU0 = 4e-7 * math.pi   # mu_0\n\n\n"))
    assert prose != text
    assert hash_with(prose) == before
    for code in (text.replace("MU0 = 4e-7 * math.pi", "MU0 = 4.0e-7 * math.pi"),
                 text.replace("unknown FE parameter", "unknown FE name"),
                 text + "\nAN_EDIT = 1\n",
                 text + '\nf"{MU0}"\n'):
        assert code != text
        assert hash_with(code) != before
    assert hash_with(text) == before


def test_the_fe_studies_see_the_parameters_only_through_their_values(tmp_path: Path) -> None:
    """A new parameter (a field of a group outside the motor, defined in
    model/reading.py or model/parameter_groups.py) or another value of the
    controller's reading leaves the FE studies' key; another motor value or
    magnet temperature, or an edit of the FE code, changes it."""
    from spmsm.fe import maps
    from spmsm.fe.parameters import FEParams

    copy = tmp_path / "spmsm"
    shutil.copytree(caching.PACKAGE_DIR, copy,
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.nbi", "*.nbc"))
    hash_of = caching.closure_source_hash.__wrapped__
    opaque = cache.FE_OPAQUE_MODULES
    before = hash_of("spmsm.fe.maps", copy, opaque)
    names = {p.relative_to(copy).as_posix()
             for p in caching.import_closure("spmsm.fe.maps", copy, opaque)}
    assert "fe/maps.py" in names
    for reached_through_parameters in ("model/parameters.py", "model/parameter_groups.py",
                                       "model/reading.py", "model/parameter_rules.py",
                                       "base/options.py"):
        assert reached_through_parameters not in names, reached_through_parameters
    reading = copy / "model" / "reading.py"
    text = reading.read_text(encoding="utf-8")
    assert '    fw_margin: float = 0.95\n' in text
    reading.write_text(text.replace('    fw_margin: float = 0.95\n',
                                    '    fw_margin: float = 0.95\n    a_new_name: float = 1.0\n'),
                       encoding="utf-8")
    assert hash_of("spmsm.fe.maps", copy, opaque) == before
    assert hash_of("spmsm.fe.maps", copy) != hash_of("spmsm.fe.maps", caching.PACKAGE_DIR)
    mesh = copy / "fe" / "mesh.py"
    mesh.write_text(mesh.read_text(encoding="utf-8") + "\nAN_EDIT = 1\n", encoding="utf-8")
    assert hash_of("spmsm.fe.maps", copy, opaque) != before

    fe = FEParams()
    key = cache.call_key(maps.flux_maps, PAPER, fe)
    assert cache.call_key(maps.flux_maps, PAPER.updated(
        {"reading": "practice", "field_weakening": "feedforward", "n_ref": 900.0,
         "T_winding_C": 80.0}), fe) == key
    for change in ({"psi_f": 0.33}, {"iq_max": 15.0}, {"T_magnet_C": 60.0},
                   {"alpha_Br": -0.001}):
        assert cache.call_key(maps.flux_maps, PAPER.updated(change), fe) != key, change
    assert cache.call_key(maps.flux_maps, PAPER, fe.updated(skew_deg=15.0)) != key


def test_the_fe_code_reads_only_its_inputs_of_a_parameters() -> None:
    """What the FE key's view holds (:func:`spmsm.fe.parameters.fe_motor_inputs`)
    is all the FE code reads: every ``params.X`` in spmsm/fe is the motor
    group or one of the plant values of the view."""
    import ast

    from spmsm.fe.parameters import FE_PLANT_INPUTS

    allowed_plant = {*FE_PLANT_INPUTS, "Br_factor"}
    seen = set()
    for path in sorted((caching.PACKAGE_DIR / "fe").glob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        parents = {c: n for n in ast.walk(tree) for c in ast.iter_child_nodes(n)}
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id == "params"):
                where = f"{path.name}:{node.lineno}"
                assert node.attr in ("motor", "plant"), f"{where}: params.{node.attr}"
                if node.attr == "plant":
                    up = parents[node]
                    assert isinstance(up, ast.Attribute) and up.attr in allowed_plant, where
                    seen.add(up.attr)
                seen.add(node.attr)
    assert {"motor", "plant"} <= seen


def test_a_closure_keyed_study_reaches_no_study_by_name() -> None:
    """Every module keyed on its own import closure reaches neither this
    cache module nor the package's lazy top level, which import studies by
    name (a closure through them would miss the code of those studies)."""
    for module in cache.CLOSURE_KEYED_MODULES:
        names = {p.relative_to(caching.PACKAGE_DIR).as_posix()
                 for p in caching.import_closure(module)}
        assert "studies/cache.py" not in names, module
        assert "__init__.py" not in names, module


def test_switched_off_computes_every_time(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    log = tmp_path / "c.log"
    study = cache.cached(_counted(log), location=tmp_path / "results")
    monkeypatch.setenv(cache.ENV_SWITCH, "off")
    study(PAPER)
    study(PAPER)
    assert _computations(log) == 2
    assert not (tmp_path / "results").exists()
    assert not study.in_cache(PAPER)
    nowhere = cache.cached(_counted(log), location=None)
    monkeypatch.delenv(cache.ENV_SWITCH)
    nowhere(PAPER)
    nowhere(PAPER)
    assert _computations(log) == 4


def test_a_cached_study_is_the_study(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Loaded from disk, a study's result equals the one computed, and is a
    new object each time."""
    from spmsm.studies import tables

    monkeypatch.setattr(cache, "results_dir", lambda: tmp_path / "results")
    cases = {"Rs x1.2": {"Rs": 1.2}, "J x1.5": {"J": 1.5}}
    first = cache.table6(PAPER, cases)
    again = cache.table6(PAPER, cases)
    assert cache.table6.in_cache(PAPER, cases)
    assert first.equals(tables.table6(PAPER, cases)) and again.equals(first)
    assert again is not first
    # the order of Table 6's cases is the order of its rows: another order is another key
    swapped = dict(reversed(list(cases.items())))
    assert not cache.table6.in_cache(PAPER, swapped)
    assert list(cache.table6(PAPER, swapped).index) == list(swapped)


KEY_SCRIPT = """
import joblib
from spmsm.model.parameters import PAPER
from spmsm.studies import cache, tables
p = PAPER.updated({"reading": "practice", "J": 0.0015})
print(joblib.hash(cache.call_key(tables.table6, p, {"a": {"Rs": 1.2}})))
"""


def test_the_key_is_the_same_in_every_process() -> None:
    """A Parameters holds a frozenset (the names derived from the motor),
    whose order changes with the string hash seed; the key does not."""
    keys = set()
    for seed in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=seed, PYTHONPATH=str(ROOT))
        out = subprocess.run([sys.executable, "-c", KEY_SCRIPT], env=env, capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        keys.add(out.stdout.strip())
    assert len(keys) == 1


SLOW_MODULE = """
import time
from spmsm.model.parameters import PAPER
from spmsm.studies import cache

def slow(x, log):
    with open(log, "a") as fh:
        fh.write("computed\\n")
    time.sleep(1.0)
    return x * 2

if __name__ == "__main__":
    import sys
    f = cache.cached(slow, location=sys.argv[1])
    print(f(21, sys.argv[2]))
"""


def test_two_processes_compute_one_key_once(tmp_path: Path) -> None:
    """Notebooks executed side by side ask for the same study: the second
    waits for the first and loads its result."""
    script = tmp_path / "slowstudy.py"
    script.write_text(textwrap.dedent(SLOW_MODULE), encoding="utf-8")
    log = tmp_path / "slow.log"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join((str(ROOT), str(tmp_path))))
    procs = [subprocess.Popen([sys.executable, str(script), str(tmp_path / "results"), str(log)],
                              env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=120) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    assert [o[0].strip() for o in outs] == ["42", "42"]
    assert _computations(log) == 1
