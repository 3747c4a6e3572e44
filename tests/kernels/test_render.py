"""The ray caster (render=raycast): Beer-Lambert, the phase function, the light volume, splatting, determinism."""

import math

import numba
import numpy as np
import pytest
from scipy.integrate import quad

from steamlab.core.grid import MacGrid
from steamlab.core.state import Droplets
from steamlab.render.raycast import (
    Raycast,
    RaycastParams,
    henyey_greenstein,
    light_transmittance,
    march_ray,
    splat_droplets,
)

DARK = dict(light=[0.0, 0.0, 0.0], ambient=[0.0, 0.0, 0.0])


def display(x, exposure=1.0, gamma=2.2):
    """The documented display mapping, written out independently of the kernel."""
    x = np.asarray(x, dtype=np.float64)
    return np.floor(255.0 * (1.0 - np.exp(-exposure * x)) ** (1.0 / gamma) + 0.5).astype(np.uint8)


def slab(grid, axis, lo, hi, rho):
    """Density rho in the cell layers lo..hi (inclusive) normal to ``axis`` (0 = x, 1 = y, 2 = z), 0 elsewhere."""
    d = grid.zeros()
    index = [slice(None)] * 3
    index[2 - axis] = slice(lo, hi + 1)
    d[tuple(index)] = rho
    return d


def blob(grid, centre, radius, peak):
    """A Gaussian puff of density (centre and radius in grid length units)."""
    z, y, x = np.meshgrid(grid.centres("z"), grid.centres("y"), grid.centres("x"), indexing="ij")
    r2 = (x - centre[0]) ** 2 + (y - centre[1]) ** 2 + (z - centre[2]) ** 2
    return peak * np.exp(-r2 / (2.0 * radius**2))


@pytest.mark.parametrize("g", [0.0, 0.5, 0.85, -0.3])
def test_henyey_greenstein_is_normalised_with_mean_cosine_g(g):
    norm = 2.0 * math.pi * quad(lambda mu: henyey_greenstein(mu, g), -1.0, 1.0, epsabs=1e-12, limit=200)[0]
    mean = 2.0 * math.pi * quad(lambda mu: mu * henyey_greenstein(mu, g), -1.0, 1.0, epsabs=1e-12, limit=200)[0]
    assert norm == pytest.approx(1.0, abs=1e-4)
    assert mean == pytest.approx(g, abs=1e-4)


@pytest.mark.parametrize("rho", [0.05, 0.2])
@pytest.mark.parametrize("h", [1.0, 0.5])
def test_beer_lambert_single_ray_through_a_slab(rho, h):
    grid = MacGrid(8, 8, 16, h)
    layers = 4
    d = slab(grid, 2, 5, 5 + layers - 1, rho)
    sigma = 4.0
    bg = (0.3, 0.5, 0.7)
    zero3 = np.zeros(3)
    box = np.array([0.0, 8 * h, 0.0, 8 * h, 0.0, 16 * h])
    r, g, b, T = march_ray(
        d,
        np.ones(grid.shape),
        h,
        box,
        4.1 * h,
        3.7 * h,
        -1.0,
        0.0,
        0.0,
        1.0,
        np.array([0.0, 0.0, 1.0]),
        zero3,
        zero3,
        zero3,
        0.85,
        sigma,
        0.99,
        0.5,
        0.0,
        *bg,
    )
    expected = math.exp(-sigma * rho * layers * h)
    assert T == pytest.approx(expected, rel=1e-2)
    np.testing.assert_allclose([r, g, b], np.array(bg) * expected, rtol=1e-2)


@pytest.mark.parametrize("rho", [0.05, 0.2])
def test_beer_lambert_through_the_camera(rho):
    """A distant camera below the floor with a tiny field of view looks straight up through the slab."""
    grid = MacGrid(8, 8, 16)
    d = slab(grid, 2, 5, 8, rho)
    p = RaycastParams(
        width=3,
        height=3,
        camera=[0.5, 0.5, -30.0],
        target=[0.5, 0.5, 0.5],
        fov=0.5,
        step=0.5,
        min_transmittance=0.0,
        **DARK,
    )
    rc = Raycast(p, grid=grid)
    L = rc.render_linear(grid, d)
    expected = math.exp(-rc.extinction * rho * 4 * grid.h)
    assert rc.extinction == 4.0  # render.extinction null: the scene's default
    sky = np.array([np.array(p.background_top) * (1 - t) + np.array(p.background_bottom) * t for t in (0, 0.5, 1)])
    np.testing.assert_allclose(L, np.broadcast_to(sky[:, None, :] * expected, L.shape), rtol=1e-2)
    np.testing.assert_allclose(rc.transmittance, expected, rtol=1e-2)


