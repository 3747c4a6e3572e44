"""Solid obstacles in render=raycast: the voxel DDA, the Lambertian faces, the steam in front, the no-solid path.

Expected values are written out from the documented model (module docstring of
steamlab/render/raycast.py): a pinhole camera at ``camera`` x extent looking at
``target`` x extent; a solid face of outward normal n has radiance
solid_color / pi * (light * T_light * max(n . l, 0) + ambient / 4); steam in front
attenuates it by exp(-sigma * rho * L).
"""

import math

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.render.raycast import Raycast, RaycastParams, solid_bounds, solid_hit

LIGHT_DIR = np.array([0.3, -0.5, 0.8])  # toward the sun: lights the y-minus, x-plus and top faces
L_UNIT = LIGHT_DIR / np.linalg.norm(LIGHT_DIR)
BOX = (4.0, 8.0, 4.0, 8.0, 0.0, 4.0)  # x0, x1, y0, y1, z0, z1 of the box below, h = 1


def box_grid(h=1.0):
    """A 12^3 grid with one solid box: cells k 0..3, j 4..7, i 4..7."""
    grid = MacGrid(12, 12, 12, h)
    solid = np.zeros(grid.shape, dtype=np.uint8)
    solid[0:4, 4:8, 4:8] = 1
    return grid, solid


def face_radiance(p, normal, t_light=1.0):
    """The documented Lambertian radiance of a solid face with outward ``normal`` (RGB)."""
    l = np.array(p.light_dir, dtype=float)
    l /= np.linalg.norm(l)
    nl = max(float(np.dot(normal, l)), 0.0)
    return np.array(p.solid_color) / math.pi * (np.array(p.light) * t_light * nl + np.array(p.ambient) / 4.0)


def camera_rays(p, grid):
    """(origin, unit directions (H, W, 3)) of the pixel centres: the pinhole model of the docstring."""
    ext = np.array(grid.extent, dtype=float)
    cam = np.array(p.camera) * ext
    fwd = np.array(p.target) * ext - cam
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    tan_half = math.tan(math.radians(p.fov) / 2)
    H, W = p.height, p.width
    sy = (1.0 - 2.0 * (np.arange(H) + 0.5) / H) * tan_half
    sx = (2.0 * (np.arange(W) + 0.5) / W - 1.0) * tan_half * W / H
    d = fwd + sx[None, :, None] * right + sy[:, None, None] * up
    return cam, d / np.linalg.norm(d, axis=2, keepdims=True)


def slab_entry(o, d, box, grow=0.0):
    """Numpy slab test of rays o + t d (d (..., 3)) against ``box`` grown by ``grow``:
    (hits, t of entry, entry axis, gap between the two largest near-plane t's)."""
    lo = np.array(box[0::2]) - grow
    hi = np.array(box[1::2]) + grow
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (lo - o) / d
        tb = (hi - o) / d
    near = np.minimum(ta, tb)
    far = np.maximum(ta, tb)
    t0 = near.max(axis=-1)
    t1 = far.min(axis=-1)
    ordered = np.sort(near, axis=-1)
    return (t1 > t0) & (t0 > 0), t0, near.argmax(axis=-1), ordered[..., 2] - ordered[..., 1]


@pytest.mark.parametrize("upsample", [1, 2])
def test_box_face_seen_head_on_has_the_lambertian_radiance(upsample):
    """Camera on the -y side looking along +y at the box's y-minus face, no steam (T = T_light = 1)."""
    grid, solid = box_grid()
    p = RaycastParams(
        width=41,
        height=41,
        camera=[0.5, -1.0, 0.1875],
        target=[0.5, 0.5, 0.1875],
        fov=40.0,
        light_dir=list(LIGHT_DIR),
        upsample=upsample,
    )
    density = np.zeros(tuple(n * upsample for n in grid.shape))  # the render grid: solids stay on grid cells
    plain = Raycast(p, grid=grid).render_linear(grid, density).copy()
    rc = Raycast(p, grid=grid, solid=solid)
    L = rc.render_linear(grid, density)
    # the centre pixel's ray is (0, 1, 0) from (6, -12, 2.25): it enters the face y = 4 at (6, 4, 2.25)
    expected = face_radiance(p, [0.0, -1.0, 0.0])
    assert L[20, 20] == pytest.approx(expected, rel=1e-12, abs=0)
    assert expected[0] == pytest.approx(0.75 / math.pi * (30.0 * 0.5 / math.sqrt(0.98) + 1.8 / 4), rel=1e-14)
    assert rc.transmittance[20, 20] == 1.0
    cam, d = camera_rays(p, grid)
    sure_hit = slab_entry(cam, d, BOX, -1e-6)[0]
    sure_miss = ~slab_entry(cam, d, BOX, 1e-6)[0]
    assert sure_hit.sum() > 100 and sure_miss.sum() > 100 and (sure_hit | sure_miss).sum() > 41 * 41 - 100
    np.testing.assert_allclose(L[sure_hit], np.broadcast_to(expected, L[sure_hit].shape), rtol=1e-12, atol=0)
    assert np.array_equal(L[sure_miss], plain[sure_miss])  # sky and floor exactly as without solids
    assert np.array_equal(rc.transmittance, np.ones_like(rc.transmittance))


