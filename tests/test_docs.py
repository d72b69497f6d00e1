"""The documentation site builds with no warning, and this build is what executes the notebooks.

``test_site`` runs the README's docs command (``python -m sphinx -W --keep-going -c docs .
OUT``) once per session into a temporary folder: myst-nb executes every notebook of
``notebooks/`` in a fresh kernel (a failing cell fails the build), autodoc imports every module,
and ``-W`` turns any warning (a broken cross-reference to a project object, a malformed
docstring, a missing page) into a failure. The tests below then read the built site.

Where Sphinx or myst-nb is missing (a virtual environment made before the ``docs`` extra
existed) the build is skipped with the install command to run, except with
``DRMPC_REQUIRE_DOCS=1`` (set by ``.ci/run``), where that is a failure: CI always builds.
"""

from __future__ import annotations

import importlib
import inspect
import json
import os
import pkgutil
import subprocess
import sys
import time
from pathlib import Path

import nbformat
import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((REPO_ROOT / "notebooks").glob("*.ipynb"))
PACKAGES = ("robots", "learning", "drmpc", "scenarios")
BUILD_TIMEOUT = 1200
"""Seconds allowed for the whole build: catches a hang, not a slow machine."""


def _require_docs_tools() -> None:
    missing = [m for m in ("sphinx", "myst_nb", "numpydoc", "pydata_sphinx_theme")
               if importlib.util.find_spec(m) is None]
    if not missing:
        return
    reason = (f"docs tools not installed ({', '.join(missing)}): pip install -e '.[docs]' "
              "to build the site and execute the notebooks")
    if os.environ.get("DRMPC_REQUIRE_DOCS") == "1":
        pytest.fail(reason + " (DRMPC_REQUIRE_DOCS=1: CI must build the site)", pytrace=False)
    pytest.skip(reason)


def _snapshot(directory: Path) -> dict[str, float]:
    return {str(p.relative_to(directory)): p.stat().st_mtime
            for p in directory.rglob("*") if p.is_file()}


class Site:
    """The built site: its folder, the build's log and how long it took."""

    def __init__(self, html: Path, log: str, warnings: str, seconds: float):
        self.html = html
        self.log = log
        self.warnings = warnings
        self.seconds = seconds

    def page(self, docname: str) -> str:
        path = self.html / f"{docname}.html"
        assert path.is_file(), f"{docname}.html was not built"
        return path.read_text(encoding="utf-8")

    def soup(self, docname: str):
        from bs4 import BeautifulSoup

        return BeautifulSoup(self.page(docname), "html.parser")


@pytest.fixture(scope="session")
def site(tmp_path_factory) -> Site:
    _require_docs_tools()
    out = tmp_path_factory.mktemp("site")
    html = out / "html"
    before = _snapshot(REPO_ROOT / "notebooks")
    env = dict(os.environ, IPYTHONDIR=str(out / "ipython"),
               JUPYTER_RUNTIME_DIR=str(out / "runtime"))
    warnings = out / "warnings.txt"
    command = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-c", "docs",
               "-d", str(out / "doctrees"), "-w", str(warnings), ".", str(html)]
    start = time.perf_counter()
    proc = subprocess.run(command, cwd=REPO_ROOT, env=env, capture_output=True, text=True,
                          timeout=BUILD_TIMEOUT)
    seconds = time.perf_counter() - start
    log = proc.stdout + proc.stderr
    if proc.returncode != 0:
        pytest.fail(f"the docs build failed (exit {proc.returncode}):\n{log[-20000:]}",
                    pytrace=False)
    assert _snapshot(REPO_ROOT / "notebooks") == before, "the build wrote into notebooks/"
    print(f"docs built in {seconds:.1f} s")
    return Site(html, log, warnings.read_text() if warnings.exists() else "", seconds)


@pytest.mark.slow
def test_site_builds_with_no_warning(site):
    assert site.warnings == "", site.warnings
    for page in ("docs/index", "docs/tutorials/index", "docs/guide/index",
                 "docs/reference/schema", "docs/reference/api"):
        site.page(page)


