"""The Gaussian quantile of the period noise (the split construction's one unproven step), measured.

For each noise of the library's scenarios, the exact tail ``P(S > z_{1-b} sd(S))`` of the sum
``S`` of ``m = 50`` i.i.d. components of ``w``
(:func:`scenarios.campaigns.calibration.period_sum_tail`:
characteristic function to the 50th power, inverted by FFT), divided by ``b``: 1 means the
Gaussian quantile is exact, above 1 that it is optimistic. Usage::

    python benchmarks/calibration_clt.py [--m 50]
"""

from __future__ import annotations

import argparse

from scenarios.campaigns.calibration import period_sum_tail
from scenarios.schema.config import load_scenario
from scenarios.schema.library import list_scenarios

LEVELS = (0.005, 0.01, 0.025, 0.05, 0.1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--m", type=int, default=50)
    args = ap.parse_args()
    seen = {}
    for entry in list_scenarios():
        spec = load_scenario(entry.name).noise
        seen.setdefault(spec.model_dump_json(), (spec, []))[1].append(entry.name)
    print("tail of the 50-term sum at the Gaussian quantile, divided by the level b")
    print(f"{'scenarios':<60} {'sd(S)':>7} " + " ".join(f"b={b:<6g}" for b in LEVELS))
    for spec, names in seen.values():
        sd, tails = period_sum_tail(spec, args.m, LEVELS)
        print(f"{', '.join(names)[:60]:<60} {sd:7.4f} "
              + " ".join(f"{t / b:8.3f}" for t, b in zip(tails, LEVELS, strict=True)))


if __name__ == "__main__":
    main()
