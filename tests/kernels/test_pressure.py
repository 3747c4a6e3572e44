"""Pressure projection (pressure=iccg) and the MAC kernels, against independent numpy/scipy answers."""

from __future__ import annotations

import dataclasses

import numba
import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spl

from steamlab.core.grid import MacGrid
from steamlab.kernels.mac import (
    divergence,
    divergence_max,
    dot,
    enforce_walls,
    norm2,
    subtract_gradient,
)
from steamlab.pressure.iccg import (
    IccgParams,
    IccgSolver,
    apply_poisson_matrix,
    ic0_apply,
    ic0_factor,
    solve_poisson,
)

# ---------------------------------------------------------------- numpy / scipy twins


def np_divergence(u, v, w, h):
    return (np.diff(u, axis=2) + np.diff(v, axis=1) + np.diff(w, axis=0)) / h


def np_walls(u, v, w):
    u[:, :, 0] = u[:, :, -1] = 0.0
    v[:, 0, :] = v[:, -1, :] = 0.0
    w[0] = 0.0


def np_subtract_gradient(u, v, w, p, scale):
    u[:, :, 1:-1] -= scale * np.diff(p, axis=2)
    v[:, 1:-1, :] -= scale * np.diff(p, axis=1)
    w[1:-1] -= scale * np.diff(p, axis=0)
    w[-1] -= scale * (0.0 - p[-1])


def neumann_1d(n, dirichlet_top=False):
    """-d2/dx2 * h^2 on n cells, Neumann at both ends (or a p = 0 ghost after the last cell)."""
    d = np.zeros(n)
    d[:-1] += 1.0
    d[1:] += 1.0
    if dirichlet_top:
        d[-1] += 1.0
    off = -np.ones(n - 1)
    return sp.diags([off, d, off], [-1, 0, 1])


def scipy_matrix(grid):
    """A = -h^2 lap_h on the cells in C order (k, j, i): walls Neumann, top ghost p = 0."""
    nx, ny, nz = grid.nx, grid.ny, grid.nz
    ix, iy, iz = sp.eye(nx), sp.eye(ny), sp.eye(nz)
    a = sp.kron(iz, sp.kron(iy, neumann_1d(nx)))
    a = a + sp.kron(iz, sp.kron(neumann_1d(ny), ix))
    a = a + sp.kron(neumann_1d(nz, dirichlet_top=True), sp.kron(iy, ix))
    return a.tocsr()


def random_velocity(grid, rng, dtype=np.float64):
    u = rng.standard_normal(grid.shape_u).astype(dtype)
    v = rng.standard_normal(grid.shape_v).astype(dtype)
    w = rng.standard_normal(grid.shape_w).astype(dtype)
    np_walls(u, v, w)
    return u, v, w


def solver(**kw):
    return IccgSolver(IccgParams(**kw))


# ---------------------------------------------------------------- MAC kernels


def test_divergence_matches_numpy():
    g = MacGrid(7, 5, 6, h=0.3)
    rng = np.random.default_rng(1)
    u, v, w = (rng.standard_normal(s) for s in (g.shape_u, g.shape_v, g.shape_w))
    out = g.zeros()
    divergence(u, v, w, 1.0 / g.h, out)
    ref = np_divergence(u, v, w, g.h)
    np.testing.assert_allclose(out, ref, rtol=1e-13, atol=1e-13)
    assert divergence_max(u, v, w, 1.0 / g.h) == pytest.approx(np.abs(ref).max(), rel=1e-13)


def test_divergence_max_propagates_nan():
    g = MacGrid(4, 3, 5)
    u, v, w = g.zeros("u"), g.zeros("v"), g.zeros("w")
    v[2, 1, 3] = np.nan
    assert np.isnan(divergence_max(u, v, w, 1.0))


def test_enforce_walls_and_subtract_gradient_match_numpy():
    g = MacGrid(6, 4, 5, h=0.5)
    rng = np.random.default_rng(2)
    u, v, w = (rng.standard_normal(s) for s in (g.shape_u, g.shape_v, g.shape_w))
    top = w[-1].copy()
    ref = [a.copy() for a in (u, v, w)]
    enforce_walls(u, v, w)
    np_walls(*ref)
    for a, b in zip((u, v, w), ref):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(w[-1], top)  # the open top is not a wall

    p = rng.standard_normal(g.shape)
    subtract_gradient(u, v, w, p, 0.7)
    np_subtract_gradient(*ref, p, 0.7)
    for a, b in zip((u, v, w), ref):
        np.testing.assert_allclose(a, b, rtol=1e-14, atol=1e-14)
    assert not u[:, :, 0].any() and not u[:, :, -1].any()
    assert not v[:, 0].any() and not v[:, -1].any() and not w[0].any()


