"""Point sampling of staggered fields (trilinear), shared by advection, particles and drag.

A field sampled at index location (i + ox, j + oy, k + oz) (in cells) is read at a
physical point (x, y, z) through fractional indices fi = x / h - ox etc., clamped to
the array so that points outside the samples take the nearest boundary value.
Offsets: cell centres (0.5, 0.5, 0.5); u faces (0, 0.5, 0.5); v (0.5, 0, 0.5);
w (0.5, 0.5, 0).

``per`` is a bit mask of the periodic horizontal axes (1: x, 2: y; :func:`periodic_mask`).
Along a periodic axis the point is wrapped into the domain and the samples wrap too:
a cell-centred array repeats every n samples, a face array along its own axis every
n - 1 (its last face is a copy of its first).
"""

from __future__ import annotations

import math

import numpy as np

from steamlab.kernels.jit import jit


@jit
def _clamped(f, n):
    """(i0, i1, t) of fractional index f among n samples, clamped to [0, n - 1]: f = i0 + t,
    0 <= t <= 1, i0 <= n - 2 and i1 = i0 + 1 (one sample: i0 = i1 = 0, t = 0)."""
    if f < 0.0:
        f = 0.0
    hi = n - 1.0
    if f > hi:
        f = hi
    i0 = min(int(f), max(n - 2, 0))  # f >= 0: truncation is the floor; one sample: i0 = i1 = 0, t = 0
    return i0, min(i0 + 1, n - 1), f - i0


@jit
def clamp_index(f, n):
    """Clamp fractional index ``f`` to [0, n - 1]; return (i0, t) with f = i0 + t, 0 <= t <= 1, i0 <= n - 2."""
    i0, _i1, t = _clamped(f, n)
    return i0, t


def periodic_mask(codes) -> int:
    """The ``per`` bit mask of a grid's boundary codes (side x, side y, top)."""
    return (1 if codes[0] == 1 else 0) | (2 if codes[1] == 1 else 0)


@jit
def axis_index(f, n, periodic, off):
    """(i0, i1, t) with f = i0 + t, 0 <= t <= 1, for ``n`` samples at offset ``off``.

    Not periodic: clamped as :func:`clamp_index`.  Periodic: i0, i1 wrapped with the period
    of the samples (n - 1 for a face array along its own axis, ``off`` = 0, else n).
    """
    if periodic:
        m = n - 1 if off == 0.0 else n
        fl = math.floor(f)
        i0 = int(fl) % m
        return i0, (i0 + 1) % m, f - fl
    return _clamped(f, n)


@jit(inline="always")
def sample_linear(q, ox, oy, oz, x, y, z, inv_h, per=0):
    """Trilinear value of ``q`` (samples at offsets ox, oy, oz) at the physical point (x, y, z)."""
    nz, ny, nx = q.shape
    i0, i1, tx = axis_index(x * inv_h - ox, nx, per & 1, ox)
    j0, j1, ty = axis_index(y * inv_h - oy, ny, per & 2, oy)
    k0, tz = clamp_index(z * inv_h - oz, nz)
    k1 = k0 + 1 if nz > 1 else k0
    c00 = q[k0, j0, i0] * (1.0 - tx) + q[k0, j0, i1] * tx
    c10 = q[k0, j1, i0] * (1.0 - tx) + q[k0, j1, i1] * tx
    c01 = q[k1, j0, i0] * (1.0 - tx) + q[k1, j0, i1] * tx
    c11 = q[k1, j1, i0] * (1.0 - tx) + q[k1, j1, i1] * tx
    c0 = c00 * (1.0 - ty) + c10 * ty
    c1 = c01 * (1.0 - ty) + c11 * ty
    return c0 * (1.0 - tz) + c1 * tz


