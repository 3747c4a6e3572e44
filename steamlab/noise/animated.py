"""``noise=animated``: Perlin noise whose pattern drifts in time, so the surface flickers."""

from __future__ import annotations

from dataclasses import dataclass

from steamlab.core.registry import register
from steamlab.noise.perlin import Perlin


@dataclass
class AnimatedParams:
    name: str = "animated"
    scale: float = 8.0  # feature size, grid length units
    speed: float = 0.05  # lattice units per unit time: a feature changes over ~1 / speed = 20 time units


@register("noise", "animated", AnimatedParams)
class Animated(Perlin):
    """n(x, y, t) as noise=perlin with the third lattice coordinate oz + speed t; the emitter
    re-samples it every step."""

    def __init__(self, params: AnimatedParams, seed: int = 0, **context) -> None:
        if params.speed == 0.0:
            raise ValueError("noise.speed=0 makes noise=animated static; use noise=perlin, or a speed != 0")
        super().__init__(params, seed=seed, **context)
