"""Feeds, policies and the recorder: the parts the closed loop is assembled from."""

import numpy as np
import pytest

from scenarios.loop.feeds import (
    SMOOTH_ROAD_ALPHA,
    FixedMeanFeed,
    LearnedMeanFeed,
    LearnedSetFeed,
    OracleFeed,
    Sources,
    Truth,
    set_residuals,
)
from scenarios.loop.instant import Instant
from scenarios.loop.policies import Decision, MPCPolicy, OpenLoopPolicy, warmup_decision
from scenarios.sim.noise import GaussianNoise


class _Learner:
    """Records the calls a feed makes."""

    alpha = np.array([0.2, 0.5, 0.3])

    def __init__(self):
        self.calls = []

    def ambiguity_set(self, d, x=None):
        self.calls.append((np.array(d), np.array(x)))
        return "the set"


def _predictors(t, x, d):
    """Three 'predictions' that depend on t, x and d, shape (3, 3)."""
    base = np.asarray(x, float) + 1e-3 * t
    return np.stack([base, base + d[0], base - d[1]])


def _now(**kw):
    fields = dict(j=3, k=150, x=np.array([1.0, 2.0, 0.1]), d_held=np.array([7.0, 8.0]),
                  alpha_star=np.array([0.6, 0.4, 0.0]))
    fields.update(kw)
    return Instant(**fields)


def _sources(seed=0):
    return Sources(_Learner(), _predictors, Truth(GaussianNoise(0.5), np.random.default_rng(seed),
                                                  1e-3))


def test_learned_set_feed_asks_for_the_set_of_the_held_input_at_the_measured_state():
    run, now = _sources(), _now()
    feed = LearnedSetFeed()
    assert feed.learns and feed.ambiguity(now, run) == "the set"
    (d, x), = run.learner.calls
    np.testing.assert_array_equal(d, now.d_held)          # the lag: not the input to come
    np.testing.assert_array_equal(x, now.x)
    np.testing.assert_array_equal(feed.set_input(now), now.d_held)
    np.testing.assert_array_equal(feed.alpha(now, run), _Learner.alpha)


def test_mean_feeds_give_no_set_and_only_the_fixed_one_skips_learning():
    run, now = _sources(), _now()
    learned, fixed = LearnedMeanFeed(), FixedMeanFeed()
    assert learned.learns and not fixed.learns
    np.testing.assert_array_equal(learned.alpha(now, run), _Learner.alpha)
    np.testing.assert_array_equal(fixed.alpha(now, run), SMOOTH_ROAD_ALPHA)
    assert learned.ambiguity(now, run) is None and fixed.ambiguity(now, run) is None
    assert run.learner.calls == []


def test_oracle_feed_draws_T0_residuals_of_the_true_noise_around_the_true_mean():
    run, now = _sources(seed=4), _now()
    feed = OracleFeed(T0=40, radius=2e-4)
    assert not feed.learns
    np.testing.assert_array_equal(feed.alpha(now, run), now.alpha_star)
    amb = feed.ambiguity(now, run)
    expected = 1e-3 * GaussianNoise(0.5).sample(np.random.default_rng(4), 40)
    np.testing.assert_allclose(set_residuals(amb), expected, rtol=0, atol=1e-15)
    assert amb.radius == 2e-4
    # a second instant draws fresh atoms from the same stream
    assert not np.allclose(set_residuals(feed.ambiguity(now, run)), expected)


def test_oracle_feed_of_a_scenario_uses_the_learners_window_and_the_lemmas_radius():
    from learning.radius import eps_lemma
    from scenarios.loop.build import learner_sigma
    from scenarios.schema.config import load_scenario

    sc = load_scenario("three_zones")
    feed = OracleFeed.for_scenario(sc)
    assert feed.T0 == sc.learner.T0 == 300
    assert feed.radius == eps_lemma(300, sc.learner.beta, learner_sigma(sc), 3)


def test_set_residuals_reads_the_residuals_only():
    """The atoms - centre path of the old sets is gone (review of 540ef8f, item 5)."""
    class New:
        residuals = np.ones((2, 3))

    class Old:
        atoms = np.full((2, 3), 5.0)
        center = np.array([4.0, 4.0, 4.0])

    np.testing.assert_array_equal(set_residuals(New()), np.ones((2, 3)))
    with pytest.raises(AttributeError, match="residuals"):
        set_residuals(Old())


def test_mpc_policy_holds_the_first_input_and_passes_the_held_one_as_d_prev():
    class Controller:
        def __init__(self):
            self.args, self.resets = None, 0

        def reset(self):
            self.resets += 1

        def solve(self, x0, alpha, ambiguity, reference, d_prev):
            self.args = (x0, alpha, ambiguity, reference, d_prev)

            class Sol:
                d, status = np.array([3.0, 4.0]), "optimal"
            return Sol()

    class Ref:
        resets = 0

        def reset(self):
            Ref.resets += 1

        def __call__(self, now):
            return now.x[:2] + 1.0

    ctrl, now = Controller(), _now()
    policy = MPCPolicy(ctrl, Ref(), m=5)
    decision = policy.decide(now, np.array([1.0, 0, 0]), "amb")
    assert decision.inputs.shape == (5, 2) and np.all(decision.inputs == [3.0, 4.0])
    assert decision.status == "optimal" and decision.solution is not None
    x0, alpha, amb, ref, d_prev = ctrl.args
    np.testing.assert_array_equal(d_prev, now.d_held)
    np.testing.assert_array_equal(ref, [2.0, 3.0])
    assert amb == "amb" and policy.warmup_periods == 1 and decision.extra == {}
    policy.reset()
    assert ctrl.resets == 1 and Ref.resets == 1
    picky = MPCPolicy(ctrl, Ref(), m=5, extra=lambda sol: {"held_d0": sol.d[0]})
    assert picky.decide(now, np.array([1.0, 0, 0]), None).extra == {"held_d0": 3.0}


