import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scenarios.errors import ScenarioError
from scenarios.schema.config import load_scenario, parse_scenario
from scenarios.schema.library import DEFAULT_SCENARIO, list_scenarios


def _write(tmp_path, text):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    return path


def _default_text():
    return (list_scenarios()[0].path).read_text()


def test_every_library_scenario_validates():
    entries = list_scenarios()
    assert entries[0].name == DEFAULT_SCENARIO
    assert len(entries) >= 5
    for entry in entries:
        sc = load_scenario(entry.name)
        assert sc.name == entry.name
        assert entry.description


def test_library_name_and_path_give_the_same_scenario():
    entry = list_scenarios()[0]
    assert load_scenario(entry.name) == load_scenario(entry.path)


def test_wrong_type_names_file_and_field(tmp_path):
    text = _default_text().replace("T0 = 300", 'T0 = "many"')
    path = _write(tmp_path, text)
    with pytest.raises(ScenarioError) as err:
        load_scenario(path)
    msg = str(err.value)
    assert str(path) in msg and "learner.T0" in msg and "integer" in msg


def test_zone_with_two_shapes_is_rejected_with_its_index(tmp_path):
    lines = _default_text().splitlines()
    second = [i for i, line in enumerate(lines) if line.startswith("rectangle")][1]
    lines.insert(second + 1, "polygon = [[0, 0], [1, 0], [1, 1]]")
    text = "\n".join(lines)
    with pytest.raises(ScenarioError, match=r"zones\[1\].*exactly one"):
        load_scenario(_write(tmp_path, text))


def test_unknown_field_is_rejected_as_a_spelling_mistake(tmp_path):
    text = _default_text().replace("body_radius = 0.2", "body_radus = 0.2")
    with pytest.raises(ScenarioError, match=r"field 'robot\.body_radus': unknown field"):
        load_scenario(_write(tmp_path, text))


def test_mixture_weights_must_sum_to_one(tmp_path):
    text = _default_text().replace("weights = [0.5, 0.5]", "weights = [0.5, 0.6]")
    with pytest.raises(ScenarioError, match=r"field 'noise.weights'.*sum to 1"):
        load_scenario(_write(tmp_path, text))


def test_unknown_noise_kind_is_rejected(tmp_path):
    text = _default_text().replace('kind = "mixture"', 'kind = "cauchy"')
    with pytest.raises(ScenarioError, match=r"noise"):
        load_scenario(_write(tmp_path, text))


def test_mpc_period_must_be_a_multiple_of_h(tmp_path):
    text = _default_text().replace("mpc_period = 0.05", "mpc_period = 0.0505")
    with pytest.raises(ScenarioError, match=r"field 'timing.mpc_period'.*integer multiple"):
        load_scenario(_write(tmp_path, text))


def test_start_inside_obstacle_is_rejected(tmp_path):
    text = _default_text().replace("pose = [0.0, 0.0, 0.0]", "pose = [3.5, 0.0, 0.0]")
    with pytest.raises(ScenarioError, match=r"start.pose.*obstacles\[0\]"):
        load_scenario(_write(tmp_path, text))


def test_missing_section_is_named(tmp_path):
    doc = tomllib.loads(_default_text())
    text = _default_text().replace("[goal]", "[goal_typo]")
    assert "goal" in doc
    with pytest.raises(ScenarioError) as err:
        load_scenario(_write(tmp_path, text))
    assert "field 'goal': Field required" in str(err.value)


def test_broken_toml_names_the_file(tmp_path):
    path = _write(tmp_path, "name = [unclosed\n")
    with pytest.raises(ScenarioError, match=r"bad.toml: not valid TOML"):
        load_scenario(path)


def test_unknown_name_lists_the_library():
    with pytest.raises(ScenarioError, match=DEFAULT_SCENARIO):
        load_scenario("no_such_scenario")


def test_edge_normals_are_normalized():
    from scenarios.schema.config import EdgeSpec

    e = EdgeSpec(normal=(0.0, 2.0), offset=3.0)
    assert e.normal == (0.0, 1.0) and e.offset == 1.5


def test_path_must_end_at_the_goal(tmp_path):
    text = _default_text().replace("[10.60, 0.055], [11.00, 0.000]]", "[10.60, 0.055]]")
    assert text != _default_text()
    with pytest.raises(ScenarioError, match=r"field 'goal.path'.*path ends at"):
        load_scenario(_write(tmp_path, text))


def test_unknown_learner_mode_is_rejected(tmp_path):
    text = _default_text().replace('mode = "default"', 'mode = "magic"')
    with pytest.raises(ScenarioError, match=r"learner.mode"):
        load_scenario(_write(tmp_path, text))


