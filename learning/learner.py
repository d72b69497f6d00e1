"""The online learner (P-Learning, Algorithm "Learn") over a sliding window of T0 samples."""

from __future__ import annotations

import dataclasses
import math
import numbers
from typing import Literal

import numpy as np

from learning.ambiguity import AmbiguitySet
from learning.change import ChangeDetection, ChowDetector, locate_change
from learning.errors import ConfigurationError, LearningError, NonFiniteError, ShapeError
from learning.estimators import DefaultEstimator, Estimate, PaperEstimator
from learning.predictors import PredictorSet
from learning.radius import data_driven_radius, eps_lemma
from learning.window import RollingWindow

__all__ = ["PLearner"]

_isfinite = math.isfinite


def _as_floats(v: object, size: int, name: str) -> list[float]:
    """Return a measurement as a list of ``size`` floats (hot path: no numpy temporaries)."""
    if type(v) is np.ndarray:
        if v.ndim != 1:
            raise ShapeError(f"{name} must have shape ({size},), got {v.shape}")
        out = v.tolist()
    else:
        try:
            out = [float(a) for a in v]  # type: ignore[union-attr]
        except (TypeError, ValueError):
            raise ShapeError(f"{name} must be a sequence of {size} numbers, got {v!r}") from None
    if len(out) != size:
        raise ShapeError(f"{name} must have length {size}, got {len(out)}")
    return out


def _finite_vector(v: object, size: int, name: str) -> np.ndarray:
    """Return ``v`` as a finite float array of shape (size,) (ShapeError / NonFiniteError)."""
    try:
        arr = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be {size} numbers, got {v!r}") from None
    if arr.shape != (size,):
        raise ShapeError(f"{name} must have shape ({size},), got {np.shape(v)}")
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} must be finite, got {arr}")
    return arr


