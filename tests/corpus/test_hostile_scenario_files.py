"""Third hostile corpus, class "scenario files": every field of a scenario TOML, abused.

Written from the user's and the attacker's side (issue 21), without the project's own corpus
at hand: wrong types, bounds, units (a duration in ms), empty and huge lists, overlapping and
duplicate zones, goals in obstacles, maps without a path, moving obstacles with odd tracks, a
bicycle with an odd wheelbase or steering limit, ``run_risk`` at 0, 1, NaN and a string,
``stage_margins`` values, and files that are not UTF-8 TOML. Each file is derived from a small
valid scenario (:data:`hostile_kit.SCENARIO`).

What must hold: a refused file exits with code 2 from ``drmpc run`` with one line naming the
file (and the field, where there is one), no traceback and ``--out`` untouched; a file that
may be accepted (``expect="clean"``: overlapping zones, where the first listed zone wins, a
BOM, a drawn path with a 2 s period) loads or is refused with a ``ScenarioError``, nothing
else. All 90 cases passed when written (no defect found in this class).
"""

from __future__ import annotations

import copy
import json
import math
import os
import sys
import tomllib
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hostile_kit import SCENARIO, app, assert_refused, fingerprint, runner  # noqa: E402

BASE = tomllib.loads(SCENARIO)
TABLES_OF_TABLES = ("zones", "obstacles")
SUBTABLES = ("weights", "change_detection")


