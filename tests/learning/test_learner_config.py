"""``learning.LearnerConfig``: the learner's settings as one frozen value, like MPCConfig."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from learning import (
    AmbiguitySet,
    ChangeDetection,
    ConfigurationError,
    LearnerConfig,
    ParameterConfidence,
    PLearner,
    unicycle_predictors,
)


def test_the_config_and_the_keyword_forms_build_the_same_learner():
    pred = unicycle_predictors()
    cfg = LearnerConfig(T0=120, beta=0.1, sigma=4e-4, delta=0.02,
                        change_detection=ChangeDetection(recent=10, longer=(50,)))
    a, b = PLearner(pred, cfg), PLearner(pred, T0=120, beta=0.1, sigma=4e-4, delta=0.02,
                                         change_detection=cfg.change_detection)
    assert a.config == b.config == dataclasses.replace(cfg, alpha0=(1.0, 0.0, 0.0))
    assert (a.T0, a.beta, a.sigma, a.delta) == (120, 0.1, 4e-4, 0.02)
    rng = np.random.default_rng(0)
    X = np.cumsum(rng.standard_normal((60, 3)) * 1e-3, axis=0)
    D = np.full((59, 2), 5.0)
    for learner in (a, b):
        learner.update_many(X, D)
    np.testing.assert_array_equal(a.alpha, b.alpha)
    assert a.ambiguity_set(D[-1]).radius == b.ambiguity_set(D[-1]).radius


def test_the_config_is_frozen_and_validated_when_built():
    cfg = LearnerConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.T0 = 5
    for bad, word in ((dict(T0=0), "T0"), (dict(beta=1.0), "beta"), (dict(sigma=0.0), "sigma"),
                      (dict(mode="other"), "mode"), (dict(radius_rule="magic"), "radius_rule"),
                      (dict(mode="paper", change_detection=ChangeDetection()), "mode"),
                      (dict(change_detection="yes"), "change_detection")):
        with pytest.raises(ConfigurationError, match=word):
            LearnerConfig(**bad)


def test_config_and_keywords_together_are_rejected():
    with pytest.raises(ConfigurationError, match="not both"):
        PLearner(unicycle_predictors(), LearnerConfig(), T0=50)
    with pytest.raises(ConfigurationError, match="LearnerConfig"):
        PLearner(unicycle_predictors(), {"T0": 50})


def test_the_sets_are_built_with_keywords_and_unknown_sigma_is_none():
    with pytest.raises(TypeError):
        AmbiguitySet(np.zeros((1, 3)), np.zeros(3), np.zeros(2), 0.0, 0.0, 0.0, 0.0,
                     np.ones(1), 0.0, 0.0, 1, 0, "default")
    basis = np.vstack([-np.ones((1, 2)), np.eye(2)])
    with pytest.raises(TypeError):
        ParameterConfidence(np.array([1.0, 0, 0]), basis, np.eye(2), 0.1, 0.05, 10)
    pc = ParameterConfidence(alpha=np.array([1.0, 0, 0]), basis=basis, shape=np.eye(2),
                             radius=0.1, delta=0.05, T=10)
    assert pc.sigma is None
    with pytest.raises(ValueError, match="sigma"):
        pc.with_delta(0.01)
    amb = PLearner(unicycle_predictors()).ambiguity_set(np.zeros(2), x=np.zeros(3))
    assert amb.sigma == 5e-4 and amb.parameter_confidence.sigma == 5e-4
