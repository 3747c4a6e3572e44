"""Solid obstacles (steamlab.physics.solids) in every stage that honours them, against independent answers.

- the masked projection (pressure=masked_mic0 and masked_mgpcg) against a sparse direct solve of the
  Poisson problem assembled here face by face from the definition (fluid cells only, Neumann at walls
  and solid faces, a p = 0 ghost beyond an open side or top, periodic wrap), and against ``iccg``
  without solids;
- masked_mgpcg's V-cycle: symmetric positive definite with solids, ``mgpcg``'s own without, and
  its iterations against masked_mic0's;
- invariants of the projection that hold exactly (a discrete curl is left alone, flux through
  every plane of a periodic channel, Pythagoras of the Helmholtz split);
- the masked explicit diffusion (conservation, no flux through a solid wall, the 1-D zero-flux
  reference, the unmasked path without solids);
- droplets stopped at solids (never inside one, no tunnelling, untouched away from them);
- the emitter's water mask and build_solids' error messages.
"""

from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components
from scipy.sparse.linalg import spsolve

from steamlab.core.grid import MacGrid
from steamlab.core.state import Droplets
from steamlab.diffusion.bc import RulesCache, apply_stencil
from steamlab.diffusion.explicit import Explicit, ExplicitParams
from steamlab.kernels.mac import divergence
from steamlab.noise.white import White, WhiteParams
from steamlab.physics.droplets import DropletPhysics
from steamlab.physics.emitter import Emitter
from steamlab.physics.solids import Solids, SolidsError, build_solids, max_closed_face_speed
from steamlab.pressure.iccg import IccgParams, IccgSolver
from steamlab.pressure.masked_mgpcg import MaskedMgpcg, MaskedMgpcgParams, MaskedMgWorkspace
from steamlab.pressure.masked_mic0 import MaskedMic0, MaskedMic0Params
from steamlab.pressure.mgpcg import MgpcgParams, MgpcgWorkspace

BOUNDARIES = list(itertools.product(("wall", "periodic", "open"), ("open", "wall")))
BC_IDS = [f"{s}-{t}" for s, t in BOUNDARIES]


# ---------------------------------------------------------------- geometries


def blocks_geometry(h=1.0, sides="wall", top="open"):
    """9 x 7 x 6: a block on the x = 0 side and the floor, a floating block, a block in the top corner."""
    g = MacGrid(9, 7, 6, h=h, sides=sides, top=top)
    cell = np.zeros(g.shape, np.uint8)
    cell[0:3, 2:5, 0:2] = 1  # touches the x = 0 side and the bottom
    cell[3:5, 1:3, 5:7] = 1  # floating
    cell[4:6, 5:7, 7:9] = 1  # touches the top, the y = Ly and the x = Lx side
    return g, cell


def cavities_geometry(h=0.5, sides="wall", top="open"):
    """10 x 8 x 6: a full-height wall at i = 4 (two halves of a walled box), a solid shell holding a
    sealed two-cell cavity and a sealed single fluid cell."""
    g = MacGrid(10, 8, 6, h=h, sides=sides, top=top)
    cell = np.zeros(g.shape, np.uint8)
    cell[:, :, 4] = 1
    cell[1:5, 2:6, 6:10] = 1
    cell[2, 3, 7:9] = 0  # a sealed cavity of two cells
    cell[3, 4, 8] = 0  # a sealed single cell
    return g, cell


def sealed_geometry(h=0.5, sides="wall", top="open"):
    """10 x 8 x 7: a solid shell touching the x = Lx side sealing a 3 x 3 x 3 fluid cavity off from
    every boundary (its pressure is free up to a constant even under an open top)."""
    g = MacGrid(10, 8, 7, h=h, sides=sides, top=top)
    cell = np.zeros(g.shape, np.uint8)
    cell[1:6, 1:6, 5:10] = 1
    cell[2:5, 2:5, 6:9] = 0
    return g, cell


def cup_geometry(h=0.5, sides="wall", top="open"):
    """16 x 12 x 16: a tube (a cup's wall) on the floor, open at its rim, and a lid over part of the
    top: four multigrid levels down to 2 x 3 x 2, whose coarse cells mix fluid and solid."""
    g = MacGrid(16, 12, 16, h=h, sides=sides, top=top)
    k, j, i = np.indices(g.shape)
    r2 = (i + 0.5 - 8.0) ** 2 + (j + 0.5 - 6.0) ** 2
    cell = ((r2 <= 20.0) & (r2 >= 8.0) & (k < 9)).astype(np.uint8)
    cell[15, :4, :] = 1  # a lid over a strip of the top
    return g, cell


GEOMETRIES = {
    "cup": lambda s, t: cup_geometry(0.5, s, t),
    "blocks": lambda s, t: blocks_geometry(1.0, s, t),
    "blocks-h0.37": lambda s, t: blocks_geometry(0.37, s, t),
    "cavities": lambda s, t: cavities_geometry(0.5, s, t),
    "sealed": lambda s, t: sealed_geometry(0.5, s, t),
}


# ---------------------------------------------------------------- the reference projection


def open_faces_np(g: MacGrid, cell):
    """Face masks (True: flow may cross) from the definition in steamlab/physics/solids.py."""
    fl = cell == 0
    nz, ny, nx = g.shape
    ou = np.zeros(g.shape_u, bool)
    ov = np.zeros(g.shape_v, bool)
    ow = np.zeros(g.shape_w, bool)
    ou[:, :, 1:nx] = fl[:, :, :-1] & fl[:, :, 1:]
    ov[:, 1:ny, :] = fl[:, :-1, :] & fl[:, 1:, :]
    ow[1:nz] = fl[:-1] & fl[1:]
    if g.sides == "periodic":
        ou[:, :, 0] = ou[:, :, nx] = fl[:, :, 0] & fl[:, :, nx - 1]
        ov[:, 0, :] = ov[:, ny, :] = fl[:, 0, :] & fl[:, ny - 1, :]
    elif g.sides == "open":
        ou[:, :, 0], ou[:, :, nx] = fl[:, :, 0], fl[:, :, nx - 1]
        ov[:, 0, :], ov[:, ny, :] = fl[:, 0, :], fl[:, ny - 1, :]
    if g.top == "open":
        ow[nz] = fl[nz - 1]
    return ou, ov, ow


def faces_np(g: MacGrid, cell):
    """Every open face once: (array name, index, lower cell or -1, upper cell or -1) with flat
    cell indices; -1 is the p = 0 ghost beyond an open side or top.  A periodic side's face is
    listed once, as its first face (the last one is its copy)."""
    nz, ny, nx = g.shape
    ou, ov, ow = open_faces_np(g, cell)

    def c(k, j, i):
        return (k * ny + j) * nx + i

    out = []
    for k, j, i in itertools.product(range(nz), range(ny), range(nx + 1)):
        if not ou[k, j, i]:
            continue
        if 0 < i < nx:
            out.append(("u", (k, j, i), c(k, j, i - 1), c(k, j, i)))
        elif g.sides == "periodic":
            if i == 0:
                out.append(("u", (k, j, 0), c(k, j, nx - 1), c(k, j, 0)))
        else:  # open
            out.append(("u", (k, j, i), -1 if i == 0 else c(k, j, nx - 1), c(k, j, 0) if i == 0 else -1))
    for k, j, i in itertools.product(range(nz), range(ny + 1), range(nx)):
        if not ov[k, j, i]:
            continue
        if 0 < j < ny:
            out.append(("v", (k, j, i), c(k, j - 1, i), c(k, j, i)))
        elif g.sides == "periodic":
            if j == 0:
                out.append(("v", (k, 0, i), c(k, ny - 1, i), c(k, 0, i)))
        else:
            out.append(("v", (k, j, i), -1 if j == 0 else c(k, ny - 1, i), c(k, 0, i) if j == 0 else -1))
    for k, j, i in itertools.product(range(nz + 1), range(ny), range(nx)):
        if not ow[k, j, i]:
            continue
        if 0 < k < nz:
            out.append(("w", (k, j, i), c(k - 1, j, i), c(k, j, i)))
        else:  # the open top
            out.append(("w", (k, j, i), c(nz - 1, j, i), -1))
    return out