def test_empty_domain_shows_only_sky_and_water():
    grid = MacGrid(12, 12, 12, 0.5)
    steam = grid.zeros()
    p = RaycastParams(width=80, height=64)
    a = Raycast(p, grid=grid).render(grid, steam).copy()
    b = Raycast(RaycastParams(width=80, height=64, extinction=0.5), grid=grid).render(grid, steam)
    assert a.shape == (64, 80, 3) and a.dtype == np.uint8
    assert np.array_equal(a, b)
    assert np.array_equal(a[0], np.broadcast_to(display(p.background_top), (80, 3)))
    t = np.arange(64)[:, None] / 63.0
    sky = display((1 - t) * np.array(p.background_top) + t * np.array(p.background_bottom))
    l = np.array(p.light_dir) / np.linalg.norm(p.light_dir)
    water = display(np.array(p.water) / math.pi * (np.array(p.light) * max(l[2], 0.0) + np.array(p.ambient) / 4))
    is_sky = (a == sky[:, None, :]).all(axis=2)
    is_water = (a == water).all(axis=2)
    assert (is_sky | is_water).all()
    assert is_water[48, 40] and is_water.sum() > 100  # the floor in front of the camera, below the centre
    assert is_sky[:, 0].all() and is_sky[32, 40]  # beside the domain; above the horizon, behind it


def plume(grid):
    rng = np.random.default_rng(3)
    d = blob(grid, (grid.nx / 2, grid.ny / 2, grid.nz / 3), 3.0, 0.6) * (1 + 0.5 * rng.random(grid.shape))
    d[d < 0.01] = 0.0
    return d


def test_same_input_same_pixels_for_any_thread_count():
    grid = MacGrid(20, 16, 24)
    d = plume(grid)
    rc = Raycast(RaycastParams(width=96, height=80), grid=grid)
    first = rc.render(grid, d).copy()
    assert np.array_equal(first, rc.render(grid, d))
    assert first.std() > 5  # something was drawn
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = rc.render(grid, d).copy()
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = rc.render(grid, d).copy()
    finally:
        numba.set_num_threads(threads)
    assert np.array_equal(one, first) and np.array_equal(two, first)


@pytest.mark.parametrize("side", [-1.0, 1.0])
def test_blob_is_brighter_on_the_side_of_the_light(side):
    """The default camera looks along +y with +x to the right: light_dir x < 0 lights the image's left."""
    grid = MacGrid(24, 24, 24)
    d = blob(grid, (12, 12, 12), 3.5, 1.0)
    p = RaycastParams(
        width=64,
        height=64,
        light_dir=[side, 0.0, 0.2],
        ambient=[0.0, 0.0, 0.0],
        background_top=[0.0, 0.0, 0.0],
        background_bottom=[0.0, 0.0, 0.0],
        water=[0.0, 0.0, 0.0],
    )
    rc = Raycast(p, grid=grid)
    L = rc.render_linear(grid, d)
    lum = L @ np.array([0.2126, 0.7152, 0.0722])
    rows, cols = np.nonzero(rc.transmittance < 0.5)
    assert rows.size > 50
    mid = cols.mean()
    left = lum[rows[cols < mid], cols[cols < mid]].mean()
    right = lum[rows[cols > mid], cols[cols > mid]].mean()
    lit, dark = (left, right) if side < 0 else (right, left)
    assert lit > 1.5 * dark


