"""The settings of a :class:`learning.PLearner`, one frozen value (as ``drmpc.MPCConfig``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

from learning.change import ChangeDetection
from learning.errors import ConfigurationError
from robots.validation import integer, probability, real

__all__ = ["LearnerConfig"]


@dataclass(frozen=True)
class LearnerConfig:
    """Settings of the learner, validated when built (the schema's ``[learner]`` table).

    Attributes
    ----------
    T0 : int
        Window length (samples). At most what fits in :data:`learning.window.MAX_WINDOW_BYTES`
        (1 GiB) of window memory for the predictor set (checked by :class:`~learning.PLearner`,
        which knows it: about 2 million transitions for the unicycle).
    beta : float
        Confidence parameter of eps (Lemma "perfectenv"), in (0, 1).
    theta : float
        Slack of gamma = n c + theta (paper mode only), >= 0.
    sigma : float
        SubGaussian parameter (Assumption "subG") of the additive term ``w_t``, state units,
        > 0; for the paper this is ``h * 0.5 = 5e-4``.
    mode : {"default", "paper"}
        ``"paper"``: the literal recipe of Theorem "proj". ``"default"``: sum-to-one least
        squares on increments with a self-normalized gamma (docs/learning.md).
    delta : float
        Failure probability of the default mode's gamma bound, in (0, 1).
    lam : float
        Regularization of the default mode's gamma bound, fixed a priori, in squared state
        units (its effect on gamma is logarithmic), > 0.
    alpha0 : array_like of shape (p,) or None
        Weights used before (or along directions where) the data identify alpha; ``None``:
        ``(1, 0, ..., 0)``, predictor 1 is the nominal model. Must sum to one in default mode
        (its shape and sum are checked by :class:`~learning.PLearner`, which knows ``p``; the
        learner's own ``config`` holds it as a tuple of floats).
    radius_rule : {"theorem", "data"}
        ``"theorem"``: ``radius = eps + gamma H`` (eq. "tractable_epsilon"). ``"data"``: the
        data-driven radius of :func:`learning.radius.data_driven_radius` (Remark
        "select_eps"; no theorem guarantee: ``claimed_confidence`` is then NaN).
    change_detection : ChangeDetection or None
        Opt-in (default mode only): every ``change_detection.interval`` updates, test whether
        the most recent transitions follow the same alpha as the rest of the window
        (:mod:`learning.change`); None: no test.

    Raises
    ------
    ConfigurationError
        For a setting out of its range or of the wrong type; the message names it.
    """

    T0: int = 300
    beta: float = 0.05
    theta: float = 0.01
    sigma: float = 5e-4
    mode: Literal["default", "paper"] = "default"
    delta: float = 0.05
    lam: float = 1e-8
    alpha0: Any = None
    radius_rule: Literal["theorem", "data"] = "theorem"
    change_detection: ChangeDetection | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "T0", integer(self.T0, "T0", low=1))
        set_(self, "beta", probability(self.beta, "beta"))
        set_(self, "delta", probability(self.delta, "delta"))
        set_(self, "sigma", real(self.sigma, "sigma", low=0.0, low_open=True))
        set_(self, "theta", real(self.theta, "theta", low=0.0))
        set_(self, "lam", real(self.lam, "lam", low=0.0, low_open=True))
        if not isinstance(self.radius_rule, str) or self.radius_rule not in ("theorem", "data"):
            raise ConfigurationError(
                f"radius_rule must be 'theorem' or 'data', got {self.radius_rule!r}")
        if not isinstance(self.mode, str) or self.mode not in ("default", "paper"):
            raise ConfigurationError(f"mode must be 'default' or 'paper', got {self.mode!r}")
        cd = self.change_detection
        if cd is not None:
            if not isinstance(cd, ChangeDetection):
                raise ConfigurationError(
                    f"change_detection must be None or a learning.ChangeDetection, got "
                    f"{type(cd).__name__}")
            if self.mode != "default":
                raise ConfigurationError(
                    "change_detection is implemented for mode='default' only (its test uses "
                    "the default estimator's least-squares statistics)")
            if cd.longest >= self.T0:
                raise ConfigurationError(
                    f"change_detection.recent must be < T0 = {self.T0}, got {cd.recent}")
