"""Values the schema accepts at the edges of its bounds: every run must survive them.

Issue 9 class 2 is "values the schema accepts but the run cannot survive". The bounds keep
memory and run time in check; these runs check the other half: a scenario at a corner of
the accepted ranges runs to the end (fallbacks and soft constraints allowed), its states
stay finite, and its result is saved, reloaded and summarised.
"""

import copy
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from scenarios.analysis.evaluation import run_metrics
from scenarios.loop.closed_loop import run_scenario
from scenarios.loop.result import ClosedLoopResult
from scenarios.schema.config import parse_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from make_corpus import _set, full_example  # noqa: E402

CORNERS = {
    "risk-level-tiny": [("controller.beta", 1e-300)],
    "confidence-tiny": [("learner.beta", 1e-300)],
    "sub-gaussian-tiny": [("learner.sigma", 1e-300)],
    "noise-at-its-bound": [("noise.components[0].sigma", 100.0),
                           ("noise.components[1].half_width", 100.0)],
    "window-of-one": [("learner.T0", 1), ("learner.change_detection", None)],
    "window-at-its-bound": [("learner.T0", 5000)],
    "coarsest-step": [("timing.h", 0.1), ("timing.mpc_period", 0.1), ("timing.duration", 0.5)],
    "horizon-at-its-bound": [("controller.horizon", 100)],
    "wheels-that-cannot-turn": [("robot.wheel_speed_max", 1e-300),
                                ("robot.wheel_speed_min", -1e-300)],
    "axle-tiny": [("robot.R", 1e-300)],
    "free-slack": [("controller.weights.slack", 1e-300)],
    "road-parameter-at-its-bound": [("zones[0].e", [1000.0, 1000.0]),
                                    ("road.default_e", [-1000.0, 1000.0])],
    "no-cost": [("controller.weights.track", 0.0), ("controller.weights.terminal", 0.0),
                ("controller.weights.effort", 0.0), ("controller.weights.smooth", 0.0),
                ("controller.weights.trust", 0.0)],
    "paper-learner": [("learner.mode", "paper"), ("learner.change_detection", None)],
}


def corner(name):
    doc = _set(full_example(), "timing.duration", 0.3)
    for path, value in CORNERS[name]:
        if value is None:
            parent, _, key = path.rpartition(".")
            node = doc
            for p in parent.split("."):
                node = node[p]
            del node[key]
        else:
            doc = _set(doc, path, value)
    return parse_scenario(copy.deepcopy(doc), name)


@pytest.mark.parametrize("name", sorted(CORNERS))
def test_a_run_at_a_corner_of_the_bounds_survives(name, tmp_path):
    sc = corner(name)
    for controller in ("nominal", "drmpc"):
        result = run_scenario(sc, controller, seed=0)
        assert np.all(np.isfinite(result.x)), (name, controller)
        metrics = json.loads(json.dumps(run_metrics(result), allow_nan=False))
        assert metrics["n_solves"] == sc.timing.n_periods
        result.save(tmp_path / controller)
        again = ClosedLoopResult.load(tmp_path / controller)
        assert np.array_equal(again.x, result.x)