def reference_projection(g: MacGrid, cell, u, v, w, dt, rho):
    """(u, v, w, p, component labels, anchored per component) by a sparse direct solve."""
    nz, ny, nx = g.shape
    vel = {"u": u.copy(), "v": v.copy(), "w": w.copy()}
    if g.sides == "periodic":  # the last face of a periodic side is a copy of the first
        vel["u"][:, :, nx] = vel["u"][:, :, 0]
        vel["v"][:, ny, :] = vel["v"][:, 0, :]
    faces = faces_np(g, cell)
    n = g.ncells
    rows, cols, vals = [], [], []
    outflow = np.zeros(n)
    anchored_cell = np.zeros(n, bool)
    for name, idx, lo, hi in faces:
        f = vel[name][idx]
        for a, sgn in ((lo, 1.0), (hi, -1.0)):
            if a >= 0:
                rows.append(a), cols.append(a), vals.append(1.0)
                outflow[a] += sgn * f
        if lo >= 0 and hi >= 0:
            rows += [lo, hi]
            cols += [hi, lo]
            vals += [-1.0, -1.0]
        else:
            anchored_cell[lo if lo >= 0 else hi] = True
    fluid = (cell == 0).ravel()
    a = sp.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()
    b = -(rho * g.h / dt) * outflow
    ncomp, labels = connected_components(a, directed=False)
    anchored = np.zeros(ncomp, bool)
    np.logical_or.at(anchored, labels, anchored_cell)
    a = a.tolil()
    for comp in range(ncomp):
        # a closed region (a solid cell, with no open face, is one too): p up to a constant, pin one cell
        if not anchored[comp]:
            first = np.flatnonzero(labels == comp)[0]
            a.rows[first], a.data[first] = [first], [1.0]
            b[first] = 0.0
    p = spsolve(a.tocsr(), b)
    assert np.all(p[~fluid] == 0.0)
    s = dt / (rho * g.h)
    ou, ov, ow = open_faces_np(g, cell)
    for name, mask in (("u", ou), ("v", ov), ("w", ow)):
        vel[name][~mask] = 0.0
    for name, idx, lo, hi in faces:
        plo = p[lo] if lo >= 0 else 0.0
        phi = p[hi] if hi >= 0 else 0.0
        vel[name][idx] -= s * (phi - plo)
    if g.sides == "periodic":
        vel["u"][:, :, nx] = vel["u"][:, :, 0]
        vel["v"][:, ny, :] = vel["v"][:, 0, :]
    return vel["u"], vel["v"], vel["w"], p.reshape(g.shape), labels.reshape(g.shape), anchored


def random_velocity(g, seed):
    rng = np.random.default_rng(seed)
    return tuple(rng.standard_normal(g.zeros(loc).shape) for loc in "uvw")


def fluid_divergence(g, cell, u, v, w):
    d = np.zeros(g.shape)
    divergence(u, v, w, 1.0 / g.h, d)
    return np.abs(d[cell == 0]).max()


def masked_copy(g, cell, u, v, w):
    """The input as the projection sees it: periodic copies made, the faces that are not open zeroed."""
    u, v, w = u.copy(), v.copy(), w.copy()
    if g.sides == "periodic":
        u[:, :, -1] = u[:, :, 0]
        v[:, -1, :] = v[:, 0, :]
    for a, m in zip((u, v, w), open_faces_np(g, cell)):
        a[~m] = 0.0
    return u, v, w


# ---------------------------------------------------------------- 1. the projection


MASKED = {
    "masked_mic0": lambda g, sol, tol: MaskedMic0(MaskedMic0Params(tol=tol, max_iter=5000), grid=g, solids=sol),
    "masked_mgpcg": lambda g, sol, tol: MaskedMgpcg(MaskedMgpcgParams(tol=tol), grid=g, solids=sol),
}


@pytest.mark.parametrize("solver", list(MASKED))
@pytest.mark.parametrize("geom", list(GEOMETRIES))
@pytest.mark.parametrize("sides,top", BOUNDARIES, ids=BC_IDS)
def test_masked_projection_matches_sparse_direct_solve(geom, sides, top, solver):
    g, cell = GEOMETRIES[geom](sides, top)
    sol = Solids.from_mask(g, cell)
    # the kernels' face masks are the definition's
    for mine, theirs in zip(open_faces_np(g, cell), (sol.fu, sol.fv, sol.fw)):
        np.testing.assert_array_equal(theirs, mine.astype(np.uint8))
    u0, v0, w0 = random_velocity(g, seed=7)
    dt, rho = 0.05, 1.3
    ur, vr, wr, pr, labels, anchored = reference_projection(g, cell, u0, v0, w0, dt, rho)
    u, v, w = u0.copy(), v0.copy(), w0.copy()
    p = np.zeros(g.shape)
    st = MASKED[solver](g, sol, 1e-12).project(g, u, v, w, dt, rho, p)
    assert st.converged, st
    for name, mine, ref in (("u", u, ur), ("v", v, vr), ("w", w, wr)):
        np.testing.assert_allclose(mine, ref, rtol=0, atol=1e-9, err_msg=name)
    # the pressure: unique where a boundary holds it, else up to a constant per closed region
    scale = np.abs(pr).max()
    pc, prc = p.copy(), pr.copy()
    fluid = cell == 0
    for comp in range(len(anchored)):
        sel = (labels == comp) & fluid
        if not anchored[comp] and sel.any():
            assert abs(pc[sel].mean()) < 1e-12 * scale  # p has zero mean in each closed region
            pc[sel] -= pc[sel].mean()
            prc[sel] -= prc[sel].mean()
    np.testing.assert_allclose(pc, prc, rtol=0, atol=1e-9 * scale)
    assert np.all(p[cell == 1] == 0.0)
    # divergence free in every fluid cell, relative to the initial divergence
    d0 = fluid_divergence(g, cell, *masked_copy(g, cell, u0, v0, w0))
    assert fluid_divergence(g, cell, u, v, w) < 1e-9 * d0
    # every face that is not open is exactly zero
    for a, m in zip((u, v, w), open_faces_np(g, cell)):
        assert np.all(a[~m] == 0.0)
    assert max_closed_face_speed(u, v, w, sol.fu, sol.fv, sol.fw) == 0.0
    if sides == "periodic":
        assert np.array_equal(u[:, :, -1], u[:, :, 0]) and np.array_equal(v[:, -1, :], v[:, 0, :])
    # Helmholtz: the removed part (a gradient) is orthogonal to the divergence-free part, per open face
    um, vm, wm = masked_copy(g, cell, u0, v0, w0)
    total = face_inner(g, (um, vm, wm), (um, vm, wm))
    assert abs(face_inner(g, (u, v, w), (um - u, vm - v, wm - w))) < 1e-10 * total