def _real(value: object, name: str, low: float, high: float = math.inf, *,
          open_low: bool = True, open_high: bool = True) -> float:
    """Return ``value`` as a float in the given interval (ConfigurationError otherwise)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ConfigurationError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    ok_low = v > low if open_low else v >= low
    ok_high = v < high if open_high else v <= high
    if not (ok_low and ok_high and math.isfinite(v)):
        lb, hb = ("(" if open_low else "["), (")" if open_high else "]")
        raise ConfigurationError(f"{name} must be finite and lie in {lb}{low}, {high}{hb}, "
                                 f"got {value!r}")
    return v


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
    T0 : int, default 300
        Window length (samples).
    beta : float, default 0.05
        Confidence parameter of eps (Lemma "perfectenv").
    theta : float, default 0.01
        Slack of gamma = n c + theta (paper mode only).
    sigma : float, default 5e-4
        SubGaussian parameter (Assumption "subG") of the additive term ``w_t``, state units;
        for the paper this is ``h * 0.5 = 5e-4``.
    mode : {"default", "paper"}
        ``"paper"``: the literal recipe of Theorem "proj". ``"default"``: sum-to-one least
        squares on increments with a self-normalized gamma (docs/learning.md).
    delta : float, default 0.05
        Failure probability of the default mode's gamma bound.
    lam : float, default 1e-8
        Regularization of the default mode's gamma bound, fixed a priori, in squared state
        units (its effect on gamma is logarithmic).
    alpha0 : array_like, shape (p,), optional
        Weights used before (or along directions where) the data identify alpha. Default
        ``(1, 0, ..., 0)``: predictor 1 is the nominal model. Must sum to one in default mode.
    radius_rule : {"theorem", "data"}, default "theorem"
        ``"theorem"``: ``radius = eps + gamma H`` (eq. "tractable_epsilon"). ``"data"``: the
        data-driven radius of :func:`learning.radius.data_driven_radius` (Remark
        "select_eps"; no theorem guarantee, ``confidence`` is then the theorem's value for
        the theorem radius and is not a guarantee for this one). See docs/learning.md.
    change_detection : ChangeDetection or None, default None
        Opt-in (default mode only): every ``change_detection.interval`` updates, test whether
        the last ``recent`` transitions follow the same alpha as the rest of the window
        (:mod:`learning.change`); on detection the older part of the window is dropped and
        the event counted in :attr:`n_changes` and :attr:`last_change_t`. None (default):
        no test, behaviour unchanged.

    Attributes
    ----------
    n_rejected : int
        Transitions rejected as non-finite or overflowing.
    n_changes : int
        Changes detected so far (always 0 without ``change_detection``).
    last_change_t : int or None
        :attr:`t` right after the update on which the last change was detected.

    Notes
    -----
    Cost of :meth:`update`: O(p^2 n), independent of T0 (rolling compensated sums, see
    :class:`learning.window.RollingWindow`). ``alpha`` is solved lazily on access and cached
    until the next update. Non-finite measurements (or measurements so large that the
    predictors or the window's per-sample terms overflow) are rejected (``update`` returns
    False) and leave the learner unchanged; :meth:`ambiguity_set` raises
    :class:`~learning.errors.NonFiniteError` for a non-finite ``d`` or ``x``.
    """

    def __init__(self, predictors: PredictorSet, T0: int = 300, beta: float = 0.05,
                 theta: float = 0.01, sigma: float = 5e-4,
                 mode: Literal["default", "paper"] = "default", delta: float = 0.05,
                 lam: float = 1e-8, alpha0: np.ndarray | None = None,
                 radius_rule: Literal["theorem", "data"] = "theorem",
                 change_detection: ChangeDetection | None = None) -> None:
        if not isinstance(predictors, PredictorSet):
            raise ConfigurationError(
                f"predictors must be a PredictorSet (e.g. learning.unicycle_predictors()), got "
                f"{type(predictors).__name__}")
        if isinstance(T0, bool) or not isinstance(T0, numbers.Integral) or T0 < 1:
            raise ConfigurationError(f"T0 must be a positive integer, got {T0!r}")
        beta = _real(beta, "beta", 0.0, 1.0)
        delta = _real(delta, "delta", 0.0, 1.0)
        sigma = _real(sigma, "sigma", 0.0)
        theta = _real(theta, "theta", 0.0, open_low=False)
        lam = _real(lam, "lam", 0.0)
        if radius_rule not in ("theorem", "data"):
            raise ConfigurationError(
                f"radius_rule must be 'theorem' or 'data', got {radius_rule!r}")
        self.radius_rule = radius_rule
        self.predictors = predictors
        self.n, self.m, self.p = int(predictors.n), int(predictors.m), int(predictors.p)
        self.T0, self.beta, self.theta, self.sigma = int(T0), float(beta), float(theta), sigma
        self.delta, self.lam = float(delta), float(lam)
        if alpha0 is None:
            alpha0 = np.zeros(self.p)
            alpha0[0] = 1.0
        try:
            alpha0 = _finite_vector(alpha0, self.p, "alpha0")
        except NonFiniteError as exc:
            raise ConfigurationError(str(exc)) from None
        if mode == "paper":
            angle = tuple(getattr(predictors, "angle_components", ()))
            self._est: PaperEstimator | DefaultEstimator = PaperEstimator(
                self.n, self.p, sigma, self.theta, self.beta, angle, alpha0)
        elif mode == "default":
            if abs(alpha0.sum() - 1.0) > 1e-9:
                raise ConfigurationError("alpha0 must sum to one in default mode")
            self._est = DefaultEstimator(self.n, self.p, sigma, self.beta, self.delta,
                                         self.lam, alpha0)
        else:
            raise ConfigurationError(f"mode must be 'default' or 'paper', got {mode!r}")
        self.mode = mode
        self.alpha0 = alpha0
        pn = self.p * self.n
        self._off_xn = pn
        self._off_extra = pn + self.n
        self._window = RollingWindow(self.T0, pn + self.n + self._est.extra_width,
                                     self._est.n_sums)
        self._t = 0               # calls to update (predictor time of the next transition)
        self._x_t: list[float] | None = None
        self._estimate: Estimate | None = None
        self.n_rejected = 0
        self.change_detection = change_detection
        self._cd: ChowDetector | None = None
        self.n_changes = 0
        self.last_change_t: int | None = None
        if change_detection is not None:
            if not isinstance(change_detection, ChangeDetection):
                raise ConfigurationError(
                    f"change_detection must be None or a learning.ChangeDetection, got "
                    f"{type(change_detection).__name__}")
            if mode != "default":
                raise ConfigurationError(
                    "change_detection is implemented for mode='default' only (its test uses "
                    "the default estimator's least-squares statistics)")
            if change_detection.recent >= self.T0:
                raise ConfigurationError(
                    f"change_detection.recent must be < T0 = {self.T0}, got "
                    f"{change_detection.recent}")
            if self.p < 2:
                raise ConfigurationError("change_detection needs p >= 2 predictors")
            self._cd = ChowDetector(change_detection, self.p - 1, self._est.n_sums, sigma)

    # ------------------------------------------------------------------ hot path
    def update(self, x: np.ndarray, d: np.ndarray, x_next: np.ndarray,
               t: float | None = None) -> bool:
        """Add one measured transition ``(x_hat_k, d_k, x_hat_{k+1})`` to the window.

        Parameters
        ----------
        x : array_like, shape (n,)
            Measured state at step k.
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
        """
        xs = _as_floats(x, self.n, "x")
        ds = _as_floats(d, self.m, "d")
        xn = _as_floats(x_next, self.n, "x_next")
        k = self._t if t is None else t
        self._t += 1
        for v in xs + ds + xn:
            if not _isfinite(v):
                self.n_rejected += 1
                return False
        F = self.predictors.flat(k, xs, ds)
        for v in F:
            if not _isfinite(v):
                self.n_rejected += 1
                return False
        terms, extra = self._est.terms(F, xn)
        for v in terms:  # an overflow here would poison the rolling sums (inf - inf)
            if not _isfinite(v):
                self.n_rejected += 1
                return False
        row = F + xn
        if extra is not None:
            row.append(extra)
        self._window.push(row, terms)
        self._x_t = xn
        self._estimate = None
        if self._cd is not None and self._cd.push(terms):
            self._check_change()
        return True

    def _check_change(self) -> None:
        """Run the change test; on detection keep only the new regime's transitions."""
        cd = self._cd
        win = self._window
        if not cd.test(win.sums(), len(win)):
            return
        T = len(win)
        cfg = cd.config
        if cfg.locate:
            terms = win.terms()
            s = locate_change(np.array(terms), self.p - 1, cd.interval)
            keep = T - s
        else:
            keep = cd.r
        win.keep_last(keep)
        cd.reset(win.terms())
        self.n_changes += 1
        self.last_change_t = self._t

    # ------------------------------------------------------------------ estimates
    @property
    def t(self) -> int:
        """Number of calls to :meth:`update` so far (the current time index)."""
        return self._t

    @property
    def T(self) -> int:
        """Samples in the window, ``min(accepted transitions, T0)``."""
        return len(self._window)

    def estimate(self) -> Estimate:
        """Return the current estimate (cached until the next update)."""
        if self._estimate is None:
            T = len(self._window)
            extra = np.empty(0)
            if self._est.extra_width and T:
                extra = self._window.column(self._off_extra)
            self._estimate = self._est.solve(self._window.sums(), T, extra)
        return self._estimate

    @property
    def alpha(self) -> np.ndarray:
        """Current weights alpha, shape (p,) (a copy)."""
        return self.estimate().alpha.copy()

    @property
    def gamma(self) -> float:
        """Current bound on ``||alpha - alpha*||_inf``."""
        return self.estimate().gamma

    def normal_equations(self) -> tuple[np.ndarray, np.ndarray]:
        """Statistics from the rolling sums: (A, b) in paper mode, (M, v) in default mode."""
        T = len(self._window)
        return self._est.matrices(self._window.sums(), max(T, 1))

    def window(self) -> tuple[np.ndarray, np.ndarray]:
        """Window data, oldest first.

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

    def ambiguity_set(self, d: np.ndarray, x: np.ndarray | None = None,
                      t: float | None = None) -> AmbiguitySet:
        """Ambiguity set of the next state for a candidate input d.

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
        """
        d = _finite_vector(d, self.m, "d")
        if x is None:
            if self._x_t is None:
                raise LearningError("no state measured yet: pass x to ambiguity_set")
            x = np.array(self._x_t)
        x = _finite_vector(x, self.n, "x")
        t_now = self._t if t is None else t
        est = self.estimate()
        alpha = est.alpha
        F_t = self.predictors(t_now, x, d)
        center = alpha @ F_t
        F_win, Xn = self.window()
        T = F_win.shape[0]
        if T == 0:
            return AmbiguitySet(center[None, :], center, math.inf, math.inf, est.gamma,
                                0.0, alpha, 0.0, 0, int(t_now), self.mode, False)
        atoms = center[None, :] + (Xn - np.einsum("kin,i->kn", F_win, alpha))
        eps = eps_lemma(T, self.beta, self.sigma, self.n)
        H = self._est.H(F_win, F_t)
        model = 0.0 if H == 0.0 else est.gamma * H
        amb = AmbiguitySet(atoms, center, eps + model, eps, est.gamma, H, alpha,
                           self._est.confidence(est, T), T, int(t_now), self.mode,
                           est.identifiable)
        if self.radius_rule == "data":
            amb = dataclasses.replace(
                amb, radius=data_driven_radius(amb, self.beta, self.sigma), radius_rule="data")
        return amb

    def reset(self) -> None:
        """Forget every sample (e.g. after a known change of environment)."""
        self._window.clear()
        self._x_t = None
        self._estimate = None
        if self._cd is not None:
            self._cd.reset()
