"""Online learning of parameterized uncertain dynamical environments (P-Learning).

Li, Fooladivanda, Martinez, "Online Learning of Parameterized Uncertain Dynamical
Environments with Finite-sample Guarantees". See docs/learning.md.
"""

from learning.ambiguity import AmbiguitySet
from learning.change import ChangeDetection
from learning.config import LearnerConfig
from learning.errors import ConfigurationError, LearningError, NonFiniteError, ShapeError
from learning.estimators import Estimate
from learning.learner import PLearner
from learning.parameter_confidence import ParameterConfidence
from learning.predictors import (
    PAPER_E,
    FunctionPredictors,
    PredictorSet,
    UnicyclePredictors,
    unicycle_predictors,
)

__all__ = [
    "AmbiguitySet",
    "ChangeDetection",
    "ConfigurationError",
    "Estimate",
    "LearnerConfig",
    "FunctionPredictors",
    "LearningError",
    "NonFiniteError",
    "PAPER_E",
    "PLearner",
    "ParameterConfidence",
    "PredictorSet",
    "ShapeError",
    "UnicyclePredictors",
    "unicycle_predictors",
]
