"""Numba kernels on MAC (staggered) arrays: divergence, wall faces, pressure gradient.

Layout as in :mod:`steamlab.core.grid`: cell arrays (nz, ny, nx), ``u`` (nz, ny, nx + 1),
``v`` (nz, ny + 1, nx), ``w`` (nz + 1, ny, nx).  The bottom is a wall.  Kernels named
``*_bc`` take the boundary codes ``bx, by, bt`` of :attr:`steamlab.core.grid.MacGrid.codes`
(sides in x, in y, top: WALL 0, PERIODIC 1, OPEN 2); the older ones without codes
assume side walls and an open top.

The pressure operator used by every solver is A = -h^2 lap_h, symmetric positive
(semi-)definite: each cell couples with -1 to each neighbouring cell (across a periodic
side, to the cell on the far side); its diagonal counts those neighbours, plus 1 for
each open side or open top whose ghost cell holds p = 0; a wall adds nothing.

Reductions (sums, maxima) are deterministic for any numba thread count: every
k-slab is reduced serially into ``partial[k]`` inside a ``prange`` over k, then the
partials are added serially in k order (each row in a fixed order, see
:func:`row_dot`).  ``partial`` is a preallocated float64 array of length >= nz.

This is the one place of the operator A: its row (:func:`laplacian_row_bc`), its diagonal
(:func:`diagonal_cell_bc`), A x with x . A x (:func:`laplacian_apply_bc`) and the residual
b - A x (:func:`residual_bc`); the pressure solvers and :mod:`steamlab.kernels.krylov` use these.
Kernels with a ``_ser`` / ``_par`` pair run the same per-slab code serially on arrays of at
most :data:`SERIAL_CELLS` cells and parallel over k above, with the same order of reduction.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from steamlab.kernels.jit import jit

# Arrays of at most this many cells are swept by serial loops: a parallel region costs more
# than the work there (and far more when the cores are shared: a region then waits for a
# descheduled thread).  Serial and parallel drivers run the same per-slab code, in the
# same order of reduction, so the results do not depend on the choice or the thread count.
SERIAL_CELLS = 4096


@jit
def sum_partials(partial, n):
    """Serial sum of ``partial[0:n]`` in index order."""
    acc = 0.0
    for k in range(n):
        acc += partial[k]
    return acc


@jit(parallel=True)
def divergence(u, v, w, inv_h, out):
    """Cell-centred velocity divergence (1/time) into ``out``; ``inv_h`` = 1/h (1/length)."""
    nz, ny, nx = out.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                out[k, j, i] = (
                    u[k, j, i + 1] - u[k, j, i] + v[k, j + 1, i] - v[k, j, i] + w[k + 1, j, i] - w[k, j, i]
                ) * inv_h


@jit(parallel=True)
def scaled_divergence(u, v, w, scale, out, partial):
    """``out = scale * (net outflow of the cell faces)``; returns sum(out**2) (deterministic).

    With ``scale = 1/h`` this is the divergence; the pressure solver uses it to form its
    right-hand side directly.
    """
    nz, ny, nx = out.shape
    for k in prange(nz):
        acc = 0.0
        for j in range(ny):
            for i in range(nx):
                d = u[k, j, i + 1] - u[k, j, i] + v[k, j + 1, i] - v[k, j, i] + w[k + 1, j, i] - w[k, j, i]
                d *= scale
                out[k, j, i] = d
                acc += d * d
        partial[k] = acc
    return sum_partials(partial, nz)


@jit
def divergence_max(u, v, w, inv_h):
    """max over cells of |div u| (1/time); NaN if any cell's divergence is NaN.

    Serial: a parallel max reduction would allocate per-thread buffers on every call.
    """
    nz = w.shape[0] - 1
    ny = v.shape[1] - 1
    nx = u.shape[2] - 1
    m = 0.0
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                d = u[k, j, i + 1] - u[k, j, i] + v[k, j + 1, i] - v[k, j, i] + w[k + 1, j, i] - w[k, j, i]
                d = abs(d)
                if d > m:
                    m = d
                elif d != d:
                    return np.nan
    return m * inv_h


@jit
def enforce_walls(u, v, w):
    """Zero the wall-normal faces of the default box (side walls, open top): see :func:`enforce_boundaries`."""
    enforce_boundaries(u, v, w, 0, 0, 2)


@jit
def subtract_gradient(u, v, w, p, scale):
    """``u -= scale * grad_h p`` in the default box (side walls, open top): see :func:`subtract_gradient_bc`."""
    subtract_gradient_bc(u, v, w, p, scale, 0, 0, 2)


@jit(inline="always")
def row_dot(a, b, k, j):
    """sum over i of a[k, j, i] * b[k, j, i] in a fixed order (four interleaved partial sums)."""
    nx = a.shape[2]
    s0 = 0.0
    s1 = 0.0
    s2 = 0.0
    s3 = 0.0
    i = 0
    while i + 4 <= nx:
        s0 += a[k, j, i] * b[k, j, i]
        s1 += a[k, j, i + 1] * b[k, j, i + 1]
        s2 += a[k, j, i + 2] * b[k, j, i + 2]
        s3 += a[k, j, i + 3] * b[k, j, i + 3]
        i += 4
    while i < nx:
        s0 += a[k, j, i] * b[k, j, i]
        i += 1
    return (s0 + s1) + (s2 + s3)


@jit(parallel=True)
def dot(a, b, partial):
    """sum(a * b) over two (nz, ny, nx) arrays, bit-identical for any thread count."""
    nz, ny, nx = a.shape
    for k in prange(nz):
        acc = 0.0
        for j in range(ny):
            acc += row_dot(a, b, k, j)
        partial[k] = acc
    return sum_partials(partial, nz)


@jit
def norm2(a, partial):
    """Euclidean norm sqrt(sum(a**2)) of an (nz, ny, nx) array, deterministic."""
    return np.sqrt(dot(a, a, partial))


@jit(parallel=True)
def cg_update(x, r, s, q, alpha, partial):
    """CG update ``x += alpha s``, ``r -= alpha q``; returns ||r||^2, deterministic."""
    nz, ny, nx = x.shape
    for k in prange(nz):
        acc = 0.0
        for j in range(ny):
            for i in range(nx):
                x[k, j, i] += alpha * s[k, j, i]
                r[k, j, i] -= alpha * q[k, j, i]
            acc += row_dot(r, r, k, j)
        partial[k] = acc
    return sum_partials(partial, nz)


@jit(parallel=True)
def _fill_par(a, value):
    for k in prange(a.shape[0]):
        a[k] = value


@jit
def fill(a, value):
    """``a[...] = value`` (serial on small arrays, see SERIAL_CELLS)."""
    if a.size <= SERIAL_CELLS:
        a[...] = value
    else:
        _fill_par(a, value)


@jit(inline="always")
def _copy_slab(src, dst, k):
    for j in range(src.shape[1]):
        for i in range(src.shape[2]):
            dst[k, j, i] = src[k, j, i]


@jit(parallel=True)
def _copy_par(src, dst):
    for k in prange(src.shape[0]):
        _copy_slab(src, dst, k)


@jit
def _copy_ser(src, dst):
    for k in range(src.shape[0]):
        _copy_slab(src, dst, k)


@jit
def copy_into(src, dst):
    """``dst[...] = src`` for two arrays of one 3-D shape (serial on small arrays, see SERIAL_CELLS).
    Element by element: numba's array assignment brings its broadcasting and its error messages,
    which took 10 s to compile."""
    if src.size <= SERIAL_CELLS:
        _copy_ser(src, dst)
    else:
        _copy_par(src, dst)


@jit(inline="always")
def _extrapolate_slab(p, p_prev, k):
    for j in range(p.shape[1]):
        for i in range(p.shape[2]):
            a = p[k, j, i]
            p[k, j, i] = 2.0 * a - p_prev[k, j, i]
            p_prev[k, j, i] = a


@jit(parallel=True)
def _extrapolate_par(p, p_prev):
    for k in prange(p.shape[0]):
        _extrapolate_slab(p, p_prev, k)


@jit
def _extrapolate_ser(p, p_prev):
    for k in range(p.shape[0]):
        _extrapolate_slab(p, p_prev, k)


@jit
def extrapolate_in_time(p, p_prev):
    """``p, p_prev = 2 p - p_prev, p``: the pressure of the next step extrapolated linearly from the
    last two, the warm start of an iterative solve (``p_prev = p`` gives ``p`` back exactly)."""
    if p.size <= SERIAL_CELLS:
        _extrapolate_ser(p, p_prev)
    else:
        _extrapolate_par(p, p_prev)


@jit(parallel=True)
def cg_direction(s, z, beta):
    """CG search direction ``s = z + beta s``."""
    nz, ny, nx = s.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                s[k, j, i] = z[k, j, i] + beta * s[k, j, i]


@jit(parallel=True)
def enforce_boundaries(u, v, w, bx, by, bt):
    """Make the boundary faces obey the boundary kinds.

    Walls (and the bottom) get zero normal velocity; a periodic side's last face becomes
    a copy of its first; open sides and an open top are left as they are.
    """
    nzu, nyu, nxu = u.shape
    nx = nxu - 1
    ny = v.shape[1] - 1
    nz = w.shape[0] - 1
    for k in prange(nzu):
        for j in range(nyu):
            if bx == 0:
                u[k, j, 0] = 0.0
                u[k, j, nx] = 0.0
            elif bx == 1:
                u[k, j, nx] = u[k, j, 0]
        for i in range(v.shape[2]):
            if by == 0:
                v[k, 0, i] = 0.0
                v[k, ny, i] = 0.0
            elif by == 1:
                v[k, ny, i] = v[k, 0, i]
    for j in range(w.shape[1]):
        for i in range(w.shape[2]):
            w[0, j, i] = 0.0
            if bt == 0:
                w[nz, j, i] = 0.0


@jit(parallel=True)
def subtract_gradient_bc(u, v, w, p, scale, bx, by, bt):
    """``u -= scale * grad_h p`` on every face the pressure acts on; ``scale = dt / (rho h)``.

    Interior faces take the difference of their two cells; a periodic side's first face
    the difference across the side (its last face is set equal to it); an open side or
    top the difference to the ghost pressure 0.  Wall faces are untouched.
    """
    nz, ny, nx = p.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(1, nx):
                u[k, j, i] -= scale * (p[k, j, i] - p[k, j, i - 1])
            if bx == 1:
                u[k, j, 0] -= scale * (p[k, j, 0] - p[k, j, nx - 1])
                u[k, j, nx] = u[k, j, 0]
            elif bx == 2:
                u[k, j, 0] -= scale * p[k, j, 0]
                u[k, j, nx] += scale * p[k, j, nx - 1]
        for j in range(1, ny):
            for i in range(nx):
                v[k, j, i] -= scale * (p[k, j, i] - p[k, j - 1, i])
        if by == 1:
            for i in range(nx):
                v[k, 0, i] -= scale * (p[k, 0, i] - p[k, ny - 1, i])
                v[k, ny, i] = v[k, 0, i]
        elif by == 2:
            for i in range(nx):
                v[k, 0, i] -= scale * p[k, 0, i]
                v[k, ny, i] += scale * p[k, ny - 1, i]
        if k > 0:
            for j in range(ny):
                for i in range(nx):
                    w[k, j, i] -= scale * (p[k, j, i] - p[k - 1, j, i])
        elif bt == 2:
            # slab 0 has no interior w face; it takes the open top face, which no other slab writes
            for j in range(ny):
                for i in range(nx):
                    w[nz, j, i] += scale * p[nz - 1, j, i]


@jit(inline="always")
def laplacian_row_bc(x, out, k, j, bx, by, bt):
    """``out[k, j, :] = (A x)[k, j, :]`` for the operator A of this module's docstring.

    One pass over the row: the x part first, then the neighbours in -y, +y, -z, +z, each taken
    with weight 1, or 0 where it is absent (a wall or an open side: the cell itself stands in,
    and t - 0 x = t), so every row, interior or not, adds in the same order."""
    nz, ny, nx = x.shape
    dyz = 0.0
    jm = j - 1
    jp = j + 1
    if j == 0:
        if by == 1:
            jm = ny - 1
        else:
            jm = -1
            dyz += 1.0 if by == 2 else 0.0
    if j == ny - 1:
        if by == 1:
            jp = 0
        else:
            jp = -1
            dyz += 1.0 if by == 2 else 0.0
    if k == nz - 1 and bt == 2:
        dyz += 1.0
    dyz += (jm >= 0) + (jp >= 0) + (k > 0) + (k < nz - 1)
    cjm = 1.0 if jm >= 0 else 0.0
    cjp = 1.0 if jp >= 0 else 0.0
    ckm = 1.0 if k > 0 else 0.0
    ckp = 1.0 if k < nz - 1 else 0.0
    if jm < 0:
        jm = j
    if jp < 0:
        jp = j
    km = max(k - 1, 0)
    kp = min(k + 1, nz - 1)
    end = 1.0 if bx != 0 else 0.0  # the far-side cell (periodic) or the ghost (open) beyond an end
    if nx == 1:
        t = (dyz + 2.0 * end) * x[k, j, 0] - (2.0 * x[k, j, 0] if bx == 1 else 0.0)
        out[k, j, 0] = t - cjm * x[k, jm, 0] - cjp * x[k, jp, 0] - ckm * x[km, j, 0] - ckp * x[kp, j, 0]
        return
    wl = x[k, j, nx - 1] if bx == 1 else 0.0
    wr = x[k, j, 0] if bx == 1 else 0.0
    t = (dyz + 1.0 + end) * x[k, j, 0] - x[k, j, 1] - wl
    out[k, j, 0] = t - cjm * x[k, jm, 0] - cjp * x[k, jp, 0] - ckm * x[km, j, 0] - ckp * x[kp, j, 0]
    d = dyz + 2.0
    for i in range(1, nx - 1):
        t = d * x[k, j, i] - x[k, j, i - 1] - x[k, j, i + 1]
        out[k, j, i] = t - cjm * x[k, jm, i] - cjp * x[k, jp, i] - ckm * x[km, j, i] - ckp * x[kp, j, i]
    i = nx - 1
    t = (dyz + 1.0 + end) * x[k, j, i] - x[k, j, i - 1] - wr
    out[k, j, i] = t - cjm * x[k, jm, i] - cjp * x[k, jp, i] - ckm * x[km, j, i] - ckp * x[kp, j, i]


@jit(parallel=True)
def laplacian_apply_bc(x, out, bx, by, bt, partial):
    """``out = A x`` (A = -h^2 lap_h with the boundary kinds); returns x . (A x), deterministic."""
    nz, ny, nx = x.shape
    for k in prange(nz):
        acc = 0.0
        for j in range(ny):
            laplacian_row_bc(x, out, k, j, bx, by, bt)
            acc += row_dot(x, out, k, j)
        partial[k] = acc
    return sum_partials(partial, nz)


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


def residual(b, x, r, bx, by, bt, partial) -> float:
    """:func:`residual_bc` for a caller in Python: the same sum, but only the driver this size
    takes is compiled (about 2 s less on a first run)."""
    (_residual_ser if x.size <= SERIAL_CELLS else _residual_par)(b, x, r, bx, by, bt, partial)
    return sum_partials(partial, x.shape[0])


@jit
def diagonal_cell_bc(i, j, k, nx, ny, nz, bx, by, bt):
    """A's diagonal at cell (k, j, i): neighbouring cells plus open ghosts (a periodic self-link of
    a one-cell axis counts, as it does in :func:`laplacian_row_bc`)."""
    d = 0.0
    d += 1.0 if (i > 0 or bx != 0) else 0.0
    d += 1.0 if (i < nx - 1 or bx != 0) else 0.0
    d += 1.0 if (j > 0 or by != 0) else 0.0
    d += 1.0 if (j < ny - 1 or by != 0) else 0.0
    d += 1.0 if k > 0 else 0.0
    d += 1.0 if (k < nz - 1 or bt == 2) else 0.0
    return d


@jit(parallel=True)
def laplacian_diagonal_bc(d, bx, by, bt):
    """``d`` = the diagonal of A (:func:`diagonal_cell_bc`) at every cell."""
    nz, ny, nx = d.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                d[k, j, i] = diagonal_cell_bc(i, j, k, nx, ny, nz, bx, by, bt)


@jit(parallel=True)
def subtract_mean(a, partial):
    """``a -= mean(a)`` (deterministic); fixes the free constant of a closed box's pressure."""
    nz, ny, nx = a.shape
    for k in prange(nz):
        acc = 0.0
        for j in range(ny):
            for i in range(nx):
                acc += a[k, j, i]
        partial[k] = acc
    m = sum_partials(partial, nz) / (nz * ny * nx)
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                a[k, j, i] -= m
    return m
