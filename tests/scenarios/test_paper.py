import csv

import numpy as np
import pytest
from typer.testing import CliRunner

from scenarios.cli import app
from scenarios.paper import PaperConfig, run_paper, zone_summary


def _cantelli(mean: float, sd: float, threshold: float, n: int = 1) -> float:
    """Cantelli bound on P(the mean of n draws of (mean, sd) is beyond threshold)."""
    t = abs(threshold - mean)
    return sd * sd / (sd * sd + n * t * t)


# Default mode, 10 s of the paper's open loop: per seed, the largest over the three zones of
# (mean of ||alpha - alpha*||_inf over the zone's second half) and of (95th percentile of
# ||alpha - alpha*||_inf / gamma there); the fewest steps spent in a zone. (mean, sd) over
# seeds 0..39, printed by `python benchmarks/paper_tracking_moments.py`.
TRACKING_MOMENTS = {"mean_err": (0.04327, 0.006245), "q95_ratio": (0.4119, 0.06445),
                    "steps": (3308.0, 18.03)}
N_TRACK, TRACK_BASE = 4, 20_000
ALPHA_STAR = {"slippery": [0.6, 0.4, 0.0], "sandy": [1.6, -0.6, 0.0], "smooth": [1.0, 0.0, 0.0]}
"""alpha* of the zones (e = (4, 0), (-6, 0), (0, 0) among e^(i) = (0, 0), (10, 0), (0, 10))."""
TRACK_FALSE_ALARM = (_cantelli(*TRACKING_MOMENTS["mean_err"], 0.08, N_TRACK)
                     + _cantelli(*TRACKING_MOMENTS["q95_ratio"], 1.0, N_TRACK)
                     + N_TRACK * _cantelli(*TRACKING_MOMENTS["steps"], 1000.0))


