"""Explicit (forward Euler) diffusion and diffusion=none, against independent answers."""

import math

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.diffusion.explicit import (
    DiffusionStabilityError,
    Explicit,
    ExplicitParams,
    _step_const,
    stability_limit,
)
from steamlab.diffusion.none import NoDiffusion, NoDiffusionParams


def gaussian(grid, sigma, centre=None):
    if centre is None:
        centre = [0.5 * e for e in grid.extent]
    z, y, x = np.meshgrid(grid.centres("z"), grid.centres("y"), grid.centres("x"), indexing="ij")
    r2 = (x - centre[0]) ** 2 + (y - centre[1]) ** 2 + (z - centre[2]) ** 2
    return np.exp(-r2 / (2.0 * sigma**2))


def axis_variances(grid, q):
    """Mass-weighted variance of q along x, y, z."""
    m = q.sum()
    out = []
    for axis, name in ((2, "x"), (1, "y"), (0, "z")):
        c = grid.centres(name)
        shape = [1, 1, 1]
        shape[axis] = -1
        c = c.reshape(shape)
        mean = (q * c).sum() / m
        out.append((q * (c - mean) ** 2).sum() / m)
    return np.array(out)


def numpy_twin_step(q, coeff, dt, h):
    """Flux-form forward Euler with face coefficients = mean of the two cells, no boundary flux."""
    out = q.copy()
    for axis in range(3):
        lo = [slice(None)] * 3
        hi = [slice(None)] * 3
        lo[axis] = slice(None, -1)
        hi[axis] = slice(1, None)
        lo, hi = tuple(lo), tuple(hi)
        flux = 0.5 * (coeff[lo] + coeff[hi]) * (q[hi] - q[lo]) / h  # from lo to hi, per unit area
        out[lo] += dt / h * flux
        out[hi] -= dt / h * flux
    return out


def explicit(**kw):
    return Explicit(ExplicitParams(**kw))


def test_gaussian_variance_grows_by_2_D_dt_per_step_and_mass_is_conserved():
    grid = MacGrid(48, 40, 44, h=0.5)
    q = gaussian(grid, sigma=2 * grid.h)
    D, dt = 0.3, 0.1  # dt_lim = 0.25 / 1.8 = 0.139: one sub-step
    diff = explicit()
    out = np.empty_like(q)
    mass0 = q.sum()
    var = axis_variances(grid, q)
    for _ in range(5):
        stats = diff.diffuse(grid, q, D, dt, out)
        assert stats.iterations == 1 and stats.converged
        new = axis_variances(grid, out)
        np.testing.assert_allclose(new - var, 2 * D * dt, rtol=1e-9)
        assert out.sum() == pytest.approx(mass0, rel=1e-13)
        var = new
        q, out = out, q


def test_constant_array_coefficient_equals_the_float_path_bit_for_bit():
    grid = MacGrid(20, 18, 16, h=0.25)
    rng = np.random.default_rng(0)
    q = rng.random(grid.shape)
    D = 0.07
    dt = 2.2 * stability_limit(grid.h, D)  # 3 sub-steps: exercises the ping-pong
    a, b = np.empty_like(q), np.empty_like(q)
    sa = explicit().diffuse(grid, q, D, dt, a)
    sb = explicit().diffuse(grid, q, np.full(grid.shape, D), dt, b)
    assert sa.iterations == sb.iterations == 3
    assert np.array_equal(a, b)


def test_variable_coefficient_matches_numpy_twin_and_conserves_mass():
    grid = MacGrid(14, 12, 10, h=0.4)
    rng = np.random.default_rng(1)
    q = rng.random(grid.shape)
    coeff = 0.05 + 0.1 * rng.random(grid.shape)
    dt = 0.5 * stability_limit(grid.h, coeff.max())
    out = np.empty_like(q)
    stats = explicit().diffuse(grid, q, coeff, dt, out)
    assert stats.iterations == 1
    np.testing.assert_allclose(out, numpy_twin_step(q, coeff, dt, grid.h), rtol=0, atol=1e-14)
    assert out.sum() == pytest.approx(q.sum(), rel=1e-13)
    assert q.min() <= out.min() and out.max() <= q.max()


