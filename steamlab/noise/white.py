"""``noise=white``: independent uniform values per block of ``scale`` x ``scale`` cells."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba

from steamlab.core.registry import register
from steamlab.kernels.jit import jit
from steamlab.physics.rng import uniform


@dataclass
class WhiteParams:
    name: str = "white"
    scale: float = 1.0  # block size in grid length units (1: a value per cell of h = 1)


@jit(parallel=True)
def _white_kernel(x, y, inv_scale, seed, out):
    nj, ni = out.shape
    for j in numba.prange(nj):
        for i in range(ni):
            bx = int(math.floor(x[j, i] * inv_scale))
            by = int(math.floor(y[j, i] * inv_scale))
            out[j, i] = uniform(seed, 0, (by & 0xFFFFF) * 1048576 + (bx & 0xFFFFF), 0)


@register("noise", "white", WhiteParams)
class White:
    """n uniform in [0, 1), constant on each block, independent between blocks; a pure function of the seed."""

    time_dependent = False

    def __init__(self, params: WhiteParams, seed: int = 0, **context) -> None:
        if not (math.isfinite(params.scale) and params.scale > 0.0):
            raise ValueError(f"noise.scale must be a positive finite length, got {params.scale!r}")
        self.params = params
        self.seed = int(seed)

    def sample(self, x, y, t, out) -> None:
        """Write n in [0, 1) at (x, y) (2-D arrays, grid length units) into out; t is ignored."""
        if x.shape != out.shape or y.shape != out.shape or out.ndim != 2:
            raise ValueError(f"noise: x {x.shape}, y {y.shape} and out {out.shape} must be equal 2-D shapes")
        _white_kernel(x, y, 1.0 / self.params.scale, self.seed, out)
