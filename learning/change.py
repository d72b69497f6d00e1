"""Opt-in change detection for the default estimator: a Chow-type test on the rolling sums.

Null hypothesis: the whole window follows one alpha* (Assumption "predictor"). The window's
T transitions are split into the ``old`` part (the first T - r) and the ``recent`` part (the
last r). With the default estimator's statistics (``M = sum_k G_k^T G_k``,
``v = sum_k G_k^T z_k``, see :mod:`learning.estimators`) and ``Q(M, v) = v^T M^{-1} v``, the
reduction of the residual sum of squares obtained by fitting the two parts separately is

    RSS_whole - RSS_old - RSS_recent = Q(M_old, v_old) + Q(M_recent, v_recent) - Q(M, v)

(the ``sum z^T z`` terms cancel, so the rolling sums suffice). Under the null this equals
``||P w||^2`` for the rank-q orthogonal projection ``P = P_old + P_recent - P_whole`` of the
stacked noise ``w`` (q = p - 1 tail weights). For sigma-subGaussian noise with independent
components (Assumption "subG") and regressors independent of the noise, the quadratic-form
tail bound of Hsu, Kakade and Zhang (2012, Theorem 1; ``Sigma = P``: trace q, Frobenius^2 q,
norm 1) gives

    P( ||P w||^2 > sigma^2 (q + 2 sqrt(q L) + 2 L) ) <= exp(-L),   L = ln(1 / level),

so the test "statistic / sigma^2 > q + 2 sqrt(q L) + 2 L" has false-alarm probability at most
``level`` per test (``bound="hkz"``). The same premise gives a smaller threshold
(``bound="chernoff"``): the moment generating function of ``||P w||^2 / sigma^2`` is at most
that of a chi-square with q degrees of freedom (Gaussian decoupling, the first step of Hsu,
Kakade and Zhang's proof), and the Chernoff bound of that function is

    P( ||P w||^2 > sigma^2 y ) <= (y / q)^{q/2} exp(-(y - q) / 2),   y > q,

solved for y with the Lambert W function (:func:`chow_threshold`): 20.5 instead of 23.2 for
q = 2, level = 1e-3. (For Gaussian noise the statistic / sigma^2 is chi-square, quantile 13.8;
that quantile is not valid for every subGaussian law.) With several lengths of the recent part
(``recent`` and ``longer``) each is tested at ``level / (number of lengths)``, so that one test
(all lengths) has false-alarm probability at most ``level`` (union bound).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from learning.errors import ConfigurationError
from learning.lazy_scipy import scipy_module
from robots.validation import integer, probability

__all__ = ["ChangeDetection", "ChowDetector", "chow_statistic", "chow_threshold",
           "locate_change"]


@dataclass(frozen=True)
class ChangeDetection:
    """Settings of the opt-in change detection of :class:`learning.PLearner` (default mode).

    Attributes
    ----------
    recent : int
        Number r of most recent transitions tested against the rest of the window (>= 1;
        every length must be < T0, checked by the learner).
    level : float
        False-alarm probability of one test (all lengths together) under the null, in (0, 1).
    every : int or None
        Run the test every ``every`` updates; None means ``max(1, recent // 5)``.
    locate : bool
        On detection, ``True`` keeps the transitions after the least-squares change point
        (the split of the whole window that maximizes the same statistic,
        :func:`locate_change`, each side at least ``min(every, recent)`` samples, :attr:`min_side`);
        ``False`` keeps exactly
        the last r transitions, r the length whose statistic exceeded its threshold most.
    longer : tuple of int
        Further lengths of the recent part tested at each test (each > ``recent``); a longer
        recent part sees smaller jumps, later. The level is shared evenly by all lengths.
    bound : {"hkz", "chernoff", "gaussian"}
        Tail bound giving the threshold (:func:`chow_threshold`). ``"hkz"`` and
        ``"chernoff"`` are valid for sigma-subGaussian noise with independent components,
        ``"chernoff"`` is smaller; ``"gaussian"`` (the chi-square quantile) holds the level
        only for Gaussian noise (docs/learning.md gives the measured rates).
    """

    recent: int = 50
    level: float = 1e-3
    every: int | None = None
    locate: bool = True
    longer: tuple[int, ...] = ()
    bound: str = "hkz"

    def __post_init__(self) -> None:
        integer(self.recent, "ChangeDetection.recent", low=1)
        if self.every is not None:
            integer(self.every, "ChangeDetection.every", low=1)
        probability(self.level, "ChangeDetection.level")
        if not isinstance(self.locate, bool):
            raise ConfigurationError(f"ChangeDetection.locate must be a bool, got "
                                     f"{self.locate!r}")
        longer = self.longer
        if isinstance(longer, (str, bytes)) or not hasattr(longer, "__iter__"):
            raise ConfigurationError(f"ChangeDetection.longer must be a tuple of integers, got "
                                     f"{longer!r}")
        longer = tuple(longer)
        for v in longer:
            if (isinstance(v, bool) or not isinstance(v, numbers.Integral)
                    or v <= self.recent):
                raise ConfigurationError(f"ChangeDetection.longer must hold integers > recent "
                                         f"= {self.recent}, got {self.longer!r}")
        if len(set(longer)) != len(longer):
            raise ConfigurationError(f"ChangeDetection.longer has repeated lengths: "
                                     f"{self.longer!r}")
        object.__setattr__(self, "longer", tuple(sorted(int(v) for v in longer)))
        if not isinstance(self.bound, str) or self.bound not in ("hkz", "chernoff", "gaussian"):
            raise ConfigurationError(f"ChangeDetection.bound must be 'hkz', 'chernoff' or "
                                     f"'gaussian', got {self.bound!r}")

    @property
    def min_side(self) -> int:
        """Fewest samples the located change point leaves on each side, ``min(every, recent)``.

        A test sees a change once the recent part holds enough of the new regime: at most
        ``recent`` samples are needed for the shortest length to fire, and a cut that kept at
        least ``every`` samples would keep old-regime ones when the tests are sparse
        (``every`` = the MPC period, 50).
        """
        return min(self.interval, self.recent)

    @property
    def interval(self) -> int:
        """Updates between two tests."""
        return int(self.every) if self.every is not None else max(1, int(self.recent) // 5)

    @property
    def lengths(self) -> tuple[int, ...]:
        """Every length of the recent part tested, ascending."""
        return (int(self.recent),) + self.longer

    @property
    def longest(self) -> int:
        """The longest recent part tested (must be < T0)."""
        return self.lengths[-1]


def chow_threshold(q: int, level: float, bound: str = "hkz") -> float:
    """Threshold on ``statistic / sigma^2`` with false-alarm probability ``level``.

    ``"hkz"``: ``q + 2 sqrt(q L) + 2 L``, ``L = ln(1/level)`` (Hsu, Kakade, Zhang 2012,
    Theorem 1, for a rank-q projection). ``"chernoff"``: the y > q that solves
    ``(y/q)^{q/2} exp(-(y - q)/2) = level``, i.e. ``y = q u`` with ``u - 1 - ln u = 2 L / q``,
    ``u = -W_{-1}(-exp(-1 - 2 L / q))`` (Lambert W, lower branch). ``"gaussian"``: the
    chi-square(q) upper ``level`` quantile.

    Parameters
    ----------
    q : int
        Number of estimated parameters (the rank of the test's projection).
    level : float
        False-alarm probability per test.
    bound : {"hkz", "chernoff", "gaussian"}
        Which tail bound. ``"gaussian"`` is the chi-square quantile
        (``scipy.stats.chi2.isf``): exact for Gaussian noise and fixed regressors, NOT a
        guarantee for other subGaussian noise.

    Returns
    -------
    float
        Dimensionless threshold.
    """
    L = math.log(1.0 / level)
    if bound == "hkz":
        return q + 2.0 * math.sqrt(q * L) + 2.0 * L
    if bound == "chernoff":
        return q * _chernoff_root(2.0 * L / q)
    if bound == "gaussian":
        chdtri = scipy_module("special").chdtri   # the default bounds need no scipy
        return float(chdtri(q, level))  # = scipy.stats.chi2.isf(level, q) (its definition),
        # without importing scipy.stats (0.4 s of CPU in every process)
    raise ConfigurationError(f"bound must be 'hkz', 'chernoff' or 'gaussian', got {bound!r}")


def _chernoff_root(c: float) -> float:
    """Return the root ``u > 1`` of ``u - 1 - ln u = c`` (``c > 0``), ``-W_{-1}(-e^{-1-c})``.

    Newton's method from above (``f(u) = u - 1 - ln u - c`` is convex and increasing for
    ``u > 1``, so the iterates decrease monotonically to the root); within a few ulps of
    ``scipy.special.lambertw`` (tested), without importing scipy (0.3-0.5 s of CPU in every
    process that builds a learner).
    """
    u = 1.0 + c + math.log1p(c) + math.sqrt(2.0 * c)    # above the root
    for _ in range(100):
        step = (u - 1.0 - math.log(u) - c) / (1.0 - 1.0 / u)
        u -= step
        if abs(step) <= 4.0 * math.ulp(u):
            break
    return u


def _quad_inv(upper: list[float], v: list[float], q: int) -> float | None:
    """``v^T M^{-1} v`` for symmetric M given by its upper triangle (row-major), or None.

    Closed form for q <= 2, plain-float Cholesky otherwise (q is tiny); None when M is not
    numerically positive definite (a pivot <= 1e-12 times the largest diagonal entry).
    """
    if q == 1:
        return v[0] * v[0] / upper[0] if upper[0] > 0.0 else None
    if q == 2:
        a, b, c = upper
        scale = a if a > c else c
        if not (a > 1e-12 * scale and scale > 0.0):
            return None
        det = a * c - b * b
        if not det > 1e-12 * scale * a:      # second Cholesky pivot det / a
            return None
        x, y = v
        return (c * x * x - 2.0 * b * x * y + a * y * y) / det
    Mm = [[0.0] * q for _ in range(q)]
    idx = 0
    for i in range(q):
        for j in range(i, q):
            Mm[i][j] = Mm[j][i] = upper[idx]
            idx += 1
    scale = max(abs(Mm[i][i]) for i in range(q))
    if not scale > 0.0:
        return None
    Lc = [[0.0] * q for _ in range(q)]
    for i in range(q):
        for j in range(i + 1):
            s = Mm[i][j]
            for k in range(j):
                s -= Lc[i][k] * Lc[j][k]
            if i == j:
                if s <= 1e-12 * scale:
                    return None
                Lc[i][i] = math.sqrt(s)
            else:
                Lc[i][j] = s / Lc[j][j]
    out = 0.0
    w = [0.0] * q                   # forward substitution: Lc w = v, out = |w|^2
    for i in range(q):
        s = v[i]
        for k in range(i):
            s -= Lc[i][k] * w[k]
        w[i] = s / Lc[i][i]
        out += w[i] * w[i]
    return out


def chow_statistic(whole: list[float], recent: list[float], q: int) -> float | None:
    """RSS reduction of the split fit, ``Q(M_old, v_old) + Q(M_rec, v_rec) - Q(M, v)``.

    Parameters
    ----------
    whole, recent : list of float
        Sums of the default estimator's per-sample terms (upper triangle of M, then v) over
        the whole window and over its recent part; the old part is their difference.
    q : int
        Number of tail weights (p - 1).

    Returns
    -------
    float or None
        The statistic in squared state units (divide by sigma^2), None when one of the three
        M is not positive definite (the test is not run).
    """
    k = q * (q + 1) // 2
    old = [a - b for a, b in zip(whole, recent, strict=True)]
    parts = []
    for s in (old, recent, whole):
        val = _quad_inv(s[:k], s[k:], q)
        if val is None:
            return None
        parts.append(val)
    return parts[0] + parts[1] - parts[2]


def locate_change(terms: np.ndarray, q: int, min_size: int) -> int:
    """Split of the window that maximizes the RSS reduction (least-squares change point).

    Parameters
    ----------
    terms : numpy.ndarray, shape (T, n_sums)
        Per-sample terms in window order (oldest first).
    q : int
        Number of tail weights.
    min_size : int
        Smallest admissible size of each side.

    Returns
    -------
    int
        s such that the window's samples ``s, ..., T - 1`` form the new regime;
        ``T - min_size`` when no split with positive definite sides exists.
    """
    T = terms.shape[0]
    k = q * (q + 1) // 2
    C = np.cumsum(terms, axis=0)
    tot = C[-1]
    s = np.arange(min_size, T - min_size + 1)
    if s.size == 0:
        return max(T - min_size, 0)
    A = C[s - 1]
    B = tot[None, :] - A
    iu = np.triu_indices(q)

    def quad(S: np.ndarray) -> np.ndarray:
        M = np.zeros((S.shape[0], q, q))
        M[:, iu[0], iu[1]] = S[:, :k]
        M[:, iu[1], iu[0]] = S[:, :k]
        v = S[:, k:]
        out = np.full(S.shape[0], -np.inf)
        det_ok = np.linalg.eigvalsh(M)[:, 0] > 1e-12 * np.abs(M).max(axis=(1, 2))
        if det_ok.any():
            sol = np.linalg.solve(M[det_ok], v[det_ok][:, :, None])[:, :, 0]
            out[det_ok] = np.einsum("ka,ka->k", v[det_ok], sol)
        return out

    gain = quad(A) + quad(B)
    if not np.isfinite(gain).any():
        return max(T - min_size, 0)
    return int(s[int(np.argmax(gain))])


class ChowDetector:
    """Sums of the most recent per-sample terms (a ring of prefix sums) and the test on them.

    Parameters
    ----------
    config : ChangeDetection
    q : int
        Number of tail weights of the default estimator (p - 1).
    n_sums : int
        Number of per-sample statistics used (q (q + 1) / 2 + q): the first ``n_sums`` entries
        of the terms pushed.
    sigma : float
        SubGaussian parameter of the additive noise, state units.
    """

    def __init__(self, config: ChangeDetection, q: int, n_sums: int, sigma: float) -> None:
        self.config = config
        self.q = q
        self.n_sums = n_sums
        self.lengths = config.lengths
        self.r = self.lengths[-1]
        self.interval = config.interval
        per_length = float(config.level) / len(self.lengths)
        self.threshold = chow_threshold(q, per_length, config.bound) * sigma * sigma
        # the statistic is compared as stat / sigma / sigma / base, which stays finite (or
        # becomes +inf, i.e. fires) where sigma^2 underflows to 0 (tiny sigma in the schema)
        self._sigma = float(sigma)
        self._base = chow_threshold(q, per_length, config.bound)
        self.last_statistic = math.nan
        self.last_ratio = math.nan
        self.fired_length = self.lengths[0]
        self.n_tests = 0
        self.reset()

    def reset(self, terms: list[tuple[float, ...]] | None = None) -> None:
        """Forget everything, or restart from the given terms (oldest first).

        The detector keeps a ring of ``longest + 1`` prefix sums ``P_k = sum_{i<k} t_i``
        (relative to a base that is moved every ``longest`` pushes, so that they stay of the
        size of a ``longest``-sum): the sum of the last r terms is ``P_k - P_{k-r}``, so a
        push costs ``n_sums`` additions whatever the number of lengths.
        """
        R = self.r
        self._prefix: list[list[float]] = [[0.0] * self.n_sums for _ in range(R + 1)]
        self._pos = 0                                  # ring index of the current prefix
        self._count = 0
        self._since = 0
        self._pushes = 0
        kept = (terms or [])[-R:]
        cur = [0.0] * self.n_sums
        for t in kept:
            cur = [c + x for c, x in zip(cur, t[: self.n_sums], strict=True)]
            self._pos = (self._pos + 1) % (R + 1)
            self._prefix[self._pos] = cur
            self._count += 1

    def _sum_last(self, r: int) -> list[float]:
        """Sum of the last ``r`` terms (``r <= count``)."""
        cur = self._prefix[self._pos]
        old = self._prefix[(self._pos - r) % (self.r + 1)]
        return [c - o for c, o in zip(cur, old, strict=True)]

    def _rebase(self) -> None:
        """Subtract the oldest prefix still needed from every stored one (precision)."""
        R = self.r
        base = self._prefix[(self._pos - min(self._count, R)) % (R + 1)]
        self._prefix = [[v - b for v, b in zip(p, base, strict=True)] for p in self._prefix]
        self._pushes = 0

    def push(self, terms: tuple[float, ...]) -> bool:
        """Add one sample's terms; return whether a test is due now."""
        R = self.r
        cur = self._prefix[self._pos]
        pos = self._pos + 1 if self._pos < R else 0
        self._prefix[pos] = [c + x for c, x in zip(cur, terms, strict=False)]
        self._pos = pos
        if self._count < R:
            self._count += 1
        self._pushes += 1
        if self._pushes >= R:
            self._rebase()
        self._since += 1
        if self._since >= self.interval:
            self._since = 0
            return True
        return False

    def test(self, whole: list[float], T: int) -> bool:
        """Whether a recent part differs from the rest of the window.

        Each length r with ``r < T`` and r samples buffered is tested; the test counts (in
        :attr:`n_tests`) when at least one length could be tested.
        """
        whole = whole[: self.n_sums]
        ratio = -math.inf
        fired = None
        tested = False
        for r in self.lengths:
            if T <= r or self._count < r:
                continue
            stat = chow_statistic(whole, self._sum_last(r), self.q)
            if stat is None:
                continue
            tested = True
            rr = stat / self._sigma / self._sigma / self._base
            if rr > ratio:
                ratio, fired = rr, r
                self.last_statistic = stat
        if not tested:
            return False
        self.n_tests += 1
        self.last_ratio = ratio
        if ratio > 1.0:
            if fired is not None:                    # set with the ratio above 1
                self.fired_length = fired
            return True
        return False