def test_open_loop_policy_plays_its_plan_step_by_step_without_warmup():
    plan = np.arange(40.0).reshape(20, 2)
    policy = OpenLoopPolicy(plan, m=5)
    decision = policy.decide(_now(j=2, k=10), np.zeros(3), None)
    np.testing.assert_array_equal(decision.inputs, plan[10:15])
    np.testing.assert_array_equal(decision.d, plan[10])
    assert decision.status == "open-loop" and policy.warmup_periods == 0
    w = warmup_decision(5)
    assert w.status == "warmup" and w.inputs.shape == (5, 2) and not w.inputs.any()


@pytest.fixture
def one_second():
    from scenarios.schema.config import load_scenario

    sc = load_scenario("three_zones")
    data = sc.model_dump()
    data["timing"]["duration"] = 1.0
    return type(sc).model_validate(data)


def test_a_new_feed_and_policy_run_through_the_loop_and_their_extras_are_recorded(
        one_second, tmp_path):
    """The extension recipe: a policy and a feed of one's own, no change to the loop."""
    from scenarios.analysis.evaluation import run_metrics
    from scenarios.loop.closed_loop import closed_loop
    from scenarios.loop.controllers import BuiltController, ControllerSpec
    from scenarios.loop.result import ClosedLoopResult

    class Creep:
        """Drive straight at 5 rad/s; 'replan' every fourth instant."""

        warmup_periods = 1

        def reset(self):
            pass

        def decide(self, now, alpha, ambiguity):
            extra = {"replanned": float(now.j % 4 == 0), "mode": "cruise"}
            if ambiguity is not None:
                extra["radius_mm"] = 1e3 * ambiguity.radius
            return Decision(np.full((50, 2), 5.0), "creep", extra=extra)

    spec = ControllerSpec("creep", "test policy", lambda sc, seed: Creep(),
                          LearnedSetFeed.for_scenario)
    built = BuiltController(spec, Creep(), LearnedSetFeed())
    r = closed_loop(one_second, built, seed=0)
    assert r.n_solves == 20 and r.controller == "creep"
    assert list(r.status) == ["warmup"] + ["creep"] * 19
    np.testing.assert_array_equal(r.extra["replanned"][1:], [float(j % 4 == 0)
                                                            for j in range(1, 20)])
    assert np.isnan(r.extra["replanned"][0])           # nothing recorded in the warm-up
    assert list(r.extra["mode"]) == [""] + ["cruise"] * 19
    np.testing.assert_allclose(r.extra["radius_mm"][1:], 1e3 * r.eps_hat[1:])
    r.save(tmp_path)
    back = ClosedLoopResult.load(tmp_path)
    np.testing.assert_array_equal(back.extra["mode"], r.extra["mode"])
    assert run_metrics(back) == run_metrics(r)


def test_a_policy_that_returns_the_wrong_number_of_inputs_is_refused(one_second):
    from scenarios.loop.closed_loop import closed_loop
    from scenarios.loop.controllers import BuiltController, ControllerSpec

    class Short:
        warmup_periods = 0

        def reset(self):
            pass

        def decide(self, now, alpha, ambiguity):
            return Decision(np.zeros((49, 2)), "short")

    spec = ControllerSpec("short", "test policy", lambda sc, seed: Short(),
                          LearnedMeanFeed.for_scenario)
    with pytest.raises(ValueError,
                       match=r"short: .* shape \(49, 2\), not \(m, n_input\) = \(50, 2\)"):
        closed_loop(one_second, BuiltController(spec, Short(), LearnedMeanFeed()), seed=0)


def test_mpc_policy_extra_records_a_value_of_every_solution(one_second):
    from functools import partial

    from scenarios.loop.closed_loop import closed_loop
    from scenarios.loop.controllers import BuiltController, ControllerSpec, mpc_policy

    spec = ControllerSpec("nominal-iter", "nominal, recording its iterations",
                          partial(mpc_policy, "NominalMPC",
                                  extra=lambda sol: {"iters": sol.iterations}),
                          LearnedMeanFeed.for_scenario)
    built = BuiltController(spec, spec.policy(one_second, 0), spec.feed(one_second))
    r = closed_loop(one_second, built, seed=0)
    np.testing.assert_array_equal(r.extra["iters"][1:], r.iterations[1:])
    assert np.isnan(r.extra["iters"][0]) and np.all(r.iterations[1:] > 0)