def value(v):
    """``v`` as a TOML value (floats keep nan and inf)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {value(x)}" for k, x in v.items()) + "}"
    raise TypeError(v)


def dump(d):
    """A scenario dictionary as TOML text."""
    lines = [
        f"{json.dumps(k)} = {value(v)}"
        for k, v in d.items()
        if not isinstance(v, dict) and k not in TABLES_OF_TABLES
    ]
    for k, v in d.items():
        if isinstance(v, dict):
            lines.append(f"[{k}]")
            lines += [
                f"{json.dumps(kk)} = {value(vv)}"
                for kk, vv in v.items()
                if kk not in SUBTABLES or not isinstance(vv, dict)
            ]
            for kk, vv in v.items():
                if kk in SUBTABLES and isinstance(vv, dict):
                    lines.append(f"[{k}.{kk}]")
                    lines += [f"{json.dumps(a)} = {value(b)}" for a, b in vv.items()]
        elif k in TABLES_OF_TABLES:
            if all(isinstance(x, dict) for x in v):
                for item in v:
                    lines.append(f"[[{k}]]")
                    lines += [f"{json.dumps(kk)} = {value(vv)}" for kk, vv in item.items()]
            else:
                lines.append(f"{json.dumps(k)} = {value(v)}")
    return "\n".join(lines) + "\n"


def setk(path, v):
    def edit(d):
        o = d
        for k in path[:-1]:
            o = o.setdefault(k, {}) if isinstance(k, str) else o[k]
        o[path[-1]] = v

    return edit


CASES = []


def S(name, edit=None, tokens=(), expect="refuse", raw=None):  # noqa: N802
    CASES.append(pytest.param(edit, list(tokens), expect, raw, id=name))


# timing
S("h_zero", setk(["timing", "h"], 0.0), ["h"])
S("h_negative", setk(["timing", "h"], -0.001), ["h"])
S("h_string", setk(["timing", "h"], "1ms"), ["h"])
S("h_not_dividing_period", setk(["timing", "h"], 0.0007), ["mpc_period"])
S("mpc_period_nan", setk(["timing", "mpc_period"], float("nan")), ["mpc_period"])
S("duration_inf", setk(["timing", "duration"], float("inf")), ["duration"])
S("duration_negative", setk(["timing", "duration"], -2.0), ["duration"])
S("duration_zero", setk(["timing", "duration"], 0.0), ["duration"])
S("duration_in_ms", setk(["timing", "duration"], 2000.0), ["duration"])
S(
    "mpc_period_2_drawn",
    lambda d: (setk(["timing", "mpc_period"], 2.0)(d), setk(["timing", "duration"], 20.0)(d)),
    expect="clean",
)
S("stop_at_goal_string", setk(["timing", "stop_at_goal"], "yes"), ["stop_at_goal"])
# robot
S("r_zero", setk(["robot", "r"], 0.0), ["r"])
S("R_negative", setk(["robot", "R"], -0.4), ["R"])
S("body_radius_huge", setk(["robot", "body_radius"], 5.0), [])
S("wheel_speed_max_negative", setk(["robot", "wheel_speed_max"], -20.0), ["wheel_speed_max"])
S("wheel_speed_min_gt_max", setk(["robot", "wheel_speed_min"], 30.0), ["wheel_speed_min"])
S("robot_kind_tank", setk(["robot", "kind"], "tank"), ["kind"])
S(
    "bicycle_wheelbase_zero",
    lambda d: (setk(["robot", "kind"], "bicycle")(d), setk(["robot", "wheelbase"], 0.0)(d)),
    ["wheelbase"],
)
S(
    "bicycle_wheelbase_huge",
    lambda d: (setk(["robot", "kind"], "bicycle")(d), setk(["robot", "wheelbase"], 1e9)(d)),
    ["wheelbase"],
)
S(
    "bicycle_steer_limit_pi",
    lambda d: (
        setk(["robot", "kind"], "bicycle")(d),
        setk(["robot", "wheelbase"], 0.3)(d),
        setk(["robot", "wheel_speed_max"], 3.2)(d),
    ),
    expect="clean",
)
S(
    "bicycle_no_reverse_min0",
    lambda d: (
        setk(["robot", "kind"], "bicycle")(d),
        setk(["robot", "wheelbase"], 0.3)(d),
        setk(["robot", "wheel_speed_max"], 0.8)(d),
        setk(["robot", "wheel_speed_min"], 0.0)(d),
    ),
    expect="clean",
)
S("unicycle_with_wheelbase", setk(["robot", "wheelbase"], 0.3), expect="clean")
S("robot_unknown_key", setk(["robot", "mass"], 3.0), ["mass"])
# noise
S("noise_sigma_nan", setk(["noise", "sigma"], float("nan")), ["sigma"])
S("noise_sigma_negative", setk(["noise", "sigma"], -0.1), ["sigma"])
S("noise_kind_unknown", setk(["noise", "kind"], "cauchy"), ["kind"])
S(
    "mixture_weights_sum_2",
    lambda d: d.__setitem__(
        "noise",
        {
            "kind": "mixture",
            "weights": [1.0, 1.0],
            "components": [{"kind": "gaussian", "sigma": 0.1}, {"kind": "gaussian", "sigma": 0.2}],
        },
    ),
    ["weights"],
)
S(
    "mixture_weights_len",
    lambda d: d.__setitem__(
        "noise",
        {
            "kind": "mixture",
            "weights": [1.0],
            "components": [{"kind": "gaussian", "sigma": 0.1}, {"kind": "gaussian", "sigma": 0.2}],
        },
    ),
    ["weights"],
)
S(
    "mixture_empty",
    lambda d: d.__setitem__("noise", {"kind": "mixture", "weights": [], "components": []}),
    ["noise"],
)
S(
    "mixture_nested",
    lambda d: d.__setitem__(
        "noise",
        {
            "kind": "mixture",
            "weights": [1.0],
            "components": [
                {
                    "kind": "mixture",
                    "weights": [1.0],
                    "components": [{"kind": "gaussian", "sigma": 0.1}],
                }
            ],
        },
    ),
    ["components"],
)
# road / zones / obstacles / goal
S("edges_empty", setk(["road", "edges"], []), expect="clean")
S("edge_normal_zero", setk(["road", "edges"], [{"normal": [0.0, 0.0], "offset": 1.0}]), ["normal"])
S(
    "edges_contradictory",
    setk(
        ["road", "edges"],
        [{"normal": [0.0, 1.0], "offset": -1.0}, {"normal": [0.0, -1.0], "offset": -1.0}],
    ),
    [],
)
S(
    "edges_many",
    setk(
        ["road", "edges"],
        [{"normal": [math.cos(i), math.sin(i)], "offset": 50.0} for i in range(500)],
    ),
    ["edges"],
)
S("zone_inverted_rectangle", setk(["zones", 0, "rectangle"], [1.0, 0.5, -1.0, 1.0]), ["rectangle"])
S(
    "zone_self_intersecting_polygon",
    lambda d: (
        d["zones"][0].pop("rectangle")
        and None
        or d["zones"][0].__setitem__("polygon", [[0.5, -1.0], [1.0, 1.0], [1.0, -1.0], [0.5, 1.0]])
    ),
    ["polygon"],
)
S(
    "zones_overlap",
    lambda d: d["zones"].append(
        {"name": "sand", "e": [-6.0, 0.0], "rectangle": [0.7, 1.2, -1.0, 1.0]}
    ),
    expect="clean",  # documented: the first listed zone wins (scenarios.sim.zones)
)
S("zone_e_huge", setk(["zones", 0, "e"], [1e6, 0.0]), ["e"])
S(
    "zone_duplicate_name",
    lambda d: d["zones"].append(
        {"name": "slippery", "e": [-6.0, 0.0], "rectangle": [1.2, 1.4, -1.0, 1.0]}
    ),
    expect="clean",
)
S(
    "zones_many",
    setk(
        ["zones"],
        [
            {
                "name": f"z{i}",
                "e": [0.1, 0.0],
                "rectangle": [0.001 * i, 0.001 * i + 0.0009, -1.0, 1.0],
            }
            for i in range(1000)
        ],
    ),
    ["zones"],
)
S("obstacle_radius_negative", setk(["obstacles", 0, "radius"], -0.2), ["radius"])
S(
    "goal_inside_obstacle",
    lambda d: d["obstacles"].append({"center": [1.5, 0.0], "radius": 0.3}),
    ["goal"],
)
S(
    "start_inside_obstacle",
    lambda d: d["obstacles"].append({"center": [0.0, 0.0], "radius": 0.3}),
    ["start"],
)
S("goal_off_road", setk(["goal", "position"], [1.5, 5.0]), ["goal"])
S(
    "goal_only_no_path_exists",
    lambda d: (
        d["goal"].pop("path"),
        d["goal"].update(position=[3.0, 0.0]),
        d["obstacles"].append({"center": [1.5, 0.0], "radius": 1.05}),  # walls the road off
    ),
    expect="clean",  # documented: the run goes on, plan_status "no_path", not reached
)
S("goal_tolerance_zero", setk(["goal", "tolerance"], 0.0), ["tolerance"])
S("path_one_point", setk(["goal", "path"], [[0.0, 0.0]]), ["path"])
S("path_not_ending_at_goal", setk(["goal", "path"], [[0.0, 0.0], [0.5, 0.0]]), ["path"])
S("path_huge", setk(["goal", "path"], [[1.5 * i / 99999, 0.0] for i in range(100000)]), [])
S("path_20000_points", setk(["goal", "path"], [[i / 13333, 0.0] for i in range(20000)]), ["path"])
S("path_nan_point", setk(["goal", "path"], [[0.0, 0.0], [float("nan"), 0.0], [1.5, 0.0]]), ["path"])
S(
    "moving_obstacle_nan_velocity",
    setk(["obstacles", 0, "velocity"], [float("nan"), 0.0]),
    ["velocity"],
)
S(
    "moving_obstacle_huge_accel",
    lambda d: d["obstacles"][0].update(velocity=[0.0, 0.3], accel_std=1e9),
    ["accel_std"],
)
S(
    "moving_obstacle_on_start_track",
    lambda d: d["obstacles"].__setitem__(
        0, {"center": [1.4, 0.0], "radius": 0.1, "velocity": [-1.0, 0.0]}
    ),
    expect="clean",
)
S(
    "moving_obstacle_meas_std_only",
    lambda d: d["obstacles"][0].update(measurement_std=0.1),
    expect="clean",
)
S("moving_obstacle_velocity_3d", setk(["obstacles", 0, "velocity"], [0.0, 0.3, 0.0]), ["velocity"])
# learner / controller
S("T0_zero", setk(["learner", "T0"], 0), ["T0"])
S("T0_float", setk(["learner", "T0"], 100.0), ["T0"])
S("learner_beta_1", setk(["learner", "beta"], 1.0), ["beta"])
S("learner_mode_unknown", setk(["learner", "mode"], "fast"), ["mode"])
S(
    "change_detection_recent_gt_T0",
    setk(["learner", "change_detection"], {"recent": 500}),
    ["recent"],
)
S("horizon_zero", setk(["controller", "horizon"], 0), ["horizon"])
S("horizon_huge", setk(["controller", "horizon"], 100000), ["horizon"])
S("controller_beta_0", setk(["controller", "beta"], 0.0), ["beta"])
S("run_risk_0", setk(["controller", "run_risk"], 0.0), ["run_risk"])
S("run_risk_1", setk(["controller", "run_risk"], 1.0), ["run_risk"])
S("run_risk_nan", setk(["controller", "run_risk"], float("nan")), ["run_risk"])
S("run_risk_string", setk(["controller", "run_risk"], "5%"), ["run_risk"])
S("run_risk_tiny", setk(["controller", "run_risk"], 1e-300), expect="clean")
S("stage_margins_unknown", setk(["controller", "stage_margins"], "magic"), ["stage_margins"])
S("stage_margins_list", setk(["controller", "stage_margins"], ["period"]), ["stage_margins"])
S("stage_margins_recovery_ok", setk(["controller", "stage_margins"], "recovery"), expect="clean")
S("risk_unknown", setk(["controller", "risk"], "yolo"), ["risk"])
S("risk_share_1", setk(["controller", "risk_share"], 1.0), ["risk_share"])
S("weights_negative", setk(["controller", "weights"], {"track": -10.0}), ["track"])
S("default_controller_unknown", setk(["controller", "default"], "magic"), ["default"])
S("cruise_speed_over_wheel_limit", setk(["controller", "cruise_speed"], 50.0), expect="clean")
# planner
S(
    "planner_check_every_zero",
    lambda d: (d["goal"].pop("path"), d.__setitem__("planner", {"check_every": 0})),
    ["check_every"],
)
S(
    "planner_clearance_negative",
    lambda d: (d["goal"].pop("path"), d.__setitem__("planner", {"clearance": -0.1})),
    ["clearance"],
)
S(
    "planner_clearance_blocks_all",
    lambda d: (d["goal"].pop("path"), d.__setitem__("planner", {"clearance": 0.8})),
    expect="clean",
)
# file-level
S("file_bom", raw=lambda t: b"\xef\xbb\xbf" + t.encode(), expect="clean")
S("file_utf16", raw=lambda t: t.encode("utf-16"), tokens=[])
S("file_binary", raw=os.urandom(2000).decode("latin-1"), tokens=[])
S(
    "file_duplicate_key",
    raw=lambda t: t.replace('name = "tiny"', 'name = "tiny"\nname = "tiny2"'),
    tokens=[],
)
S("file_deep_nesting", raw=lambda t: t + "\nx = " + "[" * 10000 + "]" * 10000 + "\n", tokens=[])
S(
    "file_name_traversal",
    raw=lambda t: t.replace('name = "tiny"', 'name = "../../victim"'),
    tokens=["name"],
)
S("file_name_unicode", raw=lambda t: t.replace('name = "tiny"', 'name = "tïny"'), expect="clean")
S(
    "file_description_control",
    raw=lambda t: t.replace('description = "tiny"', 'description = "a\\u001b[31mred"'),
    tokens=["description"],
)
S(
    "file_description_huge",
    raw=lambda t: t.replace('description = "tiny"', 'description = "' + "x" * 2_000_000 + '"'),
    tokens=[],
)
S("file_empty", raw="", tokens=[])
S("file_only_comment", raw="# nothing\n", tokens=[])


def scenario_text(edit, raw):
    if raw is not None:
        return raw(SCENARIO) if callable(raw) else raw
    d = copy.deepcopy(BASE)
    edit(d)
    return dump(d)


@pytest.mark.parametrize(("edit", "tokens", "expect", "raw"), CASES)
def test_an_abused_scenario_file_is_refused_by_file_and_field(tmp_path, edit, tokens, expect, raw):
    from scenarios.errors import ScenarioError
    from scenarios.schema.config import load_scenario

    text = scenario_text(edit, raw)
    path = tmp_path / "bad.toml"
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    if expect == "clean":
        try:
            load_scenario(path)
        except ScenarioError as err:
            assert "bad.toml" in str(err)
        return
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    before = fingerprint(out)
    result = runner.invoke(app, ["run", str(path), "-c", "drmpc", "-o", str(out), "--no-figures"])
    assert_refused(result, ["bad.toml", *tokens], "drmpc run")
    assert fingerprint(out) == before
