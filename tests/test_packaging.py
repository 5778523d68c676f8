"""The package as a user installs it: a wheel built from the sources, installed
with ``pip install --no-deps`` into a throwaway environment that has only the
runtime packages, and used from outside the repository."""

from __future__ import annotations

import ast
import importlib.metadata as md
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))


def _requirement_name(req: str) -> str:
    return re.split(r"[<>=!~;\[ ]", req, maxsplit=1)[0].strip().lower().replace("_", "-")


def _third_party_imports() -> dict[str, set[str]]:
    """Top-level modules imported by the package that are neither the
    standard library nor spmsm itself, with the files importing them."""
    found: dict[str, set[str]] = {}
    for path in (ROOT / "spmsm").rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            for name in names:
                top = name.split(".")[0]
                if top != "spmsm" and top not in sys.stdlib_module_names:
                    found.setdefault(top, set()).add(str(path.relative_to(ROOT)))
    return found


def test_every_imported_package_is_a_declared_dependency():
    project = PYPROJECT["project"]
    declared = {_requirement_name(r) for r in project["dependencies"]}
    optional = {_requirement_name(r) for reqs in project.get("optional-dependencies", {}).values()
                for r in reqs}
    dists = md.packages_distributions()
    missing = {}
    for module, files in _third_party_imports().items():
        names = {d.lower().replace("_", "-") for d in dists.get(module, [module])}
        if not names & (declared | optional):
            missing[module] = sorted(files)
    assert not missing, f"imported but not declared in pyproject.toml: {missing}"
    # the runtime ones must be runtime dependencies, not only an extra
    book_only = {"papermill", "jupyter_client", "nbformat", "jupyter_book", "nbclient",
                 "IPython"}   # IPython: fmt.show in the notebooks
    runtime = {m for m in _third_party_imports() if m not in book_only}
    for module in runtime:
        names = {d.lower().replace("_", "-") for d in dists.get(module, [module])}
        assert names & declared, f"'{module}' is needed at run time but only optional"


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """A venv holding only the built wheel; the runtime packages come from the
    test's own environment through a path file (not the editable spmsm)."""
    work = tmp_path_factory.mktemp("install")
    src = work / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    shutil.copytree(ROOT / "spmsm", src / "spmsm",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    wheels = work / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps",
                    "--no-build-isolation", "-w", str(wheels), str(src)], check=True)
    venv = work / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    wheel = next(wheels.glob("spmsm-*.whl"))
    subprocess.run([str(py), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
                    str(wheel)], check=True)
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          check=True, capture_output=True, text=True).stdout.strip()
    Path(site, "runtime-packages.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    return py


def _run(py: Path, *args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([str(py), *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=600)


def test_the_wheel_declares_its_dependencies_and_they_are_met(installed, tmp_path):
    out = _run(installed, "-c", "import importlib.metadata as m; print('\\n'.join(m.requires('spmsm')))",
               cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert {_requirement_name(r) for r in out.stdout.split("\n") if r and "extra" not in r} >= {
        "numpy", "scipy", "pandas", "numba", "control", "pyyaml"}
    check = _run(installed, "-m", "pip", "check", cwd=tmp_path)
    assert check.returncode == 0, check.stdout + check.stderr


def test_tables_and_the_api_run_outside_the_repository(installed, tmp_path):
    res = _run(installed, "-m", "spmsm", "tables", "--out", "out", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "sweep.csv", "table4.csv", "table5.csv", "table6.csv"]
    code = ("import spmsm, pathlib; p = spmsm.load_parameters({'J': 0.0024}); "
            "r = spmsm.simulate(p, spmsm.matched(p)); "
            "print(pathlib.Path(spmsm.__file__).parent, r.status, round(r.metrics['load_drop_rpm'], 1))")
    res = _run(installed, "-c", code, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    where, stat, drop = res.stdout.split()
    assert Path(where).is_relative_to(installed.parent.parent)        # the wheel, not the checkout
    assert stat in ("ok", "limited") and 0.0 < float(drop) < 1500.0


def test_the_wheel_ships_the_fe_results_and_they_are_current(installed, tmp_path):
    """Every shipped FE result is in the wheel, and the installed package
    finds them all current (its FE code is the checkout's)."""
    shipped = sorted(p.name for p in (ROOT / "spmsm" / "studies" / "shipped").glob("*.npz"))
    res = _run(installed, "-m", "spmsm", "fe-data", cwd=tmp_path)
    assert res.returncode == 0, res.stdout + res.stderr
    listed = sorted(ln.split()[1] for ln in res.stdout.splitlines() if ln.startswith("current"))
    assert listed == shipped and shipped
