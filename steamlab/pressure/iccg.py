"""Pressure projection by incomplete-Cholesky preconditioned conjugate gradients (thesis A.3).

The pressure p (cell centres, pressure units) solves

    lap_h p = (rho / dt) div_h u*,   dp/dn = 0 at the walls,   p = 0 in the ghost cell beyond an open
    side or top, periodic across periodic sides,

and the velocity becomes divergence free by ``u -= dt / (rho h) * (face difference of p)``.
With the 7-point stencil written as the symmetric positive-definite matrix A = -h^2 lap_h
(diagonal: number of neighbouring cells, +1 for each open ghost; -1 to each neighbouring
cell; see :mod:`steamlab.kernels.mac`) the system is

    A p = b,   b = -(h^2 rho / dt) div_h u* = -(h rho / dt) * (net face outflow of u*).

The divergence left after the gradient step is (dt / (rho h^2)) (A p - b), so the relative
residual ||b - A p||_2 / ||b||_2 is also the relative L2 norm of the divergence left over.

The preconditioner is IC(0): M = (E + L) E^-1 (E + L^T), L the strictly lower part of A and
E the diagonal with E_c = A_cc - sum over lower neighbours n of 1 / E_n, so that M has A's
sparsity and A's diagonal.  A depends on the grid only, so E is computed once per grid.
Across periodic sides the factor leaves out the wrap-around couplings (M is still SPD, so
CG converges to A's solution, a little more slowly).  In a closed box (no open side or
top) A is singular: b is projected onto zero mean and p is returned with zero mean.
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
    cg_direction,
    cg_update,
    enforce_boundaries,
    laplacian_row_bc,
    row_dot,
    scaled_divergence,
    subtract_gradient_bc,
    subtract_mean,
    sum_partials,
)

_MAX_RESTARTS = 4


@jit
def ic0_factor(inv_e, bx=0, by=0, bt=2):
    """Fill ``inv_e`` (nz, ny, nx) with 1 / E, the IC(0) diagonal of A (dimensionless).

    ``bx, by, bt`` are the grid's boundary codes.  A pivot below a quarter of A's diagonal
    (which happens only at the last cell of a singular, closed box) is replaced by the
    diagonal itself.
    """
    nz, ny, nx = inv_e.shape
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                d = a_diagonal(i, j, k, nx, ny, nz, bx, by, bt)
                lower = 0.0
                if i > 0:
                    lower += inv_e[k, j, i - 1]
                if j > 0:
                    lower += inv_e[k, j - 1, i]
                if k > 0:
                    lower += inv_e[k - 1, j, i]
                e = d - lower
                if e < 0.25 * d:
                    e = d
                inv_e[k, j, i] = 1.0 / e


@jit(inline="always")
def a_diagonal(i, j, k, nx, ny, nz, bx, by, bt):
    """A's diagonal at cell (k, j, i): neighbouring cells plus open ghosts."""
    d = 0.0
    d += 1.0 if (i > 0 or bx != 0) else 0.0
    d += 1.0 if (i < nx - 1 or bx != 0) else 0.0
    d += 1.0 if (j > 0 or by != 0) else 0.0
    d += 1.0 if (j < ny - 1 or by != 0) else 0.0
    d += 1.0 if k > 0 else 0.0
    d += 1.0 if (k < nz - 1 or bt == 2) else 0.0
    return d


@jit(parallel=True)
def matvec_dot(x, out, partial, bx=0, by=0, bt=2):
    """``out = A x``; returns x . (A x), deterministic."""
    nz, ny, nx = x.shape
    for k in prange(nz):
        acc = 0.0
        for j in range(ny):
            laplacian_row_bc(x, out, k, j, bx, by, bt)
            acc += row_dot(x, out, k, j)
        partial[k] = acc
    return sum_partials(partial, nz)


@jit(parallel=True)
def residual(b, x, r, partial, bx=0, by=0, bt=2):
    """``r = b - A x``; returns ||r||^2, deterministic."""
    nz, ny, nx = x.shape
    for k in prange(nz):
        acc = 0.0
        for j in range(ny):
            laplacian_row_bc(x, r, k, j, bx, by, bt)
            for i in range(nx):
                r[k, j, i] = b[k, j, i] - r[k, j, i]
            acc += row_dot(r, r, k, j)
        partial[k] = acc
    return sum_partials(partial, nz)