@jit
def sample_velocity(u, v, w, x, y, z, inv_h, per=0):
    """Air velocity (ux, uy, uz) at the physical point (x, y, z) from the MAC face velocities."""
    ux = sample_linear(u, 0.0, 0.5, 0.5, x, y, z, inv_h, per)
    uy = sample_linear(v, 0.5, 0.0, 0.5, x, y, z, inv_h, per)
    uz = sample_linear(w, 0.5, 0.5, 0.0, x, y, z, inv_h, per)
    return ux, uy, uz


# ---- walls only (no periodic axis): the same arithmetic as sample_linear (bit for bit), without
# its wrap-around logic, about 4x faster.  The field is read in its flat form (:func:`flat`) with
# unsigned offsets: numba then skips the negative-index wrap of every load and the strides are the
# shape's, about 1.35x faster again than indexing the 3-d array.  These samplers are plain
# functions that LLVM inlines: numba-IR inlining ran no faster here and compiled the back-trace
# twice as long (interleaved A/B, docs/performance.md#faster).


@jit
def flat(q):
    """(the C-ordered samples of ``q`` as one row, nz, ny, nx): the form the clamped samplers read."""
    nz, ny, nx = q.shape
    return q.reshape(nz * ny * nx), nz, ny, nx


@jit
def trilinear_clamped(f, fx, fy, fz):
    """Trilinear value of the field ``f`` = :func:`flat` (q) at fractional indices (fx, fy, fz),
    clamped to the samples."""
    q, nz, ny, nx = f
    i0, tx = clamp_index(fx, nx)
    j0, ty = clamp_index(fy, ny)
    k0, tz = clamp_index(fz, nz)
    row = np.uint64(nx)
    plane = np.uint64(nx * ny)
    di = np.uint64(1 if nx > 1 else 0)  # one sample along an axis: i1 = i0
    dj = row if ny > 1 else np.uint64(0)
    dk = plane if nz > 1 else np.uint64(0)
    a = np.uint64(k0) * plane + np.uint64(j0) * row + np.uint64(i0)
    b = a + dj
    c = a + dk
    d = b + dk
    c00 = q[a] * (1.0 - tx) + q[a + di] * tx
    c10 = q[b] * (1.0 - tx) + q[b + di] * tx
    c01 = q[c] * (1.0 - tx) + q[c + di] * tx
    c11 = q[d] * (1.0 - tx) + q[d + di] * tx
    c0 = c00 * (1.0 - ty) + c10 * ty
    c1 = c01 * (1.0 - ty) + c11 * ty
    return c0 * (1.0 - tz) + c1 * tz


@jit(inline="always")
def velocity_clamped(fu, fv, fw, x, y, z, inv_h):
    """:func:`sample_velocity` for a box without periodic sides, bit for bit; ``fu``, ``fv``, ``fw``
    the face velocities in their :func:`flat` form."""
    fx = x * inv_h
    fy = y * inv_h
    fz = z * inv_h
    return (
        trilinear_clamped(fu, fx - 0.0, fy - 0.5, fz - 0.5),
        trilinear_clamped(fv, fx - 0.5, fy - 0.0, fz - 0.5),
        trilinear_clamped(fw, fx - 0.5, fy - 0.5, fz - 0.0),
    )


@jit(inline="always")
def _mean2(q, a, b):
    """(q[a] + q[b]) / 2 as trilinear_clamped weighs a half-way point: q[a] 0.5 + q[b] 0.5."""
    return q[a] * 0.5 + q[b] * 0.5


@jit(inline="always")
def _half(f, n):
    """The two samples (clamped to [0, n - 1]) either side of the half-way index f + 1/2."""
    lo = f if f > 0 else 0
    hi = f + 1 if f + 1 < n else n - 1
    return np.uint64(min(lo, n - 1)), np.uint64(max(hi, 0))