def test_box_seen_obliquely_shows_three_faces_and_the_misses_are_unchanged():
    """From (-x, -y, above) the x-minus, y-minus and top faces are seen, each with its own n . l."""
    grid, solid = box_grid()
    p = RaycastParams(
        width=64, height=48, camera=[0.05, -0.4, 0.7], target=[0.5, 0.5, 0.2], fov=50.0, light_dir=list(LIGHT_DIR)
    )
    density = grid.zeros()
    plain = Raycast(p, grid=grid).render_linear(grid, density).copy()
    L = Raycast(p, grid=grid, solid=solid).render_linear(grid, density)
    cam, d = camera_rays(p, grid)
    hit, _, axis, gap = slab_entry(cam, d, BOX, -1e-6)
    sure_miss = ~slab_entry(cam, d, BOX, 1e-6)[0]
    normals = {0: [-1.0, 0.0, 0.0], 1: [0.0, -1.0, 0.0], 2: [0.0, 0.0, 1.0]}
    for a, n in normals.items():
        on = hit & (axis == a) & (gap > 1e-6)
        assert on.sum() > 20, f"face normal to axis {a} is not in view"
        np.testing.assert_allclose(L[on], np.broadcast_to(face_radiance(p, n), L[on].shape), rtol=1e-12, atol=0)
    # the x-minus face is turned away from the sun (l_x > 0): only the sky term
    assert face_radiance(p, normals[0]) == pytest.approx(np.array(p.solid_color) * np.array(p.ambient) / (4 * math.pi))
    assert np.array_equal(L[sure_miss], plain[sure_miss])


def test_hit_distance_is_the_face_plane_and_a_top_face_gets_l_z():
    grid, solid = box_grid()
    box = solid_bounds(solid)
    assert list(box) == [4, 8, 4, 8, 0, 4]
    # head-on, as in the first test: the face y = 4 from y = -12
    t, axis = solid_hit(solid, box, 1.0, 6.0, -12.0, 2.25, 0.0, 1.0, 0.0)
    assert (t, axis) == (16.0, 1)
    # an oblique camera above the box: its centre ray enters the top face z = 4 at the target
    p = RaycastParams(
        width=31,
        height=31,
        camera=[0.15, -0.3, 0.9],
        target=[0.55, 0.45, 4.0 / 12.0],
        fov=30.0,
        light_dir=list(LIGHT_DIR),
    )
    ext = np.array(grid.extent)
    cam = np.array(p.camera) * ext
    d = np.array(p.target) * ext - cam
    d /= np.linalg.norm(d)
    t, axis = solid_hit(solid, box, 1.0, *cam, *d)
    assert axis == 2
    assert t == pytest.approx((cam[2] - 4.0) / -d[2], rel=1e-14)
    assert cam[2] + t * d[2] == pytest.approx(4.0, abs=1e-13)
    L = Raycast(p, grid=grid, solid=solid).render_linear(grid, grid.zeros())
    expected = face_radiance(p, [0.0, 0.0, 1.0])
    assert expected[1] == pytest.approx(0.72 / math.pi * (28.8 * L_UNIT[2] + 2.2 / 4), rel=1e-14)
    assert L[15, 15] == pytest.approx(expected, rel=1e-12, abs=0)
    # the same box one cell size of 0.5: every length halves
    half = MacGrid(12, 12, 12, 0.5)
    t, axis = solid_hit(solid, box, half.h, 3.0, -6.0, 1.125, 0.0, 1.0, 0.0)
    assert (t, axis) == (8.0, 1)


