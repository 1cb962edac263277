"""The package's layout keeps its promises (README, "Layout"): one concern per module, none over 500 lines, and the
imports run one way (no circle), so a newcomer can follow them from the command line down to the core."""

import ast
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from tests.helpers import ROOT

PACKAGE = ROOT / "python" / "saucepan"
MAX_LINES = 500


def modules() -> dict[str, Path]:
    """Every module of the package by its dotted name (packages by their __init__)."""
    out = {}
    for p in sorted(PACKAGE.rglob("*.py")):
        parts = list(p.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def top_level_imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The package's modules that @a name imports when it is imported (its top-level statements, not the imports
    inside functions, which run later); ``from . import x`` counts x if it is a module."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package
            for _ in range(node.level - 1):
                base = base.rpartition(".")[0]
            base = (base + "." + node.module if node.module else base) if node.level else node.module
            found.add(base)
            found |= {f"{base}.{a.name}" for a in node.names}
    # importing a.b.c runs a and a.b first
    closed = set()
    for m in found:
        parts = m.split(".")
        closed |= {".".join(parts[:i]) for i in range(1, len(parts) + 1)}
    return {m for m in closed if m in known and m != name}


def test_no_module_is_over_500_lines():
    long = {n: len(p.read_text(encoding="utf-8").splitlines()) for n, p in modules().items()}
    long |= {f"addon.{p.stem}": len(p.read_text(encoding="utf-8").splitlines()) for p in (ROOT / "addon").rglob("*.py")}
    assert {n: k for n, k in long.items() if k > MAX_LINES} == {}


def test_the_imports_run_one_way():
    """No circle among the modules' top-level imports (a package's __init__ may import its own modules: it is
    the package's front door, and none of them imports it back)."""
    mods = modules()
    graph = {n: top_level_imports(n, p, set(mods)) for n, p in mods.items()}
    # a submodule importing a sibling goes through the package, which a parent's __init__ re-exports: the edge
    # from a module to its own ancestors is the import system's, not a dependency
    graph = {n: {m for m in deps if not n.startswith(m + ".")} for n, deps in graph.items()}
    state: dict[str, int] = {}
    circle: list[str] = []

    def visit(n, stack):
        state[n] = 1
        for m in sorted(graph[n]):
            if state.get(m) == 1:
                circle.extend(stack[stack.index(m):] + [n, m] if m in stack else [n, m])
                return True
            if m not in state and visit(m, stack + [n]):
                return True
        state[n] = 2
        return False

    for n in sorted(graph):
        if n not in state and visit(n, []):
            break
    assert circle == []


def test_every_module_imports_alone():
    """Each module imported first, in a fresh interpreter: a circle that the order of a test run hides shows up as
    'partially initialized module' here."""
    names = [n for n in modules() if n != "saucepan.__main__"]

    def alone(name):
        r = subprocess.run([sys.executable, "-c", f"import {name}"], capture_output=True, text=True, timeout=120)
        return name, r.returncode, r.stderr.strip().splitlines()[-1:] if r.returncode else []

    with ThreadPoolExecutor(2) as pool:
        failed = [(n, err) for n, code, err in pool.map(alone, names) if code]
    assert failed == []
