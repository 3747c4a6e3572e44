"""Forward-Euler drag (``drag=explicit``): first order, conditionally stable.

v_s += dt (-k (v_s - v_air) + g), k = C_D |v_s - v_air|^(beta - 1) (docs/model.md#drag-sign).
For beta = 1 the scheme is stable only for C_D dt < 2 (and monotone for C_D dt <= 1),
so it refuses C_D dt > max_kdt.  A reference and a cheap baseline for drag=exponential.
The rate k is drag=exponential's (:func:`steamlab.drag.exponential.drag_rate`); where it is
infinite (beta < 1 and v_s = v_air exactly) the force k (v_s - v_air) is taken as its limit 0,
C_D |v_s - v_air|^beta -> 0, so the step is v_s + dt g there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import prange

from steamlab.core.registry import register
from steamlab.drag.exponential import check_drag_args, drag_rate, run_kernel
from steamlab.kernels.interp import flat, sample_velocity, velocity_clamped
from steamlab.kernels.jit import jit


@jit(parallel=True)
def _explicit_kernel(x, y, z, vx, vy, vz, n, u, v, w, inv_h, dt, C_D, beta, gx, gy, gz, per):
    fu, fv, fw = flat(u), flat(v), flat(w)
    for p in prange(n):
        if per == 0:
            ax, ay, az = velocity_clamped(fu, fv, fw, x[p], y[p], z[p], inv_h)
        else:
            ax, ay, az = sample_velocity(u, v, w, x[p], y[p], z[p], inv_h, per)
        rx = vx[p] - ax
        ry = vy[p] - ay
        rz = vz[p] - az
        k = drag_rate(rx, ry, rz, C_D, beta)
        if k == math.inf:  # r = 0 with beta < 1: the force C_D |r|^beta vanishes (its limit)
            k = 0.0
        vx[p] += dt * (gx - k * rx)
        vy[p] += dt * (gy - k * ry)
        vz[p] += dt * (gz - k * rz)


@dataclass
class ExplicitDragParams:
    name: str = "explicit"
    max_kdt: float = 1.0


@register("drag", "explicit", ExplicitDragParams)
class ExplicitDrag:
    """Forward-Euler drag: first order, refuses C_D dt > max_kdt (unstable for C_D dt > 2)."""

    def __init__(self, params: ExplicitDragParams, dt=None, C_D=None, beta=None, **context):
        m = params.max_kdt
        if not (isinstance(m, (int, float)) and 0.0 < m <= 2.0):
            raise ValueError(f"drag.max_kdt must be in (0, 2] (forward Euler is unstable for k dt > 2), got {m!r}")
        self.params = params
        if dt is not None and C_D is not None and beta is not None:
            self._check_stiffness(dt, C_D, beta)

    def _check_stiffness(self, dt, C_D, beta) -> None:
        if beta == 1.0 and C_D * dt > self.params.max_kdt:
            raise ValueError(
                f"drag=explicit: scene.C_D * run.dt = {C_D!r} * {dt!r} = {C_D * dt!r} exceeds "
                f"drag.max_kdt = {self.params.max_kdt!r} (forward Euler is unstable for k dt > 2; "
                f"max_kdt must be in (0, 2]); use drag=exponential or a smaller run.dt"
            )

    def update(self, droplets, grid, u, v, w, dt, C_D, beta, gravity) -> None:
        """Advance vx, vy, vz of the first ``droplets.n`` droplets by one forward-Euler step; gravity = (gx, gy, gz)."""
        check_drag_args(dt, C_D, beta)
        self._check_stiffness(dt, C_D, beta)
        if dt == 0.0 or droplets.n == 0:
            return
        run_kernel(_explicit_kernel, droplets, grid, u, v, w, dt, C_D, beta, gravity)
