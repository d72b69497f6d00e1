"""Calibration of the stage-1 chance constraints: violation rate when binding against beta.

Used by ``benchmarks/calibration.py`` (the table and figure of issue 7) and notebook 04.

**The event measured.** At each MPC instant ``j`` a controller imposes, on each constraint
``a . p <= b``, the stage-1 chance constraint ``P(a . p_{j+1} > b) <= beta`` by keeping its
planned stage-1 position inside the tightened bound, ``a . pbar_1 <= b - tau``. The instant
*binds* a constraint (:func:`scenarios.analysis.evaluation.binding_kept`) when the plan kept the
stage-1 margins (level ``"tightened"``) and its stage-1 position lies within 1 mm of the
tightened bound; only then is the chance constraint both imposed and active, so only then is
the violation frequency an estimate of the probability the controller claims to bound.
Instants whose stage-1 margin gave way (the state was already beyond what one period can
undo: level ``"physical"`` or ``"violated"``) are counted apart, with their own violation
rate; nothing is dropped.

**Classes of instants** (:func:`classify_instants`), by the plant steps since the last zone
change ``c`` before the instant's first step ``k``: ``"straddle"`` if a change happens within
the coming period (no learner can predict it without a map), ``"after"`` if ``0 <= k - c <
T0`` (the window holds transitions of both zones), ``"steady"`` otherwise (``k - c >= T0``,
or no change so far and ``k >= T0``); ``"warmup"`` for the first ``T0`` steps of a run without
a change (the learner's window is still filling from its prior).

**The oracle-needed margin** (:func:`oracle_margin`): the true ``(1 - beta)``-quantile of the
period error along the constraint normal, estimated by Monte Carlo of the plant itself (the
scenario's noise, the zone's road parameter, ``m`` steps with the input held) at the riding
state; the ratio of a controller's stage-1 margin to it says how conservative it is.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from scipy.stats import binomtest, norm

from robots import NUMPY, Unicycle
from scenarios.analysis.evaluation import binding_kept, gave_way, safety_metrics, violations
from scenarios.loop.build import build_noise
from scenarios.loop.closed_loop import run_scenario
from scenarios.schema.config import GaussianNoiseSpec, MixtureNoiseSpec, load_scenario

__all__ = ["CLASSES", "CalibrationRow", "calibration_rows", "classify_instants", "oracle_margin",
           "period_sum_tail", "run_one", "summarize", "wilson"]

CLASSES = ("steady", "after", "straddle", "warmup")
"""Classes of MPC instants (see the module docstring)."""


def classify_instants(zone: np.ndarray, m: int, J: int, T0: int) -> np.ndarray:
    """Class of each MPC instant from the zone index of every plant step.

    Parameters
    ----------
    zone : numpy.ndarray
        Zone index at each plant step (``ClosedLoopResult.zone``), shape ``(K + 1,)``.
    m : int
        Plant steps per MPC period.
    J : int
        Number of MPC instants.
    T0 : int
        The learner's window length.

    Returns
    -------
    numpy.ndarray
        Shape ``(J,)``, entries of :data:`CLASSES`.
    """
    changes = np.flatnonzero(zone[1:] != zone[:-1]) + 1   # first plant step in the new zone
    out = np.empty(J, dtype="<U8")
    for j in range(J):
        k0 = j * m
        if np.any((changes > k0) & (changes <= k0 + m)):
            out[j] = "straddle"
            continue
        past = changes[changes <= k0]
        if past.size:
            out[j] = "after" if k0 - past[-1] < T0 else "steady"
        else:
            out[j] = "warmup" if k0 < T0 else "steady"
    return out


def wilson(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion ``k / n`` (``(nan, nan)`` for n = 0)."""
    if n == 0:
        return (float("nan"), float("nan"))

    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=level, method="wilson")
    return (float(ci.low), float(ci.high))


