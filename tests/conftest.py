"""Fixtures shared by every test package.

Statistical tests
-----------------
A test whose verdict depends on random draws is marked
``@pytest.mark.statistical(false_alarm=P)``, ``P`` being the probability, stated before the
first run, that it fails although the implementation is right. It draws every seed from the
``seed_offset`` fixture, so that ``benchmarks/false_alarm_check.py`` can run it over many
disjoint seed sets (environment variable ``DRMPC_TEST_SEED_OFFSET``) and compare its failure
rate with ``P``. With the variable unset the offset is 0 and the suite is deterministic.
"""

from __future__ import annotations

import os

import pytest


def _seed_offset() -> int:
    text = os.environ.get("DRMPC_TEST_SEED_OFFSET", "0")
    try:
        value = int(text)
    except ValueError:
        raise pytest.UsageError(f"DRMPC_TEST_SEED_OFFSET must be an integer, got {text!r}"
                                ) from None
    if value < 0:
        raise pytest.UsageError(f"DRMPC_TEST_SEED_OFFSET must be >= 0, got {value}")
    return value


@pytest.fixture
def seed_offset() -> int:
    """Offset added to every seed of a statistical test (0 unless the variable is set).

    A test uses seeds ``seed_offset * STRIDE + i`` with a stride larger than the number of
    seeds it draws, so that different offsets give disjoint seed sets.
    """
    return _seed_offset()


def pytest_collection_modifyitems(config, items):
    """Check that every statistical test states its false-alarm probability."""
    for item in items:
        marker = item.get_closest_marker("statistical")
        if marker is None:
            continue
        p = marker.kwargs.get("false_alarm")
        if not isinstance(p, float) or not 0.0 < p < 1.0:
            raise pytest.UsageError(
                f"{item.nodeid}: @pytest.mark.statistical needs false_alarm=<float in (0, 1)>")
