"""The guided half-spaces of a controller's every period, as compiled CasADi calls.

``guided_halfspaces`` (:mod:`drmpc.planning.homotopy`) on numpy costs some fifty array
operations per period on arrays of a few dozen numbers, so its cost is the operations' fixed
overhead (60-100 us a period in a closed loop whose period costs about 2 ms). Here the same
half-spaces are three CasADi ``Function`` s, built once per process for a horizon and an
obstacle count and evaluated through :meth:`casadi.Function.buffer` (no argument conversion;
about 0.2 us of call overhead): the plain tangents of every obstacle with its nearest
approach; the path's feet (its segments padded to 4, 8 or 16); the sided half-spaces of one
obstacle, called for each obstacle within ``reach``. A period costs copying the points in,
one to a few evaluations and copying the results out (5-20 us).

The formulas are those of :func:`~drmpc.planning.homotopy.side_halfspaces` written without
angles. With ``u`` the unit vector from the centre to the linearization point ``q``, ``v``
that to the anchor ``r`` (the point of the path nearest ``q``) and ``cos phi = rho /
||q - c||`` the half-width of ``q``'s admissible arc of tangent directions: the tangent
direction is ``v`` if the angle from ``u`` to ``v`` is at most ``phi`` (``u . v >=
cos phi``), else ``u`` turned by ``phi`` towards ``v`` (the sign of ``u x v``; a tie,
``v = -u``, turns clockwise as the angle form does); then the same clip of that direction
to ``r``'s arc around ``v``. Inside the disk an arc is the whole circle (``cos phi = -1``);
an anchor inside the disk gives the plain tangent at ``q``; ``q`` on a centre gives the
normal ``+x``. The two forms agree to rounding (``tests/drmpc/test_planning_kernel.py``:
1e-12 on random and degenerate cases).

A path of more segments than :data:`MAX_SEGMENTS` takes ``Track.feet`` for its feet,
and points of another number of stages, or a map of more than :data:`MAX_OBSTACLES`
obstacles, the numpy form: same contract, same values to rounding.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from drmpc.planning._paths import Track

__all__ = ["MAX_OBSTACLES", "MAX_SEGMENTS", "GuidedKernel"]

MAX_SEGMENTS = 16
"""Most path segments the compiled form takes (a visibility-graph path has a few per
obstacle it passes); the feet of a longer path are ``Track.feet``'s."""

MAX_OBSTACLES = 64
"""Most obstacles the compiled form takes. Its plain tangents are evaluated for every stage
and obstacle on CasADi's virtual machine, numpy's on vectors: measured for N = 20, 10
obstacles 31 us against 46, 50 obstacles 171 against 209, 200 obstacles 349 against 254 us a
call. A map of more obstacles takes the numpy form."""

_SIZES = (4, 8, 16)
"""Segment counts the kernels are built for (a path is padded to the next one)."""


def _segment_count(n_segments: int) -> int:
    """Return the kernel size a path of ``n_segments`` segments is padded to (0: too long)."""
    for size in _SIZES:
        if n_segments <= size:
            return size
    return 0


_TINY = 1e-12
"""A distance (m) below which a point is on a centre (its normal is ``+x``)."""