def face_inner(g, a, b):
    """sum over the faces of a . b, a periodic side's face counted once."""
    per = g.sides == "periodic"
    cut = (np.s_[:, :, :-1] if per else np.s_[...], np.s_[:, :-1, :] if per else np.s_[...], np.s_[...])
    return sum(float(np.sum(x[c] * y[c])) for x, y, c in zip(a, b, cut))


# ---------------------------------------------------------------- 2. no solids: the same as iccg


@pytest.mark.parametrize("empty", ["none", "zero-mask"])
@pytest.mark.parametrize("sides,top", BOUNDARIES, ids=BC_IDS)
def test_masked_mic0_without_solids_is_iccg(sides, top, empty):
    g = MacGrid(7, 6, 5, h=0.7, sides=sides, top=top)
    sol = None if empty == "none" else Solids.from_mask(g, np.zeros(g.shape, np.uint8))
    u0, v0, w0 = random_velocity(g, seed=3)
    dt, rho = 0.04, 1.1
    a = [x.copy() for x in (u0, v0, w0)]
    b = [x.copy() for x in (u0, v0, w0)]
    pa, pb = np.zeros(g.shape), np.zeros(g.shape)
    sa = MaskedMic0(MaskedMic0Params(tol=1e-12), grid=g, solids=sol).project(g, *a, dt, rho, pa)
    sb = IccgSolver(IccgParams(tol=1e-12), grid=g).project(g, *b, dt, rho, pb)
    assert sa.converged and sb.converged
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-10)
    if g.closed:
        pa, pb = pa - pa.mean(), pb - pb.mean()
    np.testing.assert_allclose(pa, pb, rtol=0, atol=1e-10 * np.abs(pb).max())


# ---------------------------------------------------------------- 2b. masked_mgpcg's V-cycle


def _preconditioned(ws, params, vecs):
    zs = []
    for a in vecs:
        z = np.zeros(a.shape)
        rz = ws.apply_preconditioner(a, z, params)
        assert rz == pytest.approx(float(np.vdot(a, z)), rel=1e-12)
        zs.append(z)
    return zs


@pytest.mark.parametrize("band", [0, 2])
@pytest.mark.parametrize("geom", ["cup", "cavities", "sealed", "blocks"])
@pytest.mark.parametrize("sides,top", BOUNDARIES, ids=BC_IDS)
def test_masked_vcycle_is_a_symmetric_positive_definite_preconditioner(geom, sides, top, band):
    """Symmetric and positive on the vectors A can produce (zero sum over each closed region, 0 in
    the solid cells), and linear, with and without extra sweeps of the rows beside solids; the
    levels: cup 4 (dense 2 x 3 x 2), cavities 2 (dense), sealed 1 (560 cells: smoothed), blocks 1
    (dense: the exact inverse)."""
    g, cell = GEOMETRIES[geom](sides, top)
    sol = Solids.from_mask(g, cell)
    ws = MaskedMgWorkspace(g, sol)
    params = MaskedMgpcgParams(boundary_sweeps=band)
    rng = np.random.default_rng(11)
    vecs = []
    for _ in range(3):
        a = rng.standard_normal(g.shape) * (cell == 0)
        for r in range(ws.n_regions):
            sel = ws.region == r
            a[sel] -= a[sel].mean()
        vecs.append(a)
    zs = _preconditioned(ws, params, vecs)
    for i in range(3):
        assert float(np.vdot(vecs[i], zs[i])) > 0.0
        for j in range(i):
            lhs, rhs = float(np.vdot(zs[i], vecs[j])), float(np.vdot(vecs[i], zs[j]))
            assert abs(lhs - rhs) <= 1e-12 * np.sqrt(np.vdot(zs[i], vecs[i]) * np.vdot(zs[j], vecs[j]))
    (z,) = _preconditioned(ws, params, [vecs[0] + 2.0 * vecs[1]])
    np.testing.assert_allclose(z, zs[0] + 2.0 * zs[1], rtol=0, atol=1e-12 * np.abs(z).max())
    if ws.dense and ws.nlev == 1:  # a dense-only hierarchy is the exact (pseudo-)inverse
        az = np.zeros(g.shape)
        from steamlab.pressure.masked import matvec_dot

        matvec_dot(zs[0], az, sol.fu, sol.fv, sol.fw, ws.diag, ws.plain, ws.bx, ws.by, np.zeros(g.nz))
        np.testing.assert_allclose(az, vecs[0], rtol=0, atol=1e-10 * np.abs(vecs[0]).max())


def cup_geometry_32(sides="wall", top="open"):
    """32 x 24 x 20 with a cup: a tube of solid cells on the floor, with five levels of rows."""
    g = MacGrid(32, 24, 20, h=1.0, sides=sides, top=top)
    k, j, i = np.indices(g.shape)
    r2 = (i + 0.5 - 14.0) ** 2 + (j + 0.5 - 12.0) ** 2
    return g, ((r2 <= 64.0) & (r2 >= 30.0) & (k < 9)).astype(np.uint8)


@pytest.mark.parametrize("geom", ["cup32", "cup", "cavities", "sealed", "blocks"])
@pytest.mark.parametrize("sides,top", BOUNDARIES, ids=BC_IDS)
def test_plain_rows_give_the_general_stencils_bits(geom, sides, top):
    """The plain rows' fast path (:func:`steamlab.pressure.masked.plain_rows`) of the sweeps, the
    residual and the matrix-vector product gives the general path's result to the last bit, on
    every level of the hierarchy (fractional coarse weights included), and it is taken: the cup
    has plain rows and rows beside the solids on its finest level."""
    from steamlab.pressure import masked_mgpcg as mm
    from steamlab.pressure.masked import matvec_dot, residual

    g, cell = cup_geometry_32(sides, top) if geom == "cup32" else GEOMETRIES[geom](sides, top)
    sol = Solids.from_mask(g, cell)
    ws = MaskedMgWorkspace(g, sol)
    np.testing.assert_array_equal(ws.plain, mm.rows(ws.plains, ws.offr, ws.dims, 0))
    if geom == "cup32":
        assert 0.3 < ws.plain.mean() < 0.95
    rng = np.random.default_rng(3)
    partial = np.zeros(g.nz)
    for lv in range(ws.nlev):
        x0 = rng.standard_normal(ws.shapes[lv])
        b = rng.standard_normal(ws.shapes[lv])
        fu, fv, fw = (
            mm.faces(buf, off, ws.dims, lv, a)
            for a, (buf, off) in enumerate(((ws.wus, ws.offu), (ws.wvs, ws.offv), (ws.wws, ws.offw)))
        )
        d, inv_d = ws._view(ws.ds, lv), ws._view(ws.ids, lv)
        plain = mm.rows(ws.plains, ws.offr, ws.dims, lv)
        out = {}
        for flags in (plain, np.zeros_like(plain)):
            got = []
            for sweep in (mm.sweep_forward, mm.sweep_backward):
                for band in (False, True):
                    x = x0.copy()
                    sweep(x, b, inv_d, fu, fv, fw, flags, ws.bx, ws.by, band and flags is plain)
                    got.append(x)
            r = np.zeros(x0.shape)
            got.append(residual(b, x0, r, fu, fv, fw, d, flags, ws.bx, ws.by, partial))
            got.append(r)
            r = np.zeros(x0.shape)
            got.append(matvec_dot(x0, r, fu, fv, fw, d, flags, ws.bx, ws.by, partial))
            got.append(r)
            out[flags is plain] = got
        fast, general = out[True], out[False]
        for m in (0, 2, 4, 5, 6, 7):  # the full sweeps, the residual and the product
            np.testing.assert_array_equal(fast[m], general[m])
        # a band sweep relaxes only the rows beside solids: the plain rows keep their values, and
        # the colour it relaxes last solves its own equations (its neighbours are final)
        band_rows = np.repeat(plain[:, :, None] == 0, x0.shape[2], axis=2)
        k, j, i = np.indices(x0.shape)
        for m, last_colour in ((1, 1), (3, 0)):
            np.testing.assert_array_equal(fast[m][~band_rows], x0[~band_rows])
            ax = np.zeros(x0.shape)
            matvec_dot(fast[m], ax, fu, fv, fw, d, plain, ws.bx, ws.by, partial)
            sel = band_rows & ((i + j + k) % 2 == last_colour)
            if g.sides != "periodic":  # an odd periodic row's two end cells share a colour
                np.testing.assert_allclose(ax[sel], b[sel], rtol=0, atol=1e-12 * np.abs(b).max())


