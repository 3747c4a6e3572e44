"""fbm, white and animated noise: each against what defines it."""

from __future__ import annotations

import numpy as np
import pytest

from steamlab.noise.animated import Animated, AnimatedParams
from steamlab.noise.fbm import Fbm, FbmParams
from steamlab.noise.perlin import Perlin, PerlinParams, improved_noise
from steamlab.noise.white import White, WhiteParams

X, Y = np.meshgrid(np.arange(48) + 0.5, np.arange(40) + 0.5)


def sample(noise, t=0.0):
    out = np.empty_like(X)
    noise.sample(X, Y, t, out)
    return out


def test_fbm_is_the_normalised_octave_sum():
    f = Fbm(FbmParams(octaves=3, scale=8.0, lacunarity=2.0, gain=0.5), seed=3)
    got = sample(f)
    s = np.zeros_like(X)
    for o, (ox, oy, oz) in enumerate(f.offsets):
        s += 0.5**o * np.vectorize(improved_noise)(X * 2**o / 8.0 + ox, Y * 2**o / 8.0 + oy, oz)
    np.testing.assert_allclose(got, np.clip(0.5 * (1 + s / 1.75), 0, 1), atol=1e-12)
    assert 0.0 <= got.min() and got.max() <= 1.0
    assert np.array_equal(got, sample(Fbm(FbmParams(octaves=3), seed=3)))
    assert not np.array_equal(got, sample(Fbm(FbmParams(octaves=3), seed=4)))


def test_fbm_has_more_fine_detail_than_one_octave():
    one, four = sample(Fbm(FbmParams(octaves=1), seed=1)), sample(Fbm(FbmParams(octaves=4), seed=1))
    rough = lambda a: np.abs(np.diff(a, axis=1)).mean() / a.std()  # noqa: E731
    assert rough(four) > 1.3 * rough(one)


def test_white_is_constant_per_block_uniform_and_seeded():
    a = sample(White(WhiteParams(scale=4.0), seed=1))
    blocks = a.reshape(10, 4, 12, 4)
    assert np.all(blocks == blocks[:, :1, :, :1])
    cells = sample(White(WhiteParams(scale=1.0), seed=1))
    assert abs(cells.mean() - 0.5) < 0.03 and cells.min() >= 0.0 and cells.max() < 1.0
    assert abs(np.corrcoef(cells[:, :-1].ravel(), cells[:, 1:].ravel())[0, 1]) < 0.1
    assert not np.array_equal(cells, sample(White(WhiteParams(scale=1.0), seed=2)))


def test_animated_changes_in_time_and_equals_perlin_at_t0():
    an = Animated(AnimatedParams(speed=0.05), seed=5)
    assert an.time_dependent and not Perlin(PerlinParams(), seed=5).time_dependent
    assert np.array_equal(sample(an, 0.0), sample(Perlin(PerlinParams(), seed=5), 0.0))
    assert not np.array_equal(sample(an, 0.0), sample(an, 10.0))
    with pytest.raises(ValueError, match="noise.speed"):
        Animated(AnimatedParams(speed=0.0))