# issue 11: the former test here replaced mpc_config by a mock that raises, a path that a
# valid scenario cannot reach. What can fail: every controller section within the schema's
# bounds must be accepted by drmpc.MPCConfig (else the schema misses a rule and the user
# gets "controller settings rejected" instead of the field), checked over many draws.
@settings(max_examples=300, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_every_in_bounds_controller_section_is_accepted_by_mpc_config(data):
    from scenarios.loop.build import check_buildable
    from scenarios.schema.config import ControllerSettings, ControllerWeights
    from scenarios.schema.schema_types import MAX_HORIZON, MAX_WHEEL_SPEED

    def real(info, lo=None, hi=None):
        meta = {type(m).__name__: m for m in info.metadata}
        low = meta["Ge"].ge if "Ge" in meta else meta["Gt"].gt
        high = meta["Le"].le if "Le" in meta else meta["Lt"].lt
        return data.draw(st.one_of(st.none(), st.floats(low, high, allow_nan=False,
                                                        exclude_min="Gt" in meta,
                                                        exclude_max="Lt" in meta)))

    weights = {k: real(f) for k, f in ControllerWeights.model_fields.items()}
    fields = ControllerSettings.model_fields
    controller = {"horizon": data.draw(st.integers(1, MAX_HORIZON)),
                  "beta": data.draw(st.floats(1e-6, 1 - 1e-6)),
                  "cruise_speed": real(fields["cruise_speed"]),
                  "dv_max": real(fields["dv_max"]),
                  "radius_growth": data.draw(st.sampled_from([None, "constant", "sqrt",
                                                              "linear"])),
                  "backend": data.draw(st.sampled_from([None, "cvxpy", "clarabel"])),
                  "weights": {k: v for k, v in weights.items() if v is not None}}
    vmax = data.draw(st.floats(1e-3, MAX_WHEEL_SPEED))
    vmin = data.draw(st.floats(-MAX_WHEEL_SPEED, vmax, exclude_max=True))
    doc = tomllib.loads(_default_text())
    doc["controller"] = {k: v for k, v in controller.items() if v is not None}
    doc["robot"] |= {"wheel_speed_max": vmax, "wheel_speed_min": vmin}
    slack = weights["slack"] if weights["slack"] is not None else 1e4   # MPCConfig's default
    if weights["physical"] is not None and not weights["physical"] > slack:
        # the one cross-field rule of the weights: the schema names it, MPCConfig never sees it
        with pytest.raises(ScenarioError, match=r"field 'controller.weights.physical': must "
                                                r"exceed the slack penalty"):
            parse_scenario(doc, "drawn")
        return
    sc = parse_scenario(doc, "drawn")
    check_buildable(sc, ["drmpc", "nominal"])  # raises ScenarioError if MPCConfig refuses


def test_learner_combinations_are_named_by_the_schema(tmp_path):
    text = _with_change_detection("recent = 300\n")
    with pytest.raises(ScenarioError, match=r"field 'learner.change_detection.recent': must "
                                            r"be below T0 = 300"):
        load_scenario(_write(tmp_path, text))


def test_the_documented_example_is_a_valid_scenario():
    import textwrap

    import scenarios.schema.config as config
    from scenarios.schema.config import parse_scenario

    doc = config.__doc__
    start = doc.index("Example (the full set of fields")
    block = doc[doc.index("::", start) + 2: doc.index("A file that does not follow")]
    data = tomllib.loads(textwrap.dedent(block))
    sc = parse_scenario(data, origin="docstring")
    assert sc.name == "example" and sc.goal.path is not None and sc.learner.T0 == 300


def _with_change_detection(extra):
    text = _default_text()
    assert "\n[learner]\n" in text
    return text + "\n[learner.change_detection]\n" + extra


def test_change_detection_table_reaches_the_learner(tmp_path):
    from scenarios.loop.build import build_learner

    # on by default (issue 7: it closes the after-change window); `enabled = false` turns it off
    default = build_learner(load_scenario("three_zones")).change_detection
    assert default is not None and default.bound == "chernoff"
    off = load_scenario(_write(tmp_path, _with_change_detection("enabled = false\n")))
    assert build_learner(off).change_detection is None
    sc = load_scenario(_write(tmp_path, _with_change_detection("recent = 40\nlevel = 0.01\n")))
    cd = build_learner(sc).change_detection
    assert (cd.recent, cd.level, cd.locate) == (40, 0.01, True)


def test_bad_change_detection_level_names_the_field(tmp_path):
    with pytest.raises(ScenarioError, match=r"learner.change_detection.level"):
        load_scenario(_write(tmp_path, _with_change_detection("level = 2.0\n")))


def test_change_detection_in_paper_mode_is_refused_with_its_field(tmp_path):
    text = _with_change_detection("recent = 50\n").replace('mode = "default"', 'mode = "paper"')
    with pytest.raises(ScenarioError, match=r"field 'learner.change_detection': is "
                                            r"implemented for mode = \"default\" only"):
        load_scenario(_write(tmp_path, text))


def test_the_schema_has_no_unbounded_field():
    from scenarios.schema.config import Scenario
    from scenarios.schema.schema_types import unbounded_fields

    assert unbounded_fields(Scenario) == []


def test_the_field_lint_finds_what_it_is_for():
    from typing import Annotated

    from pydantic import BaseModel, Field

    from scenarios.schema.schema_types import Integer, Real, Text, unbounded_fields

    class Inner(BaseModel):
        loose: float = 0.0

    class Bad(BaseModel):
        open_above: Real = Field(0.0, ge=0.0)
        lax_int: Annotated[int, Field(ge=0, le=3)] = 0
        ok_int: Integer = Field(0, ge=0, le=3)
        flag: bool = False
        items: list[Integer] = Field(default_factory=list)
        text: Text = ""
        pair: tuple[Real, Real] | None = None
        inner: Inner = Inner()

    problems = "\n".join(unbounded_fields(Bad))
    for expected in ("open_above: float lacks upper bound", "lax_int: int lacks strict",
                     "flag: bool is not strict", "items: list without max_length",
                     "items[i]: int lacks lower bound, upper bound", "text: str without "
                     "max_length", "pair[0]: float lacks lower bound", "inner.loose: float "
                     "lacks strict, finite"):
        assert expected in problems, expected
    assert "ok_int" not in problems


def test_the_limits_table_matches_the_constants():
    import scenarios.schema.schema_types as st_mod

    assert len({lim.name for lim in st_mod.LIMITS}) == len(st_mod.LIMITS)
    for lim in st_mod.LIMITS:
        assert getattr(st_mod, lim.name) == lim.value and lim.reason and lim.applies_to
    constants = {n for n in dir(st_mod) if n.startswith(("MAX_", "MIN_"))}
    assert constants == {lim.name for lim in st_mod.LIMITS}


def test_robot_R_is_the_distance_between_the_wheels_and_the_example_shows_wheel_speed_min():
    import scenarios.schema.config as config
    from scenarios.schema.config import RobotSpec

    assert "distance between the wheels" in RobotSpec.model_fields["R"].description.lower()
    assert "wheel_speed_min = " in config.__doc__


def test_the_documented_example_sets_every_field_of_the_schema():
    """The generated corpus mutates the example's fields: it must hold all of them."""
    import textwrap

    import scenarios.schema.config as config
    from scenarios.schema.config import Scenario

    doc = config.__doc__
    start = doc.index("Example (the full set of fields")
    block = doc[doc.index("::", start) + 2: doc.index("A file that does not follow")]
    data = tomllib.loads(textwrap.dedent(block))

    def paths(model, prefix=""):
        for name, info in model.model_fields.items():
            yield prefix + name, info

    def present(data, model, prefix=""):
        missing = []
        for name, info in model.model_fields.items():
            if isinstance(data, list):
                items = data
            else:
                items = [data]
            if not any(name in d for d in items if isinstance(d, dict)):
                missing.append(prefix + name)
                continue
            sub = [d[name] for d in items if isinstance(d, dict) and name in d]
            ann = info.annotation
            for arg in (getattr(ann, "__args__", None) or (ann,)):
                inner = getattr(arg, "__args__", None)
                for cand in (inner or (arg,)):
                    if isinstance(cand, type) and issubclass(cand, config.BaseModel) and \
                            cand.__name__ not in ("GaussianNoiseSpec", "UniformNoiseSpec",
                                                  "MixtureNoiseSpec"):
                        flat = [x for v in sub for x in (v if isinstance(v, list) else [v])]
                        missing += present(flat, cand, prefix + name + ".")
        return missing

    assert present(data, Scenario) == []
    assert {"rectangle", "polygon"} <= {k for z in data["zones"] for k in z}


def test_docs_reliability_tabulates_every_limit():
    from pathlib import Path

    from scenarios.schema.schema_types import limits_table

    doc = (Path(__file__).resolve().parents[3] / "docs" / "reliability.md").read_text()
    assert limits_table() in doc


def test_a_change_detection_table_changes_only_the_fields_it_names(tmp_path):
    # a table that sets one field used to switch every other field to learning's own
    # defaults (recent 50, HKZ bound, no longer lengths, a test every 10 steps)
    from scenarios.loop.build import DEFAULT_CHANGE_DETECTION, build_learner
    from scenarios.schema.config import ChangeDetectionSettings

    default = build_learner(load_scenario("three_zones")).change_detection
    schema = ChangeDetectionSettings()
    assert (schema.recent, schema.level, schema.locate, schema.bound) == tuple(
        DEFAULT_CHANGE_DETECTION[k] for k in ("recent", "level", "locate", "bound"))
    one = build_learner(load_scenario(_write(tmp_path, _with_change_detection(
        "level = 0.01\n")))).change_detection
    assert one == type(default)(**{**default.__dict__, "level": 0.01})
    # omitted lengths are the defaults that fit between recent and T0; [] means none
    longer = build_learner(load_scenario(_write(tmp_path, _with_change_detection(
        "recent = 80\n")))).change_detection
    assert longer.longer == (150,) and longer.every == default.every
    none = build_learner(load_scenario(_write(tmp_path, _with_change_detection(
        "longer = []\n")))).change_detection
    assert none.longer == () and none.recent == 10
