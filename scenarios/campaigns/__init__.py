"""Campaigns: many (scenario, controller, seed) runs, their identity, folder and checks.

:mod:`.runspec` and :mod:`.versioning` (what identifies a run), :mod:`.campaign` (Dask,
resumable), :mod:`.campaign_folder` and :mod:`.integrity` (the folder as untrusted input),
:mod:`.run_budget` (run-budget variants), :mod:`.calibration` (calibration runs).
"""