@lru_cache(maxsize=64)
def _plain_function(n_stage: int, n_obstacle: int) -> Any:
    """Build the plain tangents at ``q`` of ``K`` obstacles and their nearest approaches.

    Inputs (column-major: the transposes of numpy's C-order arrays): ``q`` (2, N), ``c``
    (2, K), ``rho`` (K, 1). Outputs: ``normals`` (2, N K) (column ``j K + k``: numpy's
    ``(N, K, 2)``), ``offsets`` (K, N) (numpy's ``(N, K)``) and ``gap`` (K, 1), the least
    ``||q_j - c_k|| - rho_k`` over the stages.
    """
    import casadi as ca

    q = ca.SX.sym("q", 2, n_stage)
    c = ca.SX.sym("c", 2, n_obstacle)
    rho = ca.SX.sym("rho", n_obstacle, 1)
    # (K, N): obstacle k, stage j (the transposes of numpy's (N, K))
    cx, cy = ca.repmat(c[0, :].T, 1, n_stage), ca.repmat(c[1, :].T, 1, n_stage)
    rk = ca.repmat(rho, 1, n_stage)
    ex, ey = cx - ca.repmat(q[0, :], n_obstacle, 1), cy - ca.repmat(q[1, :], n_obstacle, 1)
    dist = ca.sqrt(ex * ex + ey * ey)
    m = ca.fmax(dist, 1e-300)
    nx, ny = ca.if_else(dist < _TINY, 1.0, ex / m), ey / m
    offsets = nx * cx + ny * cy - rk
    gap = dist - rk
    gaps = ca.vertcat(*(ca.mmin(gap[k, :]) for k in range(n_obstacle)))
    normals = ca.vertcat(ca.reshape(nx, 1, n_stage * n_obstacle),
                         ca.reshape(ny, 1, n_stage * n_obstacle))
    return ca.Function("plain_tangents", [q, c, rho], [normals, offsets, gaps])


@lru_cache(maxsize=64)
def _feet_function(n_stage: int, n_segment: int) -> Any:
    """Build the point of a polyline nearest each ``q`` (``Track.feet``'s formulas).

    Inputs: ``q`` (2, N), ``seg`` (S, 5) (columns ``a_x, a_y, d_x, d_y, 1/|d|^2``, numpy's
    C-order ``(5, S)``). Output: ``r`` (2, N). The first nearest segment wins a tie.
    """
    import casadi as ca

    q = ca.SX.sym("q", 2, n_stage)
    seg = ca.SX.sym("seg", n_segment, 5)
    qx, qy = q[0, :], q[1, :]                                # (1, N)

    def foot(s: int) -> tuple[ca.SX, ca.SX, ca.SX]:
        """Squared distance to segment ``s`` and the foot on it, ``(1, N)`` each."""
        ax, ay, dx, dy, inv = (seg[s, i] for i in range(5))
        wx, wy = qx - ax, qy - ay
        t = ca.fmin(ca.fmax((wx * dx + wy * dy) * inv, 0.0), 1.0)
        tx, ty = t * dx, t * dy
        ox, oy = wx - tx, wy - ty
        return ox * ox + oy * oy, tx + ax, ty + ay

    best, fx, fy = foot(0)
    for s in range(1, n_segment):
        d2, sx, sy = foot(s)
        closer = d2 < best
        best = ca.if_else(closer, d2, best)
        fx = ca.if_else(closer, sx, fx)
        fy = ca.if_else(closer, sy, fy)
    return ca.Function("path_feet", [q, seg], [ca.vertcat(fx, fy)])


