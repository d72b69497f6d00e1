"""Which side of each obstacle the planned path takes, and half-spaces that keep to it.

The MPC replaces each circular obstacle by one half-space per stage (``normal . p <= offset``,
the contract of :func:`drmpc.geometry.linearize_obstacles`). Taken as the tangent at the point
of the disk nearest the linearization point ``q_j`` alone, a straight prediction through an
obstacle yields a half-space that faces the robot and favours no side. Here the tangent point
is chosen with the planned path: it is the point of the disk nearest the path's point
``r_j`` corresponding to the stage, turned back towards ``q_j`` as far as needed to keep
``q_j`` admissible, and no further than keeps ``r_j`` admissible (``r_j`` wins when both
cannot hold). The path is in one homotopy class, so the half-spaces all open to its side.
"""

from __future__ import annotations

import numpy as np

from drmpc.planning._paths import Track, as_points, as_track
from drmpc.planning.world import as_circles
from robots.errors import ShapeError
from robots.validation import real

__all__ = ["obstacle_sides", "project_onto_path", "side_halfspaces"]


def project_onto_path(path: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nearest points of a polyline and their arc lengths.

    Parameters
    ----------
    path : numpy.ndarray
        Waypoints (m), shape ``(W, 2)``.
    points : numpy.ndarray
        Query points (m), shape ``(M, 2)``.

    Returns
    -------
    feet : numpy.ndarray
        The nearest point of the path to each query point (m), shape ``(M, 2)``.
    s : numpy.ndarray
        Arc length of each foot from the path's start (m), shape ``(M,)``; where two points
        of the path are equally near, the earlier one.
    """
    feet, s, _ = as_track(path).project(as_points(points, "points"))
    return feet, s


def obstacle_sides(path: np.ndarray | Track, obstacles: object) -> np.ndarray:
    """Return the side of the path on which each obstacle lies.

    For each centre ``c`` the nearest point ``p`` of the path and the path's direction ``t``
    there (at a waypoint, the mean of the two adjacent unit directions) give the sign of
    ``t x (c - p)``.

    Parameters
    ----------
    path : numpy.ndarray or Track
        Waypoints (m), shape ``(W, 2)``, or their segment arrays (a ``Plan``'s ``track``).
    obstacles : sequence
        ``((c_x, c_y), radius)`` pairs or objects with ``center`` and ``radius``.

    Returns
    -------
    numpy.ndarray
        Shape ``(K,)``, dtype int: ``+1`` the obstacle is on the path's left (the path goes
        round it clockwise), ``-1`` on its right (anticlockwise), ``0`` when the path
        does not pass it: its nearest point is the start or the end (the obstacle lies
        behind the start or beyond the goal), or the path has zero length.
    """
    track = as_track(path)
    centers, _ = as_circles(obstacles)
    out = np.zeros(centers.shape[0], dtype=int)
    if track.path.shape[0] < 2 or centers.shape[0] == 0:
        return out
    feet, s, seg = track.project(centers)
    cum = track.cum
    unit = np.column_stack([track.dx, track.dy]) / track.seg_len[:, None]
    tol = 1e-9 * max(cum[-1], 1.0)
    for k in range(centers.shape[0]):
        if s[k] <= tol or s[k] >= cum[-1] - tol:
            continue
        i = seg[k]
        t = unit[i]
        if abs(s[k] - cum[i]) <= tol and i > 0:        # at waypoint i: between segments i-1, i
            t = unit[i - 1] + unit[i]
        elif abs(s[k] - cum[i + 1]) <= tol and i + 1 < unit.shape[0]:
            t = unit[i] + unit[i + 1]
        d = centers[k] - feet[k]
        out[k] = int(np.sign(t[0] * d[1] - t[1] * d[0]))
    return out


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to ``[-pi, pi)`` (rad)."""
    return (angle + np.pi) % (2.0 * np.pi) - np.pi


def side_halfspaces(
    positions: np.ndarray,
    path: np.ndarray,
    obstacles: object,
    body_radius: float,
    *,
    margin: float = 0.0,
    anchors: np.ndarray | None = None,
    reach: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Tangent half-spaces of the inflated obstacles that keep to the planned side.

    Same contract as :func:`drmpc.geometry.linearize_obstacles`: for obstacle ``k`` at stage
    ``j`` the half-space ``a . p <= a . c - rho`` (``rho = radius + body_radius + margin``)
    is tangent to the inflated disk at ``c - rho a``, so it excludes the disk. A tangent
    half-space with tangent point ``c + rho u(theta)`` contains a point ``x`` outside the disk
    iff the angle between ``u(theta)`` and ``x - c`` is at most ``arccos(rho / ||x - c||)``;
    each point thus admits an arc of tangent angles. The tangent angle is the direction of
    the anchor ``r_j - c`` clipped to the arc of the linearization point ``q_j`` (so ``q_j``
    stays admissible), then clipped to the arc of ``r_j`` (so ``r_j`` is always admissible).
    If ``q_j`` is inside the disk, the tangent is at the point nearest ``r_j``; if ``r_j`` is
    (not a point of a valid plan), it is the plain tangent at the point nearest ``q_j``.

    Parameters
    ----------
    positions : numpy.ndarray
        Linearization points ``q_j`` of stages ``1..N`` (m), shape ``(N, 2)``, e.g. the
        shifted previous plan.
    path : numpy.ndarray or Plan
        The planned path (m), shape ``(W, 2)``, or the plan.
    obstacles : sequence or Circles
        ``K`` circles: ``((c_x, c_y), radius)`` pairs or objects with ``center``/``radius``.
    body_radius : float
        Robot radius (m) added to each radius.
    margin : float
        Further inflation (m), default 0 (the MPC's own constraint).
    anchors : numpy.ndarray or None
        The path's point ``r_j`` for each stage (m), shape ``(N, 2)``; ``None`` takes the
        nearest point of the path to ``q_j``. Passing the stage reference of
        :func:`~drmpc.planning.reference.plan_reference` is the other natural choice.
    reach : float or None
        An obstacle farther than ``reach`` (m) beyond ``rho`` from every linearization point
        gets the plain tangent at the point nearest ``q_j`` (that of
        :func:`~drmpc.geometry.linearize_obstacles`): its half-space keeps at least
        ``reach`` from every ``q_j``, so it cannot bind before the plan comes within
        ``reach`` of the obstacle, and computing it skips the path (the per-period fast path
        of a controller: most periods have no obstacle near). ``None`` (default): every
        obstacle keeps to the path's side.

    Returns
    -------
    normals : numpy.ndarray
        Unit normals ``a``, shape ``(N, K, 2)``.
    offsets : numpy.ndarray
        Offsets ``a . c - rho`` (m), shape ``(N, K)``.
    """
    q = as_points(positions, "positions")
    track = as_track(path)
    centers, radii = as_circles(obstacles)
    body = real(body_radius, "body_radius (m)", low=0.0)
    margin = real(margin, "margin (m)", low=0.0)
    n_stage = q.shape[0]
    if anchors is not None:
        anchors = as_points(anchors, "anchors")
        if anchors.shape != q.shape:
            raise ShapeError(f"anchors must have the shape of positions {q.shape}, "
                             f"got {anchors.shape}")
    if centers.shape[0] == 0:
        return np.zeros((n_stage, 0, 2)), np.zeros((n_stage, 0))
    rho = radii + body + margin                              # (K,)
    if reach is None:
        r = track.feet(q) if anchors is None else anchors
        return _sided(q, r, centers, rho)
    return guided_halfspaces(q, track, centers, rho, real(reach, "reach (m)", low=0.0),
                             anchors)


def guided_halfspaces(q: np.ndarray, track: Track, centers: np.ndarray, rho: np.ndarray,
                      reach: float, anchors: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`side_halfspaces` with ``reach`` on checked arrays: a controller's hot path.

    Parameters
    ----------
    q : numpy.ndarray
        Linearization points (m), finite, shape ``(N, 2)``.
    track : Track
        The path's segments (``Plan.track``, or :func:`~drmpc.planning._paths.as_track`).
    centers : numpy.ndarray
        Obstacle centres (m), shape ``(K >= 1, 2)``.
    rho : numpy.ndarray
        Inflated radii (m), shape ``(K,)``, each ``> 0``.
    reach : float
        As in :func:`side_halfspaces` (m), ``>= 0``.
    anchors : numpy.ndarray or None
        As in :func:`side_halfspaces`.

    Returns
    -------
    normals, offsets : numpy.ndarray
        Shapes ``(N, K, 2)`` and ``(N, K)``.
    """
    # The arrays are tiny (N <= a few tens, K a few): the cost is the number of numpy calls,
    # so the obstacles near are told apart on Python floats, the plain tangents are computed
    # only if some obstacle is far, and a run of near obstacles is a slice, not an index.
    d = centers - q[:, None, :]                              # (N, K, 2): q -> centre
    dist = np.hypot(d[..., 0], d[..., 1])
    low = dist.min(axis=0).tolist()                          # nearest approach per obstacle
    if min(low) < 1e-12:                                     # q on a centre: normal +x
        degenerate = dist < 1e-12
        dist[degenerate] = 1.0
        d[degenerate] = (1.0, 0.0)
    near = [k for k, (a, b) in enumerate(zip(low, rho.tolist(), strict=True)) if a - b < reach]
    if len(near) == len(low):
        r = track.feet(q) if anchors is None else anchors
        return _sided(q, r, centers, rho)
    normals = d / dist[..., None]
    offsets = (d[..., 0] * centers[:, 0] + d[..., 1] * centers[:, 1]) / dist - rho
    if near:
        sel = (slice(near[0], near[-1] + 1) if near[-1] - near[0] == len(near) - 1
               else np.array(near))
        r = track.feet(q) if anchors is None else anchors
        normals[:, sel], offsets[:, sel] = _sided(q, r, centers[sel], rho[sel])
    return normals, offsets


def _sided(q: np.ndarray, r: np.ndarray, centers: np.ndarray, rho: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray]:
    """Return the sided half-spaces of :func:`side_halfspaces` (inputs checked)."""
    n_stage = q.shape[0]
    # linearization points (rows :N) and anchors (rows N:) relative to each centre
    d = np.concatenate([q, r])[:, None, :] - centers         # (2N, K, 2)
    dist = np.hypot(d[..., 0], d[..., 1])
    angle = np.arctan2(d[..., 1], d[..., 0])
    # half-width of the admissible arc of tangent angles, arccos(rho / dist) outside the
    # disk; pi (no restriction) inside it
    ratio = rho / np.maximum(dist, 1e-300)
    theta_q, theta_r = angle[:n_stage], angle[n_stage:]
    if ratio.max() < 1.0 and dist.min() >= 1e-12:            # the usual case: all outside
        phi = np.arccos(ratio)
        target = theta_r
    else:
        outside = ratio < 1.0
        phi = np.arccos(np.where(outside, ratio, -1.0))
        # q on the centre: normal +x as in linearize_obstacles, i.e. tangent angle pi
        on_centre = dist[:n_stage] < 1e-12
        if on_centre.any():
            theta_q[on_centre] = np.pi
        target = np.where(outside[n_stage:], theta_r, theta_q)
    # numpy.clip(x, -phi, phi) is minimum(maximum(x, -phi), phi); called so, without its
    # Python wrapper
    phi_q, phi_r = phi[:n_stage], phi[n_stage:]
    low = np.negative(phi)
    # _wrap(x) = (x + pi) % (2 pi) - pi, written out
    step = target - theta_q
    step += np.pi
    step %= 2.0 * np.pi
    step -= np.pi
    theta1 = theta_q + np.minimum(np.maximum(step, low[:n_stage]), phi_q)
    step = theta1 - theta_r
    step += np.pi
    step %= 2.0 * np.pi
    step -= np.pi
    theta = theta_r + np.minimum(np.maximum(step, low[n_stage:]), phi_r)
    normals = np.empty((*theta.shape, 2))                    # minus (centre -> tangent point)
    np.cos(theta, out=normals[..., 0])
    np.sin(theta, out=normals[..., 1])
    np.negative(normals, out=normals)
    # (normals * centers).sum(axis=-1), the sum of the two products written out
    offsets = normals[..., 0] * centers[:, 0] + normals[..., 1] * centers[:, 1] - rho
    return normals, offsets
