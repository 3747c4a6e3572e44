"""Vorticity confinement against an independent numpy version (docs/model.md#vorticity-confinement):
omega = curl of the centre velocity by central differences (one-sided at walls, wrapped across
periodic sides), N = grad|omega| / |grad|omega||, f = epsilon h (N x omega)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.physics.forces import VorticityConfinement


def _d(a, axis, h, periodic):
    """d a / d(axis) of a (z, y, x) array: np.gradient's central and one-sided differences, or
    central differences through np.roll across a periodic axis; 0 along a one-cell axis."""
    n = a.shape[axis]
    if periodic and n > 2:
        return (np.roll(a, -1, axis) - np.roll(a, 1, axis)) / (2.0 * h)
    if n == 1:
        return np.zeros_like(a)
    return np.gradient(a, h, axis=axis, edge_order=1)


def _reference(u, v, w, h, eps, periodic):
    cx = 0.5 * (u[:, :, :-1] + u[:, :, 1:])
    cy = 0.5 * (v[:, :-1, :] + v[:, 1:, :])
    cz = 0.5 * (w[:-1] + w[1:])
    dx = lambda a: _d(a, 2, h, periodic)  # noqa: E731
    dy = lambda a: _d(a, 1, h, periodic)  # noqa: E731
    dz = lambda a: _d(a, 0, h, False)  # noqa: E731
    ox, oy, oz = dy(cz) - dz(cy), dz(cx) - dx(cz), dx(cy) - dy(cx)
    mag = np.sqrt(ox**2 + oy**2 + oz**2)
    ex, ey, ez = dx(mag), dy(mag), dz(mag)
    norm = np.sqrt(ex**2 + ey**2 + ez**2)
    safe = np.where(norm > 1e-30, norm, 1.0)
    nx_, ny_, nz_ = (np.where(norm > 1e-30, e / safe, 0.0) for e in (ex, ey, ez))
    f = eps * h * np.stack([ny_ * oz - nz_ * oy, nz_ * ox - nx_ * oz, nx_ * oy - ny_ * ox])
    return (ox, oy, oz, mag), f


@pytest.mark.parametrize(
    "shape, sides",
    [([9, 8, 7], "wall"), ([7, 5, 6], "periodic"), ([2, 3, 2], "wall"), ([1, 5, 4], "wall"), ([4, 1, 3], "periodic")],
)
def test_vorticity_and_confinement_force_match_numpy(shape, sides):
    g = MacGrid.from_shape(shape, 0.5, sides, "open")
    rng = np.random.default_rng(3)
    st = SimpleNamespace(**{c: rng.standard_normal(getattr(g, "shape_" + c)) for c in "uvw"})
    if sides == "periodic":  # the last face of a periodic axis is the first one
        st.u[:, :, -1] = st.u[:, :, 0]
        st.v[:, -1, :] = st.v[:, 0, :]
    u, v, w = st.u.copy(), st.v.copy(), st.w.copy()
    vc = VorticityConfinement(g, 0.7)
    vc.apply(st, 0.0)  # dt = 0: the faces stay as they were; the work arrays keep omega and the force
    (ox, oy, oz, mag), f = _reference(u, v, w, g.h, 0.7, sides == "periodic")
    fx, fy, fz, gx, gy, gz, gmag = vc.work
    for got, ref in zip((gx, gy, gz, gmag, fx, fy, fz), (ox, oy, oz, mag, *f)):
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12)
    assert np.array_equal(st.u, u) and np.array_equal(st.v, v) and np.array_equal(st.w, w)


def test_solid_body_rotation_has_uniform_vorticity_and_no_confinement_force():
    """u = -Omega (y - y0), v = Omega (x - x0): omega_z = 2 Omega, also at the walls (the
    differences are exact for linear fields), so |omega| is uniform and N, and the force, vanish.
    Omega = 1/4 keeps every value exact in binary: any rounding would give grad|omega| a direction."""
    g = MacGrid.from_shape([8, 6, 5], 1.0, "wall", "open")
    om = 0.25
    zc, yc, xc = (np.arange(n) + 0.5 for n in (g.nz, g.ny, g.nx))
    u = np.broadcast_to(-om * (yc[None, :, None] - 3.0), g.shape_u).copy()
    v = np.broadcast_to(om * (xc[None, None, :] - 4.0), g.shape_v).copy()
    w = np.zeros(g.shape_w)
    st = SimpleNamespace(u=u, v=v, w=w)
    vc = VorticityConfinement(g, 1.0)
    vc.apply(st, 0.1)
    fx, fy, fz, ox, oy, oz, mag = vc.work
    assert np.all(oz == 2 * om) and not ox.any() and not oy.any() and np.all(mag == 2 * om)
    assert not fx.any() and not fy.any() and not fz.any()
