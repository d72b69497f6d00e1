"""Digests of a few closed loops of library scenarios (the bit-identity guard).

``python tests/scenarios/loop/closed_loop_digest.py`` prints the digests of :data:`CASES` with the
code of the checkout (``--library``: of every unicycle scenario of the library with the
nominal MPC and the DR-MPC, seed 0; run it with ``PYTHONPATH`` at another checkout to
compare two); ``tests/scenarios/loop/test_closed_loop_digest.py`` asserts them against the values
stored there (those of main at 540ef8f, before the application learned other robot kinds,
until issue 22's re-baseline printed them anew).
"""

from __future__ import annotations

import hashlib

import numpy as np

#: (library scenario, controller, seed): whole runs (to the goal or the end of the duration)
CASES = (
    ("three_zones", "drmpc", 0),
    ("three_zones", "sample-average", 1),
    ("slippery_uturn_goal", "drmpc", 2),
    ("noisy_road", "nominal", 3),
    ("gap_after_change", "drmpc-paper", 4),
)

#: The result arrays that the digest covers (none of them a time measurement).
FIELDS = ("x", "zone", "d", "alpha", "alpha_star", "eps_hat", "eps", "gamma", "H", "cost",
          "max_slack", "status", "fallback", "stage1_normals", "stage1_offsets",
          "stage1_tightening", "plan_x", "snapshot_residuals", "snapshot_radius")


def digest(name: str, controller: str, seed: int,
           overrides: dict[tuple[str, str], object] | None = None) -> str:
    """Return the sha256 of the covered arrays of one closed loop (hex, 16 digits).

    ``overrides`` maps ``(table, key)`` to a value set in the validated scenario before the
    run (e.g. the defaults of an older checkout).
    """
    from scenarios.loop.closed_loop import run_scenario
    from scenarios.schema.config import load_scenario

    scenario = load_scenario(name)
    if overrides:
        data = scenario.model_dump()
        for (table, key), value in overrides.items():
            data[table][key] = value
        scenario = type(scenario).model_validate(data)
    result = run_scenario(scenario, controller, seed)
    h = hashlib.sha256()
    for field in FIELDS:
        arr = np.ascontiguousarray(getattr(result, field))
        h.update(field.encode())
        h.update(str(arr.dtype).encode() + str(arr.shape).encode())
        h.update(arr.tobytes())
    return h.hexdigest()[:16]


def library_cases(controllers: tuple[str, ...] = ("nominal", "drmpc"),
                  seed: int = 0) -> list[tuple[str, str, int]]:
    """Every unicycle scenario of the library (but the paper's open loop) x ``controllers``."""
    from scenarios.schema.config import load_scenario
    from scenarios.schema.library import list_scenarios

    names = [e.name for e in list_scenarios() if e.name != "paper_open_loop"
             and getattr(load_scenario(e.name).robot, "kind", "unicycle") == "unicycle"]
    return [(name, c, seed) for name in names for c in controllers]


if __name__ == "__main__":
    import sys

    cases = library_cases() if "--library" in sys.argv else CASES
    for case in cases:
        print(f"    {case!r}: {digest(*case)!r},")
