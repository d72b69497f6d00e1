"""Sphinx directive ``scenario-schema``: the scenario TOML format, read off the pydantic models.

The page is generated at build time from :class:`scenarios.schema.config.Scenario` and the models it
nests, so it cannot drift from the validator: one section per TOML table (``[road]``,
``[[zones]]``, ``[noise]`` with one subsection per ``kind``, ...), one row per key with its
TOML type, default, constraints (from the field's ``annotated_types`` metadata) and the
field's docstring. The build also writes ``scenario.schema.json`` (pydantic's JSON schema of
the same model) next to the HTML, for editors that validate TOML against a JSON schema.

Why not autodoc-pydantic: it documents the Python classes (validators, config, JSON schema
per class), not the TOML tables a user writes, and the classes are already in the API
reference; this walk of ``model_fields`` is all the page needs.
"""

from __future__ import annotations

import inspect
import json
import types
import typing
from dataclasses import dataclass
from pathlib import Path

from docutils import nodes
from docutils.statemachine import StringList
from pydantic import BaseModel
from pydantic_core import PydanticUndefined
from sphinx.util.docutils import SphinxDirective

SCHEMA_JSON = "scenario.schema.json"
"""File name of the JSON schema written into the HTML output."""

_SCALARS = {str: "string", int: "integer", float: "float", bool: "boolean"}


def _strip(annotation):
    """Drop ``Annotated`` wrappers."""
    while typing.get_origin(annotation) is typing.Annotated:
        annotation = typing.get_args(annotation)[0]
    return annotation


def _union_args(annotation) -> tuple | None:
    annotation = _strip(annotation)
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return tuple(_strip(a) for a in typing.get_args(annotation))
    return None


def _is_model(annotation) -> bool:
    return inspect.isclass(annotation) and issubclass(annotation, BaseModel)


def _models_in(annotation) -> list[type[BaseModel]]:
    """Models that a field's value may be (a table, a union of tables, a list of them)."""
    annotation = _strip(annotation)
    if _is_model(annotation):
        return [annotation]
    args = _union_args(annotation)
    if args is not None:
        return [m for a in args for m in _models_in(a)]
    if typing.get_origin(annotation) is list:
        return _models_in(typing.get_args(annotation)[0])
    return []


def _is_list(annotation) -> bool:
    annotation = _strip(annotation)
    args = _union_args(annotation)
    if args is not None:
        return any(_is_list(a) for a in args if a is not type(None))
    return typing.get_origin(annotation) is list


def toml_type(annotation) -> str:
    """Return the TOML type of a field annotation, as shown in the schema table."""
    annotation = _strip(annotation)
    if annotation in _SCALARS:
        return _SCALARS[annotation]
    if _is_model(annotation):
        return "table"
    args = _union_args(annotation)
    if args is not None:
        rest = [a for a in args if a is not type(None)]
        if all(_is_model(a) for a in rest):
            return "table"
        return " or ".join(toml_type(a) for a in rest)
    origin = typing.get_origin(annotation)
    if origin is typing.Literal:
        return " or ".join(f'``{json.dumps(v)}``' for v in typing.get_args(annotation))
    if origin is tuple:
        inner = typing.get_args(annotation)
        if len(inner) == 2 and inner[1] is Ellipsis:
            return f"array of {toml_type(inner[0])}"
        return "[" + ", ".join(toml_type(a) for a in inner) + "]"
    if origin is list:
        (inner,) = typing.get_args(annotation)
        if _models_in(inner):
            return "array of tables"
        return f"array of {toml_type(inner)}"
    return f"``{annotation!r}``"


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    return repr(value)


def default_text(field) -> str:
    """Return the default of a field as the table shows it."""
    if field.is_required():
        return "**required**"
    if field.default_factory is not None:
        made = field.default_factory()
        if isinstance(made, BaseModel):
            return "(its defaults)"
        return f"``{_toml_value(made)}``"
    if field.default is None:
        return "omitted"
    if field.default is PydanticUndefined:
        return ""
    return f"``{_toml_value(field.default)}``"


_BOUNDS = (("gt", ">"), ("ge", ">="), ("lt", "<"), ("le", "<="))


def constraint_text(field) -> str:
    """Return the bounds and lengths of a field (pydantic ``Field`` arguments)."""
    parts = []
    for meta in field.metadata:
        for attr, sign in _BOUNDS:
            if getattr(meta, attr, None) is not None:
                parts.append(f"{sign} {getattr(meta, attr)}")
        if getattr(meta, "min_length", None) is not None:
            parts.append(f"length >= {meta.min_length}")
        if getattr(meta, "max_length", None) is not None:
            parts.append(f"length <= {meta.max_length}")
    return ", ".join(parts)


def _one_line(text: str | None) -> str:
    return " ".join((text or "").split())


