"""The package's architecture: layers import downwards only, no import cycle,
modules of one concept, a kernel of small pieces that compiles only what runs,
and the public API of ``import spmsm``."""

from __future__ import annotations

import ast
import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "spmsm"

LAYERS = ("base", "paper", "model", "control", "sim", "fe", "studies", "report", "cli")
"""Bottom to top: a module may import its own layer and those below it."""


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path) -> set[str]:
    """Every spmsm module ``path`` imports at run time, at module level or
    inside a function (imports for type checkers only do not count)."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    tree = ast.parse(path.read_text(encoding="utf-8"))
    typing_only = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
                   and ast.unparse(block.test) in ("TYPE_CHECKING", "typing.TYPE_CHECKING")
                   for stmt in block.body for n in ast.walk(stmt)}
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("spmsm"))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            if not module.startswith("spmsm"):
                continue
            for alias in node.names:          # "from spmsm.sim import status" imports a module
                sub = f"{module}.{alias.name}"
                out.add(sub if (ROOT / Path(*sub.split("."))).with_suffix(".py").exists()
                        or (ROOT / Path(*sub.split("."))).is_dir() else module)
    return out


MODULES = {_module_name(p): p for p in PACKAGE.rglob("*.py")}
GRAPH = {name: _imports(path) for name, path in MODULES.items()}


def _layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else None


def test_every_module_sits_in_a_layer():
    loose = [m for m in MODULES if _layer(m) is None and m not in ("spmsm", "spmsm.__main__")]
    assert not loose, f"modules outside the layers {LAYERS}: {loose}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _layer(m) is not None))
def test_layers_import_downwards_only(module):
    mine = _layer(module)
    upward = sorted(i for i in GRAPH[module]
                    if i not in ("spmsm",) and (_layer(i) is None or _layer(i) > mine))
    assert not upward, f"{module} (layer {LAYERS[mine]}) imports upwards: {upward}"
    if LAYERS[mine] == "paper":
        assert all(LAYERS[_layer(i)] == "paper" for i in GRAPH[module]), "the paper's data imports nothing"


def test_no_import_cycle():
    known = {m for m in MODULES}

    def targets(m):
        return [t for t in GRAPH[m] if t in known and t != m and not
                (MODULES[m].name == "__init__.py" and t.startswith(m + "."))]

    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m):
        state[m] = 1
        stack.append(m)
        for t in targets(m):
            if t.startswith(m + ".") or m.startswith(t + "."):
                continue                    # a package and its own modules
            if state.get(t) == 1:
                cycle = stack[stack.index(t):] + [t]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if t not in state:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(known):
        if m not in state and m not in ("spmsm", "spmsm.__main__"):
            visit(m)


def test_the_public_api():
    import spmsm
    names = ("Motor", "Timing", "Scenario", "Reading", "Parameters", "PAPER", "load_parameters",
             "Gains", "matched", "schemes", "simulate", "simulate_batch", "sweep")
    missing = [n for n in names if not hasattr(spmsm, n)]
    assert not missing
    assert set(spmsm.__all__) <= set(dir(spmsm))
    assert isinstance(spmsm.matched(spmsm.PAPER), spmsm.Gains)
    assert set(spmsm.schemes(spmsm.PAPER)) == {"manual", "matched", "optimized"}


MAX_MODULE_LINES = 450
"""One concept per module: no module of the package is longer."""

MAX_COMPILED_LINES = 120
MAX_COMPILED_ARGS = 12
"""No compiled function (``@compiled``) is longer or takes more arguments:
the kernel is a sequence of small pieces, their inputs records."""


def test_every_module_is_one_concept_of_at_most_450_lines():
    long = {m: n for m, p in MODULES.items()
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES}
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


def _compiled_functions():
    for name, path in sorted(MODULES.items()):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef) and any(
                    "compiled" in ast.unparse(d) for d in node.decorator_list):
                yield name, node


def test_no_compiled_function_is_over_120_lines_or_12_arguments():
    found = list(_compiled_functions())
    assert len(found) > 40                        # the check sees the kernel's pieces
    big = [f"{m}.{f.name}: {f.end_lineno - f.lineno + 1} lines, {len(f.args.args)} arguments"
           for m, f in found if f.end_lineno - f.lineno + 1 > MAX_COMPILED_LINES
           or len(f.args.args) > MAX_COMPILED_ARGS]
    assert not big, big


FIRST_RUNS = """
from spmsm.model import fe_plant
from spmsm.model.parameters import PAPER
from spmsm.sim import inverter
from spmsm.sim.run import simulate
for change in ({}, {"inverter": "switching"}):
    run = simulate(PAPER.updated(change))
    print(len(fe_plant.fe_rk4_step.signatures), len(fe_plant.lookup.signatures),
          len(inverter.switching_step.signatures), len(inverter.plan_carrier.signatures))
"""


def test_the_first_run_compiles_no_code_of_the_map_or_the_switching_inverter(tmp_path):
    """A fresh process with an empty kernel cache: its first run, the
    paper's (dq plant, average inverter), compiles none of the flux map's or
    the switching inverter's compiled functions; anti-test: a second run
    with the switching inverter compiles the inverter's, and still none of
    the map's.  (One cold compile of two kernel paths: about 30 s.)"""
    import subprocess
    import sys
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    env.update(PYTHONPATH=str(ROOT), SPMSM_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", FIRST_RUNS], capture_output=True, text=True,
                         env=env, timeout=900, check=True).stdout.split()
    counts = [int(n) for n in out]
    assert counts[:4] == [0, 0, 0, 0], counts
    assert counts[4:6] == [0, 0] and counts[6] > 0 and counts[7] > 0, counts