@jit(parallel=True)
def _copy(src, dst):
    """``dst = src``."""
    nz, ny, nx = src.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                dst[k, j, i] = src[k, j, i]


@jit
def _fwd_pre(r, z, k, j, first):
    """z[k, j, :] = r + q of the cell below (+ q of the row before, for a block's first row)."""
    nx = r.shape[2]
    for i in range(nx):
        z[k, j, i] = r[k, j, i]
    if k > 0:
        for i in range(nx):
            z[k, j, i] += z[k - 1, j, i]
    if first and j > 0:
        for i in range(nx):
            z[k, j, i] += z[k, j - 1, i]


@jit
def _fwd1(e, r, z, k, j):
    """Forward substitution on row j of slab k (see :func:`ic0_apply`)."""
    _fwd_pre(r, z, k, j, True)
    a = z[k, j, 0] * e[k, j, 0]
    z[k, j, 0] = a
    for i in range(1, r.shape[2]):
        a = (z[k, j, i] + a) * e[k, j, i]
        z[k, j, i] = a


@jit
def _fwd2(e, r, z, k, j):
    """Forward substitution on rows j, j + 1 of slab k, side by side."""
    _fwd_pre(r, z, k, j, True)
    _fwd_pre(r, z, k, j + 1, False)
    a = z[k, j, 0] * e[k, j, 0]
    z[k, j, 0] = a
    b = (z[k, j + 1, 0] + a) * e[k, j + 1, 0]
    z[k, j + 1, 0] = b
    for i in range(1, r.shape[2]):
        a = (z[k, j, i] + a) * e[k, j, i]
        z[k, j, i] = a
        b = ((z[k, j + 1, i] + a) + b) * e[k, j + 1, i]
        z[k, j + 1, i] = b


@jit
def _fwd4(e, r, z, k, j):
    """Forward substitution on rows j .. j + 3 of slab k, side by side."""
    _fwd_pre(r, z, k, j, True)
    for jj in range(j + 1, j + 4):
        _fwd_pre(r, z, k, jj, False)
    a = z[k, j, 0] * e[k, j, 0]
    z[k, j, 0] = a
    b = (z[k, j + 1, 0] + a) * e[k, j + 1, 0]
    z[k, j + 1, 0] = b
    c = (z[k, j + 2, 0] + b) * e[k, j + 2, 0]
    z[k, j + 2, 0] = c
    d = (z[k, j + 3, 0] + c) * e[k, j + 3, 0]
    z[k, j + 3, 0] = d
    for i in range(1, r.shape[2]):
        a = (z[k, j, i] + a) * e[k, j, i]
        z[k, j, i] = a
        b = ((z[k, j + 1, i] + a) + b) * e[k, j + 1, i]
        z[k, j + 1, i] = b
        c = ((z[k, j + 2, i] + b) + c) * e[k, j + 2, i]
        z[k, j + 2, i] = c
        d = ((z[k, j + 3, i] + c) + d) * e[k, j + 3, i]
        z[k, j + 3, i] = d


@jit
def _bwd_pre(e, z, k, j, first):
    """z[k, j, :] = q + (z of the cell above (+ z of the row after, for a block's first row)) / E."""
    nz, ny, nx = z.shape
    up_k = k < nz - 1
    up_j = first and j < ny - 1
    if up_k and up_j:
        for i in range(nx):
            z[k, j, i] += e[k, j, i] * (z[k + 1, j, i] + z[k, j + 1, i])
    elif up_k:
        for i in range(nx):
            z[k, j, i] += e[k, j, i] * z[k + 1, j, i]
    elif up_j:
        for i in range(nx):
            z[k, j, i] += e[k, j, i] * z[k, j + 1, i]


@jit
def _bwd1(e, r, z, k, j):
    """Backward substitution on row j of slab k; returns r . z over the row."""
    _bwd_pre(e, z, k, j, True)
    last = r.shape[2] - 1
    a = z[k, j, last]
    ra = r[k, j, last] * a
    for i in range(last - 1, -1, -1):
        a = z[k, j, i] + e[k, j, i] * a
        z[k, j, i] = a
        ra += r[k, j, i] * a
    return ra


