"""Simulation state: grid fields and droplet particles, allocated once, updated in place.

Fields (grid units; the thesis is dimensionless): ``T`` temperature, ``qv`` vapour
density, ``steam`` condensed-water density deposited from the droplets, ``p``
pressure, ``u, v, w`` face velocities; ``p_prev`` the pressure of the step before, held only
for an iterative solver's extrapolated warm start (``pressure.extrapolate``).  Each advected
field has a second buffer (``*_b``) so that a stage writes ``out`` while reading the input,
then swaps.
"""

from __future__ import annotations

import numpy as np

from steamlab.core.grid import MacGrid


class Droplets:
    """Steam droplets as a struct of arrays with a fixed capacity; the first ``n`` are alive.

    Positions x, y, z (grid length units), velocities vx, vy, vz, masses m (water mass,
    density x volume units).
    """

    def __init__(self, capacity: int, dtype=np.float64):
        if capacity < 0:
            raise ValueError(f"droplet capacity must be >= 0, got {capacity}")
        self.capacity = int(capacity)
        self.n = 0
        for name in ("x", "y", "z", "vx", "vy", "vz", "m"):
            setattr(self, name, np.zeros(self.capacity, dtype=dtype))

    def total_mass(self) -> float:
        return float(self.m[: self.n].sum())


class State:
    """All arrays of one run; nothing here is reallocated while stepping."""

    def __init__(self, grid: MacGrid, droplet_capacity: int, dtype=np.float64):
        self.grid = grid
        self.dtype = dtype
        z = grid.zeros
        self.T, self.T_b = z("c", dtype), z("c", dtype)
        self.qv, self.qv_b = z("c", dtype), z("c", dtype)
        self.steam = z("c", dtype)
        self.p = z("c", dtype)
        self.p_prev = None  # the previous step's pressure, when the solver extrapolates its warm start
        self.u, self.u_b = z("u", dtype), z("u", dtype)
        self.v, self.v_b = z("v", dtype), z("v", dtype)
        self.w, self.w_b = z("w", dtype), z("w", dtype)
        self.droplets = Droplets(droplet_capacity, dtype)
        self.step = 0
        self.time = 0.0

    def swap_scalar(self, name: str) -> None:
        a, b = getattr(self, name), getattr(self, name + "_b")
        setattr(self, name, b)
        setattr(self, name + "_b", a)

    def swap_velocity(self) -> None:
        self.u, self.u_b = self.u_b, self.u
        self.v, self.v_b = self.v_b, self.v
        self.w, self.w_b = self.w_b, self.w
