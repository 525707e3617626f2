"""The Gauss-Newton line search against its definition, hypothesis by hypothesis.

Each hypothesis takes the first of its full step, ½, ¼ … 1/32 of it (h and μ clipped to their bounds)
that does not raise its own χ², else stays where it was and is marked done. The batched search is
checked against that rule evaluated one hypothesis and one fraction at a time, on the nominal model's
response and on a commissioned (as-built) screen's, from starts at the bounds, with steps too large
for any fraction, and for no hypothesis or one.
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

from monitor.diagnosis.as_built import Window, calibrate
from monitor.diagnosis.estimator import FitRequest, ModelEstimator
from monitor.diagnosis.gauss_newton import H_MIN, MU_RANGE, GaussNewton
from monitor.physics.asbuilt import AsBuiltModel, draw
from monitor.physics.model import ScreenModel

FRACTIONS = [1.0, 0.5, 0.25, 0.125, 0.0625, 0.03125]


def _commissioned(est: ModelEstimator, omega: float, rng: np.random.Generator):
    screen, windows = AsBuiltModel(tolerances=draw(3)), []
    for _ in range(20):
        mu, om = rng.uniform(0.85, 1.15), omega * rng.uniform(0.98, 1.02)
        v = np.full(6, 1e-16)
        noise = np.sqrt(v / 2) * (rng.normal(size=6) + 1j * rng.normal(size=6))
        windows.append(Window(screen.harmonic({}, mu, om) + noise, v, om))
    return calibrate(est, windows)[0]


def _expected(gn: GaussNewton, i: int, step: np.ndarray) -> tuple[float, float, complex, float] | None:
    """Hypothesis ``i`` after the search by the rule, one fraction at a time (None: it stays)."""
    one = gn.lin.take(np.array([i]))
    for f in FRACTIONS:
        x = np.clip(np.array([gn.h[i], gn.mu[i]]) + f * step[:2], gn.LO, gn.HI)
        c = gn.c[i] + f * (step[2] + 1j * step[3])
        chi = float(gn._chi(np.array([c]), one.evaluate(x[:1], x[1:])[1], np.array([i]))[0])
        if chi <= gn.chi[i] + 1e-9:
            return float(x[0]), float(x[1]), complex(c), chi
    return None


@pytest.mark.parametrize("commissioned", [False, True])
def test_every_hypothesis_takes_the_first_fraction_of_its_step_that_does_not_raise_its_chi2(commissioned):
    model = ScreenModel()
    est, omega, rng = ModelEstimator(model), model.params.omega_rad_s, np.random.default_rng(7)
    cal = _commissioned(est, omega, rng) if commissioned else None
    mu_range = MU_RANGE if cal is None else cal.mu_range
    z, w = 0.9 * model.harmonic({"B": 0.7}, 1.1), np.full(6, 1e15)
    kinds = {"halved": 0, "stays": 0, "full": 0}
    for trial in range(40):
        n = [0, 1, 5, 5][trial % 4]
        groups = rng.integers(0, 4, n)
        h = rng.choice([H_MIN, 0.5, 1.0], n)  # at the bounds, and between
        mu = rng.choice([mu_range[0], 1.0, mu_range[1]], n)
        gn = GaussNewton(est.response(groups, omega, cal), np.broadcast_to(z, (n, 6)), np.broadcast_to(w, (n, 6)),
                         h, mu, rng.random(n) < 0.8, mu_range)
        step = rng.normal(size=(n, 4)) * np.array([1.0, 1.0, 1e-3, 1e-3]) * 10 ** rng.uniform(-3, 3)
        before = copy.deepcopy(gn)
        gn.line_search(step.copy())
        for i in range(n):
            want = _expected(before, i, step[i])
            if want is None:
                kinds["stays"] += 1
                got = (gn.h[i], gn.mu[i], gn.c[i], gn.chi[i])
                assert got == (before.h[i], before.mu[i], before.c[i], before.chi[i]) and gn.done[i]
            else:
                kinds["full" if want[2] == before.c[i] + step[i, 2] + 1j * step[i, 3] else "halved"] += 1
                assert (gn.h[i], gn.mu[i], gn.c[i]) == want[:3] and gn.chi[i] == pytest.approx(want[3], rel=1e-12)
                assert gn.done[i] == before.done[i]
            solved, g = gn.lin.take(np.array([i])).evaluate(gn.h[i:i + 1], gn.mu[i:i + 1])
            assert np.allclose(gn.g[i], g[0]) and all(np.allclose(a[i], b[0]) for a, b in zip(gn.d, solved))
    assert min(kinds.values()) > 0, kinds  # every branch was taken


def test_many_windows_fitted_together_are_each_fitted_as_alone():
    """``fit_many`` over windows of many screens (faulty, healthy, a degenerate one, a commissioned one, one
    with no previous fit) gives each window's ``fit`` bit for bit, None where the fit fails."""
    model = ScreenModel()
    est, omega, rng = ModelEstimator(model), model.params.omega_rad_s, np.random.default_rng(11)
    requests = []
    for i in range(60):
        om = omega * (1 + 0.003 * rng.standard_normal())
        fault = {"ABCD"[i % 4]: rng.uniform(0.3, 1.0)} if i % 3 else {}
        z = 0.9 * np.exp(0.3j) * model.harmonic(fault, rng.uniform(0.8, 1.2))
        var = (1e-4 * np.abs(z).max()) ** 2 * (1 + rng.random(6))
        z = z + np.sqrt(var / 2) * (rng.normal(size=6) + 1j * rng.normal(size=6))
        prior = est.fit(z, var, om)
        requests.append(FitRequest(z * (1 + 1e-2 * rng.standard_normal(6)), var, om, prior))
    cal = _commissioned(est, omega, rng)
    requests[7] = FitRequest(np.zeros(6, complex), np.full(6, 1e-300), omega, requests[7].prior)  # no motion
    requests[9] = replace(requests[9], prior=None)  # the coarse start
    requests[11] = replace(requests[11], cal=cal, prior=est.fit(requests[11].z, requests[11].var, omega, cal=cal))

    def alone(r):
        try:
            return est.fit(r.z, r.var, r.omega, r.prior, r.cal)
        except np.linalg.LinAlgError:
            return None

    sound = requests[:7] + requests[8:]  # in one iterate (a window that fails sends its round one by one)
    got, want = est.fit_many(sound), [alone(r) for r in sound]
    assert got == want  # dataclass equality: every float equal
    assert all(got) and len({g.group for g in got}) == 4
    with_bad = est.fit_many(requests)
    assert with_bad[7] is None and alone(requests[7]) is None and with_bad[:7] + with_bad[8:] == want
