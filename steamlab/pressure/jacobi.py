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

This module also holds what the matrix-free solvers (``jacobi``, ``sor``, ``mgpcg``) share:
:class:`MatrixFreeProjection` (the input checks, right-hand side, closed-box handling and
velocity update) and the neighbour-sum and residual kernels.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import prange

from steamlab.core.grid import MacGrid
from steamlab.core.protocols import SolveStats
from steamlab.core.registry import register
from steamlab.kernels.jit import jit
from steamlab.kernels.mac import (
    dot,
    enforce_boundaries,
    laplacian_diagonal_bc,
    laplacian_row_bc,
    row_dot,
    scaled_divergence,
    subtract_gradient_bc,
    subtract_mean,
    sum_partials,
)
from steamlab.pressure.iccg import _check_solver_params, check_projection

SIDES = ("wall", "periodic", "open")
TOPS = ("open", "wall")
# Arrays of at most this many cells are swept by serial loops: a parallel region costs more
# than the work there (and far more when the cores are shared: a region then waits for a
# descheduled thread).  Serial and parallel drivers run the same per-slab code, in the
# same order of reduction, so the results do not depend on the choice or the thread count.
SERIAL_CELLS = 4096


# ---------------------------------------------------------------- kernels shared by the matrix-free solvers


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


@jit(inline="always")
def _residual_slab(b, x, r, k, bx, by, bt):
    ny, nx = x.shape[1], x.shape[2]
    acc = 0.0
    for j in range(ny):
        laplacian_row_bc(x, r, k, j, bx, by, bt)
        for i in range(nx):
            r[k, j, i] = b[k, j, i] - r[k, j, i]
        acc += row_dot(r, r, k, j)
    return acc


@jit(parallel=True)
def _residual_par(b, x, r, bx, by, bt, partial):
    for k in prange(x.shape[0]):
        partial[k] = _residual_slab(b, x, r, k, bx, by, bt)


@jit
def _residual_ser(b, x, r, bx, by, bt, partial):
    for k in range(x.shape[0]):
        partial[k] = _residual_slab(b, x, r, k, bx, by, bt)


@jit
def residual_bc(b, x, r, bx, by, bt, partial):
    """``r = b - A x``; returns ||r||^2, deterministic (serial on small grids, see SERIAL_CELLS)."""
    if x.size <= SERIAL_CELLS:
        _residual_ser(b, x, r, bx, by, bt, partial)
    else:
        _residual_par(b, x, r, bx, by, bt, partial)
    return sum_partials(partial, x.shape[0])


@jit(parallel=True)
def _fill_par(a, value):
    for k in prange(a.shape[0]):
        a[k] = value


@jit
def fill(a, value):
    """``a[...] = value``."""
    if a.size <= SERIAL_CELLS:
        a[...] = value
    else:
        _fill_par(a, value)


@jit(parallel=True)
def _copy_par(src, dst):
    for k in prange(src.shape[0]):
        dst[k] = src[k]


@jit
def copy_into(src, dst):
    """``dst[...] = src``."""
    if src.size <= SERIAL_CELLS:
        dst[...] = src
    else:
        _copy_par(src, dst)


# ---------------------------------------------------------------- Jacobi


@jit
def row_diagonal(nz, ny, nx, k, j, bx, by, bt):
    """Diagonal of A along row (k, j): (first cell, interior cells, last cell), as
    :func:`steamlab.kernels.mac.laplacian_diagonal_bc` counts it."""
    dyz = 0.0
    dyz += 1.0 if k > 0 else 0.0
    dyz += 1.0 if (k < nz - 1 or bt == 2) else 0.0
    dyz += 1.0 if (j > 0 or by != 0) else 0.0
    dyz += 1.0 if (j < ny - 1 or by != 0) else 0.0
    side = 1.0 if bx != 0 else 0.0
    if nx == 1:
        d = dyz + 2.0 * side
        return d, d, d
    return dyz + 1.0 + side, dyz + 2.0, dyz + 1.0 + side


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
    rr = np.inf
    if warm:
        rr = residual_bc(b, x, y, bx, by, bt, partial)
    if not (rr <= bb):
        # a warm start worse than x = 0 (or not finite) is dropped
        fill(x, 0.0)
        rr = bb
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


# ---------------------------------------------------------------- the shared solver frame


class Workspace:
    """Arrays every matrix-free solver needs for one grid: rhs, diagonal and its inverse,
    a float64 pressure (used when the caller's p is not float64) and the partial sums."""

    def __init__(self, grid: MacGrid):
        self.grid = grid
        self.codes = grid.codes
        self.closed = grid.closed
        self.b = np.zeros(grid.shape)
        self.x = np.zeros(grid.shape)
        self.d = np.zeros(grid.shape)
        bx, by, bt = self.codes
        laplacian_diagonal_bc(self.d, bx, by, bt)
        self.inv_d = 1.0 / self.d
        self.partial = np.zeros(grid.nz)

    def solve(self, p, bb: float, params) -> tuple[int, float]:
        """Solve A p = self.b in place (p the warm start); a closed box's p gets mean 0."""
        x = p if p.dtype == np.float64 and p.flags.c_contiguous else self.x
        if x is not p:
            x[...] = p
        it, res = self._solve(x, bb, params)
        if self.closed:
            subtract_mean(x, self.partial)
        if x is not p:
            p[...] = x
        return int(it), float(res)

    def _solve(self, x, bb, params):  # pragma: no cover - abstract
        raise NotImplementedError