def test_light_volume_below_a_slab_lit_from_above():
    grid = MacGrid(6, 5, 12)
    sigma, rho = 4.0, 0.3
    d = slab(grid, 2, 4, 6, rho)
    T = np.empty(grid.shape)
    light_transmittance(d, grid.h, sigma, 0.0, 0.0, 1.0, T)
    np.testing.assert_allclose(T[:4], math.exp(-sigma * rho * 3 * grid.h), rtol=1e-9)
    assert np.all(T[7:] == 1.0)
    assert np.all(np.diff(T[3:8], axis=0) > 0)  # brightening up through the slab


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [-1.0, 1.0])
def test_light_volume_oblique_along_each_axis(axis, sign):
    """Slab normal to ``axis``, light tilted from that axis: the shadow is exp(-sigma rho thickness / |l_a|)."""
    grid = MacGrid(14, 13, 12, 0.5)
    sizes = (grid.nx, grid.ny, grid.nz)
    n = sizes[axis]
    lo, hi = n // 2 - 1, n // 2 + 1
    rho, sigma = 0.4, 3.0
    d = slab(grid, axis, lo, hi, rho)
    l = np.array([0.15, -0.1, 0.2])
    l[axis] = sign
    l /= np.linalg.norm(l)
    T = np.empty(grid.shape)
    light_transmittance(d, grid.h, sigma, *l, T)
    idx = np.meshgrid(*(np.arange(s) + 0.5 for s in grid.shape), indexing="ij")[::-1]  # x, y, z in cells
    # where the straight path toward the light crosses the whole slab at least 3 cells from the sides
    # (light that enters beside the slab is right, and the sweep blurs it a little inward)
    face = hi + 1.0 if sign > 0 else float(lo)
    layers = (face - idx[axis]) * sign
    inside = np.ones(grid.shape, bool)
    for b in range(3):
        if b != axis:
            at_face = idx[b] + l[b] / abs(l[axis]) * layers
            inside &= (at_face > 3.0) & (at_face < sizes[b] - 3.0)
    shadow = (layers > 3.0) & inside
    lit = layers < 0.0
    assert shadow.sum() > 50
    np.testing.assert_allclose(T[shadow], math.exp(-sigma * rho * 3 * grid.h / abs(l[axis])), rtol=1e-2)
    assert np.all(T[lit] == 1.0)
    assert np.all(T <= 1.0) and np.all(T > 0.0)


def test_droplet_splat_conserves_mass():
    grid = MacGrid(5, 4, 6, 0.7)
    rng = np.random.default_rng(11)
    drops = Droplets(2000)
    drops.n = 1500
    ext = np.array(grid.extent)
    for a, L in zip((drops.x, drops.y, drops.z), ext):
        a[:] = rng.uniform(-0.05 * L, 1.05 * L, a.size)  # a few just outside the domain
    drops.m[:] = rng.uniform(0.001, 0.02, drops.m.size)
    rc = Raycast(RaycastParams(upsample=3, width=16, height=16), grid=grid)
    fine = rc.splat(grid, drops)
    assert fine.shape == (18, 12, 15)
    hf = grid.h / 3
    assert fine.sum() * hf**3 == pytest.approx(drops.m[:1500].sum(), rel=1e-12)
    assert fine.min() >= 0.0
    image = rc.render(grid, grid.zeros(), drops)
    assert image.shape == (16, 16, 3)


def test_a_droplet_at_a_fine_cell_centre_fills_that_cell():
    out = np.zeros((4, 6, 8))
    h = 0.25
    x, y, z, m = (np.array([v]) for v in ((5 + 0.5) * h, (2 + 0.5) * h, (1 + 0.5) * h, 0.003))
    splat_droplets(x, y, z, m, 1, h, out)
    assert out[1, 2, 5] == pytest.approx(0.003 / h**3, rel=1e-14)
    assert np.count_nonzero(out) == 1


@pytest.mark.parametrize(
    "key, value",
    [
        ("width", 0),
        ("height", 9000),
        ("width", 1.5),
        ("fov", 0.0),
        ("fov", 180.0),
        ("g", 1.0),
        ("g", -1.0),
        ("extinction", -1.0),
        ("albedo", 1.2),
        ("step", 0.0),
        ("upsample", 0),
        ("camera", [0.5, 0.5]),
        ("light_dir", [0.0, 0.0, 0.0]),
        ("light", [1.0, -1.0, 0.0]),
        ("gamma", 0.0),
        ("exposure", -1.0),
        ("min_transmittance", 1.0),
        ("water", [0.1, 0.1, 0.1, 0.1]),
    ],
)
def test_invalid_parameters_name_the_key(key, value):
    with pytest.raises(ValueError, match=rf"render\.{key}"):
        Raycast(RaycastParams(**{key: value}))


def test_render_checks_the_density_shape():
    grid = MacGrid(6, 5, 4)
    rc = Raycast(RaycastParams(width=8, height=8), grid=grid)
    with pytest.raises(ValueError, match="shape"):
        rc.render(grid, np.zeros((4, 5, 7)))
