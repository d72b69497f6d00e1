"""The compiled guided half-spaces (drmpc.planning.kernel) against the numpy form.

The numpy form (``guided_halfspaces``, angles and ``arctan2``) is the reference; the kernel
writes the same clip without angles, so the two agree to rounding (1e-12 here, on unit
normals and on offsets of metres), on random inputs that reach every branch and on the
degenerate ones (a point on a centre, an anchor inside a disk, an anchor opposite the
point, a one-point path), with the fallbacks (a path too long for the kernel, another
number of stages) and through pickling.
"""

import pickle

import numpy as np
import pytest

from drmpc.planning._paths import Track, dedupe
from drmpc.planning.homotopy import guided_halfspaces
from drmpc.planning.kernel import MAX_SEGMENTS, GuidedKernel, padded_segments

ATOL = 1e-12


def random_case(rng, max_way=12):
    """Obstacles, a path among them and linearization points near it (m)."""
    n_way = int(rng.integers(1, max_way))
    path = np.cumsum(rng.normal(0.0, 1.0, (n_way, 2)), axis=0)
    track = Track(dedupe(path))
    k = int(rng.integers(1, 7))
    centers = path[rng.integers(0, n_way, k)] + rng.normal(0.0, 1.5, (k, 2))
    rho = rng.uniform(0.05, 1.0, k)
    n = int(rng.integers(1, 25))
    q = path[rng.integers(0, n_way, n)] + rng.normal(0.0, 1.0, (n, 2))
    if rng.random() < 0.2:                                   # a point inside a disk
        q[int(rng.integers(0, n))] = centers[0] + 0.5 * rho[0] * rng.uniform(-1, 1, 2)
    if rng.random() < 0.1:                                   # a point on a centre
        q[int(rng.integers(0, n))] = centers[-1]
    reach = float(rng.choice([0.0, 0.3, 0.5, 2.0, 50.0]))
    return q, track, centers, rho, reach


def assert_close(got, want):
    for g, w in zip(got, want, strict=True):
        assert g.shape == w.shape
        np.testing.assert_allclose(g, w, rtol=0.0, atol=ATOL)


@pytest.mark.parametrize("seed", range(300))
def test_kernel_equals_the_numpy_form(seed):
    q, track, centers, rho, reach = random_case(np.random.default_rng(seed))
    kernel = GuidedKernel(q.shape[0], centers, rho, reach)
    assert_close(kernel(q, track), guided_halfspaces(q, track, centers, rho, reach))


def test_every_branch_is_reached_by_the_random_cases():
    """Near and far obstacles, points inside, on a centre, and each clip are exercised."""
    seen = {"near": 0, "far": 0, "inside": 0, "centre": 0, "clipped": 0}
    for seed in range(300):
        q, track, centers, rho, reach = random_case(np.random.default_rng(seed))
        dist = np.hypot(*(q[:, None, :] - centers).transpose(2, 0, 1))
        gap = dist.min(axis=0) - rho
        seen["near"] += int((gap < reach).sum())
        seen["far"] += int((gap >= reach).sum())
        seen["inside"] += int((dist < rho).sum())
        seen["centre"] += int((dist < 1e-12).sum())
        feet = track.feet(q)
        plain = (centers - q[:, None, :]) / np.maximum(dist, 1e-300)[..., None]
        normals, _ = guided_halfspaces(q, track, centers, rho, 50.0)
        away = np.hypot(*(feet[:, None, :] - centers).transpose(2, 0, 1)) > rho
        seen["clipped"] += int((away & (np.abs(normals - plain).max(axis=-1) > 1e-6)).sum())
    assert all(v > 0 for v in seen.values()), seen


def test_anchor_opposite_the_point_turns_clockwise_as_the_angle_form():
    """``v = -u``: the angle form wraps pi to -pi and turns clockwise; so must the kernel."""
    centers, rho = np.array([[0.0, 0.0]]), np.array([0.5])
    q = np.array([[1.0, 0.0], [0.0, 2.0]])
    track = Track(np.array([[-1.5, 0.0], [-1.0, 0.0]]))     # feet: (-1, 0) for both points
    kernel = GuidedKernel(2, centers, rho, 50.0)
    got = kernel(q, track)
    assert_close(got, guided_halfspaces(q, track, centers, rho, 50.0))
    # first point: u = +x, v = -x, both arcs 60 degrees wide; clockwise from u to -60
    # degrees, outside v's arc (120..240), so clipped to its nearer edge, 240 degrees
    np.testing.assert_allclose(-got[0][0, 0], [-0.5, -np.sqrt(0.75)], atol=ATOL)


def test_point_on_a_centre_and_anchor_inside_a_disk():
    centers, rho = np.array([[1.0, 0.0], [3.0, 0.0]]), np.array([0.4, 0.4])
    q = np.array([[1.0, 0.0], [2.0, 0.5], [3.0, 0.1]])
    track = Track(np.array([[0.0, 0.0], [4.0, 0.0]]))      # through both centres
    kernel = GuidedKernel(3, centers, rho, 0.5)
    got = kernel(q, track)
    assert_close(got, guided_halfspaces(q, track, centers, rho, 0.5))
    np.testing.assert_array_equal(got[0][0, 0], [1.0, 0.0])   # on the centre: normal +x


