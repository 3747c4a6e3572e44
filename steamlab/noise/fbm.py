"""``noise=fbm``: fractional Brownian motion, a sum of Perlin octaves, normalised to [0, 1]."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from steamlab.core.registry import register
from steamlab.kernels.jit import jit
from steamlab.noise.perlin import improved_noise, seed_offsets


@dataclass
class FbmParams:
    name: str = "fbm"
    scale: float = 8.0  # feature size of the first octave, grid length units
    octaves: int = 4
    lacunarity: float = 2.0  # frequency ratio between octaves
    gain: float = 0.5  # amplitude ratio between octaves
    speed: float = 0.0  # lattice units per unit time of the third coordinate (0: static)


@jit(parallel=True)
def _fbm_kernel(x, y, inv_scale, offsets, z, lacunarity, gain, out):
    nj, ni = out.shape
    n_oct = offsets.shape[0]
    norm = 0.0
    a = 1.0
    for _ in range(n_oct):
        norm += a
        a *= gain
    for j in numba.prange(nj):
        for i in range(ni):
            s = 0.0
            a = 1.0
            f = inv_scale
            for o in range(n_oct):
                s += a * improved_noise(x[j, i] * f + offsets[o, 0], y[j, i] * f + offsets[o, 1], z + offsets[o, 2])
                a *= gain
                f *= lacunarity
            out[j, i] = min(max(0.5 * (1.0 + s / norm), 0.0), 1.0)


@register("noise", "fbm", FbmParams)
class Fbm:
    """n = clip((1 + sum_o g^o noise(l^o x / scale + o_o, ...) / sum_o g^o) / 2, 0, 1),
    offsets per octave from the seed."""

    def __init__(self, params: FbmParams, seed: int = 0, **context) -> None:
        if not (math.isfinite(params.scale) and params.scale > 0.0):
            raise ValueError(f"noise.scale must be a positive finite length, got {params.scale!r}")
        if not 1 <= params.octaves <= 16:
            raise ValueError(f"noise.octaves={params.octaves!r} is not allowed: 1 to 16 octaves")
        if not (params.lacunarity > 0.0 and 0.0 < params.gain <= 1.0):
            raise ValueError(
                f"noise.lacunarity must be > 0 and noise.gain in (0, 1], got {params.lacunarity!r}, {params.gain!r}"
            )
        self.params = params
        self.offsets = np.array([seed_offsets(int(seed) + 7919 * o) for o in range(params.octaves)])
        self.time_dependent = params.speed != 0.0

    def sample(self, x, y, t, out) -> None:
        """Write n in [0, 1] at (x, y) (2-D arrays, grid length units) at time t into out."""
        if x.shape != out.shape or y.shape != out.shape or out.ndim != 2:
            raise ValueError(f"noise: x {x.shape}, y {y.shape} and out {out.shape} must be equal 2-D shapes")
        p = self.params
        _fbm_kernel(x, y, 1.0 / p.scale, self.offsets, p.speed * float(t), p.lacunarity, p.gain, out)
