"""Batched, bounded Gauss-Newton for the model fit of :mod:`monitor.diagnosis.estimator`.

Each hypothesis (the healthy screen, or a fault in one group) has parameters
(h, μ, Re c, Im c): health 0 < h ≤ 1, material-mass factor μ and the complex
force scale c. All hypotheses are iterated at once with batched solves; a step
that does not lower χ² is halved (at most six times), h and μ are clipped to
their bounds. The model's response is a :class:`Response`: the nominal screen's
(:class:`Linearised`), or a commissioned screen's
(:class:`monitor.diagnosis.calibration.Transferred`). Each hypothesis (row) has
its own measured amplitudes, weights and model, so the rows of many windows (of
many screens) iterate together; a row's result does not depend on the others.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

__all__ = ["H_MIN", "MU_RANGE", "Linearised", "Response", "GaussNewton", "chi2_best_scale"]

Solved = tuple[np.ndarray, ...]  # what a response keeps of one evaluation (arrays, leading axis n)

H_MIN = 0.05  # lowest health fitted
MU_RANGE = (0.5, 1.6)  # material-mass factors fitted
HALVINGS = 0.5 ** np.arange(1, 6)  # the line search's fractions of a step that did not improve χ²


def chi2_best_scale(z: np.ndarray, w: np.ndarray, g: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """χ² and best complex scale c for each model response in ``g`` (..., 6) of ``z`` (..., 6); w = 1/v."""
    zz = np.sum(np.abs(z) ** 2 * w, axis=-1)
    gz = np.sum(np.conj(g) * z * w, axis=-1)
    gg = np.sum(np.abs(g) ** 2 * w, axis=-1)
    return 2.0 * (zz - np.abs(gz) ** 2 / gg), gz / gg


@dataclass(frozen=True)
class Linearised:
    """The dynamic stiffness of each hypothesis, D = d0 + h·dd_h + μ·dd_mu, and the load −i·Q̂."""

    d0: np.ndarray  # (n, 6, 6)
    dd_h: np.ndarray  # (n, 6, 6)
    dd_mu: np.ndarray  # (n, 6, 6)
    rhs: np.ndarray  # (n, 6, 1)

    def evaluate(self, h: np.ndarray, mu: np.ndarray) -> tuple[Solved, np.ndarray]:
        """(D,) and the responses G = D⁻¹(−i·Q̂) at health ``h`` and mass factor ``mu`` (n,)."""
        d = self.d0 + h[:, None, None] * self.dd_h + mu[:, None, None] * self.dd_mu
        return (d,), np.linalg.solve(d, self.rhs)[..., 0]

    def jacobian(self, solved: Solved, g: np.ndarray) -> np.ndarray:
        """(n, 6, 2): dG/dh, dG/dμ = −D⁻¹ (∂D) G."""
        return np.linalg.solve(solved[0], -np.stack([(self.dd_h @ g[..., None])[..., 0],
                                                     (self.dd_mu @ g[..., None])[..., 0]], axis=-1))

    def take(self, rows: np.ndarray) -> Linearised:
        """The hypotheses ``rows`` (indices, repeats allowed)."""
        return Linearised(self.d0[rows], self.dd_h[rows], self.dd_mu[rows], self.rhs[rows])

    @staticmethod
    def concat(parts: Sequence[Linearised]) -> Linearised:
        """The hypotheses of several (of several windows) as one."""
        return Linearised(*(np.concatenate([getattr(p, f) for p in parts]) for f in ("d0", "dd_h", "dd_mu", "rhs")))


class Response(Protocol):
    """What the Gauss-Newton iterate needs of a model: responses and their derivatives in (h, μ)."""

    def evaluate(self, h: np.ndarray, mu: np.ndarray) -> tuple[Solved, np.ndarray]: ...

    def jacobian(self, solved: Solved, g: np.ndarray) -> np.ndarray: ...

    def take(self, rows: np.ndarray) -> Response: ...


class GaussNewton:
    """The iterate of :meth:`~monitor.diagnosis.estimator.ModelEstimator._refine`: bounded Gauss-Newton with step
    halving; ``z`` and ``w`` are each row's amplitudes and weights (n, 6)."""

    def __init__(self, lin: Response, z: np.ndarray, w: np.ndarray, h: np.ndarray, mu: np.ndarray,
                 free: np.ndarray, mu_range: tuple[float, float] = MU_RANGE):
        self.lin, self.z, self.free = lin, z, free
        self.LO, self.HI = np.array([H_MIN, mu_range[0]]), np.array([1.0, mu_range[1]])
        self.sw = np.sqrt(2.0 * w)
        self.h, self.mu = h, np.clip(mu, *mu_range)
        self.d, self.g = lin.evaluate(self.h, self.mu)
        _, self.c = chi2_best_scale(z, w, self.g)
        self.chi = self._chi(self.c, self.g, slice(None))
        n = len(h)
        self.jtj = np.tile(np.eye(4), (n, 1, 1))
        self.done = np.zeros(n, bool)  # converged, or no step improves χ²

    def _chi(self, c: np.ndarray, g: np.ndarray, rows: np.ndarray | slice) -> np.ndarray:
        return np.sum(np.abs(self.sw[rows] * (self.z[rows] - c[:, None] * g)) ** 2, axis=1)

    def step(self) -> np.ndarray | None:
        """The Gauss-Newton step (n, 4), or None once every hypothesis has converged."""
        lin, c, g, sw = self.lin, self.c, self.g, self.sw
        cols = np.empty((len(g), 6, 4), complex)
        cols[..., :2] = c[:, None, None] * lin.jacobian(self.d, g)
        cols[..., 2], cols[..., 3] = g, 1j * g
        cols[~self.free, :, 0] = 0.0
        jc = cols * -sw[..., None]
        jac = np.concatenate([jc.real, jc.imag], axis=1)  # (n, 12, 4)
        e = sw * (self.z - c[:, None] * g)
        res = np.concatenate([e.real, e.imag], axis=1)
        jt = jac.transpose(0, 2, 1)
        self.jtj = jt @ jac
        self.jtj[~self.free, 0, 0] = 1.0
        step = np.linalg.solve(self.jtj, -(jt @ res[..., None]))[..., 0]
        # a parameter held at a bound by a step pushing outward stays there
        x = np.stack([self.h, self.mu], axis=1)
        step[:, :2] *= ~(((x >= self.HI) & (step[:, :2] > 0)) | ((x <= self.LO) & (step[:, :2] < 0)))
        self.done |= np.all(np.abs(step[:, :2]) < 1e-5, axis=1)
        if self.done.all():
            return None
        step[self.done] = 0.0
        return step

    def line_search(self, step: np.ndarray) -> None:
        """Step halving: χ² never rises, h and μ stay in bounds. Each hypothesis takes the first of
        its step, ½, ¼ … 1/32 of it that does not raise its χ² (else stays); the full steps are
        tried at once, then all the halvings of those they did not improve, in one more batch."""
        x = np.stack([self.h, self.mu], axis=1)
        x1, c1, d1, g1, chi1 = self._trial(self.lin, x, self.c, step, slice(None))
        ok = chi1 <= self.chi + 1e-9
        if ok.all():  # the common case: every full step improves
            self.h, self.mu, self.c, self.chi, self.d, self.g = x1[:, 0], x1[:, 1], c1, chi1, d1, g1
            return
        rows = np.flatnonzero(~ok)  # the full step did not improve these: their halvings, at once
        r = np.repeat(rows, len(HALVINGS))
        x2, c2, d2, g2, chi2 = self._trial(self.lin.take(r), x[r], self.c[r],
                                           (step[rows][:, None, :] * HALVINGS[:, None]).reshape(-1, 4), r)
        ok2 = (chi2 <= self.chi[r] + 1e-9).reshape(len(rows), len(HALVINGS))
        hit = ok2.any(axis=1)
        won = (np.arange(len(rows)) * len(HALVINGS) + np.argmax(ok2, axis=1))[hit]
        at = rows[hit]
        pick = np.flatnonzero(ok)
        h, mu = np.where(ok, x1[:, 0], self.h), np.where(ok, x1[:, 1], self.mu)
        c, chi = np.where(ok, c1, self.c), np.where(ok, chi1, self.chi)
        g = np.where(ok[:, None], g1, self.g)
        d = [a.copy() for a in self.d]
        for a, a1, a2 in zip(d, d1, d2):
            a[pick], a[at] = a1[pick], a2[won]
        h[at], mu[at], c[at], chi[at], g[at] = x2[won, 0], x2[won, 1], c2[won], chi2[won], g2[won]
        self.h, self.mu, self.c, self.chi, self.g, self.d = h, mu, c, chi, g, tuple(d)
        self.done[rows[~hit]] = True  # no step lowers χ²

    def _trial(self, lin: Response, x: np.ndarray, c: np.ndarray, step: np.ndarray, rows: np.ndarray | slice) -> tuple[
            np.ndarray, np.ndarray, Solved, np.ndarray, np.ndarray]:
        """(h, μ), c, the solved response, G and χ² after ``step`` from ``x``, ``c`` of rows ``rows`` (h, μ kept
        in bounds)."""
        x1 = np.minimum(np.maximum(x + step[:, :2], self.LO), self.HI)
        c1 = c + step[:, 2] + 1j * step[:, 3]
        d1, g1 = lin.evaluate(x1[:, 0], x1[:, 1])
        return x1, c1, d1, g1, self._chi(c1, g1, rows)
