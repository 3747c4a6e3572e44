"""The exact solver pressure=fft against the iterative ICCG and the algebra it rests on."""

from __future__ import annotations

import types

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.kernels.mac import divergence_max
from steamlab.pressure.fft import FftParams, FftSolver, cosine_matrix
from steamlab.pressure.iccg import IccgParams, IccgSolver


@pytest.mark.parametrize("n", [1, 2, 5, 16])
def test_cosine_matrix_is_orthonormal_and_diagonalises_the_neumann_operator(n):
    c = cosine_matrix(n)
    np.testing.assert_allclose(c @ c.T, np.eye(n), atol=1e-13)
    L = 2 * np.eye(n) - np.eye(n, k=1) - np.eye(n, k=-1)
    L[0, 0] = L[-1, -1] = 1.0 if n > 1 else 0.0
    lam = 4 * np.sin(np.pi * np.arange(n) / (2 * n)) ** 2
    np.testing.assert_allclose(c @ L @ c.T, np.diag(lam), atol=1e-12)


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


@pytest.mark.parametrize("code", [0, 1, 2])
@pytest.mark.parametrize("n", [1, 2, 5, 8])
def test_axis_transform_diagonalises_the_1d_operator(code, n):
    """T A1 T^T = diag(lam) and T T^T = I for the 1D operator of each side kind, built independently."""
    from steamlab.pressure.fft import axis_transform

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
    t, lam = axis_transform(n, code)
    np.testing.assert_allclose(t @ t.T, np.eye(n), atol=1e-13)
    np.testing.assert_allclose(t @ a @ t.T, np.diag(lam), atol=1e-12)


@pytest.mark.parametrize("sides", ["wall", "periodic", "open"])
def test_blas_transform_matches_the_loop_twin(sides):
    """The solver's BLAS transforms equal the plain numba loops (forward and inverse), and invert each other."""
    from steamlab.core.grid import MacGrid
    from steamlab.pressure.fft import transform_xy

    g = MacGrid(7, 5, 4, sides=sides)
    ws = FftSolver(FftParams(), grid=g).workspace(g)
    a = np.random.default_rng(3).standard_normal(g.shape)
    for inverse in (False, True):
        ref, out = np.zeros(g.shape), np.zeros(g.shape)
        transform_xy(a, ws.cx, ws.cy, np.zeros(g.shape), ref, inverse)
        ws.transform(a, out, inverse)
        np.testing.assert_allclose(out, ref, atol=1e-13)
    back = np.zeros(g.shape)
    ws.transform(out, back, False)
    np.testing.assert_allclose(back, a, atol=1e-13)
