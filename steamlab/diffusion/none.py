"""No diffusion: ``diffusion=none`` copies q to out."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from steamlab.core.protocols import EVERY_BOX_AND_SOLIDS, SolveStats
from steamlab.core.registry import register


@dataclass
class NoDiffusionParams:
    name: str = "none"


@register("diffusion", "none", NoDiffusionParams)
class NoDiffusion:
    """Diffusion switched off: out = q (0 iterations), for any array location and boundary."""

    CAPABILITIES = EVERY_BOX_AND_SOLIDS

    def __init__(self, params: NoDiffusionParams, grid=None, dt=None, **context) -> None:
        self.params = params

    def diffuse(self, grid, q, coeff, dt, out, bc=None, loc: str = "c") -> SolveStats:
        """out = q."""
        t0 = time.perf_counter()
        np.copyto(out, q)
        return SolveStats(iterations=0, residual=0.0, converged=True, seconds=time.perf_counter() - t0)