@pytest.mark.parametrize("shape", [(16, 8, 12), (10, 12, 14), (8, 8, 8)])
@pytest.mark.parametrize("sides,top", BOUNDARIES, ids=BC_IDS)
def test_masked_vcycle_without_solids_is_mgpcgs(shape, sides, top):
    """Without solids every level's weights are 1, so the V-cycle is mgpcg's (independently
    tested in tests/kernels/test_pressure_iterative.py), up to the rounding of its other form of
    the Gauss-Seidel update."""
    g = MacGrid(shape[2], shape[1], shape[0], h=0.3, sides=sides, top=top)
    ws = MaskedMgWorkspace(g, None)
    box = MgpcgWorkspace(g)
    assert ws.shapes == box.shapes
    a = np.random.default_rng(2).standard_normal(g.shape)
    if g.closed:
        a -= a.mean()
    (zm,) = _preconditioned(ws, MaskedMgpcgParams(), [a])
    zb = np.zeros(g.shape)
    box.apply_preconditioner(a, zb, MgpcgParams())
    np.testing.assert_allclose(zm, zb, rtol=0, atol=1e-12 * np.abs(zb).max())


def test_masked_mgpcg_takes_a_fraction_of_masked_mic0s_iterations():
    """On the cup at 32 x 32 x 32 (five levels), from p = 0 to 1e-8: the multigrid's iterations
    stay small where modified IC(0)'s grow with the grid (measured on 2026-12-22: 10 against 49)."""
    g = MacGrid(32, 32, 32, h=1.0)
    k, j, i = np.indices(g.shape)
    r2 = (i + 0.5 - 16.0) ** 2 + (j + 0.5 - 16.0) ** 2
    cell = ((r2 <= 64.0) & (r2 >= 36.0) & (k < 11)).astype(np.uint8)
    sol = Solids.from_mask(g, cell)
    its = {}
    for name in MASKED:
        u, v, w = random_velocity(g, seed=5)
        st = MASKED[name](g, sol, 1e-8).project(g, u, v, w, 0.1, 1.0, np.zeros(g.shape))
        assert st.converged and st.residual <= 1e-8
        assert fluid_divergence(g, cell, u, v, w) < 1e-6
        its[name] = st.iterations
    print(f"\niterations to 1e-8 on the 32^3 cup: {its}")
    assert its["masked_mgpcg"] <= 20 and its["masked_mgpcg"] * 3 < its["masked_mic0"]


@pytest.mark.parametrize("with_solids", [False, True])
@pytest.mark.parametrize("sides,top", BOUNDARIES, ids=BC_IDS)
def test_dt_zero_only_zeroes_the_closed_faces(sides, top, with_solids):
    g, cell = blocks_geometry(1.0, sides, top)
    if not with_solids:
        cell[...] = 0
    sol = Solids.from_mask(g, cell) if with_solids else None
    u0, v0, w0 = random_velocity(g, seed=5)
    if sides == "periodic":  # consistent periodic copies, so zeroing is the only change left
        u0[:, :, -1] = u0[:, :, 0]
        v0[:, -1, :] = v0[:, 0, :]
    u, v, w = u0.copy(), v0.copy(), w0.copy()
    p0 = np.random.default_rng(1).standard_normal(g.shape)
    p = p0.copy()
    st = MaskedMic0(MaskedMic0Params(tol=1e-12), grid=g, solids=sol).project(g, u, v, w, 0.0, 1.0, p)
    assert st.iterations == 0
    for a, a0, m in zip((u, v, w), (u0, v0, w0), open_faces_np(g, cell)):
        assert np.array_equal(a[m], a0[m])
        assert np.all(a[~m] == 0.0)
    assert not w[0].any() and w0[0].all()  # the bottom at least was zeroed
    assert np.array_equal(p, p0)


# ---------------------------------------------------------------- 3. invariants


def discrete_curl(g, cell, seed):
    """A field that is discretely divergence free by construction: unit circulations around the
    interior grid edges whose four cells are all fluid (so every face it touches is open)."""
    rng = np.random.default_rng(seed)
    nz, ny, nx = g.shape
    fl = cell == 0
    u, v, w = g.zeros("u"), g.zeros("v"), g.zeros("w")
    for k, j, i in itertools.product(range(nz), range(1, ny), range(1, nx)):  # z-edges at (x_i, y_j)
        if fl[k, j - 1, i - 1] and fl[k, j - 1, i] and fl[k, j, i - 1] and fl[k, j, i]:
            a = rng.standard_normal()
            u[k, j - 1, i] += a
            u[k, j, i] -= a
            v[k, j, i - 1] -= a
            v[k, j, i] += a
    for k, j, i in itertools.product(range(1, nz), range(1, ny), range(nx)):  # x-edges at (y_j, z_k)
        if fl[k - 1, j - 1, i] and fl[k - 1, j, i] and fl[k, j - 1, i] and fl[k, j, i]:
            a = rng.standard_normal()
            v[k - 1, j, i] += a
            v[k, j, i] -= a
            w[k, j - 1, i] -= a
            w[k, j, i] += a
    for k, j, i in itertools.product(range(1, nz), range(ny), range(1, nx)):  # y-edges at (x_i, z_k)
        if fl[k - 1, j, i - 1] and fl[k - 1, j, i] and fl[k, j, i - 1] and fl[k, j, i]:
            a = rng.standard_normal()
            w[k, j, i - 1] += a
            w[k, j, i] -= a
            u[k - 1, j, i] -= a
            u[k, j, i] += a
    return u, v, w


