"""Wall time next to CPU time, for the benchmark scripts (``from _timing import Clock``).

On the shared development machine wall time counts descheduling; CPU time does not. Per-call
figures use ``time.thread_time`` (the calling thread); whole-script or whole-campaign figures
use :class:`Clock`: the CPU time of this process (every thread, ``time.process_time``) plus
that of its child processes that have ended (``resource.getrusage(RUSAGE_CHILDREN)``, e.g. a
local Dask cluster's workers once it is closed, or a ``subprocess.run``).
"""

from __future__ import annotations

import resource
import time

__all__ = ["Clock", "children_cpu"]


def children_cpu() -> float:
    """CPU seconds (user + system) of the ended, waited-for child processes so far."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


class Clock:
    """Started at construction; :meth:`read` gives ``(wall s, CPU s)`` since then."""

    def __init__(self) -> None:
        self.wall0 = time.perf_counter()
        self.cpu0 = time.process_time() + children_cpu()

    def read(self) -> tuple[float, float]:
        """Return the wall and CPU seconds elapsed (CPU: this process and ended children)."""
        return (time.perf_counter() - self.wall0,
                time.process_time() + children_cpu() - self.cpu0)

    def __str__(self) -> str:
        wall, cpu = self.read()
        return f"wall {wall:.1f} s, CPU {cpu:.1f} s"
