"""``render=raycast``: single-scattering volume ray casting of the steam density.

Radiometry (linear RGB, arbitrary radiance units).  The steam is a participating
medium with extinction sigma_t = ``extinction`` * rho per unit length (rho the steam
density, lengths in grid units) and scattering sigma_s = ``albedo`` * sigma_t.  It is
lit by a directional sun of irradiance ``light`` arriving from ``light_dir`` (unit
vector l toward the sun) and by an isotropic sky whose fluence (radiance integrated
over all directions) is ``ambient``, scattered with phase 1 / (4 pi).  Along a camera
ray of unit direction d (camera -> scene)

    L = sum over steps of T * albedo * (1 - exp(-tau)) * (light * T_light * HG(cos) + ambient / (4 pi))
        + T_end * L_behind,          tau = sigma_t * rho * ds,   T *= exp(-tau) per step,

(``albedo (1 - e^-tau)`` is the exact in-scattered fraction of a step of constant
density; it equals sigma_s rho ds for thin steps and never exceeds the light removed).
The scattering angle is the angle between the sunlight's propagation direction -l
and the direction toward the camera -d, so cos = (-l) . (-d) = l . d: looking toward
the sun through steam gives cos -> 1, the forward peak of Henyey-Greenstein.

T_light, the sun's transmittance exp(-sigma_t * integral of rho from a point toward
the sun out of the domain), is one volume per frame, computed by a sweep: layers
normal to the axis where |l| is largest are visited from the sun's side, and each
cell takes the transmittance of the point one layer up-sun (bilinear in that layer,
1 outside the domain) times the trapezoidal transmittance of the segment between.
It costs O(cells); oblique shadows are softened by the repeated interpolation.

Behind the steam, L_behind is the sky (a gradient by image row from
``background_top`` to ``background_bottom``) or, where the ray leaves the domain
through its floor z = 0, the water: a Lambertian floor of reflectance ``water``,
L = water / pi * (light * T_light * max(l_z, 0) + ambient / 4).

Solid obstacles (the ``solid`` mask of the constructor or :meth:`Raycast.set_solid`:
uint8 (nz, ny, nx) on the simulation grid's cells of size h, 1 = solid, whatever the
render grid's ``upsample``) are opaque Lambertian surfaces of reflectance
``solid_color``.  The first point where a ray enters a solid cell is found exactly by
a 3-D DDA (Amanatides-Woo) through the cells of size h; the face it enters through
gives the normal n (+-x, +-y or +-z: a voxel's faces are flat).  The steam is marched
only up to that point, and L_behind there is the surface's

    L = solid_color / pi * (light * T_light(hit) * max(n . l, 0) + ambient / 4),

the floor's formula, with T_light (the steam's shadow) sampled trilinearly at the hit
point.  Solids cast no shadows (T_light sees only steam), neither on each other nor
on the steam or the floor, and the sky term is the full ambient / 4 whatever the
occlusion.  A ray that starts inside a solid (a camera inside a wall) does not enter
that solid: it sees through it up to the next solid it enters.  Without solids (no
mask, or no solid cell) the DDA is skipped and the image is bit-identical to the
renderer's without the feature.

Display value: round(255 * (1 - exp(-exposure * L)) ** (1 / gamma)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import List, Optional

import numba
import numpy as np

from steamlab.core.registry import register
from steamlab.kernels.interp import clamp_index, sample_linear
from steamlab.kernels.jit import jit

MAX_PIXELS_PER_SIDE = 8192
MAX_RENDER_CELLS = 1 << 26  # fine render grid limit: density + T_light are 1 GiB at float64


@dataclass
class RaycastParams:
    name: str = "raycast"
    width: int = 384  # 384^2 and step 1 keep a 32^3 frame near 60 ms on 2 cores
    height: int = 384
    camera: List[float] = field(default_factory=lambda: [0.5, -1.1, 0.62])  # fractions of the domain extent
    target: List[float] = field(default_factory=lambda: [0.5, 0.5, 0.42])
    fov: float = 45.0  # vertical field of view, degrees
    light_dir: List[float] = field(default_factory=lambda: [-0.6, 0.35, 0.72])  # toward the sun
    # sun irradiance ~40x the sky radiance, as outdoors; with light ~1 the steam is darker than the sky
    light: List[float] = field(default_factory=lambda: [30.0, 28.8, 27.0])
    ambient: List[float] = field(default_factory=lambda: [1.8, 2.2, 3.0])  # sky fluence (4 pi x radiance)
    g: float = 0.85
    # sigma_t per unit steam density per unit length; None: the scene's (scene.extinction)
    extinction: Optional[float] = None
    albedo: float = 0.99
    step: float = 1.0  # render cells; 0.5 changes pixels by <= 5/255 at twice the cost
    upsample: int = 1
    min_transmittance: float = 0.005
    exposure: float = 1.0
    background_top: List[float] = field(default_factory=lambda: [0.55, 0.66, 0.8])
    background_bottom: List[float] = field(default_factory=lambda: [0.84, 0.87, 0.9])
    water: List[float] = field(default_factory=lambda: [0.008, 0.012, 0.016])  # Lambertian reflectance
    # Lambertian reflectance (RGB, >= 0) of the solid obstacles (the solid mask): light porcelain
    solid_color: List[float] = field(default_factory=lambda: [0.75, 0.72, 0.68])
    gamma: float = 2.2


@jit
def henyey_greenstein(cos_theta, g):
    """Henyey-Greenstein phase function (per steradian): (1 - g^2) / (4 pi (1 + g^2 - 2 g cos)^(3/2))."""
    return (1.0 - g * g) / (4.0 * math.pi * (1.0 + g * g - 2.0 * g * cos_theta) ** 1.5)


@jit
def box_hit(ox, oy, oz, dx, dy, dz, x0, x1, y0, y1, z0, z1):
    """Slab test of the ray o + t d against the box [x0, x1] x [y0, y1] x [z0, z1].

    Returns (t_in, t_out, bottom): the parameter interval inside the box (t_in >= 0;
    empty if t_out <= t_in) and whether the ray leaves through the bottom face z = z0.
    """
    t_in = 0.0
    t_out = math.inf
    out_axis = -1
    for axis in range(3):
        if axis == 0:
            o, d, lo, hi = ox, dx, x0, x1
        elif axis == 1:
            o, d, lo, hi = oy, dy, y0, y1
        else:
            o, d, lo, hi = oz, dz, z0, z1
        if abs(d) < 1e-300:
            if o < lo or o > hi:
                return 0.0, -1.0, False
            continue
        ta = (lo - o) / d
        tb = (hi - o) / d
        if ta > tb:
            ta, tb = tb, ta
        if ta > t_in:
            t_in = ta
        if tb < t_out:
            t_out = tb
            out_axis = axis
    return t_in, t_out, out_axis == 2 and dz < 0.0


@jit
def occupied_box(rho, h, out):
    """out = [x0, x1, y0, y1, z0, z1]: the region where the trilinear (clamped) density can be non-zero.

    The cells with rho != 0 grown by one cell (the interpolation's reach), clipped to the
    domain; x1 < x0 if rho is all zero.
    """
    nz, ny, nx = rho.shape
    i0, i1, j0, j1, k0, k1 = nx, -1, ny, -1, nz, -1
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                if rho[k, j, i] != 0.0:
                    i0, i1 = min(i0, i), max(i1, i)
                    j0, j1 = min(j0, j), max(j1, j)
                    k0, k1 = min(k0, k), max(k1, k)
    if i1 < 0:
        out[0], out[1] = 1.0, 0.0
        return
    out[0], out[1] = max(0.0, (i0 - 0.5) * h), min(nx * h, (i1 + 1.5) * h)
    out[2], out[3] = max(0.0, (j0 - 0.5) * h), min(ny * h, (j1 + 1.5) * h)
    out[4], out[5] = max(0.0, (k0 - 0.5) * h), min(nz * h, (k1 + 1.5) * h)


def solid_bounds(solid) -> np.ndarray:
    """[i0, i1, j0, j1, k0, k1] (int64): the cells i0 <= i < i1, j0 <= j < j1, k0 <= k < k1 holding
    every non-zero cell of ``solid`` (nz, ny, nx); all zero (an empty box) if there is none."""
    box = np.zeros(6, dtype=np.int64)
    for a, axes in enumerate(((0, 1), (0, 2), (1, 2))):  # x, y, z: reduce over the other two axes
        cells = np.flatnonzero(np.any(solid, axis=axes))
        if cells.size == 0:
            return np.zeros(6, dtype=np.int64)
        box[2 * a], box[2 * a + 1] = cells[0], cells[-1] + 1
    return box


@jit
def solid_hit(solid, box, hs, ox, oy, oz, dx, dy, dz):
    """(t, axis): where the ray o + t d (t >= 0) first enters a solid cell; (inf, -1) if it enters none.

    ``solid`` (nz, ny, nx), non-zero = solid, on cells of size ``hs``; ``box`` the cell
    range holding every solid cell (:func:`solid_bounds`).  ``axis`` (0 x, 1 y, 2 z) is
    the normal of the face entered, the outward normal of the solid there being
    -sign(d[axis]).  Amanatides-Woo: from the ray's entry into the box the cells are
    visited in order of the plane crossings, each crossing's t computed afresh from o
    (no accumulated increments), so t is the exact plane intersection up to one
    rounding.  A ray that starts inside a solid cell has not entered it: it passes
    through that solid up to the first free cell.
    """
    # slab test against the box; ``entry`` the axis of the last plane crossed to get in
    t0 = -math.inf
    t1 = math.inf
    entry = -1
    for axis in range(3):
        if axis == 0:
            o, d, lo, hi = ox, dx, box[0], box[1]
        elif axis == 1:
            o, d, lo, hi = oy, dy, box[2], box[3]
        else:
            o, d, lo, hi = oz, dz, box[4], box[5]
        if hi <= lo:
            return math.inf, -1
        if d == 0.0:
            if o < lo * hs or o > hi * hs:
                return math.inf, -1
            continue
        ta = (lo * hs - o) / d
        tb = (hi * hs - o) / d
        if ta > tb:
            ta, tb = tb, ta
        if ta > t0:
            t0 = ta
            entry = axis
        if tb < t1:
            t1 = tb
    outside = t0 > 0.0
    t = t0 if outside else 0.0
    if t1 <= t:
        return math.inf, -1
    # the first cell; along the entry axis it is the box's first layer exactly
    i = min(max(int(math.floor((ox + t * dx) / hs)), box[0]), box[1] - 1)
    j = min(max(int(math.floor((oy + t * dy) / hs)), box[2]), box[3] - 1)
    k = min(max(int(math.floor((oz + t * dz) / hs)), box[4]), box[5] - 1)
    if outside:
        if entry == 0:
            i = box[0] if dx > 0.0 else box[1] - 1
        elif entry == 1:
            j = box[2] if dy > 0.0 else box[3] - 1
        else:
            k = box[4] if dz > 0.0 else box[5] - 1
    inside = False
    if solid[k, j, i] != 0:
        if outside:
            return t, entry
        inside = True
    si = 1 if dx > 0.0 else -1
    sj = 1 if dy > 0.0 else -1
    sk = 1 if dz > 0.0 else -1
    # t of the next plane crossed along each axis (inf if d is parallel to it)
    tx = ((i + (si > 0)) * hs - ox) / dx if dx != 0.0 else math.inf
    ty = ((j + (sj > 0)) * hs - oy) / dy if dy != 0.0 else math.inf
    tz = ((k + (sk > 0)) * hs - oz) / dz if dz != 0.0 else math.inf
    while True:
        if tx <= ty and tx <= tz:
            i += si
            if i < box[0] or i >= box[1]:
                return math.inf, -1
            t, axis = tx, 0
            tx = ((i + (si > 0)) * hs - ox) / dx
        elif ty <= tz:
            j += sj
            if j < box[2] or j >= box[3]:
                return math.inf, -1
            t, axis = ty, 1
            ty = ((j + (sj > 0)) * hs - oy) / dy
        else:
            k += sk
            if k < box[4] or k >= box[5]:
                return math.inf, -1
            t, axis = tz, 2
            tz = ((k + (sk > 0)) * hs - oz) / dz
        if solid[k, j, i] != 0:
            if not inside:
                return t, axis
        else:
            inside = False


@jit(inline="always")
def _ghost_one(q, base, sb, sc, nb, nc, ib, ic):
    """q at lateral index (ib, ic) of the layer starting at flat index ``base``; 1 outside the layer."""
    if ib < 0 or ib >= nb or ic < 0 or ic >= nc:
        return 1.0
    return q[base + ib * sb + ic * sc]


@jit
def _sweep_layer(r, t, base, up, nb, nc, sb, sc, ob, oc, half):
    """One layer of the sweep (flat arrays r = rho, t = T_light; layer offsets ``base``, up-sun ``up``).

    t = T_light at the up-sun point (lateral offset ob, oc cells; 1 outside the domain)
    * exp(-half * (rho here + rho there)), the trapezoid rule over the segment.
    """
    for q in range(nc):
        fc = q + oc
        ic = int(math.floor(fc))
        tc = fc - ic
        jc, uc = clamp_index(fc, nc)
        jc1 = jc + 1 if nc > 1 else jc
        for p in range(nb):
            fb = p + ob
            ib = int(math.floor(fb))
            tb = fb - ib
            t_up = (
                _ghost_one(t, up, sb, sc, nb, nc, ib, ic) * (1.0 - tb)
                + _ghost_one(t, up, sb, sc, nb, nc, ib + 1, ic) * tb
            ) * (1.0 - tc) + (
                _ghost_one(t, up, sb, sc, nb, nc, ib, ic + 1) * (1.0 - tb)
                + _ghost_one(t, up, sb, sc, nb, nc, ib + 1, ic + 1) * tb
            ) * tc
            jb, ub = clamp_index(fb, nb)
            jb1 = jb + 1 if nb > 1 else jb
            r_up = (r[up + jb * sb + jc * sc] * (1.0 - ub) + r[up + jb1 * sb + jc * sc] * ub) * (1.0 - uc) + (
                r[up + jb * sb + jc1 * sc] * (1.0 - ub) + r[up + jb1 * sb + jc1 * sc] * ub
            ) * uc
            idx = base + p * sb + q * sc
            t[idx] = t_up * math.exp(-half * (r[idx] + r_up))


@jit
def light_transmittance(rho, h, sigma, lx, ly, lz, out):
    """out = exp(-sigma * integral of rho ds) from each cell centre toward the sun (unit l) out of the domain.

    ``rho`` (nz, ny, nx) cell-centred density on cells of size h (C-contiguous, as is
    ``out``); layer sweep along the dominant axis of l (see the module docstring).
    The layer nearest the sun sees rho constant out to the face.  Serial: it is
    O(cells) and cheap, and per-layer parallel regions stall whenever another process
    holds a core.
    """
    nz, ny, nx = rho.shape
    r = rho.reshape(-1)
    t = out.reshape(-1)
    ax, ay, az = abs(lx), abs(ly), abs(lz)
    if az >= ax and az >= ay:
        na, nb, nc, sa, sb, sc, la, lb, lc = nz, nx, ny, nx * ny, 1, nx, lz, lx, ly
    elif ay >= ax:
        na, nb, nc, sa, sb, sc, la, lb, lc = ny, nx, nz, nx, 1, nx * ny, ly, lx, lz
    else:
        na, nb, nc, sa, sb, sc, la, lb, lc = nx, ny, nz, 1, nx, nx * ny, lx, ly, lz
    ds = h / abs(la)
    half = 0.5 * sigma * ds
    first = (na - 1) * sa if la > 0.0 else 0
    for q in range(nc):
        for p in range(nb):
            idx = first + p * sb + q * sc
            t[idx] = math.exp(-half * r[idx])
    for m in range(1, na):
        s = na - 1 - m if la > 0.0 else m
        up = s + 1 if la > 0.0 else s - 1
        _sweep_layer(r, t, s * sa, up * sa, nb, nc, sb, sc, lb / abs(la), lc / abs(la), half)


@jit
def march_ray(
    rho,
    tlight,
    h,
    occ,
    ox,
    oy,
    oz,
    dx,
    dy,
    dz,
    ldir,
    light,
    ambient,
    water,
    g,
    sigma,
    albedo,
    step,
    min_t,
    bg_r,
    bg_g,
    bg_b,
    solid=None,
    solid_box=None,
    hs=1.0,
    solid_color=None,
):
    """Radiance (r, g, b) and final transmittance T along the ray o + t d (unit d) through the domain.

    ``rho`` and ``tlight`` are cell-centred on cells of size h; ``occ`` is the box
    outside which rho is zero (``occupied_box``; the domain box is always correct);
    (bg_r, bg_g, bg_b) is the sky behind.  Steps of at most ``step`` cells, midpoint
    samples; stops (and adds nothing behind) once T < min_t.  With ``solid`` (the mask
    on cells of size ``hs``, ``solid_box`` its :func:`solid_bounds`), the march ends
    where the ray enters a solid, whose surface of reflectance ``solid_color`` is then
    what lies behind; without it (None: numba compiles that branch away) nothing else
    changes.
    """
    nz, ny, nx = rho.shape
    t_in, t_out, floor = box_hit(ox, oy, oz, dx, dy, dz, 0.0, nx * h, 0.0, ny * h, 0.0, nz * h)
    if t_out <= t_in:
        return bg_r, bg_g, bg_b, 1.0
    inv_h = 1.0 / h
    T = 1.0
    acc_r = acc_g = acc_b = 0.0
    hit = False
    t_hit = math.inf
    surf_r = surf_g = surf_b = 0.0
    if solid is not None:
        t_hit, axis = solid_hit(solid, solid_box, hs, ox, oy, oz, dx, dy, dz)
        if axis >= 0:
            hit = True
            # outward normal -sign(d[axis]) e_axis: n . l
            if axis == 0:
                nl = -ldir[0] if dx > 0.0 else ldir[0]
            elif axis == 1:
                nl = -ldir[1] if dy > 0.0 else ldir[1]
            else:
                nl = -ldir[2] if dz > 0.0 else ldir[2]
            sun = 0.0
            if nl > 0.0:
                sun = nl * sample_linear(
                    tlight, 0.5, 0.5, 0.5, ox + t_hit * dx, oy + t_hit * dy, oz + t_hit * dz, inv_h
                )
            surf_r = solid_color[0] / math.pi * (light[0] * sun + 0.25 * ambient[0])
            surf_g = solid_color[1] / math.pi * (light[1] * sun + 0.25 * ambient[1])
            surf_b = solid_color[2] / math.pi * (light[2] * sun + 0.25 * ambient[2])
    s_in, s_out, _ = box_hit(ox, oy, oz, dx, dy, dz, occ[0], occ[1], occ[2], occ[3], occ[4], occ[5])
    s_in = max(s_in, t_in)
    s_out = min(s_out, t_out)
    if t_hit < s_out:
        s_out = t_hit
    if s_out > s_in:
        length = s_out - s_in
        n = max(int(math.ceil(length / (step * h) - 1e-9)), 1)
        ds = length / n
        phase = henyey_greenstein(ldir[0] * dx + ldir[1] * dy + ldir[2] * dz, g)
        inv4pi = 1.0 / (4.0 * math.pi)
        sun_r, sun_g, sun_b = light[0] * phase, light[1] * phase, light[2] * phase
        sky_r, sky_g, sky_b = ambient[0] * inv4pi, ambient[1] * inv4pi, ambient[2] * inv4pi
        for s in range(n):
            t = s_in + (s + 0.5) * ds
            x, y, z = ox + t * dx, oy + t * dy, oz + t * dz
            rs = sample_linear(rho, 0.5, 0.5, 0.5, x, y, z, inv_h)
            if rs > 0.0:
                a = math.exp(-sigma * rs * ds)
                tl = sample_linear(tlight, 0.5, 0.5, 0.5, x, y, z, inv_h)
                wgt = T * albedo * (1.0 - a)
                acc_r += wgt * (sun_r * tl + sky_r)
                acc_g += wgt * (sun_g * tl + sky_g)
                acc_b += wgt * (sun_b * tl + sky_b)
                T *= a
                if T < min_t:
                    return acc_r, acc_g, acc_b, T
    if hit:
        acc_r += T * surf_r
        acc_g += T * surf_g
        acc_b += T * surf_b
    elif floor:
        x, y = ox + t_out * dx, oy + t_out * dy
        sun = 0.0
        if ldir[2] > 0.0:
            # the cell-centred T_light stops half a cell above the floor
            rf = sample_linear(rho, 0.5, 0.5, 0.5, x, y, 0.0, inv_h)
            tf = sample_linear(tlight, 0.5, 0.5, 0.5, x, y, 0.0, inv_h)
            sun = ldir[2] * tf * math.exp(-sigma * rf * 0.5 * h / ldir[2])
        k = T / math.pi
        acc_r += k * water[0] * (light[0] * sun + 0.25 * ambient[0])
        acc_g += k * water[1] * (light[1] * sun + 0.25 * ambient[1])
        acc_b += k * water[2] * (light[2] * sun + 0.25 * ambient[2])
    else:
        acc_r += T * bg_r
        acc_g += T * bg_g
        acc_b += T * bg_b
    return acc_r, acc_g, acc_b, T


@jit(parallel=True)
def render_image(
    rho,
    tlight,
    h,
    occ,
    cam,
    fwd,
    right,
    up,
    tan_half,
    ldir,
    light,
    ambient,
    water,
    g,
    sigma,
    albedo,
    step,
    min_t,
    sky,
    rows,
    out,
    trans,
    solid,
    solid_box,
    hs,
    solid_color,
):
    """out[row, col] = linear radiance of the pixel's centre ray; trans[row, col] = its transmittance.

    Pinhole camera at ``cam`` with orthonormal (fwd, right, up), vertical half-angle
    tangent ``tan_half``, square pixels; ``sky[row]`` the background of each row.
    Rows are visited in the order ``rows`` (a permutation) so that each thread's
    contiguous share of the loop spreads over the whole image.  ``solid`` None: the rest
    are not read and every ray is marched without solids (numba compiles a kernel for each
    case, with the solid branch of :func:`march_ray` compiled away in the first).
    """
    H, W = trans.shape
    aspect = W / H
    for q in numba.prange(H):
        row = rows[q]
        sy = (1.0 - 2.0 * (row + 0.5) / H) * tan_half
        for col in range(W):
            sx = (2.0 * (col + 0.5) / W - 1.0) * tan_half * aspect
            dx = fwd[0] + sx * right[0] + sy * up[0]
            dy = fwd[1] + sx * right[1] + sy * up[1]
            dz = fwd[2] + sx * right[2] + sy * up[2]
            inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
            r, gg, b, T = march_ray(
                rho,
                tlight,
                h,
                occ,
                cam[0],
                cam[1],
                cam[2],
                dx * inv,
                dy * inv,
                dz * inv,
                ldir,
                light,
                ambient,
                water,
                g,
                sigma,
                albedo,
                step,
                min_t,
                sky[row, 0],
                sky[row, 1],
                sky[row, 2],
                solid,
                solid_box,
                hs,
                solid_color,
            )
            out[row, col, 0] = r
            out[row, col, 1] = gg
            out[row, col, 2] = b
            trans[row, col] = T


def spread_rows(n: int) -> np.ndarray:
    """A permutation of range(n), (q * step) mod n with step coprime to n near n / golden ratio."""
    step = max(int(round(n / 1.618034)), 1)
    while math.gcd(step, n) != 1:
        step += 1
    return (np.arange(n, dtype=np.int64) * step) % n


def tone_thresholds(exposure: float, gamma: float) -> np.ndarray:
    """Table t[0..255]: the display value of linear radiance x is the largest v with t[v] <= x.

    Display value v(x) = round(255 * (1 - exp(-exposure x)) ** (1 / gamma)), so
    v(x) >= v iff x >= -ln(1 - ((v - 1/2) / 255) ** gamma) / exposure; t[0] = -inf.
    """
    v = np.arange(1, 256, dtype=np.float64)
    return np.concatenate(([-np.inf], -np.log1p(-(((v - 0.5) / 255.0) ** gamma)) / exposure))


@jit(parallel=True)
def tonemap(linear, thresholds, out):
    """out = uint8 display value of each linear radiance, by bisection in ``tone_thresholds`` (256 entries)."""
    H, W, C = linear.shape
    for row in numba.prange(H):
        for col in range(W):
            for c in range(C):
                x = linear[row, col, c]
                v = 0
                half = 128
                while half > 0:
                    if thresholds[v + half] <= x:
                        v += half
                    half >>= 1
                out[row, col, c] = v


@jit
def splat_droplets(x, y, z, m, n, h, out):
    """out = cloud-in-cell density (mass / h^3) of the first n droplets on cells of size h.

    Positions beyond the outermost cell centres go to those cells (the weights of the
    clamped index), so sum(out) * h^3 == sum(m[:n]) up to round-off.  Serial in
    droplet order, so the sums do not depend on the thread count.
    """
    nz, ny, nx = out.shape
    out[:] = 0.0
    inv_h = 1.0 / h
    inv_vol = inv_h * inv_h * inv_h
    for p in range(n):
        i0, tx = clamp_index(x[p] * inv_h - 0.5, nx)
        j0, ty = clamp_index(y[p] * inv_h - 0.5, ny)
        k0, tz = clamp_index(z[p] * inv_h - 0.5, nz)
        i1 = i0 + 1 if nx > 1 else i0
        j1 = j0 + 1 if ny > 1 else j0
        k1 = k0 + 1 if nz > 1 else k0
        q = m[p] * inv_vol
        for kk in range(2):
            k = k1 if kk else k0
            wz = tz if kk else 1.0 - tz
            for jj in range(2):
                j = j1 if jj else j0
                wy = ty if jj else 1.0 - ty
                for ii in range(2):
                    i = i1 if ii else i0
                    wx = tx if ii else 1.0 - tx
                    out[k, j, i] += q * wz * wy * wx


def _vec3(params, key, *, nonneg=False, nonzero=False):
    v = getattr(params, key)
    try:
        a = np.array([float(c) for c in v], dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"render.{key}={v!r} is not allowed: give three numbers") from None
    if a.shape != (3,) or not np.isfinite(a).all():
        raise ValueError(f"render.{key}={list(v)!r} is not allowed: give three finite numbers")
    if nonneg and (a < 0).any():
        raise ValueError(f"render.{key}={list(v)!r} is not allowed: components must be >= 0")
    if nonzero and not a.any():
        raise ValueError(f"render.{key}={list(v)!r} is not allowed: must not be the zero vector")
    return a


def _need(ok, key, value, allowed):
    if not ok:
        raise ValueError(f"render.{key}={value!r} is not allowed: {allowed}")


def _finite(v):
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool) and math.isfinite(v)


@register("render", "raycast", RaycastParams)
class Raycast:
    """Single-scattering ray caster of the steam density (sun with a transmittance volume, sky, water floor).

    ``solid``: the obstacle mask (nz, ny, nx) on the grid's cells, non-zero = solid,
    drawn as opaque surfaces (module docstring); None or all zero: none.  It can be
    replaced later with :meth:`set_solid`.
    """

    @classmethod
    def memory_bytes(cls, params, grid, itemsize: int, solids: bool = False, **context) -> int:
        """The image buffers (linear RGB, transmittance, sky, 8-bit image), the light volume on the
        grid, the droplets' upsampled grid and its light volume, the solid mask (admission control)."""
        px = int(params.height) * int(params.width)
        fine = grid.ncells * int(params.upsample) ** 3
        mask = grid.ncells if solids else 0
        return px * (24 + 8 + 3) + 24 * int(params.height) + 8 * (grid.ncells + 2 * fine) + mask

    enabled = True

    def __init__(self, params: RaycastParams, grid=None, scene_extinction: float = 4.0, solid=None, **context) -> None:
        p = params
        # the steam's optical cross-section per unit mass: the scene's, unless the render gives one
        self.extinction = float(scene_extinction if p.extinction is None else p.extinction)
        for key in ("width", "height"):
            v = getattr(p, key)
            _need(
                isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 1 <= v <= MAX_PIXELS_PER_SIDE,
                key,
                v,
                f"an integer number of pixels in [1, {MAX_PIXELS_PER_SIDE}]",
            )
        _need(
            isinstance(p.upsample, (int, np.integer)) and not isinstance(p.upsample, bool) and p.upsample >= 1,
            "upsample",
            p.upsample,
            "an integer >= 1 (render cells per grid cell along each axis)",
        )
        _need(_finite(p.fov) and 0.0 < p.fov < 180.0, "fov", p.fov, "degrees in (0, 180)")
        _need(_finite(p.g) and -1.0 < p.g < 1.0, "g", p.g, "the Henyey-Greenstein asymmetry in (-1, 1)")
        _need(
            _finite(self.extinction) and self.extinction >= 0.0,
            "extinction",
            self.extinction,
            "a finite value >= 0 (render.extinction, or scene.extinction when it is null)",
        )
        _need(_finite(p.albedo) and 0.0 <= p.albedo <= 1.0, "albedo", p.albedo, "in [0, 1]")
        _need(_finite(p.step) and p.step > 0.0, "step", p.step, "a finite step > 0 (render cells)")
        _need(
            _finite(p.min_transmittance) and 0.0 <= p.min_transmittance < 1.0,
            "min_transmittance",
            p.min_transmittance,
            "in [0, 1)",
        )
        _need(_finite(p.exposure) and p.exposure > 0.0, "exposure", p.exposure, "a finite value > 0")
        _need(_finite(p.gamma) and p.gamma > 0.0, "gamma", p.gamma, "a finite value > 0")
        self.camera = _vec3(p, "camera")
        self.target = _vec3(p, "target")
        _need(not np.array_equal(self.camera, self.target), "target", list(p.target), "must differ from render.camera")
        ldir = _vec3(p, "light_dir", nonzero=True)
        self.light_dir = ldir / np.linalg.norm(ldir)
        self.light = _vec3(p, "light", nonneg=True)
        self.ambient = _vec3(p, "ambient", nonneg=True)
        self.water = _vec3(p, "water", nonneg=True)
        self.solid_color = _vec3(p, "solid_color", nonneg=True)
        top = _vec3(p, "background_top", nonneg=True)
        bottom = _vec3(p, "background_bottom", nonneg=True)
        self.params = p
        H, W = int(p.height), int(p.width)
        t = np.arange(H, dtype=np.float64)[:, None] / max(H - 1, 1)
        self.sky = (1.0 - t) * top + t * bottom
        self.linear = np.zeros((H, W, 3))
        self.transmittance = np.zeros((H, W))
        self.image = np.zeros((H, W, 3), dtype=np.uint8)
        self._rows = spread_rows(H)
        self._thresholds = tone_thresholds(float(p.exposure), float(p.gamma))
        self._occ = np.zeros(6)
        self._volumes: dict = {}
        self._fine = None
        self.grid = None
        self._solid = np.zeros((1, 1, 1), dtype=np.uint8)  # the mask (uint8 0/1) once set, else a dummy
        self._solid_box = np.zeros(6, dtype=np.int64)
        self._has_solid = False
        if grid is not None:
            self._ensure(grid)
        self.set_solid(solid)

    def set_solid(self, solid) -> None:
        """Draw the obstacle mask ``solid`` (nz, ny, nx), non-zero = solid, from the next frame on.

        None or an all-zero mask: no solids (the images are those of a renderer without
        them).  The shape must be the grid's (checked now if the grid is known, else at
        the first frame); ValueError names both.
        """
        if solid is None:
            self._has_solid = False
            return
        a = np.asarray(solid)
        if a.dtype.kind not in "biuf":
            raise ValueError(f"render: the solid mask has dtype {a.dtype}; give 0/1 (uint8 or bool) per cell")
        if a.ndim != 3 or (self.grid is not None and a.shape != self.grid.shape):
            need = f"the grid's {self.grid.shape}" if self.grid is not None else "(nz, ny, nx)"
            raise ValueError(f"render: the solid mask has shape {a.shape}; it must be {need}, one value per cell")
        if self._solid.shape != a.shape:
            self._solid = np.zeros(a.shape, dtype=np.uint8)
        np.not_equal(a, 0, out=self._solid, casting="unsafe")
        self._solid_box = solid_bounds(self._solid)
        self._has_solid = bool(self._solid_box[1] > self._solid_box[0])

    def _ensure(self, grid) -> None:
        """(Re)allocate the per-grid buffers: the droplet render grid and the T_light volumes."""
        if grid == self.grid:
            return
        u = int(self.params.upsample)
        fine = (grid.nz * u, grid.ny * u, grid.nx * u)
        _need(
            fine[0] * fine[1] * fine[2] <= MAX_RENDER_CELLS,
            "upsample",
            u,
            f"the render grid {list(fine[::-1])} exceeds {MAX_RENDER_CELLS} cells; lower it",
        )
        if self._has_solid and self._solid.shape != grid.shape:
            raise ValueError(
                f"render: the solid mask has shape {self._solid.shape}; the grid's is {grid.shape} "
                f"(give a mask for this grid with set_solid)"
            )
        self.grid = grid
        self._fine = np.zeros(fine)
        self._volumes = {grid.shape: np.zeros(grid.shape), fine: np.zeros(fine)}

    def _camera_frame(self, grid):
        ext = np.array(grid.extent, dtype=np.float64)
        cam = self.camera * ext
        fwd = self.target * ext - cam
        fwd /= np.linalg.norm(fwd)
        right = np.cross(fwd, [0.0, 0.0, 1.0])
        if np.linalg.norm(right) < 1e-9:  # looking straight up or down: image up is +y
            right = np.cross(fwd, [0.0, 1.0, 0.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, fwd)
        return cam, fwd, right, up

    def splat(self, grid, droplets) -> np.ndarray:
        """Droplet masses as density on the render grid ``upsample`` times finer than ``grid`` (internal buffer)."""
        self._ensure(grid)
        splat_droplets(
            droplets.x, droplets.y, droplets.z, droplets.m, int(droplets.n), grid.h / self.params.upsample, self._fine
        )
        return self._fine

    def light_volume(self, grid, density) -> np.ndarray:
        """T_light on the render grid of ``density`` (internal buffer, overwritten by the next frame)."""
        density, h = self._render_grid(grid, density)
        tl = self._volumes[density.shape]
        lx, ly, lz = self.light_dir
        light_transmittance(density, h, self.extinction, lx, ly, lz, tl)
        return tl

    def _render_grid(self, grid, density):
        """``density`` as contiguous float64 and its cell size: on ``grid`` or on the render grid."""
        self._ensure(grid)
        density = np.ascontiguousarray(density, dtype=np.float64)
        if density.ndim != 3 or density.shape[0] % grid.nz or density.shape[0] // grid.nz == 0:
            raise ValueError(
                f"render: density has shape {density.shape}; the grid needs {grid.shape} "
                f"or {self.params.upsample} times finer"
            )
        u = density.shape[0] // grid.nz
        if density.shape != (grid.nz * u, grid.ny * u, grid.nx * u) or u not in (1, self.params.upsample):
            raise ValueError(
                f"render: density has shape {density.shape}; the grid needs {grid.shape} "
                f"or {self.params.upsample} times finer"
            )
        return density, grid.h / u

    def render_linear(self, grid, density) -> np.ndarray:
        """Linear RGB radiance (height, width, 3) of ``density`` (grid or render-grid shape); internal buffer.

        The per-pixel transmittance of the same frame is left in ``self.transmittance``.
        """
        p = self.params
        density, h = self._render_grid(grid, density)
        tl = self.light_volume(grid, density)
        cam, fwd, right, up = self._camera_frame(grid)
        occupied_box(density, h, self._occ)
        render_image(
            density,
            tl,
            h,
            self._occ,
            cam,
            fwd,
            right,
            up,
            math.tan(math.radians(p.fov) / 2.0),
            self.light_dir,
            self.light,
            self.ambient,
            self.water,
            float(p.g),
            self.extinction,
            float(p.albedo),
            float(p.step),
            float(p.min_transmittance),
            self.sky,
            self._rows,
            self.linear,
            self.transmittance,
            self._solid if self._has_solid else None,
            self._solid_box,
            float(grid.h),
            self.solid_color,
        )
        return self.linear

    def render(self, grid, steam, droplets=None) -> np.ndarray:
        """The frame as (height, width, 3) uint8; an internal buffer, overwritten by the next call.

        ``steam`` is the cell-centred density (nz, ny, nx); with ``upsample > 1`` and
        live droplets, their masses splatted on the finer render grid are drawn instead.
        """
        if steam.shape != grid.shape:
            raise ValueError(f"render: steam has shape {steam.shape}, the grid needs {grid.shape}")
        density = steam
        if self.params.upsample > 1 and droplets is not None and droplets.n > 0:
            density = self.splat(grid, droplets)
        tonemap(self.render_linear(grid, density), self._thresholds, self.image)
        return self.image