@pytest.mark.parametrize("geom", ["blocks-h0.37", "cavities", "sealed"])
@pytest.mark.parametrize("sides,top", BOUNDARIES, ids=BC_IDS)
def test_divergence_free_field_is_left_alone(geom, sides, top):
    g, cell = GEOMETRIES[geom](sides, top)
    sol = Solids.from_mask(g, cell)
    u0, v0, w0 = discrete_curl(g, cell, seed=2)
    assert np.abs(u0).max() > 0.5
    assert fluid_divergence(g, cell, u0, v0, w0) < 1e-13 / g.h  # by construction (round-off)
    for a, m in zip((u0, v0, w0), open_faces_np(g, cell)):
        assert np.all(a[~m] == 0.0)
    u, v, w = u0.copy(), v0.copy(), w0.copy()
    p = np.zeros(g.shape)
    st = MaskedMic0(MaskedMic0Params(tol=1e-12), grid=g, solids=sol).project(g, u, v, w, 0.05, 1.0, p)
    # b is round-off only: each closed region's sum of it must be made exactly zero, or CG diverges
    assert st.converged, st
    assert np.abs(p).max() < 1e-10
    for a, a0 in zip((u, v, w), (u0, v0, w0)):
        np.testing.assert_allclose(a, a0, rtol=0, atol=1e-12)


def test_uniform_flow_without_obstacle_in_periodic_box_is_exactly_unchanged():
    g = MacGrid(8, 6, 5, sides="periodic", top="wall")
    u = np.full(g.shape_u, 0.7)
    v, w = g.zeros("v"), g.zeros("w")
    p = np.ones(g.shape)
    MaskedMic0(MaskedMic0Params(tol=1e-12), grid=g, solids=None).project(g, u, v, w, 0.1, 1.0, p)
    assert np.all(u == 0.7) and not v.any() and not w.any()
    assert not p.any()


def test_uniform_flow_past_a_block_conserves_flux_through_every_plane():
    g = MacGrid(10, 6, 5, h=0.5, sides="periodic", top="wall")
    cell = np.zeros(g.shape, np.uint8)
    cell[1:3, 2:4, 4:6] = 1  # mirror symmetric in y (j -> 5 - j)
    sol = Solids.from_mask(g, cell)
    U = 0.7
    u = np.full(g.shape_u, U)
    v, w = g.zeros("v"), g.zeros("w")
    p = np.zeros(g.shape)
    st = MaskedMic0(MaskedMic0Params(tol=1e-13), grid=g, solids=sol).project(g, u, v, w, 0.1, 1.0, p)
    assert st.converged
    # no face of the block carries flow
    s = cell == 1
    assert not u[:, :, :-1][s].any() and not u[:, :, 1:][s].any()
    assert not v[:, :-1][s].any() and not v[:, 1:][s].any()
    assert not w[:-1][s].any() and not w[1:][s].any()
    # the flux through every x-plane is the same; none net through any y- or z-plane
    fx = u.sum(axis=(0, 1)) * g.h**2
    assert np.ptp(fx) < 1e-10 * U * g.ny * g.nz * g.h**2
    assert 0.0 < fx[0] < U * g.ny * g.nz * g.h**2  # the block holds the flow back
    assert np.abs(v.sum(axis=(0, 2))).max() < 1e-10
    assert np.abs(w.sum(axis=(1, 2))).max() < 1e-10
    # the mirror symmetry of the geometry is the flow's
    np.testing.assert_allclose(u, u[:, ::-1, :], atol=1e-10)
    np.testing.assert_allclose(v, -v[:, ::-1, :], atol=1e-10)


# ---------------------------------------------------------------- 4. masked explicit diffusion


def explicit(g, sol):
    return Explicit(ExplicitParams(), grid=g, solids=sol)


def coefficient(g, seed, lo=0.1, hi=0.3):
    return np.random.default_rng(seed).uniform(lo, hi, g.shape)


@pytest.mark.parametrize("coeff_kind", ["float", "array"])
@pytest.mark.parametrize("sides,top", BOUNDARIES, ids=BC_IDS)
def test_masked_diffusion_conserves_and_keeps_solids(sides, top, coeff_kind):
    g, cell = blocks_geometry(1.0, sides, top)
    sol = Solids.from_mask(g, cell)
    rng = np.random.default_rng(4)
    q = rng.uniform(0.0, 1.0, g.shape)
    q[cell == 1] = rng.uniform(50.0, 60.0, sol.count)  # hot solids that must not leak
    coeff = 0.3 if coeff_kind == "float" else coefficient(g, 9)
    out = g.zeros()
    ex = explicit(g, sol)
    x = q.copy()
    for _ in range(10):
        st = ex.diffuse(g, x, coeff, 1.0, out)
        assert st.iterations == 2  # dt = 1 > 0.9 h^2 / (6 * 0.3): sub-stepped
        x, out = out, x
    fl = cell == 0
    assert abs(x[fl].sum() - q[fl].sum()) < 1e-12 * q[fl].sum()
    assert np.array_equal(x[cell == 1], q[cell == 1])
    assert x[fl].max() <= q[fl].max() and x[fl].min() >= q[fl].min()  # convex combinations: no solid heat
    # the fluid result does not depend on what the solid cells hold (value or coefficient)
    q2 = q.copy()
    q2[cell == 1] = -7.0
    coeff2 = coeff
    if coeff_kind == "array":
        coeff2 = coeff.copy()
        coeff2[cell == 1] = 0.15
    y = q2.copy()
    out2 = g.zeros()
    for _ in range(10):
        ex.diffuse(g, y, coeff2, 1.0, out2)
        y, out2 = out2, y
    assert np.array_equal(y[fl], x[fl])


@pytest.mark.parametrize("sides", ["wall", "periodic", "open"])
def test_a_full_solid_wall_lets_no_heat_across(sides):
    g = MacGrid(12, 5, 4, h=0.5, sides=sides, top="open")
    cell = np.zeros(g.shape, np.uint8)
    cell[:, :, 6] = 1
    if sides == "periodic":
        cell[:, :, 0] = 1  # the periodic wrap is closed too
    sol = Solids.from_mask(g, cell)
    rng = np.random.default_rng(8)
    q = np.full(g.shape, 0.3)
    q[:, :, :6] = rng.uniform(1.0, 2.0, (g.nz, g.ny, 6))  # hot left half
    q[cell == 1] = 9.0  # a hot wall
    cold = np.zeros(g.shape, bool)
    cold[:, :, 7:] = True
    ex = explicit(g, sol)
    out = g.zeros()
    x = q.copy()
    for n in range(40):
        coeff = 0.05 if n % 2 else coefficient(g, n, 0.01, 0.05)
        ex.diffuse(g, x, coeff, 0.3, out)
        x, out = out, x
    assert np.all(x[cold] == 0.3)
    assert np.all(x[cell == 1] == 9.0)
    hot = (cell == 0) & ~cold
    assert abs(x[hot].sum() - q[hot].sum()) < 1e-12 * q[hot].sum()
    assert np.ptp(x[hot]) < np.ptp(q[hot])  # it did diffuse


@pytest.mark.parametrize("coeff_kind", ["float", "array"])
@pytest.mark.parametrize("sides,top", BOUNDARIES, ids=BC_IDS)
def test_no_solids_is_the_unmasked_path(sides, top, coeff_kind):
    g = MacGrid(8, 6, 5, h=0.5, sides=sides, top=top)
    rng = np.random.default_rng(6)
    q = rng.uniform(0.0, 1.0, g.shape)
    coeff = 0.2 if coeff_kind == "float" else coefficient(g, 2, 0.05, 0.2)
    dt = 0.6
    d_max = 0.2 if coeff_kind == "float" else coeff.max()
    n_sub = math.ceil(dt / (0.9 * g.h**2 / (6.0 * d_max)))
    assert n_sub > 1
    # the unmasked path by hand: the default rules' stencil, sub-step by sub-step
    rules = RulesCache().get(g, None, "c", g.shape)
    ref = q.copy()
    tmp = g.zeros()
    lam = (dt / n_sub) / g.h**2
    for _ in range(n_sub):
        apply_stencil(rules, ref, coeff, lam, lam, tmp)
        ref, tmp = tmp, ref
    out_none = g.zeros()
    st = explicit(g, None).diffuse(g, q, coeff, dt, out_none)
    assert st.iterations == n_sub
    assert np.array_equal(out_none, ref)
    out_zero = g.zeros()
    explicit(g, Solids.from_mask(g, np.zeros(g.shape, np.uint8))).diffuse(g, q, coeff, dt, out_zero)
    np.testing.assert_allclose(out_zero, ref, rtol=0, atol=1e-14)
    assert not np.array_equal(ref, q)


