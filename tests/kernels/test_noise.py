"""Perlin improved noise and the emitter noise plugins."""

import numpy as np
import pytest

from steamlab.noise.none import NoNoise, NoNoiseParams
from steamlab.noise.perlin import Perlin, PerlinParams, improved_noise, seed_offsets


def test_zero_on_the_integer_lattice():
    rng = np.random.default_rng(0)
    for x, y, z in rng.integers(-600, 600, size=(200, 3)):
        assert improved_noise(float(x), float(y), float(z)) == 0.0


def test_matches_the_reference_java_value():
    # ImprovedNoise.noise(3.14, 42, 7) of Perlin's reference Java implementation
    assert improved_noise(3.14, 42.0, 7.0) == pytest.approx(0.13691995878400012, abs=1e-12)


def test_values_bounded_and_not_trivial():
    rng = np.random.default_rng(1)
    pts = rng.uniform(-300.0, 300.0, size=(20000, 3))
    vals = np.array([improved_noise(x, y, z) for x, y, z in pts])
    assert np.all(np.abs(vals) <= 1.1)
    assert vals.std() > 0.1 and abs(vals.mean()) < 0.02


def test_period_256_and_continuity():
    rng = np.random.default_rng(2)
    for x, y, z in rng.uniform(0.0, 50.0, size=(100, 3)):
        n = improved_noise(x, y, z)
        assert improved_noise(x + 256.0, y - 512.0, z + 256.0) == pytest.approx(n, abs=1e-9)
        # |grad| is bounded (a few units), so a 1e-7 step moves the value by < 1e-5
        assert abs(improved_noise(x + 1e-7, y, z) - n) < 1e-5


def grid_xy(n, h=1.0):
    return np.meshgrid((np.arange(n) + 0.5) * h, (np.arange(n) + 0.5) * h, indexing="xy")


def test_sample_deterministic_seeded_and_in_unit_interval():
    x, y = grid_xy(256)
    a, b, c = (np.empty_like(x) for _ in range(3))
    Perlin(PerlinParams(scale=8.0), seed=7).sample(x, y, 0.0, a)
    Perlin(PerlinParams(scale=8.0), seed=7).sample(x, y, 0.0, b)
    Perlin(PerlinParams(scale=8.0), seed=8).sample(x, y, 0.0, c)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)
    for n in (a, c):
        assert n.min() >= 0.0 and n.max() <= 1.0
        assert abs(n.mean() - 0.5) < 0.1  # 32 x 32 features
        assert n.std() > 0.05


def test_seed_offsets_are_fractional_and_deterministic():
    for seed in (0, 1, 2, 12345, -1):
        offs = seed_offsets(seed)
        assert offs == seed_offsets(seed)
        for o in offs:
            assert 0.0 <= o < 256.0 and 0.25 <= o % 1.0 < 0.75
    assert seed_offsets(0) != seed_offsets(1)


def test_sample_matches_the_raw_noise_and_speed_moves_the_pattern():
    x, y = grid_xy(16, h=0.7)
    params = PerlinParams(scale=5.0, speed=0.3)
    noise = Perlin(params, seed=3)
    out = np.empty_like(x)
    noise.sample(x, y, 2.0, out)
    ox, oy, oz = seed_offsets(3)
    ref = np.array(
        [
            [0.5 * (1 + improved_noise(xx / 5.0 + ox, yy / 5.0 + oy, oz + 0.3 * 2.0)) for xx, yy in zip(rx, ry)]
            for rx, ry in zip(x, y)
        ]
    )
    np.testing.assert_allclose(out, np.clip(ref, 0, 1), rtol=0, atol=1e-15)
    later = np.empty_like(x)
    noise.sample(x, y, 3.0, later)
    assert not np.allclose(out, later)
    static = Perlin(PerlinParams(scale=5.0, speed=0.0), seed=3)
    s0, s1 = np.empty_like(x), np.empty_like(x)
    static.sample(x, y, 0.0, s0)
    static.sample(x, y, 100.0, s1)
    assert np.array_equal(s0, s1)


def test_invalid_scale_raises():
    with pytest.raises(ValueError, match="noise.scale"):
        Perlin(PerlinParams(scale=0.0))


def test_none_gives_exactly_one_half():
    x, y = grid_xy(9)
    out = np.full_like(x, np.nan)
    NoNoise(NoNoiseParams(), seed=5).sample(x, y, 1.0, out)
    assert np.all(out == 0.5)