@pytest.mark.statistical(false_alarm=0.015)
def test_default_mode_tracks_alpha_star_in_every_zone_and_gamma_bounds_its_error(
        seed_offset):
    """Four seeds of the paper's open loop, default mode (the claims of docs/learning.md).

    In every zone, once the window holds only that zone's transitions (its second half:
    every zone lasts more than 2 T0 = 600 steps, asserted with >= 1000): the error
    ``||alpha - alpha*||_inf`` averages <= 0.08 (a learner that did not learn would be at
    0.4 in the slippery and 0.6 in the sandy zone), and the self-normalized bound gamma
    holds at 95 % of the steps (95th percentile of error / gamma <= 1), both on average over
    the seeds of the worst zone of each seed. False alarm <= 0.015: Cantelli bounds from
    ``TRACKING_MOMENTS`` (the sum ``TRACK_FALSE_ALARM``, checked), seeds disjoint from theirs.
    Every step records the alpha* of its zone. The earlier version asserted mean <= 0.05 and
    p95 <= 0.10 per zone on seed 0 alone, which 5 of 12 other seeds fail (the per-zone mean
    spreads from 0.02 to 0.06 over seeds 0..39).
    """
    assert TRACK_FALSE_ALARM <= 0.015
    seeds = range(TRACK_BASE + seed_offset * N_TRACK, TRACK_BASE + (seed_offset + 1) * N_TRACK)
    worst_mean, worst_ratio = [], []
    for seed in seeds:
        run = run_paper(PaperConfig(seconds=10.0, seeds=(seed,)), seed=seed, mode="default")
        rows = {r["zone"]: r for r in zone_summary(run)}
        assert set(rows) == {"slippery", "sandy", "smooth"}
        for name, a in ALPHA_STAR.items():
            np.testing.assert_allclose(run.alpha_star[run.zone == name], [a] * np.sum(
                run.zone == name), atol=1e-12)
        assert min(r["steps"] for r in rows.values()) >= 1000
        worst_mean.append(max(r["mean_err_2nd_half"] for r in rows.values()))
        ratios = []
        for name in rows:
            idx = np.flatnonzero(run.zone == name)
            second = idx[len(idx) // 2:]
            ratios.append(np.percentile(run.alpha_error[second] / run.gamma[second], 95))
        worst_ratio.append(max(ratios))
    assert np.mean(worst_mean) <= 0.08, worst_mean
    assert np.mean(worst_ratio) <= 1.0, worst_ratio


@pytest.mark.statistical(false_alarm=0.001)
def test_paper_mode_is_reproduced_literally_and_collapses_to_equal_weights(seed_offset):
    """The documented finding: A is nearly rank one, pinv(A) b ~ (1/3, 1/3, 1/3).

    One seed per offset. Over seeds 0..19 (`python benchmarks/paper_tracking_moments.py`)
    ``max |alpha - 1/3|`` after 1 s has mean 1.2e-4 and sd 1.4e-5: the 1e-3 tolerance is 63
    standard deviations away (Cantelli: 2.5e-4); the confidence is 0.950 = 1 - beta and
    gamma bounds the error at none of the steps on every one of those seeds.
    """
    seed = 40_000 + seed_offset
    run = run_paper(PaperConfig(seconds=1.0, seeds=(seed,)), seed=seed, mode="paper")
    np.testing.assert_allclose(run.alpha[-1], [1 / 3] * 3, atol=1e-3)
    assert np.all(run.confidence[300:] > 0.9)          # eq. "modgua" claims high confidence
    assert np.mean(run.alpha_error[300:] <= run.gamma[300:]) < 0.05   # ... but gamma fails


def test_reproduce_paper_command_end_to_end_small(tmp_path):
    out = tmp_path / "paper"
    res = CliRunner().invoke(app, ["reproduce-paper", "--out", str(out), "--seconds", "0.6",
                                   "--seeds", "1", "--modes", "default,paper"])
    assert res.exit_code == 0, res.output
    assert "slippery" in res.output
    for name in ("path_zones", "alpha_default", "alpha_paper", "alpha_error_default",
                 "eps_hat_paper", "confidence_paper", "confidence_default"):
        assert (out / f"{name}.png").stat().st_size > 1000
    with (out / "summary.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {r["mode"] for r in rows} == {"default", "paper"}
    assert all(float(r["median_eps_hat"]) > 0 for r in rows)


def test_reproduce_paper_rejects_an_unknown_mode(tmp_path):
    res = CliRunner().invoke(app, ["reproduce-paper", "--out", str(tmp_path), "--seconds",
                                   "0.1", "--seeds", "1", "--modes", "nope"])
    assert res.exit_code == 2
    assert "modes" in res.output


@pytest.mark.statistical(false_alarm=0.006)
def test_literal_eps_under_covers_while_the_data_driven_radius_covers(seed_offset):
    """The documented finding of docs/learning.md, on 12 instants of one run (k = 2).

    Expected d_W(true law, atoms) ~ 2e-4 m, literal eps 1.25e-4 m, data radius ~4e-4 m.
    Over seeds 0..19 (`python benchmarks/paper_tracking_moments.py`) the smallest ratio
    d_W / radius over the 12 instants has mean 1.63, sd 0.029 (threshold 1: Cantelli 2.1e-3)
    and the largest d_W / data radius mean 0.57, sd 0.025 (threshold 1: 3.4e-3).
    """
    from learning import PLearner, unicycle_predictors
    from learning.radius import data_driven_radius
    from learning.wasserstein import w1_exact
    from scenarios.sim.noise import paper_noise
    from scenarios.sim.plant import UnicycleParams, UnicyclePlant, paper_wheel_plan
    from scenarios.sim.zones import paper_zone_map

    seed = 50_000 + seed_offset
    plant = UnicyclePlant(UnicycleParams(), paper_zone_map(), paper_noise(),
                          np.random.default_rng(seed))
    D = paper_wheel_plan(1600)
    X = plant.simulate(np.zeros(3), D)
    L = PLearner(unicycle_predictors(), T0=300, sigma=5e-4)
    rng = np.random.default_rng(1000 + seed)
    covered_theorem, covered_data = [], []
    for k in range(1599):
        L.update(X[k], D[k], X[k + 1])
        if k + 1 >= 400 and (k + 1) % 100 == 0:
            amb = L.ambiguity_set(D[k + 1])
            samples = plant.mean_step(X[k + 1], D[k + 1]) + 1e-3 * paper_noise().sample(rng,
                                                                                        600)
            w1 = w1_exact(samples, amb.atoms)
            covered_theorem.append(w1 <= amb.radius)
            covered_data.append(w1 <= data_driven_radius(amb, 0.05, 5e-4))
    assert len(covered_theorem) == 12
    assert not any(covered_theorem)
    assert all(covered_data)
