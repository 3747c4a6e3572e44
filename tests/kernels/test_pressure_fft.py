"""The exact solver pressure=fft against the iterative ICCG and the algebra it rests on."""

from __future__ import annotations

import types

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.kernels.mac import divergence_max
from steamlab.pressure.fft import FftParams, FftSolver
from steamlab.pressure.iccg import IccgParams, IccgSolver


@pytest.mark.parametrize("shape", [(7, 5, 9), (16, 12, 20), (1, 4, 3), (6, 1, 2)])
@pytest.mark.parametrize("rho", [1.0, 5.0])
def test_fft_matches_iccg_and_leaves_round_off_divergence(shape, rho):
    g = MacGrid(*shape)
    rng = np.random.default_rng(sum(shape))
    u, v, w = (rng.standard_normal(g.zeros(loc).shape) for loc in "uvw")
    u2, v2, w2 = u.copy(), v.copy(), w.copy()
    p, p2 = np.zeros(g.shape), np.zeros(g.shape)
    s = FftSolver(FftParams(), grid=g).project(g, u, v, w, 0.1, rho, p)
    s2 = IccgSolver(IccgParams(tol=1e-13, max_iter=10000), grid=g).project(g, u2, v2, w2, 0.1, rho, p2)
    assert s.converged and s.iterations == 1 and s.residual < 1e-12
    assert s2.converged
    np.testing.assert_allclose(p, p2, rtol=0, atol=1e-9 * np.abs(p2).max())
    for a, b in zip((u, v, w), (u2, v2, w2)):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(b).max())
    assert divergence_max(u, v, w, 1.0) < 1e-12 * max(1.0, np.abs(u).max())


def test_fft_refuses_other_boundaries_clearly():
    fake = types.SimpleNamespace(sides="slip", top="open", nx=4, ny=4, nz=4)
    with pytest.raises(
        ValueError, match="pressure=fft has no transform.*sides=.slip.*handles sides wall, periodic, open"
    ):
        FftSolver(FftParams(), grid=fake)


def _operator_1d(n, code):
    """The 1D part of A along a horizontal axis of n cells, built cell by cell from the side kind."""
    a = np.zeros((n, n))
    for i in range(n):
        for nb in (i - 1, i + 1):
            if 0 <= nb < n:
                a[i, i] += 1.0
                a[i, nb] -= 1.0
            elif code == 1:  # periodic: the cell on the far side
                a[i, i] += 1.0
                a[i, nb % n] -= 1.0
            elif code == 2:  # open: the p = 0 ghost
                a[i, i] += 1.0
    return a


def _dense(n, code):
    """The unnormalised transform as a matrix from its textbook definition (rows = modes)."""
    m, i = np.arange(n)[:, None], np.arange(n)[None, :]
    if code == 0:  # DCT-II
        return 2.0 * np.cos(np.pi * m * (i + 0.5) / n)
    if code == 2:  # DST-I
        return 2.0 * np.sin(np.pi * (m + 1) * (i + 1) / (n + 1))
    rows = [np.ones(n)]  # FFTPACK half-complex: 1, then cos and -sin of each wave number
    for k in range(1, n // 2 + 1):
        rows.append(np.cos(2 * np.pi * k * np.arange(n) / n))
        if 2 * k != n:
            rows.append(-np.sin(2 * np.pi * k * np.arange(n) / n))
    return np.array(rows)


@pytest.mark.parametrize("code", [0, 1, 2])
@pytest.mark.parametrize("n", [1, 2, 5, 8, 9])
def test_fast_transform_is_the_textbook_one_and_diagonalises_the_1d_operator(code, n):
    """transform_axis is the dense textbook transform; it diagonalises the side kind's 1D operator
    with axis_eigenvalues as the diagonal, and its inverse undoes it."""
    from steamlab.pressure.fft import axis_eigenvalues, transform_axis

    eye = np.eye(n)
    t, back = np.zeros((n, n)), np.zeros((n, n))
    transform_axis(eye, t, 0, code, False)  # column i = the transform of e_i
    transform_axis(t, back, 0, code, True)
    np.testing.assert_allclose(t, _dense(n, code), atol=1e-12)
    np.testing.assert_allclose(back, eye, atol=1e-13)
    t_inv = np.zeros((n, n))
    transform_axis(eye, t_inv, 0, code, True)
    np.testing.assert_allclose(t @ _operator_1d(n, code) @ t_inv, np.diag(axis_eigenvalues(n, code)), atol=1e-12)


@pytest.mark.parametrize("sides", ["wall", "periodic", "open"])
def test_workspace_transform_acts_per_axis_and_inverts(sides):
    """The 3D transform is the 1D one along x, then along y, on every layer; the inverse undoes it."""
    from steamlab.pressure.fft import transform_axis

    g = MacGrid(7, 5, 4, sides=sides)
    ws = FftSolver(FftParams(), grid=g).workspace(g)
    a = np.random.default_rng(3).standard_normal(g.shape)
    out, back = np.zeros(g.shape), np.zeros(g.shape)
    ws.transform(a, out, False)
    tx = np.zeros((g.nx, g.nx))
    transform_axis(np.eye(g.nx), tx, 0, g.codes[0], False)
    ty = np.zeros((g.ny, g.ny))
    transform_axis(np.eye(g.ny), ty, 0, g.codes[1], False)
    np.testing.assert_allclose(out, np.einsum("mj,ni,kji->kmn", ty, tx, a), atol=1e-12)
    ws.transform(out, back, True)
    np.testing.assert_allclose(back, a, atol=1e-13)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_fft_solves_into_a_pressure_of_either_precision(dtype):
    """A float32 pressure receives the float64 solution rounded, and the residual stays round-off."""
    g = MacGrid(6, 5, 7, sides="periodic", top="open")
    rng = np.random.default_rng(5)
    u, v, w = (rng.standard_normal(g.zeros(loc).shape) for loc in "uvw")
    p = np.zeros(g.shape, dtype)
    s = FftSolver(FftParams(), grid=g).project(g, u, v, w, 0.1, 1.0, p)
    assert s.iterations == 1 and s.residual < 1e-12 and p.dtype == dtype
    assert divergence_max(u, v, w, 1.0) < 1e-5 * np.abs(u).max()
