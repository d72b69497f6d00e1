"""Write the malformed-scenario corpus: ``tests/corpus/scenarios/**`` and its ``index.toml``.

Run ``python tests/corpus/make_corpus.py`` to (re)generate; the files are committed, and
``test_corpus.py`` checks that this script reproduces them exactly. Every case starts from
the valid full example of ``scenarios.schema.config`` and breaks one thing. ``index.toml`` gives,
for each file, the field that the error line must name (``-`` for the file itself) and a
fragment of what is wrong.

The classes (one folder each):

* ``nonfinite``: nan, inf or -inf in every float field;
* ``strict``: a bool, a string or a float where the schema wants a number or an integer;
* ``bounds``: values and counts beyond the documented limits (memory, run time, numerics);
* ``geometry``: cross-field problems (goal outside the road or in an obstacle, ...);
* ``names``: scenario and zone names that would escape the output folder or break output;
* ``structure``: missing, unknown, misspelt or mistyped sections and fields;
* ``files``: files that are not a scenario at all (not TOML, not UTF-8, too big, ...).
"""

from __future__ import annotations

import copy
import json
import math
import sys
import textwrap
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
OUT = HERE / "scenarios"


def full_example() -> dict:
    """The documented full example of ``scenarios.schema.config`` (a valid scenario)."""
    sys.path.insert(0, str(ROOT))
    import scenarios.schema.config as config

    doc = config.__doc__
    start = doc.index("Example (the full set of fields")
    block = doc[doc.index("::", start) + 2: doc.index("A file that does not follow")]
    return tomllib.loads(textwrap.dedent(block))


# ------------------------------------------------------------------------- a TOML writer
def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() and k.isascii() else json.dumps(k)


def to_toml(doc: dict, prefix: str = "") -> str:
    """Serialize the corpus documents (tables, arrays of tables, inline values)."""
    lines, tables, arrays = [], [], []
    for k, v in doc.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v) and not prefix:
            arrays.append((k, v))
        else:
            lines.append(f"{_key(k)} = {_value(v)}")
    text = "\n".join(lines) + ("\n" if lines else "")
    for k, v in tables:
        name = f"{prefix}{_key(k)}"
        text += f"\n[{name}]\n" + to_toml(v, name + ".")
    for k, items in arrays:
        for item in items:
            text += f"\n[[{prefix}{_key(k)}]]\n" + to_toml(item, f"{prefix}{_key(k)}.")
    return text


# ------------------------------------------------------------------------- the cases
def _set(doc: dict, path: str, value) -> dict:
    """Copy of ``doc`` with the field at ``path`` (``a.b[1].c``) set (None deletes)."""
    doc = copy.deepcopy(doc)
    parts = path.replace("]", "").replace("[", ".").split(".")
    node = doc
    for p in parts[:-1]:
        node = node[int(p)] if p.isdigit() else node[p]
    last = parts[-1]
    if value is _DELETE:
        del node[last]
    elif last.isdigit():
        node[int(last)] = value
    else:
        node[last] = value
    return doc


_DELETE = object()

FLOAT_FIELDS = [
    "road.edges[0].normal[0]", "road.edges[0].offset", "road.default_e[0]",
    "road.default_e[1]", "zones[0].e[0]", "zones[0].e[1]", "zones[0].rectangle[0]",
    "zones[0].rectangle[3]", "zones[1].polygon[0][0]", "zones[1].polygon[2][1]",
    "obstacles[0].center[0]", "obstacles[0].center[1]", "obstacles[0].radius",
    "start.pose[0]", "start.pose[1]", "start.pose[2]", "goal.position[0]",
    "goal.position[1]", "goal.tolerance", "goal.path[1][0]", "goal.path[1][1]", "robot.r",
    "robot.R", "robot.body_radius", "robot.wheel_speed_max", "robot.wheel_speed_min",
    "noise.weights[0]", "noise.components[0].sigma", "noise.components[1].half_width",
    "timing.h", "timing.mpc_period", "timing.duration", "learner.beta", "learner.theta",
    "learner.sigma", "learner.change_detection.level", "controller.beta",
    "controller.cruise_speed", "controller.dv_max", "controller.weights.track",
    "controller.weights.terminal", "controller.weights.effort", "controller.weights.smooth",
    "controller.weights.trust", "controller.weights.slack", "robot.wheelbase",
]
"""Every float field of the full example (the generated test covers them all again)."""


