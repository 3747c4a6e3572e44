"""Explicit (forward Euler) diffusion of cell-centred scalars: ``diffusion=explicit``.

dq/dt = div(D grad q) in flux form on the 7-point stencil: the flux through the face
between cells a and b is D_f (q_b - q_a) / h, with D_f the arithmetic mean of the two
cell coefficients (or the float D).  Faces on the domain boundary carry no flux, so the
total of q is conserved to round-off.  Forward Euler in 3-D is stable (and keeps the
maximum principle) for dt <= dt_lim = h^2 / (6 D_max).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numba
import numpy as np

from ..kernels.jit import jit
from ..registry import register
from ..types import SolveStats


class DiffusionStabilityError(ValueError):
    """dt exceeds what forward Euler may take with the configured sub-stepping."""


@dataclass
class ExplicitParams:
    name: str = "explicit"
    substep: bool = True
    safety: float = 0.9
    max_substeps: int = 64


@jit(parallel=True)
def _step_const(q, d, lam, out):
    """One forward-Euler step with a uniform coefficient d; lam = dt / h^2."""
    nz, ny, nx = q.shape
    for k in numba.prange(nz):
        for j in range(ny):
            for i in range(nx):
                c = q[k, j, i]
                acc = 0.0
                if i > 0:
                    acc += d * (q[k, j, i - 1] - c)
                if i < nx - 1:
                    acc += d * (q[k, j, i + 1] - c)
                if j > 0:
                    acc += d * (q[k, j - 1, i] - c)
                if j < ny - 1:
                    acc += d * (q[k, j + 1, i] - c)
                if k > 0:
                    acc += d * (q[k - 1, j, i] - c)
                if k < nz - 1:
                    acc += d * (q[k + 1, j, i] - c)
                out[k, j, i] = c + lam * acc


@jit(parallel=True)
def _step_var(q, coeff, lam, out):
    """One forward-Euler step with cell coefficients; face value = mean of its two cells; lam = dt / h^2."""
    nz, ny, nx = q.shape
    for k in numba.prange(nz):
        for j in range(ny):
            for i in range(nx):
                c = q[k, j, i]
                dc = coeff[k, j, i]
                acc = 0.0
                if i > 0:
                    acc += 0.5 * (dc + coeff[k, j, i - 1]) * (q[k, j, i - 1] - c)
                if i < nx - 1:
                    acc += 0.5 * (dc + coeff[k, j, i + 1]) * (q[k, j, i + 1] - c)
                if j > 0:
                    acc += 0.5 * (dc + coeff[k, j - 1, i]) * (q[k, j - 1, i] - c)
                if j < ny - 1:
                    acc += 0.5 * (dc + coeff[k, j + 1, i]) * (q[k, j + 1, i] - c)
                if k > 0:
                    acc += 0.5 * (dc + coeff[k - 1, j, i]) * (q[k - 1, j, i] - c)
                if k < nz - 1:
                    acc += 0.5 * (dc + coeff[k + 1, j, i]) * (q[k + 1, j, i] - c)
                out[k, j, i] = c + lam * acc


@jit
def coeff_range(coeff):
    """(min, max) of a coefficient array, serially (deterministic); NaN if any entry is NaN."""
    nz, ny, nx = coeff.shape
    lo = math.inf
    hi = -math.inf
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                v = coeff[k, j, i]
                if v != v:
                    return math.nan, math.nan
                lo = min(lo, v)
                hi = max(hi, v)
    return lo, hi


def stability_limit(h: float, d_max: float) -> float:
    """Forward-Euler limit in 3-D, dt_lim = h^2 / (6 D_max) (inf for D_max = 0)."""
    return math.inf if d_max == 0.0 else h * h / (6.0 * d_max)


@register("diffusion", "explicit", ExplicitParams)
class Explicit:
    """Forward-Euler diffusion with automatic sub-stepping.

    Rule: with dt_lim = h^2 / (6 D_max), a step dt is split into
    n_sub = ceil(dt / (safety * dt_lim)) equal sub-steps (at least 1; a ratio within
    1e-12 relative above an integer counts as that integer, against round-off).
    If substep is False and n_sub > 1, or n_sub > max_substeps, ``diffuse`` raises
    DiffusionStabilityError (a ValueError) naming D_max, dt and dt_lim.
    With safety <= 1 every sub-step is a convex combination of neighbours: no new extrema.
    """

    def __init__(self, params: ExplicitParams, grid=None, dt=None, **context) -> None:
        if not (0.0 < params.safety <= 1.0):
            raise ValueError(f"diffusion.safety must be in (0, 1], got {params.safety!r}")
        if int(params.max_substeps) != params.max_substeps or params.max_substeps < 1:
            raise ValueError(f"diffusion.max_substeps must be a positive integer, got {params.max_substeps!r}")
        self.params = params
        self._scratch = None if grid is None else grid.zeros("c")

    def substeps(self, dt: float, d_max: float, h: float) -> int:
        """Number of sub-steps for dt by the rule above; raises DiffusionStabilityError."""
        dt_lim = stability_limit(h, d_max)
        p = self.params
        n_sub = max(1, math.ceil(dt / (p.safety * dt_lim) * (1.0 - 1e-12)))
        if n_sub > 1 and not p.substep:
            raise DiffusionStabilityError(
                f"diffusion=explicit: dt={dt:.6g} exceeds the forward-Euler limit safety*dt_lim = "
                f"{p.safety:g}*{dt_lim:.6g} (dt_lim = h^2/(6 D_max), D_max={d_max:.6g}, h={h:.6g}); "
                f"set diffusion.substep=true (would take {n_sub} sub-steps) or use a smaller run.dt "
                f"(<= {p.safety * dt_lim:.6g})"
            )
        if n_sub > p.max_substeps:
            raise DiffusionStabilityError(
                f"diffusion=explicit: dt={dt:.6g} needs {n_sub} sub-steps of the forward-Euler limit "
                f"safety*dt_lim = {p.safety:g}*{dt_lim:.6g} (dt_lim = h^2/(6 D_max), D_max={d_max:.6g}, "
                f"h={h:.6g}), more than diffusion.max_substeps={p.max_substeps}; use a smaller run.dt "
                f"or raise diffusion.max_substeps"
            )
        return n_sub

    def _buffer(self, q: np.ndarray) -> np.ndarray:
        if self._scratch is None or self._scratch.shape != q.shape or self._scratch.dtype != q.dtype:
            self._scratch = np.empty_like(q)
        return self._scratch

    def diffuse(self, grid, q, coeff, dt, out) -> SolveStats:
        """out = q after dt of dq/dt = div(coeff grad q) (coeff a float or a cell array, length^2/time)."""
        t0 = time.perf_counter()
        if q.shape != grid.shape or out.shape != grid.shape:
            raise ValueError(f"diffusion: q {q.shape} and out {out.shape} must have the grid shape {grid.shape}")
        if np.may_share_memory(q, out):
            raise ValueError("diffusion: out must not alias q")
        dt = float(dt)
        if not (dt >= 0.0 and math.isfinite(dt)):
            raise ValueError(f"diffusion: dt must be finite and >= 0, got {dt!r}")
        scalar = np.ndim(coeff) == 0
        if scalar:
            d_min = d_max = float(coeff)
        else:
            if coeff.shape != grid.shape:
                raise ValueError(f"diffusion: coeff {coeff.shape} must have the grid shape {grid.shape}")
            d_min, d_max = coeff_range(coeff)
        if not (d_min >= 0.0 and math.isfinite(d_max)):
            raise ValueError(f"diffusion: the coefficient must be finite and >= 0, got range [{d_min}, {d_max}]")
        if dt == 0.0 or d_max == 0.0:
            np.copyto(out, q)
            return SolveStats(iterations=0, residual=0.0, converged=True, seconds=time.perf_counter() - t0)
        h = grid.h
        n_sub = self.substeps(dt, d_max, h)
        lam = (dt / n_sub) / (h * h)
        scratch = self._buffer(q) if n_sub > 1 else None
        src = q
        for s in range(n_sub):
            # ping-pong so that the last sub-step writes into out
            dst = out if (n_sub - 1 - s) % 2 == 0 else scratch
            if scalar:
                _step_const(src, d_max, lam, dst)
            else:
                _step_var(src, coeff, lam, dst)
            src = dst
        return SolveStats(iterations=n_sub, residual=0.0, converged=True, seconds=time.perf_counter() - t0)