def oracle_margin(scenario, betas: Sequence[float], normal: Sequence[float] = (0.0, 1.0),
                  samples: int = 200_000, seed: int = 12345) -> dict[float, float]:
    """Return the true ``(1 - beta)``-quantiles of the period error along ``normal`` (m).

    Monte Carlo of the plant (:class:`scenarios.sim.plant.UnicyclePlant`'s step, vectorized):
    from the riding state ``(0, 0.29, 0)`` with the wheel speeds that drive straight at the
    scenario's cruise speed in its default road parameter, ``m`` steps of the scenario's noise
    (``h w``), ``samples`` times; the error is the position minus the noise-free one.

    Parameters
    ----------
    scenario : Scenario
    betas : sequence of float
        Tail probabilities.
    normal : sequence of float
        Unit normal of the constraint (default: the edge ``y <= b``).
    samples : int
        Monte Carlo sample size (200,000: the 0.98-quantile to about 0.3 %, one standard
        error).
    seed : int

    Returns
    -------
    dict
        ``{beta: quantile}``.
    """
    t, rb = scenario.timing, scenario.robot
    robot = Unicycle(h=t.h, r=rb.r, R=rb.R)
    e = np.asarray(scenario.road.default_e, dtype=float)
    v = (scenario.controller.cruise_speed or 1.0) * 2.0 / rb.r
    # straight driving: u1 = r/2 (vl + vr + e1) = cruise, u2 = r/(2R) (vl - vr + e2) = 0
    d = np.array([(v - e[0] - e[1]) / 2.0, (v - e[0] + e[1]) / 2.0])
    rng = np.random.default_rng(seed)
    noise = build_noise(scenario.noise)
    x0 = np.array([0.0, 0.29, 0.0])
    X = np.tile(x0, (samples, 1)).T                         # (3, samples)
    xm = x0.copy()[:, None]
    D = np.tile(d, (samples, 1)).T
    E = np.tile(e, (samples, 1)).T
    for _ in range(t.steps_per_period):
        w = t.h * np.asarray(noise.sample(rng, samples), dtype=float).T
        X = np.asarray(robot.step(X, D, E, NUMPY)).reshape(samples, 3).T + w
        xm = np.asarray(robot.step(xm, d[:, None], e[:, None], NUMPY)).reshape(1, 3).T
    err = np.asarray(normal, dtype=float) @ (X[:2] - xm[:2])
    return {float(b): float(np.quantile(err, 1.0 - b)) for b in betas}


def period_sum_tail(spec, m: int, levels: Sequence[float], grid: int = 2 ** 18
                    ) -> tuple[float, list[float]]:
    """Exact tail ``P(S > z_{1-b} sd(S))`` of the sum ``S`` of ``m`` i.i.d. noise components.

    The check of the one step of the split construction that is not proven (the Gaussian
    quantile of the period noise): the density of ``S`` is the inverse Fourier transform of
    the ``m``-th power of one component's characteristic function (a Gaussian's
    ``exp(-s^2 t^2 / 2)``, a uniform's ``sin(a t)/(a t)``, mixtures by weight), on a grid of
    ``grid`` points over ``+-12 sd(S)`` (FFT), integrated to the tail.

    Parameters
    ----------
    spec : scenarios.schema.config noise spec
        ``GaussianNoiseSpec``, ``UniformNoiseSpec`` or ``MixtureNoiseSpec`` of ``w``.
    m : int
        Number of terms (plant steps per MPC period).
    levels : sequence of float
        Tail probabilities ``b``.
    grid : int
        FFT size.

    Returns
    -------
    sd : float
        Standard deviation of ``S`` (units of ``w``).
    tails : list of float
        ``P(S > z_{1-b} sd)`` for each ``b``.
    """
    def parts(sp):
        if isinstance(sp, MixtureNoiseSpec):
            return [(w * pw, kind, scale) for w, c in zip(sp.weights, sp.components,
                                                          strict=True)
                    for pw, kind, scale in parts(c)]
        if isinstance(sp, GaussianNoiseSpec):
            return [(1.0, "g", float(sp.sigma))]
        return [(1.0, "u", float(sp.half_width))]

    comps = parts(spec)
    var = sum(w * (s * s if k == "g" else s * s / 3.0) for w, k, s in comps)
    sd = math.sqrt(m * var)
    L = 12.0 * sd
    dx = 2.0 * L / grid
    x = (np.arange(grid) - grid // 2) * dx
    t = 2.0 * np.pi * np.fft.fftfreq(grid, d=dx)
    phi = np.zeros(grid, dtype=complex)
    for w, k, s in comps:
        phi += w * (np.exp(-0.5 * (s * t) ** 2) if k == "g" else np.sinc(s * t / np.pi))
    dens = np.real(np.fft.fftshift(np.fft.ifft(phi ** m))) / dx
    cdf = np.cumsum(dens) * dx
    return sd, [float(1.0 - np.interp(norm.isf(b) * sd, x, cdf)) for b in levels]


@dataclass(frozen=True)
class CalibrationRow:
    """The stage-1 record of one run, constraint 0 and every constraint pooled.

    Attributes
    ----------
    scenario, controller : str
    beta : float
    seed : int
    cls : numpy.ndarray
        Class of each instant, ``(J,)``.
    binding : numpy.ndarray
        :func:`scenarios.analysis.evaluation.binding_kept`, any constraint, ``(J,)``.
    violated : numpy.ndarray
        A stage-1 constraint violated at the next instant, ``(J,)``.
    violated_binding : numpy.ndarray
        A binding constraint violated, ``(J,)``.
    gave_way : numpy.ndarray
        The stage-1 margin gave way, ``(J,)``.
    margin : numpy.ndarray
        Stage-1 margin of the binding constraint (of the first one), NaN where none, m.
    margin_model, margin_noise : numpy.ndarray
        Its parts (NaN when not recorded).
    solved : numpy.ndarray
        Instants with a solve (not the warm-up), ``(J,)``.
    collision : bool
    """

    scenario: str
    controller: str
    beta: float
    seed: int
    cls: np.ndarray
    binding: np.ndarray
    violated: np.ndarray
    violated_binding: np.ndarray
    gave_way: np.ndarray
    margin: np.ndarray
    margin_model: np.ndarray
    margin_noise: np.ndarray
    solved: np.ndarray
    collision: bool


def run_one(scenario, controller: str, beta: float, seed: int) -> CalibrationRow:
    """Run one closed loop at risk level ``beta`` and extract its :class:`CalibrationRow`."""
    if isinstance(scenario, str):
        scenario = load_scenario(scenario)
    sc = scenario.model_copy(update={"controller": scenario.controller.model_copy(
        update={"beta": float(beta)})})
    r = run_scenario(sc, controller, seed)
    J = r.n_solves
    viol, _ = violations(r)
    kept = binding_kept(r)
    first = np.where(kept.any(axis=1), np.argmax(kept, axis=1), -1)
    idx = np.arange(J)

    def pick(arr: np.ndarray | None) -> np.ndarray:
        if arr is None or np.shape(arr) != kept.shape:
            return np.full(J, np.nan)
        out = np.asarray(arr, dtype=float)[idx, np.maximum(first, 0)]
        return np.where(first >= 0, out, np.nan)

    return CalibrationRow(
        scenario=sc.name, controller=controller, beta=float(beta), seed=int(seed),
        cls=classify_instants(r.zone, r.steps_per_period, J, sc.learner.T0),
        binding=kept.any(axis=1), violated=viol.any(axis=1),
        violated_binding=(viol & kept).any(axis=1), gave_way=gave_way(r),
        margin=pick(r.stage1_tightening), margin_model=pick(r.extra.get("tau_model")),
        margin_noise=pick(r.extra.get("tau_noise")),
        solved=np.asarray(r.status != "warmup"), collision=bool(safety_metrics(r)["collision"]))


def calibration_rows(jobs: Iterable[tuple], workers: int = 1) -> list[CalibrationRow]:
    """Run ``(scenario, controller, beta, seed)`` jobs, in ``workers`` processes if > 1."""
    jobs = list(jobs)
    if workers <= 1:
        return [run_one(*job) for job in jobs]

    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(run_one, *zip(*jobs, strict=True), chunksize=1))