@jit
def lattice_velocity(fu, fv, fw, lattice, k, j, i):
    """The air velocity at sample (i, j, k) of a MAC lattice (0, 1, 2: the u, v, w faces; 3: the
    cell centres), the face velocities in their :func:`flat` form: the component on its own faces
    read, the others the means of the 2 or 4 faces around, in :func:`trilinear_clamped`'s order
    of operations, so that for finite velocities it is bit for bit :func:`velocity_clamped` at the
    sample, with 7 of its 24 reads and no index clamping of a general point (walls only)."""
    u, uz, uy, ux = fu
    v, vz, vy, vx = fv
    w, wz, wy, wx = fw
    k = np.int64(k)
    j = np.int64(j)
    i = np.int64(i)
    if lattice == 0:  # u face (i, j + 1/2, k + 1/2)
        a = u[(k * uy + j) * ux + i]
        i0, i1 = _half(i - 1, vx)
        rv = np.uint64(k * vy * vx)
        b = (
            _mean2(v, rv + np.uint64(j * vx) + i0, rv + np.uint64(j * vx) + i1) * 0.5
            + _mean2(v, rv + np.uint64((j + 1) * vx) + i0, rv + np.uint64((j + 1) * vx) + i1) * 0.5
        )
        i0, i1 = _half(i - 1, wx)
        rw = np.uint64(j * wx)
        c = (
            _mean2(w, np.uint64(k * wy * wx) + rw + i0, np.uint64(k * wy * wx) + rw + i1) * 0.5
            + _mean2(w, np.uint64((k + 1) * wy * wx) + rw + i0, np.uint64((k + 1) * wy * wx) + rw + i1) * 0.5
        )
        return a, b, c
    if lattice == 1:  # v face (i + 1/2, j, k + 1/2)
        j0, j1 = _half(j - 1, uy)
        r0 = np.uint64(k * uy * ux + i) + j0 * np.uint64(ux)
        r1 = np.uint64(k * uy * ux + i) + j1 * np.uint64(ux)
        a = _mean2(u, r0, r0 + np.uint64(1)) * 0.5 + _mean2(u, r1, r1 + np.uint64(1)) * 0.5
        b = v[(k * vy + j) * vx + i]
        j0, j1 = _half(j - 1, wy)
        p0 = np.uint64(k * wy * wx) + np.uint64(i)
        p1 = np.uint64((k + 1) * wy * wx) + np.uint64(i)
        c = (
            _mean2(w, p0 + j0 * np.uint64(wx), p0 + j1 * np.uint64(wx)) * 0.5
            + _mean2(w, p1 + j0 * np.uint64(wx), p1 + j1 * np.uint64(wx)) * 0.5
        )
        return a, b, c
    if lattice == 2:  # w face (i + 1/2, j + 1/2, k)
        k0, k1 = _half(k - 1, uz)
        ru = np.uint64(j * ux + i)
        a = (
            _mean2(u, k0 * np.uint64(uy * ux) + ru, k0 * np.uint64(uy * ux) + ru + np.uint64(1)) * 0.5
            + _mean2(u, k1 * np.uint64(uy * ux) + ru, k1 * np.uint64(uy * ux) + ru + np.uint64(1)) * 0.5
        )
        k0, k1 = _half(k - 1, vz)
        rv = np.uint64(j * vx + i)
        b = (
            _mean2(v, k0 * np.uint64(vy * vx) + rv, k0 * np.uint64(vy * vx) + rv + np.uint64(vx)) * 0.5
            + _mean2(v, k1 * np.uint64(vy * vx) + rv, k1 * np.uint64(vy * vx) + rv + np.uint64(vx)) * 0.5
        )
        c = w[(k * wy + j) * wx + i]
        return a, b, c
    ru = np.uint64((k * uy + j) * ux + i)  # cell centre (i + 1/2, j + 1/2, k + 1/2)
    rv = np.uint64((k * vy + j) * vx + i)
    rw = np.uint64((k * wy + j) * wx + i)
    return _mean2(u, ru, ru + np.uint64(1)), _mean2(v, rv, rv + np.uint64(vx)), _mean2(w, rw, rw + np.uint64(wy * wx))
