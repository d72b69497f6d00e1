"""How much work one run of a scenario is, before it starts (``drmpc run`` says so).

One run solves one quadratic program per MPC period; a program has ``horizon`` stages of
``constraints`` half-spaces (the obstacles and the road edges). The work of a run is
``periods x horizon x constraints``; its CPU time is modelled as
``periods x (SECONDS_PER_PERIOD + SECONDS_PER_UNIT x horizon x constraints)``: a fixed cost
per period (learner, plant steps, bookkeeping) and a solve that grows with the program's
size. Both constants were measured (CPU time per period, ``time.process_time``, nominal
and drmpc controllers) on ``three_zones`` (horizon 10 x 4 constraints: 4.3-4.6 ms) and on a
scenario at the schema's bounds (horizon 100 x 48 constraints: 59-66 ms), on this project's
shared 2-core machine; the estimate is an order of magnitude, not a promise: a run is
bounded by ``--run-timeout``.
"""

from __future__ import annotations

from dataclasses import dataclass

from scenarios.schema.config import Scenario

__all__ = ["LARGE_SECONDS", "SECONDS_PER_PERIOD", "SECONDS_PER_UNIT", "Work", "estimate_work"]

SECONDS_PER_PERIOD = 4e-3
"""CPU time of one MPC period besides the solve, s (fit of the two measurements above)."""

SECONDS_PER_UNIT = 1.2e-5
"""CPU time of the solve per stage x constraint, s (fit of the two measurements above)."""

LARGE_SECONDS = 120.0
"""Estimated CPU time above which ``drmpc run`` warns before it starts, s."""


@dataclass(frozen=True)
class Work:
    """The size of one run.

    Attributes
    ----------
    periods : int
        MPC periods (one solve each).
    horizon : int
        Stages of each program.
    constraints : int
        Half-spaces per stage (obstacles + road edges; at least 1).
    """

    periods: int
    horizon: int
    constraints: int

    @property
    def units(self) -> int:
        """``periods x horizon x constraints``."""
        return self.periods * self.horizon * self.constraints

    @property
    def seconds(self) -> float:
        """Rough CPU time of the run on one core, s (the module's model)."""
        return self.periods * (SECONDS_PER_PERIOD
                               + SECONDS_PER_UNIT * self.horizon * self.constraints)

    @property
    def large(self) -> bool:
        """Whether the estimate is above :data:`LARGE_SECONDS`."""
        return self.seconds > LARGE_SECONDS

    def describe(self) -> str:
        """``"20000 periods x horizon 100 x 48 constraints = 9.6e+07 (roughly 21 min ...)"``."""
        s = self.seconds
        rough = f"{s:.0f} s" if s < 120 else (f"{s / 60:.0f} min" if s < 7200
                                              else f"{s / 3600:.1f} h")
        return (f"{self.periods} periods x horizon {self.horizon} x {self.constraints} "
                f"constraints = {self.units:.2g} (roughly {rough} of CPU on one core)")


def estimate_work(scenario: Scenario) -> Work:
    """Return the size of one run of ``scenario``.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    Work
    """
    constraints = len(scenario.obstacles) + len(scenario.road.edges)
    return Work(scenario.timing.n_periods, scenario.controller.horizon, max(1, constraints))
