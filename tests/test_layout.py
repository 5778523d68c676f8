"""The package's architecture: layers import downwards only, no import cycle,
and the public API of ``import spmsm``."""

from __future__ import annotations

import ast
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
