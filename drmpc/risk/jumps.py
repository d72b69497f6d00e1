"""A reserve for jumps of the road (``MPCConfig.jump_reserve``), sized from the changes seen.

Where zones change under a robot that rides a constraint, a yaw-slip change during the period
before the next instant leaves a heading error that one period at the rate limits cannot
undo (``docs/formulation.md`` 4.10, diagnosis): no noise-sized margin absorbs it. The learner
records the changes its detector finds (``learning.PLearner.change_history``: when, and the
jump ``Delta alpha`` of the weights); this module keeps room for the next one at stages
``j >= 2``, as risk:

* **How often.** ``lambda``, detections per MPC period over the last :data:`RATE_PERIODS`
  periods (:func:`jump_rate`); 0 where no change was seen lately, and the reserve vanishes.
* **How large.** A jump ``Delta alpha_i`` during the period before stage ``j`` becomes the
  stage-2 constraint moves its point, by the next re-planning, by ``y_ji = a_j^T A_{j-1}
  G_{j-2} Delta alpha_i`` (the period's model error carried one more period by the
  dynamics: the heading kick's drift; :func:`jump_kicks`). A jump comes at a uniformly
  distributed moment ``u`` of the period and acts for ``(1 - u)`` of it: the kick is taken
  as ``(1 - u) y`` (exact for the heading, conservative for the position, which grows as
  ``(1 - u)^2``). The next jump's sign is unknown (the learner does not know the map):
  ``+-Delta alpha_i`` with probability 1/2 each, so ``P(kick > J | jump) = f(J) / 2`` with
  ``f(J) = mean_i (1 - J / |y_i|)_+`` under the empirical law of the recorded jumps.
* **As risk.** The stage's level ``beta`` is split into the jump part ``beta_J = min(lambda /
  2, JUMP_SHARE beta)`` and the rest ``beta - beta_J``, at which the construction computes
  its own margin; the reserve is the smallest ``J >= 0`` with ``lambda f(J) / 2 <= beta_J``,
  i.e. ``P(jump in the period) P(kick beyond the reserve | jump) + the noise part <=
  beta`` (union bound). ``f`` is convex, piecewise linear and decreasing, ``f(J) = max_m
  (m - J H_m) / k`` over the ``m`` largest ``|y|`` (``H_m`` the sum of their inverses), so
  ``J = max(0, max_m (m - k t) / H_m)`` with ``t = 2 beta_J / lambda`` (:func:`jump_reserve`,
  closed form). Where ``lambda <= 2 JUMP_SHARE beta`` the jump part is ``lambda / 2 >=
  P(kick > 0)`` and ``J = 0``: the rare jump costs level, not room.

Stage 1 is untouched, bit for bit: its row keeps its level (``beta_J`` is 0 there) and its
reserve is 0; the correction of the re-planning is not counted (after a yaw-slip jump the
rate limit goes to compensating the new offset, 4.10). No guarantee at stages 2..N (none in
any mode); the per-step target is measured (``docs/formulation.md`` 4.11).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from drmpc.backend import Tightening
from drmpc.errors import ConfigurationError

if TYPE_CHECKING:
    from drmpc.model import Linearization
    from drmpc.risk.base import RiskContext, RiskRule

__all__ = ["JUMP_SHARE", "RATE_PERIODS", "JumpRecord", "jump_kicks", "jump_levels",
           "jump_rate", "jump_reserve", "jump_tightening", "read_change_history"]

JUMP_SHARE = 0.5
"""Largest share of a stage constraint's level given to the jumps (the rest keeps the
construction's own margin at ``(1 - JUMP_SHARE) beta`` at least)."""

RATE_PERIODS = 40
"""Periods over which the detections are counted for ``lambda`` (a run's first periods: the
periods so far)."""


@dataclass(frozen=True, eq=False)
class JumpRecord:
    """A learner's change history, validated (:func:`read_change_history`).

    Attributes
    ----------
    t : int
        The learner's time (updates, plant steps).
    times : numpy.ndarray
        Times of the recorded detections, ``(k,)``.
    jumps : numpy.ndarray
        ``Delta alpha`` of each, ``(k, p)``.
    """

    t: int
    times: np.ndarray
    jumps: np.ndarray


def read_change_history(history: object, p: int | None = None) -> JumpRecord | None:
    """Validate an ambiguity set's ``change_history`` (``learning.ChangeHistory`` or alike).

    Parameters
    ----------
    history : object or None
        With ``t`` (int >= 0), ``times`` (``(k,)``) and ``jumps`` (``(k, p)``, finite).
    p : int, optional
        The number of weights, checked when given.

    Returns
    -------
    JumpRecord or None
        ``None`` for ``None``.

    Raises
    ------
    ConfigurationError
        Naming the attribute that is missing or malformed.
    """
    if history is None:
        return None
    try:
        t, times, jumps = history.t, history.times, history.jumps   # type: ignore[attr-defined]
    except AttributeError as exc:
        raise ConfigurationError(f"ambiguity.change_history needs t, times and jumps: "
                                 f"{exc}") from None
    if isinstance(t, bool) or not isinstance(t, numbers.Integral) or t < 0:
        raise ConfigurationError(f"ambiguity.change_history.t must be an integer >= 0, got "
                                 f"{t!r}")
    times = np.asarray(times, dtype=float)
    jumps = np.asarray(jumps, dtype=float)
    if times.ndim != 1 or jumps.ndim != 2 or jumps.shape[0] != times.shape[0]:
        raise ConfigurationError(f"ambiguity.change_history: times must be (k,) and jumps "
                                 f"(k, p), got {times.shape} and {jumps.shape}")
    if p is not None and jumps.shape[0] and jumps.shape[1] != p:
        raise ConfigurationError(f"ambiguity.change_history.jumps must have p = {p} columns, "
                                 f"got {jumps.shape[1]}")
    if not (np.isfinite(times).all() and np.isfinite(jumps).all()):
        raise ConfigurationError("ambiguity.change_history holds a NaN or an infinity")
    return JumpRecord(t=int(t), times=times, jumps=jumps)


