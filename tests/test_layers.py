"""The layout of the packages: on-demand imports are few and explained, layers hold.

``docs/architecture.md`` ("The layout of scenarios/") states the rules these tests keep:
the subpackages of ``scenarios`` import only their own layer and those below it, the
schema imports no application module, and a function-local import (a module loaded on
demand) is the exception, with its reason beside it.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

PACKAGES = ("robots", "learning", "drmpc", "scenarios")
"""The package code: every function-local import of it is counted against one budget."""

TARGET_ON_DEMAND = 10
"""Issue 19's target: at most 10 function-local imports (``importlib.import_module`` calls
included) over all the package code, each with its reason."""

MAX_ON_DEMAND = 10
"""What the package code has today, each with a reason (a heavy or optional dependency, see
docs/architecture.md): a number that may only shrink to the target."""

LAYERS = ("errors", "io", "schema", "sim", "loop", "analysis", "campaigns", "reporting",
          "logs", "bags", "paper", "outputs", "comparison", "cli", "__init__")
"""The subpackages (and top modules) of ``scenarios``, from the leaf up."""

ALLOWED = {
    "errors": set(), "io": {"errors"}, "schema": {"errors"}, "sim": {"errors", "schema"},
    "loop": {"errors", "io", "schema", "sim"}, "analysis": {"errors", "schema", "loop"},
    "campaigns": {"errors", "io", "schema", "sim", "loop", "analysis"},
    "reporting": {"errors", "io", "schema", "sim", "loop", "analysis", "campaigns"},
    "logs": {"errors", "io", "schema", "sim", "loop", "analysis"},
    "bags": {"errors", "io", "schema", "loop", "reporting"},
    "paper": {"errors", "io", "schema", "sim", "reporting"},
    "outputs": set(LAYERS[:11]),
    "comparison": set(LAYERS[:11]),
    "cli": set(LAYERS[:13]),
    "__init__": set(LAYERS[:13]),
}
"""Which layers each may import (its own always), as docs/architecture.md lists them."""


def _files(package: str) -> list[Path]:
    return sorted((ROOT / package).rglob("*.py"))


def _module(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path):
    """Yield (node, target module, inside a function) for every import of ``path``."""
    tree = ast.parse(path.read_text())
    in_function = set()
    for fn in ast.walk(tree):
        if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            in_function.update(id(n) for n in ast.walk(fn))
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            yield node, node.module, id(node) in in_function
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield node, alias.name, id(node) in in_function


def _on_demand(package: str) -> list[tuple[Path, int]]:
    """Function-local imports and ``importlib.import_module`` calls of ``package``."""
    found = []
    for path in _files(package):
        tree = ast.parse(path.read_text())
        seen = set()
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                continue
            for node in ast.walk(fn):
                local = isinstance(node, ast.Import | ast.ImportFrom) or (
                    isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr == "import_module")
                if local and id(node) not in seen:
                    seen.add(id(node))
                    found.append((path, node.lineno))
    return found


def _explained(path: Path, lineno: int) -> bool:
    """Whether the import at ``lineno`` has a comment on its line or the line above, or the
    docstring of its function (one line: ``import_module``) says why."""
    lines = path.read_text().splitlines()
    line, above = lines[lineno - 1], lines[lineno - 2].strip()
    return "#" in line.split("import", 1)[-1] or above.startswith("#") or \
        "on-demand" in "\n".join(lines[max(0, lineno - 12):lineno - 1])


def test_the_package_code_loads_few_modules_on_demand_each_with_its_reason():
    found = [hit for package in PACKAGES for hit in _on_demand(package)]
    where = [f"{p.relative_to(ROOT)}:{n}" for p, n in found]
    assert len(found) <= MAX_ON_DEMAND, where
    assert TARGET_ON_DEMAND <= MAX_ON_DEMAND
    unexplained = [f"{p.relative_to(ROOT)}:{n}" for p, n in found if not _explained(p, n)]
    assert not unexplained, f"a function-local import needs its reason: {unexplained}"


def test_the_counter_sees_a_local_import_and_its_reason(tmp_path, monkeypatch):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "m.py").write_text("import os\n\n\ndef f():\n    import json\n    return json\n\n\n"
                              "def g():\n    # why: a heavy module\n    import csv\n"
                              "    return csv\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    found = _on_demand("pkg")
    assert [n for _, n in found] == [5, 11]
    assert [_explained(p, n) for p, n in found] == [False, True]


def _layer(module: str) -> str:
    parts = module.split(".")
    return "__init__" if len(parts) == 1 else parts[1]


@pytest.mark.parametrize("path", _files("scenarios"), ids=lambda p: _module(p))
def test_a_scenarios_module_imports_only_its_layer_and_those_below(path):
    layer = _layer(_module(path))
    wrong = []
    for node, target, _ in _imports(path):
        if target.split(".")[0] != "scenarios" or target == "scenarios":
            continue
        other = _layer(target)
        if other != layer and other not in ALLOWED[layer]:
            wrong.append(f"line {node.lineno}: {target}")
    assert not wrong, f"{_module(path)} ({layer}) reaches up: {wrong}"


def test_the_schema_imports_no_application_module():
    # statically: every import of scenarios/schema, the function-local ones too
    for path in _files("scenarios/schema"):
        for node, target, _ in _imports(path):
            if target.startswith("scenarios") and target != "scenarios.errors":
                assert target.startswith("scenarios.schema"), (path.name, node.lineno, target)
    # and when it runs: validating every library scenario loads nothing of the application
    code = ("import sys\n"
            "from scenarios.schema.config import load_scenario\n"
            "from scenarios.schema.library import list_scenarios\n"
            "for entry in list_scenarios(): load_scenario(entry.path)\n"
            "print(sorted(m for m in sys.modules if m.startswith('scenarios.') and not "
            "m.startswith(('scenarios.schema', 'scenarios.errors'))))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"


def test_the_layer_table_is_the_documented_one():
    text = (ROOT / "docs" / "architecture.md").read_text()
    section = text[text.index("## The layout of `scenarios/`"):]
    section = section[:section.index("\n## ", 3)]
    for layer in LAYERS[1:-1]:
        assert f"\n{layer} " in section, layer