def test_matches_the_heat_kernel():
    grid = MacGrid(40, 40, 40, h=1.0)
    sigma0, D = 2.0, 1.0
    q = gaussian(grid, sigma0)
    dt = 0.15  # exactly safety * dt_lim = 0.9 / 6: one sub-step (round-off must not make it two)
    diff = explicit()
    out = np.empty_like(q)
    steps = 20
    for _ in range(steps):
        assert diff.diffuse(grid, q, D, dt, out).iterations == 1
        q, out = out, q
    s2 = sigma0**2 + 2 * D * dt * steps
    exact = (sigma0**2 / s2) ** 1.5 * gaussian(grid, math.sqrt(s2))
    # truncation of the 7-point stencil (h = sigma0 / 2) and of forward Euler: the measured
    # max error is 2.6e-3, at the peak (exact 0.244, discrete 0.241, i.e. 1.1 %); the tolerance
    # 4e-3 is 1.6 % of the current peak, while a 10 % error in the variance gives 2.9e-2
    assert np.abs(q - exact).max() < 4e-3
    wrong = (sigma0**2 / (1.1 * s2)) ** 1.5 * gaussian(grid, math.sqrt(1.1 * s2))
    assert np.abs(q - wrong).max() > 1e-2


def test_substeps_above_the_limit_and_keep_the_maximum_principle():
    grid = MacGrid(16, 14, 12, h=0.5)
    rng = np.random.default_rng(2)
    q = rng.random(grid.shape)
    D = 0.2
    lim = stability_limit(grid.h, D)
    dt = 3.0 * lim
    assert math.ceil(dt / (0.9 * lim)) == 4  # 3 / 0.9 = 3.33
    diff = Explicit(ExplicitParams(substep=True), grid=grid)
    out = np.empty_like(q)
    stats = diff.diffuse(grid, q, D, dt, out)
    assert stats.iterations == 4
    assert q.min() <= out.min() and out.max() <= q.max()
    # the same as four steps of dt / 4
    ref, tmp = q.copy(), np.empty_like(q)
    for _ in range(4):
        assert diff.diffuse(grid, ref, D, dt / 4, tmp).iterations == 1
        ref, tmp = tmp, ref
    assert np.array_equal(out, ref)
    # one forward-Euler step of the whole dt (3x the limit) would create new extrema instead
    bad = np.empty_like(q)
    _step_const(q, D, dt / grid.h**2, bad)
    assert bad.min() < q.min() - 0.5 and bad.max() > q.max() + 0.5


def test_no_substepping_raises_naming_dt_and_the_limit():
    grid = MacGrid(8, 8, 8, h=0.5)
    q = np.zeros(grid.shape)
    D = 0.2
    lim = stability_limit(grid.h, D)
    dt = 3.0 * lim
    with pytest.raises(DiffusionStabilityError) as e:
        explicit(substep=False).diffuse(grid, q, D, dt, np.empty_like(q))
    msg = str(e.value)
    assert f"dt={dt:.6g}" in msg and f"{lim:.6g}" in msg and "D_max=0.2" in msg
    assert "diffusion.substep=true" in msg and "run.dt" in msg
    assert isinstance(e.value, ValueError)


def test_too_many_substeps_raises():
    grid = MacGrid(8, 8, 8, h=0.5)
    q = np.zeros(grid.shape)
    coeff = np.full(grid.shape, 0.1)
    coeff[3, 4, 5] = 0.4  # D_max is the array's maximum
    lim = stability_limit(grid.h, 0.4)
    with pytest.raises(DiffusionStabilityError) as e:
        explicit(max_substeps=10).diffuse(grid, q, coeff, 20 * lim, np.empty_like(q))
    msg = str(e.value)
    assert "diffusion.max_substeps=10" in msg and "D_max=0.4" in msg and f"{lim:.6g}" in msg


def test_zero_coefficient_or_zero_dt_copies_exactly():
    grid = MacGrid(9, 8, 7, h=0.3)
    rng = np.random.default_rng(3)
    q = rng.standard_normal(grid.shape)
    diff = explicit()
    for coeff, dt in ((0.0, 1.0), (np.zeros(grid.shape), 1.0), (0.5, 0.0), (np.full(grid.shape, 0.5), 0.0)):
        out = np.full_like(q, np.nan)
        stats = diff.diffuse(grid, q, coeff, dt, out)
        assert np.array_equal(out.view(np.uint64), q.view(np.uint64))
        assert stats.iterations == 0


def test_negative_coefficient_rejected():
    grid = MacGrid(4, 4, 4)
    q = np.zeros(grid.shape)
    coeff = np.ones(grid.shape)
    coeff[1, 2, 3] = -1.0
    with pytest.raises(ValueError):
        explicit().diffuse(grid, q, coeff, 0.01, np.empty_like(q))


def test_none_copies():
    grid = MacGrid(5, 4, 3)
    q = np.random.default_rng(4).random(grid.shape)
    out = np.empty_like(q)
    stats = NoDiffusion(NoDiffusionParams()).diffuse(grid, q, 3.0, 10.0, out)
    assert np.array_equal(out, q) and stats.iterations == 0
