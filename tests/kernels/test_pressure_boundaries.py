"""Every pressure solver on every boundary kind it declares: the projection against a dense solve.

The dense reference assembles A = -h^2 lap_h cell by cell from the boundary rules of
steamlab.core.grid (a periodic side couples to the far cell, an open side or top adds a
p = 0 ghost, a wall adds nothing) independently of the kernels, and solves it with
numpy (least squares with zero mean for a closed box).
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.core.protocols import capabilities
from steamlab.core.registry import build, info, names
from steamlab.kernels.mac import divergence_max, enforce_boundaries, laplacian_apply_bc, scaled_divergence


def dense_operator(g: MacGrid) -> np.ndarray:
    nx, ny, nz = g.nx, g.ny, g.nz
    a = np.zeros((g.ncells, g.ncells))

    def idx(k, j, i):
        return (k * ny + j) * nx + i

    for k, j, i in itertools.product(range(nz), range(ny), range(nx)):
        c = idx(k, j, i)
        for dk, dj, di in ((0, 0, 1), (0, 0, -1), (0, 1, 0), (0, -1, 0), (1, 0, 0), (-1, 0, 0)):
            kk, jj, ii = k + dk, j + dj, i + di
            if kk < 0:
                continue  # the floor is a wall
            if kk >= nz:
                a[c, c] += g.top == "open"
                continue
            if 0 <= ii < nx and 0 <= jj < ny:
                a[c, c] += 1.0
                a[c, idx(kk, jj, ii)] -= 1.0
            elif g.sides == "periodic":
                a[c, c] += 1.0
                a[c, idx(kk, jj % ny, ii % nx)] -= 1.0
            elif g.sides == "open":
                a[c, c] += 1.0
    return a


def cases():
    for name in names("pressure"):
        cls = info("pressure", name).cls
        for sides in capabilities(cls).sides:
            for top in capabilities(cls).tops:
                yield pytest.param(name, sides, top, id=f"{name}-{sides}-{top}")


def tight(name):
    fields = {f.name for f in dataclasses.fields(info("pressure", name).params)}
    cfg = {"name": name}
    if "tol" in fields:
        cfg["tol"] = 1e-11
    if "max_iter" in fields:
        cfg["max_iter"] = 200000
    return cfg


@pytest.mark.parametrize("name,sides,top", list(cases()))
def test_projection_matches_dense_solve_and_is_divergence_free(name, sides, top):
    g = MacGrid(6, 5, 7, sides=sides, top=top)
    rng = np.random.default_rng(11)
    u, v, w = (rng.standard_normal(g.zeros(loc).shape) for loc in "uvw")
    enforce_boundaries(u, v, w, *g.codes)
    dt, rho = 0.05, 1.3
    b = np.zeros(g.shape)
    scaled_divergence(u, v, w, -g.h * rho / dt, b, np.zeros(g.nz))
    a = dense_operator(g)
    # the kernels' operator is the dense one
    x = rng.standard_normal(g.shape)
    ax = np.zeros(g.shape)
    laplacian_apply_bc(x, ax, *g.codes, np.zeros(g.nz))
    np.testing.assert_allclose(ax.ravel(), a @ x.ravel(), atol=1e-12)
    if g.closed:
        p_ref = np.linalg.lstsq(a, b.ravel() - b.mean(), rcond=None)[0]
        p_ref -= p_ref.mean()
    else:
        p_ref = np.linalg.solve(a, b.ravel())
    p = np.zeros(g.shape)
    st = build("pressure", tight(name), grid=g).project(g, u, v, w, dt, rho, p)
    assert st.converged, st
    scale = np.abs(p_ref).max()
    if g.closed:
        p = p - p.mean()
    np.testing.assert_allclose(p.ravel(), p_ref, atol=1e-8 * scale)
    assert divergence_max(u, v, w, 1.0 / g.h) < 1e-8 * max(1.0, np.abs(u).max())
    if sides == "periodic":
        assert np.array_equal(u[:, :, -1], u[:, :, 0]) and np.array_equal(v[:, -1, :], v[:, 0, :])
    if sides == "wall":
        assert not u[:, :, 0].any() and not u[:, :, -1].any()
    if top == "wall":
        assert not w[-1].any()
    assert not w[0].any()
