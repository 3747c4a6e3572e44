"""The matrix of the open faces: the Poisson operator every solver that honours solids shares.

The box solvers are specialised to the box's boundary codes; the masked ones take their
matrix from the open faces of :mod:`steamlab.physics.solids` (1 where flow may cross), so
walls, periodic and open sides, the open top and any solid cells are one rule: with
A = -h^2 lap_h on the fluid cells,

    (A p)_c = sum over the open faces f of c of w_f (p_c - p_nb(f)),   p_nb = 0 beyond an open side or top,

with weight w_f = 1 on an open face (0 on any other).  So a solid's face, like a wall, has
dp/dn = 0 and gets zero normal velocity; a solid cell has the row p = 0.  The same
functions take fractional weights, as on ``pressure=masked_mgpcg``'s coarse levels, where a
face's weight is the open fraction of the fine faces it covers.

The right-hand side is b = -(h rho / dt) (net face outflow of u*) after the faces that are
not open are zeroed, so div u = 0 in every fluid cell after ``u -= dt / (rho h) (face
difference of p)`` on the open faces (to the solver's tolerance).  Where no boundary holds
p (a closed box, or a fluid region the solids seal off from every open side and the top), p
is defined up to a constant per such region: b is projected onto zero mean over each of them
(over the whole closed box when the solids do not split it), and so is p
(:class:`MaskedProjection`).
"""

from __future__ import annotations

import numpy as np
from numba import prange

from steamlab.core.grid import PERIODIC, MacGrid
from steamlab.core.protocols import EVERY_BOX_AND_SOLIDS
from steamlab.kernels.jit import jit
from steamlab.kernels.mac import SERIAL_CELLS, dot, enforce_boundaries, scaled_divergence, sum_partials
from steamlab.physics.solids import Solids, mask_faces
from steamlab.pressure import Projection, Workspace


@jit
def axis_step(i, n, periodic):
    """Neighbour indices and factors of cell i on an axis of n cells: (i - 1, c-, i + 1, c+), with
    factor 0 where the neighbour is a ghost (beyond a wall, whose face weight is 0 anyway, or an
    open side or top, where the ghost p is 0) and the far cell across a periodic side."""
    wrap = periodic and n > 1
    im, cm, ip, cp = i - 1, 1.0, i + 1, 1.0
    if i == 0:
        im, cm = (n - 1, 1.0) if wrap else (0, 0.0)
    if i == n - 1:
        ip, cp = (0, 1.0) if wrap else (n - 1, 0.0)
    return im, cm, ip, cp


@jit(inline="always")
def neighbours(x, k, j, i, fu, fv, fw, bx, by):
    """The sum over the faces f of cell (k, j, i) of w_f x_nb(f), in the order x-, x+, y-, y+, z-, z+
    (0 for a ghost beyond an open side or top).  Branch-free: the boundary cases are in
    :func:`axis_step`'s indices and factors."""
    nz, ny, nx = x.shape
    im, cim, ip, cip = axis_step(i, nx, bx == PERIODIC)
    jm, cjm, jp, cjp = axis_step(j, ny, by == PERIODIC)
    km, ckm, kp, ckp = axis_step(k, nz, False)
    s = cim * fu[k, j, i] * x[k, j, im]
    s += cip * fu[k, j, i + 1] * x[k, j, ip]
    s += cjm * fv[k, j, i] * x[k, jm, i]
    s += cjp * fv[k, j + 1, i] * x[k, jp, i]
    s += ckm * fw[k, j, i] * x[km, j, i]
    s += ckp * fw[k + 1, j, i] * x[kp, j, i]
    return s


def plain_rows(fu, fv, fw, diag) -> np.ndarray:
    """1 for each row (k, j) whose interior cells, i = 1 .. nx - 2, share their face weights (the
    x-faces between them, the y- and z-faces on each side) and their diagonal, else 0 (uint8,
    shape (nz, ny)).  Such a row, open air or solid through, takes its weights once
    (:func:`row_weights`) and skips the weight arrays (:func:`plain_neighbours`): in the teacup
    at 64^3 four rows in five are plain."""
    nz, ny, nx = diag.shape
    if nx < 3:
        return np.zeros((nz, ny), np.uint8)

    def same(a):
        return np.all(a == a[..., :1], axis=-1)

    inner = slice(1, nx - 1)
    rows = same(fu[:, :, 1:nx]) & same(diag[:, :, inner])
    rows &= same(fv[:, :-1, inner]) & same(fv[:, 1:, inner]) & same(fw[:-1, :, inner]) & same(fw[1:, :, inner])
    return rows.astype(np.uint8)


