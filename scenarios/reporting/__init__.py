"""Reports of runs and campaigns: tables, the HTML report, frontiers and figures.

:mod:`.report` (the comparison table and ``report.md``), :mod:`.html_report`
(``report.html`` from ``templates/``), :mod:`.frontier` and :mod:`.run_frontier` (risk against
performance), :mod:`.plots` (one module per figure family).
"""
