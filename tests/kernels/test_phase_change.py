"""Phase change (docs/model.md#equations (2.8)-(2.9), #phase-change-rate, #particle-mass), saturation
and the counter-based RNG."""

import math

import numba
import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.core.state import Droplets
from steamlab.physics.droplets import DropletPhysics
from steamlab.physics.rng import hash4, uniform
from steamlab.physics.saturation import (
    mixing_line_supersaturation,
    saturation_density,
    saturation_density_np,
)

SAT = dict(S_a=100.0, S_b=10.0, S_s=1.0)  # q_s(1) = 0.67, q_s(2) = 3.57: convex over Table 3.1's range


def amount_np(T, qv, qc, alpha, dt, S_a, S_b, S_s):
    """Plain-numpy twin of C_s per step: (2.9), decision 5, and the evaporation bound of (2.8)."""
    qs = np.minimum(S_a * np.exp(-S_b / (T + S_s)), qv + qc)
    C = min(1.0, alpha * dt) * (qv - qs)
    return np.where(qv < qs, np.maximum(C, -qc), C)


def make_case(seed=0, shape=(6, 5, 4), h=0.5, per_cell=3, capacity=20000, qv_range=(0.0, 3.0)):
    """A small grid with random T, qv, face velocities and random droplets (masses in (0, 0.02))."""
    rng = np.random.default_rng(seed)
    g = MacGrid(*shape, h=h)
    T = rng.uniform(0.5, 2.5, g.shape)
    qv = rng.uniform(*qv_range, g.shape)
    u, v, w = (rng.normal(0, 0.3, s) for s in (g.shape_u, g.shape_v, g.shape_w))
    d = Droplets(capacity)
    n = per_cell * g.ncells
    Lx, Ly, Lz = g.extent
    d.x[:n] = rng.uniform(0, Lx, n)
    d.y[:n] = rng.uniform(0, Ly, n)
    d.z[:n] = rng.uniform(0, Lz, n)
    d.vx[:n], d.vy[:n], d.vz[:n] = rng.normal(0, 0.1, (3, n))
    d.m[:n] = rng.uniform(1e-4, 0.02, n)
    d.n = n
    return g, T, qv, (u, v, w), d


def physics(g, d, alpha=0.8, Q=0.7, particle_mass=0.01, seed=1, **sat):
    return DropletPhysics(g, d, alpha=alpha, Q=Q, particle_mass=particle_mass, seed=seed, **(sat or SAT))


def water(g, qv, d):
    return qv.sum() * g.cell_volume + d.m[: d.n].sum()


def run_once(g, T, qv, vel, d, dt=0.5, step=3, **kw):
    ph = physics(g, d, **kw)
    steam = g.zeros()
    ph.deposit(steam)
    before = (T.copy(), qv.copy(), steam.copy())
    stats = ph.phase_change(T, qv, steam, *vel, dt, step)
    return ph, steam, before, stats


def test_conserves_water_and_heats_by_Q_times_condensed():
    g, T, qv, vel, d = make_case()
    W0 = water(g, qv, d)
    ph, steam, (T0, qv0, qc0), st = run_once(g, T, qv, vel, d, Q=0.7)
    assert st.condensed_mass > 0 and st.evaporated_mass > 0 and st.spawned > 0 and st.removed > 0
    assert abs(water(g, qv, d) - W0) <= 1e-12 * W0
    # per cell and in total, T gains exactly Q times the condensed density
    np.testing.assert_allclose(T - T0, 0.7 * (qv0 - qv), rtol=0, atol=1e-14)
    assert abs((T - T0).sum() - 0.7 * (qv0.sum() - qv.sum())) <= 1e-12
    # vapour + steam conserved per cell, and the updated steam matches the droplets
    np.testing.assert_allclose(qv + steam, qv0 + qc0, rtol=0, atol=1e-14)
    check = g.zeros()
    ph.deposit(check)
    np.testing.assert_allclose(check, steam, rtol=0, atol=1e-14)
    vol = g.cell_volume
    assert st.condensed_mass - st.evaporated_mass == pytest.approx((qv0 - qv).sum() * vol, abs=1e-12)