@lru_cache(maxsize=64)
def _sided_function(n_stage: int) -> Any:
    """Build the sided half-spaces of one obstacle at every stage (the module's formulas).

    Inputs: ``q`` (2, N), ``r`` (2, N) (the anchors), ``c`` (2, 1), ``rho`` (1, 1).
    Outputs: ``normals`` (2, N) (numpy's ``(N, 2)``) and ``offsets`` (N, 1).
    """
    import casadi as ca

    q = ca.SX.sym("q", 2, n_stage)
    r = ca.SX.sym("r", 2, n_stage)
    c = ca.SX.sym("c", 2, 1)
    rho = ca.SX.sym("rho", 1, 1)

    def unit(p: Any) -> tuple[Any, Any, Any, Any]:
        """Return unit vectors centre -> points (0 on the centre) and their arcs' cos."""
        ex, ey = p[0, :] - c[0], p[1, :] - c[1]
        dist = ca.sqrt(ex * ex + ey * ey)
        m = ca.fmax(dist, 1e-300)
        cos = ca.if_else(dist > rho, rho / m, -1.0)         # -1: inside, the whole circle
        return ex / m, ey / m, dist, cos

    def clip(ax: Any, ay: Any, cos: Any, tx: Any, ty: Any) -> tuple[Any, Any]:
        """Return the directions ``t`` clipped to the arcs ``cos`` around ``a``."""
        inside = ax * tx + ay * ty >= cos
        sin = ca.sqrt(ca.fmax(1.0 - cos * cos, 0.0))
        sin = ca.if_else(ax * ty - ay * tx > 0.0, sin, -sin)   # towards t; a tie: clockwise
        return (ca.if_else(inside, tx, ax * cos - ay * sin),
                ca.if_else(inside, ty, ay * cos + ax * sin))

    ux, uy, dq, cos_q = unit(q)
    ux = ca.if_else(dq < _TINY, -1.0, ux)                   # q on the centre: normal +x
    vx, vy, dr, cos_r = unit(r)
    r_in = dr <= rho                                         # then the plain tangent at q
    wx, wy = clip(ux, uy, cos_q, ca.if_else(r_in, ux, vx), ca.if_else(r_in, uy, vy))
    tx, ty = clip(vx, vy, cos_r, wx, wy)
    return ca.Function("sided_halfspaces", [q, r, c, rho],
                       [ca.vertcat(-tx, -ty), (-tx * c[0] - ty * c[1] - rho).T])


def padded_segments(track: Track, size: int) -> np.ndarray:
    """Return the track's segments padded to ``size``, C-order ``(5, size)``.

    Rows ``a_x, a_y, d_x, d_y, 1/|d|^2``; a padding segment starts at the path's last
    waypoint with ``d = 0`` and ``1/|d|^2 = 0`` (its foot is that waypoint, as far as the
    end of the last segment, which wins the tie). A one-point path is one padding segment.
    """
    out = np.zeros((5, size))
    n = track.dx.size
    out[0, :n], out[1, :n] = track.ax, track.ay
    out[2, :n], out[3, :n] = track.dx, track.dy
    out[4, :n] = track.inv_len2
    out[0, n:], out[1, n:] = track.path[-1]
    return out


