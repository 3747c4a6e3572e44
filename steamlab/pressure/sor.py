"""``pressure=sor``: red-black successive over-relaxation for the projection, every boundary kind.

The system is A p = b of :mod:`steamlab.pressure.jacobi` (A = -h^2 lap_h with the
boundary kinds, matrix-free).  The cells are coloured by the parity of i + j + k; one
sweep updates all red cells, then all black ones, each by

    p_c <- p_c + omega (b_c - (A p)_c) / d_c     (Gauss-Seidel for omega = 1).

A cell's neighbours in z always have the other colour (z is never periodic), so within
one colour the k-slabs are independent and run in parallel; inside a slab the cells are
visited in a fixed order.  Where a periodic side has an odd number of cells, two
neighbours across it share a colour and the later one sees the earlier's new value; the
order is still fixed, so the result is bit-identical for any thread count.

The default omega is Young's optimum for the slowest mode,

    omega = 2 / (1 + sqrt(1 - rho_J^2)),   rho_J = 1 - lambda_min(A) / d_max,

rho_J the spectral radius of the Jacobi iteration (I - D^-1 A with the interior diagonal
d_max = 6; the smaller diagonals of boundary cells make the true rho_J slightly smaller,
so this omega errs on the high side, where SOR's rate degrades gently), and
lambda_min(A) the smallest non-zero eigenvalue of A, the sum of the 1D eigenvalues of
the three axes (see :func:`axis_eigenvalues`):

- wall at both ends (n cells):      4 sin^2(pi m / 2n),            m = 0 .. n-1
- periodic:                         4 sin^2(pi m / n),             m = 0 .. n-1
- open at both ends:                4 sin^2(pi m / 2(n+1)),        m = 1 .. n
- wall below, open above (z):       4 sin^2(pi (2m-1) / 2(2n+1)), m = 1 .. n

For the default 64^3 box (side walls, open top) lambda_min = 4 sin^2(pi / 258) = 5.9e-4
and omega = 1.972; SOR then needs O(n) sweeps against Jacobi's O(n^2): at 64^3, from a
random divergence to 1e-8, 660 sweeps (0.9 s on one thread, 0.5 s on two) against
Jacobi's 52,000; at 16^3, 170 sweeps against 390 with omega = 1.8 and 3140 with
Gauss-Seidel (omega = 1).  The residual is
computed (one extra pass) every ``check_every`` sweeps.  The same sweep, with omega = 1 and
forward then reverse colour order, is the smoother of ``pressure=mgpcg``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numba import prange

from steamlab.core.grid import OPEN, PERIODIC, WALL, MacGrid
from steamlab.core.registry import register
from steamlab.kernels.jit import jit
from steamlab.kernels.krylov import box_residual, start
from steamlab.kernels.mac import SERIAL_CELLS, laplacian_diagonal_bc, residual_bc
from steamlab.pressure import Projection, Workspace, check_common, check_int
from steamlab.pressure.jacobi import neighbour_cell


@jit(inline="always")
def _relax(x, b, d, inv_d, omega, k, j, i, bx, by, bt):
    """Relax one cell (any position; the boundary cases by branches)."""
    s = neighbour_cell(x, k, j, i, bx, by, bt)
    x[k, j, i] += omega * ((b[k, j, i] + s) - d[k, j, i] * x[k, j, i]) * inv_d[k, j, i]


@jit(inline="always")
def _relax_row(x, b, d, inv_d, omega, k, j, i0, bx, by, bt, reverse):
    """Relax the cells i0, i0 + 2, ... of row (k, j).

    The interior cells of the row depend only on cells of the other colour, so their order
    does not matter and they run branch-free (missing y/z neighbours masked by a 0 weight);
    the end cells i = 0 and nx - 1 go through :func:`_relax`, the first before and the last
    after the interior (or the reverse), which keeps a serial order where an odd periodic
    row wraps a colour onto itself.
    """
    nz, ny, nx = x.shape
    k = np.int64(k)  # a prange index may be unsigned, and unsigned - signed is float in numba
    j = np.int64(j)
    jm = j - 1
    jp = j + 1
    if jm < 0:
        jm = ny - 1 if by == 1 else -1
    if jp > ny - 1:
        jp = 0 if by == 1 else -1
    cjm = 1.0 if jm >= 0 else 0.0
    cjp = 1.0 if jp >= 0 else 0.0
    ckm = 1.0 if k > 0 else 0.0
    ckp = 1.0 if k < nz - 1 else 0.0
    jm = jm if jm >= 0 else j
    jp = jp if jp >= 0 else j
    km = k - 1 if k > 0 else k
    kp = k + 1 if k < nz - 1 else k
    ilast = i0 + ((nx - 1 - i0) // 2) * 2  # the last cell of this colour in the row (< i0: none)
    lo_end = i0 == 0
    hi_end = ilast == nx - 1 and ilast >= i0 and ilast != 0
    i_first = i0 if i0 >= 1 else i0 + 2
    i_stop = ilast - 1 if hi_end else ilast + 1  # exclusive
    if lo_end and not reverse:
        _relax(x, b, d, inv_d, omega, k, j, 0, bx, by, bt)
    if hi_end and reverse:
        _relax(x, b, d, inv_d, omega, k, j, nx - 1, bx, by, bt)
    if i_first < i_stop:  # interior cells share one diagonal: two arrays fewer to stream
        dr = d[k, j, i_first]
        idr = inv_d[k, j, i_first]
    for i in range(i_first, i_stop, 2):
        s = (
            (x[k, j, i - 1] + x[k, j, i + 1])
            + (cjm * x[k, jm, i] + cjp * x[k, jp, i])
            + (ckm * x[km, j, i] + ckp * x[kp, j, i])
        )
        x[k, j, i] += omega * ((b[k, j, i] + s) - dr * x[k, j, i]) * idr
    if hi_end and not reverse:
        _relax(x, b, d, inv_d, omega, k, j, nx - 1, bx, by, bt)
    if lo_end and reverse:
        _relax(x, b, d, inv_d, omega, k, j, 0, bx, by, bt)


@jit(inline="always")
def _colour_slab(x, b, d, inv_d, omega, k, bx, by, bt, colour, reverse):
    ny = x.shape[1]
    for jj in range(ny):
        # The rows of one colour are independent but for rows 0 and ny - 1 across an odd periodic
        # side, so reverse moves only the last row first; all rows backwards ran 2x slower.
        j = (ny - 1 if jj == 0 else jj - 1) if reverse else jj
        _relax_row(x, b, d, inv_d, omega, k, j, (colour + j + k) & 1, bx, by, bt, reverse)


@jit(parallel=True)
def _colour_par(x, b, d, inv_d, omega, bx, by, bt, colour, reverse):
    for k in prange(x.shape[0]):
        _colour_slab(x, b, d, inv_d, omega, k, bx, by, bt, colour, reverse)


@jit
def _colour_ser(x, b, d, inv_d, omega, bx, by, bt, colour, reverse):
    for k in range(x.shape[0]):
        _colour_slab(x, b, d, inv_d, omega, k, bx, by, bt, colour, reverse)


@jit
def colour_pass(x, b, d, inv_d, omega, bx, by, bt, colour, reverse):
    """Relax every cell with (i + j + k) % 2 == colour in place; ``reverse`` relaxes, in each
    slab, the last row before the first (and the end cells of a row in the opposite order): the
    only pairs of one colour that are neighbours, across an odd periodic side, so that a reverse
    pass is the adjoint of a forward one there too.
    The slabs of one colour are independent: parallel over k (serial on small grids)."""
    if x.size <= SERIAL_CELLS:
        _colour_ser(x, b, d, inv_d, omega, bx, by, bt, colour, reverse)
    else:
        _colour_par(x, b, d, inv_d, omega, bx, by, bt, colour, reverse)


SWEEP_RUNS = 4  # runs of slabs per sweep (a constant: numba cannot cache a kernel that asks the thread count)


@jit(parallel=True)
def _sweep_par(x, b, d, inv_d, omega, bx, by, bt, reverse):
    """Both colours of one sweep (red then black, or black then red when ``reverse``) in one pass
    over memory: each of ``SWEEP_RUNS`` runs of slabs relaxes the first colour on slab m and the
    second on slab m - 1, whose neighbours of the first colour are then done; the two end slabs of
    each run, whose neighbours are another run's, take the second colour afterwards.  Slabs of one
    colour are independent, so this is bit for bit the two-pass sweep, for any thread count, with
    half its memory traffic."""
    nz = x.shape[0]
    first = 1 if reverse else 0
    second = 1 - first
    runs = min(SWEEP_RUNS, nz)
    for t in prange(runs):
        ka = t * nz // runs
        kb = (t + 1) * nz // runs
        for m in range(ka, kb + 1):
            for c in range(2):
                k = m if c == 0 else m - 1
                if (c == 0 and k < kb) or (c == 1 and ka < k < kb - 1):
                    _colour_slab(x, b, d, inv_d, omega, k, bx, by, bt, first if c == 0 else second, reverse)
    for t in prange(runs):
        ka = t * nz // runs
        kb = (t + 1) * nz // runs
        for e in range(2):
            k = ka if e == 0 else kb - 1
            if e == 0 or kb - 1 > ka:
                _colour_slab(x, b, d, inv_d, omega, k, bx, by, bt, second, reverse)


@jit
def sweep_forward(x, b, d, inv_d, omega, bx, by, bt):
    """One red-black sweep: red (colour 0) then black.  The colour is a run-time value: numba
    compiles a callee once for each literal argument it is called with."""
    if x.size <= SERIAL_CELLS:
        for colour in range(2):
            colour_pass(x, b, d, inv_d, omega, bx, by, bt, colour, False)
    else:
        _sweep_par(x, b, d, inv_d, omega, bx, by, bt, False)


@jit
def sweep_backward(x, b, d, inv_d, omega, bx, by, bt):
    """The adjoint of :func:`sweep_forward`: black then red, each in reverse order."""
    if x.size <= SERIAL_CELLS:
        for c in range(2):
            colour_pass(x, b, d, inv_d, omega, bx, by, bt, 1 - c, True)
    else:
        _sweep_par(x, b, d, inv_d, omega, bx, by, bt, True)


@jit
def sor_solve(b, bb, x, r, d, inv_d, omega, bx, by, bt, partial, tol, max_iter, check_every, warm):
    """Red-black SOR on A x = b in place (``r`` scratch); returns (sweeps, ||b - A x|| / ||b||)."""
    target = tol * tol * bb
    rr = start(box_residual, (bx, by, bt), b, bb, x, r, partial, warm, False)  # a worse warm start is dropped
    it = 0
    while rr > target and it < max_iter:
        sweep_forward(x, b, d, inv_d, omega, bx, by, bt)
        it += 1
        if it % check_every == 0 or it == max_iter:
            rr = residual_bc(b, x, r, bx, by, bt, partial)
            if rr != rr:
                break
    return it, math.sqrt(rr / bb)


# ---------------------------------------------------------------- spectra, for omega


def axis_eigenvalues(n: int, lo: int, hi: int) -> np.ndarray:
    """Sorted eigenvalues of the 1D part of A along an axis of n cells with end kinds lo, hi
    (codes of steamlab.core.grid; periodic means both)."""
    if lo == PERIODIC or hi == PERIODIC:
        lam = 4.0 * np.sin(np.pi * np.arange(n) / n) ** 2
    elif lo == WALL and hi == WALL:
        lam = 4.0 * np.sin(np.pi * np.arange(n) / (2 * n)) ** 2
    elif lo == OPEN and hi == OPEN:
        lam = 4.0 * np.sin(np.pi * np.arange(1, n + 1) / (2 * (n + 1))) ** 2
    else:  # one wall, one open end
        lam = 4.0 * np.sin(np.pi * (2 * np.arange(1, n + 1) - 1) / (2 * (2 * n + 1))) ** 2
    return np.sort(lam)


def axis_matrix(n: int, lo: int, hi: int) -> np.ndarray:
    """The dense 1D part of A (n x n), as :func:`steamlab.kernels.mac.laplacian_row_bc` builds it."""
    a = np.zeros((n, n))
    for i in range(n):  # n is one axis' length: a setup loop, not a loop over the cells
        for nb, code in ((i - 1, lo), (i + 1, hi)):
            if 0 <= nb < n:
                a[i, i] += 1.0
                a[i, nb] -= 1.0
            elif code == PERIODIC:
                a[i, i] += 1.0
                a[i, nb % n] -= 1.0
            elif code == OPEN:
                a[i, i] += 1.0
    return a


def grid_axes(grid: MacGrid):
    """((n, lo, hi) for z, y, x): the bottom is a wall, the sides share one kind."""
    bx, by, bt = grid.codes
    return ((grid.nz, WALL, bt), (grid.ny, by, by), (grid.nx, bx, bx))


def smallest_eigenvalue(grid: MacGrid) -> float:
    """The smallest non-zero eigenvalue of A on ``grid`` (the constant's 0 excluded for a closed box)."""
    eigs = [axis_eigenvalues(n, lo, hi)[:2] for n, lo, hi in grid_axes(grid)]
    sums = sorted(a + b + c for a in eigs[0] for b in eigs[1] for c in eigs[2])
    positive = [s for s in sums if s > 1e-12]
    return float(positive[0])


def optimal_omega(grid: MacGrid, d_max: float = 6.0) -> float:
    """Young's optimal SOR omega for the slowest mode of A on ``grid`` (module docstring)."""
    q = min(smallest_eigenvalue(grid) / d_max, 1.0)  # 1 - rho_J
    return 2.0 / (1.0 + math.sqrt(q * (2.0 - q)))  # sqrt(1 - rho_J^2) = sqrt((1 - rho)(1 + rho))


# ---------------------------------------------------------------- the plugin


@dataclass
class SorParams:
    """``tol``: relative residual ||b - A p|| / ||b|| to reach; ``max_iter``: sweep cap;
    ``warm_start``: start from the previous pressure (``extrapolate``: from 2 p^n - p^(n-1),
    docs/numerics.md#warm-start); ``omega``: relaxation in (0, 2), or null
    for the grid's optimum; ``check_every``: sweeps between residual checks."""

    name: str = "sor"
    tol: float = 1e-6
    max_iter: int = 2000
    warm_start: bool = True
    extrapolate: bool = True
    omega: Optional[float] = None
    check_every: int = 10


class SorWorkspace(Workspace):
    """A's diagonal ``d``, its inverse, a residual array and the grid's omega besides
    :class:`steamlab.pressure.Workspace`'s arrays."""

    def __init__(self, grid: MacGrid, omega):
        super().__init__(grid)
        self.d = np.zeros(grid.shape)
        laplacian_diagonal_bc(self.d, *self.codes)
        self.inv_d = 1.0 / self.d
        self.r = np.zeros(grid.shape)
        self.omega = optimal_omega(grid, float(self.d.max())) if omega is None else float(omega)


@register("pressure", "sor", SorParams)
class SorSolver(Projection):
    """Red-black SOR (matrix-free, warm-started), omega optimal for the grid by default; O(n) sweeps."""

    WORK_CELLS = 5  # b, x, d, inv_d, r

    def check_params(self, params) -> None:
        check_common(params)
        om = params.omega
        if om is not None and not (isinstance(om, (int, float)) and not isinstance(om, bool) and 0.0 < om < 2.0):
            raise ValueError(
                f"pressure.omega={om!r} is not allowed: SOR needs 0 < omega < 2 (or null for the grid's optimum)"
            )
        check_int(params.check_every, "check_every")

    def make_workspace(self, grid: MacGrid) -> SorWorkspace:
        return SorWorkspace(grid, self.params.omega)

    def solve(self, ws: SorWorkspace, x, bb: float) -> tuple[int, float]:
        pr = self.params
        return sor_solve(
            ws.b,
            bb,
            x,
            ws.r,
            ws.d,
            ws.inv_d,
            ws.omega,
            *ws.codes,
            ws.partial,
            float(pr.tol),
            int(pr.max_iter),
            int(pr.check_every),
            bool(pr.warm_start),
        )

    def omega(self, grid: MacGrid) -> float:
        """The relaxation factor used on ``grid``."""
        return self.workspace(grid).omega
