"""``pressure=mgpcg``: multigrid-preconditioned CG (McAdams, Sifakis & Teran 2010), every boundary kind.

Conjugate gradients on A p = b (A = -h^2 lap_h with the boundary kinds, as in
:mod:`steamlab.pressure.jacobi`), preconditioned by one geometric multigrid V-cycle on
the cell-centred grid.  As McAdams et al. show, the iteration count then hardly grows with
the grid: to a relative residual of 1e-8 from p = 0 with a random divergence in the default
box (side walls, open top) it took 8, 9 and 9 iterations at 32^3, 64^3 and 128^3, where
pressure=iccg took 77, 135 and 238 (tests/kernels/test_pressure_iterative.py).  At 64^3
that solve took 51 ms on two threads (iccg 179 ms, fft 16 ms); at 128^3 0.51 s (iccg 3.8 s).

Hierarchy.  Level 0 is the grid; level l + 1 halves every axis of level l while all three
lengths are even and the halves are >= 2.  Every level is the same 7-point operator on
cells of size 2^l h (rediscretised, dimensionless, with the grid's boundary kinds: walls
Neumann, periodic sides wrapping, p = 0 in the ghost cell of an open side or top).  Sizes
with an odd length stop the coarsening there (e.g. 48 x 32 x 40 -> 24 x 16 x 20 -> 12 x 8 x 10
-> 6 x 4 x 5); grids of a power of two times a small number coarsen furthest.

The coarsest level is solved exactly by a dense (pseudo-)inverse when it has at most
``DENSE_MAX`` cells (the pseudo-inverse for a closed box, whose constants are A's null
space); otherwise (an odd length early on) by ``coarse_sweeps`` symmetric Gauss-Seidel
sweep pairs from zero, a fixed linear SPD operator too.

Transfers.  Prolongation P is trilinear in cell centres (per axis, a fine cell takes 3/4 of
its coarse parent and 1/4 of the parent's neighbour on its side; across a wall the
neighbour is the parent itself, across an open side the ghost 0, across a periodic side the
far cell).  Restriction is exactly the transpose, scaled: b_{l+1} = (1/2) P^T r_l, which is
4 x the full-weighting average (P^T / 8) because A is scaled by h^2 and the coarse h is 2h.
Both run as three one-axis passes through two scratch arrays.

Smoother.  Red-black Gauss-Seidel (:mod:`steamlab.pressure.sor` with omega = 1):
``smoothing`` sweeps red-then-black before the coarse correction and as many sweeps
black-then-red, each colour in reverse order, after it.  The post-smoother is then the
adjoint of the pre-smoother and, with R = P^T / 2 and a symmetric coarse solve, the
V-cycle is a symmetric positive definite operator: a valid CG preconditioner (checked in
the tests: <M^-1 a, c> = <a, M^-1 c>, <M^-1 a, a> > 0).  For a closed box the preconditioned
residual is projected onto mean zero.

All level arrays live in flat buffers allocated once per grid (:class:`MgpcgWorkspace`); a level
is a reshaped view, so project() allocates nothing.  The whole solve, V-cycle included,
is one numba function (the CG loop is :func:`steamlab.kernels.krylov.box_pcg`); every kernel
is parallel over k-slabs with deterministic reductions (levels of at most ``SERIAL_CELLS``
cells run the same slab code serially, see :mod:`steamlab.kernels.mac`), and the results are
bit-identical for any thread count.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import prange

from steamlab.core.grid import PERIODIC, WALL, MacGrid
from steamlab.core.registry import register
from steamlab.kernels.jit import jit
from steamlab.kernels.krylov import box_pcg
from steamlab.kernels.mac import SERIAL_CELLS, dot, fill, laplacian_diagonal_bc, residual_bc, subtract_mean
from steamlab.pressure import Projection, Workspace, check_common, check_int
from steamlab.pressure.sor import axis_matrix, sweep_backward, sweep_forward

DENSE_MAX = 512  # coarsest levels up to this many cells are solved by a dense inverse
_MIN_COARSE = 2  # no level has an axis shorter than this (unless the grid has)


# ---------------------------------------------------------------- transfers


@jit
def prolong_weights(f, nc, lo, hi):
    """Fine cell f of an axis with nc coarse cells: (I, J, wI, wJ), value = wI c[I] + wJ c[J]."""
    f = np.int64(f)  # a prange index may be unsigned, and unsigned - signed is float in numba
    big = f >> 1
    other = big - 1 if (f & 1) == 0 else big + 1
    wo = 0.25
    if other < 0 or other >= nc:
        code = lo if other < 0 else hi
        if code == PERIODIC:
            other = other + nc if other < 0 else other - nc
        elif code == WALL:
            other = big  # Neumann: the ghost mirrors the parent
        else:
            other = big  # open: the ghost is 0
            wo = 0.0
    return big, other, 0.75, wo


@jit
def restrict_weight(big, t, nc, lo, hi):
    """The t-th (0..3) fine cell that coarse cell ``big`` receives from, and its weight (P^T)."""
    nf = 2 * nc
    f = 2 * np.int64(big) - 1 + t
    if f < 0:
        if lo != PERIODIC:
            return 0, 0.0
        f += nf
    elif f >= nf:
        if hi != PERIODIC:
            return 0, 0.0
        f -= nf
    a, c, wa, wc = prolong_weights(f, nc, lo, hi)
    w = 0.0
    if a == big:
        w += wa
    if c == big:
        w += wc
    return f, w


@jit(inline="always")
def _restrict_xy_slab(r, t1, t2, k, bx, by):
    ny = r.shape[1]
    nyc, nxc = t2.shape[1], t2.shape[2]
    for j in range(ny):
        for big in range(nxc):
            if 0 < big < nxc - 1:  # the interior's fixed weights, in restrict_weight's order (bit for bit)
                f = 2 * big - 1
                t1[k, j, big] = ((0.25 * r[k, j, f] + 0.75 * r[k, j, f + 1]) + 0.75 * r[k, j, f + 2]) + 0.25 * r[
                    k, j, f + 3
                ]
                continue
            acc = 0.0
            for t in range(4):
                f, w = restrict_weight(big, t, nxc, bx, bx)
                if w != 0.0:
                    acc += w * r[k, j, f]
            t1[k, j, big] = acc
    for big in range(nyc):
        for i in range(nxc):
            t2[k, big, i] = 0.0
        for t in range(4):
            f, w = restrict_weight(big, t, nyc, by, by)
            if w != 0.0:
                for i in range(nxc):
                    t2[k, big, i] += w * t1[k, f, i]


@jit(inline="always")
def _restrict_z_slab(t2, out, big, scale, bt):
    nzc, nyc, nxc = out.shape
    for j in range(nyc):
        for i in range(nxc):
            out[big, j, i] = 0.0
    for t in range(4):
        f, w = restrict_weight(big, t, nzc, WALL, bt)
        if w != 0.0:
            w *= scale
            for j in range(nyc):
                for i in range(nxc):
                    out[big, j, i] += w * t2[f, j, i]


@jit(parallel=True)
def _restrict_par(r, out, t1, t2, scale, bx, by, bt):
    for k in prange(r.shape[0]):
        _restrict_xy_slab(r, t1, t2, k, bx, by)
    for big in prange(out.shape[0]):
        _restrict_z_slab(t2, out, big, scale, bt)


@jit
def _restrict_ser(r, out, t1, t2, scale, bx, by, bt):
    for k in range(r.shape[0]):
        _restrict_xy_slab(r, t1, t2, k, bx, by)
    for big in range(out.shape[0]):
        _restrict_z_slab(t2, out, big, scale, bt)


@jit
def restrict(r, out, t1, t2, scale, bx, by, bt):
    """``out = scale * P^T r`` (fine r (nz, ny, nx) to coarse out), one axis at a time;
    t1 (nz, ny, nxc) and t2 (nz, nyc, nxc) are scratch."""
    if r.size <= SERIAL_CELLS:
        _restrict_ser(r, out, t1, t2, scale, bx, by, bt)
    else:
        _restrict_par(r, out, t1, t2, scale, bx, by, bt)


@jit(inline="always")
def _prolong_slab(e, x, t1, t2, k, bx, by, bt):
    nz, ny, nx = x.shape
    nzc, nyc, nxc = e.shape
    ka, kc, wka, wkc = prolong_weights(k, nzc, WALL, bt)
    for j in range(nyc):
        for i in range(nxc):
            t2[k, j, i] = wka * e[ka, j, i] + wkc * e[kc, j, i]
    for j in range(ny):
        ja, jc, wja, wjc = prolong_weights(j, nyc, by, by)
        for i in range(nxc):
            t1[k, j, i] = wja * t2[k, ja, i] + wjc * t2[k, jc, i]
    for j in range(ny):
        for i in range(nx):
            ia, ic, wia, wic = prolong_weights(i, nxc, bx, bx)
            x[k, j, i] += wia * t1[k, j, ia] + wic * t1[k, j, ic]


@jit(parallel=True)
def _prolong_par(e, x, t1, t2, bx, by, bt):
    for k in prange(x.shape[0]):
        _prolong_slab(e, x, t1, t2, k, bx, by, bt)


@jit
def _prolong_ser(e, x, t1, t2, bx, by, bt):
    for k in range(x.shape[0]):
        _prolong_slab(e, x, t1, t2, k, bx, by, bt)


@jit
def prolong_add(e, x, t1, t2, bx, by, bt):
    """``x += P e`` (coarse e to fine x), one axis at a time; t1 (nz, ny, nxc) and
    t2 (nz, nyc, nxc) are scratch."""
    if x.size <= SERIAL_CELLS:
        _prolong_ser(e, x, t1, t2, bx, by, bt)
    else:
        _prolong_par(e, x, t1, t2, bx, by, bt)


@jit
def dense_solve(minv, b, x):
    """``x = Minv b`` over the flattened cells (serial, fixed order)."""
    n = minv.shape[0]
    bf = b.reshape(n)
    xf = x.reshape(n)
    for r in range(n):
        acc = 0.0
        for c in range(n):
            acc += minv[r, c] * bf[c]
        xf[r] = acc


# ---------------------------------------------------------------- the V-cycle and CG


@jit
def level(buf, offs, dims, lv):
    """Level ``lv``'s view of a flat buffer."""
    n0 = dims[lv, 0]
    n1 = dims[lv, 1]
    n2 = dims[lv, 2]
    return buf[offs[lv] : offs[lv] + n0 * n1 * n2].reshape((n0, n1, n2))


