"""Reproduction of the Simulations section of the paper (open-loop unicycle, three zones).

The robot starts at x0 = 0 and executes the paper's wheel plan for ``seconds`` seconds on
the road of :func:`scenarios.zones.paper_zone_map` with ``w`` the mixture of
:func:`scenarios.noise.paper_noise`. A :class:`learning.PLearner` receives every measured
transition; after each update the weights, gamma, the radius and the confidence are
recorded. :func:`reproduce` runs seeds x modes, writes the paper's figures as PNG and a
per-zone summary table (CSV), and returns the table.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from learning import PLearner, unicycle_predictors
from scenarios.errors import ScenarioError
from scenarios.noise import paper_noise
from scenarios.plant import UnicycleParams, UnicyclePlant, paper_wheel_plan
from scenarios.zones import ZoneMap, paper_zone_map

__all__ = ["PaperConfig", "PaperRun", "run_paper", "zone_summary", "reproduce",
           "confidence_sweep", "write_figures"]


@dataclass(frozen=True)
class PaperConfig:
    """Parameters of the reproduction (defaults: the paper's values).

    Attributes
    ----------
    seconds : float
        Simulated time, s (10 s = 10,000 plant steps).
    seeds : tuple of int
        Noise seeds.
    modes : tuple of str
        Learner modes, among ``"default"`` and ``"paper"``.
    T0 : int
        Window length.
    beta, theta : float
        Confidence parameter and gamma slack.
    sigma_w : float
        Standard deviation and subGaussian parameter of w; the learner gets h * sigma_w.
    params : UnicycleParams
        h, r, R.
    T0_sweep : tuple of int
        Window lengths of the confidence figure (eq. "modgua" for several T0).
    sweep_every : int
        Steps between two recorded confidences of the sweep.
    """

    seconds: float = 10.0
    seeds: tuple[int, ...] = (0, 1, 2, 3, 4)
    modes: tuple[str, ...] = ("default", "paper")
    T0: int = 300
    beta: float = 0.05
    theta: float = 0.01
    sigma_w: float = 0.5
    params: UnicycleParams = field(default_factory=UnicycleParams)
    T0_sweep: tuple[int, ...] = (30, 100, 300, 1000, 3000)
    sweep_every: int = 10

    def __post_init__(self) -> None:
        if not self.seconds > 0:
            raise ScenarioError(f"seconds must be positive, got {self.seconds}")
        bad = [m for m in self.modes if m not in ("default", "paper")]
        if bad or not self.modes:
            raise ScenarioError(f"modes must be among 'default', 'paper'; got {self.modes}")
        if not self.seeds:
            raise ScenarioError("at least one seed is needed")

    @property
    def steps(self) -> int:
        """Number of plant steps K."""
        return int(round(self.seconds / self.params.h))

    @property
    def sigma(self) -> float:
        """Sigma passed to the learner: that of the additive term h * w."""
        return self.params.h * self.sigma_w


@dataclass(frozen=True, eq=False)
class PaperRun:
    """Record of one open-loop run with one learner.

    Attributes
    ----------
    mode : str
    seed : int
    T0 : int
        Window length of the learner.
    time : numpy.ndarray, shape (K,)
        Time of the recorded state x_{k+1}, s.
    X : numpy.ndarray, shape (K + 1, 3)
        States.
    D : numpy.ndarray, shape (K, 2)
        Wheel speeds, rad/s.
    zone : numpy.ndarray of str, shape (K,)
        Zone of the position x_k that generated transition k.
    alpha, alpha_star : numpy.ndarray, shape (K, 3)
        Learned weights after transition k, and alpha* of that transition's zone.
    gamma, eps, H, eps_hat, confidence : numpy.ndarray, shape (K,)
        Parts of the ambiguity set built after transition k for the next planned input.
    X_plan : numpy.ndarray, shape (K + 1, 3)
        Noise-free trajectory of the plan on a smooth road (the "path plan").
    """

    mode: str
    seed: int
    T0: int
    time: np.ndarray
    X: np.ndarray
    D: np.ndarray
    zone: np.ndarray
    alpha: np.ndarray
    alpha_star: np.ndarray
    gamma: np.ndarray
    eps: np.ndarray
    H: np.ndarray
    eps_hat: np.ndarray
    confidence: np.ndarray
    X_plan: np.ndarray

    @property
    def alpha_error(self) -> np.ndarray:
        """``||alpha - alpha*||_inf`` after each transition, shape (K,)."""
        return np.abs(self.alpha - self.alpha_star).max(axis=1)


def _trajectory(config: PaperConfig, seed: int, zones: ZoneMap) -> tuple[np.ndarray,
                                                                          np.ndarray]:
    plant = UnicyclePlant(config.params, zones, paper_noise(config.sigma_w),
                          np.random.default_rng(seed))
    D = paper_wheel_plan(config.steps, config.params.h)
    return plant.simulate(np.zeros(3), D), D


def run_paper(config: PaperConfig, seed: int, mode: str) -> PaperRun:
    """Run the open-loop example once and record the learner after every transition.

    Parameters
    ----------
    config : PaperConfig
    seed : int
        Seed of the plant's noise (same seed, same trajectory for every mode).
    mode : {"default", "paper"}

    Returns
    -------
    PaperRun
    """
    p = config.params
    zones = paper_zone_map()
    pred = unicycle_predictors(p.h, p.r, p.R)
    X, D = _trajectory(config, seed, zones)
    K = D.shape[0]
    plan = UnicyclePlant(p, ZoneMap(()), paper_noise(0.0), np.random.default_rng(0))
    X_plan = np.empty_like(X)
    X_plan[0] = 0.0
    for k in range(K):
        X_plan[k + 1] = plan.mean_step(X_plan[k], D[k])
    learner = PLearner(pred, T0=config.T0, beta=config.beta, theta=config.theta,
                       sigma=config.sigma, mode=mode)
    names = np.empty(K, dtype=object)
    a_star_of = {}
    out = {key: np.empty(K) for key in ("gamma", "eps", "H", "eps_hat", "confidence")}
    alpha = np.empty((K, pred.p))
    alpha_star = np.empty((K, pred.p))
    for k in range(K):
        z = zones.zone_at(X[k, :2])
        name = z.name if z is not None else "outside"
        if name not in a_star_of:
            a_star_of[name] = pred.alpha_star(z.e if z is not None else zones.default_e)
        names[k] = name
        alpha_star[k] = a_star_of[name]
        learner.update(X[k], D[k], X[k + 1], t=k)
        amb = learner.ambiguity_set(D[min(k + 1, K - 1)], t=k + 1)
        alpha[k] = amb.alpha
        out["gamma"][k] = amb.gamma
        out["eps"][k] = amb.eps
        out["H"][k] = amb.H
        out["eps_hat"][k] = amb.radius
        out["confidence"][k] = amb.confidence
    return PaperRun(mode, seed, config.T0, p.h * np.arange(1, K + 1), X, D, names.astype(str),
                    alpha, alpha_star, X_plan=X_plan, **out)


def confidence_sweep(config: PaperConfig, seed: int, mode: str) -> dict[int, np.ndarray]:
    """Confidence over time for each window length of ``config.T0_sweep``.

    Returns
    -------
    dict
        ``{T0: array (K // sweep_every, 2)}`` of (time s, confidence).
    """
    p = config.params
    X, D = _trajectory(config, seed, paper_zone_map())
    pred = unicycle_predictors(p.h, p.r, p.R)
    K = D.shape[0]
    res = {}
    for T0 in config.T0_sweep:
        L = PLearner(pred, T0=T0, beta=config.beta, theta=config.theta, sigma=config.sigma,
                     mode=mode)
        rows = []
        for k in range(K):
            L.update(X[k], D[k], X[k + 1], t=k)
            if (k + 1) % config.sweep_every == 0:
                amb = L.ambiguity_set(D[min(k + 1, K - 1)], t=k + 1)
                rows.append((p.h * (k + 1), amb.confidence))
        res[T0] = np.array(rows)
    return res


SUMMARY_COLUMNS = ("mode", "seed", "zone", "steps", "mean_err_2nd_half", "p95_err_2nd_half",
                   "frac_err_le_gamma", "frac_err_le_gamma_2nd_half", "median_eps_hat")


def zone_summary(run: PaperRun) -> list[dict[str, object]]:
    """Per-zone metrics of one run.

    For each zone visited: mean and 95th percentile of ``||alpha - alpha*||_inf`` over the
    second half (in time) of the zone's steps, the fraction of steps with
    ``||alpha - alpha*||_inf <= gamma`` (whole zone and second half) and the median eps_hat.
    """
    err = run.alpha_error
    rows = []
    for name in dict.fromkeys(run.zone.tolist()):
        idx = np.flatnonzero(run.zone == name)
        second = idx[len(idx) // 2:]
        rows.append({
            "mode": run.mode, "seed": run.seed, "zone": name, "steps": int(idx.size),
            "mean_err_2nd_half": float(err[second].mean()),
            "p95_err_2nd_half": float(np.percentile(err[second], 95)),
            "frac_err_le_gamma": float(np.mean(err[idx] <= run.gamma[idx])),
            "frac_err_le_gamma_2nd_half": float(np.mean(err[second] <= run.gamma[second])),
            "median_eps_hat": float(np.median(run.eps_hat[idx])),
        })
    return rows


def aggregate(rows: Sequence[dict[str, object]]) -> list[dict[str, object]]:
    """Mean over seeds of the per-zone metrics (seed column set to "all")."""
    out = []
    keys = dict.fromkeys((r["mode"], r["zone"]) for r in rows)
    for mode, zone in keys:
        sel = [r for r in rows if r["mode"] == mode and r["zone"] == zone]
        agg: dict[str, object] = {"mode": mode, "seed": "all", "zone": zone,
                                  "steps": int(np.mean([r["steps"] for r in sel]))}
        for col in SUMMARY_COLUMNS[4:]:
            agg[col] = float(np.mean([r[col] for r in sel]))
        agg["max_p95_err_over_seeds"] = float(max(r["p95_err_2nd_half"] for r in sel))
        agg["max_mean_err_over_seeds"] = float(max(r["mean_err_2nd_half"] for r in sel))
        out.append(agg)
    return out


def write_figures(run: PaperRun, sweep: dict[int, np.ndarray] | None, out: Path,
                  zones: ZoneMap | None = None) -> list[Path]:
    """Write the paper's figures for one run as PNG files in ``out``.

    Files: ``path_zones.png`` (Fig. "vec_plan"), ``alpha_<mode>.png`` (Fig. "vec_alpha"),
    ``alpha_error_<mode>.png`` and ``eps_hat_<mode>.png`` (Fig. "vec_epsilon"),
    ``confidence_<mode>.png`` (Fig. "modgua").

    Returns
    -------
    list of pathlib.Path
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    zones = zones or paper_zone_map()
    colors = {"slippery": "#9ecae1", "sandy": "#fdd0a2", "smooth": "#c7e9c0"}
    written = []
    m = run.mode

    def save(fig, name):
        path = out / name
        fig.tight_layout()
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)

    def shade(ax):
        t = run.time
        for name in dict.fromkeys(run.zone.tolist()):
            idx = np.flatnonzero(run.zone == name)
            ax.axvspan(t[idx[0]], t[idx[-1]], color=colors.get(name, "#eeeeee"), alpha=0.5,
                       lw=0, label=name)

    fig, ax = plt.subplots(figsize=(8, 3.2))
    xmax = float(run.X[:, 0].max()) + 1.0
    for z in zones.zones:
        poly = z.polygon.copy()
        poly[:, 0] = np.clip(poly[:, 0], -1.5, xmax)
        ax.add_patch(Polygon(poly, closed=True, color=colors.get(z.name, "#eee"), alpha=0.6,
                             label=f"{z.name} e={z.e}"))
    ax.plot(run.X_plan[:, 0], run.X_plan[:, 1], "k--", lw=1, label="plan (smooth road)")
    ax.plot(run.X[:, 0], run.X[:, 1], "r-", lw=1, label=f"actual (seed {run.seed})")
    ax.set_xlim(-1.5, xmax)
    ax.set_ylim(-0.6, 0.6)
    ax.set_xlabel("p_x [m]")
    ax.set_ylabel("p_y [m]")
    ax.set_title("Path plan and actual trajectory in the road zones")
    ax.legend(fontsize=7, loc="upper left", ncol=3)
    if not (out / "path_zones.png").exists() or m == "default":
        save(fig, "path_zones.png")
    else:
        plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    for j, ax in enumerate(axes):
        shade(ax)
        ax.plot(run.time, run.alpha[:, j], lw=0.8, label=f"alpha_{j + 1}")
        ax.plot(run.time, run.alpha_star[:, j], "k--", lw=1, label=f"alpha*_{j + 1}")
        ax.set_xlabel("time [s]")
        ax.set_title(f"alpha_{j + 1} ({m} mode)")
        lo, hi = np.percentile(run.alpha[:, j], [1, 99])
        lo, hi = min(lo, run.alpha_star[:, j].min()), max(hi, run.alpha_star[:, j].max())
        pad = 0.2 * (hi - lo) + 0.05
        ax.set_ylim(lo - pad, hi + pad)
        ax.legend(fontsize=7)
    save(fig, f"alpha_{m}.png")

    fig, ax = plt.subplots(figsize=(7, 3.5))
    shade(ax)
    ax.semilogy(run.time, run.alpha_error, lw=0.8, label="||alpha - alpha*||_inf")
    g = np.where(np.isfinite(run.gamma), run.gamma, np.nan)
    ax.semilogy(run.time, g, "k-", lw=1, label="gamma")
    ax.set_xlabel("time [s]")
    ax.set_title(f"Quality of alpha ({m} mode)")
    ax.legend(fontsize=7)
    save(fig, f"alpha_error_{m}.png")

    fig, ax = plt.subplots(figsize=(7, 3.5))
    shade(ax)
    ax.semilogy(run.time, np.where(np.isfinite(run.eps_hat), run.eps_hat, np.nan), lw=1,
                label="eps_hat = eps + gamma H")
    ax.semilogy(run.time, run.eps + run.alpha_error * run.H, "r-", lw=0.6, alpha=0.7,
                label="a-priori eps_hat = eps + ||alpha - alpha*||_inf H")
    ax.semilogy(run.time, run.eps, "k--", lw=1, label="eps (Lemma perfectenv)")
    gh = run.gamma * run.H
    ax.semilogy(run.time, np.where((gh > 0) & np.isfinite(gh), gh, np.nan), "g:", lw=1,
                label="gamma H")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("[state units]")
    ax.set_title(f"Radius of the ambiguity set ({m} mode)")
    ax.legend(fontsize=7, loc="upper right")
    save(fig, f"eps_hat_{m}.png")

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    for ax, tmax in zip(axes, (None, 0.5), strict=True):
        if tmax is None:
            shade(ax)
        ax.plot(run.time, run.confidence, "k-", lw=2.0, alpha=0.4,
                label=f"this run (T0={run.T0})")
        if sweep:
            for T0, arr in sweep.items():
                ax.plot(arr[:, 0], arr[:, 1], lw=0.8, label=f"T0={T0}")
        ax.set_ylim(-0.02, 1.0)
        if tmax is not None:
            ax.set_xlim(0.0, tmax)
        ax.set_xlabel("time [s]")
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_title(f"Confidence, eq. modgua ({m} mode)" if m == "paper"
                      else "Confidence 1 - beta - delta (default mode)")
    axes[1].set_title("first 0.5 s")
    save(fig, f"confidence_{m}.png")
    return written


def write_csv(rows: Sequence[dict[str, object]], path: Path) -> None:
    """Write rows (dicts with the same or a superset of keys) as CSV."""
    import csv

    keys: list[str] = []
    for r in rows:
        for k in r:
            if k not in keys:
                keys.append(k)
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})