def test_dot_and_norm_match_numpy():
    rng = np.random.default_rng(3)
    a, b = rng.standard_normal((5, 7, 9)), rng.standard_normal((5, 7, 9))
    partial = np.zeros(5)
    assert dot(a, b, partial) == pytest.approx(float(np.sum(a * b)), rel=1e-12)
    assert norm2(a, partial) == pytest.approx(float(np.linalg.norm(a)), rel=1e-13)


# ---------------------------------------------------------------- the matrix and the solver


def test_matrix_is_the_boundary_condition_laplacian():
    g = MacGrid(5, 4, 6, h=0.2)
    a = scipy_matrix(g)
    x = np.random.default_rng(4).standard_normal(g.shape)
    out = np.zeros(g.shape)
    apply_poisson_matrix(x, out)
    np.testing.assert_allclose(out.ravel(), a @ x.ravel(), rtol=1e-13, atol=1e-13)
    # a wall-free interior cell has diagonal 6; a top-layer corner cell 3 walls + ghost: 3 + 1
    dense = a.toarray()
    c = lambda k, j, i: (k * g.ny + j) * g.nx + i  # noqa: E731
    assert dense[c(2, 1, 2), c(2, 1, 2)] == 6
    assert dense[c(5, 0, 0), c(5, 0, 0)] == 4
    assert dense[c(0, 0, 0), c(0, 0, 0)] == 3


def test_ic0_preconditioner_matches_dense_construction():
    g = MacGrid(4, 3, 5)
    a = scipy_matrix(g).toarray()
    n = a.shape[0]
    e = np.zeros(n)
    for c in range(n):
        e[c] = a[c, c] - sum(a[c, m] ** 2 / e[m] for m in range(c) if a[c, m] != 0.0)
    lower = np.tril(a, -1)
    m = (np.diag(e) + lower) @ np.diag(1.0 / e) @ (np.diag(e) + lower.T)
    np.testing.assert_allclose(np.diag(m), np.diag(a), rtol=1e-14)  # IC(0) keeps A's diagonal
    inv_e = np.zeros(g.shape)
    ic0_factor(inv_e)
    np.testing.assert_allclose(1.0 / inv_e.ravel(), e, rtol=1e-14)
    r = np.random.default_rng(5).standard_normal(g.shape)
    z = np.zeros(g.shape)
    rz = ic0_apply(inv_e, r, z)
    ref = np.linalg.solve(m, r.ravel())
    np.testing.assert_allclose(z.ravel(), ref, rtol=1e-12, atol=1e-12)
    assert rz == pytest.approx(float(r.ravel() @ ref), rel=1e-12)


@pytest.mark.parametrize("shape", [(5, 4, 6), (1, 3, 2), (7, 1, 3), (6, 5, 2)])
def test_solve_poisson_matches_spsolve(shape):
    g = MacGrid(*shape)
    b = np.random.default_rng(6).standard_normal(g.shape)
    p = np.zeros(g.shape)
    st = solve_poisson(g, b, p, tol=1e-13, max_iter=500)
    ref = spl.spsolve(scipy_matrix(g), b.ravel()).reshape(g.shape)
    assert st.converged and st.residual <= 1e-13
    assert np.abs(p - ref).max() <= 1e-8 * np.abs(ref).max()


def test_solve_poisson_warm_start():
    g = MacGrid(5, 4, 6)
    a = scipy_matrix(g)
    p_true = np.random.default_rng(7).standard_normal(g.shape)
    b = (a @ p_true.ravel()).reshape(g.shape)
    p = p_true.copy()
    st = solve_poisson(g, b, p, tol=1e-10)
    assert st.iterations == 0 and st.converged
    p = np.full(g.shape, 1e6)  # ignored without warm start
    st = solve_poisson(g, b, p, tol=1e-12, warm_start=False)
    assert st.iterations > 0 and np.abs(p - p_true).max() < 1e-9


