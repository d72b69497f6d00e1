"""Figures of closed-loop runs and campaigns (matplotlib, one module per figure family).

Every function takes results (and optionally an ``Axes``) and returns the ``Figure``;
:func:`save_run_figures` and :func:`save_comparison_figures` write the standard set as PNG.
"""

from scenarios.plots.ambiguity import plot_ambiguity
from scenarios.plots.animation import save_gif
from scenarios.plots.clearance import plot_clearance
from scenarios.plots.learning import plot_learning
from scenarios.plots.map import plot_map
from scenarios.plots.solve_time import plot_solve_times
from scenarios.plots.standard import save_comparison_figures, save_run_figures

__all__ = ["plot_ambiguity", "plot_clearance", "plot_learning", "plot_map", "plot_solve_times",
           "save_comparison_figures", "save_gif", "save_run_figures"]
