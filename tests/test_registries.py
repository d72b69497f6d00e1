"""Every registry equals its documentation tables (one list per concept, tested).

A registry is the one list of the names of a concept (risk rules, stage margins, controllers,
robot kinds); the docstring tables, ``docs/architecture.md`` ("Registries") and the
schema's choices must name exactly its entries, in its order where the table is ordered.
"""

from __future__ import annotations

import re
import typing
from pathlib import Path

import pytest

import drmpc.risk
import scenarios.loop.controllers
import scenarios.schema.robot_kinds
from drmpc.config import STAGE_MARGINS, MPCConfig
from drmpc.risk import RULES
from scenarios.loop.controllers import CONTROLLERS
from scenarios.schema.config import ControllerSettings, RobotSpec
from scenarios.schema.robot_kinds import ROBOT_KINDS

ARCHITECTURE = Path(__file__).resolve().parents[1] / "docs" / "architecture.md"


def rst_table_names(doc: str) -> list[str]:
    """First column of the first reStructuredText simple table of ``doc`` (the entry rows)."""
    lines = doc.splitlines()
    rules = [i for i, line in enumerate(lines) if re.fullmatch(r"\s*=+( +=+)+\s*", line)]
    assert len(rules) >= 3, "no simple table in the docstring"
    body = lines[rules[1] + 1: rules[2]]
    width = len(lines[rules[0]].split()[0])
    indent = len(lines[rules[0]]) - len(lines[rules[0]].lstrip())
    names = [line[indent: indent + width].strip() for line in body]
    return [n.strip("`") for n in names if n]


def markdown_table_names(heading: str) -> list[str]:
    """First column of the table under the ``###`` heading ``heading`` of architecture.md."""
    text = ARCHITECTURE.read_text()
    start = text.index(f"### {heading}")
    section = text[start:].split("\n### ", 2)[0].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("| `")]
    return [re.match(r"\| `([^`]+)`", row).group(1) for row in rows]


def docstring_attribute(cls: type, name: str) -> str:
    """The numpydoc ``Attributes`` entry ``name`` of ``cls`` (its header line and body)."""
    doc = cls.__doc__
    match = re.search(rf"^    {name} : .*?(?=^    \w+ : |\Z)", doc, re.S | re.M)
    assert match, f"{cls.__name__}.{name} is not documented"
    return match.group(0)


def literal_choices(annotation) -> tuple[str, ...]:
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    assert len(args) == 1
    return typing.get_args(args[0])


def test_risk_rules_equal_their_tables_and_the_schema():
    names = list(RULES)
    assert names == rst_table_names(drmpc.risk.__doc__)
    assert names == markdown_table_names("Risk rules")
    assert set(re.findall(r'``"([a-z0-9-]+)"``', docstring_attribute(MPCConfig, "risk"))) \
        == set(names)
    assert list(literal_choices(ControllerSettings.model_fields["risk"].annotation)) == names
    for name in names:
        assert MPCConfig(risk=name).risk == name


def test_stage_margins_equal_their_tables_and_the_schema():
    names = list(STAGE_MARGINS)
    assert names == markdown_table_names("Stage margins")
    header = docstring_attribute(MPCConfig, "stage_margins").splitlines()[0]
    assert set(re.findall(r'"([a-z-]+)"', header)) == set(names)
    assert set(typing.get_args(typing.get_type_hints(MPCConfig)["stage_margins"])) == set(names)
    assert list(literal_choices(
        ControllerSettings.model_fields["stage_margins"].annotation)) == names


def test_controllers_equal_their_tables():
    names = list(CONTROLLERS)
    assert names == rst_table_names(scenarios.loop.controllers.__doc__)
    assert names == markdown_table_names("Controllers")


def test_robot_kinds_equal_their_tables_and_the_schema():
    names = list(ROBOT_KINDS)
    assert names == rst_table_names(scenarios.schema.robot_kinds.__doc__)
    assert names == markdown_table_names("Robot kinds")
    assert list(typing.get_args(RobotSpec.model_fields["kind"].annotation)) == names
    for name in names:
        assert f'``"{name}"``' in RobotSpec.model_fields["kind"].description


def test_the_table_readers_see_a_difference():
    """The readers are not vacuous: a table with one row less, or one more, differs."""
    doc = drmpc.risk.__doc__
    assert rst_table_names(doc.replace("``paper``", "``papers``")) != list(RULES)
    with pytest.raises(ValueError):
        markdown_table_names("No such registry")


def test_the_controller_names_are_the_controllers():
    from scenarios.schema.controller_names import COMPARE_DEFAULT, CONTROLLER_DESCRIPTIONS

    assert list(CONTROLLER_DESCRIPTIONS) == list(CONTROLLERS)
    assert {n: s.description for n, s in CONTROLLERS.items()} == dict(CONTROLLER_DESCRIPTIONS)
    assert set(COMPARE_DEFAULT) <= set(CONTROLLERS)


def test_a_new_controller_is_its_name_and_one_spec_line(monkeypatch):
    """The recipe of docs/architecture.md: a name with its description and one
    ControllerSpec line make a controller that a scenario file may name as its default and
    that builds and runs; before them the schema refuses the name."""
    from functools import partial
    from types import MappingProxyType

    import scenarios.schema.controller_names as names
    from scenarios.analysis.evaluation import run_metrics
    from scenarios.errors import ScenarioError
    from scenarios.loop.build import check_buildable
    from scenarios.loop.closed_loop import closed_loop
    from scenarios.loop.controllers import ControllerSpec, build_controller, mpc_policy
    from scenarios.loop.feeds import FixedMeanFeed
    from scenarios.schema.config import load_scenario, parse_scenario

    data = load_scenario("three_zones").model_dump(mode="json")
    data["timing"]["duration"] = 0.3
    data["controller"]["default"] = "smooth-twin"
    with pytest.raises(ScenarioError, match="unknown controller 'smooth-twin'"):
        parse_scenario(data, origin="test")
    monkeypatch.setattr(names, "CONTROLLER_DESCRIPTIONS", MappingProxyType(
        {**names.CONTROLLER_DESCRIPTIONS, "smooth-twin": "the nominal MPC on the smooth road"}))
    monkeypatch.setitem(CONTROLLERS, "smooth-twin", ControllerSpec(
        "smooth-twin", "the nominal MPC on the smooth road", partial(mpc_policy, "NominalMPC"),
        FixedMeanFeed.for_scenario))
    sc = parse_scenario(data, origin="test")
    check_buildable(sc, [sc.controller.default])
    result = closed_loop(sc, build_controller(sc.controller.default, sc, seed=0), 0)
    assert result.controller == "smooth-twin"
    assert run_metrics(result)["controller"] == "smooth-twin"