def test_matches_numpy_twin_per_cell():
    g, T, qv, vel, d = make_case(seed=5)
    ph, steam, (T0, qv0, qc0), st = run_once(g, T, qv, vel, d, alpha=0.8, dt=0.5, particle_mass=0.01)
    C = amount_np(T0, qv0, qc0, 0.8, 0.5, **SAT)
    moved = qv0 - qv  # condensed density per cell
    pmv = 0.01 / g.cell_volume
    cond = C > 0
    # condensation is the twin's amount quantised to floor or ceil of whole particles
    n = C[cond] / pmv
    k = np.rint(moved[cond] / pmv)
    np.testing.assert_allclose(moved[cond], k * pmv, rtol=0, atol=1e-13)
    assert np.all((k == np.floor(n)) | (k == np.floor(n) + 1))
    # evaporation removes the twin's amount (up to the ghost-droplet round-off)
    ev = C < 0
    np.testing.assert_allclose(moved[ev], C[ev], rtol=0, atol=1e-9 * pmv + 1e-13)
    assert np.all(moved[C == 0] == 0)


def test_undersaturated_cell_without_steam_is_untouched():
    g, T, qv, vel, d = make_case(seed=2, per_cell=0)
    T[1, 2, 3] = 2.0
    qv[1, 2, 3] = 0.5 * saturation_density(2.0, **SAT)
    _, steam, (T0, qv0, _), st = run_once(g, T, qv, vel, d)
    assert T[1, 2, 3] == T0[1, 2, 3] and qv[1, 2, 3] == qv0[1, 2, 3] and steam[1, 2, 3] == 0.0
    ones = g.zeros()
    physics(g, d).deposit(ones)
    assert ones[1, 2, 3] == 0.0


@pytest.mark.parametrize("seed", range(6))
def test_vapour_never_negative_and_evaporation_bounded(seed):
    # S_a = 0: q_s = 0, everything condenses at alpha dt = 1, with the +1 particle often too much
    g, T, qv, vel, d = make_case(seed=seed, qv_range=(0.0, 0.1), per_cell=0)
    run_once(g, T, qv, vel, d, alpha=2.0, dt=1.0, particle_mass=0.003, S_a=0.0, S_b=1.0, S_s=1.0)
    assert qv.min() >= 0.0
    # S_a huge: everything evaporates, never more than the steam present
    g, T, qv, vel, d = make_case(seed=seed)
    _, steam, (_, qv0, qc0), st = run_once(g, T, qv, vel, d, alpha=2.0, dt=1.0, S_a=1e6, S_b=1.0, S_s=1.0)
    assert steam.min() >= -1e-15
    assert np.all(qv - qv0 <= qc0 + 1e-15)
    assert d.n == 0 and st.removed == 3 * g.ncells
    assert st.evaporated_mass == pytest.approx(qc0.sum() * g.cell_volume, rel=1e-12)


def test_one_step_removes_supersaturation_when_alpha_dt_ge_1():
    g, T, qv, vel, d = make_case(seed=7)
    pm = 0.01
    _, steam, (T0, qv0, qc0), _ = run_once(g, T, qv, vel, d, alpha=3.0, dt=0.5, particle_mass=pm)
    qs0 = np.minimum(saturation_density_np(T0, **SAT), qv0 + qc0)
    cond = qv0 > qs0
    residual = qv[cond] - qs0[cond]
    assert np.all(residual < pm / g.cell_volume) and np.all(residual > -pm / g.cell_volume)
    ev = qv0 < qs0
    np.testing.assert_allclose(qv[ev], qs0[ev], rtol=0, atol=1e-9 * pm / g.cell_volume + 1e-13)


def test_mean_spawned_mass_approaches_twin_amount():
    g, T, qv, vel, d = make_case(seed=3, per_cell=0, qv_range=(2.0, 4.0))
    alpha, dt, pm = 0.3, 1.0, 0.004
    C = amount_np(T, qv, np.zeros_like(qv), alpha, dt, **SAT)
    n = np.where(C > 0, C, 0.0) * g.cell_volume / pm
    expected = n.sum() * pm
    frac = n - np.floor(n)
    se = math.sqrt((frac * (1 - frac)).sum()) * pm
    masses = []
    for seed in range(200):
        d.n = 0
        st = run_once(g, T.copy(), qv.copy(), vel, d, alpha=alpha, dt=dt, particle_mass=pm, seed=seed)[3]
        assert np.floor(n).sum() <= st.spawned <= np.ceil(n).sum()
        masses.append(st.condensed_mass)
    assert se > 0
    assert abs(np.mean(masses) - expected) < 4 * se / math.sqrt(len(masses))