def _model_ref(model: type[BaseModel]) -> str:
    """Return a link to the model's API entry, or its name where the API does not have it."""
    from drmpc_api import documented_name

    full = f"{model.__module__}.{model.__qualname__}"
    return f":class:`~{full}`" if documented_name(full) else f"``{full}`` (not exported)"


def _label(path: str, kind: str | None = None) -> str:
    base = "schema-" + (path.replace(".", "-") or "top")
    return f"{base}-{kind}" if kind else base


def _kind_of(model: type[BaseModel]) -> str | None:
    field = model.model_fields.get("kind")
    if field is None:
        return None
    args = typing.get_args(_strip(field.annotation))
    return args[0] if typing.get_origin(_strip(field.annotation)) is typing.Literal and len(
        args) == 1 else None


@dataclass(frozen=True)
class Section:
    """One TOML table of the schema page.

    Attributes
    ----------
    label : str
        Reference label (``schema-road``, ``schema-noise-gaussian``).
    title : str
        ``[road]``, ``[[zones]]``, ``[noise] kind = "gaussian"`` (plain text).
    body : list of str
        reST lines: the model's docstring and the table of its keys.
    """

    label: str
    title: str
    body: list[str]


def schema_sections(model: type[BaseModel] | None = None, path: str = "",
                    array: bool = False) -> list[Section]:
    """Return the section of one model and, after it, those of the tables it nests.

    Parameters
    ----------
    model : type of pydantic.BaseModel, optional
        Default :class:`scenarios.schema.config.Scenario`.
    path : str
        Dotted TOML path of the table (empty for the top level).
    array : bool
        The table is an array of tables (``[[path]]``).

    Returns
    -------
    list of Section
        Depth first, in the order of the fields.
    """
    if model is None:
        from scenarios.schema.config import Scenario

        model = Scenario
    kind = _kind_of(model)
    if not path:
        title = "top-level keys"
    else:
        title = f"[[{path}]]" if array else f"[{path}]"
        if kind is not None:
            title += f' kind = "{kind}"'
    body = []
    doc = inspect.cleandoc(model.__doc__ or "")
    if doc:
        body += doc.splitlines() + [""]
    body += [f"Model: {_model_ref(model)}.", "",
             ".. list-table::", "   :header-rows: 1", "   :widths: 16 18 12 12 42", "",
             "   * - key", "     - type", "     - default", "     - constraints",
             "     - meaning"]
    nested = []
    for name, field in model.model_fields.items():
        sub_path = f"{path}.{name}" if path else name
        models = _models_in(field.annotation)
        type_text = toml_type(field.annotation)
        meaning = _one_line(field.description)
        if models:
            refs = []
            for m in models:
                label = _label(sub_path, _kind_of(m))
                refs.append(f":ref:`{_kind_of(m) or 'keys'} <{label}>`")
                nested.append((m, sub_path, _is_list(field.annotation)))
            type_text += " (" + ", ".join(refs) + ")"
            meaning = meaning or _one_line(models[0].__doc__ if len(models) == 1 else "")
        body += [f"   * - ``{name}``", f"     - {type_text}", f"     - {default_text(field)}",
                 f"     - {constraint_text(field) or ' '}", f"     - {meaning or ' '}"]
    out = [Section(_label(path, kind), title, body)]
    for m, sub_path, is_array in nested:
        out += schema_sections(m, sub_path, is_array)
    return out


def all_models(model: type[BaseModel] = None) -> list[type[BaseModel]]:
    """Every model reachable from ``model`` (default the scenario), parents first."""
    if model is None:
        from scenarios.schema.config import Scenario

        model = Scenario
    out = [model]
    for field in model.model_fields.values():
        for m in _models_in(field.annotation):
            out += [x for x in all_models(m) if x not in out]
    return out


class ScenarioSchema(SphinxDirective):
    """``.. scenario-schema::`` renders :func:`schema_sections` of the scenario model."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        """Build one section per TOML table, each with its label for ``:ref:``."""
        import scenarios.schema.config

        self.env.note_dependency(scenarios.schema.config.__file__)
        document = self.state.document
        out = []
        for sec in schema_sections():
            section = nodes.section(ids=[sec.label], names=[sec.label])
            section += nodes.title("", "", nodes.literal(text=sec.title))
            document.note_explicit_target(section)
            self.state.nested_parse(StringList(sec.body, source="<scenario-schema>"),
                                    self.content_offset, section)
            out.append(section)
        return out


def _write_json_schema(app, exception) -> None:
    if exception is not None or app.builder.format != "html":
        return
    from scenarios.schema.config import Scenario

    target = Path(app.outdir) / SCHEMA_JSON
    target.write_text(json.dumps(Scenario.model_json_schema(), indent=2) + "\n")


def setup(app):
    """Register the directive and the JSON schema writer."""
    app.add_directive("scenario-schema", ScenarioSchema)
    app.connect("build-finished", _write_json_schema)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
