import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from learning.errors import ConfigurationError
from learning.window import RollingWindow


def test_window_keeps_the_last_capacity_rows_oldest_first():
    w = RollingWindow(capacity=3, width=1, n_sums=1)
    for k in range(5):
        w.push([float(k)], (float(k),))
    np.testing.assert_array_equal(w.rows()[:, 0], [2.0, 3.0, 4.0])
    assert w.sums() == [9.0]
    assert len(w) == 3 and w.full


def test_partial_window_returns_only_what_it_holds():
    w = RollingWindow(capacity=5, width=2, n_sums=2)
    w.push([1.0, 2.0], (1.0, 2.0))
    w.push([3.0, 4.0], (3.0, 4.0))
    np.testing.assert_array_equal(w.rows(), [[1, 2], [3, 4]])
    assert w.sums() == [4.0, 6.0]


def test_rolling_sums_equal_exact_sums_after_many_pushes_with_cancellation():
    rng = np.random.default_rng(0)
    cap = 97
    w = RollingWindow(capacity=cap, width=0, n_sums=3)
    terms = []
    for k in range(20000):
        # large offset + small signal: the regime where naive rolling sums drift
        t = (1e6 + rng.normal(), rng.normal() * 1e-8, (-1) ** k * 1e8 + rng.normal())
        terms.append(t)
        w.push([], t)
        if k % 1000 == 999:
            exact = [math.fsum(tt[j] for tt in terms[-cap:]) for j in range(3)]
            got = w.sums()
            for g, e, scale in zip(got, exact, [1e6 * cap, 1e-8 * cap, 1e8 * cap],
                                   strict=True):
                assert abs(g - e) <= 1e-15 * scale


def test_clear_resets_everything():
    w = RollingWindow(capacity=2, width=1, n_sums=1)
    w.push([1.0], (1.0,))
    w.clear()
    assert len(w) == 0 and w.sums() == [0.0] and w.rows().shape == (0, 1)


@settings(max_examples=60, deadline=None)
@given(cap=st.integers(1, 12),
       values=st.lists(st.floats(-1e12, 1e12, allow_nan=False), min_size=1, max_size=80))
def test_rolling_sum_equals_the_correctly_rounded_sum_of_the_last_capacity_values(cap, values):
    w = RollingWindow(capacity=cap, width=0, n_sums=1)
    for v in values:
        w.push([], (v,))
    exact = math.fsum(values[-cap:])
    scale = math.fsum(abs(v) for v in values) + 1.0
    assert abs(w.sums()[0] - exact) <= 4e-16 * scale


def test_invalid_sizes_raise_configuration_error():
    for args in ((0, 1, 1), (3, -1, 1), (3, 1, -1)):
        with pytest.raises(ConfigurationError):
            RollingWindow(*args)


@pytest.mark.parametrize("pushes", [4, 7, 23])
def test_keep_last_holds_the_newest_rows_in_order_and_sums_them_exactly(pushes):
    cap = 7
    w = RollingWindow(capacity=cap, width=1, n_sums=2)
    for k in range(pushes):
        w.push([float(k)], (float(k), 0.1 * k))
    held = min(pushes, cap)
    for keep in (held, 3, 1, 0):
        w2 = RollingWindow(capacity=cap, width=1, n_sums=2)
        for k in range(pushes):
            w2.push([float(k)], (float(k), 0.1 * k))
        w2.keep_last(keep)
        newest = list(range(pushes - keep, pushes))
        assert len(w2) == keep
        np.testing.assert_array_equal(w2.rows()[:, 0], newest)
        assert w2.terms() == [(float(k), 0.1 * k) for k in newest]
        assert w2.sums() == [math.fsum(newest), math.fsum(0.1 * k for k in newest)]
        # pushing continues normally and evicts the oldest kept sample first
        for k in range(pushes, pushes + cap):
            w2.push([float(k)], (float(k), 0.1 * k))
        np.testing.assert_array_equal(w2.rows()[:, 0], range(pushes, pushes + cap))


@pytest.mark.parametrize("pushes", [0, 3, 7, 8, 19])
def test_matmul_equals_the_window_order_rows_times_C(pushes):
    cap = 7
    w = RollingWindow(capacity=cap, width=4, n_sums=1)
    rng = np.random.default_rng(pushes)
    for _ in range(pushes):
        w.push(list(rng.normal(size=4)), (0.0,))
    C = rng.normal(size=(3, 2))                     # applied to the first 3 columns
    np.testing.assert_allclose(w.matmul(C), w.rows()[:, :3] @ C, rtol=1e-15, atol=1e-15)
    assert w.matmul(C).shape == (min(pushes, cap), 2)


def test_ring_is_a_read_only_view_of_the_rows_held():
    w = RollingWindow(capacity=3, width=2, n_sums=0)
    for k in range(5):
        w.push([float(k), 0.0], ())
    ring = w.ring()
    assert sorted(ring[:, 0]) == [2.0, 3.0, 4.0]
    with pytest.raises(ValueError):
        ring[0, 0] = 1.0


def _reference_push(s, c, terms, old):
    """The rolling TwoSum update as first written (zip over range), for the bit-identity test."""
    if old is not None:
        for j, a, o in zip(range(len(s)), terms, old, strict=True):
            sj = s[j]
            tj = sj - o
            bp = tj - sj
            err = (sj - (tj - bp)) - (o + bp)
            sj = tj
            tj = sj + a
            bp = tj - sj
            c[j] += err + ((sj - (tj - bp)) + (a - bp))
            s[j] = tj
    else:
        for j, a in zip(range(len(s)), terms, strict=True):
            sj = s[j]
            tj = sj + a
            bp = tj - sj
            c[j] += (sj - (tj - bp)) + (a - bp)
            s[j] = tj


def test_push_keeps_the_same_bits_as_the_first_formulation_of_the_rolling_sums():
    # the hot loop was rewritten for speed; its sums and compensations must not change a bit
    rng = np.random.default_rng(5)
    cap, n = 37, 11
    w = RollingWindow(capacity=cap, width=2, n_sums=n)
    s, c, ring = [0.0] * n, [0.0] * n, [None] * cap
    for k in range(cap * 9):
        scale = 10.0 ** rng.integers(-12, 12, size=n)
        t = tuple((rng.standard_normal(n) * scale).tolist())
        i = k % cap
        _reference_push(s, c, t, ring[i])
        ring[i] = t
        w.push([1.0, 2.0], t)
        if w._pushes_since_resum == 0:   # the exact re-sum every capacity pushes
            s = [math.fsum(tt[j] for tt in ring) for j in range(n)]
            c = [0.0] * n
        assert w._s == s and w._c == c
    with pytest.raises(ValueError, match="11 terms"):
        w.push([1.0, 2.0], (1.0,))
