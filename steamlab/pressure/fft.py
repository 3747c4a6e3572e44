"""``pressure=fft``: the exact fast Poisson solver, with the transform chosen by boundary kind.

Along x and y the 1D part of the 7-point operator is diagonalised by a transform that
depends on the side kind:

- wall (Neumann): the cosine transform DCT-II (inverse DCT-III), eigenvalues
  4 sin^2(pi m / 2n), m = 0..n-1;
- open (p = 0 in the ghost cell outside): the sine transform DST-I (its own inverse),
  eigenvalues 4 sin^2(pi (m + 1) / 2(n + 1));
- periodic: the real discrete Fourier transform in FFTPACK's half-complex order (the
  constant, then the cosine and sine of each wave number 2 pi m / n), eigenvalues
  4 sin^2(pi m / n), the same for a wave number's cosine and sine.

What remains per horizontal mode (mx, my) is a tridiagonal system in z (Neumann floor;
p = 0 in the ghost above an open top, Neumann under a wall top), solved by the Thomas
algorithm; the one singular mode of a closed box (the constant) is solved by recursion
from the floor and given zero mean.  The solve is exact up to round-off (no iterations,
no tolerance).  The transforms are ducc0's fast ones (the FFT library scipy's pocketfft
came from), O(N log n) per axis, into arrays allocated once per grid, on numba's thread
count; the forward transforms are unnormalised and the inverse ones divide by their
logical length, so that one undoes the other exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import ducc0
import numba
import numpy as np
from numba import prange

from steamlab.core.grid import OPEN, PERIODIC, WALL, MacGrid
from steamlab.core.protocols import capabilities
from steamlab.core.registry import register
from steamlab.kernels.jit import jit
from steamlab.kernels.mac import residual
from steamlab.pressure import Projection, Workspace


@dataclass
class FftParams:
    name: str = "fft"


def axis_eigenvalues(n: int, code: int) -> np.ndarray:
    """Eigenvalues of the 1D operator of one horizontal axis of ``n`` cells with side kind
    ``code``, in the order of :func:`transform_axis`'s coefficients (round-off zeros made 0)."""
    m = np.arange(n, dtype=float)
    if code == WALL:
        lam = 4.0 * np.sin(np.pi * m / (2 * n)) ** 2
    elif code == OPEN:
        lam = 4.0 * np.sin(np.pi * (m + 1) / (2 * (n + 1))) ** 2
    elif code == PERIODIC:
        wave = np.floor((m + 1) / 2)  # half-complex order: 0, 1, 1, 2, 2, ... (n // 2 last when n is even)
        lam = 4.0 * np.sin(np.pi * wave / n) ** 2
    else:
        raise ValueError(f"pressure=fft has no transform for boundary code {code}")
    lam[np.abs(lam) < 1e-14] = 0.0
    return lam


def transform_axis(a, out, axis: int, code: int, inverse: bool, nthreads: int = 1) -> None:
    """out = the transform of side kind ``code`` of ``a`` along ``axis`` (module docstring),
    or its inverse; ``out`` may be ``a``; both float32 or both float64."""
    ax = (axis,)
    if code == WALL:
        ducc0.fft.dct(a, 3 if inverse else 2, axes=ax, inorm=2 if inverse else 0, out=out, nthreads=nthreads)
    elif code == OPEN:
        ducc0.fft.dst(a, 1, axes=ax, inorm=2 if inverse else 0, out=out, nthreads=nthreads)
    elif code == PERIODIC:
        ducc0.fft.r2r_fftpack(a, ax, not inverse, not inverse, inorm=2 if inverse else 0, out=out, nthreads=nthreads)
    else:
        raise ValueError(f"pressure=fft has no transform for boundary code {code}")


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
    """The eigenvalues of the grid's two horizontal axes and the transform scratch, besides
    :class:`steamlab.pressure.Workspace`'s arrays."""

    def __init__(self, grid: MacGrid):
        super().__init__(grid)
        bx, by, _bt = self.codes
        self.lam_x = axis_eigenvalues(grid.nx, bx)
        self.lam_y = axis_eigenvalues(grid.ny, by)
        self.bh, self.cp, self.ph, self.r = (np.zeros(grid.shape) for _ in range(4))

    def transform(self, a, out, inverse: bool) -> None:
        """out = the x then y transforms of ``a`` (the y then x inverses when ``inverse``); ``out``
        may be ``a``."""
        bx, by, _bt = self.codes
        nt = numba.get_num_threads()
        first, second = ((1, by), (2, bx)) if inverse else ((2, bx), (1, by))
        transform_axis(a, out, first[0], first[1], inverse, nt)
        transform_axis(out, out, second[0], second[1], inverse, nt)


@register("pressure", "fft", FftParams)
class FftSolver(Projection):
    """Exact projection: transforms in x and y by side kind, a tridiagonal solve in z (one pass, no tolerance)."""

    WORK_CELLS = 6  # b, x, bh, cp, ph, r

    def make_workspace(self, grid: MacGrid) -> FftWorkspace:
        caps = capabilities(self)
        if grid.sides not in caps.sides or grid.top not in caps.tops:
            raise ValueError(
                f"pressure=fft has no transform for grid.sides={grid.sides!r}, grid.top={grid.top!r}; "
                f"it handles sides {', '.join(caps.sides)} and tops {', '.join(caps.tops)}"
            )
        return FftWorkspace(grid)

    def squared_norm(self, ws, a) -> float:
        # numpy's dot, as this solver has always taken a closed box's ||b||^2
        return float(np.dot(a.ravel(), a.ravel()))

    def solve_into(self, ws: FftWorkspace, p, bb: float) -> tuple[int, float, bool]:
        """p solves A p = b exactly (through ``ws.x`` unless p is float64 and C-contiguous); one
        pass, always converged."""
        x = p if p.dtype == np.float64 and p.flags.c_contiguous else ws.x
        ws.transform(ws.b, ws.bh, False)
        _tridiagonal_z(ws.bh, ws.lam_x, ws.lam_y, ws.cp, ws.ph, ws.codes[2] == OPEN)
        ws.transform(ws.ph, x, True)
        self.fix_constant(ws, x)
        if x is not p:
            p[...] = x
        res = math.sqrt(residual(ws.b, x, ws.r, *ws.codes, ws.partial) / bb)  # ||b - A p|| / ||b||, one pass
        return 1, float(res), True