@pytest.mark.parametrize("coeff_kind", ["float", "array"])
@pytest.mark.parametrize("h", [1.0, 0.3])
def test_one_dimensional_diffusion_between_two_solid_walls(h, coeff_kind):
    nx = 14
    g = MacGrid(nx, 3, 2, h=h, sides="periodic", top="open")
    cell = np.zeros(g.shape, np.uint8)
    cell[:, :, 0] = cell[:, :, nx - 1] = 1
    sol = Solids.from_mask(g, cell)
    rng = np.random.default_rng(12)
    q1 = rng.uniform(0.0, 1.0, nx)
    q1[0], q1[-1] = 5.0, -5.0  # the walls
    d1 = rng.uniform(0.05, 0.2, nx) if coeff_kind == "array" else np.full(nx, 0.2)
    coeff = np.broadcast_to(d1, g.shape).copy() if coeff_kind == "array" else 0.2
    dt = 0.5 * h * h / (6.0 * d1.max())
    lam = dt / h**2
    ref = q1.copy()
    x = np.broadcast_to(q1, g.shape).copy()
    out = g.zeros()
    ex = explicit(g, sol)
    for _ in range(60):
        # the 1-D zero-flux reference on cells 1 .. nx - 2
        r = ref.copy()
        for i in range(1, nx - 1):
            s = 0.0
            if i > 1:
                s += 0.5 * (d1[i] + d1[i - 1]) * (ref[i - 1] - ref[i])
            if i < nx - 2:
                s += 0.5 * (d1[i] + d1[i + 1]) * (ref[i + 1] - ref[i])
            r[i] = ref[i] + lam * s
        ref = r
        st = ex.diffuse(g, x, coeff, dt, out)
        assert st.iterations == 1
        x, out = out, x
    for k, j in itertools.product(range(g.nz), range(g.ny)):
        np.testing.assert_allclose(x[k, j], ref, rtol=1e-13, atol=0)
    assert abs(ref[1:-1].sum() - q1[1:-1].sum()) < 1e-12 * q1[1:-1].sum()
    assert np.ptp(ref[1:-1]) < 0.5 * np.ptp(q1[1:-1])


# ---------------------------------------------------------------- 5. droplets and solids


def droplet_scene(sides="wall", top="open"):
    """12 x 10 x 10, h = 0.5: a one-cell wall at i = 6 (x in [3, 3.5)), a one-cell lid at k = 7 over
    x cells 1..4, y cells 2..7, a floor block k <= 1 for x cells 7..11 (a corner with the wall)."""
    g = MacGrid(12, 10, 10, h=0.5, sides=sides, top=top)
    cell = np.zeros(g.shape, np.uint8)
    cell[:, :, 6] = 1
    cell[7, 2:8, 1:5] = 1
    cell[0:2, :, 7:12] = 1
    return g, cell, Solids.from_mask(g, cell)


def physics(g, d, sol):
    return DropletPhysics(g, d, alpha=1.0, S_a=1.0, S_b=1.0, S_s=1.0, Q=1.0, particle_mass=0.1, seed=0, solids=sol)


def put(d, x, y, z, vx, vy, vz):
    n = len(x)
    for name, val in (("x", x), ("y", y), ("z", z), ("vx", vx), ("vy", vy), ("vz", vz)):
        getattr(d, name)[:n] = val
    d.m[:n] = np.arange(1, n + 1)  # a tag
    d.n = n


def cell_index(g, a, n):
    return np.clip(np.floor(np.asarray(a) / g.h).astype(int), 0, n - 1)


