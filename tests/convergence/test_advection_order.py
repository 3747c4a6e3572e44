"""Observed orders of accuracy of the advection schemes on a smooth profile, and their bounds.

A Gaussian (sigma 0.05) is carried by a uniform velocity over 0.4 at CFL 0.5 on grids of
64 to 512 cells.  Semi-Lagrangian (linear) is first order at fixed CFL; MacCormack and
BFECC are second order.  The L1 error is used: the limiters that keep them free of new
extrema clip the peak itself, which lowers the max-norm order there (as Selle et al. note).
"""

from __future__ import annotations

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.core.registry import build

NS = (64, 128, 256, 512)


def l1_error(name: str, n: int) -> float:
    g = MacGrid(n, 1, 2, h=1.0 / n)
    x = g.centres("x")
    q = np.broadcast_to(np.exp(-0.5 * ((x - 0.3) / 0.05) ** 2), g.shape).copy()
    u, v, w = np.ones(g.shape_u), np.zeros(g.shape_v), np.zeros(g.shape_w)
    adv = build("advection", {"name": name}, grid=g)
    dt = 0.5 * g.h
    steps = int(round(0.4 / dt))
    out = np.empty_like(q)
    for _ in range(steps):
        adv.advect_scalar(g, q, u, v, w, dt, out)
        q, out = out, q
    exact = np.exp(-0.5 * ((x - 0.3 - steps * dt) / 0.05) ** 2)
    return float(np.abs(q[0, 0] - exact).mean())


@pytest.mark.parametrize("name, lo, hi", [("semi_lagrangian", 0.7, 1.2), ("maccormack", 1.6, 2.6), ("bfecc", 1.6, 2.6)])
def test_observed_order(name, lo, hi):
    e = [l1_error(name, n) for n in NS]
    order = np.log2(e[0] / e[-1]) / (len(NS) - 1)
    assert lo <= order <= hi, (name, e, order)


@pytest.mark.parametrize("name", ["maccormack", "bfecc"])
def test_corrected_schemes_create_no_new_extrema(name):
    g = MacGrid(12, 10, 14)
    rng = np.random.default_rng(7)
    q = rng.random(g.shape)
    u, v, w = (3.0 * rng.standard_normal(g.zeros(loc).shape) for loc in "uvw")
    adv = build("advection", {"name": name}, grid=g)
    out = np.empty_like(q)
    adv.advect_scalar(g, q, u, v, w, 0.7, out)
    assert q.min() <= out.min() and out.max() <= q.max()
    adv.advect_scalar(g, q, u, v, w, 0.0, out)
    assert np.array_equal(out, q)
