"""Newmark-β time integration (γ = 1/2, β = 1/4, constant average acceleration).

For a linear system ``M a + C v + K q = Q̂ u(t)`` the average-acceleration
Newmark update

    v₁ = v₀ + h/2 (a₀ + a₁),   q₁ = q₀ + h v₀ + h²/4 (a₀ + a₁),

with equilibrium at every step, is exactly the trapezoidal rule on the state
x = (q, v):  x₁ = A_d x₀ + B_d (u₀ + u₁),  A_d = (I − hA/2)⁻¹(I + hA/2),
B_d = (I − hA/2)⁻¹ B h/2. It is second-order accurate and unconditionally stable.

Within a segment of constant M, C, K the recursion is diagonalised
(A_d = V Λ V⁻¹) and each mode runs as a first-order IIR filter
(``scipy.signal.lfilter``), so a segment costs a few microseconds per mode
instead of a Python loop per step. Parameters (health, mass) may change between
segments; the physical state (q, v) carries over.

>>> import numpy as np
>>> m, k = np.eye(1), 4 * np.pi**2 * np.eye(1)          # 1 Hz oscillator
>>> st = State(q=np.ones(1), v=np.zeros(1))
>>> q, st = Stepper(m, 0 * m, k, np.zeros(1), 1e-3).run(st, np.zeros(1001))
>>> round(float(q[-1, 0]), 4)                           # one period later: back at 1
1.0
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

__all__ = ["State", "Stepper"]


@dataclass
class State:
    """Displacements q and velocities v of the 6 DOF (m, rad; m/s, rad/s)."""

    q: np.ndarray
    v: np.ndarray


class Stepper:
    """The Newmark step for constant M, C, K and load shape Q̂, step ``dt`` (s), ready to run."""

    def __init__(self, m: np.ndarray, c: np.ndarray, k: np.ndarray, qhat: np.ndarray, dt: float):
        n = m.shape[0]
        minv = np.linalg.inv(m)
        a = np.block([[np.zeros((n, n)), np.eye(n)], [-minv @ k, -minv @ c]])
        b = np.concatenate([np.zeros(n), minv @ qhat])
        lhs = np.eye(2 * n) - 0.5 * dt * a
        self.n = n
        self.acc_x, self.acc_u = a[n:], b[n:]  # accelerations from the state and the input
        self.ad = np.linalg.solve(lhs, np.eye(2 * n) + 0.5 * dt * a)
        self.bd = np.linalg.solve(lhs, 0.5 * dt * b)
        self.lam, self.vec = np.linalg.eig(self.ad)
        self.modal = bool(np.linalg.cond(self.vec) < 1e8)  # False: repeated modes, defective basis
        if self.modal:
            self.beta = np.linalg.solve(self.vec, self.bd)
            # a real system's modes come in conjugate pairs: run one of each, count it twice
            self.keep = np.flatnonzero(self.lam.imag >= -1e-12 * np.abs(self.lam))
            self.weight = np.where(self.lam[self.keep].imag > 1e-12 * np.abs(self.lam[self.keep]), 2.0, 1.0)

    def acceleration(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """(N, n) accelerations M⁻¹(Q̂u − Cv − Kq) of states ``x`` (N, 2n) under inputs ``u`` (N,)."""
        return x @ self.acc_x.T + u[:, None] * self.acc_u

    def run(self, state: State, u: np.ndarray, full: bool = False) -> tuple[np.ndarray, State]:
        """Integrate ``len(u) - 1`` steps with force Q̂·u; ``u[0]`` belongs to the start state.

        Returns q at steps 1..N, shape (N, n) (``full``: the states (q, v), (N, 2n)), and the
        state after the last step.
        """
        n = self.n
        w = u[:-1] + u[1:]
        if w.size == 0:
            return np.empty((0, 2 * n if full else n)), state
        x0 = np.concatenate([state.q, state.v])
        if self.modal:
            xi0 = np.linalg.solve(self.vec, x0)
            xi = np.empty((self.keep.size, w.size), dtype=complex)
            for row, i in enumerate(self.keep):
                li = self.lam[i]
                xi[row] = lfilter([self.beta[i]], [1.0, -li], w, zi=[li * xi0[i]])[0]
            x = ((self.vec[:, self.keep] * self.weight) @ xi).real.T
        else:
            x = np.empty((w.size, 2 * n))
            xk = x0
            for j, wj in enumerate(w):
                xk = self.ad @ xk + self.bd * wj
                x[j] = xk
        return x if full else x[:, :n], State(q=x[-1, :n].copy(), v=x[-1, n:].copy())
