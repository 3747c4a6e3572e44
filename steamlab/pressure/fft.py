"""``pressure=fft``: the exact fast Poisson solver, with the transform chosen by boundary kind.

Along x and y the 1D part of the 7-point operator is diagonalised by an orthonormal
transform that depends on the side kind:

- wall (Neumann): the cosine transform DCT-II, eigenvalues 4 sin^2(pi m / 2n), m = 0..n-1;
- open (p = 0 in the ghost cell outside): the sine transform DST-I,
  eigenvalues 4 sin^2(pi (m + 1) / 2(n + 1));
- periodic: the real discrete Fourier transform (cosines and sines of 2 pi m i / n),
  eigenvalues 4 sin^2(pi m / n).

What remains per horizontal mode (mx, my) is a tridiagonal system in z (Neumann floor;
p = 0 in the ghost above an open top, Neumann under a wall top), solved by the Thomas
algorithm; the one singular mode of a closed box (the constant) is solved by recursion
from the floor and given zero mean.  The solve is exact up to round-off (no iterations,
no tolerance); its cost is O(N (nx + ny)) with the transforms done as dense matrix
products by numpy's BLAS (about 10 times plain loops at 128^3), the matrices allocated
once per grid.  It applies to every box of steamlab.core.grid;
grids with obstacles or other boundary kinds would be refused.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import prange

from steamlab.core.grid import OPEN, PERIODIC, WALL, MacGrid
from steamlab.core.protocols import capabilities
from steamlab.core.registry import register
from steamlab.kernels.jit import jit
from steamlab.kernels.mac import laplacian_apply_bc, norm2
from steamlab.pressure import Projection, Workspace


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


def sine_matrix(n: int) -> np.ndarray:
    """Orthonormal DST-I matrix S[m, i] = sqrt(2 / (n + 1)) sin(pi (m + 1)(i + 1) / (n + 1))."""
    m = np.arange(1, n + 1)[:, None]
    i = np.arange(1, n + 1)[None, :]
    return np.sin(np.pi * m * i / (n + 1)) * np.sqrt(2.0 / (n + 1))


def fourier_matrix(n: int) -> np.ndarray:
    """Orthonormal real DFT matrix: row 0 constant, then cos and sin of 2 pi m i / n pairs
    (m = 1 .. n // 2; for even n the last row is the alternating cosine)."""
    i = np.arange(n)
    rows = [np.full(n, 1.0 / np.sqrt(n))]
    for m in range(1, n // 2 + 1):
        if 2 * m == n:
            rows.append(np.cos(np.pi * i) / np.sqrt(n))
        else:
            rows.append(np.cos(2 * np.pi * m * i / n) * np.sqrt(2.0 / n))
            rows.append(np.sin(2 * np.pi * m * i / n) * np.sqrt(2.0 / n))
    return np.array(rows)


def fourier_eigenvalues(n: int) -> np.ndarray:
    """Eigenvalues of the periodic 1D operator in the row order of :func:`fourier_matrix`."""
    ms = [0]
    for m in range(1, n // 2 + 1):
        ms.extend([m] if 2 * m == n else [m, m])
    return 4.0 * np.sin(np.pi * np.array(ms, dtype=float) / n) ** 2


def axis_transform(n: int, code: int) -> tuple[np.ndarray, np.ndarray]:
    """(T, lam): the orthonormal transform (rows = eigenvectors) of the 1D operator of one
    horizontal axis of ``n`` cells with side kind ``code``, and its eigenvalues."""
    m = np.arange(n)
    if code == WALL:
        return cosine_matrix(n), 4.0 * np.sin(np.pi * m / (2 * n)) ** 2
    if code == OPEN:
        return sine_matrix(n), 4.0 * np.sin(np.pi * (m + 1) / (2 * (n + 1))) ** 2
    if code == PERIODIC:
        return fourier_matrix(n), fourier_eigenvalues(n)
    raise ValueError(f"pressure=fft has no transform for boundary code {code}")


@jit(parallel=True)
def transform_xy(a, cx, cy, tmp, out, inverse):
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
def _tridiagonal_z(bh, lam_x, lam_y, cp, out, open_top):
    """Per horizontal mode: (lam_x + lam_y + L_z) x = b, L_z the z part of the operator.

    Under a wall top the constant mode (lam = 0) is singular; b's mean is zero there,
    and x is found by recursion from the floor and then given zero mean.
    """
    nz, ny, nx = bh.shape
    for j in prange(ny):
        for i in range(nx):
            lam = lam_x[i] + lam_y[j]
            if lam == 0.0 and not open_top:
                out[0, j, i] = 0.0
                if nz > 1:
                    out[1, j, i] = -bh[0, j, i]
                for k in range(1, nz - 1):
                    out[k + 1, j, i] = 2.0 * out[k, j, i] - out[k - 1, j, i] - bh[k, j, i]
                mean = 0.0
                for k in range(nz):
                    mean += out[k, j, i]
                mean /= nz
                for k in range(nz):
                    out[k, j, i] -= mean
                continue
            for k in range(nz):
                nb = (1.0 if k > 0 else 0.0) + (1.0 if (k < nz - 1 or open_top) else 0.0)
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


class FftWorkspace(Workspace):
    """The transforms and eigenvalues of the grid's two horizontal axes and the transform
    scratch, besides :class:`steamlab.pressure.Workspace`'s arrays."""

    def __init__(self, grid: MacGrid):
        super().__init__(grid)
        bx, by, bt = self.codes
        self.cx, self.lam_x = axis_transform(grid.nx, bx)
        self.cy, self.lam_y = axis_transform(grid.ny, by)
        # the transforms as matrix products (numpy's BLAS, into preallocated arrays)
        self.cxT, self.cyT = np.ascontiguousarray(self.cx.T), np.ascontiguousarray(self.cy.T)
        self.lam_x[np.abs(self.lam_x) < 1e-14] = 0.0
        self.lam_y[np.abs(self.lam_y) < 1e-14] = 0.0
        self.bh, self.tmp, self.cp, self.ph, self.r = (np.zeros(grid.shape) for _ in range(5))

    def transform(self, a, out, inverse: bool) -> None:
        """out = (Cy (x) Cx) a per layer (the transposes when ``inverse``), by BLAS matrix products;
        :func:`transform_xy` is the same in numba loops (kept as the tests' twin)."""
        if inverse:
            np.matmul(a, self.cx, out=self.tmp)
            np.matmul(self.cyT, self.tmp, out=out)
        else:
            np.matmul(a, self.cxT, out=self.tmp)
            np.matmul(self.cy, self.tmp, out=out)


@register("pressure", "fft", FftParams)
class FftSolver(Projection):
    """Exact projection: transforms in x and y by side kind, a tridiagonal solve in z (one pass, no tolerance)."""

    def make_workspace(self, grid: MacGrid) -> FftWorkspace:
        caps = capabilities(self)
        if grid.sides not in caps.sides or grid.top not in caps.tops:
            raise ValueError(
                f"pressure=fft has no transform for grid.sides={grid.sides!r}, grid.top={grid.top!r}; "
                f"it handles sides {', '.join(caps.sides)} and tops {', '.join(caps.tops)}"
            )
        return FftWorkspace(grid)

    def squared_norm(self, ws, a) -> float:
        # numpy's dot, as this solver has always taken a closed box's ||b||^2 (bit-identical runs)
        return float(np.dot(a.ravel(), a.ravel()))

    def solve_into(self, ws: FftWorkspace, p, bb: float) -> tuple[int, float, bool]:
        """p solves A p = b exactly (into p itself, whatever its dtype); one pass, always converged."""
        ws.transform(ws.b, ws.bh, False)
        _tridiagonal_z(ws.bh, ws.lam_x, ws.lam_y, ws.cp, ws.ph, ws.codes[2] == OPEN)
        ws.transform(ws.ph, p, True)
        self.fix_constant(ws, p)
        laplacian_apply_bc(p, ws.r, *ws.codes, ws.partial)
        ws.r -= ws.b
        res = norm2(ws.r, ws.partial) / math.sqrt(bb)  # relative: ||A p - b|| / ||b||
        return 1, float(res), True
