"""No emitter noise: ``noise=none`` gives n = 0.5, the mean of n (docs/model.md#bottom-noise)."""

from __future__ import annotations

from dataclasses import dataclass

from steamlab.core.registry import register


@dataclass
class NoNoiseParams:
    name: str = "none"


@register("noise", "none", NoNoiseParams)
class NoNoise:
    """Uniform emitter: n(x, y, t) = 0.5 everywhere."""

    def __init__(self, params: NoNoiseParams, seed: int = 0, **context) -> None:
        self.params = params
        self.seed = int(seed)

    def sample(self, x, y, t, out) -> None:
        """Fill out with 0.5."""
        out.fill(0.5)
