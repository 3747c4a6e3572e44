"""Exponential-relaxation drag (``drag=exponential``), stable for any dt.

dv_s/dt = -k (v_s - v_air) + g with k = C_D |v_s - v_air|^(beta - 1) (docs/model.md#drag-sign),
the air velocity v_air sampled at the droplet and held over the step.  With k frozen
at its start-of-step value the equation is linear and solved exactly:
v(dt) = v_air + (v_s - v_air) e^(-k dt) + g (1 - e^(-k dt)) / k  (v_s + g dt for k = 0).
For beta = 1 (k = C_D) this is the exact solution; for beta != 1 it is semi-implicit
(first order) and |v - v_air| never grows without gravity.  For beta < 1 and
v_s = v_air exactly the rate is infinite and the step ends at v_air (the limit of the
frozen-rate map), also under gravity; once the air at the droplet differs, the rate is
finite again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import prange

from steamlab.core.registry import register
from steamlab.kernels.interp import flat, periodic_mask, sample_velocity, velocity_clamped
from steamlab.kernels.jit import jit


@jit
def drag_rate(rx, ry, rz, C_D, beta):
    """Relaxation rate k = C_D |r|^(beta - 1) (1/time) for the relative velocity r; inf for beta < 1, r = 0."""
    if C_D == 0.0 or beta == 1.0:
        return C_D
    speed = math.sqrt(rx * rx + ry * ry + rz * rz)
    if speed == 0.0:
        return 0.0 if beta > 1.0 else math.inf
    return C_D * speed ** (beta - 1.0)


@jit(parallel=True)
def _exponential_kernel(x, y, z, vx, vy, vz, n, u, v, w, inv_h, dt, C_D, beta, gx, gy, gz, per):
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
        if k == 0.0:
            vx[p] += gx * dt
            vy[p] += gy * dt
            vz[p] += gz * dt
        else:
            # dt > 0 here, so k = inf gives decay 0 and gain 0: v -> v_air, never NaN
            decay = math.exp(-k * dt)
            gain = -math.expm1(-k * dt) / k
            vx[p] = ax + rx * decay + gx * gain
            vy[p] = ay + ry * decay + gy * gain
            vz[p] = az + rz * decay + gz * gain


def run_kernel(kernel, droplets, grid, u, v, w, dt, C_D, beta, gravity) -> None:
    """Run a drag law's kernel (the signature both laws' kernels have) on the first ``droplets.n`` droplets."""
    gx, gy, gz = gravity
    d = droplets
    kernel(
        d.x,
        d.y,
        d.z,
        d.vx,
        d.vy,
        d.vz,
        d.n,
        u,
        v,
        w,
        1.0 / grid.h,
        float(dt),
        float(C_D),
        float(beta),
        float(gx),
        float(gy),
        float(gz),
        periodic_mask(grid.codes),
    )


def check_drag_args(dt, C_D, beta) -> None:
    """Refuse a negative or non-finite dt, C_D < 0 or beta <= 0, naming the config key."""
    if not (math.isfinite(dt) and dt >= 0):
        raise ValueError(f"run.dt must be finite and >= 0, got {dt!r}")
    if not (math.isfinite(C_D) and C_D >= 0):
        raise ValueError(f"scene.C_D must be finite and >= 0, got {C_D!r}")
    if not (math.isfinite(beta) and beta > 0):
        raise ValueError(f"scene.beta must be finite and > 0, got {beta!r}")


@dataclass
class ExponentialParams:
    name: str = "exponential"


@register("drag", "exponential", ExponentialParams)
class ExponentialDrag:
    """Exponential relaxation toward the air velocity: exact for beta = 1, semi-implicit
    otherwise; stable for any dt."""

    def __init__(self, params: ExponentialParams, **context):
        self.params = params

    def update(self, droplets, grid, u, v, w, dt, C_D, beta, gravity) -> None:
        """Advance vx, vy, vz of the first ``droplets.n`` droplets by dt in place; gravity = (gx, gy, gz)."""
        check_drag_args(dt, C_D, beta)
        if dt == 0.0 or droplets.n == 0:
            return
        run_kernel(_exponential_kernel, droplets, grid, u, v, w, dt, C_D, beta, gravity)
