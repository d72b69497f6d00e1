"""The API reference, generated from the code at every build.

One page per public module of the packages ``robots``, ``learning``, ``drmpc`` and
``scenarios`` (walked with :mod:`pkgutil`, so a new module gets its page without any edit
here), written as reST stubs into ``docs/reference/generated/`` when the builder starts and
rendered by autodoc and numpydoc.

Nothing lists a name by hand. The public members of a module are its ``__all__`` or, for a
module without one, the functions and classes it defines and the module attributes it
documents (``#:`` comment or a docstring after the assignment), none starting with ``_``.
An object exported by several modules (``learning.PLearner``, defined in ``learning.learner``
and re-exported by ``learning``) is documented once, on the page of the shortest module path
that exports it (the name users import), and listed with a link on the other pages. A
reference by any of its paths (``learning.learner.PLearner``) resolves to that one entry
(:func:`resolve_alias`, on Sphinx's ``missing-reference`` event).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import typing
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import ModuleType

PACKAGES = ("robots", "learning", "drmpc", "scenarios")
"""The packages of the API reference, in the order of its table of contents."""

GENERATED = "generated"
"""Folder of the stubs, below the API page's folder (``docs/reference/``)."""


@dataclass(frozen=True)
class Member:
    """A public member of a module, as the API page of that module shows it.

    Attributes
    ----------
    name : str
        Name in the module (``PLearner``).
    kind : str
        ``"function"``, ``"class"``, ``"exception"`` or ``"data"``.
    target : str
        Full name under which the object is documented (``learning.PLearner``).
    here : bool
        Whether this module's page documents it (else it links to ``target``).
    summary : str
        First paragraph of its docstring, on one line (empty for data).
    no_value : bool
        Data whose value is not shown: a type alias (its repr is a typing expression that
        autodoc cannot format) or a string (a regular expression reads as reST markup).
    alias_doc : str or None
        For a type alias, its attribute docstring: the page declares it with ``py:data``
        and this text instead of ``autodata`` (which fails on generic aliases).
    """

    name: str
    kind: str
    target: str
    here: bool
    summary: str
    no_value: bool = False
    alias_doc: str | None = None


def _is_private(modname: str) -> bool:
    return any(part.startswith("_") for part in modname.split("."))


@cache
def all_modules() -> tuple[str, ...]:
    """Every public module of :data:`PACKAGES`, each package before its modules."""
    names: list[str] = []
    for pkg_name in PACKAGES:
        pkg = importlib.import_module(pkg_name)
        names.append(pkg_name)
        for info in pkgutil.walk_packages(pkg.__path__, prefix=pkg_name + "."):
            if not _is_private(info.name):
                names.append(info.name)
    return tuple(names)


def _kind(obj: object) -> str:
    if inspect.isclass(obj):
        return "exception" if issubclass(obj, BaseException) else "class"
    if inspect.isroutine(obj) or (callable(obj) and hasattr(obj, "__wrapped__")):
        return "function"
    return "data"


def summary(obj: object) -> str:
    """Return the first paragraph of ``obj``'s docstring on one line (``::`` made ``:``)."""
    if inspect.ismodule(obj) or inspect.isclass(obj) or inspect.isroutine(obj) or hasattr(
            obj, "__wrapped__"):
        doc = inspect.getdoc(obj) or ""
    else:
        return ""
    first = doc.strip().split("\n\n", 1)[0]
    text = " ".join(first.split())
    return text[:-1] if text.endswith("::") else text


def _documented_attributes(module: ModuleType) -> list[str]:
    from sphinx.pycode import ModuleAnalyzer

    try:
        docs = ModuleAnalyzer.for_module(module.__name__).find_attr_docs()
    except Exception:  # a module without source: no attribute docs
        return []
    return [name for (scope, name) in docs if scope == "" and not name.startswith("_")]


def _attribute_doc(modname: str, name: str) -> str:
    """Return the docstring written under module attribute ``name`` (empty if none)."""
    from sphinx.pycode import ModuleAnalyzer

    try:
        docs = ModuleAnalyzer.for_module(modname).find_attr_docs()
    except Exception:  # a module without source: no attribute docs
        return ""
    return "\n".join(docs.get(("", name), [])).strip()


def public_names(module: ModuleType) -> list[str]:
    """Public member names of ``module`` (see the module docstring)."""
    if hasattr(module, "__all__"):
        return list(module.__all__)
    names = []
    for name, obj in vars(module).items():
        if name.startswith("_") or inspect.ismodule(obj):
            continue
        if (inspect.isclass(obj) or inspect.isfunction(obj)) and \
                getattr(obj, "__module__", None) == module.__name__:
            names.append(name)
    names += [n for n in _documented_attributes(module) if n not in names]
    return names


def _key(name: str, obj: object) -> tuple[str, int]:
    return name, id(obj)


