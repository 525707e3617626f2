"""Newmark-β: identical to the textbook step, second order, converges to the harmonic solution."""

import numpy as np
import pytest

from monitor.physics.newmark import State, Stepper


def textbook_newmark(m, c, k, qhat, q0, v0, u, dt, beta=0.25, gamma=0.5):
    """Newmark-β as written in textbooks (Chopra), one step at a time."""
    a0 = np.linalg.solve(m, qhat * u[0] - c @ v0 - k @ q0)
    keff = k + gamma / (beta * dt) * c + m / (beta * dt**2)
    q, v, a = q0.copy(), v0.copy(), a0
    out = []
    for un in u[1:]:
        rhs = (qhat * un + m @ (q / (beta * dt**2) + v / (beta * dt) + (0.5 / beta - 1) * a)
               + c @ (gamma / (beta * dt) * q + (gamma / beta - 1) * v + dt * (gamma / (2 * beta) - 1) * a))
        qn = np.linalg.solve(keff, rhs)
        an = (qn - q) / (beta * dt**2) - v / (beta * dt) - (0.5 / beta - 1) * a
        vn = v + dt * ((1 - gamma) * a + gamma * an)
        q, v, a = qn, vn, an
        out.append(q)
    return np.array(out)


def _matrices(model, health=None):
    m = model.mass_matrix()
    k = model.stiffness_matrix(health)
    return m, model.damping_matrix(m, k), k, model.force_vector()


def test_fast_stepper_equals_textbook_newmark(model):
    m, c, k, qhat = _matrices(model, {"B": 0.5})
    dt = 2.5e-4
    u = np.sin(model.params.omega_rad_s * dt * np.arange(801))
    q0, v0 = np.full(6, 1e-4), np.zeros(6)
    fast, _ = Stepper(m, c, k, qhat, dt).run(State(q0, v0), u)
    ref = textbook_newmark(m, c, k, qhat, q0, v0, u, dt)
    assert np.max(np.abs(fast - ref)) < 1e-9 * np.max(np.abs(ref))


def _steady_error(model, dt, periods=3):
    """Start on the exact harmonic solution, integrate, compare with it."""
    m, c, k, qhat = _matrices(model, {"C": 0.6})
    w = model.params.omega_rad_s
    y = model.harmonic({"C": 0.6})
    n = int(round(periods * 2 * np.pi / w / dt))
    t = dt * np.arange(n + 1)
    q, _ = Stepper(m, c, k, qhat, dt).run(State(y.real, (1j * w * y).real), np.sin(w * t))
    exact = (y[None, :] * np.exp(1j * w * t[1:, None])).real
    return np.max(np.abs(q[:, 0] - exact[:, 0])) / abs(y[0])


def test_second_order_convergence(model):
    errs = [_steady_error(model, dt) for dt in (1e-3, 5e-4, 2.5e-4)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 1.8) & (orders < 2.2)), orders


def test_steady_state_amplitude_matches_harmonic(model):
    """From rest, after the start transient: amplitude within 0.1 % of 2|Y| at dt = 0.25 ms."""
    m, c, k, qhat = _matrices(model, {"B": 0.65})
    w, dt = model.params.omega_rad_s, 2.5e-4
    t = dt * np.arange(int(30 / dt) + 1)
    q, _ = Stepper(m, c, k, qhat, dt).run(State(np.zeros(6), np.zeros(6)), np.sin(w * t))
    tail = q[-int(2 / dt):]
    y = model.harmonic({"B": 0.65})
    for ch in range(6):  # least-squares fit at the drive frequency: amplitude of the steady part
        tt = t[-int(2 / dt):]
        basis = np.stack([np.cos(w * tt), np.sin(w * tt)], axis=1)
        coef, *_ = np.linalg.lstsq(basis, tail[:, ch], rcond=None)
        assert np.hypot(*coef) == pytest.approx(abs(y[ch]), rel=1e-3)
