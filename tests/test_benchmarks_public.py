"""The benchmarks use the packages' public API: they neither read nor patch a private name.

A benchmark that needs a figure from inside a run gets it from a documented field (e.g.
``MPCSolution.solver_cpu_time``, ``Plan.cpu_time``) or measures a public function on the
same inputs; it does not monkeypatch a package's private method or clear its private caches
(issue 19, architecture review item 6). Checked on the source of ``benchmarks/*.py``:

* no attribute ``x._name`` (one leading underscore) unless the benchmark file defines
  ``_name`` itself (a function, class, variable, parameter or ``self._name``);
* no ``from drmpc... import _name`` nor an import of a private module of a package
  (``drmpc.planning._paths``);
* no ``getattr``/``setattr``/``delattr``/``object.__setattr__`` with a private name literal.

``KNOWN`` listed the private names three probes of the speed work (issue 22) used; it is
empty: ``profile_step.py`` splits a step from cProfile's caller graph by function name,
``clarabel_settings.py`` records the QPs through Clarabel's public constructor and
``compiled_step_probe.py`` builds the linearized map from the model's public symbolic one.
A list that may only shrink (the test fails when a file uses a name it does not list, or no
longer uses one it lists).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"drmpc", "learning", "robots", "scenarios"}
BENCHMARKS = sorted((ROOT / "benchmarks").glob("*.py"))
KNOWN: dict[str, set[str]] = {}


def _private(name: str) -> bool:
    return name.startswith("_") and not name.startswith("__")


def _own_names(tree: ast.AST) -> set[str]:
    """Names the file defines itself (so ``self._x`` of its own classes is allowed)."""
    own: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            own.add(node.name)
        elif isinstance(node, ast.arg):
            own.add(node.arg)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            own.add(node.id)
        elif (isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store)
              and isinstance(node.value, ast.Name) and node.value.id in ("self", "cls")):
            own.add(node.attr)
        elif isinstance(node, ast.alias) and not _private(node.name.split(".")[-1]):
            own.add((node.asname or node.name).split(".")[0])
    return own


def violations(source: str) -> list[tuple[str, str]]:
    """``(name, where)`` for each read, patch or import of a private name in ``source``."""
    tree = ast.parse(source)
    own = _own_names(tree)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and _private(node.attr) and node.attr not in own:
            out.append((node.attr, f"line {node.lineno}: {ast.unparse(node)}"))
        elif isinstance(node, ast.ImportFrom) and node.module:
            parts = node.module.split(".")
            if parts[0] in PACKAGES:
                out += [(p, f"line {node.lineno}: from {node.module} import ...")
                        for p in parts if _private(p)]
                out += [(a.name, f"line {node.lineno}: from {node.module} import {a.name}")
                        for a in node.names if _private(a.name)]
        elif isinstance(node, ast.Import):
            out += [(p, f"line {node.lineno}: import {a.name}") for a in node.names
                    if a.name.split(".")[0] in PACKAGES
                    for p in a.name.split(".") if _private(p)]
        elif isinstance(node, ast.Call) and len(node.args) >= 2:
            fn = ast.unparse(node.func)
            arg = node.args[1]
            if (fn in ("getattr", "setattr", "delattr", "object.__setattr__")
                    and isinstance(arg, ast.Constant) and isinstance(arg.value, str)
                    and _private(arg.value)):
                out.append((arg.value, f"line {node.lineno}: {ast.unparse(node)}"))
    return out


def test_the_check_sees_what_it_refuses():
    """The patterns the review found (goal_only_planning_cpu.py at 540ef8f) are caught."""
    source = """
from drmpc.controllers.base import BaseMPC
from drmpc.planning import kernel
from drmpc.planning._paths import Track
from drmpc.risk.base import _registry
_guided = BaseMPC._guided_obstacles
BaseMPC._guided_obstacles = lambda self, p, g: _guided(self, p, g)
kernel._plain_function.cache_clear()
setattr(kernel, "_feet_function", None)

class Mine:
    def __init__(self):
        self._count = 0
    def bump(self):
        self._count += 1
"""
    found = violations(source)
    assert len(found) == 6, found
    assert {name for name, _ in found} == {"_guided_obstacles", "_paths", "_registry",
                                            "_plain_function", "_feet_function"}


@pytest.mark.parametrize("path", BENCHMARKS, ids=[p.name for p in BENCHMARKS])
def test_benchmark_uses_public_names_only(path):
    found = violations(path.read_text(encoding="utf-8"))
    known = KNOWN.get(path.name, set())
    assert [where for name, where in found if name not in known] == []
    assert {name for name, _ in found} == known      # the list only shrinks