class GuidedKernel:
    """The guided half-spaces of one controller: obstacles fixed, buffers bound once.

    Per call: the plain tangents of every obstacle and its nearest approach (one
    evaluation); if an obstacle comes within ``reach``, the path's feet (one evaluation, or
    ``Track.feet`` for a path of more than :data:`MAX_SEGMENTS` segments) and the sided
    half-spaces of each such obstacle (one evaluation each).

    Parameters
    ----------
    n_stage : int
        Stages ``N`` of the linearization points it takes (others go to the numpy form).
    centers : numpy.ndarray
        Obstacle centres (m), shape ``(K >= 1, 2)``.
    rho : numpy.ndarray
        Inflated radii (m), shape ``(K,)``, each ``> 0``.
    reach : float
        As in :func:`~drmpc.planning.side_halfspaces` (m), ``>= 0``.

    Notes
    -----
    The results of a call are fresh arrays. An instance is not safe to call from two
    threads at once (its buffers are shared); a copy made by ``pickle`` binds its own.
    """

    def __init__(self, n_stage: int, centers: np.ndarray, rho: np.ndarray,
                 reach: float) -> None:
        self.n_stage = int(n_stage)
        self.centers = np.ascontiguousarray(centers, dtype=float).reshape(-1, 2)
        self.rho = np.ascontiguousarray(rho, dtype=float).reshape(-1)
        self.reach = float(reach)
        self._track: tuple[Track | None, int] = (None, 0)
        self._bound: dict[str, Any] = self._bind()           # built here, not in a period

    def __getstate__(self) -> dict[str, Any]:
        state = dict(self.__dict__)
        state["_bound"], state["_track"] = {}, (None, 0)
        return state

    def _bind(self) -> dict[str, Any]:
        """Build (or take from the cache) the functions; bind their buffers to arrays."""
        n, k = self.n_stage, self.centers.shape[0]
        b: dict[str, Any] = {
            "q": np.zeros((n, 2)), "r": np.zeros((n, 2)),
            "normals": np.zeros((n, k, 2)), "offsets": np.zeros((n, k)), "gap": np.zeros(k),
            "sided_n": np.zeros((k, n, 2)), "sided_o": np.zeros((k, n)),
            "keep": [],   # every buffer and function: the buffers hold raw pointers
        }
        if k > MAX_OBSTACLES:                                # numpy is faster there
            b["ok"] = False
            return b
        plain = _plain_function(n, k)
        if not hasattr(plain, "buffer"):                     # CasADi without buffers
            b["ok"] = False
            return b
        b["plain"] = _trigger(b, plain, (b["q"], self.centers, self.rho),
                              (b["normals"], b["offsets"], b["gap"]))
        sided = _sided_function(n)
        b["sided"] = [_trigger(b, sided, (b["q"], b["r"], self.centers[i], self.rho[i:i + 1]),
                               (b["sided_n"][i], b["sided_o"][i])) for i in range(k)]
        b["feet"] = {}
        for size in _SIZES:
            seg = np.zeros((5, size))
            b["feet"][size] = (_trigger(b, _feet_function(n, size), (b["q"], seg), (b["r"],)),
                               seg)
        b["ok"] = True
        return b

    def _feet(self, b: dict[str, Any], q: np.ndarray, track: Track) -> None:
        """Write the path's feet of ``q`` into the anchors' buffer."""
        size = _segment_count(max(track.dx.size, 1))
        if not size:
            b["r"][...] = track.feet(q)
            return
        trigger, seg = b["feet"][size]
        if self._track != (track, size):
            seg[...] = padded_segments(track, size)
            self._track = (track, size)
        trigger()

    def __call__(self, q: np.ndarray, track: Track) -> tuple[np.ndarray, np.ndarray]:
        """Return the half-spaces, shapes ``(N, K, 2)`` and ``(N, K)``.

        Parameters
        ----------
        q : numpy.ndarray
            Linearization points (m), finite, shape ``(N, 2)``.
        track : Track
            The guide path's segments.
        """
        b = self._bound
        if not b:                                            # unpickled: bind anew
            b = self._bound = self._bind()
        if not b["ok"] or q.shape[0] != self.n_stage:
            from drmpc.planning.homotopy import guided_halfspaces

            return guided_halfspaces(q, track, self.centers, self.rho, self.reach)
        b["q"][...] = q
        b["plain"]()
        normals, offsets = b["normals"].copy(), b["offsets"].copy()
        reach = self.reach
        near = [i for i, gap in enumerate(b["gap"].tolist()) if gap < reach]
        if near:
            self._feet(b, q, track)
            sided, sided_n, sided_o = b["sided"], b["sided_n"], b["sided_o"]
            for i in near:
                sided[i]()
                normals[:, i] = sided_n[i]
                offsets[:, i] = sided_o[i]
        return normals, offsets


def _trigger(bound: dict[str, Any], function: Any, args: tuple[np.ndarray, ...],
             results: tuple[np.ndarray, ...]) -> Any:
    """Bind ``function``'s buffer to C-contiguous arrays; return its trigger."""
    buffer, trigger = function.buffer()
    args = tuple(np.ascontiguousarray(array) for array in args)
    for i, array in enumerate(args):
        buffer.set_arg(i, array.reshape(-1).data)
    for i, array in enumerate(results):
        if not array.flags.c_contiguous:
            raise ValueError("a result buffer must be C-contiguous")
        buffer.set_res(i, array.reshape(-1).data)
    bound["keep"].extend((buffer, function, *args, *results))
    return trigger
