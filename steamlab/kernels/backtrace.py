"""Semi-Lagrangian back-tracing kernels shared by the advection plugins.

Positions are in cells (physical position / h) so that dt = 0 or zero velocity lands
exactly on the samples.  A sample at index (i, j, k) of a field with offsets
(ox, oy, oz) sits at (i + ox, j + oy, k + oz); departure points are clipped to the
domain box [0, nx] x [0, ny] x [0, nz] except along periodic axes (``per``, as in
:mod:`steamlab.kernels.interp`), where the samplers wrap them.  With ``opn`` = 1 (open
sides) a sample whose departure point lies beyond a side takes the value ``inflow``
(the room's air entering), instead of the clipped boundary value (zero gradient).
"""

from __future__ import annotations

import numba
import numpy as np

from steamlab.kernels.cubic import sample_monotone_cubic
from steamlab.kernels.interp import (
    axis_index,
    clamp_index,
    flat,
    lattice_velocity,
    sample_linear,
    sample_velocity,
    trilinear_clamped,
)
from steamlab.kernels.jit import jit

# Sample offsets (in cells) of the cell centres and of the u, v, w faces.
OFF_C = (0.5, 0.5, 0.5)
OFF_U = (0.0, 0.5, 0.5)
OFF_V = (0.5, 0.0, 0.5)
OFF_W = (0.5, 0.5, 0.0)


@jit
def clip(x, hi):
    if x < 0.0:
        return 0.0
    if x > hi:
        return hi
    return x


@jit
def departure(u, v, w, x, y, z, s, lx, ly, lz, rk2, per=0):
    """Departure point (cells) of the sample at (x, y, z), clipped to the domain box (not along
    periodic axes), and whether it lay beyond a side (x or y outside the box) before clipping."""
    vx, vy, vz = sample_velocity(u, v, w, x, y, z, 1.0, per)
    if rk2:
        vx, vy, vz = sample_velocity(u, v, w, x - 0.5 * s * vx, y - 0.5 * s * vy, z - 0.5 * s * vz, 1.0, per)
    xr = x - s * vx
    yr = y - s * vy
    beyond = xr < 0.0 or xr > lx or yr < 0.0 or yr > ly
    xd = xr if per & 1 else clip(xr, lx)
    yd = yr if per & 2 else clip(yr, ly)
    return xd, yd, clip(z - s * vz, lz), beyond


# ---- the fast path of a box without periodic sides and without inflow: the same arithmetic as
# sample_linear and departure (bit for bit), written so that numba inlines it whole into the
# prange body (about 4x faster than the general samplers, whose wrap-around logic and
# open-side test stay out of the innermost loop).


@jit(inline="always")
def departure_clamped(fu, fv, fw, x, y, z, s, rk2, lattice, k, j, i):
    """The unclipped departure point (cells) of sample (i, j, k) of ``lattice`` (as in
    :func:`~steamlab.kernels.interp.lattice_velocity`) at (x, y, z), as :func:`departure` for a box
    without periodic sides (the velocity samples clamped to the arrays, given in their
    :func:`~steamlab.kernels.interp.flat` form)."""
    vx, vy, vz = lattice_velocity(fu, fv, fw, lattice, k, j, i)
    if rk2:
        xm = x - 0.5 * s * vx
        ym = y - 0.5 * s * vy
        zm = z - 0.5 * s * vz
        vx = trilinear_clamped(fu, xm, ym - 0.5, zm - 0.5)
        vy = trilinear_clamped(fv, xm - 0.5, ym, zm - 0.5)
        vz = trilinear_clamped(fw, xm - 0.5, ym - 0.5, zm)
    return x - s * vx, y - s * vy, z - s * vz


@jit(inline="always")  # called from a prange body: as a separate function it runs 2x slower
def _advect_rows_clamped(fq, ox, oy, oz, fu, fv, fw, s, lx, ly, lz, rk2, out, k, lattice):
    nj, ni = out.shape[1], out.shape[2]
    k = np.int64(k)  # signed in the parallel loop's body too: lattice_velocity then compiles once, not twice
    for j in range(nj):
        for i in range(ni):
            xr, yr, zr = departure_clamped(fu, fv, fw, i + ox, j + oy, k + oz, s, rk2, lattice, k, j, i)
            out[k, j, i] = trilinear_clamped(fq, clip(xr, lx) - ox, clip(yr, ly) - oy, clip(zr, lz) - oz)