def cases(base: dict) -> list[tuple[str, bytes, str, str, str]]:
    """Every corpus case as ``(relative file, content, field, message, why)``."""
    out: list[tuple[str, bytes, str, str, str]] = []

    def add(folder, name, doc_or_bytes, field, message, why):
        content = doc_or_bytes if isinstance(doc_or_bytes, bytes) else \
            to_toml(doc_or_bytes).encode("utf-8")
        out.append((f"{folder}/{name}.toml", content, field, message, why))

    def slug(path):
        return path.replace("[", "-").replace("]", "").replace(".", "-")

    # --- nonfinite: nan everywhere, inf and -inf on a rotation of the fields
    for i, path in enumerate(FLOAT_FIELDS):
        add("nonfinite", f"{slug(path)}-nan", _set(base, path, math.nan), path,
            "finite number", "NaN passes every comparison-based check")
        value = (math.inf, -math.inf)[i % 2]
        add("nonfinite", f"{slug(path)}-{'inf' if value > 0 else 'minus-inf'}",
            _set(base, path, value), path, "finite number", "infinite value")

    # --- strict: no coercion
    strict = [
        ("controller.horizon", True, "valid integer", "horizon = true ran with N = 1"),
        ("controller.horizon", 20.0, "valid integer", "a float for an integer"),
        ("controller.horizon", "20", "valid integer", "a string for an integer"),
        ("learner.T0", "300", "valid integer", 'T0 = "300" was accepted'),
        ("learner.T0", 300.5, "valid integer", "a fractional window"),
        ("learner.change_detection.recent", False, "valid integer", "a bool for an integer"),
        ("learner.change_detection.every", "10", "valid integer", "a string for an integer"),
        ("timing.duration", "10", "valid number", "a string for a float"),
        ("timing.h", True, "valid number", "a bool for a float"),
        ("start.pose[2]", "north", "valid number", "a word for an angle"),
        ("obstacles[0].radius", "0.3", "valid number", "a quoted number"),
        ("goal.tolerance", False, "valid number", "a bool for a float"),
        ("timing.stop_at_goal", 1, "valid boolean", "an integer for a bool"),
        ("learner.change_detection.locate", "yes", "valid boolean", "a word for a bool"),
        ("noise.weights[1]", True, "valid number", "a bool in a list of floats"),
        ("road.edges[0].normal[1]", "1", "valid number", "a string in a vector"),
        ("name", 42, "valid string", "a number for a name"),
        ("zones[0].name", True, "valid string", "a bool for a name"),
        ("controller.default", 3, "valid string", "a number for a controller name"),
    ]
    for path, value, msg, why in strict:
        add("strict", f"{slug(path)}-{type(value).__name__}", _set(base, path, value), path,
            msg, why)

    # --- bounds: values
    bounds = [
        ("timing.duration", 1e9, "less than or equal to 3600", "duration = 1e9: a hang"),
        ("timing.duration", 3601.0, "less than or equal to 3600", "just above the limit"),
        ("timing.h", 1e-9, "greater than or equal to 0.00001", "h = 1e-9: 5e7 steps/period"),
        ("timing.h", 0.5, "less than or equal to 0.1", "an Euler step of 0.5 s"),
        ("timing.mpc_period", 0.0, "greater than 0", "a zero period"),
        ("timing.mpc_period", 60.0, "less than or equal to 10", "a one-minute period"),
        ("controller.horizon", 1_000_000, "less than or equal to 100", "horizon = 1e6: TiB"),
        ("controller.horizon", 0, "greater than or equal to 1", "an empty horizon"),
        ("learner.T0", 10**12, "less than or equal to 5000", "T0 = 1e12: MemoryError"),
        ("learner.T0", 0, "greater than or equal to 1", "an empty window"),
        ("learner.T0", -5, "greater than or equal to 1", "a negative window"),
        ("start.pose[0]", 1e6, "less than or equal to 1000", "beyond the solver's precision"),
        ("start.pose[2]", 720.0, "less than or equal to 100", "degrees for radians"),
        ("obstacles[0].center[1]", -1e4, "greater than or equal to -1000", "far away"),
        ("obstacles[0].radius", 0.0, "greater than 0", "a point obstacle"),
        ("obstacles[0].radius", 1e3, "less than or equal to 100", "a 1 km obstacle"),
        ("goal.tolerance", 0.0, "greater than 0", "a goal never reached"),
        ("goal.tolerance", -0.2, "greater than 0", "a negative tolerance"),
        ("road.edges[0].offset", 1e300, "less than or equal to 1000", "overflow"),
        ("road.default_e[0]", 1e4, "less than or equal to 1000", "a wheel-slip of 1e4"),
        ("zones[0].e[1]", -2e3, "greater than or equal to -1000", "a wheel-slip of 2e3"),
        ("robot.r", 0.0, "greater than 0", "no wheel"),
        ("robot.R", -0.4, "greater than 0", "a negative axle"),
        ("robot.body_radius", -0.1, "greater than or equal to 0", "a negative body"),
        ("robot.wheel_speed_max", 1e5, "less than or equal to 1000", "a jet wheel"),
        ("robot.wheel_speed_min", -1e5, "greater than or equal to -1000", "a jet wheel"),
        ("noise.components[0].sigma", 0.0, "greater than 0", "zero noise in a Gaussian"),
        ("noise.components[0].sigma", 1e6, "less than or equal to 100", "huge noise"),
        ("noise.components[1].half_width", -1.0, "greater than 0", "negative width"),
        ("noise.weights[0]", 1.5, "less than or equal to 1", "a weight above 1"),
        ("noise.weights[1]", -0.5, "greater than or equal to 0", "a negative weight"),
        ("learner.beta", 0.0, "greater than 0", "confidence 0"),
        ("learner.beta", 1.0, "less than 1", "confidence 1"),
        ("learner.theta", -0.01, "greater than or equal to 0", "a negative margin"),
        ("learner.theta", 1e6, "less than or equal to 10", "a huge margin"),
        ("learner.sigma", 0.0, "greater than 0", "zero sub-Gaussian parameter"),
        ("learner.sigma", 5.0, "less than or equal to 1", "5 m per plant step"),
        ("learner.change_detection.level", 1.0, "less than 1", "a test that always fires"),
        ("learner.change_detection.recent", 0, "greater than or equal to 1", "empty"),
        ("learner.change_detection.every", 0, "greater than or equal to 1", "never"),
        ("controller.beta", 1.5, "less than 1", "a risk level above 1"),
        ("controller.cruise_speed", 0.0, "greater than 0", "standing still"),
        ("controller.cruise_speed", 1e3, "less than or equal to 100", "1 km/s"),
        ("controller.dv_max", 0.0, "greater than 0", "no change of input ever"),
        ("controller.weights.track", -1.0, "greater than or equal to 0", "a reward"),
        ("controller.weights.track", 1e9, "less than or equal to 1000000", "ill-conditioned"),
        ("controller.weights.slack", 0.0, "greater than 0", "a free slack"),
        ("controller.weights.slack", 1e12, "less than or equal to 100000000",
         "ill-conditioned"),
    ]
    for path, value, msg, why in bounds:
        add("bounds", f"{slug(path)}-{value:g}".replace("+", ""), _set(base, path, value),
            path, msg, why)
    # --- bounds: counts and ratios
    ob = base["obstacles"][0]
    far = [{"center": [50.0 + 0.01 * i, 50.0], "radius": 0.001} for i in range(10_000)]
    add("bounds", "obstacles-10000", _set(base, "obstacles", far), "obstacles",
        "at most 32 items", "10,000 obstacles")
    add("bounds", "obstacles-33", _set(base, "obstacles", [ob] + far[:32]), "obstacles",
        "at most 32 items", "one above the limit")
    edge = {"normal": [0.0, 1.0], "offset": 1.0}
    add("bounds", "edges-17", _set(base, "road.edges", [edge] * 17), "road.edges",
        "at most 16 items", "too many edges")
    zone = base["zones"][0]
    add("bounds", "zones-33", _set(base, "zones", [zone] * 33), "zones", "at most 32 items",
        "too many zones")
    ring = [[5.0 + math.cos(t / 50), math.sin(t / 50)] for t in range(300)]
    add("bounds", "polygon-300-vertices", _set(base, "zones[1].polygon", ring),
        "zones[1].polygon", "at most 256 items", "a polygon of 300 vertices")
    path = [[8.0 * i / 10_000, 0.0] for i in range(10_001)]
    add("bounds", "path-10001-waypoints", _set(base, "goal.path", path), "goal.path",
        "at most 10000 items", "a path of 10,001 waypoints")
    comps = [{"kind": "gaussian", "sigma": 0.5}] * 17
    doc = _set(_set(base, "noise.components", comps), "noise.weights", [1 / 17] * 17)
    add("bounds", "mixture-17-components", doc, "noise.components", "at most 16 items",
        "too many components")
    doc = _set(_set(base, "timing.h", 1e-5), "timing.mpc_period", 1.0)
    add("bounds", "steps-per-period-100000", doc, "timing.mpc_period",
        "plant steps per period exceeds 10000", "1e5 plant steps between two checks")
    doc = _set(_set(base, "timing.mpc_period", 0.01), "timing.duration", 600.0)
    add("bounds", "periods-60000", doc, "timing.duration", "MPC periods exceeds 20000",
        "60,000 QPs")
    doc = _set(_set(_set(base, "timing.h", 1e-4), "timing.mpc_period", 0.05),
               "timing.duration", 200.0)
    add("bounds", "plant-steps-2000000", doc, "timing.duration",
        "plant steps exceeds 1000000", "2e6 plant steps of states and clearances")
    add("bounds", "name-65-characters", _set(base, "name", "n" * 65), "name",
        "at most 64 characters", "a name longer than a folder name should be")
    add("bounds", "description-600-characters", _set(base, "description", "d" * 600),
        "description", "at most 500 characters", "a description of 600 characters")

    # --- geometry: cross-field
    point = _set(base, "goal.finish_x", _DELETE)  # the example's goal without finish line
    geometry = [
        ("goal-outside-road", _set(point, "goal.position", [8.0, 5.0]), "goal.path",
         "path ends at", "the path no longer ends at the goal"),
        ("goal-outside-road-no-path", _set(_set(point, "goal.position", [8.0, 5.0]),
                                           "goal.path", _DELETE), "goal.position",
         "lies outside the road", "a goal beyond an edge: the run never arrives"),
        ("goal-body-crosses-edge", _set(_set(point, "goal.position", [8.0, 0.9]),
                                        "goal.path", _DELETE), "goal.position",
         "crosses road.edges[0]", "the body does not fit at the goal"),
        ("goal-inside-obstacle", _set(_set(point, "goal.position", [3.0, 0.2]), "goal.path",
                                      _DELETE), "goal.position", "overlaps obstacles[0]",
         "a goal in an obstacle"),
        ("goal-neither-point-nor-line", _set(_set(point, "goal.position", _DELETE),
                                             "goal.path", _DELETE), "goal.position",
         "give the goal's position, a finish line", "a goal table without a goal"),
        ("finish-line-behind-start", _set(_set(_set(base, "goal.finish_x", -1.0),
                                               "goal.position", _DELETE), "goal.path",
                                          _DELETE), "goal.finish_x",
         "already past the finish line", "a finish line the start has crossed"),
        ("finish-line-past-path", _set(base, "goal.finish_x", 8.5), "goal.position",
         "must be >= finish_x", "the goal marker before the finish line"),
        ("finish-line-path-short", _set(_set(base, "goal.finish_x", 8.5),
                                        "goal.position", _DELETE), "goal.path",
         "before the finish line", "a path that stops before the line"),
        ("finish-line-marker-in-obstacle", _set(_set(_set(base, "goal.finish_x", 3.0),
                                                     "goal.position", _DELETE), "goal.path",
                                                _DELETE), "goal.position",
         "overlaps obstacles[0]", "the default marker (finish_x, start p_y) in an obstacle"),
        ("d0-beyond-wheel-speed", _set(base, "start.d0", [25.0, 0.0]), "start.d0",
         "outside the robot's limits", "an initial input the wheels cannot turn"),
        ("start-inside-obstacle", _set(base, "start.pose", [3.0, 0.3, 0.0]), "start.pose",
         "overlaps obstacles[0]", "a start in an obstacle"),
        ("start-outside-road", _set(base, "start.pose", [0.0, -3.0, 0.0]), "start.pose",
         "crosses road.edges[1]", "a start beyond an edge"),
        ("path-not-at-goal", _set(base, "goal.path[2]", [7.0, 0.5]), "goal.path",
         "path ends at", "a path that stops short"),
        ("path-one-waypoint", _set(base, "goal.path", [[0.0, 0.0]]), "goal.path",
         "at least 2 waypoints", "a path of one point"),
        ("rectangle-reversed", _set(base, "zones[0].rectangle", [4.0, 2.0, -1.0, 1.0]),
         "zones[0].rectangle", "xmin < xmax", "xmin above xmax"),
        ("rectangle-flat", _set(base, "zones[0].rectangle", [2.0, 4.0, 1.0, 1.0]),
         "zones[0].rectangle", "ymin < ymax", "a zero-height zone"),
        ("rectangle-three-numbers", _set(base, "zones[0].rectangle", [2.0, 4.0, 1.0]),
         "zones[0].rectangle[3]", "Field required", "a short rectangle"),
        ("polygon-two-vertices", _set(base, "zones[1].polygon", [[4.0, -1.0], [6.0, 1.0]]),
         "zones[1].polygon", "at least 3 vertices", "a segment"),
        ("polygon-collinear", _set(base, "zones[1].polygon",
                                   [[4.0, 0.0], [5.0, 0.0], [6.0, 0.0]]),
         "zones[1].polygon", "zero area", "three points on a line"),
        ("polygon-bow-tie", _set(base, "zones[1].polygon",
                                 [[4.0, -1.0], [6.0, 1.0], [6.0, -1.0], [4.0, 0.5]]),
         "zones[1].polygon", "not a simple polygon",
         "edges that cross: the planner raised ConfigurationError for a zone with a plan_cost"),
        ("zone-two-shapes", _set(base, "zones[0].polygon", [[0.0, 0.0], [1.0, 0.0],
                                                            [1.0, 1.0]]),
         "zones[0]", "exactly one of 'rectangle' or 'polygon'", "both shapes"),
        ("zone-no-shape", _set(base, "zones[0].rectangle", _DELETE), "zones[0]",
         "exactly one of 'rectangle' or 'polygon'", "no shape"),
        ("edge-normal-zero", _set(base, "road.edges[0].normal", [0.0, 0.0]),
         "road.edges[0].normal", "non-zero", "a zero normal"),
        ("edge-normal-tiny", _set(base, "road.edges[0].normal", [0.0, 1e-6]),
         "road.edges[0].offset", "exceeds the coordinate bound", "offset / |normal| = 1e6"),
        ("wheel-speed-min-above-max", _set(base, "robot.wheel_speed_min", 25.0),
         "robot.wheel_speed_min", "below wheel_speed_max", "an empty input range"),
        ("weights-sum-below-one", _set(base, "noise.weights", [0.5, 0.4]), "noise.weights",
         "sum to 1", "weights summing to 0.9"),
        ("weights-count-mismatch", _set(base, "noise.weights", [1.0]), "noise.weights",
         "1 entries but there are 2 components", "one weight for two components"),
        ("period-not-a-multiple", _set(base, "timing.mpc_period", 0.0505),
         "timing.mpc_period", "integer multiple of h", "a period of 50.5 steps"),
        ("duration-not-a-multiple", _set(base, "timing.duration", 10.01), "timing.duration",
         "integer multiple of mpc_period", "200.2 periods"),
        ("change-detection-in-paper-mode", _set(base, "learner.mode", "paper"),
         "learner.change_detection", "mode = \"default\" only", "not implemented"),
        ("change-detection-recent-not-below-T0",
         _set(base, "learner.change_detection.recent", 300),
         "learner.change_detection.recent", "must be below T0 = 300", "recent = T0"),
        ("change-detection-longer-repeated",
         _set(base, "learner.change_detection.longer", [150, 150]),
         "learner.change_detection.longer", "repeated lengths",
         "the learner refused it with the scenario's name, not the file's and field's"),
    ]
    for name, doc, field, msg, why in geometry:
        add("geometry", name, doc, field, msg, why)

    # --- names: output paths
    names = [
        ("climb", "../../x", "name", "names an output folder", "climbs out of runs/"),
        ("slash", "a/b", "name", "names an output folder", "a sub-folder"),
        ("absolute", "/etc/passwd", "name", "names an output folder", "an absolute path"),
        ("dotdot", "..", "name", "names an output folder", "the parent folder"),
        ("hidden", ".hidden", "name", "names an output folder", "a hidden folder"),
        ("nul", "a\x00b", "name", "names an output folder", "NUL kills the report"),
        ("space", "two words", "name", "names an output folder", "a space"),
        ("empty", "", "name", "at least 1 character", "an empty name"),
        ("newline", "a\nb", "name", "names an output folder", "a newline"),
        ("backslash", "a\\b", "name", "names an output folder", "a Windows separator"),
    ]
    for name, value, field, msg, why in names:
        add("names", f"name-{name}", _set(base, "name", value), field, msg, why)
    add("names", "description-escape-sequence", _set(base, "description", "x\x1b[2Jy"),
        "description", "control characters", "a terminal escape in the listing")
    add("names", "zone-name-newline", _set(base, "zones[0].name", "a\nb"), "zones[0].name",
        "control characters", "a newline in a legend")
    add("names", "zone-name-empty", _set(base, "zones[0].name", ""), "zones[0].name",
        "at least 1 character", "an empty legend")
    add("names", "controller-default-unknown", _set(base, "controller.default", "magic"),
        "controller.default", "unknown controller 'magic'", "drmpc run would fail later")

    # --- structure
    structure = [
        ("missing-goal", _set(base, "goal", _DELETE), "goal", "Field required"),
        ("missing-start", _set(base, "start", _DELETE), "start", "Field required"),
        ("missing-noise", _set(base, "noise", _DELETE), "noise", "Field required"),
        ("missing-pose", _set(base, "start.pose", _DELETE), "start.pose", "Field required"),
        ("missing-obstacle-radius", _set(base, "obstacles[0].radius", _DELETE),
         "obstacles[0].radius", "Field required"),
        ("missing-edge-offset", _set(base, "road.edges[0].offset", _DELETE),
         "road.edges[0].offset", "Field required"),
        ("unknown-top-level-key", _set(base, "obstacle", [{"center": [1.0, 1.0]}]),
         "obstacle", "unknown field"),
        ("misspelt-field", _set(_set(base, "robot.body_radus", 0.2), "robot.body_radius",
                                _DELETE), "robot.body_radus", "unknown field"),
        ("unknown-controller-field", _set(base, "controller.horizn", 20),
         "controller.horizn", "unknown field"),
        ("noise-kind-unknown", _set(base, "noise.kind", "cauchy"), "noise",
         "does not match any of the expected tags"),
        ("noise-kind-missing", _set(base, "noise.kind", _DELETE), "noise",
         "Unable to extract tag using discriminator"),
        ("component-kind-unknown", _set(base, "noise.components[0].kind", "laplace"),
         "noise.components[0]", "does not match any of the expected tags"),
        ("learner-mode-unknown", _set(base, "learner.mode", "magic"), "learner.mode",
         "Input should be 'default' or 'paper'"),
        ("radius-growth-unknown", _set(base, "controller.radius_growth", "cubic"),
         "controller.radius_growth", "Input should be 'constant', 'sqrt' or 'linear'"),
        ("backend-unknown", _set(base, "controller.backend", "osqp"), "controller.backend",
         "Input should be 'cvxpy' or 'clarabel'"),
        ("pose-two-numbers", _set(base, "start.pose", [0.0, 0.0]), "start.pose[2]",
         "Field required"),
        ("pose-four-numbers", _set(base, "start.pose", [0.0, 0.0, 0.0, 1.0]), "start.pose",
         "Tuple should have at most 3 items"),
        ("pose-a-string", _set(base, "start.pose", "origin"), "start.pose",
         "Input should be a valid tuple"),
        ("position-a-table", _set(base, "goal.position", {"x": 8.0, "y": 0.0}),
         "goal.position", "Input should be a valid tuple"),
        ("zones-a-string", _set(base, "zones", "none"), "zones", "Input should be a valid list"),
        ("obstacles-a-table", _set(base, "obstacles", {"center": [3.0, 0.2], "radius": 0.3}),
         "obstacles", "Input should be a valid list"),
        ("components-empty", _set(base, "noise.components", []), "noise.components",
         "at least 1 item"),
        ("robot-a-number", _set(base, "robot", 3), "robot", "valid dictionary"),
        ("edges-of-numbers", _set(base, "road.edges", [1.0, 2.0]), "road.edges[0]",
         "valid dictionary"),
    ]
    for name, doc, field, msg in structure:
        add("structure", name, doc, field, msg, "malformed structure")

    # --- files: not a scenario at all
    text = to_toml(base).encode("utf-8")
    files = [
        ("binary", bytes(range(256)) * 4, "-", "cannot be read", "binary garbage"),
        ("latin1", text.replace(b"example", "ex\xe9mple".encode("latin-1")), "-",
         "cannot be read", "not UTF-8"),
        ("truncated", text[: len(text) // 2 - 7], "-", "not valid TOML", "cut mid-line"),
        ("duplicate-key", b"name = \"again\"\n" + text, "-", "not valid TOML",
         "a key given twice"),
        ("unclosed-array", b"name = [1, 2\n", "-", "not valid TOML", "an open bracket"),
        ("empty", b"", "start", "Field required", "an empty file (name from the stem)"),
        ("only-comments", b"# nothing here\n", "start", "Field required", "no field"),
        ("bom", b"\xef\xbb\xbf" + text, "-", "not valid TOML", "a UTF-8 byte-order mark"),
        ("deeply-nested", b"name = " + b"[" * 100_000 + b"]" * 100_000 + b"\n", "-",
         "not valid TOML", "a recursion bomb"),
        ("too-big", text + b"\n" + b"#" * 1_100_000 + b"\n", "-", "exceeds 1000000",
         "a 1.1 MB file"),
        ("json", json.dumps(base).encode(), "-", "not valid TOML", "JSON is not TOML"),
        ("yaml", b"name: example\nstart:\n  pose: [0, 0, 0]\n", "-", "not valid TOML",
         "YAML is not TOML"),
        ("toml-but-a-list", b"[[name]]\nx = 1\n", "name", "valid string",
         "name as an array of tables"),
    ]
    for name, content, field, msg, why in files:
        out.append((f"files/{name}.toml", content, field, msg, why))
    return out


def index_text(all_cases) -> str:
    """The ``index.toml`` listing every case and what its error line must say."""
    lines = ["# Malformed scenario files and the error line each must produce (exit code 2).",
             "# Generated by tests/corpus/make_corpus.py; field '-' means the file itself.",
             ""]
    for rel, _, field, message, why in all_cases:
        lines += ["[[case]]", f"file = {json.dumps(rel)}", f"field = {json.dumps(field)}",
                  f"message = {json.dumps(message)}", f"why = {json.dumps(why)}", ""]
    return "\n".join(lines)


def generate() -> dict[str, bytes]:
    """Return ``relative path -> content`` of every corpus file, index included."""
    all_cases = cases(full_example())
    files = {rel: content for rel, content, *_ in all_cases}
    assert len(files) == len(all_cases), "duplicate case file names"
    files["index.toml"] = index_text(all_cases).encode("utf-8")
    return files


def main() -> None:
    """Write the corpus under ``tests/corpus/scenarios``."""
    files = generate()
    for rel, content in files.items():
        path = OUT / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content)
    stale = {p.relative_to(OUT).as_posix() for p in OUT.rglob("*.toml")} - set(files)
    for rel in stale:
        (OUT / rel).unlink()
    print(f"wrote {len(files) - 1} cases to {OUT}")  # noqa: T201


if __name__ == "__main__":
    main()
