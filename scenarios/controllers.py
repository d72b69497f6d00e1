"""The controllers a user can compare, and how the closed loop feeds each of them.

Every controller is a :mod:`drmpc` controller plus a *feed*: where its weights ``alpha``
and its ambiguity set come from.

============== ========================== ============== =================================
name           controller                 alpha          ambiguity set
============== ========================== ============== =================================
nominal        ``drmpc.NominalMPC``       learned        none (certainty equivalent)
nominal-smooth ``drmpc.NominalMPC``       fixed (1,0,0)  none; does not learn
sample-average ``drmpc.SampleAverageMPC`` learned        learned atoms, radius unused
drmpc          ``drmpc.DRMPC``            learned        learned atoms and radius eps_hat
oracle         ``drmpc.DRMPC``            alpha* of zone atoms drawn from the true noise,
                                                         radius eps(T0, beta) of the Lemma
nonlinear      ``drmpc.NonlinearMPC``     learned        none (IPOPT, certainty equivalent)
open-loop      the paper's wheel plan     learned        none (no solve)
============== ========================== ============== =================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from scenarios.config import Scenario
from scenarios.errors import CampaignError

__all__ = ["COMPARE_DEFAULT", "CONTROLLERS", "BuiltController", "ControllerSpec",
           "build_controller", "controller_names", "get_spec", "mpc_config", "oracle_atoms"]


@dataclass(frozen=True)
class ControllerSpec:
    """A named controller and how the closed loop feeds it.

    Attributes
    ----------
    name : str
        Name used on the command line.
    description : str
        One line for ``drmpc --help`` and the reports.
    kind : {"nominal", "sample-average", "drmpc", "nonlinear", "open-loop"}
        Which :mod:`drmpc` controller (or none) is built.
    alpha_source : {"learned", "fixed", "oracle"}
        Learned by ``PLearner``, fixed to ``(1, 0, 0)`` (the smooth-road model), or the true
        ``alpha*`` of the zone the robot is in.
    ambiguity_source : {"none", "learned", "oracle"}
        No ambiguity set, the learner's, or one with atoms drawn from the true noise.
    learns : bool
        Whether the learner runs during the loop.
    """

    name: str
    description: str
    kind: Literal["nominal", "sample-average", "drmpc", "nonlinear", "open-loop"]
    alpha_source: Literal["learned", "fixed", "oracle"]
    ambiguity_source: Literal["none", "learned", "oracle"]
    learns: bool = True


CONTROLLERS: dict[str, ControllerSpec] = {
    spec.name: spec for spec in (
        ControllerSpec("nominal", "nominal MPC on the learned mean model (certainty "
                       "equivalent)", "nominal", "learned", "none"),
        ControllerSpec("nominal-smooth", "nominal MPC on the fixed smooth-road model "
                       "alpha = (1, 0, 0); does not learn", "nominal", "fixed", "none",
                       learns=False),
        ControllerSpec("sample-average", "sample-average CVaR MPC: learned atoms, radius 0",
                       "sample-average", "learned", "learned"),
        ControllerSpec("drmpc", "Wasserstein DR-CVaR MPC on the learned ambiguity set",
                       "drmpc", "learned", "learned"),
        ControllerSpec("oracle", "DR-CVaR MPC fed alpha* of the current zone and atoms "
                       "drawn from the true noise", "drmpc", "oracle", "oracle"),
        ControllerSpec("nonlinear", "nonlinear nominal MPC (CasADi + IPOPT) on the learned "
                       "mean model", "nonlinear", "learned", "none"),
        ControllerSpec("open-loop", "the paper's open-loop wheel-speed plan "
                       "v = 10 -/+ 0.5 sin(20 h pi t); no solve", "open-loop", "learned",
                       "none"),
    )
}
"""Every controller by name."""

COMPARE_DEFAULT = ("nominal", "nominal-smooth", "sample-average", "drmpc", "oracle")
"""Controllers compared by ``drmpc compare`` when none are named."""


def controller_names() -> list[str]:
    """Names of every available controller."""
    return list(CONTROLLERS)


def get_spec(name: str) -> ControllerSpec:
    """Return the spec of controller ``name``.

    Raises
    ------
    CampaignError
        If there is no controller of that name.
    """
    try:
        return CONTROLLERS[name]
    except KeyError:
        raise CampaignError(f"unknown controller {name!r}; choose from "
                            f"{', '.join(CONTROLLERS)}") from None


def mpc_config(scenario: Scenario, **overrides: Any):
    """Return the ``drmpc.MPCConfig`` of a scenario (omitted settings keep its defaults).

    Parameters
    ----------
    scenario : Scenario
    **overrides
        Extra ``MPCConfig`` fields (e.g. ``seed``).

    Returns
    -------
    drmpc.MPCConfig
    """
    from drmpc import MPCConfig

    c = scenario.controller
    w = c.weights
    kwargs: dict[str, Any] = {
        "horizon": c.horizon, "beta": c.beta, "body_radius": scenario.robot.body_radius,
        "v_max": scenario.robot.wheel_speed_max, "v_min": scenario.robot.wheel_speed_min,
    }
    optional = {"w_track": w.track, "w_terminal": w.terminal, "w_effort": w.effort,
                "w_smooth": w.smooth, "w_trust": w.trust, "slack_penalty": w.slack,
                "cruise_speed": c.cruise_speed, "dv_max": c.dv_max,
                "radius_growth": c.radius_growth, "backend": c.backend}
    kwargs.update({k: v for k, v in optional.items() if v is not None})
    kwargs.update(overrides)
    return MPCConfig(**kwargs)


@dataclass(frozen=True)
class BuiltController:
    """A controller built for one scenario.

    Attributes
    ----------
    spec : ControllerSpec
    controller : object or None
        The :mod:`drmpc` controller (``None`` for the open loop); has
        ``solve(x0, alpha, ambiguity, reference, d_prev) -> MPCSolution``.
    e_list : tuple of (float, float)
        Road parameters of the predictors (the paper's ``e^(i)``).
    """

    spec: ControllerSpec
    controller: Any
    e_list: tuple[tuple[float, float], ...]


def build_controller(name: str, scenario: Scenario, seed: int = 0) -> BuiltController:
    """Build controller ``name`` for ``scenario`` (the optimization problem is built once).

    Parameters
    ----------
    name : str
        One of :func:`controller_names`.
    scenario : Scenario
    seed : int
        Seed of the controller's own randomness (bootstrap of horizon atoms).

    Returns
    -------
    BuiltController
    """
    from drmpc import (
        DRMPC,
        HalfSpace,
        NominalMPC,
        NonlinearMPC,
        Obstacle,
        SampleAverageMPC,
        UnicycleModel,
    )
    from learning import PAPER_E

    spec = get_spec(name)
    e_list = tuple(tuple(float(v) for v in e) for e in PAPER_E)
    if spec.kind == "open-loop":
        return BuiltController(spec, None, e_list)
    t = scenario.timing
    model = UnicycleModel(h=t.h, r=scenario.robot.r, R=scenario.robot.R, e_list=e_list,
                          steps_per_period=t.steps_per_period)
    cfg = mpc_config(scenario, seed=int(seed))
    obstacles = [Obstacle(center=o.center, radius=o.radius) for o in scenario.obstacles]
    edges = [HalfSpace(normal=e.normal, offset=e.offset) for e in scenario.road.edges]
    cls = {"nominal": NominalMPC, "sample-average": SampleAverageMPC, "drmpc": DRMPC,
           "nonlinear": NonlinearMPC}[spec.kind]
    return BuiltController(spec, cls(model, cfg, obstacles=obstacles, edges=edges), e_list)


def oracle_atoms(rng: np.random.Generator, noise, h: float, T: int) -> np.ndarray:
    """Residual atoms ``h * w`` drawn from the true noise, shape ``(T, 3)``, state units."""
    return h * np.asarray(noise.sample(rng, T), dtype=float)