@pytest.mark.slow
def test_index_is_the_readme_quick_start(site):
    text = site.soup("docs/index").get_text()
    readme = (REPO_ROOT / "README.md").read_text()
    assert "Quick start" in text
    first_command = next(line for line in readme.splitlines() if line.startswith("pip install"))
    assert first_command.split("&&")[0].strip() in text


@pytest.mark.slow
def test_every_guide_page_is_published(site):
    for md in sorted((REPO_ROOT / "docs").glob("*.md")):
        if md.stem != "index":
            site.page(f"docs/{md.stem}")
    site.page("scenarios/README")


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_was_executed_in_order_with_its_figures(site, path):
    executed = site.html.parent / "jupyter_execute" / "notebooks" / path.name
    nb = nbformat.read(executed, as_version=4)
    code = [cell for cell in nb.cells if cell.cell_type == "code"]
    assert [cell.execution_count for cell in code] == list(range(1, len(code) + 1)), \
        "not every code cell ran, in order"
    errors = [o for cell in code for o in cell.outputs if o.output_type == "error"]
    assert not errors
    n_figures = sum("image/png" in o.get("data", {}) for cell in code for o in cell.outputs)
    page = site.soup(f"notebooks/{path.stem}")
    images = page.select("div.cell_output img")
    assert n_figures > 0 and len(images) == n_figures
    for img in images:
        assert (site.html / "notebooks" / img["src"]).resolve().stat().st_size > 0


def _public_objects():
    """(module name, name, object) for every name in every module's ``__all__``."""
    out = []
    for pkg_name in PACKAGES:
        pkg = importlib.import_module(pkg_name)
        names = [pkg_name] + [m.name for m in pkgutil.walk_packages(pkg.__path__,
                                                                    prefix=pkg_name + ".")]
        for modname in names:
            if any(part.startswith("_") for part in modname.split(".")):
                continue
            module = importlib.import_module(modname)
            for name in getattr(module, "__all__", ()):
                out.append((modname, name, getattr(module, name)))
    return out


def _inventory(site):
    from sphinx.util.inventory import InventoryFile

    with open(site.html / "objects.inv", "rb") as f:
        inv = InventoryFile.load(f, "", lambda base, uri: uri)
    return inv.data if hasattr(inv, "data") else inv


def _resolve(fullname: str):
    parts = fullname.split(".")
    for split in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:split]))
        except ImportError:
            continue
        for part in parts[split:]:
            obj = getattr(obj, part)
        return obj
    raise ImportError(fullname)


@pytest.mark.slow
def test_every_public_name_of_every_module_is_in_the_api_reference(site):
    inventory = _inventory(site)
    documented = {}
    for role in ("py:function", "py:class", "py:exception", "py:data"):
        for fullname in inventory.get(role, {}):
            documented[id(_resolve(fullname))] = fullname
    modules = set(inventory.get("py:module", {}))
    missing = [f"{m}.{n}" for m, n, obj in _public_objects() if id(obj) not in documented]
    assert not missing, f"not in the API reference: {missing}"
    for modname in {m for m, _, _ in _public_objects()}:
        assert modname in modules, f"no API page for module {modname}"
    # each package's page lists each of its names, linked to where it is documented
    for pkg_name in PACKAGES:
        pkg = importlib.import_module(pkg_name)
        table = site.soup(f"docs/reference/generated/{pkg_name}").select("table")[0]
        listed = {a.get_text().removesuffix("()") for a in table.select("a")}
        assert set(pkg.__all__) <= listed, set(pkg.__all__) - listed


@pytest.mark.slow
def test_api_pages_carry_the_numpydoc_sections(site):
    page = site.soup("docs/reference/generated/scenarios.reporting.tables")
    aggregate = page.find(id="scenarios.reporting.tables.aggregate").find_parent("dl")
    text = aggregate.get_text()
    assert "Parameters" in text and "Returns" in text and "rows" in text


