import csv

import numpy as np
import pytest
from typer.testing import CliRunner

from scenarios.cli import app
from scenarios.paper import PaperConfig, run_paper, zone_summary


@pytest.fixture(scope="module")
def default_run():
    return run_paper(PaperConfig(seconds=10.0, seeds=(0,)), seed=0, mode="default")


def test_default_mode_meets_the_tracking_targets_in_every_zone_seed0(default_run):
    rows = {r["zone"]: r for r in zone_summary(default_run)}
    assert set(rows) == {"slippery", "sandy", "smooth"}
    for r in rows.values():
        assert r["steps"] >= 3000
        assert r["mean_err_2nd_half"] <= 0.05
        assert r["p95_err_2nd_half"] <= 0.10
        # the self-normalized gamma bounds the error once the window is inside the zone
        assert r["frac_err_le_gamma_2nd_half"] >= 0.95


def test_alpha_star_in_the_record_matches_the_zone(default_run):
    for name, a in [("slippery", [0.6, 0.4, 0.0]), ("sandy", [1.6, -0.6, 0.0]),
                    ("smooth", [1.0, 0.0, 0.0])]:
        np.testing.assert_allclose(default_run.alpha_star[default_run.zone == name][0], a,
                                   atol=1e-12)


def test_paper_mode_is_reproduced_literally_and_collapses_to_equal_weights():
    # the documented finding: A is nearly rank one, pinv(A) b ~ (1/3, 1/3, 1/3)
    run = run_paper(PaperConfig(seconds=1.0, seeds=(0,)), seed=0, mode="paper")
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


def test_literal_eps_under_covers_while_the_data_driven_radius_covers():
    # The documented finding of docs/learning.md, on 12 instants of one run (k = 2).
    # Expected d_W(true law, atoms) ~ 2e-4 m, literal eps 1.25e-4 m, data radius ~4e-4 m;
    # the margins (factor ~1.6 and ~2) are many times the spread of d_W across instants.
    from learning import PLearner, unicycle_predictors
    from learning.radius import data_driven_radius
    from learning.wasserstein import w1_exact
    from scenarios.noise import paper_noise
    from scenarios.plant import UnicycleParams, UnicyclePlant, paper_wheel_plan
    from scenarios.zones import paper_zone_map

    plant = UnicyclePlant(UnicycleParams(), paper_zone_map(), paper_noise(),
                          np.random.default_rng(0))
    D = paper_wheel_plan(1600)
    X = plant.simulate(np.zeros(3), D)
    L = PLearner(unicycle_predictors(), T0=300, sigma=5e-4)
    rng = np.random.default_rng(99)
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