def brute_force_hit(solid, hs, o, d):
    """(t, axis, ambiguous) by listing every plane crossing of the ray and testing the cell of each piece."""
    n = solid.shape[::-1]  # nx, ny, nz
    ext = np.array(n) * hs
    with np.errstate(divide="ignore", invalid="ignore"):
        ta, tb = (0.0 - o) / d, (ext - o) / d
    t_in = max(np.minimum(ta, tb).max(), 0.0)
    t_out = np.maximum(ta, tb).min()
    if t_out <= t_in:
        return math.inf, -1, False
    events = [(t_in, int(np.minimum(ta, tb).argmax()) if t_in > 0 else -1)]
    for a in range(3):
        if d[a] != 0.0:
            for c in range(n[a] + 1):
                t = (c * hs - o[a]) / d[a]
                if t_in < t < t_out:
                    events.append((t, a))
    events.sort()
    times = np.array([e[0] for e in events] + [t_out])
    inside = None
    for q, (t, a) in enumerate(events):
        mid = o + 0.5 * (times[q] + times[q + 1]) * d
        i, j, k = (min(max(int(math.floor(mid[b] / hs)), 0), n[b] - 1) for b in range(3))
        s = solid[k, j, i] != 0
        if inside is None:  # the first piece: a start inside a solid is not an entry
            inside = s and t_in == 0.0
            if s and not inside:
                return t, a, False
            continue
        if s and not inside:
            close = np.min(np.abs(np.delete(times, q) - t)) < 1e-9
            return t, a, bool(close)
        inside = inside and s
    return math.inf, -1, False


