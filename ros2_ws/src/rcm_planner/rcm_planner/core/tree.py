"""A search tree in joint space for the planners (search.py)."""

from __future__ import annotations

import numpy as np


class Tree:
    """A search tree in joint space, stored in growing arrays for vectorised nearest-neighbour
    queries."""

    def __init__(self, root: np.ndarray, capacity: int = 1024):
        self.q = np.empty((capacity, root.size))
        self.parent = np.empty(capacity, dtype=np.int64)
        self.cost = np.empty(capacity)
        self.children: list[set[int]] = []
        self.size = 0
        self.add(root, -1, 0.0)

    def add(self, q: np.ndarray, parent: int, cost: float) -> int:
        if self.size == len(self.q):
            grow = len(self.q)
            self.q = np.vstack([self.q, np.empty_like(self.q[:grow])])
            self.parent = np.concatenate([self.parent, np.empty(grow, dtype=np.int64)])
            self.cost = np.concatenate([self.cost, np.empty(grow)])
        index = self.size
        self.q[index], self.parent[index], self.cost[index] = q, parent, cost
        self.children.append(set())
        if parent >= 0:
            self.children[parent].add(index)
        self.size += 1
        return index

    def distances(self, q: np.ndarray) -> np.ndarray:
        return np.linalg.norm(self.q[: self.size] - q, axis=1)

    def nearest(self, q: np.ndarray) -> int:
        return int(np.argmin(self.distances(q)))

    def near(self, q: np.ndarray, radius: float) -> np.ndarray:
        return np.flatnonzero(self.distances(q) <= radius)

    def reparent(self, index: int, parent: int, cost: float) -> None:
        self.children[self.parent[index]].discard(index)
        self.parent[index] = parent
        self.children[parent].add(index)
        shift = cost - self.cost[index]
        stack = [index]
        while stack:  # the whole subtree's cost-to-come moves by the same amount
            node = stack.pop()
            self.cost[node] += shift
            stack.extend(self.children[node])

    def path_to(self, index: int) -> np.ndarray:
        indices = []
        while index >= 0:
            indices.append(index)
            index = int(self.parent[index])
        return self.q[indices[::-1]].copy()
