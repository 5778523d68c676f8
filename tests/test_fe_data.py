"""The shipped FE results of the paper's motor (spmsm.studies.fe_data) and
the data format they are written in (spmsm.studies.codec).

* the format reads back what it wrote, builds no class outside the
  package, and refuses a corrupt, truncated or wrong-shaped file with one
  line that names it (exit status 2 on the command line);
* every shipped file is current: its key is the one the FE code and its
  inputs give now (this test fails when a file is stale), and a changed FE
  input or an edit of the FE code makes it stale (the anti-tests);
* a cached FE study of the paper's motor returns the shipped result
  without solving anything;
* a sample of every shipped result is recomputed from scratch by the FE
  solver (``tests/test_fe_data_samples.py``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import scipy.sparse as sp

from spmsm.fe.parameters import FEParams
from spmsm.studies import codec, fe_data, fe_data_refresh

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = fe_data.entries()


def shipped_ids() -> list[str]:
    return [e.path.name for e in SHIPPED]


# -- the format -------------------------------------------------------------------

def _sample_value():
    frame = pd.DataFrame({"n_rpm": [50.0, 300.0, math.nan], "count": [1, 2, 3],
                          "case": ["a", "b", "c"]}, index=pd.Index(["x", "y", "z"], name="k"))
    frame.attrs["doubled_fe_s"] = 12.5
    return {"frame": frame, "series": pd.Series([1.5, 2.5], name="s"),
            "multi": frame.set_index(["case", "count"]),
            "array": np.arange(12.0).reshape(3, 4), "ints": np.arange(5, dtype=np.int32),
            "sparse": sp.random(6, 5, density=0.4, format="csr", random_state=1),
            "scalar": np.float64(0.1), "count": np.int64(7), "flag": np.bool_(True),
            "tuple": (1, "two", 3.0), "keys": {1: "one", (2, 3): "pair"},
            "inf": math.inf, "none": None, "fe": FEParams(skew_deg=15.0),
            "strings": np.array(["ab", "cd"])}


def _assert_same(a, b) -> None:
    assert type(a) is type(b), (type(a), type(b))
    if isinstance(a, pd.DataFrame):
        pd.testing.assert_frame_equal(a, b)
        assert a.attrs == b.attrs
    elif isinstance(a, pd.Series):
        pd.testing.assert_series_equal(a, b)
    elif isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
    elif sp.issparse(a):
        assert a.format == b.format and (a != b).nnz == 0
    elif isinstance(a, dict):
        assert list(a) == list(b)
        for k in a:
            _assert_same(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _assert_same(x, y)
    else:
        assert a == b or (a != a and b != b)


def test_the_format_reads_back_what_it_wrote(tmp_path: Path) -> None:
    value = _sample_value()
    path = codec.write(tmp_path / "x.npz", {"study": "test"}, {"result": value})
    header, parts = codec.read(path)
    assert header["study"] == "test"
    _assert_same(value, parts["result"])


def test_the_format_builds_no_class_outside_the_package() -> None:
    for name in ("os:system", "subprocess:Popen", "builtins:eval"):
        with pytest.raises(codec.CodecError, match="refusing"):
            codec.decode({"__dataclass__": name, "fields": {}}, {})
    with pytest.raises(codec.CodecError, match="not a dataclass"):
        codec.decode({"__dataclass__": "spmsm.studies.codec:write", "fields": {}}, {})
    with pytest.raises(codec.CodecError, match="cannot store"):
        codec.encode(object())


def _one_shipped(tmp_path: Path) -> Path:
    if not SHIPPED:
        pytest.skip("no shipped FE results")
    small = min((e for e in SHIPPED if e.header["arrays"]), key=lambda e: e.path.stat().st_size)
    folder = tmp_path / "shipped"
    folder.mkdir()
    return Path(shutil.copy2(small.path, folder / small.path.name))


def _rewrite_member(path: Path, member: str, data: bytes) -> None:
    with zipfile.ZipFile(path) as z:
        items = {n: z.read(n) for n in z.namelist()}
    items[member] = data
    with zipfile.ZipFile(path, "w") as z:
        for n, d in items.items():
            z.writestr(n, d)


def _array_bytes(a: np.ndarray) -> bytes:
    import io
    buf = io.BytesIO()
    np.save(buf, a, allow_pickle=False)
    return buf.getvalue()


def _first_array(path: Path) -> tuple[str, np.ndarray]:
    meta = codec.read_header(path)
    name = max(meta["arrays"], key=lambda n: np.prod(meta["arrays"][n][1]))
    with np.load(path) as z:
        return name, z[name]


@pytest.mark.parametrize("damage", ["truncated", "flipped", "reshaped", "not_a_zip"])
def test_a_damaged_file_is_one_line_naming_it_and_exit_2(tmp_path: Path, cli, damage) -> None:
    """Whatever the damage, the command line stops with one line that names
    the file and exit status 2, and the loader raises the same error."""
    path = _one_shipped(tmp_path)
    if damage == "truncated":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif damage == "not_a_zip":
        path.write_bytes(b"flux maps, honestly")
    else:
        name, a = _first_array(path)
        if damage == "flipped":
            b = a.copy()
            b.flat[len(b.flat) // 2] += 1.0 if b.dtype.kind == "f" else 1
        else:
            b = a.reshape(-1)[:-1] if a.size > 1 else np.zeros(2, a.dtype)
        _rewrite_member(path, f"{name}.npy", _array_bytes(b))
    got = cli("fe-data", "--dir", str(path.parent))
    assert got.returncode == 2, got.stdout + got.stderr
    lines = got.stderr.strip().splitlines()
    assert len(lines) == 1 and path.name in lines[0], got.stderr
    fe_data._index.cache_clear()
    with pytest.raises(fe_data.ShippedDataError, match=path.name):
        fe_data.load(path)


# -- the shipped files against the code ---------------------------------------------------

def test_results_are_shipped() -> None:
    """The flux maps, the ripple map and its doubled grid, the skew check,
    the cogging sweep and the calibration sweeps are among them."""
    studies = {e.key.study.rsplit(".", 1)[-1] for e in SHIPPED}
    assert {"flux_maps", "run_fe", "cogging_sweep", "inverse_calibration",
            "sensitivity_with_end_winding", "load_sampling"} <= studies
    thetas = set()
    for e in SHIPPED:
        if e.key.study.endswith("flux_maps"):
            fe = fe_data_refresh.arguments_of(e)["fe"]
            thetas.add((fe.map_n_id, fe.map_n_iq, fe.map_n_theta))
    assert {(7, 9, 24), (7, 9, 60), (13, 17, 120)} <= thetas, thetas


@pytest.mark.parametrize("path", [e.path for e in SHIPPED], ids=shipped_ids())
def test_every_shipped_file_is_current(path: Path) -> None:
    """Fails when a shipped file is stale: its key is no longer the one the
    FE code and its inputs give (``python -m spmsm fe-data --refresh``)."""
    [state] = [s for s in fe_data_refresh.states() if s.path == path]
    assert state.state == fe_data_refresh.CURRENT, (
        f"{path.name} is stale ({state.why}): run `python -m spmsm fe-data --refresh`")
    header = codec.read_header(path)
    assert header["environment"]["numpy"] and header["code_hash"] and header["inputs_hash"]


def test_a_changed_fe_input_misses_the_shipped_file() -> None:
    """Anti-test: one FE input moved by 0.1 % gives another key, and the
    lookup finds no shipped result for it."""
    entry = next(e for e in SHIPPED if e.key.study.endswith("flux_maps"))
    arguments = fe_data_refresh.arguments_of(entry)
    assert fe_data_refresh.current_key(entry.key.study, arguments) == entry.key
    moved = dict(arguments, fe=arguments["fe"].updated(Br=arguments["fe"].Br * 1.001))
    key = fe_data_refresh.current_key(entry.key.study, moved)
    assert key.code_hash == entry.key.code_hash and key.inputs_hash != entry.key.inputs_hash
    assert fe_data.lookup(key) == (False, None)


def test_an_edit_of_the_fe_code_makes_every_file_stale(tmp_path: Path) -> None:
    """Anti-test: in a copy of the package whose FE solver has one more
    statement, ``fe-data`` reports every file stale (FE code changed) and
    exits 1; an edit outside the FE code, or of a comment of the FE code,
    leaves them current."""
    if not SHIPPED:
        pytest.skip("no shipped FE results")
    copy = tmp_path / "pkg"
    shutil.copytree(ROOT / "spmsm", copy / "spmsm",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    env = dict(os.environ, PYTHONPATH=str(copy))

    def fe_data_cli() -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "spmsm", "fe-data"], cwd=copy, env=env,
                              capture_output=True, text=True, timeout=300)

    report = copy / "spmsm" / "report" / "figures.py"
    report.write_text(report.read_text() + "\nAN_EDIT_OUTSIDE_THE_FE_CODE = 1\n")
    same = fe_data_cli()
    assert same.returncode == 0, same.stdout + same.stderr
    solver = copy / "spmsm" / "fe" / "solver.py"
    solver.write_text(solver.read_text() + "\n# a comment of the FE code\n")
    same = fe_data_cli()
    assert same.returncode == 0, same.stdout + same.stderr
    solver.write_text(solver.read_text() + "\nAN_EDIT_OF_THE_FE_CODE = 1\n")
    got = fe_data_cli()
    assert got.returncode == 1, got.stdout + got.stderr
    lines = [ln for ln in got.stdout.splitlines() if ln.startswith("stale")]
    assert len(lines) == len(SHIPPED) and all("FE code changed" in ln for ln in lines)


def test_a_cached_fe_study_of_the_papers_motor_returns_the_shipped_result(tmp_path: Path,
                                                                          monkeypatch) -> None:
    """With an empty results cache, ``cache.flux_maps`` of the paper's motor
    is the shipped file's result (nothing is solved: the solver is not
    called), and ``in_cache`` says so; ``SPMSM_FE_EXPORT`` writes the same
    file again."""
    from spmsm.fe import maps, solver
    from spmsm.model.parameters import PAPER
    from spmsm.studies import cache

    monkeypatch.setenv("SPMSM_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv(fe_data.EXPORT_ENV, str(tmp_path / "export"))

    def no_solve(*a, **k):
        raise AssertionError("the FE solver was called")

    monkeypatch.setattr(solver, "solve", no_solve)
    monkeypatch.setattr(solver, "build_problem", no_solve)
    monkeypatch.setattr(maps, "build_problem", no_solve)
    assert cache.flux_maps.in_cache(PAPER, FEParams())
    data = cache.flux_maps(PAPER, FEParams())
    assert data.psi_d.shape == (7, 9, 24)
    [entry] = [e for e in SHIPPED if e.key.study.endswith("flux_maps")
               and fe_data_refresh.arguments_of(e) == {"params": PAPER, "fe": FEParams()}]
    np.testing.assert_array_equal(data.psi_d, fe_data.load(entry.path).psi_d)
    exported = tmp_path / "export" / entry.path.name
    assert exported.is_file()
    assert codec.read_header(exported)["inputs_hash"] == entry.key.inputs_hash


def test_a_stale_file_is_recomputed_with_a_one_line_note(capsys) -> None:
    """A file whose study and inputs match but whose code hash does not is
    not used: one note on stderr naming it, and the call computes."""
    entry = SHIPPED[0] if SHIPPED else pytest.skip("no shipped FE results")
    other = dataclasses.replace(entry.key, code_hash="0" * 64)
    fe_data._NOTED.discard(str(entry.path))
    assert fe_data.lookup(other) == (False, None)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and entry.path.name in err[0] and "stale" in err[0]


def test_the_header_states_its_provenance() -> None:
    for e in SHIPPED:
        h = e.header
        assert set(h) >= {"study", "inputs_hash", "code_hash", "environment", "computed_s",
                          "written", "arrays", "trees"}
        assert json.dumps(h["trees"]["inputs"])          # what the FE read, readable


TINY = dict(band_steps=120, mesh_scale=2.0, map_n_id=2, map_n_iq=3, map_n_theta=4)
"""A flux map of 24 solves on the coarse test mesh: a shipped file made in a test."""


def test_refresh_recomputes_the_stale_files_and_says_which(tmp_path: Path, cli) -> None:
    """A folder with one current and one stale file (its code hash not the
    code's): ``fe-data --refresh`` recomputes only the stale one, names it,
    and leaves both current; the recomputed result is the study's."""
    from spmsm.fe import maps
    from spmsm.model.parameters import PAPER
    from spmsm.studies import cache

    fe = FEParams(**TINY)
    study = maps.flux_maps
    results = {}
    for n_theta, code in ((4, None), (2, "0" * 64)):
        args = {"params": PAPER, "fe": fe.updated(map_n_theta=n_theta)}
        keyed, _ = cache.key_arguments(study, (), args)
        key = cache.shipped_key(study, keyed)
        results[n_theta] = study(**args, workers=1)
        if code is not None:
            key = dataclasses.replace(key, code_hash=code)
        fe_data.write(tmp_path, key, keyed, results[n_theta], 1.0,
                      cache.fe_inputs_view(study, keyed))
    before = cli("fe-data", "--dir", str(tmp_path))
    assert before.returncode == 1
    assert sum(ln.startswith("stale") for ln in before.stdout.splitlines()) == 1
    got = cli("fe-data", "--dir", str(tmp_path), "--refresh")
    assert got.returncode == 0, got.stderr
    stale = [ln for ln in got.stdout.splitlines() if ln.startswith("stale")]
    assert len(stale) == 1 and "FE code changed" in stale[0] and "recomputed" in stale[0]
    assert "2 shipped FE result(s), 1 stale, recomputed" in got.stdout
    fe_data._index.cache_clear()
    assert all(s.state == fe_data_refresh.CURRENT for s in fe_data_refresh.states(tmp_path))
    [entry] = [e for e in fe_data.entries(tmp_path)
               if fe_data_refresh.arguments_of(e)["fe"].map_n_theta == 2]
    np.testing.assert_array_equal(fe_data.load(entry.path).psi_d, results[2].psi_d)
