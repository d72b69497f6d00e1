"""Model predictive controllers for a learned robot model, one of them distributionally robust.

``drmpc`` consumes any object with ``residuals`` ``(T, n)`` and ``radius`` (the
:class:`AmbiguityLike` protocol), e.g. ``learning.AmbiguitySet``; it never imports the
``learning`` or ``scenarios`` packages. The robot comes from :mod:`robots` through a
:class:`ParametricModel` (:class:`UnicycleModel` for the paper's robot).
"""

from drmpc.ambiguity import AmbiguityLike, CalibratedAmbiguity, ParameterSet, SimpleAmbiguity
from drmpc.config import MPCConfig
from drmpc.controllers import DRMPC, NominalMPC, NonlinearMPC, SampleAverageMPC
from drmpc.cvar import empirical_cvar
from drmpc.errors import (
    ConcurrentUseError,
    ConfigurationError,
    DRMPCError,
    NotDPPError,
    ShapeError,
)
from drmpc.geometry import HalfSpace, Obstacle
from drmpc.horizon import StageAmbiguity, stage_ambiguity
from drmpc.model import Linearization, ParametricModel, UnicycleModel
from drmpc.obstacles import ObstacleForecast
from drmpc.reference import Goal
from drmpc.risk import closed_form_tightening, worst_case_cvar
from drmpc.solution import MPCSolution
from drmpc.warm_start import WarmStart, path_warm_start

__all__ = [
    "AmbiguityLike",
    "CalibratedAmbiguity",
    "ConcurrentUseError",
    "ConfigurationError",
    "DRMPC",
    "DRMPCError",
    "Goal",
    "HalfSpace",
    "Linearization",
    "MPCConfig",
    "MPCSolution",
    "NominalMPC",
    "NonlinearMPC",
    "NotDPPError",
    "Obstacle",
    "ObstacleForecast",
    "ParameterSet",
    "ParametricModel",
    "SampleAverageMPC",
    "ShapeError",
    "SimpleAmbiguity",
    "StageAmbiguity",
    "UnicycleModel",
    "WarmStart",
    "closed_form_tightening",
    "empirical_cvar",
    "path_warm_start",
    "stage_ambiguity",
    "worst_case_cvar",
]
