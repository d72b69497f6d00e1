"""An initial guess that a caller (e.g. a path planner) gives a controller for one solve."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drmpc.errors import ConfigurationError
from robots.validation import finite_array

__all__ = ["WarmStart"]


@dataclass(frozen=True)
class WarmStart:
    """A guess of the plan: states, positions only, and/or inputs; every part optional.

    What each controller does with it:

    * ``inputs``: every controller linearizes (convex) or starts (nonlinear) around these
      inputs instead of its previous plan shifted by one period;
    * ``states`` or ``positions``: the nonlinear controller starts IPOPT from them (missing
      state components come from the roll-out of the nominal inputs; with ``positions`` only,
      the heading of a robot that has one is taken along the path); the convex controllers,
      whose plan is always the roll-out of its inputs, do not use them.

    Attributes
    ----------
    states : numpy.ndarray or None
        States ``x_0..x_N``, shape ``(N + 1, n)``.
    positions : numpy.ndarray or None
        Positions ``p_0..p_N`` (m), shape ``(N + 1, 2)`` (e.g. a planner's path); ignored
        when ``states`` is given.
    inputs : numpy.ndarray or None
        Inputs ``d_0..d_{N-1}``, shape ``(N, n_input)``.
    """

    states: np.ndarray | None = None
    positions: np.ndarray | None = None
    inputs: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.states is None and self.positions is None and self.inputs is None:
            raise ConfigurationError("WarmStart needs states, positions or inputs")
        for name in ("states", "positions", "inputs"):
            value = getattr(self, name)
            if value is not None:
                arr = np.asarray(finite_array(value, np.shape(value), f"WarmStart.{name}"))
                if arr.ndim != 2:
                    raise ConfigurationError(
                        f"WarmStart.{name} must be a 2-d array (time first), got shape "
                        f"{arr.shape}")
                object.__setattr__(self, name, arr)

    def checked(self, horizon: int, n: int, n_input: int) -> WarmStart:
        """Return ``self`` after checking the shapes against a controller.

        Raises
        ------
        robots.errors.ShapeError
            If a part has the wrong shape.
        """
        for name, shape in (("states", (horizon + 1, n)), ("positions", (horizon + 1, 2)),
                            ("inputs", (horizon, n_input))):
            value = getattr(self, name)
            if value is not None:
                finite_array(value, shape, f"warm_start.{name}")
        return self
