"""The search tree: nodes (knot states) with their incoming edges, in reverse time.

Positions are kept in one array for nearest-node queries; per node, flags of the
search (descent open, alive, steering tried) and its connection score [rad]
(:class:`~reactionless_pin.search.SteeringSchedule`).
"""

from __future__ import annotations

import numpy as np

from .extend import Edge
from .knots import KnotState


class Tree:
    """Nodes with their incoming edges; positions kept in one array for nearest queries.

    ``open_goal[i]``: the goal-directed descent from node i is still to be tried;
    ``alive[i]``: node i is extended further (not a dead end, not parked); ``score[i]``:
    its connection score [rad]; ``tried[i]``: steering was attempted from it.
    """

    def __init__(self, root: KnotState, score: float, capacity: int = 1024):
        self.n = root.theta.size
        self.theta = np.empty((capacity, self.n))
        self.open_goal = np.zeros(capacity, bool)
        self.alive = np.zeros(capacity, bool)
        self.score = np.zeros(capacity)
        self.tried = np.zeros(capacity, bool)
        self.size = 0
        self.states: list[KnotState] = []
        self.parent: list[int] = []
        self.edges: list[Edge | None] = []
        self.add(root, -1, None, score)

    def add(self, state: KnotState, parent: int, edge: Edge | None, score: float) -> int:
        """Append a node with its connection score [rad]; its index."""
        if self.size == self.theta.shape[0]:
            for key in ("theta", "open_goal", "alive", "score", "tried"):
                old = getattr(self, key)
                setattr(self, key, np.concatenate([old, np.zeros_like(old)]))
        i = self.size
        self.theta[i] = state.theta
        self.open_goal[i] = self.alive[i] = True
        self.score[i], self.tried[i] = score, False
        self.states.append(state)
        self.parent.append(parent)
        self.edges.append(edge)
        self.size += 1
        return i

    def nearest(self, target: np.ndarray, mask: np.ndarray) -> int | None:
        """The node nearest to ``target`` [rad, 2-norm] among those where ``mask`` holds."""
        d = np.sum((self.theta[: self.size] - target) ** 2, axis=1)
        d[~mask[: self.size]] = np.inf
        i = int(np.argmin(d))
        return i if np.isfinite(d[i]) else None

    def path_knots(self, node: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Knots from the root to ``node`` in the tree's (reverse) time."""
        chain = []
        while node >= 0:
            chain.append(node)
            node = self.parent[node]
        chain.reverse()
        root = self.states[chain[0]]
        thetas, ws, accs = [root.theta[None]], [root.w[None]], [root.a[None]]
        for i in chain[1:]:
            edge = self.edges[i]
            thetas.append(edge.theta)
            ws.append(edge.w)
            accs.append(edge.a)
        return np.vstack(thetas), np.vstack(ws), np.vstack(accs)