def summarize(rows: Sequence[CalibrationRow], oracle: dict | None = None) -> list[dict]:
    """One line per (scenario, controller, beta, class) with the pooled counts and rates.

    Parameters
    ----------
    rows : sequence of CalibrationRow
    oracle : dict, optional
        ``{(scenario, beta): oracle-needed margin}`` (m) for the margin ratio.

    Returns
    -------
    list of dict
        Keys: ``scenario, controller, beta, cls, seeds, instants, binding, violations, rate,
        wilson_low, wilson_high, margin_median, ratio, model_median, noise_median, gave_way,
        gave_way_violations, all_rate, collisions``.
    """
    groups: dict[tuple, list[CalibrationRow]] = {}
    for row in rows:
        groups.setdefault((row.scenario, row.controller, row.beta), []).append(row)
    out = []
    for (scenario, controller, beta), rs in groups.items():
        for cls in CLASSES:
            sel = [r.solved & (r.cls == cls) for r in rs]
            n_inst = int(sum(s.sum() for s in sel))
            if n_inst == 0:
                continue
            b = [s & r.binding for s, r in zip(sel, rs, strict=True)]
            nb = int(sum(x.sum() for x in b))
            nv = int(sum((x & r.violated_binding).sum() for x, r in zip(b, rs, strict=True)))
            g = [s & r.gave_way for s, r in zip(sel, rs, strict=True)]
            margins = np.concatenate([r.margin[x] for x, r in zip(b, rs, strict=True)])
            model = np.concatenate([r.margin_model[x] for x, r in zip(b, rs, strict=True)])
            noise = np.concatenate([r.margin_noise[x] for x, r in zip(b, rs, strict=True)])
            lo, hi = wilson(nv, nb)
            med = float(np.median(margins)) if margins.size else float("nan")
            q = None if oracle is None else oracle.get((scenario, beta))
            out.append({
                "scenario": scenario, "controller": controller, "beta": beta, "cls": cls,
                "seeds": len(rs), "instants": n_inst, "binding": nb, "violations": nv,
                "rate": nv / nb if nb else float("nan"), "wilson_low": lo, "wilson_high": hi,
                "margin_median": med, "ratio": med / q if q else float("nan"),
                "model_median": float(np.nanmedian(model)) if np.isfinite(model).any()
                else float("nan"),
                "noise_median": float(np.nanmedian(noise)) if np.isfinite(noise).any()
                else float("nan"),
                "gave_way": int(sum(x.sum() for x in g)),
                "gave_way_violations": int(sum((x & r.violated).sum()
                                               for x, r in zip(g, rs, strict=True))),
                "all_rate": float(sum((s & r.violated).sum() for s, r in zip(sel, rs,
                                                                                strict=True))
                                  / n_inst),
                "collisions": int(sum(r.collision for r in rs)),
            })
    return out
