"""Kinematic mode (``scene.kinematic=true``, docs/scenes.md#validation): the velocity is prescribed
(``scene.initial.velocity``) and held for the whole run. No force acts, the velocity is neither
advected nor diffused nor projected; temperature, vapour and droplets move in it as usual. This is
how a transport scheme is checked on its own (Zalesak's disk in a rigid rotation).

The stepper keeps its one list of stages: it swaps these two objects in for the advection plugin's
velocity work and the pressure solver, so nothing in the step branches on the mode.
"""

from __future__ import annotations

import numpy as np

from steamlab.core.protocols import SolveStats


class HeldAdvection:
    """The run's advection plugin for the scalars; the velocity's "advection" writes the held field."""

    def __init__(self, plugin, u: np.ndarray, v: np.ndarray, w: np.ndarray):
        self.plugin = plugin
        self.held = (u.copy(), v.copy(), w.copy())

    def advect_scalar(self, *args, **kwargs):
        return self.plugin.advect_scalar(*args, **kwargs)

    def advect_velocity(self, grid, u, v, w, dt, u_out, v_out, w_out, *args, **kwargs) -> None:
        """u_out, v_out, w_out = the prescribed velocity (the stepper then swaps them in)."""
        for out, a in zip((u_out, v_out, w_out), self.held):
            np.copyto(out, a)

    def __getattr__(self, name):  # anything else the run asks of the plugin
        return getattr(self.plugin, name)


class HeldVelocity:
    """In place of the pressure solver: the prescribed velocity is not projected (no work, no iterations)."""

    def project(self, *args, **kwargs) -> SolveStats:
        return SolveStats(iterations=0, residual=0.0, converged=True)
