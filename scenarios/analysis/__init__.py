"""Evaluation of runs: metric formulas, the metric groups of a run and its per-instant table.

:mod:`.metrics` (array formulas, the Wilson interval), :mod:`.evaluation` (the metrics of a
:class:`~scenarios.loop.result.ClosedLoopResult`) and :mod:`.timeseries` (one row per MPC
instant).
"""