@pytest.mark.parametrize("n_way", [1, 2, MAX_SEGMENTS + 1, MAX_SEGMENTS + 2, 60])
def test_path_lengths_around_the_kernel_sizes(n_way):
    """A one-point path, the largest padded size, and longer paths (the numpy fallback)."""
    rng = np.random.default_rng(n_way)
    path = np.column_stack([np.linspace(0.0, 6.0, n_way), 0.3 * np.sin(np.arange(n_way))])
    track = Track(dedupe(path))
    centers = np.array([[1.0, 0.5], [3.0, -0.4], [5.0, 0.2]])
    rho = np.array([0.3, 0.4, 0.3])
    q = np.column_stack([np.linspace(0.0, 6.0, 10), rng.normal(0.0, 0.5, 10)])
    kernel = GuidedKernel(10, centers, rho, 0.5)
    assert_close(kernel(q, track), guided_halfspaces(q, track, centers, rho, 0.5))


def test_padding_keeps_the_feet():
    track = Track(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]]))
    seg = padded_segments(track, 8)
    assert seg.shape == (5, 8)
    np.testing.assert_array_equal(seg[:2, 2:], np.tile([[2.0], [0.0]], (1, 6)))
    np.testing.assert_array_equal(seg[2:, 2:], 0.0)


def test_other_stage_counts_take_the_numpy_form_and_results_are_fresh():
    q, track, centers, rho, _ = random_case(np.random.default_rng(7))
    kernel = GuidedKernel(q.shape[0] + 3, centers, rho, 50.0)
    assert_close(kernel(q, track), guided_halfspaces(q, track, centers, rho, 50.0))
    kernel = GuidedKernel(q.shape[0], centers, rho, 50.0)
    first = kernel(q, track)
    kept = [a.copy() for a in first]
    first[0][...] = np.nan
    kernel(q + 1.0, track)                                   # another call reuses buffers
    for a, b in zip(first[1:], kept[1:], strict=True):
        np.testing.assert_array_equal(a, b)
    assert_close(kernel(q, track), kept)


def test_a_pickled_kernel_binds_its_own_buffers():
    q, track, centers, rho, reach = random_case(np.random.default_rng(11))
    kernel = GuidedKernel(q.shape[0], centers, rho, reach)
    want = kernel(q, track)
    copy = pickle.loads(pickle.dumps(kernel))
    assert_close(copy(q, track), want)
    assert_close(kernel(q, track), want)


def test_the_track_cache_follows_a_new_path():
    """Two tracks alternating: the padded segments are refreshed at every change."""
    centers, rho = np.array([[1.0, 0.0]]), np.array([0.3])
    above = Track(np.array([[0.0, 0.0], [1.0, 0.7], [2.0, 0.0]]))
    below = Track(np.array([[0.0, 0.0], [1.0, -0.7], [2.0, 0.0]]))
    q = np.column_stack([np.linspace(0.2, 1.8, 6), np.zeros(6)])
    kernel = GuidedKernel(6, centers, rho, 0.5)
    for track in (above, below, above, below):
        assert_close(kernel(q, track), guided_halfspaces(q, track, centers, rho, 0.5))


def test_without_casadi_buffers_the_numpy_form_is_used(monkeypatch):
    from drmpc.planning import kernel as module

    class NoBuffer:                                          # a CasADi Function of old
        pass

    monkeypatch.setattr(module, "_plain_function", lambda n, k: NoBuffer())
    q, track, centers, rho, reach = random_case(np.random.default_rng(5))
    kernel = GuidedKernel(q.shape[0], centers, rho, reach)
    assert not kernel._bound["ok"]
    assert_close(kernel(q, track), guided_halfspaces(q, track, centers, rho, reach))


def test_a_map_of_many_obstacles_takes_the_numpy_form():
    from drmpc.planning.kernel import MAX_OBSTACLES

    rng = np.random.default_rng(9)
    k = MAX_OBSTACLES + 1
    centers, rho = rng.uniform([0.0, -2.0], [40.0, 2.0], (k, 2)), np.full(k, 0.3)
    q = np.column_stack([np.linspace(0.0, 3.0, 10), np.zeros(10)])
    track = Track(np.array([[0.0, 0.0], [20.0, 0.5], [40.0, 0.0]]))
    kernel = GuidedKernel(10, centers, rho, 0.5)
    assert not kernel._bound["ok"]
    assert_close(kernel(q, track), guided_halfspaces(q, track, centers, rho, 0.5))
    small = GuidedKernel(10, centers[:MAX_OBSTACLES], rho[:MAX_OBSTACLES], 0.5)
    assert small._bound["ok"]
    assert_close(small(q, track), guided_halfspaces(q, track, centers[:MAX_OBSTACLES],
                                                    rho[:MAX_OBSTACLES], 0.5))
