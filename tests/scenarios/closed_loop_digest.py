"""Digests of a few closed loops of library scenarios (the bit-identity guard).

``python tests/scenarios/closed_loop_digest.py`` prints the digests of :data:`CASES` with the
code of the checkout; ``tests/scenarios/test_closed_loop_digest.py`` asserts them against the
values stored there, which were produced from main at 540ef8f, before the application learned
other robot kinds.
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


def digest(name: str, controller: str, seed: int) -> str:
    """Return the sha256 of the covered arrays of one closed loop (hex, 16 digits)."""
    from scenarios.closed_loop import run_scenario

    result = run_scenario(name, controller, seed)
    h = hashlib.sha256()
    for field in FIELDS:
        arr = np.ascontiguousarray(getattr(result, field))
        h.update(field.encode())
        h.update(str(arr.dtype).encode() + str(arr.shape).encode())
        h.update(arr.tobytes())
    return h.hexdigest()[:16]


if __name__ == "__main__":
    for case in CASES:
        print(f"    {case!r}: {digest(*case)!r},")