def check_int(value, what: str, low: int = 1) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"pressure.{what} must be an integer >= {low}, got {value!r}")


def check_common(params) -> None:
    """tol, max_iter (as pressure=iccg) and warm_start."""
    _check_solver_params(params.tol, params.max_iter)
    if not isinstance(params.warm_start, (bool, np.bool_)):
        raise ValueError(f"pressure.warm_start must be true or false, got {params.warm_start!r}")


class MatrixFreeProjection:
    """The projection around a matrix-free solve of A p = b; subclasses make the workspace.

    Handles every boundary kind of :class:`steamlab.core.grid.MacGrid`.  For a closed box (no
    open side, a wall top) A is singular with the constants as null space: b is projected
    onto mean zero (it has mean zero up to round-off anyway, since the net outflow of a
    closed box is zero) and the pressure is given mean zero.
    """

    SIDES = SIDES
    TOPS = TOPS

    def __init__(self, params, grid: MacGrid | None = None, **context):
        check_common(params)
        self.check_params(params)
        self.params = params
        self._ws = self.make_workspace(grid) if grid is not None else None

    def check_params(self, params) -> None:
        """Solver-specific parameter checks (raise ValueError naming ``pressure.<key>``)."""

    def make_workspace(self, grid: MacGrid) -> Workspace:  # pragma: no cover - abstract
        raise NotImplementedError

    def workspace(self, grid: MacGrid) -> Workspace:
        if self._ws is None or self._ws.grid != grid:
            self._ws = self.make_workspace(grid)
        return self._ws

    def project(self, grid: MacGrid, u, v, w, dt: float, rho: float, p) -> SolveStats:
        """Make (u, v, w) discretely divergence free in place; ``p`` receives the pressure.

        ``dt`` time step (time), ``rho`` air density (mass / length^3).  ``p`` is the warm
        start when ``params.warm_start``.  dt == 0 changes nothing; a zero divergence changes
        nothing apart from the boundary faces (made to obey the boundary kinds) and sets
        p = 0; both report 0 iterations.
        """
        t0 = time.perf_counter()
        check_projection(grid, u, v, w, dt, rho, p)
        if dt == 0.0:
            return SolveStats(0, 0.0, True, time.perf_counter() - t0)
        ws = self.workspace(grid)
        bx, by, bt = ws.codes
        enforce_boundaries(u, v, w, bx, by, bt)
        bb = scaled_divergence(u, v, w, -grid.h * rho / dt, ws.b, ws.partial)
        if ws.closed and bb > 0.0 and math.isfinite(bb):
            subtract_mean(ws.b, ws.partial)
            bb = dot(ws.b, ws.b, ws.partial)
        if bb == 0.0:
            p[...] = 0.0
            return SolveStats(0, 0.0, True, time.perf_counter() - t0)
        if not math.isfinite(bb):
            return SolveStats(0, math.nan, False, time.perf_counter() - t0)
        it, res = ws.solve(p, bb, self.params)
        subtract_gradient_bc(u, v, w, p, dt / (rho * grid.h), bx, by, bt)
        return SolveStats(it, res, res <= self.params.tol, time.perf_counter() - t0)


# ---------------------------------------------------------------- the plugin


@dataclass
class JacobiParams:
    """``tol``: relative residual ||b - A p|| / ||b|| to reach; ``max_iter``: sweep cap;
    ``warm_start``: start from the previous pressure; ``omega``: weight in (0, 1];
    ``check_every``: sweeps between residual checks."""

    name: str = "jacobi"
    tol: float = 1e-6
    max_iter: int = 10000
    warm_start: bool = True
    omega: float = 0.95
    check_every: int = 10


class _JacobiWorkspace(Workspace):
    def __init__(self, grid: MacGrid):
        super().__init__(grid)
        self.y = np.zeros(grid.shape)

    def _solve(self, x, bb, params):
        bx, by, bt = self.codes
        return jacobi_solve(
            self.b,
            bb,
            x,
            self.y,
            float(params.omega),
            bx,
            by,
            bt,
            self.partial,
            float(params.tol),
            int(params.max_iter),
            int(params.check_every),
            bool(params.warm_start),
        )


@register("pressure", "jacobi", JacobiParams)
class JacobiSolver(MatrixFreeProjection):
    """Weighted Jacobi iteration (matrix-free, warm-started); slow, O(n^2) sweeps: a reference."""

    def check_params(self, params) -> None:
        om = params.omega
        if not (isinstance(om, (int, float)) and not isinstance(om, bool) and 0.0 < om <= 1.0):
            raise ValueError(f"pressure.omega={om!r} is not allowed: the Jacobi weight must be in (0, 1]")
        check_int(params.check_every, "check_every")

    def make_workspace(self, grid: MacGrid) -> Workspace:
        return _JacobiWorkspace(grid)
