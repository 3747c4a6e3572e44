"""``pressure=masked_mgpcg``: the projection around solid obstacles, by multigrid-preconditioned CG.

The system is ``masked_mic0``'s, the matrix of the open faces (:mod:`steamlab.pressure.masked`),
so every box kind and any solid cells are one rule; the preconditioner is one geometric
multigrid V-cycle, as in ``pressure=mgpcg`` (McAdams, Sifakis & Teran 2010), on operators
that see the solids:

- **Levels** halve every axis while all lengths are even and the halves >= 2
  (:func:`steamlab.pressure.mgpcg.level_shapes`).  A coarse face covers 2 x 2 fine faces of
  its plane; its weight is their mean, the open fraction of its area.  Each level's
  operator is the masked one with these weights: a coarse cell sees a solid where most of
  its children do, a face stays open while any of its fine faces is (the coarse levels may
  join fluid regions, never split them), and a level without solids is exactly ``mgpcg``'s.
  A *dead* cell, with no open face (solid, or all children solid), has the row p = 0.
- **Transfers** are ``mgpcg``'s trilinear prolongation P and restriction (1/2) P^T with the
  box's boundary kinds; a coarse dead cell's right-hand side is set to 0 after the
  restriction, so it takes no part (its column of P is dropped, on both sides).
- **Smoother**: red-black Gauss-Seidel on the masked operator,
  ``x_c = (b_c + sum_f w_f x_nb(f)) / d_c``, ``smoothing`` sweeps red then black before the
  coarse correction, then ``boundary_sweeps`` more of only the rows beside solids (the rows
  that are not plain, :func:`steamlab.pressure.masked.plain_rows`: extra smoothing where the
  coarse levels see the solids least well, as McAdams et al. smooth their boundary band);
  after it the same in the adjoint order (band sweeps first, black then red, each colour in
  reverse order).  Within a colour the k-slabs are independent (z is never periodic), so the
  sweep runs in parallel and is bit-identical for any thread count.  The interior of a plain
  row takes its weights once, to the same bits (docs/performance.md#solids: the residual and the
  product 1.2-1.8x faster, the sweep 1.0-1.4x).
- **Coarsest level**: a dense pseudo-inverse of its matrix when it has at most
  ``DENSE_MAX`` cells (a closed box or a sealed region makes it singular), otherwise
  ``coarse_sweeps`` symmetric sweep pairs from zero.

With R = P^T / 2, adjoint smoothers and a symmetric coarse solve the V-cycle is a symmetric
positive definite operator, a valid CG preconditioner (the tests check <M^-1 a, c> =
<a, M^-1 c> and <M^-1 a, a> > 0 with solids).  Where closed regions exist, the
preconditioned residual is projected onto zero mean over each of them.  On the teacup at
64^3 it takes 6 CG iterations a step where ``masked_mic0`` takes 43 (docs/performance.md#solids).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import prange

from steamlab.core.grid import MacGrid
from steamlab.core.registry import register
from steamlab.kernels.jit import jit
from steamlab.kernels.krylov import pcg
from steamlab.kernels.mac import SERIAL_CELLS, dot, fill
from steamlab.physics.solids import Solids
from steamlab.pressure import check_common, check_int
from steamlab.pressure.masked import (
    MaskedProjection,
    MaskedWorkspace,
    _row,
    diagonal,
    masked_apply,
    masked_residual,
    neighbours,
    plain_neighbours,
    plain_rows,
    region_mean,
    residual,
    row_weights,
)
from steamlab.pressure.mgpcg import (
    DENSE_MAX,
    MgpcgParams,
    dense_solve,
    level,
    level_shapes,
    prolong_add,
    restrict,
    scratch,
)

# ---------------------------------------------------------------- the smoother


@jit(inline="always")
def _relax(x, b, inv_d, fu, fv, fw, k, j, i, bx, by):
    """Gauss-Seidel at cell (k, j, i): ``x_c = (b_c + sum_f w_f x_nb(f)) / d_c``."""
    x[k, j, i] = (b[k, j, i] + neighbours(x, k, j, i, fu, fv, fw, bx, by)) * inv_d[k, j, i]


@jit
def _relax_end(x, b, inv_d, fu, fv, fw, k, j, i, bx, by):
    """:func:`_relax` as a call, not inlined: for the end cells of a plain row (inlined there it
    doubled the solver's compile time for no measurable speed)."""
    _relax(x, b, inv_d, fu, fv, fw, k, j, i, bx, by)


@jit(inline="always")
def _colour_slab(x, b, inv_d, fu, fv, fw, plain, k, bx, by, colour, reverse, band):
    """Relax the cells of slab k with (i + j + k) % 2 == colour:
    ``x_c = (b_c + sum_f w_f x_nb(f)) / d_c``.  Cells of one colour are independent but across an
    odd periodic side (rows 0 and ny - 1, cells 0 and nx - 1), so ``reverse`` takes the last row
    first and the last cell of each row before the first: the adjoint order.  (Rows walked
    backwards were 2x slower.)  A plain row (:func:`steamlab.pressure.masked.plain_rows`) relaxes
    its interior cells with the row's weights, as the box's sweep does (the same bits); ``band``
    relaxes only the rows that are not plain."""
    ny, nx = x.shape[1], x.shape[2]
    k = np.int64(k)  # a prange index may be unsigned, and unsigned - signed is float in numba
    for jj in range(ny):
        j = (ny - 1 if jj == 0 else jj - 1) if reverse else jj
        i0 = (colour + j + k) & 1
        if plain[k, j]:
            if band:
                continue
            last = i0 + ((nx - 1 - i0) // 2) * 2 == nx - 1
            if reverse and last:
                _relax_end(x, b, inv_d, fu, fv, fw, k, j, nx - 1, bx, by)
            if i0 == 0:
                _relax_end(x, b, inv_d, fu, fv, fw, k, j, 0, bx, by)
            rw = row_weights(fu, fv, fw, k, j, 1, bx, by)
            idr = inv_d[k, j, 1]
            for i in range(2 - i0, nx - 1, 2):
                x[k, j, i] = (b[k, j, i] + plain_neighbours(x, k, j, i, rw)) * idr
            if last and not reverse:
                _relax_end(x, b, inv_d, fu, fv, fw, k, j, nx - 1, bx, by)
            continue
        n = (nx - i0 + 1) // 2
        for m in range(n):
            i = (i0 + 2 * (n - 1) if m == 0 else i0 + 2 * (m - 1)) if reverse else i0 + 2 * m
            _relax(x, b, inv_d, fu, fv, fw, k, j, i, bx, by)


@jit(parallel=True)
def _colour_par(x, b, inv_d, fu, fv, fw, plain, bx, by, colour, reverse, band):
    for k in prange(x.shape[0]):
        _colour_slab(x, b, inv_d, fu, fv, fw, plain, k, bx, by, colour, reverse, band)


@jit
def _colour_ser(x, b, inv_d, fu, fv, fw, plain, bx, by, colour, reverse, band):
    for k in range(x.shape[0]):
        _colour_slab(x, b, inv_d, fu, fv, fw, plain, k, bx, by, colour, reverse, band)


@jit
def colour_pass(x, b, inv_d, fu, fv, fw, plain, bx, by, colour, reverse, band):
    """Gauss-Seidel on every cell of one colour, in place (parallel over k, serial on small grids)."""
    if x.size <= SERIAL_CELLS:
        _colour_ser(x, b, inv_d, fu, fv, fw, plain, bx, by, colour, reverse, band)
    else:
        _colour_par(x, b, inv_d, fu, fv, fw, plain, bx, by, colour, reverse, band)


@jit
def sweep_forward(x, b, inv_d, fu, fv, fw, plain, bx, by, band):
    """One red-black sweep on the masked operator: red (colour 0) then black.  (Both colours in
    one pass over memory, as ``pressure=sor`` does, gained nothing here: this sweep is
    compute-bound.)  The colours and ``band`` are run-time values: numba compiles a callee once
    for each literal argument it is called with."""
    for colour in range(2):
        colour_pass(x, b, inv_d, fu, fv, fw, plain, bx, by, colour, False, band)


@jit
def sweep_backward(x, b, inv_d, fu, fv, fw, plain, bx, by, band):
    """The adjoint of :func:`sweep_forward`: black then red, each in reverse order."""
    for c in range(2):
        colour_pass(x, b, inv_d, fu, fv, fw, plain, bx, by, 1 - c, True, band)


@jit(parallel=True)
def _mask_par(a, live):
    for k in prange(a.shape[0]):
        for j in range(a.shape[1]):
            for i in range(a.shape[2]):
                a[k, j, i] *= live[k, j, i]


@jit
def _mask_ser(a, live):
    for k in range(a.shape[0]):
        for j in range(a.shape[1]):
            for i in range(a.shape[2]):
                a[k, j, i] *= live[k, j, i]


@jit
def mask_dead(a, live):
    """``a *= live``: 0 in the dead cells (``live`` 0 there, 1 elsewhere)."""
    if a.size <= SERIAL_CELLS:
        _mask_ser(a, live)
    else:
        _mask_par(a, live)


# ---------------------------------------------------------------- the V-cycle and CG


@jit
def faces(buf, offs, dims, lv, axis):
    """Level ``lv``'s view of a flat buffer of the faces normal to ``axis`` (0 x, 1 y, 2 z)."""
    n0 = dims[lv, 0] + (1 if axis == 2 else 0)
    n1 = dims[lv, 1] + (1 if axis == 1 else 0)
    n2 = dims[lv, 2] + (1 if axis == 0 else 0)
    return buf[offs[lv] : offs[lv] + n0 * n1 * n2].reshape((n0, n1, n2))


@jit
def rows(buf, offr, dims, lv):
    """Level ``lv``'s view of the flat buffer of its plain-row flags, shape (nz, ny)."""
    return buf[offr[lv] : offr[lv + 1]].reshape((dims[lv, 0], dims[lv, 1]))


@jit
def vcycle(lv_data, cycle):
    """Level 0 of ``xs`` = the V-cycle applied to level 0 of ``bs`` (flat level buffers)."""
    xs, bs, rs, ds, ids, lives, wus, wvs, wws, plains, offs, offu, offv, offw, offr, dims, t1s, t2s, partial = lv_data
    nlev, minv, dense, nu, nb, ncs, bx, by, bt = cycle
    for lv in range(nlev - 1):
        x = level(xs, offs, dims, lv)
        b = level(bs, offs, dims, lv)
        inv_d = level(ids, offs, dims, lv)
        fu = faces(wus, offu, dims, lv, 0)
        fv = faces(wvs, offv, dims, lv, 1)
        fw = faces(wws, offw, dims, lv, 2)
        plain = rows(plains, offr, dims, lv)
        fill(x, 0.0)
        for m in range(nu + nb):  # nu sweeps of every row, then nb of the band beside solids
            sweep_forward(x, b, inv_d, fu, fv, fw, plain, bx, by, m >= nu)
        r = level(rs, offs, dims, lv)
        residual(b, x, r, fu, fv, fw, level(ds, offs, dims, lv), plain, bx, by, partial)
        nz, ny, nx = x.shape
        nyc = dims[lv + 1, 1]
        nxc = dims[lv + 1, 2]
        bc = level(bs, offs, dims, lv + 1)
        restrict(r, bc, scratch(t1s, nz, ny, nxc), scratch(t2s, nz, nyc, nxc), 0.5, bx, by, bt)
        mask_dead(bc, level(lives, offs, dims, lv + 1))
    lv = nlev - 1
    x = level(xs, offs, dims, lv)
    b = level(bs, offs, dims, lv)
    if dense:
        dense_solve(minv, b, x)
    else:
        inv_d = level(ids, offs, dims, lv)
        fu = faces(wus, offu, dims, lv, 0)
        fv = faces(wvs, offv, dims, lv, 1)
        fw = faces(wws, offw, dims, lv, 2)
        plain = rows(plains, offr, dims, lv)
        fill(x, 0.0)
        for _ in range(ncs):  # every row: ``dense`` is False here, and a run-time value
            sweep_forward(x, b, inv_d, fu, fv, fw, plain, bx, by, dense)
            sweep_backward(x, b, inv_d, fu, fv, fw, plain, bx, by, dense)
    for lv in range(nlev - 2, -1, -1):
        x = level(xs, offs, dims, lv)
        b = level(bs, offs, dims, lv)
        inv_d = level(ids, offs, dims, lv)
        fu = faces(wus, offu, dims, lv, 0)
        fv = faces(wvs, offv, dims, lv, 1)
        fw = faces(wws, offw, dims, lv, 2)
        plain = rows(plains, offr, dims, lv)
        nz, ny, nx = x.shape
        nyc = dims[lv + 1, 1]
        nxc = dims[lv + 1, 2]
        prolong_add(level(xs, offs, dims, lv + 1), x, scratch(t1s, nz, ny, nxc), scratch(t2s, nz, nyc, nxc), bx, by, bt)
        for m in range(nb + nu):  # the adjoint: the band first
            sweep_backward(x, b, inv_d, fu, fv, fw, plain, bx, by, m < nb)


@jit
def precondition(pc, r, z, partial):
    """``z = M^-1 r`` (r and z are level 0 of ``bs`` and ``xs``), then zero mean over each closed
    region; returns r . z.  ``pc = (levels, cycle, regions)`` (:meth:`MaskedMgWorkspace.cycle`)."""
    lv_data, cycle, regions = pc
    vcycle(lv_data, cycle)
    n_regions, label, total, count = regions
    if n_regions:
        region_mean(z, label, total, count)
    return dot(r, z, partial)


@jit
def masked_mgpcg_solve(b, bb, x, r, z, s, q, op, pc, partial, tol, max_iter, warm):
    """Solve A x = b in place by V-cycle-preconditioned CG on the matrix of the open faces
    (``op = (fu, fv, fw, diag, plain, bx, by)``); returns (iterations, ||b - A x|| / ||b||), restarting
    from the true residual where the recursive one drifted (:func:`steamlab.kernels.krylov.pcg`)."""
    target = tol * tol * bb
    it, rr = pcg(
        masked_apply, masked_residual, op, precondition, pc, b, bb, x, r, z, s, q, partial, target, max_iter, warm, True
    )
    return it, np.sqrt(rr / bb)


@jit
def dense_operator(fu, fv, fw, diag, bx, by, e, a):
    """The masked operator on a small level as a dense matrix ``a`` (cells in C order), column by
    column from A e_c; ``e`` is scratch of the level's shape."""
    nz, ny, nx = e.shape
    n = e.size
    ef = e.reshape(n)
    for c in range(n):
        ef[:] = 0.0
        ef[c] = 1.0
        for k in range(nz):
            for j in range(ny):
                for i in range(nx):
                    a[(k * ny + j) * nx + i, c] = _row(e, k, j, i, fu, fv, fw, diag, bx, by)


# ---------------------------------------------------------------- set-up


def coarse_faces(wu, wv, ww):
    """The next level's face weights: each coarse face the mean of the 2 x 2 fine faces it covers."""
    cu = 0.25 * (wu[0::2, 0::2, 0::2] + wu[1::2, 0::2, 0::2] + wu[0::2, 1::2, 0::2] + wu[1::2, 1::2, 0::2])
    cv = 0.25 * (wv[0::2, 0::2, 0::2] + wv[1::2, 0::2, 0::2] + wv[0::2, 0::2, 1::2] + wv[1::2, 0::2, 1::2])
    cw = 0.25 * (ww[0::2, 0::2, 0::2] + ww[0::2, 1::2, 0::2] + ww[0::2, 0::2, 1::2] + ww[0::2, 1::2, 1::2])
    return cu, cv, cw


def _offsets(sizes) -> np.ndarray:
    return np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)


class MaskedMgWorkspace(MaskedWorkspace):
    """The masked matrix and CG vectors (:class:`steamlab.pressure.masked.MaskedWorkspace`), and per
    level in flat buffers: solution, right-hand side, residual, diagonal and its inverse, the
    live mask and the face weights (float32: multiples of 4^-level, exact), with the transfer
    scratch and the coarsest level's dense pseudo-inverse."""

    def __init__(self, grid: MacGrid, solids: Solids | None):
        super().__init__(grid, solids)
        bx, by, bt = self.codes
        shapes = level_shapes(grid.shape)
        self.shapes = shapes
        self.nlev = len(shapes)
        sizes = [a * b * c for a, b, c in shapes]
        self.dims = np.array(shapes, dtype=np.int64)
        self.offs = _offsets(sizes)
        self.offu = _offsets([a * b * (c + 1) for a, b, c in shapes])
        self.offv = _offsets([a * (b + 1) * c for a, b, c in shapes])
        self.offw = _offsets([(a + 1) * b * c for a, b, c in shapes])
        self.offr = _offsets([a * b for a, b, _ in shapes])
        total = int(self.offs[-1])
        self.xs, self.bs, self.rs, self.ds, self.ids, self.lives = (np.zeros(total) for _ in range(6))
        self.wus = np.zeros(int(self.offu[-1]), np.float32)
        self.wvs = np.zeros(int(self.offv[-1]), np.float32)
        self.wws = np.zeros(int(self.offw[-1]), np.float32)
        wu, wv, ww = (m.astype(np.float32) for m in (self.sol.fu, self.sol.fv, self.sol.fw))
        for lv in range(self.nlev):
            if lv:
                wu, wv, ww = coarse_faces(wu, wv, ww)
            for view, weights in zip(self.level_faces(lv), (wu, wv, ww)):
                view[...] = weights
            open_sum = wu[:, :, :-1] + wu[:, :, 1:] + wv[:, :-1] + wv[:, 1:] + ww[:-1] + ww[1:]
            live = self._view(self.lives, lv)
            live[...] = open_sum > 0
            diagonal(wu, wv, ww, (live == 0).view(np.uint8), bx, by, self._view(self.ds, lv))
        self.ids[...] = 1.0 / self.ds
        self.plains = np.zeros(int(self.offr[-1]), np.uint8)
        for lv in range(self.nlev):
            self.plains[self.offr[lv] : self.offr[lv + 1]] = plain_rows(
                *self.level_faces(lv),
                self._view(self.ds, lv),
            ).ravel()
        n0 = sizes[0]
        self.t1s = np.zeros(max(1, n0 // 2))
        self.t2s = np.zeros(max(1, n0 // 4))
        self.r = self._view(self.bs, 0)  # CG residual = level 0's right-hand side
        self.z = self._view(self.xs, 0)  # preconditioned residual = level 0's solution
        self.dense = sizes[-1] <= DENSE_MAX
        if self.dense:
            lv = self.nlev - 1
            n = sizes[-1]
            a = np.zeros((n, n))
            dense_operator(
                *self.level_faces(lv),
                self._view(self.ds, lv),
                bx,
                by,
                np.zeros(shapes[-1]),
                a,
            )
            live = self._view(self.lives, lv).ravel() > 0
            sub = a[np.ix_(live, live)]
            minv = np.eye(n)  # a dead cell's row is p = b: exactly decoupled, so p stays 0 in a solid
            inv = np.linalg.pinv(0.5 * (sub + sub.T), hermitian=True)
            minv[np.ix_(live, live)] = 0.5 * (inv + inv.T)
            self.minv = np.ascontiguousarray(minv)
        else:
            self.minv = np.zeros((1, 1))

    def _view(self, buf, lv):
        return buf[self.offs[lv] : self.offs[lv + 1]].reshape(self.shapes[lv])

    def level_faces(self, lv) -> tuple:
        """Level ``lv``'s views of the x, y and z face weights."""
        nz, ny, nx = self.shapes[lv]
        return (
            self.wus[self.offu[lv] : self.offu[lv + 1]].reshape((nz, ny, nx + 1)),
            self.wvs[self.offv[lv] : self.offv[lv + 1]].reshape((nz, ny + 1, nx)),
            self.wws[self.offw[lv] : self.offw[lv + 1]].reshape((nz + 1, ny, nx)),
        )

    def cycle(self, params) -> tuple:
        """The preconditioner's data for :func:`precondition`: (the level buffers, the cycle's
        settings, the closed regions)."""
        bx, by, bt = self.codes
        levels = (
            self.xs,
            self.bs,
            self.rs,
            self.ds,
            self.ids,
            self.lives,
            self.wus,
            self.wvs,
            self.wws,
            self.plains,
            self.offs,
            self.offu,
            self.offv,
            self.offw,
            self.offr,
            self.dims,
            self.t1s,
            self.t2s,
            self.partial,
        )
        settings = (
            self.nlev,
            self.minv,
            self.dense,
            int(params.smoothing),
            int(params.boundary_sweeps),
            int(params.coarse_sweeps),
            bx,
            by,
            bt,
        )
        return levels, settings, (self.n_regions, self.region, self.region_total, self.region_count)

    def apply_preconditioner(self, r, z, params) -> float:
        """z = M^-1 r (through level 0's buffers; for tests); returns r . z."""
        self.r[...] = r
        rz = precondition(self.cycle(params), self.r, self.z, self.partial)
        z[...] = self.z
        return float(rz)


# ---------------------------------------------------------------- the plugin


@dataclass
class MaskedMgpcgParams(MgpcgParams):
    """``mgpcg``'s parameters (:class:`~steamlab.pressure.mgpcg.MgpcgParams`), with a higher CG
    iteration cap for the harder problems of solid scenes, and ``boundary_sweeps``: extra sweeps,
    before and after each coarse correction, of only the rows beside solids (0 for none)."""

    name: str = "masked_mgpcg"
    max_iter: int = 500
    boundary_sweeps: int = 1


@register("pressure", "masked_mgpcg", MaskedMgpcgParams)
class MaskedMgpcg(MaskedProjection):
    """CG preconditioned by a multigrid V-cycle that sees the solids: ``mgpcg`` for scenes with obstacles."""

    @classmethod
    def memory_bytes(cls, params, grid: MacGrid, itemsize: int, solids: bool = False, **context) -> int:
        """The masked workspace; x, b, r, the diagonal, its inverse and the live mask on every
        level; three float32 face arrays and the plain-row flags per level; the transfer scratch;
        the dense inverse."""
        shapes = level_shapes(grid.shape)
        sizes = [a * b * c for a, b, c in shapes]
        nfaces = sum(3 * a * b * c + a * b + b * c + a * c for a, b, c in shapes)
        dense = 3 * sizes[-1] ** 2 if sizes[-1] <= DENSE_MAX else 1
        rows = sum(a * b for a, b, _ in shapes)  # the plain-row flags (uint8)
        own = 8 * (6 * sum(sizes) + sizes[0] // 2 + sizes[0] // 4 + dense) + 4 * nfaces + rows
        return super().memory_bytes(params, grid, itemsize, solids=solids) + own

    def check_params(self, params) -> None:
        check_common(params)
        check_int(params.smoothing, "smoothing")
        check_int(params.coarse_sweeps, "coarse_sweeps")
        check_int(params.boundary_sweeps, "boundary_sweeps", low=0)

    def make_workspace(self, grid: MacGrid) -> MaskedMgWorkspace:
        return MaskedMgWorkspace(grid, self.solids)

    def solve(self, ws: MaskedMgWorkspace, x, bb: float) -> tuple[int, float]:
        pr = self.params
        # CG's matrix is level 0's: its float32 weights and diagonal are the open faces' exactly,
        # and the residual kernel compiled for the V-cycle serves both (one compile, not two)
        op = (
            *ws.level_faces(0),
            ws._view(ws.ds, 0),
            ws.plain,
            ws.bx,
            ws.by,
        )
        return masked_mgpcg_solve(
            ws.b,
            bb,
            x,
            ws.r,
            ws.z,
            ws.s,
            ws.q,
            op,
            ws.cycle(pr),
            ws.partial,
            float(pr.tol),
            int(pr.max_iter),
            bool(pr.warm_start),
        )

    def levels(self, grid: MacGrid) -> list[tuple[int, int, int]]:
        """(nz, ny, nx) of the multigrid levels used on ``grid``."""
        return list(self.workspace(grid).shapes)