@pytest.mark.parametrize("hs", [1.0, 0.7])
def test_solid_hit_matches_brute_force_plane_crossings(hs):
    """Random mask, random rays from outside the domain and from inside (free or solid cells)."""
    rng = np.random.default_rng(5)
    solid = (rng.random((5, 6, 7)) < 0.12).astype(np.uint8)
    box = solid_bounds(solid)
    ext = np.array([7, 6, 5]) * hs
    checked = hits = starts_inside = 0
    for r in range(600):
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        if r % 2:
            o = ext / 2 - d * (2.0 * ext.max()) + rng.normal(size=3) * ext / 3  # outside, toward the domain
        else:
            o = rng.random(3) * ext
            c = (o // hs).astype(int)
            starts_inside += int(solid[c[2], c[1], c[0]])
        t, axis = solid_hit(solid, box, hs, *o, *d)
        t_ref, axis_ref, ambiguous = brute_force_hit(solid, hs, o, d)
        if math.isinf(t_ref):
            assert math.isinf(t) and axis == -1
            continue
        assert t == pytest.approx(t_ref, rel=1e-12, abs=1e-12)
        if not ambiguous:
            assert axis == axis_ref
            checked += 1
        hits += 1
    assert hits > 200 and checked > 200 and starts_inside > 10


def test_camera_inside_a_solid_sees_through_it():
    solid = np.zeros((4, 4, 8), dtype=np.uint8)
    solid[:, :, 1:3] = 1  # a wall x in [1, 3]
    solid[:, :, 6] = 1  # and another, x in [6, 7]
    box = solid_bounds(solid)
    assert solid_hit(solid, box, 1.0, 2.0, 2.0, 2.0, 1.0, 0.0, 0.0) == (6.0 - 2.0, 0)
    assert solid_hit(solid, box, 1.0, 0.5, 2.0, 2.0, 1.0, 0.0, 0.0) == (0.5, 0)
    assert solid_hit(solid, box, 1.0, 0.5, 2.0, 2.0, -1.0, 0.0, 0.0) == (math.inf, -1)


def test_steam_in_front_attenuates_the_face_by_beer_lambert():
    """Uniform steam over the whole domain, steam albedo 0, sun off: pixel = exp(-sigma rho L) * face radiance,
    L the path from the domain's face to the solid's.  Constant density makes every midpoint step exact, so
    the product of the steps' exp(-tau) differs from exp(-sigma rho L) by round-off only; the march must stop
    at the face (the steam inside and behind the box would add ~3x the optical depth)."""
    grid, solid = box_grid()
    rho, sigma = 0.1, 2.0
    steam = np.full(grid.shape, rho)
    for camera, target in (([0.5, -1.0, 0.1875], [0.5, 0.5, 0.1875]), ([0.9, -0.4, 0.8], [0.4, 0.34, 0.2])):
        p = RaycastParams(
            width=21,
            height=21,
            camera=camera,
            target=target,
            fov=20.0,
            albedo=0.0,
            extinction=sigma,
            light=[0.0, 0.0, 0.0],
            min_transmittance=0.0,
        )
        ext = np.array(grid.extent)
        cam = np.array(camera) * ext
        d = np.array(target) * ext - cam
        d /= np.linalg.norm(d)
        in_domain, t_domain, _, _ = slab_entry(cam, d, (0.0, 12.0, 0.0, 12.0, 0.0, 12.0))
        in_box, t_face, axis, _ = slab_entry(cam, d, BOX)
        assert in_domain and in_box and axis == 1  # enters the y-minus face, from outside the domain
        length = t_face - t_domain
        assert length > 3.9
        rc = Raycast(p, grid=grid, solid=solid)
        L = rc.render_linear(grid, steam)
        T = math.exp(-sigma * rho * length)
        assert rc.transmittance[10, 10] == pytest.approx(T, rel=1e-12)
        assert L[10, 10] == pytest.approx(T * face_radiance(p, [0.0, -1.0, 0.0]), rel=1e-12, abs=0)


def test_steam_shadow_on_a_top_face():
    """Sun straight up over a slab of steam two cells thick above the box: T_light at the top face is
    exp(-2 sigma rho h) (the sweep is exact along an axis); the camera's ray passes below the slab."""
    grid, solid = box_grid()
    rho, sigma = 0.15, 3.0
    steam = grid.zeros()
    steam[7:9, 4:8, 4:8] = rho
    p = RaycastParams(
        width=21,
        height=21,
        camera=[0.5, -0.5, 0.52],
        target=[0.5, 0.5, 4.0 / 12.0],
        fov=20.0,
        light_dir=[0.0, 0.0, 1.0],
        extinction=sigma,
    )
    rc = Raycast(p, grid=grid, solid=solid)
    L = rc.render_linear(grid, steam)
    assert rc.transmittance[10, 10] == 1.0  # no steam on the way
    expected = face_radiance(p, [0.0, 0.0, 1.0], t_light=math.exp(-2.0 * sigma * rho * grid.h))
    assert L[10, 10] == pytest.approx(expected, rel=1e-12, abs=0)


def plume(grid):
    z, y, x = np.meshgrid(grid.centres("z"), grid.centres("y"), grid.centres("x"), indexing="ij")
    d = 0.6 * np.exp(-((x - grid.nx / 2) ** 2 + (y - grid.ny / 2) ** 2 + (z - grid.nz / 3) ** 2) / 18.0)
    d *= 1 + 0.5 * np.random.default_rng(3).random(grid.shape)
    d[d < 0.01] = 0.0
    return d


def test_without_solids_the_images_are_bit_identical():
    grid = MacGrid(20, 16, 24)
    d = plume(grid)
    p = RaycastParams(width=72, height=60)
    ref = Raycast(p, grid=grid)  # no solid keyword: the renderer as it was
    ref_linear = ref.render_linear(grid, d).copy()
    ref_trans = ref.transmittance.copy()
    ref_image = ref.render(grid, d).copy()
    cup = np.zeros(grid.shape, dtype=np.uint8)
    cup[:6, 4:12, 6:14] = 1
    for solid in (None, np.zeros(grid.shape, dtype=np.uint8), np.zeros(grid.shape, dtype=bool)):
        rc = Raycast(p, grid=grid, solid=solid)
        assert np.array_equal(rc.render_linear(grid, d), ref_linear)
        assert np.array_equal(rc.transmittance, ref_trans)
        assert np.array_equal(rc.render(grid, d), ref_image)
    rc = Raycast(p, grid=grid, solid=cup)
    assert not np.array_equal(rc.render(grid, d), ref_image)  # the solid is drawn ...
    for clear in (None, np.zeros(grid.shape)):
        rc.set_solid(cup)
        rc.set_solid(clear)  # ... and clearing it gives the plain image back
        assert np.array_equal(rc.render_linear(grid, d), ref_linear)
        assert np.array_equal(rc.render(grid, d), ref_image)


def test_the_solid_mask_shape_is_checked():
    grid = MacGrid(6, 5, 4)
    p = RaycastParams(width=8, height=8)
    with pytest.raises(ValueError, match=r"\(4, 5, 7\).*\(4, 5, 6\)"):
        Raycast(p, grid=grid, solid=np.zeros((4, 5, 7), dtype=np.uint8))
    rc = Raycast(p, grid=grid)
    with pytest.raises(ValueError, match=r"\(5, 4, 6\).*\(4, 5, 6\)"):
        rc.set_solid(np.zeros((5, 4, 6), dtype=np.uint8))
    with pytest.raises(ValueError, match=r"\(4, 30\)"):
        rc.set_solid(np.zeros((4, 30), dtype=np.uint8))
    # without a grid the mask is checked at the first frame
    late = Raycast(p, solid=np.ones((4, 5, 7), dtype=np.uint8))
    with pytest.raises(ValueError, match=r"\(4, 5, 7\).*\(4, 5, 6\)"):
        late.render(grid, grid.zeros())
    ok = Raycast(p, solid=np.ones(grid.shape, dtype=np.uint8))
    assert ok.render(grid, grid.zeros()).shape == (8, 8, 3)


@pytest.mark.parametrize("value", [[0.5, -0.1, 0.5], [0.5, 0.5], [0.5, math.nan, 0.5]])
def test_invalid_solid_color_names_the_key(value):
    with pytest.raises(ValueError, match=r"render\.solid_color"):
        Raycast(RaycastParams(solid_color=value))
