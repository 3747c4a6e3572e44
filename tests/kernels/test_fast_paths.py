"""The fast paths written for speed give the same numbers as the general code they stand in for."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from steamlab.advection.muscl import TINY, Muscl, MusclParams
from steamlab.core.grid import MacGrid
from steamlab.kernels.backtrace import OFF_C, OFF_U, OFF_V, OFF_W, advect_linear, departure
from steamlab.kernels.interp import flat, sample_linear, sample_velocity, velocity_clamped


@numba.njit
def _reference(q, ox, oy, oz, u, v, w, s, lx, ly, lz, rk2, out, per):
    """The general back-trace and sampler (what advect_linear did before its walls-only fast path)."""
    nk, nj, ni = out.shape
    for k in range(nk):
        for j in range(nj):
            for i in range(ni):
                xd, yd, zd, _ = departure(u, v, w, i + ox, j + oy, k + oz, s, lx, ly, lz, rk2, per)
                out[k, j, i] = sample_linear(q, ox, oy, oz, xd, yd, zd, 1.0, per)


@pytest.mark.parametrize("shape", [(9, 7, 11), (6, 1, 8), (1, 5, 4), (4, 3, 1)])  # one-cell axes: one sample
@pytest.mark.parametrize("rk2", [0, 1])
def test_walls_fast_path_is_bit_identical_to_the_general_sampler(shape, rk2):
    nz, ny, nx = shape
    rng = np.random.default_rng(5)
    u = rng.standard_normal((nz, ny, nx + 1))
    v = rng.standard_normal((nz, ny + 1, nx))
    w = rng.standard_normal((nz + 1, ny, nx))
    c = rng.random(shape)
    for q, off in ((c, OFF_C), (u, OFF_U), (v, OFF_V), (w, OFF_W)):
        for s in (0.0, 0.4, 3.0):  # 3 cells: many departure points clipped at the box
            fast = np.empty_like(q)
            ref = np.empty_like(q)
            advect_linear(q, off[0], off[1], off[2], u, v, w, s, float(nx), float(ny), float(nz), rk2, fast, 0)
            _reference(q, off[0], off[1], off[2], u, v, w, s, float(nx), float(ny), float(nz), rk2, ref, 0)
            assert np.array_equal(fast, ref), (off, s)


def test_muscl_flushes_only_values_below_tiny_and_keeps_mass():
    """A plume edge of 1e-160 (the subnormal-product case) comes out as 0; everything of order
    TINY * 1e10 and above is advected as before and the total is kept."""
    g = MacGrid.from_shape([12, 10, 14], 1.0, "wall", "wall")
    rng = np.random.default_rng(1)
    q = rng.random(g.shape)
    q[:, :, :5] = 1e-160
    q[:, :, 5] = 1e-90
    u = np.full(g.shape_u, 0.3)
    u[:, :, 0] = u[:, :, -1] = 0.0
    v = np.zeros(g.shape_v)
    w = np.zeros(g.shape_w)
    out = np.empty_like(q)
    Muscl(MusclParams(), grid=g).advect_scalar(g, q, u, v, w, 0.5, out)
    a = np.abs(out)
    assert not np.any((a > 0) & (a < TINY))
    assert np.all(out[:, :, :4] == 0.0)
    assert np.all(out[:, :, 5] > 1e-91)  # the 1e-90 column is advected, not flushed
    assert abs(out.sum() - q.sum()) < 1e-12 * q.sum()


@numba.njit
def _both_samplers(u, v, w, pts, inv_h, out_fast, out_ref):
    for p in range(pts.shape[0]):
        a = velocity_clamped(flat(u), flat(v), flat(w), pts[p, 0], pts[p, 1], pts[p, 2], inv_h)
        b = sample_velocity(u, v, w, pts[p, 0], pts[p, 1], pts[p, 2], inv_h, 0)
        for c in range(3):
            out_fast[p, c] = a[c]
            out_ref[p, c] = b[c]


def test_droplet_velocity_fast_sampler_is_bit_identical():
    """velocity_clamped (drag, walls only) equals sample_velocity inside, on and beyond the box."""
    nz, ny, nx, h = 7, 5, 9, 0.5
    rng = np.random.default_rng(8)
    u = rng.standard_normal((nz, ny, nx + 1))
    v = rng.standard_normal((nz, ny + 1, nx))
    w = rng.standard_normal((nz + 1, ny, nx))
    pts = rng.uniform(-0.3, 1.3, (2000, 3)) * np.array([nx, ny, nz]) * h
    pts[:10] = 0.0
    a = np.empty((len(pts), 3))
    b = np.empty((len(pts), 3))
    _both_samplers(u, v, w, pts, 1.0 / h, a, b)
    assert np.array_equal(a, b)