@jit
def _bwd2(e, r, z, k, j):
    """Backward substitution on rows j, j - 1 of slab k, side by side; returns r . z over them."""
    _bwd_pre(e, z, k, j, True)
    _bwd_pre(e, z, k, j - 1, False)
    last = r.shape[2] - 1
    a = z[k, j, last]
    ra = r[k, j, last] * a
    b = z[k, j - 1, last] + e[k, j - 1, last] * a
    z[k, j - 1, last] = b
    rb = r[k, j - 1, last] * b
    for i in range(last - 1, -1, -1):
        a = z[k, j, i] + e[k, j, i] * a
        z[k, j, i] = a
        ra += r[k, j, i] * a
        b = (z[k, j - 1, i] + e[k, j - 1, i] * a) + e[k, j - 1, i] * b
        z[k, j - 1, i] = b
        rb += r[k, j - 1, i] * b
    return ra + rb


@jit
def _bwd4(e, r, z, k, j):
    """Backward substitution on rows j .. j - 3 of slab k, side by side; returns r . z over them."""
    _bwd_pre(e, z, k, j, True)
    for jj in range(j - 3, j):
        _bwd_pre(e, z, k, jj, False)
    last = r.shape[2] - 1
    a = z[k, j, last]
    ra = r[k, j, last] * a
    b = z[k, j - 1, last] + e[k, j - 1, last] * a
    z[k, j - 1, last] = b
    rb = r[k, j - 1, last] * b
    c = z[k, j - 2, last] + e[k, j - 2, last] * b
    z[k, j - 2, last] = c
    rc = r[k, j - 2, last] * c
    d = z[k, j - 3, last] + e[k, j - 3, last] * c
    z[k, j - 3, last] = d
    rd = r[k, j - 3, last] * d
    for i in range(last - 1, -1, -1):
        a = z[k, j, i] + e[k, j, i] * a
        z[k, j, i] = a
        ra += r[k, j, i] * a
        b = (z[k, j - 1, i] + e[k, j - 1, i] * a) + e[k, j - 1, i] * b
        z[k, j - 1, i] = b
        rb += r[k, j - 1, i] * b
        c = (z[k, j - 2, i] + e[k, j - 2, i] * b) + e[k, j - 2, i] * c
        z[k, j - 2, i] = c
        rc += r[k, j - 2, i] * c
        d = (z[k, j - 3, i] + e[k, j - 3, i] * c) + e[k, j - 3, i] * d
        z[k, j - 3, i] = d
        rd += r[k, j - 3, i] * d
    return (ra + rb) + (rc + rd)


@jit
def ic0_apply(inv_e, r, z):
    """``z = M^-1 r`` by the IC(0) forward and backward substitutions; returns r . z.

    ``inv_e`` = 1 / E from :func:`ic0_factor`.  Forward: (E + L) q = r, i.e.
    q_c = (r_c + sum of q over the lower neighbours) / E_c, q stored in z.  Backward:
    (E + L^T) z = E q, i.e. z_c = q_c + (sum of z over the upper neighbours) / E_c.
    The recursion along i is a serial dependency chain; blocks of up to four rows
    advance side by side (row j + 1 at i right after row j at i) so that their chains
    overlap.  Sequential, hence deterministic.
    """
    nz, ny, nx = r.shape
    for k in range(nz):
        j = 0
        while j + 4 <= ny:
            _fwd4(inv_e, r, z, k, j)
            j += 4
        if j + 2 <= ny:
            _fwd2(inv_e, r, z, k, j)
            j += 2
        if j < ny:
            _fwd1(inv_e, r, z, k, j)
    rz = 0.0
    for k in range(nz - 1, -1, -1):
        j = ny - 1
        while j >= 3:
            rz += _bwd4(inv_e, r, z, k, j)
            j -= 4
        if j >= 1:
            rz += _bwd2(inv_e, r, z, k, j)
            j -= 2
        if j >= 0:
            rz += _bwd1(inv_e, r, z, k, j)
    return rz


