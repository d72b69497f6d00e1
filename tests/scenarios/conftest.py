import numpy as np
import pytest

from scenarios.loop.result import ClosedLoopResult


def make_result(J=20, m=5, seed=0, controller="synthetic", obstacles=None, y_offset=0.0):
    """A hand-made result: straight drive along x at 1 m/s, h = 0.01 s."""
    h = 0.01
    K = J * m
    t = np.arange(K + 1) * h
    x = np.zeros((K + 1, 3))
    x[:, 0] = t * 1.0
    x[:, 1] = y_offset
    obstacles = np.zeros((0, 3)) if obstacles is None else np.asarray(obstacles, float)
    edges = np.array([[0.0, 1.0, 1.0], [0.0, -1.0, 1.0]])
    alpha = np.tile([1.0, 0.0, 0.0], (J, 1))
    alpha_star = alpha.copy()
    alpha_star[J // 2:, 0] = 0.9
    # one constraint: p_y <= 0.5 imposed every step (never violated), one x-constraint that
    # the realized x breaks at the last 5 steps
    normals = np.zeros((J, 2, 2))
    normals[:, 0] = [0.0, 1.0]
    normals[:, 1] = [1.0, 0.0]
    offsets = np.zeros((J, 2))
    offsets[:, 0] = 0.5
    x_next = x[m::m][:J, 0]
    offsets[:, 1] = x_next + 0.01
    offsets[-5:, 1] = x_next[-5:] - 0.01
    offsets[0, 0] = np.nan  # not imposed at step 0
    return ClosedLoopResult(
        scenario="synthetic", controller=controller, seed=seed, h=h, steps_per_period=m,
        body_radius=0.2, beta=0.05, goal=np.array([0.75, 0.0]), goal_tolerance=0.1,
        obstacles=obstacles, edges=edges, zone_names=["a"], zone_e=np.array([[4.0, 0.0]]),
        t=t, x=x, zone=np.where(t > 0.5, 0, -1), d=np.full((J, 2), 10.0),
        alpha=alpha, alpha_star=alpha_star, eps_hat=np.linspace(0.1, 0.2, J),
        eps=np.full(J, 0.05), gamma=np.full(J, 0.02), H=np.full(J, 2.0),
        confidence=np.full(J, 0.9), cost=np.ones(J), solve_time=np.linspace(1e-3, 2e-3, J),
        wall_time=np.linspace(2e-3, 3e-3, J), max_slack=np.zeros(J),
        iterations=np.full(J, 8), status=np.array(["optimal"] * (J - 1) + ["fallback"]),
        fallback=np.array([False] * (J - 1) + [True]), stage1_normals=normals,
        stage1_offsets=offsets, stage1_tightening=np.zeros_like(offsets),
        plan_x=np.zeros((J, 4, 3)),
        snapshot_index=np.array([0, J - 1]),
        snapshot_residuals=np.arange(36.0).reshape(2, 6, 3) * 1e-4,
        snapshot_radius=np.array([0.1, 0.2]),
        constraint_names=["edge_y", "wall_x"], run_wall_time=0.5,
        info={"note": "synthetic"},
    )


@pytest.fixture
def synthetic_result():
    return make_result()


@pytest.fixture
def result_factory():
    return make_result


@pytest.fixture
def short_scenario(tmp_path):
    """The default scenario cut to its first 3 s (60 MPC periods), as a file."""
    import re

    from scenarios.schema.library import DEFAULT_SCENARIO, library_path

    original = library_path(DEFAULT_SCENARIO).read_text()
    text = re.sub(r"(?m)^duration = .*$", "duration = 3.0", original)
    text = re.sub(r'(?m)^name = ".*"$', 'name = "short"', text)
    assert text.count("duration = 3.0") == 1 and 'name = "short"' in text
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path
