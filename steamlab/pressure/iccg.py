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

from steamlab.core.grid import MacGrid
from steamlab.core.protocols import SolveStats
from steamlab.core.registry import register
from steamlab.kernels.jit import jit
from steamlab.kernels.krylov import box_pcg
from steamlab.kernels.mac import diagonal_cell_bc, laplacian_apply_bc
from steamlab.pressure import Projection, Workspace, check_solver_params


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
                d = diagonal_cell_bc(i, j, k, nx, ny, nz, bx, by, bt)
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


@jit(inline="always")
def ic0_precondition(pc, r, z, partial):
    """``z = M^-1 r`` for :func:`steamlab.kernels.krylov.pcg`, ``pc = (inv_e,)``; returns r . z."""
    return ic0_apply(pc[0], r, z)


@jit
def ic0_pcg(b, bb, x, r, z, s, q, inv_e, partial, tol, max_iter, warm, bx, by, bt):
    """Solve A x = b in place by IC(0)- (or MIC(0)-) preconditioned CG (``inv_e`` the factor's 1 / E);
    returns (iterations, ||b - A x|| / ||b||).

    ``bb`` = ||b||^2 > 0.  Stops when the true relative residual is <= ``tol`` or after
    ``max_iter`` iterations; restarts from the true residual where the recursively updated
    one has drifted from it (:func:`steamlab.kernels.krylov.box_pcg`).
    """
    return box_pcg(ic0_precondition, (inv_e,), b, bb, x, r, z, s, q, partial, tol, max_iter, warm, bx, by, bt)


@jit
def apply_poisson_matrix(x, out):
    """``out = A x`` with A the projection matrix of the default box (7-point -h^2 lap_h, walls Neumann,
    top ghost 0).  Allocates its partial sums: for tests."""
    partial = np.empty(x.shape[0])
    laplacian_apply_bc(x, out, 0, 0, 2, partial)
    return out


class IccgWorkspace(Workspace):
    """The CG vectors and the preconditioner's 1 / E besides :class:`steamlab.pressure.Workspace`'s arrays."""

    def __init__(self, grid: MacGrid, factor):
        super().__init__(grid)
        shape = grid.shape
        self.r, self.z, self.s, self.q = (np.zeros(shape) for _ in range(4))
        self.inv_e = np.zeros(shape)
        factor(self.inv_e, *self.codes)


def solve_poisson(
    grid: MacGrid, b: np.ndarray, p: np.ndarray, tol: float = 1e-10, max_iter: int = 10000, warm_start: bool = True
) -> SolveStats:
    """Solve A p = b in place (A as in the module docstring, dimensionless; b and p cell arrays).

    ``p`` is the initial guess when ``warm_start``.  Allocates a workspace on every call,
    so it is meant for tests and analysis; the stepper uses :class:`IccgSolver`.
    """
    t0 = time.perf_counter()
    check_solver_params(tol, max_iter)
    if b.shape != grid.shape or p.shape != grid.shape:
        raise ValueError(f"b and p must have the cell shape {grid.shape}, got {b.shape} and {p.shape}")
    solver = IccgSolver(IccgParams(tol=tol, max_iter=max_iter, warm_start=warm_start))
    ws = solver.workspace(grid)
    ws.b[...] = b
    bb = solver.squared_norm(ws, ws.b)
    if bb == 0.0:
        p[...] = 0.0
        return SolveStats(0, 0.0, True, time.perf_counter() - t0)
    if not math.isfinite(bb):
        return SolveStats(0, math.nan, False, time.perf_counter() - t0)
    bb = solver.solvable(ws, bb)
    if bb == 0.0:
        p[...] = 0.0
        return SolveStats(0, 0.0, True, time.perf_counter() - t0)
    it, res, converged = solver.solve_into(ws, p, bb)
    return SolveStats(it, res, converged, time.perf_counter() - t0)


@dataclass
class IccgParams:
    """``tol``: relative residual ||b - A p|| / ||b|| to reach; ``max_iter``: CG iteration cap;
    ``warm_start``: start from the previous pressure instead of 0; ``extrapolate``: from
    2 p^n - p^(n-1) instead (docs/numerics.md#warm-start)."""

    name: str = "iccg"
    tol: float = 1e-6
    max_iter: int = 1000
    warm_start: bool = True
    extrapolate: bool = True


@register("pressure", "iccg", IccgParams)
class IccgSolver(Projection):
    """Incomplete-Cholesky (IC(0)) preconditioned conjugate gradients for the pressure projection."""

    WORK_CELLS = 7  # b, x, r, z, s, q, inv_e

    def check_params(self, params) -> None:
        check_solver_params(params.tol, params.max_iter)

    def factor(self, inv_e, bx, by, bt) -> None:
        """Fill ``inv_e`` with 1 / E of the preconditioner (IC(0) here; pressure=mic0 changes it)."""
        ic0_factor(inv_e, bx, by, bt)

    def make_workspace(self, grid: MacGrid) -> IccgWorkspace:
        return IccgWorkspace(grid, self.factor)

    def squared_norm(self, ws, a) -> float:
        # numpy's dot, as this solver has always taken a closed box's ||b||^2 (bit-identical runs)
        return float(np.dot(a.ravel(), a.ravel()))

    def solve(self, ws: IccgWorkspace, x, bb: float) -> tuple[int, float]:
        pr = self.params
        return ic0_pcg(
            ws.b,
            bb,
            x,
            ws.r,
            ws.z,
            ws.s,
            ws.q,
            ws.inv_e,
            ws.partial,
            float(pr.tol),
            int(pr.max_iter),
            bool(pr.warm_start),
            *ws.codes,
        )