@cache
def locations() -> dict[tuple[str, int], str]:
    """Map ``(name, id(object))`` to the module whose page documents the object.

    The shortest exporting module wins; among equals, the one that contains the defining
    module; a module is passed over where ``module.name`` is also the name of a submodule
    (a package exporting a function ``f`` that is also the name of its submodule ``f``).
    """
    modules = set(all_modules())
    exporters: dict[tuple[str, int], list[str]] = {}
    defining: dict[tuple[str, int], str] = {}
    for modname in all_modules():
        module = importlib.import_module(modname)
        for name in public_names(module):
            obj = getattr(module, name)
            key = _key(name, obj)
            exporters.setdefault(key, []).append(modname)
            home = getattr(obj, "__module__", None) if not inspect.ismodule(obj) else None
            defining.setdefault(key, home or modname)
    chosen = {}
    for key, mods in exporters.items():
        home = defining[key]
        usable = [m for m in mods if f"{m}.{key[0]}" not in modules] or mods
        chosen[key] = min(usable, key=lambda m: (
            m.count("."), not (home == m or home.startswith(m + ".")), m))
    return chosen


def module_members(modname: str) -> list[Member]:
    """Public members of ``modname`` with where each is documented.

    Parameters
    ----------
    modname : str
        Full module name (``"scenarios.reporting.report"``).

    Returns
    -------
    list of Member
        In the order of ``__all__`` (or of definition).
    """
    module = importlib.import_module(modname)
    where = locations()
    out = []
    for name in public_names(module):
        obj = getattr(module, name)
        home = where[_key(name, obj)]
        kind = _kind(obj)
        alias = kind == "data" and typing.get_origin(obj) is not None
        no_value = alias or (kind == "data" and isinstance(obj, str))
        alias_doc = _attribute_doc(home, name) if alias else None
        out.append(Member(name, kind, f"{home}.{name}", home == modname, summary(obj),
                          no_value, alias_doc))
    return out


def submodules(modname: str) -> list[str]:
    """Public modules directly below package ``modname`` (empty for a plain module)."""
    depth = modname.count(".") + 1
    return [m for m in all_modules() if m.startswith(modname + ".") and m.count(".") == depth]


def documented_name(target: str) -> str | None:
    """Return the documented full name of the object that ``target`` reaches, or None.

    ``target`` is any dotted path: ``learning.learner.PLearner.update`` gives
    ``learning.PLearner.update``. None if the path does not import, or names nothing
    public of the project.
    """
    parts = target.split(".")
    if parts[0] not in PACKAGES:
        return None
    for split in range(len(parts) - 1, 0, -1):
        modname = ".".join(parts[:split])
        try:
            module = importlib.import_module(modname)
        except ImportError:
            continue
        name, rest = parts[split], parts[split + 1:]
        if not hasattr(module, name):
            return None
        home = locations().get(_key(name, getattr(module, name)))
        if home is None:
            return None
        return ".".join([home, name, *rest])
    return None


def resolve_alias(app, env, node, contnode):
    """``missing-reference`` handler: retry a Python reference at its documented name."""
    if node.get("refdomain") != "py":
        return None
    target = node.get("reftarget", "")
    candidates = [target]
    module = node.get("py:module")
    if module and not target.startswith(PACKAGES):
        candidates.append(f"{module}.{target}")
    for candidate in candidates:
        new = documented_name(candidate)
        if new is None or new == target:
            continue
        domain = env.get_domain("py")
        found = domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], new,
                                    node, contnode)
        if found is not None:
            return found
    return None


def _role(kind: str) -> str:
    return {"function": "func", "class": "class", "exception": "exc", "data": "data"}[kind]


def write_stubs(template_dir: Path, out_dir: Path) -> list[Path]:
    """Write one reST page per module and ``packages.inc`` (the index table) into ``out_dir``.

    Parameters
    ----------
    template_dir : pathlib.Path
        Folder holding ``api_module.rst`` and ``api_packages.rst`` (jinja2).
    out_dir : pathlib.Path
        Emptied first, so that a removed module leaves no page behind.

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    import shutil

    import jinja2

    env = jinja2.Environment(loader=jinja2.FileSystemLoader(template_dir),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True)
    env.filters["role"] = _role
    shutil.rmtree(out_dir, ignore_errors=True)
    out_dir.mkdir(parents=True)
    written = []
    page = env.get_template("api_module.rst")
    for modname in all_modules():
        module = importlib.import_module(modname)
        subs = [(s, summary(importlib.import_module(s))) for s in submodules(modname)]
        path = out_dir / f"{modname}.rst"
        path.write_text(page.render(name=modname, members=module_members(modname),
                                    submodules=subs, summary=summary(module)))
        written.append(path)
    index = out_dir / "packages.inc"      # included by api.md, not a page itself
    index.write_text(env.get_template("api_packages.rst").render(
        packages=[(p, summary(importlib.import_module(p))) for p in PACKAGES],
        folder=GENERATED))
    written.append(index)
    return written
