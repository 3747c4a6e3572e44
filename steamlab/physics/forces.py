"""Body forces on the MAC velocity (stage 3 of docs/model.md#step-order, before advection).

- Buoyancy (2.3), Boussinesq: B = k_b (T - T_a) / T_a along +z, divided by rho
  (docs/model.md#density), applied on the w faces with T averaged from the two cells.
- External force f (e.g. wind), a constant acceleration vector, divided by rho.
- Breeze: a wind blowing through the box.  In sponge layers at both ends of the wind's axis
  (the far field upwind and downwind) the air is relaxed toward the wind velocity U over the
  time tau, du/dt = s(x) (U - u) / tau with s = 1 at the side falling linearly to 0 across
  the sponge's width, integrated exactly (u += (1 - exp(-s dt / tau)) (U - u)); between
  them the air carries the wind by itself.  The downwind sponge keeps a plume from drawing
  air in backwards through the lee side.  A body force alone would be projected out in a
  box with walls, or accelerate the air without bound through open sides.
- Vorticity confinement (appendix A): omega = curl v, N = grad|omega| / |grad|omega||,
  f_conf = epsilon h (N x omega), computed at cell centres and averaged onto faces.

All in grid units; each term is a separate object so a scene that switches one off
does not pay for it.  Across periodic sides (``px``, ``py`` flags) the differences and
the face averages wrap, and the seam face (first = last) gets its force; wall and open
boundary faces are left to the projection.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from steamlab.core.grid import MacGrid
from steamlab.kernels.jit import jit


@jit(parallel=True)
def _buoyancy(w, T, coef, T_a, dt):
    nz1, ny, nx = w.shape
    nz = nz1 - 1
    for k in prange(1, nz + 1):
        for j in range(ny):
            for i in range(nx):
                if k < nz:
                    Tf = 0.5 * (T[k - 1, j, i] + T[k, j, i])
                else:
                    Tf = T[nz - 1, j, i]
                w[k, j, i] += dt * coef * (Tf - T_a)


class Buoyancy:
    """w += dt k_b (T - T_a) / (T_a rho) on the interior and top w faces."""

    def __init__(self, k_b: float, T_a: float, rho: float):
        if T_a <= 0:
            raise ValueError(f"scene.T_a must be > 0 (buoyancy divides by it), got {T_a}")
        if rho <= 0:
            raise ValueError(f"scene.rho must be > 0, got {rho}")
        self.coef = k_b / (T_a * rho)
        self.T_a = T_a

    def apply(self, state, dt: float) -> None:
        _buoyancy(state.w, state.T, self.coef, self.T_a, dt)


@jit(parallel=True)
def _external(u, v, w, fx, fy, fz, dt, px, py):
    nz, ny, nx = u.shape[0], u.shape[1], u.shape[2] - 1
    for k in prange(nz):
        for j in range(ny):
            for i in range(0 if px else 1, nx):
                u[k, j, i] += dt * fx
            if px:
                u[k, j, nx] = u[k, j, 0]
    for k in prange(nz):
        for j in range(0 if py else 1, ny):
            for i in range(nx):
                v[k, j, i] += dt * fy
        if py:
            for i in range(nx):
                v[k, ny, i] = v[k, 0, i]
    for k in prange(1, nz + 1):
        for j in range(ny):
            for i in range(nx):
                w[k, j, i] += dt * fz


class ExternalForce:
    """A constant acceleration f / rho on every non-wall face (wind, docs/model.md#equations (2.2))."""

    def __init__(self, force, rho: float, grid: MacGrid | None = None):
        self.f = tuple(float(c) / rho for c in force)
        self.per = (grid.sides == "periodic") if grid is not None else False

    def apply(self, state, dt: float) -> None:
        fx, fy, fz = self.f
        _external(state.u, state.v, state.w, fx, fy, fz, dt, self.per, self.per)


@jit(parallel=True)
def _relax(a, weight, target):
    """a += weight (target - a), per face."""
    fa = a.ravel()
    fw = weight.ravel()
    for n in prange(fa.size):
        if fw[n] != 0.0:
            fa[n] += fw[n] * (target - fa[n])


class Breeze:
    """The wind of ``scene.breeze``: velocity U (h / time) relaxed in over tau (time) in sponges of
    ``width`` (a fraction of the extent) along the sides it blows in from and out through."""

    def __init__(self, velocity, relax: float, width: float, grid: MacGrid):
        self.U = tuple(float(c) for c in velocity)
        self.tau = float(relax)
        Lx, Ly, Lz = grid.extent
        h = grid.h

        def ramp(coord, L, U):  # 1 at both ends of a windy axis, 0 from width * L in; 0 for a calm axis
            if U == 0.0:
                return np.zeros_like(coord)
            d = np.minimum(coord, L - coord)
            return np.clip(1.0 - d / (width * L), 0.0, 1.0)

        def sponge(x, y):
            return np.maximum(ramp(x, Lx, self.U[0]), ramp(y, Ly, self.U[1]))

        xc, yc = (np.arange(grid.nx) + 0.5) * h, (np.arange(grid.ny) + 0.5) * h
        xf, yf = np.arange(grid.nx + 1) * h, np.arange(grid.ny + 1) * h
        self.s = {
            "u": np.broadcast_to(sponge(xf[None, :], yc[:, None]), grid.shape_u[1:]),
            "v": np.broadcast_to(sponge(xc[None, :], yf[:, None]), grid.shape_v[1:]),
            "w": np.broadcast_to(sponge(xc[None, :], yc[:, None]), grid.shape_w[1:]),
        }
        self.shapes = {"u": grid.shape_u, "v": grid.shape_v, "w": grid.shape_w}
        self.weight = {c: np.zeros(self.shapes[c]) for c in "uvw"}
        self._dt = None

    def apply(self, state, dt: float) -> None:
        if dt != self._dt:
            for c in "uvw":
                self.weight[c][...] = 1.0 - np.exp(-self.s[c][None] * dt / self.tau)
            self._dt = dt
        for c, U in zip("uvw", self.U):
            _relax(getattr(state, c), self.weight[c], U)


@jit(parallel=True)
def _centre_velocity(u, v, w, cx, cy, cz):
    nz, ny, nx = cx.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                cx[k, j, i] = 0.5 * (u[k, j, i] + u[k, j, i + 1])
                cy[k, j, i] = 0.5 * (v[k, j, i] + v[k, j + 1, i])
                cz[k, j, i] = 0.5 * (w[k, j, i] + w[k + 1, j, i])


@jit
def _span(i, n, periodic):
    """The neighbours (lo, hi) of index i on an axis of n cells and the factor f of the difference
    (a[hi] - a[lo]) * inv_h * f: central (0.5) inside and across a periodic wrap (n > 2),
    one-sided (1.0) at an end, 0 on a one-cell axis."""
    i = np.int64(i)  # a prange index may be unsigned; keep index arithmetic integral
    if periodic and n > 2:
        return (i - 1) % n, (i + 1) % n, 0.5
    lo = i - 1 if i > 0 else i
    hi = i + 1 if i < n - 1 else i
    return lo, hi, 0.5 if hi - lo == 2 else (1.0 if hi > lo else 0.0)


@jit
def _diff(a_hi, a_lo, inv_h, f):
    """The difference of :func:`_span` (exactly 0 on a one-cell axis)."""
    return 0.0 if f == 0.0 else (a_hi - a_lo) * inv_h * f


@jit
def _interior(k, j, nz, ny, nx):
    """[lo, hi): the cells of row (k, j) whose differences are all central (none: lo = hi = nx)."""
    if 0 < k < nz - 1 and 0 < j < ny - 1 and nx > 2:
        return 1, nx - 1
    return nx, nx


@jit(inline="always")
def _vorticity_cell(cx, cy, cz, ox, oy, oz, mag, inv_h, px, py, k, j, i):
    nz, ny, nx = cx.shape
    il, ih, fi = _span(i, nx, px)
    jl, jh, fj = _span(j, ny, py)
    kl, kh, fk = _span(k, nz, False)
    a = _diff(cz[k, jh, i], cz[k, jl, i], inv_h, fj) - _diff(cy[kh, j, i], cy[kl, j, i], inv_h, fk)
    b = _diff(cx[kh, j, i], cx[kl, j, i], inv_h, fk) - _diff(cz[k, j, ih], cz[k, j, il], inv_h, fi)
    c = _diff(cy[k, j, ih], cy[k, j, il], inv_h, fi) - _diff(cx[k, jh, i], cx[k, jl, i], inv_h, fj)
    ox[k, j, i] = a
    oy[k, j, i] = b
    oz[k, j, i] = c
    mag[k, j, i] = np.sqrt(a * a + b * b + c * c)


# The interior rows run without _span's end cases (the same arithmetic: central differences
# (a[+1] - a[-1]) * inv_h * 0.5, bit for bit), which LLVM vectorises: about 2.5x faster.


@jit(parallel=True)
def _vorticity(cx, cy, cz, ox, oy, oz, mag, inv_h, px, py):
    """omega = curl of the centre velocity (1/time) and |omega|, by central differences."""
    nz, ny, nx = cx.shape
    for kp in prange(nz):
        k = np.int64(kp)
        for j in range(ny):
            lo, hi = _interior(k, j, nz, ny, nx)
            if lo < hi:  # a loop over range(1, nx - 1), not range(lo, hi): that one ran 2x slower
                for i in range(1, nx - 1):
                    a = (cz[k, j + 1, i] - cz[k, j - 1, i]) * inv_h * 0.5 - (
                        cy[k + 1, j, i] - cy[k - 1, j, i]
                    ) * inv_h * 0.5
                    b = (cx[k + 1, j, i] - cx[k - 1, j, i]) * inv_h * 0.5 - (
                        cz[k, j, i + 1] - cz[k, j, i - 1]
                    ) * inv_h * 0.5
                    c = (cy[k, j, i + 1] - cy[k, j, i - 1]) * inv_h * 0.5 - (
                        cx[k, j + 1, i] - cx[k, j - 1, i]
                    ) * inv_h * 0.5
                    ox[k, j, i] = a
                    oy[k, j, i] = b
                    oz[k, j, i] = c
                    mag[k, j, i] = np.sqrt(a * a + b * b + c * c)
            for t in range(nx - (hi - lo)):  # the row's other cells, with _span's indices (one inlined copy)
                _vorticity_cell(cx, cy, cz, ox, oy, oz, mag, inv_h, px, py, k, j, t if t < lo else hi + t - lo)


@jit(inline="always")
def _confinement(ex, ey, ez, a, b, c, eps_h):
    """eps h (N x omega) with N = grad|omega| / |grad|omega|| (0 where the gradient vanishes)."""
    norm = np.sqrt(ex * ex + ey * ey + ez * ez)
    if norm > 1e-30:
        ex /= norm
        ey /= norm
        ez /= norm
    else:
        ex = 0.0
        ey = 0.0
        ez = 0.0
    return eps_h * (ey * c - ez * b), eps_h * (ez * a - ex * c), eps_h * (ex * b - ey * a)


@jit(inline="always")
def _force_cell(ox, oy, oz, mag, fx, fy, fz, eps_h, inv_h, px, py, k, j, i):
    nz, ny, nx = mag.shape
    il, ih, fi = _span(i, nx, px)
    jl, jh, fj = _span(j, ny, py)
    kl, kh, fk = _span(k, nz, False)
    ex = _diff(mag[k, j, ih], mag[k, j, il], inv_h, fi)
    ey = _diff(mag[k, jh, i], mag[k, jl, i], inv_h, fj)
    ez = _diff(mag[kh, j, i], mag[kl, j, i], inv_h, fk)
    fx[k, j, i], fy[k, j, i], fz[k, j, i] = _confinement(ex, ey, ez, ox[k, j, i], oy[k, j, i], oz[k, j, i], eps_h)


@jit(parallel=True)
def _confinement_force(ox, oy, oz, mag, fx, fy, fz, eps_h, inv_h, px, py):
    """The confinement force at the cell centres (length / time^2) from omega and |omega|."""
    nz, ny, nx = mag.shape
    for kp in prange(nz):
        k = np.int64(kp)
        for j in range(ny):
            lo, hi = _interior(k, j, nz, ny, nx)
            if lo < hi:
                for i in range(1, nx - 1):
                    ex = (mag[k, j, i + 1] - mag[k, j, i - 1]) * inv_h * 0.5
                    ey = (mag[k, j + 1, i] - mag[k, j - 1, i]) * inv_h * 0.5
                    ez = (mag[k + 1, j, i] - mag[k - 1, j, i]) * inv_h * 0.5
                    fx[k, j, i], fy[k, j, i], fz[k, j, i] = _confinement(
                        ex, ey, ez, ox[k, j, i], oy[k, j, i], oz[k, j, i], eps_h
                    )
            for t in range(nx - (hi - lo)):  # the row's other cells, with _span's indices (one inlined copy)
                _force_cell(ox, oy, oz, mag, fx, fy, fz, eps_h, inv_h, px, py, k, j, t if t < lo else hi + t - lo)


@jit(parallel=True)
def _faces_from_centres(u, v, w, fx, fy, fz, dt, px, py):
    nz, ny, nx = fx.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(1, nx):
                u[k, j, i] += dt * 0.5 * (fx[k, j, i - 1] + fx[k, j, i])
            if px:
                u[k, j, 0] += dt * 0.5 * (fx[k, j, nx - 1] + fx[k, j, 0])
                u[k, j, nx] = u[k, j, 0]
    for k in prange(nz):
        for j in range(1, ny):
            for i in range(nx):
                v[k, j, i] += dt * 0.5 * (fy[k, j - 1, i] + fy[k, j, i])
        if py:
            for i in range(nx):
                v[k, 0, i] += dt * 0.5 * (fy[k, ny - 1, i] + fy[k, 0, i])
                v[k, ny, i] = v[k, 0, i]
    for k in prange(1, nz + 1):
        for j in range(ny):
            for i in range(nx):
                if k < nz:
                    w[k, j, i] += dt * 0.5 * (fz[k - 1, j, i] + fz[k, j, i])
                else:
                    w[k, j, i] += dt * fz[nz - 1, j, i]


class VorticityConfinement:
    """f_conf = epsilon h (N x omega) (Fedkiw, Stam, Jensen 2001), work arrays preallocated."""

    def __init__(self, grid: MacGrid, epsilon: float, dtype=np.float64):
        if epsilon < 0:
            raise ValueError(f"scene.epsilon (vorticity confinement) must be >= 0, got {epsilon}")
        self.eps_h = epsilon * grid.h
        self.inv_h = 1.0 / grid.h
        self.per = grid.sides == "periodic"
        self.work = [np.zeros(grid.shape, dtype=dtype) for _ in range(7)]

    def apply(self, state, dt: float) -> None:
        cx, cy, cz, ox, oy, oz, mag = self.work
        fx, fy, fz = cx, cy, cz  # the centre velocity is spent once the vorticity is known
        _centre_velocity(state.u, state.v, state.w, cx, cy, cz)
        per = self.per
        _vorticity(cx, cy, cz, ox, oy, oz, mag, self.inv_h, per, per)
        _confinement_force(ox, oy, oz, mag, fx, fy, fz, self.eps_h, self.inv_h, per, per)
        _faces_from_centres(state.u, state.v, state.w, fx, fy, fz, dt, per, per)
