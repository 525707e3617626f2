"""One screen's accelerometer layout as the fusion uses it: where each sensor is, and the matrices of any
set of them, worked out once per set (until a sensor is added, moved or forgotten).

>>> g = Geometry()
>>> g.learn(("fl", "fr", "dl"), np.array([[2.2, 0.2, 1.5], [2.2, 0.2, -1.5], [-2.2, 0.2, 1.5]]))
['fl', 'fr', 'dl']
>>> g.matrix(("fl", "fr", "dl")).shape, g.matrix(("fl", "fr")), g.levers(("fl", "dl"))
((6, 9), None, (2.2, 1.5))
>>> g.learn(("fl",), np.array([[2.2, 0.2, 1.5]]))   # nothing new
[]
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..physics.rigid_body import design, fusion_matrix, observes_all

__all__ = ["Geometry"]


class Geometry:
    """Sensor positions (m, screen axes) by name, and per set of names: the fusion matrix (None when the set
    cannot observe six motions), the design matrix and the RMS lever arms."""

    def __init__(self) -> None:
        self.positions: dict[str, tuple[float, ...]] = {}
        self._matrices: dict[tuple[str, ...], np.ndarray | None] = {}
        self._designs: dict[tuple[str, ...], np.ndarray] = {}
        self._levers: dict[tuple[str, ...], tuple[float, float]] = {}
        self._misses: dict[tuple[str, ...], np.ndarray] = {}

    def learn(self, names: tuple[str, ...], positions: np.ndarray) -> list[str]:
        """Take the block's positions (N, 3) m; returns the sensors new or moved (their matrices are new)."""
        changed = []
        for name, pos in zip(names, positions):
            p = tuple(pos.tolist())
            if self.positions.get(name) != p:
                self.positions[name] = p
                changed.append(name)
        if changed:
            self._forget()
        return changed

    def drop(self, names: Iterable[str]) -> None:
        """Forget sensors ``names`` (taken off the unit)."""
        gone = [n for n in names if self.positions.pop(n, None) is not None]
        if gone:
            self._forget()

    def matrix(self, use: tuple[str, ...]) -> np.ndarray | None:
        """(6, 3N): the fusion matrix of sensors ``use`` (their readings stacked in that order), None when they
        cannot see six motions."""
        key = tuple(sorted(use))
        if key not in self._matrices:
            pos = np.array([self.positions[n] for n in key]).reshape(-1, 3)
            self._matrices[key] = fusion_matrix(pos) if observes_all(pos) else None
        f = self._matrices[key]
        if f is None or key == use:
            return f
        order = np.concatenate([3 * key.index(n) + np.arange(3) for n in use])  # columns in the order of use
        return f[:, order]

    def design(self, use: tuple[str, ...]) -> np.ndarray:
        """(3N, 6): what sensors ``use`` (in that order) read of the centroid motion."""
        d = self._designs.get(use)
        if d is None:
            d = self._designs[use] = design(np.array([self.positions[n] for n in use]))
        return d

    def levers(self, use: tuple[str, ...]) -> tuple[float, float]:
        """The RMS lever arms of sensors ``use`` in x and in z (m)."""
        got = self._levers.get(use)
        if got is None:
            pos = np.array([self.positions[n] for n in use])
            got = self._levers[use] = (float(np.sqrt(np.mean(pos[:, 0] ** 2))), float(np.sqrt(np.mean(pos[:, 2] ** 2))))
        return got

    def miss_basis(self, use: tuple[str, ...]) -> np.ndarray:
        """(3N, 3N − 6) orthonormal: the readings of sensors ``use`` (which observe six motions) that no rigid
        motion makes; its transpose takes stacked readings to their miss of one rigid motion."""
        q = self._misses.get(use)
        if q is None:
            f = self.matrix(use)
            assert f is not None, "miss_basis of sensors that cannot observe six motions"
            w, v = np.linalg.eigh(np.eye(3 * len(use)) - self.design(use) @ f)  # a projection: 0s and 1s
            q = self._misses[use] = v[:, w > 0.5]
        return q

    def _forget(self) -> None:
        for cache in (self._matrices, self._designs, self._levers, self._misses):
            cache.clear()
