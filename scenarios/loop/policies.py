"""Policies: what turns an instant, ``alpha`` and an ambiguity set into a period's inputs.

A policy wraps what decides the wheel speeds: a :mod:`drmpc` controller
(:class:`MPCPolicy`) or a precomputed plan (:class:`OpenLoopPolicy`). It returns a
:class:`Decision`: the input of every plant step of the period, a status, the controller's
``MPCSolution`` if there is one, and any per-instant values to record (``extra``).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol

import numpy as np

from scenarios.loop.instant import Instant
from scenarios.loop.reference import Reference, Target

__all__ = ["Decision", "MPCPolicy", "OpenLoopPolicy", "Policy", "warmup_decision"]


@dataclass(frozen=True, eq=False)
class Decision:
    """What is applied over one MPC period.

    Attributes
    ----------
    inputs : numpy.ndarray, shape (m, 2)
        Wheel speeds of each plant step of the period, rad/s.
    status : str
        ``MPCSolution.status``, or ``"warmup"`` / ``"open-loop"`` when nothing was solved.
    solution : drmpc.MPCSolution or None
        The controller's solution (None when nothing was solved).
    extra : mapping of str to scalar or array
        Per-instant values recorded into ``ClosedLoopResult.extra`` under their key (e.g. a
        planner's replan flag, the constraint level a controller kept).
    """

    inputs: np.ndarray
    status: str
    solution: Any = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def d(self) -> np.ndarray:
        """Input recorded for the period (its first plant step's), shape ``(2,)``."""
        return self.inputs[0]


def warmup_decision(m: int, d0: np.ndarray | None = None, n_input: int = 2) -> Decision:
    """``d0`` (default 0) held for the ``m`` plant steps of a warm-up period, status ``"warmup"``.

    Parameters
    ----------
    m : int
        Plant steps per period.
    d0 : numpy.ndarray or None
        Inputs (wheel speeds, rad/s, for the unicycle), shape ``(n_input,)`` (the scenario's
        ``start.d0``); ``None``: zeros.
    n_input : int
        The robot's input dimension (``robot.n_input``), for ``d0 = None``.
    """
    if d0 is None:
        return Decision(np.zeros((m, n_input)), "warmup")
    return Decision(np.tile(np.asarray(d0, dtype=float), (m, 1)), "warmup")


class Policy(Protocol):
    """Decides the inputs of each MPC period.

    A policy may also have ``summary() -> dict``: what the run's result keeps of it beyond
    the per-instant values (merged into ``ClosedLoopResult.info``, e.g. a planner's paths).
    """

    warmup_periods: int
    """Periods at the start during which ``d = 0`` is applied without calling :meth:`decide`."""

    def reset(self) -> None:
        """Forget everything from a previous run (the policy is reused across seeds)."""
        ...

    def decide(self, now: Instant, alpha: np.ndarray, ambiguity: Any) -> Decision:
        """Return the inputs of the period starting at ``now``."""
        ...


@dataclass(frozen=True, eq=False)
class MPCPolicy:
    """A :mod:`drmpc` controller tracking a reference, its input held over the period.

    Attributes
    ----------
    controller : object
        Has ``solve(x0, alpha, ambiguity, reference, d_prev) -> MPCSolution`` and ``reset()``
        (and the keywords ``guide`` and ``warm_start`` if the reference gives them).
    reference : scenarios.loop.reference.Reference
        ``reference(now)`` gives the controller's reference at an instant (a goal ``(2,)``
        or positions ``(N + 1, 2)``, metres, or a :class:`~scenarios.loop.reference.Target`
        that adds a guide path, new poses and values to record), e.g. a
        :class:`~scenarios.loop.reference.PlannerReference`.
    m : int
        Plant steps per MPC period.
    warmup_periods : int
        Warm-up periods (default 1: every controller's first solve sees ``m`` transitions).
    extra : callable, optional
        ``extra(solution) -> {name: value}``: values of each solution to record per instant
        (``ClosedLoopResult.extra``), e.g. which constraint level held.
    warm_start : callable, optional
        ``warm_start(x0, poses, alpha) -> drmpc.WarmStart``: the initial guess built from the
        poses of a path the reference has just planned (``Target.poses``), e.g.
        :func:`drmpc.path_warm_start`; ``None``: new paths give no warm start.
    """

    controller: Any
    reference: Reference
    m: int
    warmup_periods: int = 1
    extra: Callable[[Any], Mapping[str, Any]] | None = None
    warm_start: Callable[[np.ndarray, np.ndarray, np.ndarray], Any] | None = None

    def reset(self) -> None:
        """Reset the controller (its previous plan) and the reference (a planner's state)."""
        self.controller.reset()
        self.reference.reset()

    def decide(self, now: Instant, alpha: np.ndarray, ambiguity: Any) -> Decision:
        """Solve at ``now`` and hold the first input of the plan for the period."""
        target = self.reference(now)
        if isinstance(target, Target):
            options: dict[str, Any] = {}
            if target.guide is not None:
                options["guide"] = target.guide
            if target.poses is not None and self.warm_start is not None:
                options["warm_start"] = self.warm_start(now.x, target.poses, alpha)
            if now.obstacles is not None:
                options["obstacles"] = now.obstacles
            sol = self.controller.solve(now.x, alpha, ambiguity, target.positions,
                                        now.d_held, **options)
            extra = dict(target.extra)
        else:
            options = {} if now.obstacles is None else {"obstacles": now.obstacles}
            sol = self.controller.solve(now.x, alpha, ambiguity, target, now.d_held,
                                        **options)
            extra = {}
        d = np.asarray(sol.d, dtype=float)
        if self.extra is not None:
            extra.update(self.extra(sol))
        return Decision(np.broadcast_to(d, (self.m, d.shape[-1])), str(sol.status), sol,
                        extra)

    def summary(self) -> dict[str, Any]:
        """Return the reference's ``summary()`` (e.g. the planned paths), or ``{}``."""
        summary = getattr(self.reference, "summary", None)
        return {} if summary is None else dict(summary())


@dataclass(frozen=True, eq=False)
class OpenLoopPolicy:
    """A precomputed wheel-speed plan, played step by step (no solve, no warm-up).

    Attributes
    ----------
    plan : numpy.ndarray, shape (K, 2)
        Wheel speeds of every plant step of the run, rad/s.
    m : int
        Plant steps per MPC period.
    """

    plan: np.ndarray
    m: int
    warmup_periods: ClassVar[int] = 0

    def reset(self) -> None:
        """Nothing to forget."""

    def decide(self, now: Instant, alpha: np.ndarray, ambiguity: Any) -> Decision:
        """Return the plan's inputs for the plant steps ``k .. k + m - 1``."""
        return Decision(self.plan[now.k: now.k + self.m], "open-loop")
