"""pressure=jacobi, sor and mgpcg: their kernels against independent answers, the projection for
every boundary kind, determinism, agreement with the exact solver, and convergence at 64^3."""

from __future__ import annotations

import dataclasses
import time
import tracemalloc

import numba
import numpy as np
import pytest

from steamlab.core.grid import OPEN, PERIODIC, WALL, MacGrid
from steamlab.core.protocols import capabilities
from steamlab.core.registry import build, info
from steamlab.kernels.mac import (
    divergence_max,
    enforce_boundaries,
    laplacian_apply_bc,
    laplacian_diagonal_bc,
    residual_bc,
    scaled_divergence,
)
from steamlab.pressure.jacobi import JacobiParams, JacobiSolver, neighbour_cell, neighbour_row
from steamlab.pressure.mgpcg import (
    MgpcgParams,
    MgpcgSolver,
    MgpcgWorkspace,
    dense_matrix,
    level_shapes,
    prolong_add,
    restrict,
)
from steamlab.pressure.sor import (
    SorParams,
    SorSolver,
    axis_eigenvalues,
    axis_matrix,
    grid_axes,
    optimal_omega,
    smallest_eigenvalue,
)

NEW = ("jacobi", "sor", "mgpcg")
KINDS = [(s, t) for s in ("wall", "periodic", "open") for t in ("open", "wall")]
KIND_IDS = [f"{s}-{t}" for s, t in KINDS]


@pytest.fixture(autouse=True)
def one_thread():
    """Run on one numba thread, except where a test sets the count itself.  The results do not
    depend on it (test_thread_count_does_not_change_results compares 1 and 2 threads bitwise),
    and the solvers' thousands of parallel regions per solve each wait for a descheduled thread
    when the two cores are shared: the convergence tests took 70 s on two threads under load
    against 4 s on one."""
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


def random_velocity(g, seed, dtype=np.float64):
    rng = np.random.default_rng(seed)
    return tuple(rng.standard_normal(g.zeros(loc).shape).astype(dtype) for loc in "uvw")


def outflow(g, u, v, w):
    out = np.zeros(g.shape)
    scaled_divergence(u, v, w, 1.0, out, np.zeros(g.nz))
    return out


def solver(name, **kw):
    return build("pressure", {"name": name, "warm_start": False, "max_iter": 10**6, **kw})


def dense_by_columns(g):
    """A assembled column by column through laplacian_apply_bc (the lead's checked kernel);
    on one thread, as hundreds of tiny parallel regions crawl when the cores are shared."""
    n = g.ncells
    a = np.zeros((n, n))
    e = np.zeros(g.shape)
    out = np.zeros(g.shape)
    partial = np.zeros(g.nz)
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        for c in range(n):
            e.flat[c] = 1.0
            laplacian_apply_bc(e, out, *g.codes, partial)
            a[:, c] = out.ravel()
            e.flat[c] = 0.0
    finally:
        numba.set_num_threads(before)
    return a


# ---------------------------------------------------------------- kernels


@pytest.mark.parametrize("sides, top", KINDS, ids=KIND_IDS)
@pytest.mark.parametrize("shape", [(5, 4, 6), (1, 3, 2), (4, 1, 3), (3, 2, 2)])
def test_neighbour_sums_and_residual_match_the_operator(shape, sides, top):
    g = MacGrid(*shape, sides=sides, top=top)
    rng = np.random.default_rng(1)
    x, b = rng.standard_normal(g.shape), rng.standard_normal(g.shape)
    bx, by, bt = g.codes
    ax = np.zeros(g.shape)
    laplacian_apply_bc(x, ax, bx, by, bt, np.zeros(g.nz))
    d = np.zeros(g.shape)
    laplacian_diagonal_bc(d, bx, by, bt)
    nb = np.zeros(g.shape)
    for k in range(g.nz):
        for j in range(g.ny):
            neighbour_row(x, nb, k, j, bx, by, bt)
            for i in range(g.nx):
                assert neighbour_cell(x, k, j, i, bx, by, bt) == pytest.approx(nb[k, j, i], abs=1e-14)
    np.testing.assert_allclose(d * x - nb, ax, rtol=0, atol=1e-13)
    r = np.zeros(g.shape)
    rr = residual_bc(b, x, r, bx, by, bt, np.zeros(g.nz))
    np.testing.assert_allclose(r, b - ax, rtol=0, atol=1e-13)
    assert rr == pytest.approx(float(np.sum((b - ax) ** 2)), rel=1e-13)
    # the Kronecker assembly used for mgpcg's coarsest level is the same operator
    np.testing.assert_array_equal(dense_matrix(grid_axes(g)), dense_by_columns(g))


