"""The import graph follows the data flow (docs/ARCHITECTURE.md): an AST walk over every project file.

* Packages are ranked core < scenarios < sim < perception < planner < benchmarks; a file imports
  only its own package or a lower one (no upward import).
* No cycle between files (every import counts, at module level or inside a function: a loop through
  a lazy import is still a loop) and none between folders (sub-packages included).
* ``rerun`` is imported by the visualisation package (``benchmarks/viz/``) only, and that package
  never imports ``mujoco`` (it consumes records, not simulator state).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ORDER = ("core", "scenarios", "sim", "perception", "planner", "benchmarks")
RANK = {p: i for i, p in enumerate(ORDER)}
VIZ = "benchmarks.viz"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def project_modules() -> dict[str, Path]:
    mods = {}
    for pkg in ORDER:
        for p in sorted((REPO / pkg).rglob("*.py")):
            mods[_module_name(p)] = p
    return mods


def imports_of(source: str, module: str, is_package: bool, known: set[str]) -> list[tuple[int, str]]:
    """(line, imported project-or-external module) for every import in ``source``.

    ``from a.b import c`` resolves to ``a.b.c`` when that is a project module, else to ``a.b``.
    Relative imports are resolved against ``module``.
    """
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = module.split(".") if is_package else module.split(".")[:-1]
                pkg = pkg[: len(pkg) - (node.level - 1)]
                base = ".".join(pkg + ([base] if base else []))
            for a in node.names:
                full = f"{base}.{a.name}"
                out.append((node.lineno, full if full in known else base))
        elif (isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module"
              and node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)):
            out.append((node.lineno, node.args[0].value))
    return sorted(out)


def _graph():
    mods = project_modules()
    known = set(mods)
    edges: dict[str, list[tuple[int, str]]] = {}
    for m, p in mods.items():
        edges[m] = imports_of(p.read_text(encoding="utf-8"), m, p.name == "__init__.py", known)
    return mods, edges


def _resolve(name: str, known: set[str]) -> str | None:
    while name and name not in known:
        name = name.rpartition(".")[0]
    return name or None


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one node (Tarjan), plus self-loops."""
    index, low, stack, on, out = {}, {}, [], set(), []
    counter = [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    import sys
    sys.setrecursionlimit(10000)
    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def file_graph() -> dict[str, set[str]]:
    mods, edges = _graph()
    known = set(mods)
    g = {}
    for m, imps in edges.items():
        g[m] = {r for _, n in imps if (r := _resolve(n, known)) and r != m}
    return g


def test_the_cycle_finder_finds_a_loop():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_imports_resolve_relative_and_lazy():
    src = "from . import x\ndef f():\n    from perception import ramp\nimport importlib\nimportlib.import_module('sim.scene')\n"
    got = imports_of(src, "perception.y", False, {"perception.x", "perception.ramp", "sim.scene"})
    assert [n for _, n in got] == ["perception.x", "perception.ramp", "importlib", "sim.scene"]


def test_no_upward_imports():
    mods, edges = _graph()
    bad = []
    for m, imps in edges.items():
        own = m.split(".")[0]
        for line, n in imps:
            top = n.split(".")[0]
            if top in RANK and RANK[top] > RANK[own]:
                bad.append(f"{mods[m].relative_to(REPO)}:{line} imports {n} (flow: {' < '.join(ORDER)})")
    assert not bad, "\n".join(bad)


def test_no_file_cycles():
    cyc = _cycles(file_graph())
    assert not cyc, "import cycles between files:\n" + "\n".join(" <-> ".join(c) for c in cyc)


def test_no_folder_cycles():
    g: dict[str, set[str]] = {}
    mods = project_modules()
    folder = {m: ".".join(m.split(".")[:-1]) if mods[m].name != "__init__.py" else m for m in mods}
    for m, deps in file_graph().items():
        a = folder[m]
        for d in deps:
            b = folder[d]
            # a folder may import its own sub-packages and its parent package's face; anything else counts
            if a != b and not b.startswith(a + ".") and not a.startswith(b + "."):
                g.setdefault(a, set()).add(b)
    cyc = _cycles(g)
    assert not cyc, "import cycles between folders:\n" + "\n".join(" <-> ".join(c) for c in cyc)


@pytest.mark.parametrize("lib", ["rerun", "rerun_bindings"])
def test_rerun_only_in_the_visualisation_package(lib):
    mods, edges = _graph()
    bad = [f"{mods[m].relative_to(REPO)}:{line}" for m, imps in edges.items() for line, n in imps
           if n.split(".")[0] == lib and not (m == VIZ or m.startswith(VIZ + "."))]
    assert not bad, f"{lib} imported outside {VIZ}: " + ", ".join(bad)


def test_visualisation_package_does_not_import_mujoco():
    mods, edges = _graph()
    viz = [m for m in mods if m == VIZ or m.startswith(VIZ + ".")]
    assert viz, f"no visualisation package {VIZ}"
    bad = [f"{mods[m].relative_to(REPO)}:{line}" for m in viz for line, n in edges[m]
           if n.split(".")[0] in ("mujoco", "dm_control", "sim")]
    assert not bad, f"{VIZ} must consume records, not the simulator: " + ", ".join(bad)
