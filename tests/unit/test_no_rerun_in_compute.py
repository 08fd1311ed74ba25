"""Rerun apart from compute (docs/DESIGN house style): compute code never imports rerun.

* ``sim/``, ``perception/``, ``planner/`` and ``benchmarks/scoring.py``: no import of ``rerun`` (or
  ``rerun_bindings``, or the visualisation package ``benchmarks.viz``) anywhere in the file, at module
  level or inside a function.
* ``benchmarks/sweep.py``: no such import at module level (the runner hands it sinks; it never
  imports ``rerun`` itself).
* Importing every compute module in a fresh interpreter loads no rerun module (catches an import
  that arrives through another module).
"""

from __future__ import annotations

import ast
from pathlib import Path
import os
import subprocess
import sys

REPO = Path(__file__).resolve().parents[2]
COMPUTE_DIRS = ("sim", "perception", "planner")
COMPUTE_FILES = ("benchmarks/scoring.py",)
LAZY_ONLY = ("benchmarks/sweep.py",)
FORBIDDEN = ("rerun", "rerun_bindings", "rerun_sdk", "benchmarks.viz")


def _is_forbidden(name: str) -> bool:
    return any(name == f or name.startswith(f + ".") for f in FORBIDDEN)


def rerun_imports(source: str, filename: str = "<string>") -> list[tuple[int, str, bool]]:
    """(line, module, at_module_level) of every import of a forbidden module in ``source``.

    Module level means outside any function body (an import under ``if``/``try`` at the top level
    still runs on import and counts as module level).
    """
    tree = ast.parse(source, filename)
    found = []

    def visit(node, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            fn = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            names = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom) and child.module and child.level == 0:
                names = [child.module] + [f"{child.module}.{a.name}" for a in child.names]
            elif isinstance(child, ast.Call) and getattr(child.func, "attr", getattr(child.func, "id", "")) in (
                    "import_module", "__import__") and child.args and isinstance(child.args[0], ast.Constant):
                names = [str(child.args[0].value)]
            for n in names:
                if _is_forbidden(n):
                    found.append((child.lineno, n, not in_function))
                    break
            visit(child, fn)

    visit(tree, False)
    return found


def _compute_files() -> list[Path]:
    files = [p for d in COMPUTE_DIRS for p in sorted((REPO / d).rglob("*.py"))]
    return files + [REPO / f for f in COMPUTE_FILES]


def test_the_checker_catches_what_it_should():
    src = (
        "import numpy\n"
        "import rerun as rr\n"
        "try:\n    from rerun.blueprint import Blueprint\nexcept ImportError:\n    pass\n"
        "def f():\n    from benchmarks.viz.recorder import RerunSink\n    import importlib\n"
        "    importlib.import_module('rerun')\n"
        "from benchmarks import viz\n"
        "import rerunner\n"
        "import benchmarks.vizier\n"
    )
    got = rerun_imports(src)
    assert [(line, level) for line, _, level in got] == [(2, True), (4, True), (8, False), (10, False), (11, True)]


def test_compute_code_never_imports_rerun():
    assert _compute_files(), "no compute files found"
    bad = []
    for p in _compute_files():
        for line, mod, _ in rerun_imports(p.read_text(), str(p)):
            bad.append(f"{p.relative_to(REPO)}:{line}: imports {mod}")
    assert not bad, "compute code must not import rerun (log from benchmarks/viz/):\n" + "\n".join(bad)


def test_sweep_imports_the_recorder_only_lazily():
    for f in LAZY_ONLY:
        found = rerun_imports((REPO / f).read_text(), f)
        top = [(line, mod) for line, mod, level in found if level]
        direct = [(line, mod) for line, mod, _ in found if mod.split(".")[0] in ("rerun", "rerun_bindings")]
        assert not top, f"{f}: module-level import of {top}; import the recorder inside the function"
        assert not direct, f"{f}: imports rerun itself {direct}; only benchmarks/viz/ may"


def test_importing_compute_modules_loads_no_rerun():
    mods = []
    for d in COMPUTE_DIRS:
        for p in sorted((REPO / d).rglob("*.py")):
            rel = p.relative_to(REPO).with_suffix("")
            parts = list(rel.parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods.append(".".join(parts))
    mods += ["benchmarks.scoring", "benchmarks.sweep", "benchmarks.commands.table1"]
    code = (
        "import importlib, sys\n"
        f"mods = {mods!r}\n"
        "failed = []\n"
        "for m in mods:\n"
        "    try:\n        importlib.import_module(m)\n"
        "    except Exception as exc:\n        failed.append(f'{m}: {type(exc).__name__}: {exc}')\n"
        "loaded = sorted(m for m in sys.modules if m.split('.')[0] in ('rerun', 'rerun_bindings', 'rerun_sdk')"
        " or m.startswith('benchmarks.viz'))\n"
        "print('FAILED', failed)\n"
        "print('LOADED', loaded)\n"
        "sys.exit(1 if loaded else 0)\n"
    )
    p = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=300,
                       env={**os.environ, "MUJOCO_GL": "egl", "RERUN_ANALYTICS": "0"})
    assert p.returncode == 0, p.stdout + p.stderr[-2000:]
    assert "LOADED []" in p.stdout
