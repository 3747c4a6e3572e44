"""Small value types shared by the plugin interfaces."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass
class SolveStats:
    """What a solver reports each step: iterations, relative residual, converged, seconds."""

    iterations: int = 0
    residual: float = 0.0
    converged: bool = True
    seconds: float = 0.0