@dataclass(frozen=True)
class ReproductionResult:
    """Output of :func:`reproduce`.

    Attributes
    ----------
    rows : list of dict
        Per (mode, seed, zone) metrics (:data:`SUMMARY_COLUMNS`).
    aggregate : list of dict
        Per (mode, zone) means over seeds.
    files : list of pathlib.Path
        Files written.
    """

    rows: list[dict[str, object]]
    aggregate: list[dict[str, object]]
    files: list[Path]


def reproduce(config: PaperConfig, out: Path | str, figures: bool = True) -> ReproductionResult:
    """Run every (mode, seed), write figures (first seed) and ``summary.csv`` to ``out``.

    Parameters
    ----------
    config : PaperConfig
    out : path-like
        Output directory (created).
    figures : bool
        Whether to draw the PNG figures.

    Returns
    -------
    ReproductionResult
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, object]] = []
    files: list[Path] = []
    for mode in config.modes:
        for i, seed in enumerate(config.seeds):
            run = run_paper(config, seed, mode)
            rows.extend(zone_summary(run))
            if figures and i == 0:
                sweep = confidence_sweep(config, seed, mode)
                files.extend(write_figures(run, sweep, out))
    agg = aggregate(rows)
    write_csv(rows, out / "summary_per_seed.csv")
    write_csv(agg, out / "summary.csv")
    files += [out / "summary_per_seed.csv", out / "summary.csv"]
    return ReproductionResult(rows, agg, files)