@jit
def scratch(buf, n0, n1, n2):
    return buf[: n0 * n1 * n2].reshape((n0, n1, n2))


@jit
def vcycle(xs, bs, rs, ds, ids, t1s, t2s, offs, dims, nlev, minv, dense, nu, ncs, bx, by, bt, partial):
    """Level 0 of ``xs`` = V-cycle applied to level 0 of ``bs`` (flat level buffers)."""
    for lv in range(nlev - 1):
        x = level(xs, offs, dims, lv)
        b = level(bs, offs, dims, lv)
        d = level(ds, offs, dims, lv)
        inv_d = level(ids, offs, dims, lv)
        fill(x, 0.0)
        for _ in range(nu):
            sweep_forward(x, b, d, inv_d, 1.0, bx, by, bt)
        r = level(rs, offs, dims, lv)
        residual_bc(b, x, r, bx, by, bt, partial)
        nz, ny, nx = x.shape
        nyc = dims[lv + 1, 1]
        nxc = dims[lv + 1, 2]
        restrict(
            r, level(bs, offs, dims, lv + 1), scratch(t1s, nz, ny, nxc), scratch(t2s, nz, nyc, nxc), 0.5, bx, by, bt
        )
    lv = nlev - 1
    x = level(xs, offs, dims, lv)
    b = level(bs, offs, dims, lv)
    if dense:
        dense_solve(minv, b, x)
    else:
        d = level(ds, offs, dims, lv)
        inv_d = level(ids, offs, dims, lv)
        fill(x, 0.0)
        for _ in range(ncs):
            sweep_forward(x, b, d, inv_d, 1.0, bx, by, bt)
            sweep_backward(x, b, d, inv_d, 1.0, bx, by, bt)
    for lv in range(nlev - 2, -1, -1):
        x = level(xs, offs, dims, lv)
        b = level(bs, offs, dims, lv)
        d = level(ds, offs, dims, lv)
        inv_d = level(ids, offs, dims, lv)
        nz, ny, nx = x.shape
        nyc = dims[lv + 1, 1]
        nxc = dims[lv + 1, 2]
        prolong_add(level(xs, offs, dims, lv + 1), x, scratch(t1s, nz, ny, nxc), scratch(t2s, nz, nyc, nxc), bx, by, bt)
        for _ in range(nu):
            sweep_backward(x, b, d, inv_d, 1.0, bx, by, bt)


