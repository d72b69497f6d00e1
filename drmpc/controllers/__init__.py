"""The controllers: one ``solve`` interface, one result type (:class:`drmpc.MPCSolution`)."""

from drmpc.controllers.base import BaseMPC, ConvexMPC
from drmpc.controllers.dr import DRMPC, SampleAverageMPC
from drmpc.controllers.nominal import NominalMPC
from drmpc.controllers.nonlinear import NonlinearMPC

__all__ = ["BaseMPC", "ConvexMPC", "DRMPC", "NominalMPC", "NonlinearMPC", "SampleAverageMPC"]
