"""Drag integrators (docs/model.md#drag-sign): exact relaxation, stiffness, beta != 1, forward Euler."""

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.core.state import Droplets
from steamlab.drag.explicit import ExplicitDrag, ExplicitDragParams
from steamlab.drag.exponential import ExponentialDrag, ExponentialParams

AIR = np.array([0.3, -0.2, 0.1])


def setup(n=64, seed=0, spread=2.0):
    rng = np.random.default_rng(seed)
    g = MacGrid(4, 4, 4, h=0.5)
    u, v, w = (np.full(s, a) for s, a in zip((g.shape_u, g.shape_v, g.shape_w), AIR))
    d = Droplets(n)
    d.n = n
    for a in (d.x, d.y, d.z):
        a[:] = rng.uniform(0, 2.0, n)
    d.vx[:], d.vy[:], d.vz[:] = AIR[:, None] + rng.normal(0, spread, (3, n))
    d.m[:] = 0.01
    return g, d, (u, v, w)


def vel(d):
    return np.stack([d.vx[: d.n], d.vy[: d.n], d.vz[: d.n]]).copy()


def run(law, g, d, air, dt, steps, C_D, beta, gravity=(0.0, 0.0, 0.0)):
    for _ in range(steps):
        law.update(d, g, *air, dt, C_D, beta, gravity)
    return vel(d)


@pytest.mark.parametrize("kdt", [0.5, 2.0, 10.0, 50.0])
def test_exponential_is_exact_for_beta_1(kdt):
    C_D = 0.07
    dt = kdt / C_D
    g, d, air = setup()
    v0 = vel(d)
    steps = 40
    v = run(ExponentialDrag(ExponentialParams()), g, d, air, dt, steps, C_D, 1.0)
    exact = AIR[:, None] + (v0 - AIR[:, None]) * np.exp(-C_D * dt * steps)
    np.testing.assert_allclose(v, exact, rtol=0, atol=1e-12)


def test_exponential_reaches_terminal_velocity():
    C_D, grav = 0.07, (0.0, -0.4, -1.0)
    g, d, air = setup()
    v = run(ExponentialDrag(ExponentialParams()), g, d, air, 10.0, 100, C_D, 1.0, grav)
    terminal = AIR + np.array(grav) / C_D
    np.testing.assert_allclose(v, np.broadcast_to(terminal[:, None], v.shape), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("beta", [1.3, 0.07])
def test_beta_not_1_finite_and_relaxes_monotonically(beta):
    g, d, air = setup()
    d.vx[0], d.vy[0], d.vz[0] = AIR  # exactly at the air velocity: k = 0 or infinity
    law = ExponentialDrag(ExponentialParams())
    rel = np.linalg.norm(vel(d) - AIR[:, None], axis=0)
    for dt in [0.1, 1.0, 10.0, 100.0, 1e4]:
        v = run(law, g, d, air, dt, 3, 0.07, beta)
        assert np.all(np.isfinite(v))
        new = np.linalg.norm(v - AIR[:, None], axis=0)
        assert np.all(new <= rel + 1e-15)
        rel = new
    assert rel[1:].max() < 0.5 * np.linalg.norm(np.array([2.0] * 3))
    if beta < 1:
        np.testing.assert_allclose(rel, 0.0, atol=1e-12)
    # with gravity, at the air velocity, beta < 1 stays finite
    d.vx[0], d.vy[0], d.vz[0] = AIR
    d.vx[1], d.vy[1], d.vz[1] = AIR + 1e-300
    v = run(law, g, d, air, 5.0, 1, 0.07, beta, (0.0, 0.0, -1.0))
    assert np.all(np.isfinite(v))
    if beta < 1:  # k -> infinity: the step ends at the air velocity
        np.testing.assert_allclose(v[:, :2], np.stack([AIR, AIR], axis=1), rtol=0, atol=1e-15)


def _error(law_cls, params, dt, C_D=0.07, beta=1.0, t_end=40.0, grav=(0.0, 0.0, -0.5)):
    g, d, air = setup(n=8, seed=5)
    v0 = vel(d)
    law = law_cls(params)
    steps = int(round(t_end / dt))
    v = run(law, g, d, air, dt, steps, C_D, beta, grav)
    k = C_D
    gv = np.array(grav)[:, None]
    exact = AIR[:, None] + gv / k + (v0 - AIR[:, None] - gv / k) * np.exp(-k * t_end)
    return np.abs(v - exact).max()


def test_explicit_is_first_order():
    errs = [_error(ExplicitDrag, ExplicitDragParams(), dt) for dt in (2.0, 1.0, 0.5, 0.25)]
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 1.8) & (ratios < 2.2)), ratios
    assert _error(ExponentialDrag, ExponentialParams(), 2.0) < 1e-12


def test_exponential_first_order_for_beta_not_1():
    def final(cls, params, dt, t_end=8.0):
        g, d, air = setup(n=8, seed=6)
        return run(cls(params), g, d, air, dt, int(round(t_end / dt)), 0.3, 1.3, (0.0, 0.0, -0.5))

    ref = final(ExplicitDrag, ExplicitDragParams(), 2e-4)
    errs = [np.abs(final(ExponentialDrag, ExponentialParams(), dt) - ref).max() for dt in (0.4, 0.2, 0.1)]
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 1.6) & (ratios < 2.4)), ratios


def test_explicit_refuses_stiff_drag():
    with pytest.raises(ValueError, match=r"C_D.*dt") as e:
        ExplicitDrag(ExplicitDragParams(), dt=30.0, C_D=0.07, beta=1.0)
    assert "drag=exponential" in str(e.value) and "2.1" in str(e.value)
    ExplicitDrag(ExplicitDragParams(), dt=10.0, C_D=0.07, beta=1.0)
    ExplicitDrag(ExplicitDragParams(), dt=30.0, C_D=0.07, beta=1.3)
    ExplicitDrag(ExplicitDragParams(max_kdt=2.0), dt=25.0, C_D=0.07, beta=1.0)
    for bad in (0.0, -1.0, 2.5):
        with pytest.raises(ValueError, match="max_kdt"):
            ExplicitDrag(ExplicitDragParams(max_kdt=bad))


@pytest.mark.parametrize("law", [ExponentialDrag(ExponentialParams()), ExplicitDrag(ExplicitDragParams())])
@pytest.mark.parametrize("beta", [1.0, 1.3, 0.07])
def test_dt_zero_changes_nothing(law, beta):
    g, d, air = setup()
    v0 = vel(d)
    law.update(d, g, *air, 0.0, 0.07, beta, (0.0, 0.0, -9.8))
    assert np.array_equal(vel(d), v0)
