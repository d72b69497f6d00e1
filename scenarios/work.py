"""How much work one run of a scenario is, before it starts (``drmpc run`` says so).

One run solves one quadratic program per MPC period; a program has ``horizon`` stages of
``constraints`` half-spaces (the obstacles and the road edges). The product
``periods x horizon x constraints`` is a size of the run that scales like its solve time
over the range of the library (the solver's time grows about linearly in stages and
constraints for these sparse programs). :data:`SECONDS_PER_UNIT` turns it into a rough
duration; it was measured on the library's scenarios (see its docstring) and is only a
guide: a run is bounded by ``--run-timeout``, not by this estimate.
"""

from __future__ import annotations

from dataclasses import dataclass

from scenarios.config import Scenario

__all__ = ["LARGE_WORK", "SECONDS_PER_UNIT", "Work", "estimate_work"]

SECONDS_PER_UNIT = 2e-6
"""Rough wall time per unit of work (period x stage x constraint), s, on one core. Measured
with ``drmpc run`` of ``three_zones`` (nominal and drmpc), see docs/reliability.md; the
DR-MPC and the nonlinear controller are slower per unit than the nominal one, so this is the
order of magnitude, not a promise."""

LARGE_WORK = 5e7
"""Work above which ``drmpc run`` warns before it starts (about two minutes at
:data:`SECONDS_PER_UNIT`)."""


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
        """Rough wall time, s (:data:`SECONDS_PER_UNIT`)."""
        return self.units * SECONDS_PER_UNIT

    @property
    def large(self) -> bool:
        """Whether the run is above :data:`LARGE_WORK`."""
        return self.units > LARGE_WORK

    def describe(self) -> str:
        """``"20000 periods x horizon 100 x 48 constraints = 9.6e+07 (roughly 3 min)"``."""
        s = self.seconds
        rough = f"{s:.0f} s" if s < 120 else (f"{s / 60:.0f} min" if s < 7200
                                              else f"{s / 3600:.1f} h")
        return (f"{self.periods} periods x horizon {self.horizon} x {self.constraints} "
                f"constraints = {self.units:.2g} (roughly {rough} on one core)")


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