@pytest.mark.parametrize("lo, hi", [(WALL, WALL), (PERIODIC, PERIODIC), (OPEN, OPEN), (WALL, OPEN)])
@pytest.mark.parametrize("n", [1, 2, 3, 8, 13])
def test_axis_eigenvalues_closed_forms(n, lo, hi):
    np.testing.assert_allclose(
        axis_eigenvalues(n, lo, hi), np.linalg.eigvalsh(axis_matrix(n, lo, hi)), rtol=0, atol=1e-12
    )


@pytest.mark.parametrize("sides, top", KINDS, ids=KIND_IDS)
def test_smallest_eigenvalue_and_optimal_omega(sides, top):
    g = MacGrid(6, 5, 7, sides=sides, top=top)
    eig = np.linalg.eigvalsh(dense_by_columns(g))
    lam = eig[1] if g.closed else eig[0]
    if g.closed:
        assert abs(eig[0]) < 1e-12
    assert smallest_eigenvalue(g) == pytest.approx(lam, rel=1e-10)
    rho = 1.0 - lam / 6.0
    assert optimal_omega(g) == pytest.approx(2.0 / (1.0 + np.sqrt(1.0 - rho**2)), rel=1e-12)


def test_optimal_omega_value_and_benefit():
    g = MacGrid(64, 64, 64)
    assert optimal_omega(g) == pytest.approx(2.0 / (1.0 + np.sqrt(1.0 - (1.0 - 4 * np.sin(np.pi / 258) ** 2 / 6) ** 2)))
    assert 1.97 < optimal_omega(g) < 1.975
    g = MacGrid(16, 16, 16)
    u0, v0, w0 = random_velocity(g, 2)
    its = {}
    for om in (None, 1.0, 1.8):
        st = solver("sor", tol=1e-8, omega=om).project(g, u0.copy(), v0.copy(), w0.copy(), 0.1, 1.0, g.zeros())
        assert st.converged
        its[om] = st.iterations
    print("\nsor sweeps to 1e-8 at 16^3 by omega:", its)
    assert its[None] < 0.6 * its[1.8] and its[None] < 0.1 * its[1.0]


SHAPES_MG = [(8, 12, 16), (4, 8, 8), (6, 10, 14), (2, 4, 4)]