@jit
def pcg(b, bb, x, r, z, s, q, inv_e, partial, tol, max_iter, warm, bx, by, bt):
    """Solve A x = b in place by IC(0)-preconditioned CG; returns (iterations, ||b - A x|| / ||b||).

    ``bb`` = ||b||^2 > 0.  Stops when the true relative residual is <= ``tol`` or after
    ``max_iter`` iterations.  When the recursively updated residual has drifted from the
    true one, CG restarts from the true residual (at most a few times).
    """
    target = tol * tol * bb
    rr = np.inf
    if warm:
        rr = residual(b, x, r, partial, bx, by, bt)
    if not (rr <= bb):
        # a warm start worse than x = 0 (or not finite) is dropped
        x[:] = 0.0
        _copy(b, r)
        rr = bb
    it = 0
    restarts = 0
    while rr > target and it < max_iter and restarts <= _MAX_RESTARTS:
        restarts += 1
        rz = ic0_apply(inv_e, r, z)
        _copy(z, s)
        while it < max_iter:
            sq = matvec_dot(s, q, partial, bx, by, bt)
            if not (sq > 0.0):
                break
            alpha = rz / sq
            rr = cg_update(x, r, s, q, alpha, partial)
            it += 1
            if not (rr > target):
                break
            rz_new = ic0_apply(inv_e, r, z)
            cg_direction(s, z, rz_new / rz)
            rz = rz_new
        rr = residual(b, x, r, partial, bx, by, bt)
        if rr != rr:
            break
    return it, math.sqrt(rr / bb)


@jit
def apply_poisson_matrix(x, out):
    """``out = A x`` with A the projection matrix of the default box (7-point -h^2 lap_h, walls Neumann,
    top ghost 0)."""
    partial = np.empty(x.shape[0])
    matvec_dot(x, out, partial)
    return out


class _Workspace:
    """Every array the solver needs for one grid: rhs, CG vectors, IC(0) diagonal, partial sums."""

    def __init__(self, grid: MacGrid, factor=None):
        self.grid = grid
        shape = grid.shape
        self.b = np.zeros(shape)
        self.r = np.zeros(shape)
        self.z = np.zeros(shape)
        self.s = np.zeros(shape)
        self.q = np.zeros(shape)
        self.x = np.zeros(shape)  # float64 pressure, used when the caller's p is not float64
        self.inv_e = np.zeros(shape)
        self.partial = np.zeros(grid.nz)
        self.codes = grid.codes
        (factor or ic0_factor)(self.inv_e, *self.codes)

    def solve(self, p, bb: float, tol: float, max_iter: int, warm: bool) -> tuple[int, float]:
        """Solve A p = b (b in ``self.b``, ||b||^2 = ``bb``); a closed box's b and p get zero mean."""
        x = p if p.dtype == np.float64 and p.flags.c_contiguous else self.x
        if x is not p:
            x[...] = p
        if self.grid.closed:
            subtract_mean(self.b, self.partial)
            bb = float(np.dot(self.b.ravel(), self.b.ravel()))
            if bb == 0.0:
                x[...] = 0.0
                it, res = 0, 0.0
        if not (self.grid.closed and bb == 0.0):
            it, res = pcg(
                self.b,
                bb,
                x,
                self.r,
                self.z,
                self.s,
                self.q,
                self.inv_e,
                self.partial,
                float(tol),
                int(max_iter),
                bool(warm),
                *self.codes,
            )
        if self.grid.closed:
            subtract_mean(x, self.partial)
        if x is not p:
            p[...] = x
        return int(it), float(res)