# Separate kernels rather than one with flags: a run compiles only the interpolation and the
# path it uses (the walls-only path alone compiles in half the time of both).
def advect_linear(q, ox, oy, oz, u, v, w, s, lx, ly, lz, rk2, out, per=0, opn=0, inflow=0.0):
    """out[k, j, i] = q (trilinear) at the departure point of sample (i + ox, j + oy, k + oz).

    Positions in cells: ``s`` = dt / h turns a velocity into a displacement in cells;
    (lx, ly, lz) = (nx, ny, nz) is the domain box; ``rk2`` a 0/1 flag; ``per`` the periodic axes;
    ``opn``, ``inflow`` the open-side inflow (module docstring).
    """
    if per == 0 and not opn:
        _advect_linear_walls(q, ox, oy, oz, u, v, w, s, lx, ly, lz, rk2, out)
    else:
        _advect_linear_general(q, ox, oy, oz, u, v, w, s, lx, ly, lz, rk2, out, per, opn, inflow)


@jit(parallel=True)
def _advect_linear_walls(q, ox, oy, oz, u, v, w, s, lx, ly, lz, rk2, out):
    """:func:`advect_linear` in a box without periodic sides or inflow (the fast path)."""
    fq, fu, fv, fw = flat(q), flat(u), flat(v), flat(w)
    lattice = 0 if ox == 0.0 else (1 if oy == 0.0 else (2 if oz == 0.0 else 3))  # offsets: one of OFF_*
    for k in numba.prange(out.shape[0]):
        _advect_rows_clamped(fq, ox, oy, oz, fu, fv, fw, s, lx, ly, lz, rk2, out, k, lattice)


@jit(parallel=True)
def _advect_linear_general(q, ox, oy, oz, u, v, w, s, lx, ly, lz, rk2, out, per, opn, inflow):
    """:func:`advect_linear` with periodic sides or the open sides' inflow."""
    nk, nj, ni = out.shape
    for k in numba.prange(nk):
        for j in range(nj):
            for i in range(ni):
                xd, yd, zd, beyond = departure(u, v, w, i + ox, j + oy, k + oz, s, lx, ly, lz, rk2, per)
                if opn and beyond:
                    out[k, j, i] = inflow
                else:
                    out[k, j, i] = sample_linear(q, ox, oy, oz, xd, yd, zd, 1.0, per)


@jit(parallel=True)
def advect_cubic(q, ox, oy, oz, u, v, w, s, lx, ly, lz, rk2, out, per=0, opn=0, inflow=0.0):
    """As :func:`advect_linear`, with the limited tricubic interpolation."""
    nk, nj, ni = out.shape
    for k in numba.prange(nk):
        for j in range(nj):
            for i in range(ni):
                xd, yd, zd, beyond = departure(u, v, w, i + ox, j + oy, k + oz, s, lx, ly, lz, rk2, per)
                if opn and beyond:
                    out[k, j, i] = inflow
                else:
                    out[k, j, i] = sample_monotone_cubic(q, ox, oy, oz, xd, yd, zd, 1.0, per)


@jit(parallel=True)
def limit_to_departure(q, ox, oy, oz, u, v, w, s, lx, ly, lz, rk2, candidate, fallback, revert, out, per=0, opn=0):
    """Keep ``candidate`` within the extrema of the 8 samples of ``q`` around each departure point.

    Where it leaves that range, ``revert`` = 1 takes ``fallback`` (Selle et al. 2008's
    return to first-order semi-Lagrangian), ``revert`` = 0 clamps it to the range.  A sample
    whose departure point lies beyond an open side (``opn``) takes ``fallback``.
    """
    nk, nj, ni = out.shape
    nz, ny, nx = q.shape
    for k in numba.prange(nk):
        for j in range(nj):
            for i in range(ni):
                xd, yd, zd, beyond = departure(u, v, w, i + ox, j + oy, k + oz, s, lx, ly, lz, rk2, per)
                if opn and beyond:
                    out[k, j, i] = fallback[k, j, i]
                    continue
                i0, i1, _tx = axis_index(xd - ox, nx, per & 1, ox)
                j0, j1, _ty = axis_index(yd - oy, ny, per & 2, oy)
                k0, _tz = clamp_index(zd - oz, nz)
                k1 = k0 + 1 if nz > 1 else k0
                lo = q[k0, j0, i0]
                hi = lo
                for kk in (k0, k1):
                    for jj in (j0, j1):
                        for ii in (i0, i1):
                            a = q[kk, jj, ii]
                            lo = min(lo, a)
                            hi = max(hi, a)
                c = candidate[k, j, i]
                if c < lo or c > hi:
                    out[k, j, i] = fallback[k, j, i] if revert else min(max(c, lo), hi)
                else:
                    out[k, j, i] = c
