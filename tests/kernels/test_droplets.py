"""Droplet deposit (stage 1), cell sort, and motion with top/water removal and side walls (stage 6)."""

import numpy as np

from steamlab.core.grid import MacGrid
from steamlab.core.state import Droplets
from steamlab.physics.droplets import DropletPhysics


def setup(n=500, shape=(5, 4, 6), h=0.5, seed=0, capacity=None):
    rng = np.random.default_rng(seed)
    g = MacGrid(*shape, h=h)
    d = Droplets(capacity or 2 * n)
    Lx, Ly, Lz = g.extent
    d.x[:n] = rng.uniform(0, Lx, n)
    d.y[:n] = rng.uniform(0, Ly, n)
    d.z[:n] = rng.uniform(0, Lz, n)
    d.m[:n] = rng.uniform(0.1, 1.0, n)
    d.n = n
    ph = DropletPhysics(g, d, alpha=1.0, S_a=1.0, S_b=1.0, S_s=1.0, Q=1.0, particle_mass=0.1, seed=0)
    return g, d, ph


def cell_np(g, d):
    n = d.n
    i = np.clip(np.floor(d.x[:n] / g.h).astype(int), 0, g.nx - 1)
    j = np.clip(np.floor(d.y[:n] / g.h).astype(int), 0, g.ny - 1)
    k = np.clip(np.floor(d.z[:n] / g.h).astype(int), 0, g.nz - 1)
    return (k * g.ny + j) * g.nx + i


def test_deposit_sums_to_droplet_mass():
    g, d, ph = setup()
    steam = g.zeros()
    ph.deposit(steam)
    assert abs(steam.sum() * g.cell_volume - d.total_mass()) <= 1e-12 * d.total_mass()


def test_deposit_matches_numpy_twin_and_sort_is_stable():
    g, d, ph = setup(seed=3)
    Lx, Ly, Lz = g.extent
    # points on the upper boundaries are clamped into the last cell
    d.x[0], d.y[1], d.z[2] = Lx, Ly, Lz
    steam = np.full(g.shape, -1.0)
    ph.deposit(steam)
    c = cell_np(g, d)
    acc = np.zeros(g.ncells)
    np.add.at(acc, c, d.m[: d.n])
    np.testing.assert_array_equal(steam.ravel(), acc / g.cell_volume)
    np.testing.assert_array_equal(ph.order[: d.n], np.argsort(c, kind="stable"))
    np.testing.assert_array_equal(np.diff(ph.cell_start), np.bincount(c, minlength=g.ncells))


def test_move_removes_leavers_and_advances_the_rest():
    g, d, ph = setup(n=300, seed=1)
    Lx, Ly, Lz = g.extent
    rng = np.random.default_rng(1)
    n = d.n
    d.x[:n] = rng.uniform(0.2, Lx - 0.2, n)
    d.y[:n] = rng.uniform(0.2, Ly - 0.2, n)
    d.m[:n] = np.arange(1, n + 1) * 0.01  # increasing: a tag of the original order
    d.vx[:n], d.vy[:n] = rng.uniform(-0.1, 0.1, (2, n))
    d.vz[:n] = rng.uniform(-1.5, 1.5, n)
    dt = 1.0
    x0, y0, z0, vz0, m0 = (a[:n].copy() for a in (d.x, d.y, d.z, d.vz, d.m))
    vx0, vy0 = d.vx[:n].copy(), d.vy[:n].copy()
    znew = z0 + vz0 * dt
    top, water = znew >= Lz, znew < 0
    stay = ~(top | water)
    st = ph.move(dt)
    assert st.top_count == top.sum() > 0 and st.water_count == water.sum() > 0
    assert abs(st.top_mass - m0[top].sum()) < 1e-12 and abs(st.water_mass - m0[water].sum()) < 1e-12
    assert d.n == stay.sum()
    k = d.n
    np.testing.assert_array_equal(d.m[:k], m0[stay])  # stable: survivors keep their order
    np.testing.assert_allclose(d.x[:k], x0[stay] + vx0[stay] * dt, atol=1e-15)
    np.testing.assert_allclose(d.y[:k], y0[stay] + vy0[stay] * dt, atol=1e-15)
    np.testing.assert_allclose(d.z[:k], znew[stay], atol=1e-15)


def test_side_walls_reflect_and_stop_normal_velocity():
    g, d, ph = setup(n=2000, seed=2)
    Lx, Ly, Lz = g.extent
    n = d.n
    rng = np.random.default_rng(2)
    d.z[:n] = Lz / 2
    d.vx[:n], d.vy[:n] = rng.normal(0, 3.0, (2, n))  # many cross a wall, some further than the box
    d.vz[:n] = 0.0
    d.x[0], d.y[0], d.vx[0], d.vy[0] = 0.1, Ly - 0.1, -0.3, 0.5
    xn, yn = d.x[:n] + d.vx[:n], d.y[:n] + d.vy[:n]
    hit_x, hit_y = (xn < 0) | (xn > Lx), (yn < 0) | (yn > Ly)
    vx0, vy0 = d.vx[:n].copy(), d.vy[:n].copy()
    st = ph.move(1.0)
    assert st.top_count == st.water_count == 0 and d.n == n
    assert np.all((0 <= d.x[:n]) & (d.x[:n] <= Lx) & (0 <= d.y[:n]) & (d.y[:n] <= Ly))
    assert np.isclose(d.x[0], 0.2) and np.isclose(d.y[0], Ly - 0.4) and d.vx[0] == 0 and d.vy[0] == 0
    assert hit_x.sum() > 100 and hit_y.sum() > 100
    assert np.all(d.vx[:n][hit_x] == 0) and np.all(d.vy[:n][hit_y] == 0)
    assert np.array_equal(d.vx[:n][~hit_x], vx0[~hit_x]) and np.array_equal(d.vy[:n][~hit_y], vy0[~hit_y])
    inside = ~hit_x & ~hit_y
    np.testing.assert_allclose(d.x[:n][inside], xn[inside], atol=1e-15)


