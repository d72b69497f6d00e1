"""The planner's A* with a start overlay equals networkx's A* with the start added to the graph."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest

from drmpc.planning import FinishLine, Planner, PlanningMap
from drmpc.planning.search import astar_with_start, path_cost

START, GOAL = -1, -2


def _random_case(rng: np.random.Generator, n: int, integer: bool):
    """A random graph with a goal, the start's edges, and a heuristic (zero or admissible)."""
    pts = rng.uniform(0.0, 10.0, size=(n, 2))
    graph = nx.Graph()
    graph.add_nodes_from(range(n))
    graph.add_node(GOAL)
    goal_xy = rng.uniform(0.0, 10.0, size=2)
    xy = {i: pts[i] for i in range(n)} | {GOAL: goal_xy}
    nodes = [*range(n), GOAL]
    for _ in range(int(rng.integers(n // 2, 4 * n))):      # sometimes disconnected
        u, v = (int(a) for a in rng.choice(len(nodes), size=2, replace=False))
        u, v = nodes[u], nodes[v]
        d = float(np.hypot(*(xy[u] - xy[v])))
        graph.add_edge(u, v, weight=float(np.ceil(d)) if integer else d)   # ties when integer
    s_xy = rng.uniform(0.0, 10.0, size=2)
    k = int(rng.integers(1, min(7, len(nodes) + 1)))
    targets = rng.choice(nodes, size=k, replace=False).tolist()
    start_edges = {}
    for t in targets:
        d = float(np.hypot(*(s_xy - xy[t])))
        start_edges[int(t)] = float(np.ceil(d)) if integer else d
    xy[START] = s_xy

    def h(u, _t):
        return 0.0 if integer else float(np.hypot(*(goal_xy - xy[u])))

    return graph, start_edges, h


@pytest.mark.parametrize("integer", [False, True])
def test_same_path_and_cost_as_networkx_with_the_start_added(integer):
    rng = np.random.default_rng(7 if integer else 8)
    reached = 0
    for _ in range(300):
        graph, start_edges, h = _random_case(rng, int(rng.integers(3, 30)), integer)
        with_start = graph.copy()
        with_start.add_weighted_edges_from((START, v, w) for v, w in start_edges.items())
        try:
            expected = nx.astar_path(with_start, START, GOAL, heuristic=h, weight="weight")
        except nx.NetworkXNoPath:
            expected = None
        nx.freeze(graph)
        got = astar_with_start(graph, START, start_edges, GOAL, h)
        assert got == expected
        if expected is not None:
            reached += 1
            assert path_cost(graph, START, start_edges, got) == float(
                nx.path_weight(with_start, expected, weight="weight"))
    assert 100 < reached < 290           # both outcomes are exercised


def _zone_map() -> PlanningMap:
    """Obstacles and a cost zone (no straight shortcut: every plan searches the graph)."""
    return PlanningMap(obstacles=[((3.0, 0.2), 0.6), ((6.0, -0.4), 0.7), ((8.5, 0.5), 0.5)],
                       edges=[((0.0, 1.0), 2.0), ((0.0, -1.0), 2.0)], body_radius=0.2,
                       clearance=0.1,
                       zones=[(np.array([[4.0, -2.0], [7.0, -2.0], [7.0, 2.0], [4.0, 2.0]]),
                               2.0)])


@pytest.mark.parametrize("goal", [np.array([10.5, 0.0]), FinishLine(10.0)],
                         ids=["point", "finish_line"])
def test_plans_leave_the_cached_graph_alone_and_do_not_depend_on_each_other(goal):
    starts = [np.array([0.0, y]) for y in (-1.2, 0.0, 0.9)] + [np.array([5.0, 1.5])]
    first = Planner(_zone_map())
    plans = [first.plan(s, goal) for s in starts]
    assert all(p.ok and p.n_nodes > 0 for p in plans)      # every one searched the graph
    graph, _ = first._goal_graph(goal if isinstance(goal, FinishLine)
                                 else np.asarray(goal, dtype=float))
    assert nx.is_frozen(graph)
    size = (graph.number_of_nodes(), graph.number_of_edges())
    assert all(p.n_nodes == size[0] + 1 for p in plans)    # the searched graph had the start
    with pytest.raises(nx.NetworkXError):
        graph.add_node(-1)
    # the same plans in the opposite order, on another planner of the same map
    other = Planner(_zone_map())
    again = [other.plan(s, goal) for s in reversed(starts)][::-1]
    for a, b in zip(plans, again, strict=True):
        assert a.path.tobytes() == b.path.tobytes() and a.cost == b.cost
    assert (graph.number_of_nodes(), graph.number_of_edges()) == size
