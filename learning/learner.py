"""The online learner (P-Learning, Algorithm "Learn") over a sliding window of T0 samples."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Sequence
from typing import Any

import numpy as np

from learning.ambiguity import AmbiguitySet
from learning.change import ChowDetector, locate_change
from learning.change_history import ChangeHistory, ChangeRecorder
from learning.config import LearnerConfig
from learning.errors import ConfigurationError, LearningError, NonFiniteError, ShapeError
from learning.estimators import DefaultEstimator, Estimate, PaperEstimator, Solution
from learning.parameter_confidence import ParameterConfidence
from learning.predictors import PredictorSet
from learning.radius import data_driven_radius, ellipsoid_2x2, eps_lemma
from learning.window import MAX_WINDOW_BYTES, RollingWindow
from robots.validation import probability, real_array

__all__ = ["PLearner"]

_isfinite = math.isfinite
_REAL_KINDS = frozenset("iuf")


def _as_floats(v: object, size: int, name: str) -> list[float]:
    """Return a measurement as a list of ``size`` floats (ShapeError if it is not one).

    Deliberate hot-path copy of :func:`robots.validation.real_array`: it accepts the same
    inputs (real numbers only: no complex, string, bool or object entries) without numpy
    temporaries, since :meth:`PLearner.update` runs at every plant step.
    """
    if type(v) is np.ndarray:
        if v.ndim != 1 or v.dtype.kind not in _REAL_KINDS:
            raise ShapeError(f"{name} must be {size} real numbers, shape ({size},), got an "
                             f"array of shape {v.shape} and dtype {v.dtype}")
        out = v.tolist()
    else:
        if type(v) is not list and type(v) is not tuple and (
                not isinstance(v, Sequence) or isinstance(v, (str, bytes, bytearray))):
            raise ShapeError(f"{name} must be a sequence of {size} real numbers, got {v!r}")
        out = list(v)
        for i, a in enumerate(out):
            if type(a) is float:
                continue
            if isinstance(a, bool) or not isinstance(a, numbers.Real):
                raise ShapeError(f"{name} must be a sequence of {size} real numbers; entry {i} "
                                 f"is {a!r}")
            out[i] = float(a)
    if len(out) != size:
        raise ShapeError(f"{name} must have length {size}, got {len(out)}")
    return out


def _all_finite(values: Sequence[float]) -> bool:
    """Whether every entry is finite (the slow path of the checks in ``PLearner.update``)."""
    return all(_isfinite(v) for v in values)


def _time(t: object) -> float:
    """Check a time index given by the caller: a finite real number (ShapeError otherwise)."""
    if type(t) is int or type(t) is float:
        if _isfinite(t):
            return t
    elif not isinstance(t, bool) and isinstance(t, numbers.Real) and _isfinite(float(t)):
        return float(t)
    raise ShapeError(f"t must be a finite real number (time index, plant steps), got {t!r}")


def _state_vector(v: object, size: int, name: str) -> np.ndarray:
    """Check a real vector of shape (size,) from the caller.

    ShapeError if it is malformed, NonFiniteError if it holds a NaN or an infinity.
    """
    arr = real_array(v, (size,), name)
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} must be finite, got {arr}")
    return arr


class PLearner:
    """Online learner of the weights alpha and of the next-state ambiguity set.

    The environment model is ``x_{t+1} = f(t, x_t, d_t) + w_t`` with ``f = sum_i alpha*_i
    f^(i)`` and ``w_t`` the whole additive term of the transition (for the paper's unicycle
    that is ``h * w``). The learner keeps the last ``T0`` measured transitions
    ``(x_hat_k, d_k, x_hat_{k+1})``.

    Parameters
    ----------
    predictors : PredictorSet
        The p predictors f^(i) (e.g. :func:`learning.unicycle_predictors`).
    config : LearnerConfig, optional
        The settings (:class:`learning.LearnerConfig`: ``T0``, ``beta``, ``theta``,
        ``sigma``, ``mode``, ``delta``, ``lam``, ``alpha0``, ``radius_rule``,
        ``change_detection``, with their meaning and defaults); default
        ``LearnerConfig(**settings)``.
    **settings
        The fields of a :class:`~learning.LearnerConfig`, as keywords, when ``config`` is not
        given (``PLearner(pred, T0=200)`` is ``PLearner(pred, LearnerConfig(T0=200))``).
        The settings are also attributes of the learner (``learner.T0``, ...).

    Attributes
    ----------
    n_rejected : int
        Transitions rejected as non-finite or overflowing.
    n_changes : int
        Changes detected so far (always 0 without ``change_detection``).
    last_change_t : int or None
        :attr:`t` right after the update on which the last change was detected.

    Raises
    ------
    ConfigurationError
        For an argument out of its range or of the wrong type; the message names it.
    ShapeError
        For an ``alpha0`` that is not p real numbers.

    Notes
    -----
    Cost of :meth:`update`: O(p^2 n), independent of T0 (rolling compensated sums, see
    :class:`learning.window.RollingWindow`). :attr:`alpha` costs one solve of the normal
    equations (closed form for p <= 3), cached until the next update; gamma, eps and H are
    computed only when :meth:`estimate`, :attr:`gamma` or :meth:`ambiguity_set` asks. Non-finite
    measurements (or measurements so large that the predictors or the window's per-sample
    terms overflow) are rejected (``update`` returns False) and leave the learner unchanged;
    :meth:`ambiguity_set` raises :class:`~learning.errors.NonFiniteError` for a non-finite
    ``d`` or ``x``.
    """

    def __init__(self, predictors: PredictorSet, config: LearnerConfig | None = None,
                 **settings: Any) -> None:
        if not isinstance(predictors, PredictorSet):
            raise ConfigurationError(
                f"predictors must be a PredictorSet (e.g. learning.unicycle_predictors()), got "
                f"{type(predictors).__name__}")
        if config is None:
            config = LearnerConfig(**settings)
        elif settings:
            raise ConfigurationError(f"give the settings in config or as keywords, not both "
                                     f"(got config and {', '.join(settings)})")
        elif not isinstance(config, LearnerConfig):
            raise ConfigurationError(f"config must be a learning.LearnerConfig, got "
                                     f"{type(config).__name__}")
        T0, beta, delta, sigma = config.T0, config.beta, config.delta, config.sigma
        theta, lam, mode, radius_rule = config.theta, config.lam, config.mode, config.radius_rule
        alpha0, change_detection = config.alpha0, config.change_detection
        self.radius_rule = radius_rule
        self.predictors = predictors
        self.n, self.m, self.p = int(predictors.n), int(predictors.m), int(predictors.p)
        self.T0, self.beta, self.theta, self.sigma = T0, beta, theta, sigma
        self.delta, self.lam = delta, lam
        if alpha0 is None:
            alpha0 = np.zeros(self.p)
            alpha0[0] = 1.0
        alpha0 = real_array(alpha0, (self.p,), "alpha0")
        if not np.all(np.isfinite(alpha0)):
            raise ConfigurationError(f"alpha0 must be finite, got {alpha0}")
        if mode == "paper":
            angle = tuple(getattr(predictors, "angle_components", ()))
            self._est: PaperEstimator | DefaultEstimator = PaperEstimator(
                self.n, self.p, sigma, self.theta, self.beta, angle, alpha0)
        else:
            if abs(alpha0.sum() - 1.0) > 1e-9:
                raise ConfigurationError(f"alpha0 must sum to one in default mode, got "
                                         f"{alpha0} (sum {alpha0.sum()!r})")
            self._est = DefaultEstimator(self.n, self.p, sigma, self.beta, self.delta,
                                         self.lam, alpha0)
        self.mode = mode
        self.alpha0 = alpha0
        self.config = dataclasses.replace(config, alpha0=tuple(float(v) for v in alpha0))
        """The learner's settings (:class:`learning.LearnerConfig`, ``alpha0`` filled in)."""
        pn = self.p * self.n
        self._off_xn = pn
        self._off_extra = pn + self.n
        width = pn + self.n + self._est.extra_width
        if self.T0 > self._max_T0(width):
            per = RollingWindow.bytes_per_sample(width, self._est.n_sums)
            raise ConfigurationError(
                f"T0 = {self.T0} would need about {self.T0 * per / 2**30:.3g} GiB for the "
                f"window ({per} bytes per transition); the limit is "
                f"{MAX_WINDOW_BYTES / 2**30:g} GiB (learning.window.MAX_WINDOW_BYTES): choose "
                f"T0 <= {self._max_T0(width)}")
        self._window = RollingWindow(self.T0, width, self._est.n_sums)
        # residual_k = x_next_k - sum_i alpha_i f^(i)_k = [F_k, x_next_k] @ C(alpha)
        self._eye_blocks = np.kron(np.ones((self.p + 1, 1)), np.eye(self.n))
        self._coef = np.ones(self.p + 1)
        self._t = 0               # calls to update (predictor time of the next transition)
        self._x_t: list[float] | None = None
        self._solution: Solution | None = None
        self._estimate: Estimate | None = None
        self.n_rejected = 0
        self.change_detection = change_detection
        self._cd: ChowDetector | None = None
        self.n_changes = 0
        self.last_change_t: int | None = None
        self._changes: ChangeRecorder | None = None
        if change_detection is not None:
            if self.p < 2:
                raise ConfigurationError("change_detection needs p >= 2 predictors")
            self._cd = ChowDetector(change_detection, self.p - 1, self._est.n_stat, sigma)
            self._changes = ChangeRecorder(self.p)

    def _max_T0(self, width: int) -> int:
        return MAX_WINDOW_BYTES // RollingWindow.bytes_per_sample(width, self._est.n_sums)

    @property
    def max_T0(self) -> int:
        """Largest window length this predictor set and mode accept (memory bound)."""
        return self._max_T0(self._window.width)

    # ------------------------------------------------------------------ hot path
    def update(self, x: np.ndarray, d: np.ndarray, x_next: np.ndarray,
               t: float | None = None) -> bool:
        """Add one measured transition ``(x_hat_k, d_k, x_hat_{k+1})`` to the window.

        Parameters
        ----------
        x : array_like, shape (n,)
            Measured state at step k (real numbers).
        d : array_like, shape (m,)
            Input applied at step k.
        x_next : array_like, shape (n,)
            Measured state at step k + 1.
        t : float, optional
            Time index k passed to the predictors; default: the number of previous calls.

        Returns
        -------
        bool
            False if the transition contained a non-finite value and was rejected (the
            learner is then unchanged apart from ``n_rejected`` and the time counter).

        Raises
        ------
        ShapeError
            If ``x``, ``d`` or ``x_next`` is not a vector of real numbers of its length
            (complex, string, bool and object entries included), or ``t`` is not a finite
            real number. The learner is then unchanged.
        """
        xs = _as_floats(x, self.n, "x")
        ds = _as_floats(d, self.m, "d")
        xn = _as_floats(x_next, self.n, "x_next")
        k = self._t if t is None else _time(t)
        self._t += 1
        # each finiteness check first tries the sum: a finite sum means finite entries (an
        # inf or a NaN entry makes it inf or NaN); only a non-finite sum (a bad entry, or an
        # overflow of the sum itself) is settled entry by entry
        if not _isfinite(sum(xs) + sum(ds) + sum(xn)) and not _all_finite(xs + ds + xn):
            self.n_rejected += 1
            return False
        try:
            F = self.predictors.flat(k, xs, ds)
        except OverflowError:     # e.g. math.exp of a huge state in a user's predictor
            self.n_rejected += 1
            return False
        if not _isfinite(sum(F)) and not _all_finite(F):
            self.n_rejected += 1
            return False
        terms, extra = self._est.terms(F, xn)
        # an overflow in the terms would poison the rolling sums (inf - inf)
        if not _isfinite(sum(terms)) and not _all_finite(terms):
            self.n_rejected += 1
            return False
        row = F + xn
        if extra is not None:
            row.append(extra)
        self._window.push(row, terms)
        self._x_t = xn
        self._solution = None
        self._estimate = None
        if self._cd is not None and self._cd.push(terms):
            self._check_change(self._cd)
        return True

    def update_many(self, X: np.ndarray, D: np.ndarray) -> int:
        """Add the K transitions ``(X[k], D[k], X[k+1])``, ``k < K``, in order.

        Equivalent to ``sum(update(X[k], D[k], X[k + 1]) for k in range(K))`` (the same
        state, bit for bit, tested), at about half the cost per transition where a batch
        path exists: the unicycle predictors in default mode, with or without change
        detection (the closed loop's case), when every transition is finite. Otherwise it is
        that loop.

        Parameters
        ----------
        X : array_like, shape (K + 1, n)
            Measured states at steps k = 0..K (real numbers).
        D : array_like, shape (K, m)
            Inputs applied at steps 0..K-1.

        Returns
        -------
        int
            Number of transitions accepted (the others were non-finite, see :meth:`update`).

        Raises
        ------
        ShapeError
            If ``X`` or ``D`` is not a real array of those shapes (the learner is then
            unchanged).
        """
        X = self._real_block(X, "X", self.n)
        D = self._real_block(D, "D", self.m)
        K = D.shape[0]
        if X.shape[0] != K + 1:
            raise ShapeError(f"X must have one row more than D: got {X.shape[0]} states for "
                             f"{K} inputs")
        flat_many = getattr(self.predictors, "flat_many", None)
        terms_many = getattr(self._est, "terms_many", None)
        if K and flat_many is not None and terms_many is not None and \
                np.isfinite(X).all() and np.isfinite(D).all():
            with np.errstate(over="ignore", invalid="ignore"):   # non-finite: the loop below
                F = flat_many(X[:-1], D)
                terms = terms_many(F, X[1:])
            if np.isfinite(F).all() and np.isfinite(terms).all():
                self._push_block(np.hstack((F, X[1:])), list(map(tuple, terms.tolist())),
                                 X[-1].tolist())
                return K
        return sum(self.update(X[k], D[k], X[k + 1]) for k in range(K))

    def _push_block(self, rows: np.ndarray, terms: list[tuple[float, ...]],
                    x_last: list[float]) -> None:
        """Push K accepted transitions as K :meth:`update` calls would.

        With change detection, the block is pushed in segments that end where a test falls
        due (the detector's counters do not read the window), and the test runs on the
        window and the time index of that moment, as in :meth:`update`.
        """
        cd, win = self._cd, self._window
        t0 = self._t
        start = 0
        if cd is not None:
            for k, term in enumerate(terms):
                if cd.push(term):
                    win.push_many(rows[start:k + 1], terms[start:k + 1])
                    start = k + 1
                    self._t = t0 + start
                    self._check_change(cd)
        if start < len(terms):
            win.push_many(rows[start:], terms[start:])
        self._t = t0 + len(terms)
        self._x_t = x_last
        self._solution = None
        self._estimate = None

    @staticmethod
    def _real_block(v: object, name: str, width: int) -> np.ndarray:
        """Return a 2-d block of real numbers as float64 (ShapeError as :func:`_as_floats`)."""
        arr = np.asarray(v) if not isinstance(v, np.ndarray) else v
        if arr.dtype.kind not in _REAL_KINDS or arr.ndim != 2 or arr.shape[1] != width:
            raise ShapeError(f"{name} must be real numbers of shape (K, {width}), got an "
                             f"array of shape {arr.shape} and dtype {arr.dtype}")
        return np.asarray(arr, dtype=float)

    def _check_change(self, cd: ChowDetector) -> None:
        """Run the change test of ``cd``, the learner's detector; on detection trim the window."""
        win = self._window
        if not cd.test(win.sums(), len(win)):
            return
        T = len(win)
        before = self._est.solve_alpha(win.sums(), T).alpha
        cfg = cd.config
        if cfg.locate:
            terms = np.array(win.terms())[:, : self._est.n_stat]
            s = locate_change(terms, self.p - 1, cfg.min_side)
            keep = T - s
        else:
            keep = cd.fired_length
        win.keep_last(keep)
        cd.reset(win.terms())
        self.n_changes += 1
        self.last_change_t = self._t
        if self._changes is not None:
            self._changes.record(self._t, before,
                                 self._est.solve_alpha(win.sums(), len(win)).alpha)

    # ------------------------------------------------------------------ estimates
    @property
    def t(self) -> int:
        """Number of calls to :meth:`update` so far (the current time index)."""
        return self._t

    @property
    def T(self) -> int:
        """Samples in the window, ``min(accepted transitions, T0)``."""
        return len(self._window)

    @property
    def change_history(self) -> ChangeHistory | None:
        """The detected changes: when, and the jump of the weights at each.

        A :class:`learning.change_history.ChangeHistory`; ``None`` without
        ``change_detection``.
        """
        return None if self._changes is None else self._changes.history(self._t)

    @property
    def n_change_tests(self) -> int:
        """Change tests run so far (0 without ``change_detection``)."""
        return 0 if self._cd is None else self._cd.n_tests

    @property
    def last_change_statistic(self) -> float:
        """Largest ``statistic / sigma^2`` of the last change test (dimensionless).

        Compared with :attr:`change_threshold`; NaN before the first test or without
        ``change_detection``.
        """
        return math.nan if self._cd is None else self._cd.last_statistic / self.sigma**2

    @property
    def change_threshold(self) -> float:
        """Threshold on ``statistic / sigma^2`` of each length of the change test.

        :func:`learning.change.chow_threshold` at ``level / len(lengths)``; NaN without
        ``change_detection``.
        """
        return math.nan if self._cd is None else self._cd.threshold / self.sigma**2

    def _solve(self) -> Solution:
        if self._solution is None:
            self._solution = self._est.solve_alpha(self._window.sums(), len(self._window))
        return self._solution

    def estimate(self) -> Estimate:
        """Return the current estimate with its bound gamma (cached until the next update)."""
        if self._estimate is None:
            sol = self._solve()
            T = len(self._window)
            est = self._est
            if isinstance(est, PaperEstimator):          # mode "paper"
                extra = self._window.column(self._off_extra) if T else np.empty(0)
                self._estimate = est.estimate(sol, T, extra)
            else:
                self._estimate = est.estimate(sol, T, np.empty(0), self._window.sums())
        return self._estimate

    @property
    def alpha(self) -> np.ndarray:
        """Current weights alpha, shape (p,) (a copy); one solve, no bound computed."""
        return self._solve().alpha.copy()

    @property
    def gamma(self) -> float:
        """Current bound on ``||alpha - alpha*||_inf``."""
        return self.estimate().gamma

    def normal_equations(self) -> tuple[np.ndarray, np.ndarray]:
        """Statistics from the rolling sums: (A, b) in paper mode, (M, v) in default mode."""
        T = len(self._window)
        return self._est.matrices(self._window.sums(), max(T, 1))

    def window(self) -> tuple[np.ndarray, np.ndarray]:
        """Window data, oldest first (copies).

        Returns
        -------
        F_window : numpy.ndarray, shape (T, p, n)
            ``f^(i)_k`` for each window sample.
        X_next : numpy.ndarray, shape (T, n)
            Measured next states.
        """
        rows = self._window.rows()
        T = rows.shape[0]
        F = rows[:, : self._off_xn].reshape(T, self.p, self.n)
        return F, rows[:, self._off_xn: self._off_extra]

    def parameter_confidence(self, delta: float | None = None) -> ParameterConfidence | None:
        """Ellipsoid that contains alpha* with probability at least ``1 - delta``.

        Default mode: the self-normalized confidence set of the sum-to-one least squares
        (:mod:`learning.parameter_confidence`; gamma is its largest half-width along the
        coordinate axes). Its premises are those of gamma: alpha* constant over the window,
        ``sigma`` a valid subGaussian parameter of the additive term, ``lam`` fixed a priori.

        Parameters
        ----------
        delta : float, optional
            Failure probability in (0, 1); default the learner's ``delta``.

        Returns
        -------
        ParameterConfidence or None
            None in paper mode: Theorem "proj"'s box ``||alpha - alpha*||_inf <= gamma`` is
            not a valid confidence set for the rank-deficient A of the paper's example
            (docs/learning.md), so none is offered.
        """
        delta = self.delta if delta is None else probability(delta, "delta")
        if not isinstance(self._est, DefaultEstimator):  # mode "paper"
            return None
        sol = self._solve()
        T = len(self._window)
        q = self.p - 1
        basis = np.vstack([-np.ones((1, q)), np.eye(q)])
        if q == 0:            # one predictor: alpha = alpha* = (1,), the set is a point
            return ParameterConfidence(alpha=sol.alpha, basis=basis, shape=np.zeros((0, 0)),
                                       radius=0.0, delta=delta, T=T, sigma=self.sigma)
        if T == 0 or not sol.identifiable:
            return ParameterConfidence(alpha=sol.alpha, basis=basis, shape=np.zeros((q, q)),
                                       radius=math.inf, delta=delta, T=T, identifiable=False,
                                       sigma=self.sigma)
        if q == 2:   # the unicycle: closed form in plain floats (the per-period hot path)
            M, _ = self._est.matrices(self._window.sums(), T)
            e = ellipsoid_2x2(float(M[0, 0]), float(M[0, 1]), float(M[1, 1]), self.sigma,
                              self.lam, delta)
            if e is not None:        # the inverse of the shape in closed form as well
                return ParameterConfidence(alpha=sol.alpha, basis=basis, shape=e[0],
                                           radius=e[2], delta=delta, T=T, sigma=self.sigma,
                                           shape_inverse=e[1])
        shape, radius = self._est.ellipsoid(self._window.sums(), T, delta)
        return ParameterConfidence(alpha=sol.alpha, basis=basis, shape=shape, radius=radius,
                                   delta=delta, T=T, sigma=self.sigma)

    def ambiguity_set(self, d: np.ndarray, x: np.ndarray | None = None,
                      t: float | None = None) -> AmbiguitySet:
        """Ambiguity set of the next state for a candidate input d.

        The residual atoms do not depend on ``d``; the centre does, and so does the radius
        through H. A controller that chooses d from this set cannot pass the input it has
        not chosen yet: the closed loop (``scenarios``) passes the previously applied input,
        and the set records it in :attr:`AmbiguitySet.d`. That lag is a choice: in default
        mode with the unicycle predictors H does not depend on d at all (the predictor
        differences depend on the heading only), so it costs nothing there; in paper mode H
        moves with d.

        Cost: O(T n p) for the residuals (one pass over the ring buffer, no copy of it);
        eps, gamma and H (default mode, from the window sums) are O(1) in T. Paper mode's H
        is the literal O(T p n) sum of Theorem "ambiguityP".

        Parameters
        ----------
        d : array_like, shape (m,)
            Candidate input at the current time.
        x : array_like, shape (n,), optional
            Current state x_hat_t; default: the last accepted ``x_next``.
        t : float, optional
            Current time index; default :attr:`t`.

        Returns
        -------
        AmbiguitySet

        Raises
        ------
        ShapeError
            If ``d`` or ``x`` is not a real vector of its length, or ``t`` not a finite number.
        NonFiniteError
            If ``d`` or ``x`` holds a NaN or an infinity, or the prediction for them overflows.
        LearningError
            If no state was measured yet and ``x`` is not given.
        """
        d = _state_vector(d, self.m, "d")
        if x is None:
            if self._x_t is None:
                raise LearningError("no state measured yet: pass x to ambiguity_set")
            x = np.array(self._x_t)
        else:
            x = _state_vector(x, self.n, "x")
        t_now = self._t if t is None else _time(t)
        sol = self._solve()
        alpha = sol.alpha
        with np.errstate(over="ignore", invalid="ignore"):
            try:
                F_t = np.array(self.predictors.flat(t_now, x.tolist(), d.tolist())
                               ).reshape(self.p, self.n)
            except OverflowError:
                F_t = np.full((self.p, self.n), math.inf)
            center = alpha @ F_t
        if not np.all(np.isfinite(F_t)):
            raise NonFiniteError(f"the predictions at x = {x}, d = {d} overflow")
        T = len(self._window)
        pc = self.parameter_confidence() if self.mode == "default" else None
        if T == 0:
            return AmbiguitySet(residuals=np.zeros((1, self.n)), center=center, d=d,
                                radius=math.inf, eps=math.inf, gamma=math.inf, H=0.0,
                                alpha=alpha, claimed_confidence=0.0, gamma_confidence=0.0,
                                T=0, t=int(t_now), mode=self.mode, identifiable=False,
                                radius_rule=self.radius_rule, sigma=self.sigma,
                                parameter_confidence=pc, change_history=self.change_history)
        est = self.estimate()
        coef = self._coef
        coef[: self.p] = alpha
        np.negative(coef[: self.p], out=coef[: self.p])
        residuals = self._window.matmul(self._eye_blocks * coef.repeat(self.n)[:, None])
        residuals.setflags(write=False)
        eps = eps_lemma(T, self.beta, self.sigma, self.n)
        ring_F = self._window.ring()[:, : self._off_xn].reshape(T, self.p, self.n)
        H = self._est.H(self._window.sums(), T, ring_F, F_t)
        model = 0.0 if H == 0.0 else est.gamma * H
        if math.isnan(model):
            model = math.inf
        claimed = self._est.claimed_confidence(est, T)
        amb = AmbiguitySet(residuals=residuals, center=center, d=d, radius=eps + model, eps=eps,
                           gamma=est.gamma, H=H, alpha=alpha, claimed_confidence=claimed,
                           gamma_confidence=self._est.gamma_confidence(T), T=T,
                           t=int(t_now), mode=self.mode, identifiable=est.identifiable,
                           radius_rule="theorem", sigma=self.sigma, parameter_confidence=pc,
                           change_history=self.change_history)
        if self.radius_rule == "data":
            amb = dataclasses.replace(
                amb, radius=data_driven_radius(amb, self.beta, self.sigma), radius_rule="data",
                claimed_confidence=math.nan)
        return amb

    def reset(self) -> None:
        """Forget every sample (e.g. after a known change of environment)."""
        self._window.clear()
        self._x_t = None
        self._solution = None
        self._estimate = None
        if self._cd is not None:
            self._cd.reset()