def test_extra_particle_drawn_with_probability_frac():
    # S_a = 0: q_s = 0 and C = 0.5 qv = 0.8 particles of 0.25 + 0.3 of one more, in every cell
    g = MacGrid(8, 8, 4, h=1.0)
    vel = (g.zeros("u"), g.zeros("v"), g.zeros("w"))
    pm, frac = 0.25, 0.3
    ups = []
    for seed in range(40):
        d = Droplets(1000)
        qv = np.full(g.shape, 2.0 * (3 + frac) * pm)
        st = run_once(
            g, np.ones(g.shape), qv, vel, d, alpha=0.5, dt=1.0, particle_mass=pm, S_a=0.0, S_b=1.0, S_s=1.0, seed=seed
        )[3]
        ups.append(st.spawned - 3 * g.ncells)
    p = np.sum(ups) / (40 * g.ncells)
    assert abs(p - frac) < 4 * math.sqrt(frac * (1 - frac) / (40 * g.ncells))
    assert np.std(ups) > 0


def test_spawned_mass_exact_for_whole_particles():
    g = MacGrid(4, 3, 3, h=1.0)
    T = np.full(g.shape, 1.5)
    qv = np.full(g.shape, 1.5)
    d = Droplets(1000)
    vel = (g.zeros("u"), g.zeros("v"), g.zeros("w"))
    # S_a = 0: q_s = 0, C = 0.5 * 1.5 = 0.75 = 3 particles of 0.25 per cell, exactly
    _, steam, _, st = run_once(
        g, T, qv, vel, d, alpha=0.5, dt=1.0, particle_mass=0.25, Q=2.0, S_a=0.0, S_b=1.0, S_s=1.0
    )
    assert st.spawned == 3 * g.ncells and st.condensed_mass == 0.75 * g.ncells
    assert np.all(qv == 0.75) and np.all(steam == 0.75) and np.all(T == 1.5 + 2.0 * 0.75)


def test_spawned_droplets_inside_their_cell_with_air_velocity():
    g, T, qv, vel, d = make_case(seed=4, per_cell=0)
    u, v, w = vel
    u[...] = 0.2
    v[...] = -0.1
    w[...] = 0.3
    ph, steam, (_, qv0, _), st = run_once(g, T, qv, vel, d)
    n = d.n
    assert n == st.spawned > 0
    np.testing.assert_allclose(d.vx[:n], 0.2, atol=1e-15)
    np.testing.assert_allclose(d.vy[:n], -0.1, atol=1e-15)
    np.testing.assert_allclose(d.vz[:n], 0.3, atol=1e-15)
    assert np.all(d.m[:n] == 0.01)
    check = g.zeros()
    ph.deposit(check)
    np.testing.assert_allclose(check * g.cell_volume, (qv0 - qv) * g.cell_volume, atol=1e-14)


def _droplet_arrays(d):
    return np.stack([a[: d.n].copy() for a in (d.x, d.y, d.z, d.vx, d.vy, d.vz, d.m)])


def _run_seeded(seed, case_seed=11):
    g, T, qv, vel, d = make_case(seed=case_seed)
    run_once(g, T, qv, vel, d, seed=seed)
    return _droplet_arrays(d), T, qv


def test_deterministic_for_seed_and_thread_count():
    a, Ta, qa = _run_seeded(seed=9)
    b, Tb, qb = _run_seeded(seed=9)
    assert np.array_equal(a, b) and np.array_equal(Ta, Tb) and np.array_equal(qa, qb)
    c, _, _ = _run_seeded(seed=10)
    n0 = 3 * 6 * 5 * 4
    k = min(a.shape[1], c.shape[1])
    assert not np.array_equal(a[:3, n0:k], c[:3, n0:k])
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = _run_seeded(seed=9)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = _run_seeded(seed=9)
    finally:
        numba.set_num_threads(threads)
    for x, y in zip(one, two):
        assert np.array_equal(x, y)
    assert np.array_equal(one[0], a)