@jit
def row_weights(fu, fv, fw, k, j, i, bx, by):
    """The neighbour rows and the weights, factors included, of the neighbours of an interior cell
    i of row (k, j): (jm, jp, km, kp, w_x, w_y-, w_y+, w_z-, w_z+), which every interior cell of a
    plain row shares (:func:`plain_rows`)."""
    nz, ny = fw.shape[0] - 1, fv.shape[1] - 1
    jm, cjm, jp, cjp = axis_step(j, ny, by == PERIODIC)
    km, ckm, kp, ckp = axis_step(k, nz, False)
    wx = 1.0 * fu[k, j, i]
    return jm, jp, km, kp, wx, cjm * fv[k, j, i], cjp * fv[k, j + 1, i], ckm * fw[k, j, i], ckp * fw[k + 1, j, i]


@jit(inline="always")
def plain_neighbours(x, k, j, i, rw):
    """:func:`neighbours` of an interior cell of a plain row with its row's weights ``rw``
    (:func:`row_weights`): the same sum in the same order, so the same bits."""
    jm, jp, km, kp, wx, wjm, wjp, wkm, wkp = rw
    s = wx * x[k, j, i - 1]
    s += wx * x[k, j, i + 1]
    s += wjm * x[k, jm, i]
    s += wjp * x[k, jp, i]
    s += wkm * x[km, j, i]
    s += wkp * x[kp, j, i]
    return s


@jit(inline="always")
def _row(x, k, j, i, fu, fv, fw, diag, bx, by):
    """(A x) at cell (k, j, i): ``diag`` x_c minus :func:`neighbours` (module docstring)."""
    return diag[k, j, i] * x[k, j, i] - neighbours(x, k, j, i, fu, fv, fw, bx, by)


@jit
def diagonal(fu, fv, fw, dead, bx, by, out):
    """A's diagonal: the sum of the open faces' weights of each cell (a periodic face of a one-cell
    axis, which couples the cell to itself, left out); 1 in a ``dead`` cell, and in one with no
    open face (its row is p = 0)."""
    nz, ny, nx = out.shape
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                if dead[k, j, i]:
                    out[k, j, i] = 1.0
                    continue
                d = 0.0
                if not (bx == PERIODIC and nx == 1):
                    d += fu[k, j, i] + fu[k, j, i + 1]
                if not (by == PERIODIC and ny == 1):
                    d += fv[k, j, i] + fv[k, j + 1, i]
                d += fw[k, j, i] + fw[k + 1, j, i]
                out[k, j, i] = d if d > 0 else 1.0  # a fluid cell walled in on all sides: p = 0 too


@jit
def row_value(x, k, j, i, fu, fv, fw, diag, bx, by):
    """:func:`_row` as a call, not inlined: for the two end cells of a plain row, where the call
    costs nothing measurable and inlining would double the kernels' compile time."""
    return _row(x, k, j, i, fu, fv, fw, diag, bx, by)


@jit(parallel=True)
def matvec_dot(x, out, fu, fv, fw, diag, plain, bx, by, partial):
    """out = A x; returns x . A x (deterministic).  The interior of a plain row runs without the
    weight arrays, in the same order and to the same bits."""
    nz, ny, nx = x.shape
    for k in prange(nz):
        acc = 0.0
        for j in range(ny):
            if plain[k, j]:
                a = row_value(x, k, j, 0, fu, fv, fw, diag, bx, by)
                out[k, j, 0] = a
                acc += x[k, j, 0] * a
                rw = row_weights(fu, fv, fw, k, j, 1, bx, by)
                dr = diag[k, j, 1]
                for i in range(1, nx - 1):
                    a = dr * x[k, j, i] - plain_neighbours(x, k, j, i, rw)
                    out[k, j, i] = a
                    acc += x[k, j, i] * a
                a = row_value(x, k, j, nx - 1, fu, fv, fw, diag, bx, by)
                out[k, j, nx - 1] = a
                acc += x[k, j, nx - 1] * a
                continue
            for i in range(nx):
                a = _row(x, k, j, i, fu, fv, fw, diag, bx, by)
                out[k, j, i] = a
                acc += x[k, j, i] * a
        partial[k] = acc
    return sum_partials(partial, nz)


