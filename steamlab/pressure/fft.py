"""``pressure=fft``: the exact fast Poisson solver for the box with walls and an open top.

In x and y the walls are homogeneous Neumann, so the 7-point operator is diagonalised by
the orthonormal cosine transform (DCT-II) along each of these axes, with eigenvalues
4 sin^2(pi m / 2n).  What remains per horizontal mode (mx, my) is a tridiagonal system
in z (Neumann floor, p = 0 in the ghost cell above the open top), solved by the Thomas
algorithm.  The solve is exact up to round-off (no iterations, no tolerance); its cost
is O(N (nx + ny)) with the transforms done as small dense matrix products, allocated
once per grid.  It applies to the grid kinds of steamlab.grid (side walls); any other
side kind is refused when the solver is built.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import prange

from ..grid import MacGrid
from ..kernels.jit import jit
from ..kernels.mac import enforce_walls, norm2, scaled_divergence, subtract_gradient
from ..registry import register
from ..types import SolveStats
from .iccg import matvec_dot

SUPPORTED_SIDES = ("wall",)


@dataclass
class FftParams:
    name: str = "fft"


def cosine_matrix(n: int) -> np.ndarray:
    """Orthonormal DCT-II matrix C[m, i] = s_m cos(pi m (i + 1/2) / n); C C^T = I."""
    m = np.arange(n)[:, None]
    i = np.arange(n)[None, :]
    c = np.cos(np.pi * m * (i + 0.5) / n) * np.sqrt(2.0 / n)
    c[0] /= np.sqrt(2.0)
    return c


@jit(parallel=True)
def _transform_xy(a, cx, cy, tmp, out, inverse):
    """out = (Cy (x) Cx) a per layer (or the transposes when ``inverse``)."""
    nz, ny, nx = a.shape
    for k in prange(nz):
        for j in range(ny):
            for m in range(nx):
                s = 0.0
                for i in range(nx):
                    s += (cx[i, m] if inverse else cx[m, i]) * a[k, j, i]
                tmp[k, j, m] = s
        for m in range(ny):
            for i in range(nx):
                s = 0.0
                for j in range(ny):
                    s += (cy[j, m] if inverse else cy[m, j]) * tmp[k, j, i]
                out[k, m, i] = s


@jit(parallel=True)
def _tridiagonal_z(bh, lam_x, lam_y, cp, out):
    """Per horizontal mode: (lam_x + lam_y + L_z) x = b, L_z the z part of the operator."""
    nz, ny, nx = bh.shape
    for j in prange(ny):
        for i in range(nx):
            lam = lam_x[i] + lam_y[j]
            for k in range(nz):
                nb = (1.0 if k > 0 else 0.0) + 1.0  # the neighbour above, or the top's ghost
                diag = lam + nb
                lower = -1.0 if k > 0 else 0.0
                upper = -1.0 if k < nz - 1 else 0.0
                if k == 0:
                    denom = diag
                    cp[0, j, i] = upper / denom
                    out[0, j, i] = bh[0, j, i] / denom
                else:
                    denom = diag - lower * cp[k - 1, j, i]
                    cp[k, j, i] = upper / denom
                    out[k, j, i] = (bh[k, j, i] - lower * out[k - 1, j, i]) / denom
            for k in range(nz - 2, -1, -1):
                out[k, j, i] -= cp[k, j, i] * out[k + 1, j, i]


@register("pressure", "fft", FftParams)
class FftSolver:
    """Exact projection: cosine transforms in x and y, a tridiagonal solve in z (one pass, no tolerance)."""

    def __init__(self, params: FftParams, grid: MacGrid | None = None, **context):
        self.params = params
        self.grid = None
        if grid is not None:
            self._setup(grid)

    def _setup(self, grid: MacGrid) -> None:
        if grid.sides not in SUPPORTED_SIDES:
            raise ValueError(f"pressure=fft solves the box with side walls only, not grid.sides={grid.sides!r}; "
                             "use pressure=iccg")
        self.grid = grid
        self.cx, self.cy = cosine_matrix(grid.nx), cosine_matrix(grid.ny)
        self.lam_x = 4.0 * np.sin(np.pi * np.arange(grid.nx) / (2 * grid.nx)) ** 2
        self.lam_y = 4.0 * np.sin(np.pi * np.arange(grid.ny) / (2 * grid.ny)) ** 2
        self.b, self.bh, self.tmp, self.cp, self.ph, self.r = (np.zeros(grid.shape) for _ in range(6))
        self.partial = np.zeros(grid.nz)

    def project(self, grid: MacGrid, u, v, w, dt: float, rho: float, p) -> SolveStats:
        """In place: p solves lap p = (rho/dt) div u* exactly; u -= (dt/rho) grad p."""
        t0 = time.perf_counter()
        if not (dt >= 0.0 and math.isfinite(dt)):
            raise ValueError(f"pressure projection needs a finite dt >= 0, got dt={dt!r}")
        if not (rho > 0.0 and math.isfinite(rho)):
            raise ValueError(f"pressure projection needs a finite density rho > 0, got rho={rho!r}")
        if dt == 0.0:
            return SolveStats(0, 0.0, True, time.perf_counter() - t0)
        if grid != self.grid:
            self._setup(grid)
        enforce_walls(u, v, w)
        bb = scaled_divergence(u, v, w, -grid.h * rho / dt, self.b, self.partial)
        if bb == 0.0:
            p[...] = 0.0
            return SolveStats(0, 0.0, True, time.perf_counter() - t0)
        if not math.isfinite(bb):
            return SolveStats(0, math.nan, False, time.perf_counter() - t0)
        _transform_xy(self.b, self.cx, self.cy, self.tmp, self.bh, False)
        _tridiagonal_z(self.bh, self.lam_x, self.lam_y, self.cp, self.ph)
        _transform_xy(self.ph, self.cx, self.cy, self.tmp, p, True)
        matvec_dot(p, self.r, self.partial)
        self.r -= self.b
        res = norm2(self.r, self.partial) / math.sqrt(bb)  # relative: ||A p - b|| / ||b||
        subtract_gradient(u, v, w, p, dt / (rho * grid.h))
        return SolveStats(1, res, True, time.perf_counter() - t0)