def test_manufactured_solution_second_order():
    """p = cos(pi x/Lx) cos(pi y/Ly) cos(pi z/(2 Z)): dp/dn = 0 on the walls, p = 0 at z = Z.

    The discrete top condition puts p = 0 at the centre of the ghost cell above the top
    layer, z = Lz + h/2, so Z = Lz + h/2.  b = -h^2 lap p_exact = h^2 kappa^2 p_exact.
    """
    errors = []
    for n in (16, 32):
        g = MacGrid(n, 3 * n // 4, n, h=1.0 / n)
        lx, ly, lz = g.extent
        ztop = lz + 0.5 * g.h
        z, y, x = np.meshgrid(g.centres("z"), g.centres("y"), g.centres("x"), indexing="ij")
        p_exact = np.cos(np.pi * x / lx) * np.cos(np.pi * y / ly) * np.cos(np.pi * z / (2.0 * ztop))
        kappa2 = (np.pi / lx) ** 2 + (np.pi / ly) ** 2 + (np.pi / (2.0 * ztop)) ** 2
        p = np.zeros(g.shape)
        st = solve_poisson(g, g.h**2 * kappa2 * p_exact, p, tol=1e-12, max_iter=5000)
        assert st.converged
        errors.append(np.abs(p - p_exact).max())
    assert errors[0] / errors[1] >= 3.5, errors


# ---------------------------------------------------------------- projection


def np_projection(g, u, v, w, dt, rho):
    """The projection done with numpy and scipy.spsolve: A p = -(h^2 rho/dt) div u*."""
    b = -(g.h**2) * rho / dt * np_divergence(u, v, w, g.h)
    p = spl.spsolve(scipy_matrix(g), b.ravel()).reshape(g.shape)
    u, v, w = u.copy(), v.copy(), w.copy()
    np_subtract_gradient(u, v, w, p, dt / (rho * g.h))
    return u, v, w, p


G = MacGrid(12, 10, 14, h=0.5)


def test_projection_matches_scipy_twin():
    u, v, w = random_velocity(G, np.random.default_rng(8))
    ref = np_projection(G, u, v, w, 0.1, 2.0)
    p = G.zeros()
    st = solver(tol=1e-12, max_iter=2000).project(G, u, v, w, 0.1, 2.0, p)
    assert st.converged
    for a, b in zip((u, v, w, p), ref):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-8 * np.abs(b).max())
    assert np.abs(w[-1]).max() > 0.0  # air leaves through the open top


def test_projection_divergence_free_and_rho_independent():
    u0, v0, w0 = random_velocity(G, np.random.default_rng(9))
    div0 = divergence_max(u0, v0, w0, 1.0 / G.h)
    tol = 1e-8
    out = {}
    for rho in (1.0, 5.0):
        u, v, w, p = u0.copy(), v0.copy(), w0.copy(), G.zeros()
        st = IccgSolver(IccgParams(tol=tol), grid=G).project(G, u, v, w, 0.1, rho, p)
        assert st.converged and 0 < st.iterations and st.residual <= tol and st.seconds > 0
        # ||div after||_2 = residual ||div before||_2 <= tol sqrt(ncells) max|div before|
        #                                               ~ 4e-7 max|div before|
        assert divergence_max(u, v, w, 1.0 / G.h) <= 1e-6 * div0
        out[rho] = (u, v, w, p)
    for a, b in zip(out[1.0][:3], out[5.0][:3]):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(a).max())
    p1, p5 = out[1.0][3], out[5.0][3]
    np.testing.assert_allclose(p5, 5.0 * p1, rtol=0, atol=1e-9 * np.abs(p5).max())


def test_projection_reading_leaves_one_minus_one_over_rho_of_the_divergence():
    """docs/model.md#density: solve as for rho = 1, subtract (dt / rho) grad p.  The result is
    u* - (u* - P u*) / rho, P the consistent projection, so div u = (1 - 1/rho) div u* cell by cell."""
    u0, v0, w0 = random_velocity(G, np.random.default_rng(11))
    rho = 5.0
    ref = np_projection(G, u0, v0, w0, 0.1, 1.0)
    u, v, w, p = u0.copy(), v0.copy(), w0.copy(), G.zeros()
    st = solver(tol=1e-12, max_iter=2000).project(G, u, v, w, 0.1, rho, p, solve_rho=1.0)
    assert st.converged
    for a, a0, b in zip((u, v, w), (u0, v0, w0), ref[:3]):
        np.testing.assert_allclose(a, a0 - (a0 - b) / rho, rtol=0, atol=1e-8 * np.abs(a0).max())
    np.testing.assert_allclose(
        np_divergence(u, v, w, G.h), (1.0 - 1.0 / rho) * np_divergence(u0, v0, w0, G.h), rtol=0, atol=1e-7
    )
    np.testing.assert_allclose(p, ref[3], rtol=0, atol=1e-8 * np.abs(ref[3]).max())  # the rho = 1 pressure