@jit(inline="always")
def _residual_slab(b, x, r, k, fu, fv, fw, diag, plain, bx, by):
    acc = 0.0
    nx = x.shape[2]
    for j in range(x.shape[1]):
        if plain[k, j]:
            a = b[k, j, 0] - row_value(x, k, j, 0, fu, fv, fw, diag, bx, by)
            r[k, j, 0] = a
            acc += a * a
            rw = row_weights(fu, fv, fw, k, j, 1, bx, by)
            dr = diag[k, j, 1]
            for i in range(1, nx - 1):
                a = b[k, j, i] - (dr * x[k, j, i] - plain_neighbours(x, k, j, i, rw))
                r[k, j, i] = a
                acc += a * a
            a = b[k, j, nx - 1] - row_value(x, k, j, nx - 1, fu, fv, fw, diag, bx, by)
            r[k, j, nx - 1] = a
            acc += a * a
            continue
        for i in range(nx):
            a = b[k, j, i] - _row(x, k, j, i, fu, fv, fw, diag, bx, by)
            r[k, j, i] = a
            acc += a * a
    return acc


@jit(parallel=True)
def _residual_par(b, x, r, fu, fv, fw, diag, plain, bx, by, partial):
    for k in prange(x.shape[0]):
        partial[k] = _residual_slab(b, x, r, k, fu, fv, fw, diag, plain, bx, by)


@jit
def _residual_ser(b, x, r, fu, fv, fw, diag, plain, bx, by, partial):
    for k in range(x.shape[0]):
        partial[k] = _residual_slab(b, x, r, k, fu, fv, fw, diag, plain, bx, by)


@jit
def residual(b, x, r, fu, fv, fw, diag, plain, bx, by, partial):
    """r = b - A x; returns ||r||^2 (deterministic; serial on small grids, see
    :data:`steamlab.kernels.mac.SERIAL_CELLS`)."""
    if x.size <= SERIAL_CELLS:
        _residual_ser(b, x, r, fu, fv, fw, diag, plain, bx, by, partial)
    else:
        _residual_par(b, x, r, fu, fv, fw, diag, plain, bx, by, partial)
    return sum_partials(partial, x.shape[0])


