"""Semi-Lagrangian advection and the monotone cubic interpolant, against independent answers."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.ndimage import map_coordinates

from steamlab.advection.semi_lagrangian import SemiLagrangian, SemiLagrangianParams
from steamlab.core.grid import MacGrid
from steamlab.kernels.cubic import monotone_cubic, sample_monotone_cubic

INTERPS = ("linear", "monotone_cubic")
BACKTRACES = ("euler", "rk2")
OFFSETS = {"c": (0.5, 0.5, 0.5), "u": (0.0, 0.5, 0.5), "v": (0.5, 0.0, 0.5), "w": (0.5, 0.5, 0.0)}


def advector(interpolation="linear", backtrace="rk2"):
    return SemiLagrangian(SemiLagrangianParams(interpolation=interpolation, backtrace=backtrace))


def random_velocity(grid, rng, scale):
    return (
        scale * rng.standard_normal(grid.shape_u),
        scale * rng.standard_normal(grid.shape_v),
        scale * rng.standard_normal(grid.shape_w),
    )


def bits(a):
    return np.ascontiguousarray(a).view(np.uint64)


# ---------------------------------------------------------------- numpy twin


def twin_sample(a, off, x, y, z, h):
    """Trilinear value of a (samples at offsets off, in cells) at physical points, clamped at the edges."""
    coords = np.array([z / h - off[2], y / h - off[1], x / h - off[0]])
    return map_coordinates(a, coords, order=1, mode="nearest")


def twin_linear(grid, a, loc, u, v, w, dt, backtrace):
    """Plain-numpy semi-Lagrangian step (linear interpolation) of the quantity a living at loc."""
    h = grid.h
    off = OFFSETS[loc]
    k, j, i = np.meshgrid(*(np.arange(n) for n in a.shape), indexing="ij")
    x, y, z = (i + off[0]) * h, (j + off[1]) * h, (k + off[2]) * h

    def vel(px, py, pz):
        return (
            twin_sample(u, OFFSETS["u"], px, py, pz, h),
            twin_sample(v, OFFSETS["v"], px, py, pz, h),
            twin_sample(w, OFFSETS["w"], px, py, pz, h),
        )

    vx, vy, vz = vel(x, y, z)
    if backtrace == "rk2":
        vx, vy, vz = vel(x - 0.5 * dt * vx, y - 0.5 * dt * vy, z - 0.5 * dt * vz)
    lx, ly, lz = grid.extent
    xd = np.clip(x - dt * vx, 0.0, lx)
    yd = np.clip(y - dt * vy, 0.0, ly)
    zd = np.clip(z - dt * vz, 0.0, lz)
    return twin_sample(a, off, xd, yd, zd, h)


@pytest.mark.parametrize("backtrace", BACKTRACES)
def test_linear_scalar_matches_numpy_twin(backtrace):
    grid = MacGrid(7, 6, 5, h=0.25)
    rng = np.random.default_rng(1)
    q = rng.random(grid.shape)
    u, v, w = random_velocity(grid, rng, 1.0)
    dt = 0.3  # displacements up to ~3 cells: many back-traces leave the box and are clipped
    out = np.full(grid.shape, np.nan)
    advector("linear", backtrace).advect_scalar(grid, q, u, v, w, dt, out)
    np.testing.assert_allclose(out, twin_linear(grid, q, "c", u, v, w, dt, backtrace), rtol=0, atol=1e-12)


@pytest.mark.parametrize("backtrace", BACKTRACES)
def test_linear_velocity_matches_numpy_twin(backtrace):
    grid = MacGrid(6, 5, 4, h=0.5)
    rng = np.random.default_rng(2)
    u, v, w = random_velocity(grid, rng, 1.0)
    dt = 0.4
    outs = [np.full(s, np.nan) for s in (grid.shape_u, grid.shape_v, grid.shape_w)]
    advector("linear", backtrace).advect_velocity(grid, u, v, w, dt, *outs)
    for out, a, loc in zip(outs, (u, v, w), "uvw"):
        np.testing.assert_allclose(out, twin_linear(grid, a, loc, u, v, w, dt, backtrace), rtol=0, atol=1e-12)


# ---------------------------------------------------------------- exact copies and constants


@pytest.mark.parametrize("interpolation", INTERPS)
@pytest.mark.parametrize("backtrace", BACKTRACES)
def test_zero_dt_and_zero_velocity_copy_bit_for_bit(interpolation, backtrace):
    grid = MacGrid(9, 7, 6, h=0.1)  # h = 0.1 is not a power of two: positions must not round
    rng = np.random.default_rng(3)
    adv = advector(interpolation, backtrace)
    q = rng.standard_normal(grid.shape)
    u, v, w = random_velocity(grid, rng, 2.0)
    out = np.full(grid.shape, np.nan)
    adv.advect_scalar(grid, q, u, v, w, 0.0, out)
    assert np.array_equal(bits(out), bits(q))

    zu, zv, zw = grid.zeros("u"), grid.zeros("v"), grid.zeros("w")
    out[...] = np.nan
    adv.advect_scalar(grid, q, zu, zv, zw, 0.7, out)
    assert np.array_equal(bits(out), bits(q))

    outs = [np.full(s, np.nan) for s in (grid.shape_u, grid.shape_v, grid.shape_w)]
    adv.advect_velocity(grid, u, v, w, 0.0, *outs)
    for o, a in zip(outs, (u, v, w)):
        assert np.array_equal(bits(o), bits(a))
    adv.advect_velocity(grid, zu, zv, zw, 0.7, *outs)
    for o in outs:
        assert np.array_equal(bits(o), bits(np.zeros_like(o)))


@pytest.mark.parametrize("interpolation", INTERPS)
@pytest.mark.parametrize("backtrace", BACKTRACES)
def test_constant_field_stays_constant(interpolation, backtrace):
    grid = MacGrid(8, 7, 9, h=0.2)
    rng = np.random.default_rng(4)
    u, v, w = random_velocity(grid, rng, 1.5)  # not divergence-free
    q = np.full(grid.shape, 3.7)
    out = np.empty_like(q)
    advector(interpolation, backtrace).advect_scalar(grid, q, u, v, w, 0.25, out)
    if interpolation == "monotone_cubic":
        assert np.all(out == 3.7)  # Delta == 0 returns f0 exactly
    else:
        np.testing.assert_allclose(out, 3.7, rtol=4e-16, atol=0)


# ---------------------------------------------------------------- monotone cubic, 1-D


def hermite_unlimited(fm1, f0, f1, f2, t):
    """Catmull-Rom cubic Hermite (central-difference slopes), in the Hermite basis."""
    d0, d1 = 0.5 * (f1 - fm1), 0.5 * (f2 - f0)
    t2, t3 = t * t, t * t * t
    return (2 * t3 - 3 * t2 + 1) * f0 + (t3 - 2 * t2 + t) * d0 + (-2 * t3 + 3 * t2) * f1 + (t3 - t2) * d1


def hermite_limited(fm1, f0, f1, f2, t):
    """Independent plain-Python statement of the limiter in the brief."""
    delta = f1 - f0
    d0, d1 = 0.5 * (f1 - fm1), 0.5 * (f2 - f0)
    if delta == 0:
        d0 = d1 = 0.0
    else:
        if np.sign(d0) != np.sign(delta):
            d0 = 0.0
        if np.sign(d1) != np.sign(delta):
            d1 = 0.0
        d0 = math.copysign(min(abs(d0), 3 * abs(delta)), d0)
        d1 = math.copysign(min(abs(d1), 3 * abs(delta)), d1)
    t2, t3 = t * t, t * t * t
    return (2 * t3 - 3 * t2 + 1) * f0 + (t3 - 2 * t2 + t) * d0 + (-2 * t3 + 3 * t2) * f1 + (t3 - t2) * d1


def test_monotone_cubic_does_not_overshoot_where_hermite_does():
    f = (0.0, 10.0, 11.0, 11.5)
    ts = np.linspace(0.0, 1.0, 2001)
    limited = np.array([monotone_cubic(*f, t) for t in ts])
    assert limited.min() >= 10.0 and limited.max() <= 11.0
    assert np.all(np.diff(limited) >= 0.0)  # monotone on the interval
    assert limited[0] == 10.0 and limited[-1] == pytest.approx(11.0, abs=1e-14)
    unlimited = np.array([hermite_unlimited(*f, t) for t in ts])
    # slope d0 = 5.5 > 3 Delta = 3: the unlimited cubic peaks near t = 0.487 at about 11.09
    assert unlimited.max() > 11.05


@settings(max_examples=400, deadline=None)
@given(
    st.lists(st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False), min_size=4, max_size=4),
    st.floats(0.0, 1.0),
)
def test_monotone_cubic_stays_within_the_interval(f, t):
    r = monotone_cubic(f[0], f[1], f[2], f[3], t)
    assert min(f[1], f[2]) <= r <= max(f[1], f[2])
    ref = hermite_limited(*f, t)
    assert r == pytest.approx(ref, rel=1e-9, abs=1e-9 * (abs(f[1]) + abs(f[2]) + 1.0))


# ---------------------------------------------------------------- tricubic sampler


def tricubic_reference(q, ox, oy, oz, x, y, z, h):
    """x then y then z passes of the limited cubic on the clamped 4x4x4 stencil."""

    def index(f, n):
        f = min(max(f, 0.0), n - 1.0)
        i0 = min(int(math.floor(f)), n - 1)
        return i0, f - i0, [min(max(i0 + d, 0), n - 1) for d in (-1, 0, 1, 2)]

    nz, ny, nx = q.shape
    _, tx, ii = index(x / h - ox, nx)
    _, ty, jj = index(y / h - oy, ny)
    _, tz, kk = index(z / h - oz, nz)
    layers = []
    for k in kk:
        rows = [hermite_limited(*(q[k, j, i] for i in ii), tx) for j in jj]
        layers.append(hermite_limited(*rows, ty))
    return hermite_limited(*layers, tz)


@pytest.mark.parametrize("shape", [(6, 5, 7), (1, 2, 3), (3, 1, 2), (2, 3, 1), (1, 1, 1)])
def test_tricubic_sampler_matches_tensor_product_reference(shape):
    rng = np.random.default_rng(5)
    q = rng.standard_normal(shape)
    h = 0.3
    nz, ny, nx = shape
    for ox, oy, oz in OFFSETS.values():
        for _ in range(50):
            x, y, z = rng.uniform(-0.5, 1.5) * nx * h, rng.uniform(-0.5, 1.5) * ny * h, rng.uniform(-0.5, 1.5) * nz * h
            got = sample_monotone_cubic(q, ox, oy, oz, x, y, z, 1.0 / h)
            assert got == pytest.approx(tricubic_reference(q, ox, oy, oz, x, y, z, h), rel=1e-12, abs=1e-12)
            assert q.min() <= got <= q.max()
    for k, j, i in np.ndindex(shape):  # nodes reproduce the samples exactly (grid units)
        assert sample_monotone_cubic(q, 0.5, 0.5, 0.5, i + 0.5, j + 0.5, k + 0.5, 1.0) == q[k, j, i]


# ---------------------------------------------------------------- bounds, translation, accuracy


@pytest.mark.parametrize("interpolation", INTERPS)
@pytest.mark.parametrize("backtrace", BACKTRACES)
def test_random_field_never_leaves_its_range(interpolation, backtrace):
    grid = MacGrid(10, 9, 8, h=0.5)
    rng = np.random.default_rng(6)
    adv = advector(interpolation, backtrace)
    q = rng.uniform(-2.0, 5.0, grid.shape)
    lo, hi = q.min(), q.max()
    u, v, w = random_velocity(grid, rng, 3.0)
    out = np.empty_like(q)
    for _ in range(5):
        adv.advect_scalar(grid, q, u, v, w, 0.3, out)
        q, out = out, q
    if interpolation == "monotone_cubic":
        assert lo <= q.min() and q.max() <= hi
    else:
        # convex combinations; allow round-off of a few ulps of the range
        eps = 4 * np.spacing(max(abs(lo), abs(hi)))
        assert lo - eps <= q.min() and q.max() <= hi + eps


def smooth_field(grid, centre, sigma):
    z, y, x = np.meshgrid(grid.centres("z"), grid.centres("y"), grid.centres("x"), indexing="ij")
    return np.exp(-((x - centre[0]) ** 2 + (y - centre[1]) ** 2 + (z - centre[2]) ** 2) / (2 * sigma**2))


def uniform_velocity(grid, vel):
    return tuple(np.full(s, c) for s, c in zip((grid.shape_u, grid.shape_v, grid.shape_w), vel))


@pytest.mark.parametrize("backtrace", BACKTRACES)
def test_integer_cell_translation_is_exact_for_linear(backtrace):
    grid = MacGrid(12, 10, 8, h=0.5)
    q = smooth_field(grid, (3.0, 2.5, 2.0), 1.2)
    u, v, w = uniform_velocity(grid, (2.0, 1.0, -1.0))
    out = np.empty_like(q)
    advector("linear", backtrace).advect_scalar(grid, q, u, v, w, 0.5, out)  # shift (2, 1, -1) cells
    k, j, i = np.meshgrid(*(np.arange(n) for n in grid.shape), indexing="ij")
    # inflow cells trace back outside the box and take the boundary value (clipping)
    expected = q[np.minimum(k + 1, grid.nz - 1), np.maximum(j - 1, 0), np.maximum(i - 2, 0)]
    assert np.array_equal(out, expected)


@pytest.mark.parametrize("backtrace", BACKTRACES)
def test_monotone_cubic_translates_a_gaussian_better_than_linear(backtrace):
    grid = MacGrid(24, 24, 24, h=1.0)
    c0, sigma = np.array([10.3, 11.1, 9.7]), 2.5
    vel = np.array([0.37, -0.29, 0.43])
    dt, steps = 1.0, 5
    u, v, w = uniform_velocity(grid, vel)
    exact = smooth_field(grid, c0 + steps * dt * vel, sigma)
    errors = {}
    for interpolation in INTERPS:
        adv = advector(interpolation, backtrace)
        q = smooth_field(grid, c0, sigma)
        out = np.empty_like(q)
        for _ in range(steps):
            adv.advect_scalar(grid, q, u, v, w, dt, out)
            q, out = out, q
        errors[interpolation] = np.abs(q - exact).max()
    assert errors["monotone_cubic"] < 0.5 * errors["linear"], errors


def test_linear_converges_at_first_order_for_fixed_cfl():
    """1-D-like Gaussian (sigma 0.1) carried at U = 1 over T = 0.5 in [0, 2]; CFL 0.4."""
    errors = []
    ns = (256, 512, 1024)
    for n in ns:
        grid = MacGrid(n, 1, 2, h=2.0 / n)
        x = grid.centres("x")
        q = np.broadcast_to(np.exp(-((x - 0.7) ** 2) / (2 * 0.1**2)), grid.shape).copy()
        exact = np.exp(-((x - 1.2) ** 2) / (2 * 0.1**2))
        u, v, w = uniform_velocity(grid, (1.0, 0.0, 0.0))
        dt = 0.4 * grid.h
        steps = round(0.5 / dt)
        assert steps * dt == pytest.approx(0.5)
        adv = advector("linear", "rk2")
        out = np.empty_like(q)
        for _ in range(steps):
            adv.advect_scalar(grid, q, u, v, w, dt, out)
            q, out = out, q
        errors.append(np.abs(q[0, 0] - exact).max())
    orders = [math.log2(errors[m] / errors[m + 1]) for m in range(len(ns) - 1)]
    assert all(0.8 <= p <= 1.3 for p in orders), (errors, orders)


# ---------------------------------------------------------------- parameters


def test_invalid_interpolation_names_the_allowed_ones():
    with pytest.raises(ValueError) as e:
        advector("cubic")
    msg = str(e.value)
    assert "advection.interpolation" in msg and "'cubic'" in msg
    assert "linear" in msg and "monotone_cubic" in msg


def test_invalid_backtrace_names_the_allowed_ones():
    with pytest.raises(ValueError) as e:
        advector("linear", "rk4")
    msg = str(e.value)
    assert "advection.backtrace" in msg and "'rk4'" in msg and "euler" in msg and "rk2" in msg


def test_registered_as_plugin():
    assert (SemiLagrangian.plugin_kind, SemiLagrangian.plugin_name) == ("advection", "semi_lagrangian")
    p = SemiLagrangianParams()
    assert (p.name, p.interpolation, p.backtrace) == ("semi_lagrangian", "linear", "rk2")


def test_output_aliasing_an_input_is_refused():
    grid = MacGrid(4, 4, 4)
    q = np.zeros(grid.shape)
    u, v, w = grid.zeros("u"), grid.zeros("v"), grid.zeros("w")
    with pytest.raises(ValueError, match="alias"):
        advector().advect_scalar(grid, q, u, v, w, 0.1, q)
    with pytest.raises(ValueError, match="alias"):
        advector().advect_velocity(grid, u, v, w, 0.1, u, grid.zeros("v"), grid.zeros("w"))
