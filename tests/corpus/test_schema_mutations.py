"""Schema-driven mutations of every field of the documented full example.

The committed corpus is a fixed list; these tests derive their cases from the schema's
own example, so a field added later (with its example value) is covered without writing a
case: every number is mutated to nan, inf, -inf, a bool, a string and a huge value, every
integer also to a fraction, every bool to 1 and "true", every free string to a number and
a control character, and each must be refused with a line that names that field. A
property test then puts arbitrary values anywhere: the loader either accepts the file or
raises ScenarioError, and what it accepts the learner and the controllers accept too.
"""

import copy
import math
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from scenarios.errors import ScenarioError
from scenarios.schema.config import parse_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_corpus import full_example  # noqa: E402

BASE = full_example()
DISCRIMINATORS = {"kind"}  # changing a union's tag moves the error to the union itself
LITERALS = {"mode", "radius_rule", "radius_growth", "backend"}


def leaves(node, path=""):
    """``(path, value)`` of every scalar of the parsed TOML, paths as the errors print them."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from leaves(v, f"{path}.{k}" if path else k)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from leaves(v, f"{path}[{i}]")
    else:
        yield path, node


def set_leaf(doc, path, value):
    doc = copy.deepcopy(doc)
    parts = path.replace("]", "").replace("[", ".").split(".")
    node = doc
    for p in parts[:-1]:
        node = node[int(p)] if p.isdigit() else node[p]
    last = parts[-1]
    node[int(last) if last.isdigit() else last] = value
    return doc


def mutations(path, value):
    name = path.rsplit(".", 1)[-1].split("[")[0]
    if isinstance(value, bool):
        return [1, "true"]
    if isinstance(value, int):
        return [2.5, True, "3", 10**30, -(10**30), math.nan]
    if isinstance(value, float):
        return [math.nan, math.inf, -math.inf, True, "1.0", 1e300, -1e300]
    if isinstance(value, str) and name not in DISCRIMINATORS:
        return [123, "x\x1b[2Jy"] if name not in LITERALS else [123, "no-such-choice"]
    return []


CASES = [(path, bad) for path, value in leaves(BASE) for bad in mutations(path, value)]


def test_the_example_is_valid_and_the_mutations_cover_every_leaf():
    parse_scenario(BASE, "example")
    covered = {p for p, _ in CASES}
    assert covered == {p for p, v in leaves(BASE)
                       if not (isinstance(v, str) and p.rsplit(".", 1)[-1] in DISCRIMINATORS)}
    assert len(CASES) >= 300


@pytest.mark.parametrize(("path", "bad"), CASES, ids=[f"{p}={b!r}" for p, b in CASES])
def test_every_field_refuses_every_mutation_by_name(path, bad):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(set_leaf(BASE, path, bad), "mutant.toml")
    lines = str(err.value).splitlines()
    assert any(line.startswith(f"mutant.toml: field '{path}': ") for line in lines), lines


toml_scalars = st.one_of(
    st.booleans(), st.integers(-(2**70), 2**70), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20))
toml_values = st.recursive(toml_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)),
    max_leaves=12)
PATHS = [p for p, _ in leaves(BASE)] + ["road", "goal", "zones", "timing", "controller.weights",
                                        "learner.change_detection", "noise", "extra"]


@settings(max_examples=400, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(PATHS), value=toml_values)
def test_any_value_anywhere_is_accepted_or_refused_cleanly(path, value):
    from scenarios.loop.build import check_buildable

    doc = BASE if path == "extra" else None
    try:
        doc = set_leaf(BASE, path, value) if doc is None else {**BASE, "extra": value}
    except (KeyError, IndexError, TypeError):
        return
    try:
        sc = parse_scenario(doc, "fuzz.toml")
    except ScenarioError as err:
        assert all(line.startswith("fuzz.toml: ") for line in str(err).splitlines())
        return
    check_buildable(sc, ["drmpc", "nominal", "nonlinear"])  # accepted => buildable


@settings(max_examples=300, deadline=None, derandomize=True)
@given(content=st.one_of(st.binary(max_size=400), st.text(max_size=400).map(str.encode),
                         st.sampled_from([b"[", b"[[", b"a = ", b"name = \"x\"\n[start]\n",
                                          b"\x00", b"\xff\xfe"]).flatmap(
                             lambda head: st.binary(max_size=100).map(lambda t: head + t))))
def test_any_file_content_is_loaded_or_refused_cleanly(content):
    import tempfile

    from scenarios.schema.config import load_scenario

    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "fuzz.toml"
        path.write_bytes(content)
        try:
            load_scenario(path)
        except ScenarioError as err:
            assert all(line.startswith(str(path)) for line in str(err).split("\n")), str(err)
