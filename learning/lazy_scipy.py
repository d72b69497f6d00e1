"""scipy for the few functions of :mod:`learning` that need it, loaded when first called.

``import learning`` does without scipy: in a fresh process ``scipy.stats`` costs about 1 s of
CPU, ``scipy.optimize`` about 0.7 s and ``scipy.special`` 0.3-0.5 s, while the learner's
default path (its update, alpha, the radius and the default change bounds) needs none of
them. The reference distances of :mod:`learning.wasserstein` and the Gaussian change bound
of :mod:`learning.change` take their scipy function from :func:`scipy_module`, the one place
where this package loads a module on demand.
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["scipy_module"]


def scipy_module(name: str) -> ModuleType:
    """Return ``scipy.<name>`` (``"optimize"``, ``"special"``, ``"stats"``), imported now.

    Parameters
    ----------
    name : str
        The scipy subpackage.

    Returns
    -------
    types.ModuleType
    """
    return importlib.import_module(f"scipy.{name}")  # on demand: see the module docstring