def _check_solver_params(tol, max_iter) -> None:
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol > 0):
        raise ValueError(f"pressure.tol must be a finite number > 0 (a relative residual), got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or max_iter < 1:
        raise ValueError(f"pressure.max_iter must be an integer >= 1, got {max_iter!r}")


def check_projection(grid: MacGrid, u, v, w, dt: float, rho: float, p) -> None:
    """Refuse a non-finite or negative dt, a density rho <= 0 or arrays of the wrong shape, naming them."""
    if not (dt >= 0.0 and math.isfinite(dt)):
        raise ValueError(f"pressure projection needs a finite dt >= 0, got dt={dt!r}")
    if not (rho > 0.0 and math.isfinite(rho)):
        raise ValueError(f"pressure projection needs a finite density rho > 0, got rho={rho!r}")
    shapes = ((u, grid.shape_u, "u"), (v, grid.shape_v, "v"), (w, grid.shape_w, "w"), (p, grid.shape, "p"))
    for a, want, what in shapes:
        if a.shape != want:
            raise ValueError(f"pressure projection: {what} has shape {a.shape}, the grid needs {want}")


def solve_poisson(
    grid: MacGrid, b: np.ndarray, p: np.ndarray, tol: float = 1e-10, max_iter: int = 10000, warm_start: bool = True
) -> SolveStats:
    """Solve A p = b in place (A as in the module docstring, dimensionless; b and p cell arrays).

    ``p`` is the initial guess when ``warm_start``.  Allocates a workspace on every call,
    so it is meant for tests and analysis; the stepper uses :class:`IccgSolver`.
    """
    t0 = time.perf_counter()
    _check_solver_params(tol, max_iter)
    if b.shape != grid.shape or p.shape != grid.shape:
        raise ValueError(f"b and p must have the cell shape {grid.shape}, got {b.shape} and {p.shape}")
    ws = _Workspace(grid)
    ws.b[...] = b
    bb = float(np.dot(ws.b.ravel(), ws.b.ravel()))
    if bb == 0.0:
        p[...] = 0.0
        return SolveStats(0, 0.0, True, time.perf_counter() - t0)
    if not math.isfinite(bb):
        return SolveStats(0, math.nan, False, time.perf_counter() - t0)
    it, res = ws.solve(p, bb, tol, max_iter, warm_start)
    return SolveStats(it, res, res <= tol, time.perf_counter() - t0)


@dataclass
class IccgParams:
    """``tol``: relative residual ||b - A p|| / ||b|| to reach; ``max_iter``: CG iteration cap;
    ``warm_start``: start from the previous pressure instead of 0."""

    name: str = "iccg"
    tol: float = 1e-6
    max_iter: int = 1000
    warm_start: bool = True


@register("pressure", "iccg", IccgParams)
class IccgSolver:
    """Incomplete-Cholesky (IC(0)) preconditioned conjugate gradients for the pressure projection."""

    SIDES = ("wall", "periodic", "open")
    TOPS = ("open", "wall")

    def __init__(self, params: IccgParams, grid: MacGrid | None = None, **context):
        _check_solver_params(params.tol, params.max_iter)
        self.params = params
        self._ws = self._make_workspace(grid) if grid is not None else None

    def _make_workspace(self, grid: MacGrid) -> _Workspace:
        """The workspace with this solver's preconditioner (IC(0) here; subclasses change the factor)."""
        return _Workspace(grid)

    def _workspace(self, grid: MacGrid) -> _Workspace:
        if self._ws is None or self._ws.grid != grid:
            self._ws = self._make_workspace(grid)
        return self._ws

    def project(self, grid: MacGrid, u, v, w, dt: float, rho: float, p) -> SolveStats:
        """Make (u, v, w) discretely divergence free in place; ``p`` receives the pressure.

        ``dt`` time step (time), ``rho`` air density (mass / length^3).  ``p`` is the warm
        start when ``params.warm_start``.  dt == 0 or a zero divergence change nothing
        (apart from zeroing the wall faces) and report 0 iterations.
        """
        t0 = time.perf_counter()
        check_projection(grid, u, v, w, dt, rho, p)
        if dt == 0.0:
            return SolveStats(0, 0.0, True, time.perf_counter() - t0)
        ws = self._workspace(grid)
        enforce_boundaries(u, v, w, *grid.codes)
        bb = scaled_divergence(u, v, w, -grid.h * rho / dt, ws.b, ws.partial)
        if bb == 0.0:
            p[...] = 0.0
            return SolveStats(0, 0.0, True, time.perf_counter() - t0)
        if not math.isfinite(bb):
            return SolveStats(0, math.nan, False, time.perf_counter() - t0)
        it, res = ws.solve(p, bb, self.params.tol, self.params.max_iter, self.params.warm_start)
        subtract_gradient_bc(u, v, w, p, dt / (rho * grid.h), *grid.codes)
        return SolveStats(it, res, res <= self.params.tol, time.perf_counter() - t0)
