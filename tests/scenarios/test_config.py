import tomllib

import pytest

from scenarios.config import load_scenario
from scenarios.errors import ScenarioError
from scenarios.library import DEFAULT_SCENARIO, list_scenarios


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
    with pytest.raises(ScenarioError, match=r"field 'noise'.*sum to 1"):
        load_scenario(_write(tmp_path, text))


def test_unknown_noise_kind_is_rejected(tmp_path):
    text = _default_text().replace('kind = "mixture"', 'kind = "cauchy"')
    with pytest.raises(ScenarioError, match=r"noise"):
        load_scenario(_write(tmp_path, text))


def test_mpc_period_must_be_a_multiple_of_h(tmp_path):
    text = _default_text().replace("mpc_period = 0.05", "mpc_period = 0.0505")
    with pytest.raises(ScenarioError, match=r"timing.*integer multiple"):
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
    from scenarios.config import EdgeSpec

    e = EdgeSpec(normal=(0.0, 2.0), offset=3.0)
    assert e.normal == (0.0, 1.0) and e.offset == 1.5


def test_path_must_end_at_the_goal(tmp_path):
    text = _default_text().replace("[10.60, 0.055], [11.00, 0.000]]", "[10.60, 0.055]]")
    assert text != _default_text()
    with pytest.raises(ScenarioError, match=r"field 'goal'.*path ends at"):
        load_scenario(_write(tmp_path, text))


def test_unknown_learner_mode_is_rejected(tmp_path):
    text = _default_text().replace('mode = "default"', 'mode = "magic"')
    with pytest.raises(ScenarioError, match=r"learner.mode"):
        load_scenario(_write(tmp_path, text))


def test_settings_rejected_by_the_controller_become_scenario_errors(monkeypatch):
    import scenarios.controllers
    from drmpc.errors import ConfigurationError
    from scenarios.build import check_buildable

    sc = load_scenario("three_zones")
    check_buildable(sc, ["drmpc", "nominal"])  # the library's settings are accepted

    def reject(scenario, **kw):
        raise ConfigurationError("dv_max too small for v_max")

    monkeypatch.setattr(scenarios.controllers, "mpc_config", reject)
    with pytest.raises(ScenarioError, match="three_zones: controller settings rejected: dv_max"):
        check_buildable(sc, ["drmpc"])


def test_the_documented_example_is_a_valid_scenario():
    import textwrap

    import scenarios.config as config
    from scenarios.config import parse_scenario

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
    from scenarios.build import build_learner

    assert build_learner(load_scenario("three_zones")).change_detection is None
    sc = load_scenario(_write(tmp_path, _with_change_detection("recent = 40\nlevel = 0.01\n")))
    cd = build_learner(sc).change_detection
    assert (cd.recent, cd.level, cd.locate) == (40, 0.01, True)


def test_bad_change_detection_level_names_the_field(tmp_path):
    with pytest.raises(ScenarioError, match=r"learner.change_detection.level"):
        load_scenario(_write(tmp_path, _with_change_detection("level = 2.0\n")))


def test_change_detection_in_paper_mode_is_a_scenario_error(tmp_path):
    from scenarios.build import check_buildable

    text = _with_change_detection("recent = 50\n").replace('mode = "default"', 'mode = "paper"')
    sc = load_scenario(_write(tmp_path, text))
    with pytest.raises(ScenarioError, match=r"learner settings rejected"):
        check_buildable(sc)
