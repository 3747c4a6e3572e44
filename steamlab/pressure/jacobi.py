"""``pressure=jacobi``: weighted Jacobi iteration for the projection, matrix-free, every boundary kind.

The system is the one of :mod:`steamlab.pressure.iccg`, A p = b with A = -h^2 lap_h
(the operator of :mod:`steamlab.kernels.mac`: -1 to each neighbouring cell, periodic
sides wrapping; diagonal d = number of neighbours + 1 per open ghost) and
b = -(h rho / dt) (net face outflow of u*).  One sweep is

    p_new = p + omega D^-1 (b - A p),

computed from the neighbour sums of the old iterate only, so the cells of a sweep are
independent (parallel over k-slabs, bit-identical for any thread count; grids of at most
SERIAL_CELLS cells run the same slab code serially).

Choice of omega (default 0.95).  D^-1 A's eigenvalues lie in [0, 2] (0 only for the
constant of a closed box, which the iteration leaves alone); a sweep multiplies the
error's component along lambda by 1 - omega lambda.  On a box the cell graph is
two-coloured (a red-black chessboard, unless a periodic side has an odd number of cells),
so the eigenvalues come in pairs lambda, 2 - lambda.  omega = 2/3 is the classical choice
for Jacobi as a multigrid *smoother* (it damps the upper half of the spectrum best); as a
stand-alone solver only the slowest mode counts, whose factor 1 - omega lambda_min is
best for omega -> 1: the sweep count scales as 1 / omega.  omega = 1 exactly damps the
chessboard end of the spectrum as slowly as the smooth end, and on a closed two-coloured
box not at all (lambda = 2, factor -1: the iteration then stalls and reports
converged=False); omega = 0.95 damps it by 0.9 or better per sweep for 5% more sweeps
than omega = 1 needs where it converges.  Every omega in (0, 1) converges.

Jacobi needs O(n^2) sweeps for n cells per side: ln(10) / (omega lambda_min) per decade
of the slowest mode, lambda_min ~ lambda_min(A) / 6 = 4 sin^2(pi / (4 n + 2)) / 6 for the
default box (side walls, open top).  At 64^3, from a random divergence to 1e-8, that is
52,000 to 66,000 sweeps, 22 to 27 s on one thread of the development machine.  So in
real runs it stops at ``max_iter`` and reports ``converged=False``; it is here as the
simplest reference.
The residual ||b - A p|| is accumulated inside the sweep (from the same arithmetic) only
every ``check_every`` sweeps, so the results do not depend on ``check_every`` except
through where the iteration stops.

This module also holds the neighbour-sum kernels that ``sor`` shares; the projection
around the solve is :class:`steamlab.pressure.Projection`, the residual
:func:`steamlab.kernels.mac.residual_bc`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import prange

from steamlab.core.grid import MacGrid
from steamlab.core.registry import register
from steamlab.kernels.jit import jit
from steamlab.kernels.krylov import box_residual, start
from steamlab.kernels.mac import SERIAL_CELLS, copy_into, diagonal_cell_bc, residual_bc, sum_partials
from steamlab.pressure import Projection, Workspace, check_common, check_int

# ---------------------------------------------------------------- neighbour sums (shared with sor)


# The operator's neighbour sums, hand-written apart from mac.laplacian_row_bc: the sweeps need the sum
# without the diagonal term, in this order of addition (their results depend on it).
@jit
def neighbour_row(x, out, k, j, bx, by, bt):
    """``out[k, j, :]`` = sum of x over the neighbouring cells (periodic sides wrap; ghosts are 0).

    So that (A x)_c = d_c x_c - out_c with d from :func:`laplacian_diagonal_bc`.
    """
    nz, ny, nx = x.shape
    if nx == 1:
        out[k, j, 0] = 2.0 * x[k, j, 0] if bx == 1 else 0.0
    else:
        out[k, j, 0] = x[k, j, 1] + (x[k, j, nx - 1] if bx == 1 else 0.0)
        for i in range(1, nx - 1):
            out[k, j, i] = x[k, j, i - 1] + x[k, j, i + 1]
        out[k, j, nx - 1] = x[k, j, nx - 2] + (x[k, j, 0] if bx == 1 else 0.0)
    jm = j - 1
    jp = j + 1
    if jm < 0:
        jm = ny - 1 if by == 1 else -1
    if jp > ny - 1:
        jp = 0 if by == 1 else -1
    if jm >= 0:
        for i in range(nx):
            out[k, j, i] += x[k, jm, i]
    if jp >= 0:
        for i in range(nx):
            out[k, j, i] += x[k, jp, i]
    if k > 0:
        for i in range(nx):
            out[k, j, i] += x[k - 1, j, i]
    if k < nz - 1:
        for i in range(nx):
            out[k, j, i] += x[k + 1, j, i]


@jit
def neighbour_cell(x, k, j, i, bx, by, bt):
    """Sum of x over the neighbouring cells of (k, j, i), as :func:`neighbour_row` for one cell."""
    nz, ny, nx = x.shape
    s = 0.0
    if i > 0:
        s += x[k, j, i - 1]
    elif bx == 1:
        s += x[k, j, nx - 1]
    if i < nx - 1:
        s += x[k, j, i + 1]
    elif bx == 1:
        s += x[k, j, 0]
    if j > 0:
        s += x[k, j - 1, i]
    elif by == 1:
        s += x[k, ny - 1, i]
    if j < ny - 1:
        s += x[k, j + 1, i]
    elif by == 1:
        s += x[k, 0, i]
    if k > 0:
        s += x[k - 1, j, i]
    if k < nz - 1:
        s += x[k + 1, j, i]
    return s


# ---------------------------------------------------------------- Jacobi


@jit
def row_diagonal(nz, ny, nx, k, j, bx, by, bt):
    """Diagonal of A along row (k, j): (first cell, interior cells, last cell), by
    :func:`steamlab.kernels.mac.diagonal_cell_bc` (small integers: exact in any order)."""
    first = diagonal_cell_bc(0, j, k, nx, ny, nz, bx, by, bt)
    inner = diagonal_cell_bc(min(1, nx - 1), j, k, nx, ny, nz, bx, by, bt)
    return first, inner, diagonal_cell_bc(nx - 1, j, k, nx, ny, nz, bx, by, bt)


@jit
def _jacobi_slab(x, y, b, omega, k, bx, by, bt, want_residual):
    nz, ny, nx = x.shape
    acc = 0.0
    for j in range(ny):
        neighbour_row(x, y, k, j, bx, by, bt)
        d0, d1, d2 = row_diagonal(nz, ny, nx, k, j, bx, by, bt)
        w0 = omega / d0
        w1 = omega / d1
        w2 = omega / d2
        last = nx - 1
        r = (b[k, j, 0] + y[k, j, 0]) - d0 * x[k, j, 0]
        acc += r * r if want_residual else 0.0
        y[k, j, 0] = x[k, j, 0] + w0 * r
        if want_residual:
            for i in range(1, last):
                r = (b[k, j, i] + y[k, j, i]) - d1 * x[k, j, i]
                acc += r * r
                y[k, j, i] = x[k, j, i] + w1 * r
        else:
            for i in range(1, last):
                r = (b[k, j, i] + y[k, j, i]) - d1 * x[k, j, i]
                y[k, j, i] = x[k, j, i] + w1 * r
        if last > 0:
            r = (b[k, j, last] + y[k, j, last]) - d2 * x[k, j, last]
            acc += r * r if want_residual else 0.0
            y[k, j, last] = x[k, j, last] + w2 * r
    return acc


@jit(parallel=True)
def _jacobi_par(x, y, b, omega, bx, by, bt, partial, want_residual):
    for k in prange(x.shape[0]):
        partial[k] = _jacobi_slab(x, y, b, omega, k, bx, by, bt, want_residual)


@jit
def _jacobi_ser(x, y, b, omega, bx, by, bt, partial, want_residual):
    for k in range(x.shape[0]):
        partial[k] = _jacobi_slab(x, y, b, omega, k, bx, by, bt, want_residual)


@jit
def jacobi_sweep(x, y, b, omega, bx, by, bt, partial, want_residual):
    """``y = x + omega D^-1 (b - A x)``; returns ||b - A x||^2 if ``want_residual`` (else 0).

    The diagonal is counted per row (no diagonal arrays: a sweep reads x and b and writes y
    only).  The same arithmetic either way, so accumulating the residual changes no value.
    """
    if x.size <= SERIAL_CELLS:
        _jacobi_ser(x, y, b, omega, bx, by, bt, partial, want_residual)
    else:
        _jacobi_par(x, y, b, omega, bx, by, bt, partial, want_residual)
    return sum_partials(partial, x.shape[0])


@jit
def jacobi_solve(b, bb, x, y, omega, bx, by, bt, partial, tol, max_iter, check_every, warm):
    """Weighted Jacobi on A x = b in place (``y`` scratch); returns (sweeps, ||b - A x|| / ||b||).

    ``bb`` = ||b||^2 > 0.  The residual is known at the start and then every ``check_every``
    sweeps; the iteration stops at the first check at or below ``tol`` or after ``max_iter``
    sweeps (the true residual is then computed once more).
    """
    target = tol * tol * bb
    rr = start(box_residual, (bx, by, bt), b, bb, x, y, partial, warm, False)  # a worse warm start is dropped
    cur = x
    nxt = y
    it = 0
    known = True  # rr is the residual of cur
    while rr > target and it < max_iter:
        if it > 0 and it % check_every == 0:
            rr_cur = jacobi_sweep(cur, nxt, b, omega, bx, by, bt, partial, True)
            # that was the residual of cur, before this sweep
            if not (rr_cur > target):
                rr = rr_cur
                known = True
                break
        else:
            jacobi_sweep(cur, nxt, b, omega, bx, by, bt, partial, False)
        cur, nxt = nxt, cur
        it += 1
        known = False
    if not known:
        rr = residual_bc(b, cur, nxt, bx, by, bt, partial)
    if it % 2 == 1:  # the answer is in y
        copy_into(cur, x)
    return it, math.sqrt(rr / bb)


# ---------------------------------------------------------------- the plugin


@dataclass
class JacobiParams:
    """``tol``: relative residual ||b - A p|| / ||b|| to reach; ``max_iter``: sweep cap;
    ``warm_start``: start from the previous pressure (``extrapolate``: from 2 p^n - p^(n-1),
    docs/numerics.md#warm-start); ``omega``: weight in (0, 1];
    ``check_every``: sweeps between residual checks."""

    name: str = "jacobi"
    tol: float = 1e-6
    max_iter: int = 10000
    warm_start: bool = True
    extrapolate: bool = True
    omega: float = 0.95
    check_every: int = 10


class JacobiWorkspace(Workspace):
    """The second iterate ``y`` besides :class:`steamlab.pressure.Workspace`'s arrays."""

    def __init__(self, grid: MacGrid):
        super().__init__(grid)
        self.y = np.zeros(grid.shape)


@register("pressure", "jacobi", JacobiParams)
class JacobiSolver(Projection):
    """Weighted Jacobi iteration (matrix-free, warm-started); slow, O(n^2) sweeps: a reference."""

    WORK_CELLS = 3  # b, x, y

    def check_params(self, params) -> None:
        check_common(params)
        om = params.omega
        if not (isinstance(om, (int, float)) and not isinstance(om, bool) and 0.0 < om <= 1.0):
            raise ValueError(f"pressure.omega={om!r} is not allowed: the Jacobi weight must be in (0, 1]")
        check_int(params.check_every, "check_every")

    def make_workspace(self, grid: MacGrid) -> JacobiWorkspace:
        return JacobiWorkspace(grid)

    def solve(self, ws: JacobiWorkspace, x, bb: float) -> tuple[int, float]:
        pr = self.params
        return jacobi_solve(
            ws.b,
            bb,
            x,
            ws.y,
            float(pr.omega),
            *ws.codes,
            ws.partial,
            float(pr.tol),
            int(pr.max_iter),
            int(pr.check_every),
            bool(pr.warm_start),
        )
