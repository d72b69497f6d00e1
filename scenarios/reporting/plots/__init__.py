"""Figures of closed-loop runs and campaigns (matplotlib, one module per figure family).

Every function takes results (and optionally an ``Axes``) and returns the ``Figure``;
:func:`save_run_figures` and :func:`save_comparison_figures` write the standard set as PNG.
"""

from scenarios.reporting.plots._style import use_file_backend
from scenarios.reporting.plots.ambiguity import plot_ambiguity
from scenarios.reporting.plots.animation import save_gif
from scenarios.reporting.plots.clearance import plot_clearance
from scenarios.reporting.plots.learning import plot_learning
from scenarios.reporting.plots.map import plot_map
from scenarios.reporting.plots.solve_time import plot_solve_times
from scenarios.reporting.plots.standard import save_comparison_figures, save_run_figures

__all__ = ["plot_ambiguity", "plot_clearance", "plot_learning", "plot_map", "plot_solve_times",
           "save_comparison_figures", "save_gif", "save_run_figures", "use_file_backend"]
