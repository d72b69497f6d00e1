"""Argument edges of PLearner (issue 9, class 5): every bad input ends in a documented error."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from learning import ChangeDetection, PLearner, unicycle_predictors
from learning.errors import ConfigurationError, LearningError, NonFiniteError, ShapeError
from learning.window import MAX_WINDOW_BYTES, RollingWindow
from robots.validation import probability, real_array

PRED = unicycle_predictors()


def _fed(n=20, **kwargs):
    L = PLearner(PRED, T0=10, **kwargs)
    x = np.zeros(3)
    for k in range(n):
        d = np.array([10.0 + math.sin(k), 10.0])
        xn = PRED.alpha_star((4.0, 0.0)) @ PRED(k, x, d)
        L.update(x, d, xn)
        x = xn
    return L


@pytest.mark.parametrize("bad", [
    np.array([1 + 2j, 0.0, 0.0]),                       # complex
    np.array(["1.0", "2.0", "3.0"]),                    # strings
    np.array([1.0, None, 0.0], dtype=object),           # object
    np.array([0.0, 1.0, 2.0], dtype=object),            # object of numbers: still not real
    np.array([True, False, True]),                      # bools
    [1 + 0j, 0.0, 0.0],                                 # complex in a list
    ["1.0", 0.0, 0.0],                                  # a string in a list
    [True, 0.0, 0.0],                                   # a bool in a list
    b"abc",                                             # bytes
    "abc",                                              # a string
    {"a": 1.0},                                         # a mapping
])
@pytest.mark.parametrize("arg", ["x", "d", "x_next"])
def test_update_with_non_real_entries_raises_shape_error_naming_the_argument(bad, arg):
    L = _fed()
    T, t = L.T, L.t
    good = {"x": np.zeros(3), "d": np.zeros(2), "x_next": np.zeros(3)}
    if arg == "d" and isinstance(bad, np.ndarray):
        bad = bad[:2]
    if arg == "d" and isinstance(bad, list):
        bad = bad[:2]
    good[arg] = bad
    with pytest.raises(ShapeError, match=rf"^{arg} must"):
        L.update(**good)
    assert L.T == T and L.t == t          # nothing changed


@pytest.mark.parametrize("t", ["3", 1 + 2j, float("nan"), float("inf"), True, [3]])
def test_update_and_ambiguity_set_reject_a_malformed_time_index(t):
    L = _fed()
    with pytest.raises(ShapeError, match="^t must"):
        L.update(np.zeros(3), np.zeros(2), np.zeros(3), t=t)
    with pytest.raises(ShapeError, match="^t must"):
        L.ambiguity_set(np.zeros(2), t=t)


def test_numpy_scalars_and_integer_arrays_are_accepted_as_real_numbers():
    L = _fed()
    assert L.update(np.arange(3), np.array([10, 10], dtype=np.int32), np.ones(3, np.float32),
                    t=np.int64(40))
    assert L.update([np.float64(0.0), 1, 2.0], (10.0, 10.0), [0.0, 1.0, 2.0], t=41.0)


@pytest.mark.parametrize("T0", [10**12, 10**9])
def test_a_window_too_large_for_memory_raises_configuration_error_naming_T0(T0):
    with pytest.raises(ConfigurationError, match=r"^T0 = .* GiB") as err:
        PLearner(PRED, T0=T0)
    assert "MAX_WINDOW_BYTES" in str(err.value)


def test_max_T0_is_the_documented_memory_bound_and_is_accepted():
    L = PLearner(PRED, T0=1)
    per = RollingWindow.bytes_per_sample(L._window.width, L._window.n_sums)
    assert L.max_T0 == MAX_WINDOW_BYTES // per
    assert 10**6 < L.max_T0 < 10**7          # "about 2 million" in the PLearner docstring
    PLearner(PRED, T0=L.max_T0)              # allocated lazily: building it is cheap
    with pytest.raises(ConfigurationError, match="T0"):
        PLearner(PRED, T0=L.max_T0 + 1)


def test_bytes_per_sample_counts_the_row_and_the_term_tuple():
    # 12 floats of row (96 bytes), list slot 8, tuple header + 11 pointers, 11 float objects
    import sys
    assert RollingWindow.bytes_per_sample(12, 11) == 96 + 8 + sys.getsizeof((0.0,) * 11) + 264


@pytest.mark.parametrize("bad", [np.array([1j, 0.0]), ["a", 1.0], np.array([True, False]),
                                 np.zeros(3), [[1.0, 2.0, 3.0]], None])
def test_ambiguity_set_rejects_malformed_inputs_with_shape_error(bad):
    L = _fed()
    with pytest.raises(ShapeError, match="^d must"):
        L.ambiguity_set(bad)


def test_ambiguity_set_reports_an_overflowing_prediction_as_non_finite():
    L = _fed()
    with pytest.raises(NonFiniteError, match="overflow"):
        L.ambiguity_set(np.array([1e308, 1e308]))


def test_validators_added_to_robots():
    assert probability(0.25, "beta") == 0.25
    for bad in (0.0, 1.0, float("nan"), True, "0.5", 1 + 0j, None):
        with pytest.raises(ConfigurationError, match="^beta"):
            probability(bad, "beta")
    np.testing.assert_array_equal(real_array([[1], [2]], (2,), "v"), [1.0, 2.0])
    assert real_array([1, 2], (2,), "v").dtype == np.float64
    np.testing.assert_array_equal(real_array([np.nan, 1.0], (2,), "v"), [np.nan, 1.0])
    for bad in (["1", "2"], [1j, 2], [True, False], [[1.0], [2.0, 3.0]], [1.0], object()):
        with pytest.raises(ShapeError, match="^v must"):
            real_array(bad, (2,), "v")


# --------------------------------------------------------------------- property-based
def _anything():
    scalars = st.one_of(st.none(), st.booleans(), st.integers(-10**20, 10**20),
                        st.floats(allow_nan=True, allow_infinity=True),
                        st.complex_numbers(allow_nan=True), st.text(max_size=3),
                        st.binary(max_size=3))
    vectors = st.one_of(
        st.lists(scalars, max_size=4),
        st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=4
                 ).map(np.array),
        st.lists(st.floats(-1e308, 1e308), min_size=3, max_size=3).map(np.array),
        st.lists(st.floats(-1e308, 1e308), min_size=2, max_size=2).map(np.array),
        st.lists(st.integers(-10**6, 10**6), min_size=2, max_size=3).map(np.array),
        st.lists(st.complex_numbers(allow_nan=False, allow_infinity=False), min_size=2,
                 max_size=3).map(np.array),
        st.lists(st.text(max_size=2), min_size=2, max_size=3).map(np.array),
        st.dictionaries(st.text(max_size=2), st.floats(), max_size=2),
    )
    return st.one_of(scalars, vectors)


def _real_vector(size):
    return st.lists(st.floats(-1e6, 1e6), min_size=size, max_size=size).map(np.array)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=st.one_of(_anything(), _real_vector(3)), d=st.one_of(_anything(), _real_vector(2)),
       xn=st.one_of(_anything(), _real_vector(3)),
       t=st.one_of(st.none(), _anything(), st.integers(-100, 10**6)))
def test_no_input_to_update_raises_anything_but_shape_error(x, d, xn, t):
    L = _fed()
    try:
        out = L.update(x, d, xn, t=t)
    except ShapeError:
        return
    assert out in (True, False)
    assert math.isfinite(L.estimate().gamma) or L.estimate().gamma == math.inf
    assert np.all(np.isfinite(L.alpha))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(d=st.one_of(_anything(), _real_vector(2)), x=st.one_of(st.none(), _anything(),
                                                               _real_vector(3)),
       t=st.one_of(st.none(), _anything(), st.integers(-100, 10**6)),
       mode=st.sampled_from(["default", "paper"]), fed=st.booleans())
def test_no_input_to_ambiguity_set_raises_anything_but_documented_errors(d, x, t, mode, fed):
    L = _fed(mode=mode) if fed else PLearner(PRED, T0=10, mode=mode)
    try:
        amb = L.ambiguity_set(d, x=x, t=t)
    except (ShapeError, NonFiniteError, LearningError):
        return
    assert amb.residuals.shape[1] == 3 and np.all(np.isfinite(amb.residuals))
    assert np.all(np.isfinite(amb.center))
    assert amb.radius > 0 and not math.isnan(amb.radius)


_CONFIG_VALUES = st.one_of(_anything(), st.floats(-2, 2), st.integers(-5, 10**13),
                           st.sampled_from(["default", "paper", "theorem", "data"]))


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kwargs=st.dictionaries(
    st.sampled_from(["T0", "beta", "theta", "sigma", "mode", "delta", "lam", "alpha0",
                     "radius_rule", "change_detection"]),
    st.one_of(_CONFIG_VALUES, st.builds(ChangeDetection, recent=st.integers(1, 400))),
    max_size=4))
def test_no_constructor_argument_raises_anything_but_documented_errors(kwargs):
    try:
        L = PLearner(PRED, **kwargs)
    except (ConfigurationError, ShapeError):
        return
    assert L.T0 >= 1 and 0 < L.beta < 1 and 0 < L.delta < 1


@pytest.mark.parametrize("kwargs", [dict(recent=10, longer=(5,)), dict(longer=(60, 60)),
                                    dict(longer="100"), dict(longer=(100.5,)),
                                    dict(bound="chisq"), dict(bound=None)])
def test_change_detection_rejects_bad_lengths_and_bounds(kwargs):
    with pytest.raises(ConfigurationError, match="ChangeDetection"):
        ChangeDetection(**kwargs)


def test_the_longest_recent_part_must_fit_in_the_window():
    with pytest.raises(ConfigurationError, match="T0"):
        PLearner(PRED, T0=100, change_detection=ChangeDetection(recent=50, longer=(100,)))