@jit
def closed_regions(solid, fu, fv, fw, bx, by, label, queue):
    """Label the fluid regions (cells connected through open faces) that no open side or top
    reaches, 0, 1, ...; -1 elsewhere (solid cells, regions a p = 0 ghost holds).  In such a
    region A is singular (p up to a constant) and b sums to zero only up to round-off, so the
    solver makes that sum exactly zero.  Returns the number of regions; ``queue`` has ncells slots."""
    nz, ny, nx = solid.shape
    label[:, :, :] = -2  # -2 fluid, not yet visited; -3 queued
    n = 0
    for k0 in range(nz):
        for j0 in range(ny):
            for i0 in range(nx):
                if solid[k0, j0, i0] or label[k0, j0, i0] != -2:
                    continue
                label[k0, j0, i0] = -3
                queue[0] = (k0 * ny + j0) * nx + i0
                head = 0
                size = 1
                held = False
                while head < size:
                    c = queue[head]
                    head += 1
                    i = c % nx
                    j = (c // nx) % ny
                    k = c // (nx * ny)
                    for d in range(6):
                        kk, jj, ii = k, j, i
                        if d == 0:
                            if not fu[k, j, i]:
                                continue
                            ii = i - 1 if i > 0 else (nx - 1 if bx == PERIODIC else -1)
                        elif d == 1:
                            if not fu[k, j, i + 1]:
                                continue
                            ii = i + 1 if i < nx - 1 else (0 if bx == PERIODIC else -1)
                        elif d == 2:
                            if not fv[k, j, i]:
                                continue
                            jj = j - 1 if j > 0 else (ny - 1 if by == PERIODIC else -1)
                        elif d == 3:
                            if not fv[k, j + 1, i]:
                                continue
                            jj = j + 1 if j < ny - 1 else (0 if by == PERIODIC else -1)
                        elif d == 4:
                            if not fw[k, j, i]:
                                continue
                            kk = k - 1
                        else:
                            if not fw[k + 1, j, i]:
                                continue
                            kk = k + 1 if k < nz - 1 else -1
                        if ii < 0 or jj < 0 or kk < 0:
                            held = True  # an open face on an open side or the top: the ghost p = 0
                        elif label[kk, jj, ii] == -2:
                            label[kk, jj, ii] = -3
                            queue[size] = (kk * ny + jj) * nx + ii
                            size += 1
                r = -1 if held else n
                for q in range(size):
                    c = queue[q]
                    label[c // (nx * ny), (c // nx) % ny, c % nx] = r
                if not held:
                    n += 1
    return n


@jit
def region_mean(a, label, total, count):
    """Subtract from the cells of each closed region (``label`` >= 0) their mean; the rest stay."""
    total[:] = 0.0
    count[:] = 0
    for k in range(a.shape[0]):
        for j in range(a.shape[1]):
            for i in range(a.shape[2]):
                r = label[k, j, i]
                if r >= 0:
                    total[r] += a[k, j, i]
                    count[r] += 1
    for k in range(a.shape[0]):
        for j in range(a.shape[1]):
            for i in range(a.shape[2]):
                r = label[k, j, i]
                if r >= 0:
                    a[k, j, i] -= total[r] / count[r]


@jit(inline="always")
def masked_apply(op, x, out, partial):
    """``out = A x`` for :func:`steamlab.kernels.krylov.pcg`, ``op = (fu, fv, fw, diag, plain, bx, by)``."""
    fu, fv, fw, diag, plain, bx, by = op
    return matvec_dot(x, out, fu, fv, fw, diag, plain, bx, by, partial)


@jit(inline="always")
def masked_residual(op, b, x, r, partial):
    """``r = b - A x`` for :func:`steamlab.kernels.krylov.pcg`, ``op = (fu, fv, fw, diag, plain, bx, by)``."""
    fu, fv, fw, diag, plain, bx, by = op
    return residual(b, x, r, fu, fv, fw, diag, plain, bx, by, partial)


class MaskedWorkspace(Workspace):
    """The matrix of the open faces (``sol`` the solids, ``diag`` A's diagonal, ``plain`` its plain
    rows), the CG vectors
    and the closed regions, besides :class:`steamlab.pressure.Workspace`'s arrays; a solver's
    workspace adds its preconditioner."""

    def __init__(self, grid: MacGrid, solids: Solids | None):
        super().__init__(grid)
        sol = (
            solids
            if solids is not None and solids.grid == grid
            else Solids.from_mask(grid, np.zeros(grid.shape, np.uint8))
        )
        self.sol = sol
        bx, by = grid.codes[0], grid.codes[1]
        self.bx, self.by = bx, by
        self.diag = np.zeros(grid.shape)
        diagonal(sol.fu, sol.fv, sol.fw, sol.cell, bx, by, self.diag)
        self.plain = plain_rows(sol.fu, sol.fv, sol.fw, self.diag)
        self.r, self.z, self.s, self.q = (np.zeros(grid.shape) for _ in range(4))
        self.region = np.zeros(grid.shape, np.int64)
        self.n_regions = closed_regions(
            sol.cell, sol.fu, sol.fv, sol.fw, bx, by, self.region, np.zeros(grid.ncells, np.int64)
        )
        self.region_total, self.region_count = np.zeros(self.n_regions), np.zeros(self.n_regions, np.int64)


class MaskedProjection(Projection):
    """``project()`` on the matrix of the open faces: the faces that are not open carry nothing,
    b and p have zero mean over each closed region (module docstring).  A subclass supplies its
    workspace (a :class:`MaskedWorkspace`) and its solve."""

    CAPABILITIES = EVERY_BOX_AND_SOLIDS
    WORK_CELLS = 9  # b, x, diag, r, z, s, q and the region labels with their scratch (int64)

    @classmethod
    def memory_bytes(cls, params, grid: MacGrid, itemsize: int, solids: bool = False, **context) -> int:
        """The workspace, its plain-row flags, and the open-face masks (uint8) it makes for itself in a
        box without solids."""
        own = grid.shape[0] * grid.shape[1] + (0 if solids else grid.ncells + grid.nfaces)
        return super().memory_bytes(params, grid, itemsize) + own

    def __init__(self, params, grid: MacGrid | None = None, solids: Solids | None = None, **context):
        self.solids = solids
        super().__init__(params, grid=grid, **context)

    def rest(self, grid: MacGrid, u, v, w) -> None:
        """A step of dt = 0 still zeroes every face that is not open."""
        self.boundaries(self.workspace(grid), u, v, w)

    def boundaries(self, ws: MaskedWorkspace, u, v, w) -> None:
        enforce_boundaries(u, v, w, *ws.codes)
        mask_faces(u, v, w, ws.sol.fu, ws.sol.fv, ws.sol.fw)

    def right_hand_side(self, ws: MaskedWorkspace, u, v, w, scale: float) -> float:
        """b with zero sum over each closed region; ||b||^2 by :func:`steamlab.kernels.mac.dot`."""
        scaled_divergence(u, v, w, scale, ws.b, ws.partial)
        if ws.n_regions:
            region_mean(ws.b, ws.region, ws.region_total, ws.region_count)
        return dot(ws.b, ws.b, ws.partial)

    def fix_constant(self, ws: MaskedWorkspace, x) -> None:
        """Each closed region's pressure gets mean zero."""
        if ws.n_regions:
            region_mean(x, ws.region, ws.region_total, ws.region_count)

    def finish(self, ws: MaskedWorkspace, u, v, w) -> None:
        """The faces that are not open carry nothing after the update either."""
        mask_faces(u, v, w, ws.sol.fu, ws.sol.fv, ws.sol.fw)
