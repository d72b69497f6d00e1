"""What a run depends on: the digest of its scenario and the version of the code.

A campaign keys each run by ``(scenario digest, controller, seed)`` and records the code
version that computed it, so that a result is never served for a scenario or a program
other than the one that produced it.

* The **scenario digest** is the SHA-256 of the validated scenario in canonical JSON
  (defaults filled in, edge normals normalized, keys sorted), without its ``description``.
  Two files that describe the same experiment share a digest whatever their layout,
  comments or path; editing any value that reaches the run changes it.
* The **code version** is the SHA-256 of the source of every module a run executes (the
  packages ``robots``, ``learning``, ``drmpc`` and ``scenarios`` minus the modules listed
  in :data:`PRESENTATION_MODULES`, which only present results) and of the versions of the
  numerical libraries a run calls. The package's version string is not used: it does not
  change while the code is edited, and a git commit is not available in an installed copy
  and says nothing about uncommitted edits. A change of a comment changes the version too;
  that errs on the side of recomputing, never of serving a stale result.
"""

from __future__ import annotations

import fnmatch
import functools
import hashlib
import importlib.metadata
import importlib.util
import json
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from scenarios.schema.config import Scenario

__all__ = ["PRESENTATION_MODULES", "RUN_LIBRARIES", "code_version", "code_version_sources",
           "scenario_digest"]

RUN_PACKAGES = ("robots", "learning", "drmpc", "scenarios")
"""Packages whose sources make up the code version."""

PRESENTATION_MODULES = (
    "scenarios/cli/*",
    "scenarios/outputs.py",
    "scenarios/campaigns/campaign.py",
    "scenarios/campaigns/integrity.py",
    "scenarios/campaigns/campaign_folder.py",
    "scenarios/io/safe_io.py",
    "scenarios/io/exits.py",
    "scenarios/loop/work.py",
    "scenarios/io/preflight.py",
    "scenarios/campaigns/runspec.py",
    "scenarios/campaigns/versioning.py",
    "scenarios/io/timeout.py",
    "scenarios/schema/library.py",
    "scenarios/paper.py",
    "scenarios/reporting/*",
    "scenarios/logs/*",
    "scenarios/bags/*",
)
"""Modules that only run, store or present campaigns (patterns relative to the packages'
parent). A module not listed here counts as run code: list a new module here only if no
run executes it."""

RUN_LIBRARIES = ("numpy", "scipy", "cvxpy", "clarabel", "casadi")
"""Third-party libraries whose versions enter the code version (they compute the run)."""


def scenario_digest(scenario: Scenario) -> str:
    """Return the SHA-256 (hex) of a validated scenario, description excluded.

    Parameters
    ----------
    scenario : Scenario

    Returns
    -------
    str
        64 hex digits.
    """
    data = scenario.model_dump(mode="json")
    data.pop("description", None)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def code_version_sources() -> list[tuple[str, Path]]:
    """List the source files that make up the code version.

    Returns
    -------
    list of (str, pathlib.Path)
        ``(package-relative path, file)``, sorted by the relative path.
    """
    files = []
    for package in RUN_PACKAGES:
        spec = importlib.util.find_spec(package)
        if spec is None or not spec.submodule_search_locations:
            continue
        root = Path(next(iter(spec.submodule_search_locations)))
        for path in sorted(root.rglob("*.py")):
            rel = f"{package}/{path.relative_to(root).as_posix()}"
            if "__pycache__" in rel or any(fnmatch.fnmatch(rel, pattern)
                                           for pattern in PRESENTATION_MODULES):
                continue
            files.append((rel, path))
    return sorted(files)


@functools.cache
def code_version() -> str:
    """Return the version of the code that computes runs, ``"<16 hex digits>"``.

    Computed once per process (a worker reports the code it loaded when it first ran).

    Returns
    -------
    str
    """
    h = hashlib.sha256()
    for rel, path in code_version_sources():
        h.update(rel.encode() + b"\0" + path.read_bytes() + b"\0")
    for lib in RUN_LIBRARIES:
        try:
            version = importlib.metadata.version(lib)
        except importlib.metadata.PackageNotFoundError:
            version = "absent"
        h.update(f"{lib}=={version}\0".encode())
    return h.hexdigest()[:16]