def test_iteration_cap():
    u, v, w = random_velocity(G, np.random.default_rng(10))
    st = solver(tol=1e-8, max_iter=2).project(G, u, v, w, 0.1, 1.0, G.zeros())
    assert st.iterations == 2 and not st.converged and st.residual > 1e-8


def test_dt_zero_and_zero_velocity_change_nothing():
    u, v, w = random_velocity(G, np.random.default_rng(11))
    u0, v0, w0 = u.copy(), v.copy(), w.copy()
    p = np.ones(G.shape)
    st = solver().project(G, u, v, w, 0.0, 1.0, p)
    assert st.iterations == 0 and st.residual == 0.0 and st.converged
    for a, b in zip((u, v, w), (u0, v0, w0)):
        np.testing.assert_array_equal(a, b)
    u, v, w = G.zeros("u"), G.zeros("v"), G.zeros("w")
    st = solver().project(G, u, v, w, 0.1, 1.0, p)
    assert st.iterations == 0 and st.residual == 0.0 and st.converged
    assert not (u.any() or v.any() or w.any() or p.any())


def test_thread_count_does_not_change_results():
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs at least 2 numba threads")
    g = MacGrid(12, 10, 13, h=0.5)
    u0, v0, w0 = random_velocity(g, np.random.default_rng(12))
    results = []
    before = numba.get_num_threads()
    try:
        for nthreads in (1, 2):
            numba.set_num_threads(nthreads)
            u, v, w, p = u0.copy(), v0.copy(), w0.copy(), g.zeros()
            st = solver(tol=1e-10).project(g, u, v, w, 0.1, 1.3, p)
            results.append((u, v, w, p, st.iterations, st.residual, divergence_max(u, v, w, 2.0)))
    finally:
        numba.set_num_threads(before)
    one, two = results
    for a, b in zip(one[:4], two[:4]):
        np.testing.assert_array_equal(a, b)
    assert one[4:] == two[4:]


def test_warm_start_and_grid_change():
    u, v, w = random_velocity(G, np.random.default_rng(13))
    s = solver(tol=1e-8)
    p = G.zeros()
    cold = s.project(G, u.copy(), v.copy(), w.copy(), 0.1, 1.0, p)
    warm = s.project(G, u.copy(), v.copy(), w.copy(), 0.1, 1.0, p)  # p is already the answer
    assert warm.iterations < cold.iterations
    g2 = MacGrid(6, 5, 4)
    u2, v2, w2 = random_velocity(g2, np.random.default_rng(14))
    st = s.project(g2, u2, v2, w2, 0.1, 1.0, g2.zeros())
    assert st.converged and divergence_max(u2, v2, w2, 1.0) < 1e-6 * np.sqrt(g2.ncells)


def test_float32_fields():
    u, v, w = random_velocity(G, np.random.default_rng(15), np.float32)
    div0 = divergence_max(u, v, w, 1.0 / G.h)
    p = G.zeros(dtype=np.float32)
    st = solver(tol=1e-6).project(G, u, v, w, 0.1, 1.0, p)
    assert st.converged and p.dtype == np.float32 and np.abs(p).max() > 0
    assert divergence_max(u, v, w, 1.0 / G.h) <= 1e-4 * div0


def test_params_validation_and_registration():
    assert IccgSolver.plugin_kind == "pressure" and IccgSolver.plugin_name == "iccg"
    assert {f.name: f.default for f in dataclasses.fields(IccgParams)} == {
        "name": "iccg",
        "tol": 1e-6,
        "max_iter": 1000,
        "warm_start": True,
        "extrapolate": True,
    }
    with pytest.raises(ValueError, match="pressure.tol"):
        solver(tol=0.0)
    with pytest.raises(ValueError, match="pressure.max_iter"):
        solver(max_iter=0)
    with pytest.raises(ValueError, match="dt"):
        solver().project(G, G.zeros("u"), G.zeros("v"), G.zeros("w"), -0.1, 1.0, G.zeros())
    with pytest.raises(ValueError, match="p has shape"):
        solver().project(G, G.zeros("u"), G.zeros("v"), G.zeros("w"), 0.1, 1.0, np.zeros((3, 3, 3)))
    with pytest.raises(ValueError, match="rho"):
        solver().project(G, G.zeros("u"), G.zeros("v"), G.zeros("w"), 0.1, 0.0, G.zeros())