def test_capacity_caps_condensation_and_conserves_water():
    g, T, qv, vel, d = make_case(seed=6, capacity=3 * 120 + 5)
    W0 = water(g, qv, d)
    T2, qv2 = T.copy(), qv.copy()
    _, steam, _, st = run_once(g, T, qv, vel, d)
    assert st.capped_mass > 0 and d.n == d.capacity
    assert abs(water(g, qv, d) - W0) <= 1e-12 * W0
    # with room for everything, the same seed condenses exactly what was capped in addition
    g, _, _, _, big = make_case(seed=6)
    st_big = run_once(g, T2, qv2, vel, big)[3]
    assert st_big.capped_mass == 0
    assert st_big.condensed_mass == pytest.approx(st.condensed_mass + st.capped_mass, rel=1e-14)


def test_requires_deposit_first_and_validates():
    g, T, qv, vel, d = make_case()
    ph = physics(g, d)
    with pytest.raises(RuntimeError, match="deposit"):
        ph.phase_change(T, qv, g.zeros(), *vel, 0.1, 0)
    for key, kw in [
        ("scene.particle_mass", dict(particle_mass=0.0)),
        ("scene.alpha", dict(alpha=-1.0)),
        ("scene.S_a", dict(S_a=-1.0, S_b=1.0, S_s=1.0)),
        ("seed", dict(seed=-3)),
    ]:
        with pytest.raises(ValueError, match=key):
            physics(g, d, **kw)


def test_mixing_line_supersaturation():
    qs = lambda T: saturation_density(T, **SAT)  # noqa: E731
    # both ends 1% below saturation; the convex curve puts the middle of the line above it
    sup, lam = mixing_line_supersaturation(2.0, 0.99 * qs(2.0), 1.0, 0.99 * qs(1.0), **SAT)
    assert sup > 0 and 0 < lam < 1
    # S_s large: the curve is nearly linear in T, so the line stays below it
    lin = dict(S_a=100.0, S_b=10.0, S_s=1000.0)
    q = lambda T: saturation_density(T, **lin)  # noqa: E731
    sup, lam = mixing_line_supersaturation(2.0, 0.99 * q(2.0), 1.0, 0.99 * q(1.0), **lin)
    assert sup < 0
    assert saturation_density_np(np.array([1.0, 2.0]), **SAT) == pytest.approx([qs(1.0), qs(2.0)], rel=1e-15)


def test_rng_is_splitmix_and_uniform():
    M = 2**64 - 1

    def mix(z):
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & M
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & M
        return z ^ (z >> 31)

    def ref(s, t, c, k):
        G = 0x9E3779B97F4A7C15
        h = mix((s + G) & M)
        for x in (t, c, k):
            h = mix(((h ^ x) + G) & M)
        return h

    for args in [(0, 0, 0, 0), (12345, 67, 8910, 3), (2**62, 5, 7, 9)]:
        assert int(hash4(*args)) == ref(*args)
        assert uniform(*args) == (ref(*args) >> 11) / 2**53
    draws = np.array([uniform(3, 4, c, k) for c in range(2000) for k in range(5)])
    assert draws.min() >= 0 and draws.max() < 1
    assert abs(draws.mean() - 0.5) < 4 * math.sqrt(1 / 12 / draws.size)


def test_evaporation_takes_mass_in_index_order():
    g = MacGrid(3, 3, 3, h=1.0)
    d = Droplets(10)
    d.n = 4
    d.x[:4], d.y[:4], d.z[:4] = [1.9, 1.2, 0.5, 1.5], [1.5, 1.1, 0.5, 1.7], [1.5, 1.3, 0.5, 1.4]
    d.m[:4] = [0.3, 0.2, 0.7, 0.5]  # droplet 2 is in another cell
    T, qv = np.full(g.shape, 1.0), np.zeros(g.shape)
    vel = (g.zeros("u"), g.zeros("v"), g.zeros("w"))
    # S_a huge: q_s = qv + qc, so C = -min(1, alpha dt) qc = -0.4 in the middle cell, -0.28 in the corner
    _, steam, _, st = run_once(g, T, qv, vel, d, alpha=0.4, dt=1.0, S_a=1e9, S_b=1.0, S_s=1.0)
    assert st.removed == 1 and d.n == 3
    np.testing.assert_allclose(d.m[:3], [0.1, 0.7 * 0.6, 0.5], rtol=1e-14)
    np.testing.assert_allclose(d.x[:3], [1.2, 0.5, 1.5])
    assert qv[1, 1, 1] == pytest.approx(0.4, rel=1e-14) and qv[0, 0, 0] == pytest.approx(0.28, rel=1e-14)
