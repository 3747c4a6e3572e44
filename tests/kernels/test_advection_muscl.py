"""advection=muscl: conservation, bounds, constants, convergence and the sub-step rule."""

from __future__ import annotations

import numpy as np
import pytest

from steamlab.advection.muscl import Muscl, MusclParams
from steamlab.core.grid import MacGrid
from steamlab.pressure.fft import FftParams, FftSolver


def flow(g, seed=0, closed_top=False):
    rng = np.random.default_rng(seed)
    u, v, w = (rng.standard_normal(g.zeros(loc).shape) for loc in "uvw")
    FftSolver(FftParams(), grid=g).project(g, u, v, w, 0.1, 1.0, np.zeros(g.shape))
    if closed_top:
        w[-1] = 0.0
    return u, v, w


def test_mass_is_conserved_to_round_off_when_nothing_leaves():
    g = MacGrid(16, 12, 20)
    u, v, w = flow(g, closed_top=True)
    q = np.random.default_rng(1).random(g.shape)
    out = np.empty_like(q)
    Muscl(MusclParams(), grid=g).advect_scalar(g, q, u, v, w, 0.7, out)
    assert abs(out.sum() - q.sum()) < 1e-12 * q.sum()


def test_constant_stays_constant_in_a_divergence_free_flow_and_no_new_extrema():
    g = MacGrid(16, 12, 20)
    u, v, w = flow(g, seed=2)
    a, out = Muscl(MusclParams(), grid=g), np.empty(g.shape)
    a.advect_scalar(g, np.full(g.shape, 2.5), u, v, w, 0.7, out)
    np.testing.assert_allclose(out, 2.5, atol=1e-12)
    q = np.random.default_rng(3).random(g.shape)
    a.advect_scalar(g, q, u, v, w, 0.7, out)
    assert q.min() - 1e-12 <= out.min() and out.max() <= q.max() + 1e-12
    a.advect_scalar(g, q, u, v, w, 0.0, out)
    assert np.array_equal(out, q)


def test_second_order_away_from_extrema_and_substep_rule():
    errs = []
    for n in (64, 128, 256):
        g = MacGrid(n, 1, 2, h=1.0 / n)
        x = g.centres("x")
        q = np.broadcast_to(np.exp(-0.5 * ((x - 0.3) / 0.05) ** 2), g.shape).copy()
        u, v, w = np.ones(g.shape_u), np.zeros(g.shape_v), np.zeros(g.shape_w)
        u[:, :, 0] = u[:, :, -1] = 0.0
        a = Muscl(MusclParams(cfl=0.5, max_substeps=1000), grid=g)
        out = np.empty_like(q)
        a.advect_scalar(g, q, u, v, w, 0.4, out)  # one call, sub-stepped internally
        assert a.substeps(g, u, v, w, 0.4) == int(np.ceil(0.4 * n / 0.5))
        errs.append(np.abs(out[0, 0] - np.exp(-0.5 * ((x - 0.7) / 0.05) ** 2)).mean())
    order = np.log2(errs[0] / errs[-1]) / 2
    assert 1.5 < order < 2.6, (errs, order)


def test_too_many_substeps_are_refused_with_the_rule():
    g = MacGrid(8, 8, 8)
    u, v, w = (np.full(g.zeros(loc).shape, 10.0) for loc in "uvw")
    with pytest.raises(ValueError, match="advection.max_substeps"):
        Muscl(MusclParams(max_substeps=4), grid=g).advect_scalar(g, np.ones(g.shape), u, v, w, 1.0, np.empty(g.shape))


def test_a_wall_top_carries_no_flux_whatever_w_it_is_given():
    """Issue 16: the top face took the top cell's value whatever the top's kind.  A projected velocity
    has w = 0 at a wall top, so the test gives a velocity that is not projected (as a prescribed,
    kinematic one may be): in a closed box the total is kept to round-off, and only the top face's w
    is what makes it leave when the top is open."""
    closed, opened = MacGrid(10, 8, 12, sides="wall", top="wall"), MacGrid(10, 8, 12, sides="wall", top="open")
    rng = np.random.default_rng(4)
    u, v, w = (rng.standard_normal(closed.zeros(loc).shape) for loc in "uvw")
    w[-1] = np.abs(w[-1]) + 0.5  # outward at every top face
    q = rng.random(closed.shape) + 1.0
    for g, leaves in ((closed, False), (opened, True)):
        out = np.empty_like(q)
        Muscl(MusclParams(), grid=g).advect_scalar(g, q, u, v, w, 0.3, out)
        change = (out.sum() - q.sum()) / q.sum()
        assert (change < -1e-3) if leaves else (abs(change) < 1e-13), (g.top, change)


# ---- advection.velocity and advection.velocity_pressure (every plugin; steamlab/advection/velocity.py)

PLUGINS = ("muscl", "semi_lagrangian", "maccormack", "bfecc")


