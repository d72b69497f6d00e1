"""Third hostile corpus, class "library use from a notebook": the public API, bad arguments.

Written from a notebook user's side (issue 21): ``load_scenario``, ``run_scenario``,
``ClosedLoopResult.load``, ``PLearner``, ``MPCConfig``, ``DRMPC.solve``, the geometry and
CVaR helpers, called with the wrong types, shapes, NaN and out-of-range values. What must
hold: one exception of a clear type (a ``ValueError``/``TypeError``, an ``OSError`` for a
missing file, or the packages' own errors), whose message is one short line; never a hang,
an obscure ``IndexError``/``KeyError``/``AttributeError`` from deep inside, nor silence.
Regression of this pass: ``run_scenario(sc, "drmpc", 1.5)`` ran seed 1 (and ``"3"`` ran
seed 3) without a word.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
from hostile_kit import SCENARIO  # noqa: E402

CLEAR = (ValueError, TypeError, OSError)
"""Builtin exception types a user can act on (the packages' errors derive from them or are
named by the test)."""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("api") / "tiny.toml"
    path.write_text(SCENARIO)
    return path


def _calls(tiny):
    from drmpc import (
        DRMPC,
        Goal,
        HalfSpace,
        MPCConfig,
        Obstacle,
        SimpleAmbiguity,
        UnicycleModel,
        empirical_cvar,
        worst_case_cvar,
    )
    from learning import PLearner, unicycle_predictors
    from scenarios import ClosedLoopResult, build_controller, load_scenario, run_scenario

    def learner():
        return PLearner(unicycle_predictors(), T0=10)

    def controller():
        return DRMPC(UnicycleModel(), MPCConfig(horizon=5))

    amb = SimpleAmbiguity(np.zeros((20, 3)), 0.01)
    sc = load_scenario(tiny)
    bad_copy = sc.model_copy(update={"timing": sc.timing.model_copy(update={"h": -1.0})})
    return {
        "load-none": lambda: load_scenario(None),
        "load-a-number": lambda: load_scenario(5),
        "load-etc-passwd": lambda: load_scenario("../../../etc/passwd"),
        "load-a-folder": lambda: load_scenario(tiny.parent),
        "run-unknown-controller": lambda: run_scenario(sc, "magic", 0),
        "run-seed-negative": lambda: run_scenario(sc, "nominal", -1),
        "run-seed-fraction": lambda: run_scenario(sc, "nominal", 1.5),
        "run-seed-integral-float": lambda: run_scenario(sc, "nominal", 2.0),
        "run-seed-text": lambda: run_scenario(sc, "nominal", "3"),
        "run-seed-true": lambda: run_scenario(sc, "nominal", True),
        "run-seed-2-to-the-64": lambda: run_scenario(sc, "nominal", 2**64),
        "run-an-invalid-model-copy": lambda: run_scenario(bad_copy, "nominal", 0),
        "load-result-missing": lambda: ClosedLoopResult.load(tiny.parent / "none"),
        "load-result-not-a-run": lambda: ClosedLoopResult.load(tiny.parent),
        "learner-T0-zero": lambda: PLearner(unicycle_predictors(), T0=0),
        "learner-beta-nan": lambda: PLearner(unicycle_predictors(), beta=float("nan")),
        "learner-unknown-setting": lambda: PLearner(unicycle_predictors(), T00=5),
        "learner-update-wrong-shape": lambda: learner().update(np.zeros(2), np.zeros(2),
                                                               np.zeros(3)),
        "learner-ambiguity-before-data": lambda: learner().ambiguity_set(np.zeros(2)),
        "predictors-h-zero": lambda: unicycle_predictors(h=0.0),
        "config-horizon-zero": lambda: MPCConfig(horizon=0),
        "config-beta-text": lambda: MPCConfig(beta="0.05"),
        "config-run-risk-nan": lambda: MPCConfig(run_risk=float("nan")),
        "config-risk-unknown": lambda: MPCConfig(risk="yolo"),
        "config-stage-margins-unknown": lambda: MPCConfig(stage_margins="magic"),
        "obstacle-radius-negative": lambda: Obstacle((0.0, 0.0), -1.0),
        "half-space-zero-normal": lambda: HalfSpace((0.0, 0.0), 1.0),
        "cvar-beta-zero": lambda: worst_case_cvar(np.zeros(10), 0.1, 1.0, 0.0),
        "cvar-of-nothing": lambda: empirical_cvar(np.zeros(0), 0.05),
        "solve-state-of-7": lambda: controller().solve(np.zeros(7), np.zeros(3), amb,
                                                       Goal((1.0, 0.0))),
        "solve-state-nan": lambda: controller().solve(np.array([np.nan, 0, 0]), np.zeros(3),
                                                      amb, Goal((1.0, 0.0))),
        "solve-no-arguments": lambda: controller().solve(),
        "drmpc-of-a-string": lambda: DRMPC("unicycle", MPCConfig(horizon=5)),
        "build-unknown-controller": lambda: build_controller("magic", sc),
    }


NAMES = ["load-none", "load-a-number", "load-etc-passwd", "load-a-folder",
         "run-unknown-controller", "run-seed-negative", "run-seed-fraction",
         "run-seed-integral-float", "run-seed-text", "run-seed-true", "run-seed-2-to-the-64",
         "run-an-invalid-model-copy", "load-result-missing", "load-result-not-a-run",
         "learner-T0-zero", "learner-beta-nan", "learner-unknown-setting",
         "learner-update-wrong-shape", "learner-ambiguity-before-data",
         "predictors-h-zero", "config-horizon-zero", "config-beta-text",
         "config-run-risk-nan", "config-risk-unknown", "config-stage-margins-unknown",
         "obstacle-radius-negative", "half-space-zero-normal",
         "cvar-beta-zero", "cvar-of-nothing", "solve-state-of-7",
         "solve-state-nan", "solve-no-arguments", "drmpc-of-a-string",
         "build-unknown-controller"]


@pytest.mark.parametrize("name", NAMES)
def test_a_bad_argument_raises_one_clear_exception(tiny, name):
    from drmpc import DRMPCError
    from learning import LearningError
    from scenarios.errors import CampaignError, ResultFormatError, ScenarioError

    call = _calls(tiny)[name]
    with pytest.raises(Exception) as info:      # noqa: B017  (the type is checked below)
        call()
    err = info.value
    own = (DRMPCError, LearningError, ScenarioError, CampaignError, ResultFormatError)
    assert isinstance(err, CLEAR + own), f"{type(err).__module__}.{type(err).__name__}: {err}"
    assert not isinstance(err, IndexError | KeyError | AttributeError | UnboundLocalError)
    message = str(err)
    assert message and len(message.splitlines()) <= 3 and len(message) <= 600, message


def test_the_run_seed_rule_is_the_campaigns(tiny):
    """``run_scenario`` and a campaign's files share one rule: integers in [0, 2^63 - 1]."""
    from scenarios import run_scenario
    from scenarios.campaigns.campaign_folder import MAX_SEED
    from scenarios.errors import ScenarioError
    from scenarios.loop.build import MAX_RUN_SEED, run_seed

    assert MAX_RUN_SEED == MAX_SEED
    assert run_seed(np.int64(7)) == 7 and run_seed(MAX_SEED) == MAX_SEED
    for bad in (1.5, 2.0, "3", True, np.bool_(True), -1, MAX_SEED + 1, None):
        with pytest.raises(ScenarioError, match="seed"):
            run_seed(bad)
    with pytest.raises(ScenarioError, match="seed 1.5"):
        run_scenario(tiny, "nominal", 1.5)


def test_what_is_documented_as_accepted_is_accepted():
    """Three tries of the pass that are documented behaviour, not errors: a non-finite
    transition is rejected by ``update`` returning False; ``SimpleAmbiguity`` takes a NaN
    radius (the controllers fall back) and a 1-d array as one atom."""
    from drmpc import SimpleAmbiguity
    from learning import PLearner, unicycle_predictors

    learner = PLearner(unicycle_predictors(), T0=10)
    assert learner.update(np.array([0, 0, np.nan]), np.zeros(2), np.zeros(3)) is False
    assert np.isnan(SimpleAmbiguity(np.zeros((5, 3)), float("nan")).radius)
    assert SimpleAmbiguity(np.zeros(3), 0.1).residuals.shape == (1, 3)
