"""Monotone cubic interpolation (Fedkiw, Stam & Jensen 2001, with a correct limiter).

The 1-D interpolant of four equally spaced samples (f_-1, f0, f1, f2) on the middle
interval t in [0, 1] is the cubic Hermite polynomial with central-difference slopes
d0 = (f1 - f_-1) / 2 and d1 = (f2 - f0) / 2, limited so that it never creates an
extremum: with Delta = f1 - f0, both slopes are 0 if Delta == 0, a slope of the other
sign than Delta is set to 0, and each slope is clamped to at most 3 |Delta| in
magnitude (the Fritsch-Carlson box).  The cubic is then monotone on [0, 1] and stays
within [min(f0, f1), max(f0, f1)]; a final clamp to that interval removes round-off.

The tricubic sampler uses the index conventions of ``interp.sample_linear``
(fractional index clamped to [0, n - 1], stencil indices clamped into the array; along
a periodic axis, ``per`` as there, the stencil wraps instead).
"""

from __future__ import annotations

import math

from steamlab.kernels.jit import jit


@jit
def monotone_cubic(fm1, f0, f1, f2, t):
    """Limited cubic Hermite value at t in [0, 1] between f0 (t = 0) and f1 (t = 1)."""
    if t == 0.0:
        return f0
    delta = f1 - f0
    if delta == 0.0:
        return f0
    d0 = 0.5 * (f1 - fm1)
    d1 = 0.5 * (f2 - f0)
    lim = 3.0 * abs(delta)
    if delta > 0.0:
        d0 = min(max(d0, 0.0), lim)
        d1 = min(max(d1, 0.0), lim)
        lo = f0
        hi = f1
    else:
        d0 = max(min(d0, 0.0), -lim)
        d1 = max(min(d1, 0.0), -lim)
        lo = f1
        hi = f0
    c2 = 3.0 * delta - 2.0 * d0 - d1
    c3 = d0 + d1 - 2.0 * delta
    r = f0 + t * (d0 + t * (c2 + t * c3))
    if r < lo:
        r = lo
    elif r > hi:
        r = hi
    return r


@jit
def _cubic_index(f, n):
    """Clamp fractional index ``f`` to [0, n - 1]; return (i0, t), f = i0 + t, 0 <= t < 1."""
    if f < 0.0:
        f = 0.0
    hi = n - 1.0
    if f > hi:
        f = hi
    i0 = int(math.floor(f))
    if i0 > n - 1:
        i0 = n - 1
    return i0, f - i0


@jit
def _stencil(i0, n):
    """The four sample indices i0 - 1 .. i0 + 2, clamped into [0, n - 1]."""
    return max(i0 - 1, 0), i0, min(i0 + 1, n - 1), min(i0 + 2, n - 1)


@jit(inline="always")
def _layer(q, k, ja, jb, jc, jd, ia, ib, ic, id_, tx, ty):
    """Bicubic value in the z-layer k: along x on the four rows, then along y."""
    r0 = monotone_cubic(q[k, ja, ia], q[k, ja, ib], q[k, ja, ic], q[k, ja, id_], tx)
    r1 = monotone_cubic(q[k, jb, ia], q[k, jb, ib], q[k, jb, ic], q[k, jb, id_], tx)
    r2 = monotone_cubic(q[k, jc, ia], q[k, jc, ib], q[k, jc, ic], q[k, jc, id_], tx)
    r3 = monotone_cubic(q[k, jd, ia], q[k, jd, ib], q[k, jd, ic], q[k, jd, id_], tx)
    return monotone_cubic(r0, r1, r2, r3, ty)


@jit
def _axis_stencil(f, n, periodic, off):
    """(a, b, c, d, t): the four stencil indices around fractional index ``f`` and t in [0, 1)."""
    if periodic:
        m = n - 1 if off == 0.0 else n
        fl = math.floor(f)
        i0 = int(fl) % m
        return (i0 - 1) % m, i0, (i0 + 1) % m, (i0 + 2) % m, f - fl
    i0, t = _cubic_index(f, n)
    a, b, c, d = _stencil(i0, n)
    return a, b, c, d, t


@jit
def sample_monotone_cubic(q, ox, oy, oz, x, y, z, inv_h, per=0):
    """Tricubic monotone value of ``q`` (samples at offsets ox, oy, oz) at the physical point (x, y, z).

    Tensor product of ``monotone_cubic`` along x, then y, then z on the 4x4x4 stencil;
    the result lies within [min, max] of the 8 samples of the enclosing cell.
    """
    nz, ny, nx = q.shape
    ia, ib, ic, id_, tx = _axis_stencil(x * inv_h - ox, nx, per & 1, ox)
    ja, jb, jc, jd, ty = _axis_stencil(y * inv_h - oy, ny, per & 2, oy)
    k0, tz = _cubic_index(z * inv_h - oz, nz)
    ka, kb, kc, kd = _stencil(k0, nz)
    if tz == 0.0:
        return _layer(q, kb, ja, jb, jc, jd, ia, ib, ic, id_, tx, ty)
    return monotone_cubic(
        _layer(q, ka, ja, jb, jc, jd, ia, ib, ic, id_, tx, ty),
        _layer(q, kb, ja, jb, jc, jd, ia, ib, ic, id_, tx, ty),
        _layer(q, kc, ja, jb, jc, jd, ia, ib, ic, id_, tx, ty),
        _layer(q, kd, ja, jb, jc, jd, ia, ib, ic, id_, tx, ty),
        tz,
    )
