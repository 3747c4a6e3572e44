"""diffusion=implicit against the heat kernel, the explicit scheme, and its own invariants."""

from __future__ import annotations

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.diffusion.explicit import Explicit, ExplicitParams
from steamlab.diffusion.implicit import Implicit, ImplicitParams

G = MacGrid(40, 36, 44)


def gaussian(sigma2, grid=G):
    z, y, x = np.meshgrid(grid.centres("z"), grid.centres("y"), grid.centres("x"), indexing="ij")
    c = np.array(grid.extent) / 2
    r2 = (x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2
    return np.exp(-r2 / (2 * sigma2)) / (2 * np.pi * sigma2) ** 1.5


def run(d, q, coeff, dt, steps):
    out = np.empty_like(q)
    for _ in range(steps):
        st = d.diffuse(G, q, coeff, dt, out)
        assert st.converged
        q, out = out, q
    return q


@pytest.mark.parametrize("theta, dt, n", [(1.0, 0.1, 100), (0.5, 0.5, 20)])
def test_matches_the_heat_kernel(theta, dt, n):
    D, s0 = 0.3, 9.0  # sigma = 3 cells: the 7-point stencil's own error stays under 1%
    q = run(Implicit(ImplicitParams(theta=theta, tol=1e-12), grid=G), gaussian(s0), D, dt, n)
    exact = gaussian(s0 + 2 * D * dt * n)
    assert np.abs(q - exact).max() < 0.02 * exact.max()
    assert abs(q.sum() - gaussian(s0).sum()) < 1e-9 * q.sum()


def test_crank_nicolson_is_second_order_in_time_backward_euler_first():
    D, s0, T = 0.3, 4.0, 6.0
    ref = run(Implicit(ImplicitParams(theta=0.5, tol=1e-13), grid=G), gaussian(s0), D, T / 96, 96)
    orders = {}
    for theta in (1.0, 0.5):
        e = [
            np.abs(run(Implicit(ImplicitParams(theta=theta, tol=1e-13), grid=G), gaussian(s0), D, T / n, n) - ref).max()
            for n in (6, 12)
        ]
        orders[theta] = np.log2(e[0] / e[1])
    assert 0.8 < orders[1.0] < 1.3 and 1.7 < orders[0.5] < 2.4, orders


def test_agrees_with_explicit_at_small_dt():
    D, dt = 0.2, 0.05
    a = run(Implicit(ImplicitParams(tol=1e-13), grid=G), gaussian(3.0), D, dt, 10)
    b = run(Explicit(ExplicitParams(), grid=G), gaussian(3.0), D, dt, 10)
    assert np.abs(a - b).max() < 5e-3 * b.max()  # both first order in time, errors of opposite sign


def test_unconditionally_stable_with_a_maximum_principle_and_variable_coefficient():
    rng = np.random.default_rng(1)
    q = rng.random(G.shape)
    coeff = 0.5 + rng.random(G.shape)  # D_v = D_0 T-like, varying by a factor 3
    dt = 100 * G.h**2 / (6 * coeff.max())  # 100 times the explicit limit
    d = Implicit(ImplicitParams(tol=1e-12, max_iter=2000), grid=G)
    out = np.empty_like(q)
    st = d.diffuse(G, q, coeff, dt, out)
    assert st.converged and st.iterations > 1
    assert q.min() - 1e-9 <= out.min() and out.max() <= q.max() + 1e-9
    assert abs(out.sum() - q.sum()) < 1e-8 * q.sum()


def test_dt0_and_zero_coefficient_copy_and_bad_theta_is_refused():
    q = np.random.default_rng(2).random(G.shape)
    out = np.empty_like(q)
    d = Implicit(ImplicitParams(), grid=G)
    assert d.diffuse(G, q, 0.3, 0.0, out).iterations == 0 and np.array_equal(out, q)
    assert d.diffuse(G, q, 0.0, 0.5, out).iterations == 0 and np.array_equal(out, q)
    with pytest.raises(ValueError, match="diffusion.theta"):
        Implicit(ImplicitParams(theta=0.2))
