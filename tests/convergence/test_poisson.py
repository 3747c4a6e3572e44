"""Manufactured solutions for every registered pressure solver and every boundary kind it declares.

p* is a sum of two separable modes that satisfy the discrete boundary conditions of each
kind exactly (so the only error left is the stencil's):

- wall (Neumann at x = 0, L):         cos(a pi x / L)
- periodic:                           cos(2 a pi x / L + 0.3)
- open (p = 0 in the ghost cells, whose centres are h/2 outside):
                                      sin(a pi (x + h/2) / (L + h))
- z, wall floor and open top (p = 0 at the top ghost's centre z = Lz + h/2):
                                      cos((2a - 1) pi z / (2 Lz + h))
- z, wall floor and wall top:         cos(a pi z / Lz)

with a = 1 and 2 (weights 1 and 1/2).  The right-hand side is the analytic Laplacian,
b = -h^2 lap p*, fed to the solver through ``project`` as a face velocity whose net outflow
is -b / h (dt = rho = 1).  The max-norm error against p* (up to the mean for a closed
box) must fall at second order as h = 1/N halves, N = 8, 16, 32: the two observed orders
lie in [1.8, 2.2].

Open sides: p* vanishes at the ghost centres, h/2 outside the faces (with p* vanishing
on the faces the discrete condition would be only first order).  So that the domain of p*,
[-h/2, L + h/2], stays fixed as h halves, an open axis has N - 1 cells (3N/4 - 1 in y);
with N cells it would grow with h and the orders come out 1.79 and 1.87 (tending to 2
from below).  The open top's ghost centre Lz + h/2 does move with h; that costs less
(orders 1.96 and 1.99 with side walls).
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.core.protocols import capabilities
from steamlab.core.registry import build, info, names

NS = (8, 16, 32)


@pytest.fixture(autouse=True)
def one_thread():
    """Solve on one numba thread.  The answers do not depend on the thread count (tests/kernels
    checks that for every solver), and jacobi's thousands of sweeps per solve are parallel
    regions that each wait for a descheduled thread when the two cores are shared (32 s
    against 1 s for jacobi's wall-open case on this machine under load)."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


TOL = 1e-9  # relative residual; the error it leaves is < 1e-6 of the discretisation error


def cases():
    out = []
    for name in names("pressure"):
        cls = info("pressure", name).cls
        for sides in capabilities(cls).sides:
            for top in capabilities(cls).tops:
                out.append(pytest.param(name, sides, top, id=f"{name}-{sides}-{top}"))
    return out


def side_mode(x, length, h, kind, a):
    """(f(x), kappa) with f'' = -kappa^2 f and f obeying the side kind."""
    if kind == "wall":
        k = a * np.pi / length
        return np.cos(k * x), k
    if kind == "periodic":
        k = 2 * a * np.pi / length
        return np.cos(k * x + 0.3), k
    k = a * np.pi / (length + h)  # open: zero at -h/2 and L + h/2
    return np.sin(k * (x + 0.5 * h)), k


def z_mode(z, length, h, top, a):
    if top == "wall":
        k = a * np.pi / length
    else:  # open: zero at Lz + h/2, Neumann at the floor
        k = (2 * a - 1) * np.pi / (2 * length + h)
    return np.cos(k * z), k


def manufactured(g):
    """(p*, b = -h^2 lap p*) on the cells of ``g``."""
    lx, ly, lz = g.extent
    z, y, x = np.meshgrid(g.centres("z"), g.centres("y"), g.centres("x"), indexing="ij")
    p = np.zeros(g.shape)
    b = np.zeros(g.shape)
    for a, weight in ((1, 1.0), (2, 0.5)):
        fx, kx = side_mode(x, lx, g.h, g.sides, a)
        fy, ky = side_mode(y, ly, g.h, g.sides, a)
        fz, kz = z_mode(z, lz, g.h, g.top, a)
        mode = weight * fx * fy * fz
        p += mode
        b += g.h**2 * (kx**2 + ky**2 + kz**2) * mode
    return p, b


def velocity_with_outflow(g, f):
    """Face velocities whose net outflow is ``f`` in every cell, with boundary faces obeying
    g's kinds: cumulative sums up each column, then (under a wall top) along the top layer's
    rows and its last column; for a closed box f must sum to zero."""
    u, v, w = g.zeros("u"), g.zeros("v"), g.zeros("w")
    w[1:] = np.cumsum(f, axis=0)
    if g.top == "open":
        return u, v, w
    k = g.nz - 1
    column = w[-1].copy()  # what each top cell must send sideways
    w[-1] = 0.0
    if g.sides == "open":
        u[k, :, 1:] = np.cumsum(column, axis=1)
        return u, v, w
    u[k, :, 1:-1] = np.cumsum(column[:, :-1], axis=1)
    row = column.sum(axis=1)  # left in each row's last cell
    v[k, 1:-1, -1] = np.cumsum(row[:-1])
    return u, v, w


def solver_cfg(name):
    fields = {f.name for f in dataclasses.fields(info("pressure", name).params)}
    cfg = {"name": name}
    if "tol" in fields:
        cfg["tol"] = TOL
    if "max_iter" in fields:
        cfg["max_iter"] = 10**6
    if "warm_start" in fields:
        cfg["warm_start"] = False
    return cfg


def error(name, sides, top, n):
    cut = 1 if sides == "open" else 0
    g = MacGrid(n - cut, 3 * n // 4 - cut, n, h=1.0 / n, sides=sides, top=top)
    p_exact, b = manufactured(g)
    if g.closed:
        b -= b.mean()  # zero already, up to round-off
    u, v, w = velocity_with_outflow(g, -b / g.h)
    p = np.zeros(g.shape)
    st = build("pressure", solver_cfg(name), grid=g).project(g, u, v, w, 1.0, 1.0, p)
    assert st.converged and st.residual <= max(TOL, 1e-12), st
    if g.closed:
        p = p - p.mean()
        p_exact = p_exact - p_exact.mean()
    return float(np.abs(p - p_exact).max() / np.abs(p_exact).max())


def test_velocity_with_outflow_has_that_divergence():
    from steamlab.kernels.mac import enforce_boundaries, scaled_divergence

    rng = np.random.default_rng(0)
    for sides in ("wall", "periodic", "open"):
        for top in ("open", "wall"):
            g = MacGrid(5, 4, 6, sides=sides, top=top)
            f = rng.standard_normal(g.shape)
            if g.closed:
                f -= f.mean()
            u, v, w = velocity_with_outflow(g, f)
            before = [a.copy() for a in (u, v, w)]
            enforce_boundaries(u, v, w, *g.codes)  # the faces already obey the kinds
            for a, c in zip((u, v, w), before):
                np.testing.assert_allclose(a, c, rtol=0, atol=1e-13)
            out = np.zeros(g.shape)
            scaled_divergence(u, v, w, 1.0, out, np.zeros(g.nz))
            np.testing.assert_allclose(out, f, rtol=0, atol=1e-13)


@pytest.mark.parametrize("name, sides, top", cases())
def test_manufactured_solution_is_second_order(name, sides, top):
    e = [error(name, sides, top, n) for n in NS]
    orders = [float(np.log2(e[i] / e[i + 1])) for i in range(len(NS) - 1)]
    print(
        f"\npressure={name} sides={sides} top={top}: errors {[format(x, '.3g') for x in e]}, "
        f"orders {[format(o, '.3f') for o in orders]}"
    )
    assert all(1.8 <= o <= 2.2 for o in orders), (e, orders)
