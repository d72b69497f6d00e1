"""A worker plugin of the local campaign cluster: a closing worker process ends at once.

:class:`scenarios.campaigns.campaign.CampaignCluster` registers it on the workers it starts. When
the
cluster closes, each worker process would otherwise finalize its interpreter (numpy, CasADi,
matplotlib and the rest of a campaign's imports): 1 to 2.5 s, waited for at the end of every
``drmpc compare``. By then every run is committed (atomically, see
:func:`scenarios.campaigns.campaign.run_one`, which a killed worker cannot leave half-written) and
the
results are back in the main process, so the worker process ends with ``os._exit`` when its
plugins are torn down. Left behind: the workers' empty lock files in Dask's scratch folder,
which the next local cluster removes.
"""

from __future__ import annotations

import os
import sys

from distributed import WorkerPlugin

__all__ = ["QuickExit"]


class QuickExit(WorkerPlugin):
    """End the worker process with ``os._exit(0)`` when the worker closes."""

    name = "drmpc-quick-exit"

    def teardown(self, worker) -> None:
        """Flush the standard streams and end the process (no interpreter finalization)."""
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