@jit
def precondition(pc, r, z, partial):
    """``z = M^-1 r`` (r and z are level 0 of ``bs`` and ``xs``); returns r . z.

    ``pc = (xs, bs, rs, ds, ids, t1s, t2s, offs, dims, nlev, minv, dense, nu, ncs, bx, by, bt,
    closed)``: the level buffers of :class:`MgpcgWorkspace` and the cycle's settings
    (:meth:`MgpcgWorkspace.cycle`).
    """
    xs, bs, rs, ds, ids, t1s, t2s, offs, dims, nlev, minv, dense, nu, ncs, bx, by, bt, closed = pc
    vcycle(xs, bs, rs, ds, ids, t1s, t2s, offs, dims, nlev, minv, dense, nu, ncs, bx, by, bt, partial)
    if closed:
        subtract_mean(z, partial)
    return dot(r, z, partial)


@jit
def mgpcg_solve(b, bb, x, r, z, s, q, pc, partial, tol, max_iter, warm):
    """Solve A x = b in place by V-cycle-preconditioned CG; returns (iterations, ||b - A x|| / ||b||).

    ``r`` and ``z`` must be the level-0 views of ``bs`` and ``xs`` (``pc``, see
    :func:`precondition`).  Stops when the true relative residual is <= ``tol`` or after
    ``max_iter`` iterations; restarts from the true residual (a few times at most) when the
    recursive one has drifted from it (:func:`steamlab.kernels.krylov.box_pcg`).
    """
    return box_pcg(precondition, pc, b, bb, x, r, z, s, q, partial, tol, max_iter, warm, pc[14], pc[15], pc[16])