@pytest.mark.parametrize("sides, top", KINDS, ids=KIND_IDS)
@pytest.mark.parametrize("shape", SHAPES_MG)
def test_restriction_is_the_scaled_transpose_of_prolongation(shape, sides, top):
    g = MacGrid(shape[2], shape[1], shape[0], sides=sides, top=top)
    fine = g.shape
    coarse = tuple(n // 2 for n in fine)
    rng = np.random.default_rng(3)
    bx, by, bt = g.codes
    t1 = np.zeros((fine[0], fine[1], coarse[2]))
    t2 = np.zeros((fine[0], coarse[1], coarse[2]))
    # build P column by column, P^T by columns of restrict; compare
    nf, nc = int(np.prod(fine)), int(np.prod(coarse))
    p_mat = np.zeros((nf, nc))
    e = np.zeros(coarse)
    for c in range(nc):
        e.flat[c] = 1.0
        x = np.zeros(fine)
        prolong_add(e, x, t1, t2, bx, by, bt)
        p_mat[:, c] = x.ravel()
        e.flat[c] = 0.0
    r = rng.standard_normal(fine)
    out = np.zeros(coarse)
    restrict(r, out, t1, t2, 0.5, bx, by, bt)
    np.testing.assert_allclose(out.ravel(), 0.5 * p_mat.T @ r.ravel(), rtol=0, atol=1e-13)

    # trilinear, per axis 3/4 parent + 1/4 neighbour: P keeps constants except next to an open
    # side or top, where the neighbour is the ghost 0
    def ends(n, lo_open, hi_open):
        f = np.ones(n)
        f[0] *= 0.75 if lo_open else 1.0
        f[-1] *= 0.75 if hi_open else 1.0
        return f

    side_open = sides == "open"
    expected = (
        ends(fine[0], False, top == "open")[:, None, None]
        * ends(fine[1], side_open, side_open)[None, :, None]
        * ends(fine[2], side_open, side_open)[None, None, :]
    )
    np.testing.assert_allclose(p_mat.sum(axis=1).reshape(fine), expected, rtol=0, atol=1e-14)
    assert np.count_nonzero(p_mat, axis=1).max() <= 8
    # x += P e adds
    x0 = rng.standard_normal(fine)
    x = x0.copy()
    e = rng.standard_normal(coarse)
    prolong_add(e, x, t1, t2, bx, by, bt)
    np.testing.assert_allclose(x, x0 + (p_mat @ e.ravel()).reshape(fine), atol=1e-13)


def test_level_shapes():
    assert level_shapes((64, 64, 64)) == [(64,) * 3, (32,) * 3, (16,) * 3, (8,) * 3, (4,) * 3, (2,) * 3]
    assert level_shapes((40, 32, 48)) == [(40, 32, 48), (20, 16, 24), (10, 8, 12), (5, 4, 6)]
    assert level_shapes((33, 32, 32)) == [(33, 32, 32)]
    assert level_shapes((4, 2, 8)) == [(4, 2, 8)]  # halving would leave an axis of 1


@pytest.mark.parametrize("sides, top", KINDS, ids=KIND_IDS)
@pytest.mark.parametrize("shape", [(16, 8, 12), (10, 12, 14), (7, 9, 11), (5, 3, 4)])
def test_vcycle_is_a_symmetric_positive_definite_preconditioner(shape, sides, top):
    """(16, 8, 12): 3 levels; (10, 12, 14): 2 levels with a dense coarsest; (7, 9, 11): one level
    of 693 cells, smoothed (odd periodic sides wrap a colour onto itself); (5, 3, 4): dense only."""
    g = MacGrid(shape[2], shape[1], shape[0], sides=sides, top=top)
    ws = MgpcgWorkspace(g)
    params = MgpcgParams()
    rng = np.random.default_rng(4)
    vecs = [rng.standard_normal(g.shape) for _ in range(3)]
    if g.closed:
        vecs = [a - a.mean() for a in vecs]
    zs = []
    for a in vecs:
        z = np.zeros(g.shape)
        rz = ws.apply_preconditioner(a, z, params)
        assert rz == pytest.approx(float(np.vdot(a, z)), rel=1e-12) and rz > 0.0
        zs.append(z)
    for i in range(3):
        for j in range(i):
            lhs, rhs = float(np.vdot(zs[i], vecs[j])), float(np.vdot(vecs[i], zs[j]))
            assert abs(lhs - rhs) <= 1e-12 * np.sqrt(np.vdot(zs[i], vecs[i]) * np.vdot(zs[j], vecs[j]))
    # linear: M^-1 (a + 2 c) = M^-1 a + 2 M^-1 c
    z = np.zeros(g.shape)
    ws.apply_preconditioner(vecs[0] + 2.0 * vecs[1], z, params)
    np.testing.assert_allclose(z, zs[0] + 2.0 * zs[1], rtol=0, atol=1e-12 * np.abs(z).max())
    if ws.dense and ws.nlev == 1:  # a dense-only hierarchy is the exact (pseudo-)inverse
        a = dense_by_columns(g)
        np.testing.assert_allclose((a @ zs[0].ravel()).reshape(g.shape), vecs[0], atol=1e-10)


# ---------------------------------------------------------------- the projection


@pytest.mark.parametrize("sides, top", KINDS, ids=KIND_IDS)
@pytest.mark.parametrize("name", NEW)
def test_projection_leaves_divergence_below_tolerance(name, sides, top):
    g = MacGrid(10, 8, 12, h=0.5, sides=sides, top=top)
    u, v, w = random_velocity(g, 5)
    enforce_boundaries(u, v, w, *g.codes)
    before = outflow(g, u, v, w)
    if g.closed:
        assert abs(before.sum()) < 1e-10  # a closed box has no net outflow
    tol = 1e-8
    p = g.zeros()
    st = solver(name, tol=tol).project(g, u, v, w, 0.1, 2.0, p)
    assert st.converged and 0 < st.iterations and st.residual <= tol and st.seconds > 0
    after = outflow(g, u, v, w)
    ratio = np.linalg.norm(after) / np.linalg.norm(before - (before.mean() if g.closed else 0.0))
    assert ratio == pytest.approx(st.residual, rel=1e-3, abs=1e-13)  # the reported residual is the true one
    assert divergence_max(u, v, w, 1.0 / g.h) <= 30 * tol * np.abs(before).max() / g.h
    # the boundary faces obey the kinds
    if sides == "wall":
        assert not u[:, :, 0].any() and not u[:, :, -1].any() and not v[:, 0].any() and not v[:, -1].any()
    elif sides == "periodic":
        np.testing.assert_array_equal(u[:, :, -1], u[:, :, 0])
        np.testing.assert_array_equal(v[:, -1], v[:, 0])
    else:
        assert np.abs(u[:, :, 0]).max() > 0 and np.abs(v[:, -1]).max() > 0
    assert not w[0].any()
    assert (not w[-1].any()) if top == "wall" else np.abs(w[-1]).max() > 0
    if g.closed:
        assert abs(p.mean()) < 1e-12 * np.abs(p).max()


@pytest.mark.parametrize("name", NEW)
def test_dt_zero_and_zero_divergence_change_nothing(name):
    for sides, top in KINDS:
        g = MacGrid(6, 5, 7, sides=sides, top=top)
        u, v, w = random_velocity(g, 6)
        ref = [a.copy() for a in (u, v, w)]
        p = np.ones(g.shape)
        st = solver(name).project(g, u, v, w, 0.0, 1.0, p)
        assert st.iterations == 0 and st.residual == 0.0 and st.converged
        for a, b in zip((u, v, w), ref):
            np.testing.assert_array_equal(a, b)
        assert (p == 1.0).all()
        # a uniform flow along a periodic axis, or none at all, is divergence free: p = 0
        u, v, w = g.zeros("u"), g.zeros("v"), g.zeros("w")
        if sides == "periodic":
            u[...] = 0.7
        st = solver(name).project(g, u, v, w, 0.1, 1.0, p)
        assert st.iterations == 0 and st.residual == 0.0 and st.converged and not p.any()
        assert (u == (0.7 if sides == "periodic" else 0.0)).all() and not v.any() and not w.any()


@pytest.mark.parametrize("name", NEW)
def test_thread_count_does_not_change_results(name):
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("needs at least 2 numba threads")
    # above SERIAL_CELLS, so that the parallel drivers run; jacobi and sor stop at the cap
    grids = [
        MacGrid(20, 18, 22, h=0.5),
        MacGrid(21, 17, 24, sides="periodic", top="wall"),
        MacGrid(24, 24, 24, sides="open"),
    ]
    before = numba.get_num_threads()
    try:
        for g in grids:
            u0, v0, w0 = random_velocity(g, 7)
            results = []
            for nthreads in (1, 2):
                numba.set_num_threads(nthreads)
                u, v, w, p = u0.copy(), v0.copy(), w0.copy(), g.zeros()
                st = solver(name, tol=1e-9, max_iter=100).project(g, u, v, w, 0.1, 1.3, p)
                results.append((u, v, w, p, st.iterations, st.residual))
            one, two = results
            for a, b in zip(one[:4], two[:4]):
                np.testing.assert_array_equal(a, b)
            assert one[4:] == two[4:]
    finally:
        numba.set_num_threads(before)


@pytest.mark.parametrize("sides, top", KINDS, ids=KIND_IDS)
def test_serial_and_parallel_drivers_agree_bitwise(sides, top):
    from steamlab.kernels import mac
    from steamlab.pressure import jacobi as jm
    from steamlab.pressure import mgpcg as mm
    from steamlab.pressure import sor as sm

    g = MacGrid(9, 7, 10, sides=sides, top=top)
    bx, by, bt = g.codes
    rng = np.random.default_rng(17)
    x, b = rng.standard_normal(g.shape), rng.standard_normal(g.shape)
    d = np.zeros(g.shape)
    laplacian_diagonal_bc(d, bx, by, bt)
    pair = []
    serial = (mac._residual_ser, jm._jacobi_ser, sm._colour_ser)
    parallel = (mac._residual_par, jm._jacobi_par, sm._colour_par)
    for res, jac, col in (serial, parallel):
        r, y, z, part = np.zeros(g.shape), np.zeros(g.shape), x.copy(), np.zeros(g.nz)
        res(b, x, r, bx, by, bt, part)
        p1 = part.copy()
        jac(x, y, b, 0.9, bx, by, bt, part, True)
        col(z, b, d, 1.0 / d, 1.7, bx, by, bt, 0, False)
        col(z, b, d, 1.0 / d, 1.7, bx, by, bt, 1, True)
        pair.append((r, p1, y, part.copy(), z))
    for a, c in zip(*pair):
        np.testing.assert_array_equal(a, c)
    g = MacGrid(8, 6, 10, sides=sides, top=top)
    fine, coarse = g.shape, (5, 3, 4)
    r = rng.standard_normal(fine)
    e = rng.standard_normal(coarse)
    outs = []
    for rs, ps in ((mm._restrict_ser, mm._prolong_ser), (mm._restrict_par, mm._prolong_par)):
        t1, t2 = np.zeros((10, 6, 4)), np.zeros((10, 3, 4))
        out, xf = np.zeros(coarse), r.copy()
        rs(r, out, t1, t2, 0.5, bx, by, bt)
        ps(e, xf, t1, t2, bx, by, bt)
        outs.append((out, xf))
    for a, c in zip(*outs):
        np.testing.assert_array_equal(a, c)


@pytest.mark.parametrize("sides, top", KINDS, ids=KIND_IDS)
@pytest.mark.parametrize("name", NEW)
def test_agrees_with_the_exact_solver(name, sides, top):
    g = MacGrid(10, 8, 12, h=0.5, sides=sides, top=top)
    u0, v0, w0 = random_velocity(g, 8)
    enforce_boundaries(u0, v0, w0, *g.codes)
    ref = [a.copy() for a in (u0, v0, w0)] + [g.zeros()]
    build("pressure", {"name": "fft"}, grid=g).project(g, *ref[:3], 0.1, 1.0, ref[3])
    u, v, w, p = u0.copy(), v0.copy(), w0.copy(), g.zeros()
    tol = 1e-10
    st = solver(name, tol=tol).project(g, u, v, w, 0.1, 1.0, p)
    assert st.converged
    # ||p - p_exact|| <= ||A^-1|| ||r|| = tol ||b|| / lambda_min
    lam = smallest_eigenvalue(g)
    b_norm = np.linalg.norm(outflow(g, u0, v0, w0)) * g.h * 1.0 / 0.1  # b = -(h rho / dt) outflow
    bound = tol * b_norm / lam
    assert np.linalg.norm(p - ref[3]) <= 1.01 * bound + 1e-12
    assert np.abs(p - ref[3]).max() <= 1e-6 * np.abs(ref[3]).max()
    for a, b in zip((u, v, w), ref[:3]):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6 * np.abs(b).max())


