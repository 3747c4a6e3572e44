"""advection=muscl: conservation, bounds, constants, convergence and the sub-step rule."""

from __future__ import annotations

import numpy as np
import pytest

from steamlab.advection.muscl import Muscl, MusclParams
from steamlab.core.grid import MacGrid
from steamlab.pressure.fft import FftParams, FftSolver


def flow(g, seed=0, closed_top=False):
    rng = np.random.default_rng(seed)
    u, v, w = (rng.standard_normal(g.zeros(loc).shape) for loc in "uvw")
    FftSolver(FftParams(), grid=g).project(g, u, v, w, 0.1, 1.0, np.zeros(g.shape))
    if closed_top:
        w[-1] = 0.0
    return u, v, w


def test_mass_is_conserved_to_round_off_when_nothing_leaves():
    g = MacGrid(16, 12, 20)
    u, v, w = flow(g, closed_top=True)
    q = np.random.default_rng(1).random(g.shape)
    out = np.empty_like(q)
    Muscl(MusclParams(), grid=g).advect_scalar(g, q, u, v, w, 0.7, out)
    assert abs(out.sum() - q.sum()) < 1e-12 * q.sum()


def test_constant_stays_constant_in_a_divergence_free_flow_and_no_new_extrema():
    g = MacGrid(16, 12, 20)
    u, v, w = flow(g, seed=2)
    a, out = Muscl(MusclParams(), grid=g), np.empty(g.shape)
    a.advect_scalar(g, np.full(g.shape, 2.5), u, v, w, 0.7, out)
    np.testing.assert_allclose(out, 2.5, atol=1e-12)
    q = np.random.default_rng(3).random(g.shape)
    a.advect_scalar(g, q, u, v, w, 0.7, out)
    assert q.min() - 1e-12 <= out.min() and out.max() <= q.max() + 1e-12
    a.advect_scalar(g, q, u, v, w, 0.0, out)
    assert np.array_equal(out, q)


def test_second_order_away_from_extrema_and_substep_rule():
    errs = []
    for n in (64, 128, 256):
        g = MacGrid(n, 1, 2, h=1.0 / n)
        x = g.centres("x")
        q = np.broadcast_to(np.exp(-0.5 * ((x - 0.3) / 0.05) ** 2), g.shape).copy()
        u, v, w = np.ones(g.shape_u), np.zeros(g.shape_v), np.zeros(g.shape_w)
        u[:, :, 0] = u[:, :, -1] = 0.0
        a = Muscl(MusclParams(cfl=0.5, max_substeps=1000), grid=g)
        out = np.empty_like(q)
        a.advect_scalar(g, q, u, v, w, 0.4, out)  # one call, sub-stepped internally
        assert a.substeps(g, u, v, w, 0.4) == int(np.ceil(0.4 * n / 0.5))
        errs.append(np.abs(out[0, 0] - np.exp(-0.5 * ((x - 0.7) / 0.05) ** 2)).mean())
    order = np.log2(errs[0] / errs[-1]) / 2
    assert 1.5 < order < 2.6, (errs, order)


def test_too_many_substeps_are_refused_with_the_rule():
    g = MacGrid(8, 8, 8)
    u, v, w = (np.full(g.zeros(loc).shape, 10.0) for loc in "uvw")
    with pytest.raises(ValueError, match="advection.max_substeps"):
        Muscl(MusclParams(max_substeps=4), grid=g).advect_scalar(g, np.ones(g.shape), u, v, w, 1.0, np.empty(g.shape))