# ---------------------------------------------------------------- set-up


def level_shapes(shape) -> list[tuple[int, int, int]]:
    """(nz, ny, nx) of every level: halve all axes while all are even and the halves >= 2."""
    shapes = [tuple(int(n) for n in shape)]
    while all(n % 2 == 0 and n // 2 >= _MIN_COARSE for n in shapes[-1]):
        shapes.append(tuple(n // 2 for n in shapes[-1]))
    return shapes


def dense_matrix(grid_axes_) -> np.ndarray:
    """A on a (small) level as a dense matrix, cells in C order (k, j, i): the Kronecker sum of
    the three 1D parts (``grid_axes_`` = ((n, lo, hi) for z, y, x))."""
    (nz, lz, hz), (ny, ly, hy), (nx, lx, hx) = grid_axes_
    ez, ey, ex = np.eye(nz), np.eye(ny), np.eye(nx)
    return (
        np.kron(axis_matrix(nz, lz, hz), np.kron(ey, ex))
        + np.kron(ez, np.kron(axis_matrix(ny, ly, hy), ex))
        + np.kron(ez, np.kron(ey, axis_matrix(nx, lx, hx)))
    )


class MgpcgWorkspace(Workspace):
    """Flat per-level buffers (solution, right-hand side, residual, diagonal and its inverse),
    the transfer scratch, the CG vectors and the coarsest level's dense inverse."""

    def __init__(self, grid: MacGrid):
        super().__init__(grid)
        bx, by, bt = self.codes
        shapes = level_shapes(grid.shape)
        self.shapes = shapes
        self.nlev = len(shapes)
        sizes = [a * b * c for a, b, c in shapes]
        self.dims = np.array(shapes, dtype=np.int64)
        self.offs = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        total = int(self.offs[-1])
        self.xs, self.bs, self.rs, self.ds = (np.zeros(total) for _ in range(4))
        for lv in range(self.nlev):
            laplacian_diagonal_bc(self._view(self.ds, lv), bx, by, bt)
        self.ids = 1.0 / self.ds
        n0 = sizes[0]
        self.t1s = np.zeros(max(1, n0 // 2))
        self.t2s = np.zeros(max(1, n0 // 4))
        self.r = self._view(self.bs, 0)  # CG residual = level 0's right-hand side
        self.z = self._view(self.xs, 0)  # preconditioned residual = level 0's solution
        self.s = np.zeros(grid.shape)
        self.q = np.zeros(grid.shape)
        coarse = shapes[-1]
        self.dense = sizes[-1] <= DENSE_MAX
        if self.dense:
            a = dense_matrix(((coarse[0], WALL, bt), (coarse[1], by, by), (coarse[2], bx, bx)))
            minv = np.linalg.pinv(a, hermitian=True) if self.closed else np.linalg.inv(a)
            self.minv = np.ascontiguousarray(0.5 * (minv + minv.T))
        else:
            self.minv = np.zeros((1, 1))

    def _view(self, buf, lv):
        return buf[self.offs[lv] : self.offs[lv + 1]].reshape(self.shapes[lv])

    def cycle(self, params) -> tuple:
        """The preconditioner's data for :func:`precondition`: the level buffers and the
        cycle's settings (``params.smoothing``, ``params.coarse_sweeps``)."""
        bx, by, bt = self.codes
        return (
            self.xs,
            self.bs,
            self.rs,
            self.ds,
            self.ids,
            self.t1s,
            self.t2s,
            self.offs,
            self.dims,
            self.nlev,
            self.minv,
            self.dense,
            int(params.smoothing),
            int(params.coarse_sweeps),
            bx,
            by,
            bt,
            self.closed,
        )

    def apply_preconditioner(self, r, z, params) -> float:
        """z = M^-1 r (copies through level 0's buffers; for tests); returns r . z."""
        self.r[...] = r
        rz = precondition(self.cycle(params), self.r, self.z, self.partial)
        z[...] = self.z
        return float(rz)


# ---------------------------------------------------------------- the plugin


@dataclass
class MgpcgParams:
    """``tol``: relative residual ||b - A p|| / ||b|| to reach; ``max_iter``: CG iteration cap;
    ``warm_start``: start from the previous pressure (``extrapolate``: from 2 p^n - p^(n-1),
    docs/numerics.md#warm-start); ``smoothing``: red-black Gauss-Seidel
    sweeps before and after each coarse correction; ``coarse_sweeps``: symmetric sweep pairs
    on a coarsest level too large for the dense solve."""

    name: str = "mgpcg"
    tol: float = 1e-6
    max_iter: int = 200
    warm_start: bool = True
    extrapolate: bool = True
    smoothing: int = 2
    coarse_sweeps: int = 20


@register("pressure", "mgpcg", MgpcgParams)
class MgpcgSolver(Projection):
    """CG preconditioned by a geometric multigrid V-cycle (McAdams et al. 2010); iterations nearly flat in n."""

    @classmethod
    def memory_bytes(cls, params, grid: MacGrid, itemsize: int, **context) -> int:
        """b, x, s, q on the grid; x, b, r, the diagonal and its inverse on every level; the transfer
        scratch; the coarsest level's dense inverse (and the matrix it is made from)."""
        sizes = [a * b * c for a, b, c in level_shapes(grid.shape)]
        dense = 3 * sizes[-1] ** 2 if sizes[-1] <= DENSE_MAX else 1
        return 8 * (4 * grid.ncells + 5 * sum(sizes) + sizes[0] // 2 + sizes[0] // 4 + dense + grid.nz)

    def check_params(self, params) -> None:
        check_common(params)
        check_int(params.smoothing, "smoothing")
        check_int(params.coarse_sweeps, "coarse_sweeps")

    def make_workspace(self, grid: MacGrid) -> MgpcgWorkspace:
        return MgpcgWorkspace(grid)

    def solve(self, ws: MgpcgWorkspace, x, bb: float) -> tuple[int, float]:
        pr = self.params
        return mgpcg_solve(
            ws.b,
            bb,
            x,
            ws.r,
            ws.z,
            ws.s,
            ws.q,
            ws.cycle(pr),
            ws.partial,
            float(pr.tol),
            int(pr.max_iter),
            bool(pr.warm_start),
        )

    def levels(self, grid: MacGrid) -> list[tuple[int, int, int]]:
        """(nz, ny, nx) of the multigrid levels used on ``grid``."""
        return list(self.workspace(grid).shapes)