@pytest.mark.parametrize("sides,top", BOUNDARIES, ids=BC_IDS)
def test_droplets_never_enter_solids_nor_cross_the_wall(sides, top):
    g, cell, sol = droplet_scene(sides, top)
    rng = np.random.default_rng(21)
    Lx, Ly, Lz = g.extent
    n = 4000
    pts = rng.uniform((0, 0, 0), (Lx, Ly, Lz), (3 * n, 3))
    pts = pts[~sol.contains(pts[:, 0], pts[:, 1], pts[:, 2])][:n]
    dt = 0.1
    vel = rng.uniform(-4.0, 4.0, (n, 3)) * g.h / dt  # up to four cells per step on each axis
    vel[: n // 4, 2] = -np.abs(vel[: n // 4, 2])  # a quarter falls (onto the lid, the floor block)
    d = Droplets(n)
    put(d, pts[:, 0], pts[:, 1], pts[:, 2], vel[:, 0], vel[:, 1], vel[:, 2])
    left0 = pts[:, 0] < 3.0
    ph = physics(g, d, sol)
    for _ in range(30):
        ph.move(dt)
        m = d.n
        tag = d.m[:m].astype(int) - 1
        assert not sol.contains(d.x[:m], d.y[:m], d.z[:m]).any()
        # a velocity component only ever changes to 0 (a stop at a solid or a wall)
        for name, c in (("vx", 0), ("vy", 1), ("vz", 2)):
            now = getattr(d, name)[:m]
            assert np.all((now == vel[tag, c]) | (now == 0.0)), name
        if sides != "periodic":  # the wall at i = 6 splits the box in two
            assert np.all((d.x[:m] < 3.0) == left0[tag])
    if sides != "open":
        assert d.n > n // 4
        assert (d.vx[: d.n] == 0).mean() > 0.3  # most of them were stopped somewhere


@pytest.mark.parametrize("h", [1.0, 0.5, 0.1])
def test_droplets_do_not_tunnel_from_one_ulp_next_to_a_face(h):
    """A droplet one ulp before a cell face, moving a whole number of cells per step towards a
    one-cell wall: a sub-move of exactly one cell can round into the cell beyond the wall (at a
    power of two, e.g. (4 - ulp) + 1 = 5.0; or where x / h rounds up, h = 0.1), so the sub-moves
    must be shorter than a cell."""
    g = MacGrid(10, 3, 10, h=h, sides="wall", top="wall")
    cell = np.zeros(g.shape, np.uint8)
    cell[:, :, 4] = 1  # a wall: x in [4h, 5h)
    cell[4, :, :4] = 1  # a lid left of it: z in [4h, 5h)
    sol = Solids.from_mask(g, cell)
    rows = []  # x, z, vx, vz; dt = 1, so a velocity k h is k cells per step
    for k in range(1, 5):
        for face in (1, 2, 3, 4):  # faces left of / below the wall and the lid
            rows.append((np.nextafter(face * h, 0.0), 2.5 * h, k * h, 0.0))
            rows.append((1.5 * h, np.nextafter(face * h, 0.0), 0.0, k * h))
        for face in (5, 6, 7, 8):  # faces right of the wall
            rows.append((np.nextafter(face * h, 10 * h), 2.5 * h, -k * h, 0.0))
    x, z, vx, vz = np.array(rows).T
    n = len(x)
    d = Droplets(n)
    put(d, x, np.full(n, 1.5 * h), z, vx, np.zeros(n), vz)
    left = x < 4 * h
    ph = physics(g, d, sol)
    for _ in range(6):
        ph.move(1.0)
        assert d.n == n
        assert not sol.contains(d.x[:n], d.y[:n], d.z[:n]).any()
        assert np.all((d.x[:n] < 4 * h) == left), d.x[:n]  # never across the wall
        assert np.all(d.z[:n][d.x[:n] < 4 * h] < 4 * h)  # never through the lid
    assert not d.vx[:n].any() and not d.vz[:n].any()  # all stopped


def test_droplets_stop_at_walls_lids_and_corners():
    g, cell, sol = droplet_scene("wall", "open")
    h, dt = g.h, 0.1
    c = h / dt  # one cell per step
    rng = np.random.default_rng(3)
    m = 40

    def u(lo, hi):
        return rng.uniform(lo, hi, m) * h  # cell coordinates -> length

    groups = {
        # towards the wall from the left (x cells 0..5, clear of the lid): stop in cell 5
        "wall+x": (u(0.0, 6.0), u(0.0, 10.0), u(2.0, 7.0), rng.uniform(2, 5, m) * c, 0 * u(0, 1), 0 * u(0, 1)),
        # towards the wall from the right, above the floor block: stop in cell 7
        "wall-x": (u(7.0, 12.0), u(0.0, 10.0), u(2.0, 10.0), -rng.uniform(2, 5, m) * c, 0 * u(0, 1), 0 * u(0, 1)),
        # falling onto the lid from above: stop in layer 8
        "lid-z": (u(1.0, 5.0), u(2.0, 8.0), u(8.0, 10.0), 0 * u(0, 1), 0 * u(0, 1), -rng.uniform(2, 6, m) * c),
        # rising into the lid from below: stop in layer 6
        "lid+z": (u(1.0, 5.0), u(2.0, 8.0), u(2.0, 7.0), 0 * u(0, 1), 0 * u(0, 1), rng.uniform(2, 6, m) * c),
        # diagonally into the corner of the wall and the floor block: stop in cell (i 7, k 2)
        "corner": (
            u(7.0, 12.0),
            u(0.0, 10.0),
            u(2.0, 10.0),
            -rng.uniform(3, 5, m) * c,
            0 * u(0, 1),
            -rng.uniform(3, 5, m) * c,
        ),
    }
    for name, (x, y, z, vx, vy, vz) in groups.items():
        d = Droplets(m)
        put(d, x, y, z, vx, vy, vz)
        assert not sol.contains(x, y, z).any()
        ph = physics(g, d, sol)
        for _ in range(12):
            ph.move(dt)
        assert d.n == m, name
        i, k = cell_index(g, d.x[:m], g.nx), cell_index(g, d.z[:m], g.nz)
        assert not sol.contains(d.x[:m], d.y[:m], d.z[:m]).any()
        assert not d.vx[:m].any() and not d.vy[:m].any() and not d.vz[:m].any(), name
        if name == "wall+x":
            assert np.all(i == 5) and np.array_equal(d.z[:m], z) and np.array_equal(d.y[:m], y)
        elif name == "wall-x":
            assert np.all(i == 7) and np.array_equal(d.z[:m], z) and np.array_equal(d.y[:m], y)
        elif name == "lid-z":
            assert np.all(k == 8) and np.array_equal(d.x[:m], x) and np.array_equal(d.y[:m], y)
        elif name == "lid+z":
            assert np.all(k == 6) and np.array_equal(d.x[:m], x) and np.array_equal(d.y[:m], y)
        else:
            assert np.all(i == 7) and np.all(k == 2) and np.array_equal(d.y[:m], y)


def test_droplets_parallel_to_a_wall_are_not_stopped():
    g, cell, sol = droplet_scene("periodic", "open")
    h, dt = g.h, 0.1
    rng = np.random.default_rng(5)
    m = 50
    # in the cells next to the wall on both sides, gliding along y (periodic) several cells per step
    x = np.where(np.arange(m) % 2 == 0, rng.uniform(5.0, 6.0, m), rng.uniform(7.0, 8.0, m)) * h
    y = rng.uniform(0.0, 10.0, m) * h
    z = rng.uniform(2.0, 7.0, m) * h
    vy = rng.choice([-1.0, 1.0], m) * rng.uniform(1.5, 3.5, m) * h / dt
    d = Droplets(m)
    put(d, x, y, z, np.zeros(m), vy, np.zeros(m))
    ph = physics(g, d, sol)
    steps = 15
    for _ in range(steps):
        ph.move(dt)
    assert d.n == m
    assert np.array_equal(d.vy[:m], vy)
    assert np.array_equal(d.x[:m], x) and np.array_equal(d.z[:m], z)
    Ly = g.extent[1]
    expect = np.mod(y + vy * dt * steps, Ly)
    err = np.abs(d.y[:m] - expect)
    assert np.all(np.minimum(err, Ly - err) < 1e-9)


@pytest.mark.parametrize("sides,top", BOUNDARIES, ids=BC_IDS)
def test_droplets_away_from_solids_move_exactly_as_without(sides, top):
    g, cell, sol = droplet_scene(sides, top)
    rng = np.random.default_rng(9)
    h, dt = g.h, 0.1
    m = 500
    # in x cells 8..11 (the domain's side beyond), layers 3..5 (a tenth: 3..9, the top beyond), and
    # slow enough that in 4 steps none reaches a solid (nor, wrapped round a periodic side, the lid)
    up = np.arange(m) < m // 10
    x = rng.uniform(8.0, 12.0, m) * h
    y = rng.uniform(0.0, 10.0, m) * h
    z = np.where(up, rng.uniform(3.0, 10.0, m), rng.uniform(3.0, 6.0, m)) * h
    vel = rng.uniform(-0.95, 0.95, (m, 3)) * h / dt  # under one cell per step on each axis
    vel[:, 2] *= 0.2
    vel[:, 0] = np.where(vel[:, 0] < 0, 0.2 * vel[:, 0], vel[:, 0])  # slowly towards the wall at i = 6
    vel[up, 0] = 0.0
    vel[up, 2] = 0.9 * h / dt  # up, through an open top or bouncing at a wall top
    da, db = Droplets(m), Droplets(m)
    for d in (da, db):
        put(d, x, y, z, vel[:, 0], vel[:, 1], vel[:, 2])
    pa, pb = physics(g, da, sol), physics(g, db, None)
    for step in range(4):  # at most 4 * 0.19 cells down: never reaches the floor block (layer 1)
        sa, sb = pa.move(dt), pb.move(dt)
        assert sa == sb, step
        assert da.n == db.n
        for name in ("x", "y", "z", "vx", "vy", "vz", "m"):
            assert np.array_equal(getattr(da, name)[: da.n], getattr(db, name)[: db.n]), (step, name)
    if sides == "wall":  # some bounced at the side wall: the comparison covers it
        assert (da.vx[: da.n][da.m[: da.n] > m // 10] == 0).any()
    if top == "open":
        assert da.n < m


# ---------------------------------------------------------------- 6. the emitter's water mask


def test_emitter_resets_only_the_water_cells():
    g = MacGrid(9, 7, 4, h=0.4)
    rng = np.random.default_rng(14)
    water = (rng.uniform(size=(g.ny, g.nx)) < 0.5).astype(np.uint8)
    assert water.any() and not water.all()
    noise = White(WhiteParams(scale=1.0), seed=4)
    T_base, T_amp, qv_base, qv_amp = 80.0, 6.0, 0.5, 0.3
    em = Emitter(g, noise, T_base, T_amp, qv_base, qv_amp, water=water)
    state = SimpleNamespace(T=rng.uniform(10, 30, g.shape), qv=rng.uniform(0, 0.2, g.shape))
    T0, qv0 = state.T.copy(), state.qv.copy()
    mass = em.apply(state, 0.0)
    # independently: the noise at the bottom cell centres in cell units
    xc, yc = np.meshgrid(g.centres("x") / g.h, g.centres("y") / g.h)
    n = np.zeros((g.ny, g.nx))
    noise.sample(xc, yc, 0.0, n)
    wet = water == 1
    T_exp, qv_exp = T0.copy(), qv0.copy()
    T_exp[0][wet] = T_base + T_amp * n[wet]
    qv_exp[0][wet] = qv_base + qv_amp * n[wet]
    np.testing.assert_array_equal(state.T, T_exp)
    np.testing.assert_array_equal(state.qv, qv_exp)
    expect = float(np.sum(qv_exp[0][wet] - qv0[0][wet])) * g.h**3
    assert mass == pytest.approx(expect, rel=1e-13, abs=0)
    everywhere = float(np.sum(qv_base + qv_amp * n - qv0[0])) * g.h**3
    assert not np.isclose(mass, everywhere)  # the dry cells do not count


def test_emitter_without_water_mask_is_an_all_ones_mask():
    g = MacGrid(8, 6, 3, h=0.5)
    rng = np.random.default_rng(15)
    T, qv = rng.uniform(10, 30, g.shape), rng.uniform(0, 0.2, g.shape)
    results = []
    for water in (None, np.ones((g.ny, g.nx), np.uint8)):
        em = Emitter(g, White(WhiteParams(scale=2.0), seed=1), 70.0, 4.0, 0.4, 0.2, water=water)
        st = SimpleNamespace(T=T.copy(), qv=qv.copy())
        results.append((em.apply(st, 0.0), st))
    (ma, sa), (mb, sb) = results
    assert ma == mb
    assert np.array_equal(sa.T, sb.T) and np.array_equal(sa.qv, sb.qv)
    assert not np.array_equal(sa.T[0], T[0]) and np.array_equal(sa.T[1:], T[1:])


# ---------------------------------------------------------------- 7. build_solids


OK_BOX = {"shape": "box", "lo": [0.1, 0.1, 0.0], "hi": [0.3, 0.4, 0.5]}


@pytest.mark.parametrize(
    "bad,key",
    [
        ({"solids": [OK_BOX, {"shape": "sphere", "centre": [0.5, 0.5, 0.5]}]}, "scene.solids[1]"),
        ({"solids": [OK_BOX, {"shape": "box", "lo": [0.5, 0.1, 0.1], "hi": [0.4, 0.5, 0.5]}]}, "scene.solids[1]"),
        ({"solids": [OK_BOX, {"shape": "box", "lo": [0.5, 0.1, 0.1], "hi": [0.6, 0.5, 0.1]}]}, "scene.solids[1]"),
        ({"solids": [OK_BOX, {"shape": "box", "lo": [0.5, 0.1], "hi": [0.6, 0.5, 0.5]}]}, "scene.solids[1].lo"),
        (
            {
                "solids": [
                    OK_BOX,
                    OK_BOX,
                    {"shape": "cylinder", "centre": [0.5, 0.5], "radius": 0.2, "inner": 0.2, "z": [0.0, 0.5]},
                ]
            },
            "scene.solids[2]",
        ),
        (
            {
                "solids": [
                    OK_BOX,
                    {"shape": "cylinder", "centre": [0.5, 0.5], "radius": 0.2, "inner": 0.3, "z": [0.0, 0.5]},
                ]
            },
            "scene.solids[1]",
        ),
        # between the cell centres at x fractions 0.45 and 0.55
        ({"solids": [OK_BOX, {"shape": "box", "lo": [0.47, 0.1, 0.1], "hi": [0.53, 0.9, 0.9]}]}, "scene.solids[1]"),
        (
            {"solids": [OK_BOX, {"shape": "cylinder", "centre": [0.5, 0.5], "radius": 0.01, "z": [0.0, 1.0]}]},
            "scene.solids[1]",
        ),
        # water only over the box's floor cells
        (
            {"solids": [OK_BOX], "water": {"shape": "box", "lo": [0.12, 0.12, 0.0], "hi": [0.28, 0.38, 1.0]}},
            "scene.water",
        ),
        ({"water": {"shape": "box", "lo": [0.12, 0.12, 0.0], "hi": [0.1, 0.38, 1.0]}}, "scene.water"),
        ({"water": {"shape": "cylinder", "centre": [0.5, 0.5], "radius": 0.01}}, "scene.water"),
    ],
)
def test_build_solids_names_the_key(bad, key):
    g = MacGrid(10, 8, 6, h=0.25)
    with pytest.raises(SolidsError) as e:
        build_solids(bad, g)
    assert key in str(e.value), str(e.value)


def test_build_solids_cells_and_water():
    g = MacGrid(10, 8, 6, h=0.25)
    assert build_solids({}, g) is None and build_solids({"solids": [], "water": None}, g) is None
    tube = {"shape": "cylinder", "centre": [0.6, 0.5], "radius": 0.33, "inner": 0.17, "z": [0.0, 0.6]}
    water = {"shape": "cylinder", "centre": [0.6, 0.5], "radius": 0.33}
    sol = build_solids({"solids": [OK_BOX, tube], "water": water}, g)
    Lx, Ly, Lz = g.extent
    z, y, x = np.meshgrid(g.centres("z"), g.centres("y"), g.centres("x"), indexing="ij")
    box = (x >= 0.1 * Lx) & (x <= 0.3 * Lx) & (y >= 0.1 * Ly) & (y <= 0.4 * Ly) & (z <= 0.5 * Lz)
    r2 = (x - 0.6 * Lx) ** 2 + (y - 0.5 * Ly) ** 2
    ring = (r2 <= (0.33 * Lx) ** 2) & (r2 >= (0.17 * Lx) ** 2) & (z <= 0.6 * Lz)
    assert box.any() and ring.any()
    np.testing.assert_array_equal(sol.cell, (box | ring).astype(np.uint8))
    # the water: the columns inside the footprint whose bottom cell is fluid (the tube's wall is not)
    wet = (r2[0] <= (0.33 * Lx) ** 2) & ~ring[0] & ~box[0]
    assert wet.any() and (ring[0] & (r2[0] <= (0.33 * Lx) ** 2)).any()
    np.testing.assert_array_equal(sol.water, wet.astype(np.uint8))
    # a water box ignores its z
    sol2 = build_solids({"water": {"shape": "box", "lo": [0.0, 0.0, 0.9], "hi": [0.5, 1.0, 0.95]}}, g)
    assert sol2.count == 0
    np.testing.assert_array_equal(sol2.water, (x[0] <= 0.5 * Lx).astype(np.uint8))