def _models(model, seen=None):
    """The pydantic models nested in ``model`` (walked independently of the docs extension)."""
    from pydantic import BaseModel

    seen = [] if seen is None else seen
    if model in seen:
        return seen
    seen.append(model)

    def walk(annotation):
        if inspect.isclass(annotation) and issubclass(annotation, BaseModel):
            _models(annotation, seen)
        for arg in getattr(annotation, "__args__", ()) or ():
            walk(arg)
        for meta in getattr(annotation, "__metadata__", ()) or ():
            walk(meta)
        origin = getattr(annotation, "__origin__", None)
        if origin is not None and origin is not annotation:
            walk(origin)

    for field in model.model_fields.values():
        walk(field.annotation)
    return seen


@pytest.mark.slow
def test_schema_page_lists_every_key_of_every_table(site):
    from scenarios.schema.config import Scenario

    page = site.soup("docs/reference/schema")
    sections = page.select("section[id^=schema-]")
    keys_by_section = {s["id"]: {c.get_text() for c in s.select(
        ":scope > div table tbody tr td:first-child code, :scope > table tbody tr "
        "td:first-child code")} for s in sections}
    models = _models(Scenario)
    assert len(models) >= 15
    for model in models:
        fields = set(model.model_fields)
        assert any(fields == keys for keys in keys_by_section.values()), \
            f"no section lists exactly the keys of {model.__name__}: {sorted(fields)}"
    schema = json.loads((site.html / "scenario.schema.json").read_text())
    assert schema == Scenario.model_json_schema()


# --- the generators, without a build (fast) ---------------------------------------------------

@pytest.fixture(scope="module")
def ext():
    """The site's own Sphinx extensions (docs/_ext), imported like conf.py does."""
    pytest.importorskip("sphinx", reason="pip install -e '.[docs]'")
    sys.path.insert(0, str(REPO_ROOT / "docs" / "_ext"))
    try:
        import drmpc_api
        import scenario_schema

        yield drmpc_api, scenario_schema
    finally:
        sys.path.remove(str(REPO_ROOT / "docs" / "_ext"))


def test_each_object_is_documented_once_under_the_name_users_import(ext):
    drmpc_api, _ = ext
    assert drmpc_api.documented_name("learning.learner.PLearner") == "learning.PLearner"
    assert drmpc_api.documented_name("learning.learner.PLearner.update") == \
        "learning.PLearner.update"
    # ConfigurationError is defined in robots.errors and re-exported by learning and drmpc
    assert drmpc_api.documented_name("drmpc.ConfigurationError") == "robots.ConfigurationError"
    # a function re-exported by the package is documented under the package's name
    assert drmpc_api.documented_name("scenarios.loop.closed_loop.run_scenario") == \
        "scenarios.run_scenario"
    assert drmpc_api.documented_name("scenarios.loop.closed_loop.closed_loop") == \
        "scenarios.closed_loop"
    assert drmpc_api.documented_name("numpy.ndarray") is None
    here = [m.name for m in drmpc_api.module_members("learning") if m.here]
    assert "PLearner" in here and "ConfigurationError" not in here
    # every module of the packages gets a page, private ones excepted
    modules = drmpc_api.all_modules()
    assert "scenarios.reporting.report" in modules and "scenarios.reporting.plots.map" in modules
    assert not [m for m in modules if "._" in m]


def test_schema_generator_covers_every_key_with_its_type_and_default(ext):
    from scenarios.schema.config import Scenario

    _, schema = ext
    sections = schema.schema_sections()
    assert [s.title for s in sections][:3] == ["top-level keys", "[road]", "[[road.edges]]"]
    text = "\n".join(line for s in sections for line in s.body)
    for model in _models(Scenario):
        for name in model.model_fields:
            assert f"``{name}``" in text, (model.__name__, name)
    robot = next(s for s in sections if s.title == "[robot]").body
    row = robot.index("   * - ``wheel_speed_min``")
    assert robot[row + 1:row + 4] == ["     - float", "     - omitted", "     -  "]
    learner = next(s for s in sections if s.title == "[learner]").body
    row = learner.index("   * - ``beta``")
    assert learner[row + 1:row + 4] == ["     - float", "     - ``0.05``", "     - > 0.0, < 1.0"]
