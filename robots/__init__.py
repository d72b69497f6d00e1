"""Physical robot models shared by :mod:`learning`, :mod:`drmpc` and :mod:`scenarios`.

A leaf package: it imports neither of the others, and all of them may import it, so that
each physical model and the error types common to the project are written once. A robot
model (:class:`RobotModel`) is one class whose plant step is written against a math
namespace (:mod:`robots.namespace`), so that its numeric and symbolic versions are the same
source.
"""

from robots.bicycle import BICYCLE_E, Bicycle
from robots.errors import ConfigurationError, ShapeError
from robots.model import HeldInputMap, InputsForPath, RobotModel
from robots.namespace import NUMPY, PYMATH, MathNamespace, casadi_namespace
from robots.unicycle import Unicycle

__all__ = [
    "BICYCLE_E",
    "NUMPY",
    "PYMATH",
    "Bicycle",
    "ConfigurationError",
    "HeldInputMap",
    "InputsForPath",
    "MathNamespace",
    "RobotModel",
    "ShapeError",
    "Unicycle",
    "casadi_namespace",
]