@pytest.mark.parametrize("name", PLUGINS)
def test_velocity_choices_are_validated_by_name(name):
    from steamlab.core.registry import build

    g = MacGrid(6, 5, 7)
    with pytest.raises(ValueError, match=r"advection.velocity='quick' is not supported; allowed: semi_lagrangian"):
        build("advection", {"name": name, "velocity": "quick"}, grid=g)
    with pytest.raises(ValueError, match=r"advection.velocity_pressure='midpoint' .* arrival, trapezoidal"):
        build("advection", {"name": name, "velocity_pressure": "midpoint"}, grid=g)


def test_muscl_default_velocity_is_the_linear_rk2_back_trace_bit_for_bit():
    """The default run's velocity advection: advect_linear with the RK2 back-trace, as before the option."""
    from steamlab.kernels.backtrace import OFF_U, OFF_V, OFF_W, advect_linear
    from steamlab.kernels.interp import periodic_mask

    for sides in ("wall", "periodic", "open"):
        g = MacGrid(9, 7, 8, h=0.5, sides=sides)
        u, v, w = flow(g, seed=5)
        got = [np.empty_like(a) for a in (u, v, w)]
        Muscl(MusclParams(), grid=g).advect_velocity(g, u, v, w, 0.9, *got)
        for q, off, out in zip((u, v, w), (OFF_U, OFF_V, OFF_W), got):
            ref = np.empty_like(q)
            advect_linear(q, *off, u, v, w, 0.9 / g.h, 9.0, 7.0, 8.0, 1, ref, periodic_mask(g.codes))
            assert np.array_equal(out, ref), sides


@pytest.mark.parametrize("velocity", ["semi_lagrangian", "maccormack", "bfecc"])
def test_each_velocity_scheme_is_the_plugin_of_that_name(velocity):
    """One copy of each scheme: muscl's velocity=X advects the velocity as advection=X does."""
    from steamlab.core.registry import build

    g = MacGrid(9, 7, 8, sides="periodic", top="wall")
    u, v, w = flow(g, seed=6)
    a = [np.empty_like(x) for x in (u, v, w)]
    b = [np.empty_like(x) for x in (u, v, w)]
    build("advection", {"name": "muscl", "velocity": velocity}, grid=g).advect_velocity(g, u, v, w, 0.8, *a)
    build("advection", {"name": velocity}, grid=g).advect_velocity(g, u, v, w, 0.8, *b)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


def test_trapezoidal_pressure_adds_half_the_lagged_impulse_at_both_ends():
    """Zero velocity: nothing moves, so the half impulse taken off at the departure point is given
    back at the arrival exactly (out = u); a uniform velocity along a periodic x carries u - c G p
    by whole cells, so out = shift(u - c G p) + c G p, c = dt / (2 rho)."""
    from steamlab.core.registry import build
    from steamlab.kernels.mac import subtract_gradient_bc

    g = MacGrid(8, 3, 6, h=0.5, sides="periodic", top="wall")
    rng = np.random.default_rng(8)
    p = rng.standard_normal(g.shape)
    adv = build("advection", {"name": "muscl", "velocity_pressure": "trapezoidal"}, grid=g)
    assert adv.uses_pressure
    zero = [np.zeros(g.zeros(loc).shape) for loc in "uvw"]
    out = [np.full(z.shape, np.nan) for z in zero]
    adv.advect_velocity(g, *zero, 0.7, *out, pressure=p, rho=1.3)
    for o in out:
        assert not o.any()
    u, v, w = np.full(g.shape_u, 2.0), np.zeros(g.shape_v), np.zeros(g.shape_w)
    dt = 0.25  # 2 dt / h = 1 cell to the right: a linear back-trace lands on the samples
    adv.advect_velocity(g, u, v, w, dt, *out, pressure=p, rho=1.3)
    c = 0.5 * dt / (1.3 * g.h)
    shifted = [u.copy(), v.copy(), w.copy()]
    subtract_gradient_bc(*shifted, p, c, *g.codes)
    expect = [np.roll(shifted[0][:, :, :-1], 1, axis=2), np.roll(shifted[1], 1, axis=2), np.roll(shifted[2], 1, axis=2)]
    expect[0] = np.concatenate([expect[0], expect[0][:, :, :1]], axis=2)
    subtract_gradient_bc(*expect, p, -c, *g.codes)
    for o, e in zip(out, expect):
        np.testing.assert_allclose(o, e, rtol=0, atol=1e-13)
    arrival = [np.empty_like(x) for x in (u, v, w)]
    adv.advect_velocity(g, u, v, w, dt, *arrival)  # without a pressure: the arrival rule
    ref = [np.empty_like(x) for x in (u, v, w)]
    Muscl(MusclParams(), grid=g).advect_velocity(g, u, v, w, dt, *ref)
    for x, y in zip(arrival, ref):
        assert np.array_equal(x, y)


def test_trapezoidal_pressure_is_refused_with_solids():
    from steamlab.core.registry import build

    with pytest.raises(ValueError, match="velocity_pressure=trapezoidal does not honour solid obstacles"):
        build("advection", {"name": "muscl", "velocity_pressure": "trapezoidal"}, grid=MacGrid(6, 5, 7), solids=1)
