"""A* over a fixed graph and one plan's own start node, without touching the graph.

The planner caches, per goal, the map's visibility graph joined to the goal
(:meth:`~drmpc.planning.Planner.plan`); every plan starts somewhere else. Instead of adding
the start node to the cached graph and removing it afterwards, a plan's start edges are a
small overlay (a dict ``neighbour -> weight``) that the search reads beside the graph, so the
cached graph is never written (it is frozen: :func:`networkx.freeze`) and plans on the same
planner do not depend on one another.

The search is :func:`networkx.astar_path`'s algorithm step for step (the same queue entries
``(f, counter, node, g, parent)``, the same order of neighbours, the same tie-breaks), so the
paths are those that ``networkx.astar_path`` returns on the graph with the start node added
(tested on the library's goal-only maps). Edges into the start node are left out of the
overlay: the start is the source, every edge weight is non-negative, so networkx's search
never takes one either (such an entry is popped and skipped, the counter order of the other
entries is unchanged).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Mapping
from heapq import heappop, heappush
from itertools import count
from typing import TypeVar

import networkx as nx

__all__ = ["astar_with_start", "path_cost"]

Node = TypeVar("Node", bound=Hashable)


def astar_with_start(graph: nx.Graph, start: Node, start_edges: Mapping[Node, float],
                     goal: Node, heuristic: Callable[[Node, Node], float],
                     ) -> list[Node] | None:
    """Least-cost path from ``start`` (not in ``graph``) to ``goal`` (a node of ``graph``).

    Parameters
    ----------
    graph : networkx.Graph
        The fixed graph; edge attribute ``"weight"`` >= 0 (m). Read only.
    start : hashable
        The start node, which is not a node of ``graph``.
    start_edges : mapping
        ``neighbour -> weight`` of the start's edges, in the order networkx would have
        iterated them (their insertion order); ``goal`` may be among them.
    goal : hashable
        Target node.
    heuristic : callable
        ``heuristic(u, goal)``: an admissible estimate of the cost from ``u`` to the goal.

    Returns
    -------
    list or None
        The nodes from ``start`` to ``goal``; ``None`` when the goal cannot be reached.
    """
    adj = graph.adj
    c = count()
    queue: list = [(0, next(c), start, 0, None)]
    enqueued: dict = {}
    explored: dict = {}
    while queue:
        _, __, node, dist, parent = heappop(queue)
        if node == goal:
            path = [node]
            back = parent
            while back is not None:
                path.append(back)
                back = explored[back]
            path.reverse()
            return path
        if node in explored:
            if explored[node] is None:          # the start, enqueued again
                continue
            qcost, _h = enqueued[node]
            if qcost < dist:                    # a better entry was popped already
                continue
        explored[node] = parent
        neighbours: Iterable = (start_edges.items() if node == start else
                                ((v, d["weight"]) for v, d in adj[node].items()))
        for nbr, w in neighbours:
            ncost = dist + w
            if nbr in enqueued:
                qcost, h = enqueued[nbr]
                if qcost <= ncost:
                    continue
            else:
                h = heuristic(nbr, goal)
            enqueued[nbr] = ncost, h
            heappush(queue, (ncost + h, next(c), nbr, ncost, node))
    return None


def path_cost(graph: nx.Graph, start: Node, start_edges: Mapping[Node, float],
              nodes: list[Node]) -> float:
    """Sum of the edge weights along ``nodes`` (``networkx.path_weight``'s order of sums)."""
    adj = graph.adj
    cost: float = 0
    for u, v in zip(nodes[:-1], nodes[1:], strict=True):
        cost += start_edges[v] if u == start else adj[u][v]["weight"]
    return float(cost)