def test_phase_change_compaction_preserves_order():
    g, d, ph = setup(n=400, seed=4)
    d.m[: d.n] = np.linspace(0.01, 0.2, d.n)
    tag = d.x[: d.n].copy()  # unique positions name the droplets
    steam = g.zeros()
    ph.deposit(steam)
    T = np.full(g.shape, 1.0)
    qv = np.zeros(g.shape)
    z = (g.zeros("u"), g.zeros("v"), g.zeros("w"))
    st = ph.phase_change(T, qv, steam, *z, dt=0.5, step=0)  # S_a = 1: everything undersaturated
    assert st.removed > 0 and st.spawned == 0 and d.n == 400 - st.removed
    where = {x: p for p, x in enumerate(tag)}
    survivors = np.array([where[x] for x in d.x[: d.n]])
    assert np.all(np.diff(survivors) > 0)


def _moving(sides, top="open", n=2000, seed=5):
    rng = np.random.default_rng(seed)
    g = MacGrid(5, 4, 6, h=0.5, sides=sides, top=top)
    d = Droplets(2 * n)
    Lx, Ly, Lz = g.extent
    d.x[:n], d.y[:n], d.z[:n] = rng.uniform(0, Lx, n), rng.uniform(0, Ly, n), rng.uniform(0.2 * Lz, 0.8 * Lz, n)
    d.vx[:n], d.vy[:n], d.vz[:n] = rng.normal(0, 3.0, (3, n))
    d.m[:n] = rng.uniform(0.1, 1.0, n)
    d.n = n
    ph = DropletPhysics(g, d, alpha=1.0, S_a=1.0, S_b=1.0, S_s=1.0, Q=1.0, particle_mass=0.1, seed=0)
    return g, d, ph


def test_periodic_sides_wrap_positions_and_keep_velocities():
    g, d, ph = _moving("periodic", top="wall")
    Lx, Ly, Lz = g.extent
    n, dt = d.n, 0.7
    x0, y0, z0 = d.x[:n].copy(), d.y[:n].copy(), d.z[:n].copy()
    vx0, vy0, vz0 = d.vx[:n].copy(), d.vy[:n].copy(), d.vz[:n].copy()
    mass = d.m[:n].sum()
    st = ph.move(dt)
    fell = z0 + dt * vz0 < 0
    survivors = np.flatnonzero(~fell)
    # a wall top reflects, so nothing leaves upward; falling droplets still reach the water
    assert st.top_count == 0 and st.water_count == fell.sum() > 0 and d.n == survivors.size
    assert np.isclose(d.m[: d.n].sum() + st.water_mass, mass)
    assert np.all((0 <= d.x[: d.n]) & (d.x[: d.n] < Lx) & (0 <= d.y[: d.n]) & (d.y[: d.n] < Ly))
    assert np.all(d.z[: d.n] <= Lz)
    crossed = (x0 + dt * vx0 < 0) | (x0 + dt * vx0 >= Lx)
    assert crossed[survivors].sum() > 100
    np.testing.assert_allclose(d.x[: d.n], np.mod(x0[survivors] + dt * vx0[survivors], Lx), atol=1e-12)
    np.testing.assert_allclose(d.y[: d.n], np.mod(y0[survivors] + dt * vy0[survivors], Ly), atol=1e-12)
    assert np.array_equal(d.vx[: d.n], vx0[survivors]) and np.array_equal(d.vy[: d.n], vy0[survivors])


def test_open_sides_let_droplets_leave_and_count_them():
    g, d, ph = _moving("open")
    Lx, Ly, Lz = g.extent
    n = d.n
    xn = d.x[:n] + 0.7 * d.vx[:n]
    yn = d.y[:n] + 0.7 * d.vy[:n]
    zn = d.z[:n] + 0.7 * d.vz[:n]
    left = (xn < 0) | (xn > Lx) | (yn < 0) | (yn > Ly) | (zn >= Lz)
    fell = ~left & (zn < 0)
    m0 = d.m[:n].copy()
    st = ph.move(0.7)
    assert st.top_count == left.sum() > 100
    assert st.water_count == fell.sum()
    assert np.isclose(st.top_mass, m0[left].sum()) and np.isclose(st.water_mass, m0[fell].sum())
    assert d.n == n - left.sum() - fell.sum()