def test_agrees_with_iccg_on_the_default_box():
    g = MacGrid(8, 6, 10)
    u0, v0, w0 = random_velocity(g, 9)
    ref = [a.copy() for a in (u0, v0, w0)] + [g.zeros()]
    build("pressure", {"name": "iccg", "tol": 1e-10, "max_iter": 5000}).project(g, *ref[:3], 0.1, 1.0, ref[3])
    for name in NEW:
        u, v, w, p = u0.copy(), v0.copy(), w0.copy(), g.zeros()
        assert solver(name, tol=1e-10).project(g, u, v, w, 0.1, 1.0, p).converged
        np.testing.assert_allclose(p, ref[3], rtol=0, atol=1e-7 * np.abs(ref[3]).max())
        np.testing.assert_allclose(w, ref[2], rtol=0, atol=1e-7 * np.abs(ref[2]).max())


@pytest.mark.parametrize("name", NEW)
def test_iteration_cap_warm_start_float32_and_grid_change(name):
    g = MacGrid(12, 10, 14, h=0.5)
    u0, v0, w0 = random_velocity(g, 10)
    enforce_boundaries(u0, v0, w0, *g.codes)
    # the cap: not an error, converged=False, the true residual reported
    u, v, w, p = u0.copy(), v0.copy(), w0.copy(), g.zeros()
    b = -g.h * 1.0 / 0.1 * outflow(g, u0, v0, w0)
    st = solver(name, tol=1e-12, max_iter=3).project(g, u, v, w, 0.1, 1.0, p)
    assert st.iterations == 3 and not st.converged and st.residual > 1e-12
    r = np.zeros(g.shape)
    true = np.sqrt(residual_bc(b, p, r, *g.codes, np.zeros(g.nz))) / np.linalg.norm(b)
    assert st.residual == pytest.approx(true, rel=1e-9)
    # warm start: solving again from the answer takes (almost) nothing; without, from scratch
    s = build("pressure", {"name": name, "tol": 1e-6, "max_iter": 10**6}, grid=g)
    p = g.zeros()
    cold = s.project(g, u0.copy(), v0.copy(), w0.copy(), 0.1, 1.0, p)
    warm = s.project(g, u0.copy(), v0.copy(), w0.copy(), 0.1, 1.0, p)
    assert cold.converged and warm.converged and warm.iterations <= max(1, cold.iterations // 10)
    p_bad = np.full(g.shape, 1e9)  # a warm start worse than 0 is dropped
    st = s.project(g, u0.copy(), v0.copy(), w0.copy(), 0.1, 1.0, p_bad)
    assert st.converged and st.iterations <= cold.iterations + 10
    # float32 fields
    u, v, w = random_velocity(g, 11, np.float32)
    p32 = g.zeros(dtype=np.float32)
    st = s.project(g, u, v, w, 0.1, 1.0, p32)
    assert st.converged and p32.dtype == np.float32 and np.abs(p32).max() > 0
    # another grid: the workspace follows
    g2 = MacGrid(6, 5, 4, sides="periodic", top="wall")
    u2, v2, w2 = random_velocity(g2, 12)
    st = s.project(g2, u2, v2, w2, 0.1, 1.0, g2.zeros())
    assert st.converged and divergence_max(u2, v2, w2, 1.0) < 3e-5


def test_jacobi_results_do_not_depend_on_check_every():
    g = MacGrid(10, 8, 12)
    u0, v0, w0 = random_velocity(g, 13)
    ps = []
    for every in (1, 7, 500):
        p = g.zeros()
        st = solver("jacobi", tol=1e-14, max_iter=300, check_every=every).project(
            g, u0.copy(), v0.copy(), w0.copy(), 0.1, 1.0, p
        )
        assert st.iterations == 300 and not st.converged
        ps.append((p, st.residual))
    for p, res in ps[1:]:
        np.testing.assert_array_equal(p, ps[0][0])
        assert res == ps[0][1]


def test_project_allocates_nothing():
    g = MacGrid(32, 32, 32)
    for name in NEW:
        s = build("pressure", {"name": name, "tol": 1e-6, "max_iter": 200}, grid=g)
        u, v, w = random_velocity(g, 14)
        p = g.zeros()
        s.project(g, u, v, w, 0.1, 1.0, p)  # compiled, workspace made
        u, v, w = random_velocity(g, 15)
        tracemalloc.start()
        s.project(g, u, v, w, 0.1, 1.0, p)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        assert peak < 16_000, (name, peak)  # one cell array is 262 kB


@pytest.mark.parametrize("name", NEW)
def test_params_validation_and_registration(name):
    cls = info("pressure", name).cls
    assert cls.plugin_kind == "pressure" and cls.plugin_name == name
    assert capabilities(cls).sides == ("wall", "periodic", "open") and capabilities(cls).tops == ("open", "wall")
    defaults = {f.name: f.default for f in dataclasses.fields(info("pressure", name).params)}
    assert defaults["tol"] == 1e-6 and defaults["warm_start"] is True
    bad = [
        ("tol", 0.0, "pressure.tol"),
        ("tol", float("nan"), "pressure.tol"),
        ("max_iter", 0, "pressure.max_iter"),
        ("max_iter", 2.5, "pressure.max_iter"),
        ("warm_start", "yes", "pressure.warm_start"),
    ]
    bad += {
        "jacobi": [
            ("omega", 0.0, "pressure.omega"),
            ("omega", 1.5, "pressure.omega"),
            ("check_every", 0, "pressure.check_every"),
        ],
        "sor": [
            ("omega", 2.0, "pressure.omega"),
            ("omega", -0.1, "pressure.omega"),
            ("check_every", 0, "pressure.check_every"),
        ],
        "mgpcg": [("smoothing", 0, "pressure.smoothing"), ("coarse_sweeps", 0, "pressure.coarse_sweeps")],
    }[name]
    for key, value, match in bad:
        with pytest.raises(ValueError, match=match):
            build("pressure", {"name": name, key: value})
    g = MacGrid(6, 5, 4)
    s = build("pressure", {"name": name})
    args = [g.zeros("u"), g.zeros("v"), g.zeros("w")]
    with pytest.raises(ValueError, match="dt"):
        s.project(g, *args, -0.1, 1.0, g.zeros())
    with pytest.raises(ValueError, match="dt"):
        s.project(g, *args, float("inf"), 1.0, g.zeros())
    with pytest.raises(ValueError, match="rho"):
        s.project(g, *args, 0.1, 0.0, g.zeros())
    with pytest.raises(ValueError, match="p has shape"):
        s.project(g, *args, 0.1, 1.0, np.zeros((3, 3, 3)))
    with pytest.raises(ValueError, match="u has shape"):
        s.project(g, g.zeros("v"), g.zeros("v"), g.zeros("w"), 0.1, 1.0, g.zeros())


def test_sor_user_omega_is_used():
    g = MacGrid(8, 8, 8)
    assert SorSolver(SorParams(omega=1.3), grid=g).omega(g) == 1.3
    assert SorSolver(SorParams(), grid=g).omega(g) == pytest.approx(optimal_omega(g))
    assert isinstance(JacobiSolver(JacobiParams()), JacobiSolver)
    assert MgpcgSolver(MgpcgParams(), grid=g).levels(g) == [(8, 8, 8), (4, 4, 4), (2, 2, 2)]


# ---------------------------------------------------------------- 64^3 and iteration growth


def random_projection(name, n, tol=1e-8, **kw):
    g = MacGrid(n, n, n)
    u, v, w = random_velocity(g, 16)
    s = build("pressure", {"name": name, "tol": tol, "warm_start": False, "max_iter": 10**6, **kw}, grid=g)
    t0 = time.perf_counter()
    st = s.project(g, u, v, w, 0.1, 1.0, g.zeros())
    return st, time.perf_counter() - t0


@pytest.mark.parametrize("name", ["sor", "mgpcg"])
def test_reaches_1e8_at_64_cubed(name):
    st, secs = random_projection(name, 64)
    print(f"\npressure={name} at 64^3 to 1e-8: {st.iterations} iterations, {secs:.2f} s")
    assert st.converged and st.residual <= 1e-8


def test_jacobi_reaches_1e8_at_64_cubed():
    """About 52,000 sweeps: 22 s on one thread of this machine (its weak point, see the module
    docstring of steamlab.pressure.jacobi)."""
    st, secs = random_projection("jacobi", 64)
    print(f"\npressure=jacobi at 64^3 to 1e-8: {st.iterations} sweeps, {secs:.1f} s")
    assert st.converged and st.residual <= 1e-8


def test_mgpcg_iterations_stay_flat_where_iccg_grows():
    its = {n: random_projection("mgpcg", n)[0].iterations for n in (32, 64, 128)}
    ic = {n: random_projection("iccg", n)[0].iterations for n in (32, 64)}
    print(f"\niterations to 1e-8: mgpcg {its}, iccg {ic}")
    assert max(its.values()) / min(its.values()) <= 1.5
    assert max(its.values()) <= 15
    assert ic[64] / ic[32] > 1.6 and its[64] / its[32] < 1.2