def jump_rate(record: JumpRecord, steps_per_period: int, periods: int = RATE_PERIODS) -> float:
    """Return the detections per MPC period over the last ``periods`` periods (at most 1).

    ``count(times > t - periods m) m / min(t, periods m)``; 0 at ``t = 0``.
    """
    m = int(steps_per_period)
    span = min(record.t, periods * m)
    if span <= 0:
        return 0.0
    count = int(np.count_nonzero(record.times > record.t - periods * m))
    return min(1.0, count * m / span)


def jump_kicks(lin: Linearization, normals: np.ndarray, jumps: np.ndarray,
               position_components: tuple[int, int]) -> np.ndarray:
    """Kick ``y_ji = a_j^T A_{j-1} G_{j-2} Delta alpha_i`` (m) of each jump at each stage.

    Parameters
    ----------
    lin : Linearization
        ``A`` ``(N, n, n)`` and ``G`` ``(N, n, p)`` along the plan.
    normals : numpy.ndarray
        ``(N, K, 2)``.
    jumps : numpy.ndarray
        ``(k, p)``.
    position_components : tuple of int

    Returns
    -------
    numpy.ndarray
        ``(N, K, k)``; row 0 (stage 1) zero.
    """
    N, K = normals.shape[:2]
    k = jumps.shape[0]
    out = np.zeros((N, K, k))
    if N < 2 or k == 0 or lin.G is None:
        return out
    i, c = position_components
    S = np.asarray(lin.A, dtype=float)[1:, [i, c], :] @ np.asarray(lin.G, dtype=float)[:-1]
    g = np.einsum("jka,jap->jkp", normals[1:], S)                    # (N-1, K, p)
    out[1:] = g @ jumps.T
    return out


def jump_levels(levels: np.ndarray, rate: float, share: float = JUMP_SHARE) -> np.ndarray:
    """Return the jump part ``beta_J = min(lambda / 2, share beta)`` of each level; row 0 zero."""
    out = np.minimum(0.5 * rate, share * np.asarray(levels, dtype=float))
    out[0] = 0.0
    return out


def jump_reserve(kicks: np.ndarray, beta_jump: np.ndarray, rate: float) -> np.ndarray:
    """Smallest ``J >= 0`` with ``rate mean_i (1 - J / |y_i|)_+ / 2 <= beta_J``, per constraint.

    Parameters
    ----------
    kicks : numpy.ndarray
        ``y`` (m), ``(..., k)``.
    beta_jump : numpy.ndarray
        ``beta_J``, ``(...)``.
    rate : float
        ``lambda``, jumps per period.

    Returns
    -------
    numpy.ndarray
        ``(...)`` (m); 0 where ``rate`` is 0, no jump is recorded, or ``beta_J >= rate / 2``.
    """
    k = kicks.shape[-1]
    shape = kicks.shape[:-1]
    if k == 0 or rate <= 0.0:
        return np.zeros(shape)
    target = np.minimum(1.0, 2.0 * np.asarray(beta_jump, dtype=float) / rate)   # f(J) <= t
    y = -np.sort(-np.abs(kicks), axis=-1)                                      # descending
    with np.errstate(divide="ignore"):
        H = np.cumsum(1.0 / y, axis=-1)                                         # inf past 0s
    m = np.arange(1, k + 1)
    with np.errstate(invalid="ignore"):
        cand = (m - k * target[..., None]) / H
    cand = np.where(np.isnan(cand), 0.0, cand)
    return np.maximum(0.0, cand.max(axis=-1))


def jump_tightening(rule: RiskRule, ctx: RiskContext) -> Tightening:
    """Return the construction's margins at the levels less the jump part, plus the reserve.

    Without a change history, a rate of 0 or no recorded jump: ``rule.tightening(ctx)``
    itself. Otherwise stages ``j >= 2`` are computed at ``beta - beta_J`` and get the reserve
    of :func:`jump_reserve` (part ``"jump"``); stage 1 keeps its level and gets no reserve.
    """
    record = read_change_history(ctx.inputs.change_history)
    if record is None or record.jumps.shape[0] == 0:
        return rule.tightening(ctx)
    rate = jump_rate(record, ctx.steps_per_period)
    N, K = ctx.normals.shape[:2]
    if rate <= 0.0 or N < 2 or K == 0:
        return rule.tightening(ctx)
    levels = np.array(np.broadcast_to(np.asarray(ctx.levels, dtype=float), (N, K)))
    beta_jump = jump_levels(levels, rate)
    tight = rule.tightening(replace(ctx, beta_levels=levels - beta_jump))
    kicks = jump_kicks(ctx.lin, ctx.normals, record.jumps, ctx.position_components)
    reserve = jump_reserve(kicks, beta_jump, rate)
    reserve[0] = 0.0
    parts = dict(tight.parts)
    parts["jump"] = reserve
    return replace(tight, tau=tight.tau + reserve, parts=parts)
