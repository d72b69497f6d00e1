"""Model predictive controllers for the unicycle, one of them distributionally robust.

``drmpc`` consumes any object with ``atoms`` ``(T, 3)``, ``center`` ``(3,)`` and ``radius``
(the :class:`AmbiguityLike` protocol), e.g. ``learning.AmbiguitySet``; it never imports the
``learning`` or ``scenarios`` packages.
"""

from drmpc.ambiguity import AmbiguityLike, SimpleAmbiguity
from drmpc.config import MPCConfig
from drmpc.controllers import DRMPC, NominalMPC, NonlinearMPC, SampleAverageMPC
from drmpc.cvar import empirical_cvar
from drmpc.errors import (
    ConfigurationError,
    DimensionError,
    DRMPCError,
    NotDPPError,
)
from drmpc.geometry import HalfSpace, Obstacle
from drmpc.horizon import StageAmbiguity, stage_ambiguity
from drmpc.model import Linearization, UnicycleModel
from drmpc.reference import Goal, Reference
from drmpc.risk import closed_form_tightening, worst_case_cvar
from drmpc.solution import MPCSolution

__all__ = [
    "AmbiguityLike",
    "ConfigurationError",
    "DimensionError",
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
    "Reference",
    "SampleAverageMPC",
    "SimpleAmbiguity",
    "StageAmbiguity",
    "UnicycleModel",
    "closed_form_tightening",
    "empirical_cvar",
    "stage_ambiguity",
    "worst_case_cvar",
]
