"""The road network as arrays, built once per scenario: intersections, roads, neighbour lists and
the drone's macro-actions.

The robot's model, the simulated world and the target dynamics all read the same
:class:`RoadMap`; :meth:`RoadMap.of` builds it the first time a scenario asks and then returns
the same object, so a new model version (a new sketch, new offered questions) rebuilds nothing.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from harps.core.domain.scenario import Scenario


def adjacency(n_nodes: int, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """CSR neighbour lists (offsets, neighbours) of an undirected graph, neighbours ascending."""
    neighbours: list[list[int]] = [[] for _ in range(n_nodes)]
    for a, b in edges:
        neighbours[int(a)].append(int(b))
        neighbours[int(b)].append(int(a))
    start = np.zeros(n_nodes + 1, dtype=np.int64)
    for i, nb in enumerate(neighbours):
        start[i + 1] = start[i] + len(nb)
    flat = np.array([v for nb in neighbours for v in sorted(nb)], dtype=np.int64)
    return start, flat


def drone_moves(adj_start: np.ndarray, adj: np.ndarray) -> np.ndarray:
    """Destinations of the drone's macro-actions: (n, max moves) node ids, padded with -1.

    From node n: every neighbour, then every neighbour of a neighbour (paper, A_m), never n
    itself, each once; neighbours first, ascending within each group.
    """
    n_nodes = len(adj_start) - 1
    lists = []
    for n in range(n_nodes):
        first = [int(v) for v in adj[adj_start[n] : adj_start[n + 1]]]
        second = sorted({int(w) for v in first for w in adj[adj_start[v] : adj_start[v + 1]]} - set(first) - {n})
        lists.append(first + second)
    width = max(len(m) for m in lists)
    out = np.full((n_nodes, width), -1, dtype=np.int64)
    for n, m in enumerate(lists):
        out[n, : len(m)] = m
    return out


@dataclass(frozen=True, eq=False)
class RoadMap:
    """The scenario's roads as the compiled code and the planner read them (treat the arrays as read-only)."""

    nodes: np.ndarray
    """(n, 2) intersection positions, metres."""
    edges: np.ndarray
    """(m, 2) node ids of every road (two-way)."""
    adj_start: np.ndarray
    """(n + 1,) CSR offsets into :attr:`adj`."""
    adj: np.ndarray
    """Neighbour lists of all nodes, concatenated, ascending per node."""
    moves: np.ndarray
    """(n, W) the drone's destinations from each node (see :func:`drone_moves`), -1 padded."""

    @classmethod
    def of(cls, scenario: Scenario) -> RoadMap:
        """The road map of ``scenario`` (built on first use, then shared)."""
        return _road_map(scenario.roads.nodes, scenario.roads.edges)

    def destinations(self, node: int) -> np.ndarray:
        """The nodes the drone can fly to from ``node``."""
        row: np.ndarray = self.moves[int(node)]
        return row[row >= 0]

    def flight_steps(self, min_speed: float) -> int:
        """Sub-steps of the longest possible flight at ``min_speed`` (record buffers need this many rows)."""
        longest = 0.0
        for n in range(len(self.moves)):
            for d in self.destinations(n):
                longest = max(longest, float(np.linalg.norm(self.nodes[d] - self.nodes[n])))
        return int(math.ceil(longest / min_speed)) + 2


@functools.lru_cache(maxsize=16)
def _road_map(nodes: tuple[tuple[float, float], ...], edges: tuple[tuple[int, int], ...]) -> RoadMap:
    node_array = np.asarray(nodes, dtype=np.float64).reshape(-1, 2)
    edge_array = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    start, flat = adjacency(len(node_array), edge_array)
    # Not flagged read-only: numba types a read-only array differently, which would compile every
    # kernel a second time for the same model.
    return RoadMap(node_array, edge_array, start, flat, drone_moves(start, flat))
