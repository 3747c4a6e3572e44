"""Boundary conditions of the diffusion plugins (steamlab.diffusion.bc) against independent answers.

- a numpy twin (ghost values built by padding) of one forward-Euler step for every array
  location and every side / top kind, and for Dirichlet plates;
- the heat kernel across periodic seams (sums of periodic and mirror images), with its
  observed order in space;
- Dirichlet plates: the linear conduction profile is steady to round-off, and any start
  converges to it;
- viscosity: the decay rate of sin(pi z / d) between no-slip plates (and the normal
  components between walls) against exp(-nu (pi/d)^2 t), second order in space;
- explicit and implicit agree; mass is conserved with periodic sides; open sides act on
  scalars as walls do.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.core.protocols import capabilities
from steamlab.core.registry import build, names
from steamlab.diffusion.bc import Boundary, Rules
from steamlab.diffusion.explicit import Explicit, ExplicitParams
from steamlab.diffusion.implicit import Implicit, ImplicitParams
from steamlab.diffusion.none import NoDiffusion, NoDiffusionParams

STAGGERED = {"c": None, "u": 2, "v": 1, "w": 0}
AXIS_FACES = {2: (0, 1), 1: (2, 3), 0: (4, 5)}


def twin_step(q, D, lam, bc, loc):
    """One forward-Euler step q + lam D sum(nb - q) with ghosts built explicitly (numpy, no shared code)."""
    acc = np.zeros_like(q)
    active = np.ones(q.shape, bool)
    fixed = []  # (axis, index, value)
    copy_axis = None
    for a in range(3):
        klo, khi = (bc.kinds[f] for f in AXIS_FACES[a])
        vlo, vhi = (bc.values[f] for f in AXIS_FACES[a])
        qa = np.moveaxis(q, a, 0)
        n = qa.shape[0]
        below = np.empty_like(qa)
        above = np.empty_like(qa)
        if STAGGERED[loc] == a:
            if klo == "periodic":
                core = qa[:-1]
                below[:-1] = np.concatenate([core[-1:], core[:-1]])
                above[:-1] = np.concatenate([core[1:], core[:1]])
                below[-1] = above[-1] = qa[-1]
                copy_axis = a
                np.moveaxis(active, a, 0)[-1] = False
            else:
                below[1:] = qa[:-1]
                above[:-1] = qa[1:]
                below[0] = qa[0]  # neumann: free node, no flux beyond
                above[-1] = qa[-1]
                if klo == "dirichlet":
                    below[1] = vlo
                    fixed.append((a, 0, vlo))
                    np.moveaxis(active, a, 0)[0] = False
                if khi == "dirichlet":
                    above[-2] = vhi
                    fixed.append((a, n - 1, vhi))
                    np.moveaxis(active, a, 0)[-1] = False
        else:
            below[1:] = qa[:-1]
            above[:-1] = qa[1:]
            ghost_lo = {"neumann": qa[0], "dirichlet": 2 * vlo - qa[0], "periodic": qa[-1]}[klo]
            ghost_hi = {"neumann": qa[-1], "dirichlet": 2 * vhi - qa[-1], "periodic": qa[0]}[khi]
            below[0] = ghost_lo
            above[-1] = ghost_hi
        np.moveaxis(acc, a, 0)[...] += D * (below - qa) + D * (above - qa)
    out = np.where(active, q + lam * acc, q)
    for a, i, v in fixed:
        np.moveaxis(out, a, 0)[i] = v
    if copy_axis is not None:
        oa = np.moveaxis(out, copy_axis, 0)
        oa[-1] = oa[0]
    return out


def grid_of(sides, top, shape=(7, 6, 5), h=1.0):
    return MacGrid(*shape, h=h, sides=sides, top=top)


KIND_CASES = [(s, t) for s in ("wall", "periodic", "open") for t in ("open", "wall")]


@pytest.mark.parametrize("sides, top", KIND_CASES)
@pytest.mark.parametrize("loc", ["c", "u", "v", "w"])
def test_one_explicit_step_matches_the_numpy_twin(sides, top, loc):
    g = grid_of(sides, top)
    rng = np.random.default_rng(hash((sides, top, loc)) % 2**32)
    q = rng.standard_normal(g.zeros(loc).shape)
    bc = Boundary.default(g, loc)
    if loc == "c":  # Dirichlet plates too
        bc = Boundary.scalar(g, bottom=1.7, top=-0.4)
    D, dt = 0.3, 0.2
    out = np.empty_like(q)
    st = Explicit(ExplicitParams()).diffuse(g, q, D, dt, out, bc=bc, loc=loc)
    assert st.iterations == 1
    np.testing.assert_allclose(out, twin_step(q, D, dt / g.h**2, bc, loc), rtol=0, atol=1e-13)


def test_defaults_are_the_scalar_and_viscous_conditions():
    g = grid_of("periodic", "open")
    assert Boundary.default(g, "c") == Boundary(("periodic",) * 4 + ("neumann",) * 2)
    vel = Boundary(("periodic",) * 4 + ("dirichlet", "neumann"))
    for loc in "uvw":
        assert Boundary.default(g, loc) == vel
    g = grid_of("wall", "wall")
    assert Boundary.default(g, "u") == Boundary(("dirichlet",) * 6)
    assert Boundary.default(g, "c") == Boundary(("neumann",) * 6)
    assert Boundary.scalar(grid_of("open", "open"), bottom=2.0).kinds == ("neumann",) * 4 + ("dirichlet", "neumann")
    rng = np.random.default_rng(0)
    for loc in "cuvw":
        q = rng.random(g.zeros(loc).shape)
        a, b = np.empty_like(q), np.empty_like(q)
        d = Explicit(ExplicitParams())
        d.diffuse(g, q, 0.1, 0.5, a, loc=loc)
        d.diffuse(g, q, 0.1, 0.5, b, bc=Boundary.default(g, loc), loc=loc)
        assert np.array_equal(a, b)


def test_bad_descriptors_and_shapes_are_refused():
    with pytest.raises(ValueError, match="opposite pairs"):
        Boundary(("periodic", "neumann") + ("neumann",) * 4)
    with pytest.raises(ValueError, match="not a kind"):
        Boundary(("robin",) + ("neumann",) * 5)
    g = grid_of("wall", "open")
    d = Explicit(ExplicitParams())
    with pytest.raises(ValueError, match="loc"):
        d.diffuse(g, g.zeros("c"), 0.1, 0.1, g.zeros("c"), loc="q")
    with pytest.raises(ValueError, match="shape"):
        d.diffuse(g, g.zeros("c"), 0.1, 0.1, g.zeros("c"), loc="u")
    with pytest.raises(ValueError, match="shape"):
        Implicit(ImplicitParams()).diffuse(g, g.zeros("u"), 0.1, 0.1, g.zeros("u"), loc="w")


def test_every_plugin_declares_every_boundary_kind():
    for name in names("diffusion"):
        d = build("diffusion", {"name": name})
        caps = capabilities(d)
        assert set(caps.sides) == {"wall", "periodic", "open"} and set(caps.tops) == {"open", "wall"}


# --- the heat kernel across periodic seams -----------------------------------------------


def images_1d(x, x0, s2, L, kind, m=4):
    """1-D heat kernel exp(-(x - x0)^2 / (2 s2)) summed over periodic images, or over mirror images
    (zero flux at 0 and L) for kind 'neumann'."""
    out = np.zeros_like(x)
    period = L if kind == "periodic" else 2 * L
    for n in range(-m, m + 1):
        out += np.exp(-((x - x0 - n * period) ** 2) / (2 * s2))
        if kind == "neumann":
            out += np.exp(-((x + x0 - n * period) ** 2) / (2 * s2))
    return out


def run(d, g, q, coeff, dt, steps, **kw):
    q, out = q.copy(), np.empty_like(q)  # never overwrite the caller's array
    for _ in range(steps):
        st = d.diffuse(g, q, coeff, dt, out, **kw)
        assert st.converged
        q, out = out, q
    return q


def seam_error(n, scheme):
    """Max error of a 1-D Gaussian crossing the periodic x seam (uniform in y, z) on n cells of [0, 16)."""
    L, x0, s0, D, T = 16.0, 1.0, 2.25, 1.0, 4.0
    g = MacGrid(n, 1, 2, h=L / n, sides="periodic", top="wall")
    x = g.centres("x")
    q = np.broadcast_to(images_1d(x, x0, s0, L, "periodic"), g.shape).copy()
    if scheme == "explicit":
        # sub-stepped to 0.05 h^2 / (6 D): forward Euler's time error (which near 1/6 h^2 / D would
        # cancel the stencil's, making the scheme fourth order in 1-D) stays below the space error
        d, dt = Explicit(ExplicitParams(safety=0.05, max_substeps=10**4), grid=g), 0.05
    else:
        d, dt = Implicit(ImplicitParams(theta=0.5, tol=1e-13), grid=g), 0.025
    q = run(d, g, q, D, dt, round(T / dt))
    s2 = s0 + 2 * D * T
    exact = math.sqrt(s0 / s2) * images_1d(x, x0, s2, L, "periodic")
    return np.abs(q - exact).max()


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_heat_kernel_across_the_periodic_seam_is_second_order_in_space(scheme):
    e = [seam_error(n, scheme) for n in (16, 32, 64)]
    orders = np.log2(np.array(e[:-1]) / np.array(e[1:]))
    # measured (peak 0.6): explicit e = 4.1e-3, 1.05e-3, 2.6e-4 (orders 1.98, 1.99);
    # Crank-Nicolson 4.4e-3, 1.11e-3, 2.8e-4 (orders 1.98, 2.00)
    assert e[-1] < 3.5e-4, e
    assert np.all((orders > 1.9) & (orders < 2.1)), (e, orders)


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_3d_heat_kernel_across_both_seams_with_mirror_images_in_z(scheme):
    g = MacGrid(24, 20, 16, sides="periodic", top="open")
    z, y, x = np.meshgrid(g.centres("z"), g.centres("y"), g.centres("x"), indexing="ij")
    (Lx, Ly, Lz), c0 = g.extent, (0.0, 0.0, 5.0)  # centred on the corner where both seams meet

    def field(s2):
        return (
            images_1d(x, c0[0], s2, Lx, "periodic")
            * images_1d(y, c0[1], s2, Ly, "periodic")
            * images_1d(z, c0[2], s2, Lz, "neumann")
        )

    s0, D, T = 9.0, 0.5, 8.0  # sigma from 3 to 4.1 cells: the images across both seams and the floor matter
    d = (
        Explicit(ExplicitParams(), grid=g)
        if scheme == "explicit"
        else Implicit(ImplicitParams(theta=0.5, tol=1e-12), grid=g)
    )
    q0 = field(s0)
    q = run(d, g, q0, D, 0.25, 32)
    s2 = s0 + 2 * D * T
    exact = (s0 / s2) ** 1.5 * field(s2)
    # measured max error / peak: 1.0e-2 for CN (the 7-point stencil's own error; the same at dt/4),
    # 1.7e-3 for forward Euler, whose time error partly cancels it; a 5 % error in the variance gives 6.2e-2
    assert np.abs(q - exact).max() < 0.015 * exact.max()
    wrong = (s0 / (1.05 * s2)) ** 1.5 * field(1.05 * s2)
    assert np.abs(wrong - exact).max() > 0.05 * exact.max()
    assert abs(q.sum() - q0.sum()) < 1e-11 * q0.sum()


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
def test_mass_is_conserved_with_periodic_sides_and_a_variable_coefficient(scheme):
    g = MacGrid(10, 9, 8, sides="periodic", top="open")
    rng = np.random.default_rng(5)
    q = rng.random(g.shape)
    coeff = 0.05 + 0.2 * rng.random(g.shape)
    d = Explicit(ExplicitParams(), grid=g) if scheme == "explicit" else Implicit(ImplicitParams(tol=1e-13), grid=g)
    out = run(d, g, q, coeff, 0.4, 10)
    tol = 1e-13 if scheme == "explicit" else 1e-11
    assert abs(out.sum() - q.sum()) < tol * q.sum()
    assert not np.allclose(out, q)


def test_open_sides_treat_a_scalar_as_walls_do():
    rng = np.random.default_rng(6)
    q = rng.random((6, 7, 8))
    for d in (Explicit(ExplicitParams()), Implicit(ImplicitParams(tol=1e-13))):
        a, b = np.empty_like(q), np.empty_like(q)
        d.diffuse(MacGrid(8, 7, 6, sides="open"), q, 0.2, 0.7, a)
        d.diffuse(MacGrid(8, 7, 6, sides="wall"), q, 0.2, 0.7, b)
        assert np.array_equal(a, b)


# --- Dirichlet plates --------------------------------------------------------------------


PLATES = dict(bottom=2.0, top=0.5)


def plate_grid():
    return MacGrid(6, 5, 12, h=0.5, sides="periodic", top="wall")


def linear_profile(g):
    z = g.centres("z")[:, None, None]
    d = g.extent[2]
    return np.broadcast_to(PLATES["bottom"] + (PLATES["top"] - PLATES["bottom"]) * z / d, g.shape).copy()


@pytest.mark.parametrize(
    "d",
    [Explicit(ExplicitParams()), Implicit(ImplicitParams(tol=1e-14)), Implicit(ImplicitParams(theta=0.5, tol=1e-14))],
    ids=["explicit", "BE", "CN"],
)
def test_the_linear_conduction_profile_between_plates_is_steady(d):
    g = plate_grid()
    bc = Boundary.scalar(g, **PLATES)
    lin = linear_profile(g)
    q = run(d, g, lin, 0.3, 0.1, 50, bc=bc)
    assert np.abs(q - lin).max() < 1e-12


def test_any_start_converges_to_the_linear_profile_and_stays_between_the_plates():
    g = plate_grid()
    bc = Boundary.scalar(g, **PLATES)
    lin = linear_profile(g)
    rng = np.random.default_rng(7)
    q0 = 0.5 + 1.5 * rng.random(g.shape)
    D = 1.0
    ex = Explicit(ExplicitParams(max_substeps=200), grid=g)
    assert Rules(bc, "c", g.shape).weight == 7.0  # the Dirichlet faces raise z's diagonal weight from 2 to 3
    dt = 0.9 * g.h**2 / (7 * D)
    q, out = q0.copy(), np.empty_like(q0)
    for _ in range(10):  # the maximum principle, plates included
        assert ex.diffuse(g, q, D, dt, out, bc=bc).iterations == 1
        assert 0.5 - 1e-14 <= out.min() and out.max() <= 2.0 + 1e-14
        q, out = out, q
    # the slowest mode decays as exp(-D (pi/d)^2 t): d = 6, t = 300 gives e^-82
    q = run(ex, g, q, D, 3.0, 100, bc=bc)
    assert np.abs(q - lin).max() < 1e-12
    # backward Euler with huge steps gets there too
    q = run(Implicit(ImplicitParams(tol=1e-14, max_iter=2000), grid=g), g, q0, D, 1e4, 5, bc=bc)
    assert np.abs(q - lin).max() < 1e-9


# --- viscosity: decay of a sine mode between no-slip plates ------------------------------


def decay_rate(loc, n, scheme, nu=1.0, T=0.05):
    """Measured decay rate of the sine mode of ``loc`` on n cells across the plates (d = 1), against nu pi^2."""
    h = 1.0 / n
    if loc in ("u", "w"):  # plates at z = 0 and z = d (bottom wall, top wall); periodic sides
        g = MacGrid(3, 2, n, h=h, sides="periodic", top="wall")
        z = (g.centres("z") if loc == "u" else g.faces("z"))[:, None, None]
        q = np.broadcast_to(np.sin(np.pi * z), g.zeros(loc).shape).copy()
    else:  # v between the walls y = 0 and y = d (normal component, held at 0 there), zero flux in x and z
        g = MacGrid(3, n, 2, h=h, sides="wall", top="open")
        y = g.faces("y")[None, :, None]
        q = np.broadcast_to(np.sin(np.pi * y), g.zeros(loc).shape).copy()
        bc = Boundary(("neumann", "neumann", "dirichlet", "dirichlet", "neumann", "neumann"))
    bc = bc if loc == "v" else None
    amp0 = np.abs(q).max()
    if scheme == "explicit":
        d, steps = Explicit(ExplicitParams(max_substeps=10**6), grid=g), 20
        dt = T / steps
        d.params.safety = 0.1  # time error well below the space error
    else:
        d, steps = Implicit(ImplicitParams(theta=0.5, tol=1e-13), grid=g), 50
        dt = T / steps
    q = run(d, g, q, nu, dt, steps, loc=loc, bc=bc)
    return -math.log(np.abs(q).max() / amp0) / T


@pytest.mark.parametrize("scheme", ["explicit", "implicit"])
@pytest.mark.parametrize("loc", ["u", "w", "v"])
def test_sine_mode_decays_at_nu_pi2_second_order_in_space(loc, scheme):
    exact = math.pi**2
    err = np.array([abs(decay_rate(loc, n, scheme) / exact - 1.0) for n in (8, 16, 32)])
    orders = np.log2(err[:-1] / err[1:])
    # the discrete sine is an eigenvector: relative error 1 - (sin x / x)^2, x = pi h / 2d, i.e.
    # 1.3e-2, 3.2e-3, 8.0e-4 at 8, 16, 32 cells (explicit: plus 0.05 rate dt)
    assert err[-1] < 1.2e-3, err
    assert np.all((orders > 1.9) & (orders < 2.1)), (err, orders)


def test_explicit_and_implicit_agree_on_viscosity_with_every_kind():
    rng = np.random.default_rng(8)
    for sides, top in KIND_CASES:
        g = grid_of(sides, top, shape=(8, 6, 7))
        for loc in "uvw":
            q0 = rng.standard_normal(g.zeros(loc).shape)
            nu, dt, steps = 0.1, 0.05, 20
            a = run(Explicit(ExplicitParams(), grid=g), g, q0, nu, dt, steps, loc=loc)
            a2 = run(Explicit(ExplicitParams(), grid=g), g, q0, nu, dt / 2, 2 * steps, loc=loc)
            b = run(Implicit(ImplicitParams(theta=0.5, tol=1e-13), grid=g), g, q0, nu, dt / 2, 2 * steps, loc=loc)
            # forward Euler converges to Crank-Nicolson at first order in dt (CN's own error is O(dt^2))
            e1, e2 = np.abs(a - b).max(), np.abs(a2 - b).max()
            assert e1 < 0.02 * np.abs(q0).max() and 1.8 < e1 / e2 < 2.2, (sides, top, loc, e1, e2)
            # the held boundary faces: walls and the bottom zero, periodic copies equal
            ax = STAGGERED[loc]
            for arr in (a, b):
                ends = np.moveaxis(arr, ax, 0)
                kind = top if loc == "w" else sides
                if loc == "w" or kind == "wall":
                    assert not ends[0].any()
                if kind == "wall":
                    assert not ends[-1].any()
                if kind == "periodic":
                    assert np.array_equal(ends[-1], ends[0])


def test_a_tangential_velocity_uniform_in_a_periodic_box_with_an_open_top_feels_only_the_floor():
    g = MacGrid(5, 4, 10, sides="periodic", top="open")
    u = np.ones(g.shape_u)
    out = np.empty_like(u)
    Explicit(ExplicitParams()).diffuse(g, u, 0.1, 0.5, out, loc="u")
    assert np.array_equal(out[1:], u[1:])  # no shear above the first layer, zero gradient at the top
    assert np.all(out[0] < 1.0)  # the no-slip floor drags the first layer


def test_none_copies_any_location():
    g = grid_of("periodic", "wall")
    q = np.random.default_rng(9).random(g.shape_w)
    out = np.empty_like(q)
    assert NoDiffusion(NoDiffusionParams()).diffuse(g, q, 1.0, 1.0, out, loc="w").iterations == 0
    assert np.array_equal(out, q)


# --- viscosity in the stepper --------------------------------------------------------------


def test_viscosity_in_the_stepper_is_off_at_nu_0_and_damps_when_on(compose):
    from steamlab.core.build import build_run
    from steamlab.core.config import ConfigError

    base = [
        "grid.shape=[10,8,12]",
        "run.progress=false",
        "scene.terms.particles=false",
        "scene.terms.confinement=false",
        "scene.terms.buoyancy=false",
        "scene.T_bottom=1.0",
        "scene.T_bottom_noise=0",
        "grid.sides=periodic",
        "pressure=fft",
    ]
    energy, calls = {}, {}
    for nu, extra in ((0.0, []), (0.2, []), (0.2, ["scene.terms.viscosity=false"])):
        run = build_run(compose(base + [f"scene.nu={nu}"] + extra))
        st, s = run.stepper, run.state
        st.initialise()
        key = (nu, bool(extra))
        assert st.nu == (0.0 if extra else nu)
        seen = []
        diffuse = st.diffusion.diffuse
        st.diffusion.diffuse = lambda *a, **kw: (seen.append(kw.get("loc", "c")), diffuse(*a, **kw))[1]  # noqa: B023
        rng = np.random.default_rng(10)
        for a in (s.u, s.v, s.w):
            a[...] = rng.standard_normal(a.shape)
        st.pressure.project(run.grid, s.u, s.v, s.w, 0.1, 1.0, s.p)
        for _ in range(5):
            st.step(0.1)
        calls[key] = sorted(c for c in seen if c != "c")
        energy[key] = sum((a**2).sum() for a in (s.u, s.v, s.w))
    assert calls[(0.0, False)] == [] and calls[(0.2, True)] == []  # switched off: never called
    assert calls[(0.2, False)] == sorted(list("uvw") * 5)
    assert energy[(0.2, True)] == energy[(0.0, False)]
    assert energy[(0.2, False)] < 0.7 * energy[(0.0, False)]
    with pytest.raises(ConfigError, match="scene.nu"):
        build_run(compose(base + ["scene.nu=-0.1"]))


# --- free-slip walls (scene.walls) ---------------------------------------------------------


FREE = {"sides": "free_slip", "bottom": "free_slip", "top": "free_slip"}
SCHEMES = {
    "explicit": lambda g: Explicit(ExplicitParams(), grid=g),
    "BE": lambda g: Implicit(ImplicitParams(tol=1e-14), grid=g),
    "CN": lambda g: Implicit(ImplicitParams(theta=0.5, tol=1e-14), grid=g),
}


def test_free_slip_kinds_per_component_and_the_default_is_no_slip():
    g = grid_of("wall", "wall")
    assert Boundary.velocity(g, "u", FREE).kinds == ("dirichlet",) * 2 + ("neumann",) * 4
    assert Boundary.velocity(g, "v", FREE).kinds == ("neumann",) * 2 + ("dirichlet",) * 2 + ("neumann",) * 2
    assert Boundary.velocity(g, "w", FREE).kinds == ("neumann",) * 4 + ("dirichlet",) * 2
    only_floor = {"bottom": "free_slip"}
    assert Boundary.velocity(g, "u", only_floor).kinds == ("dirichlet",) * 4 + ("neumann", "dirichlet")
    for loc in "uvw":  # no_slip everywhere (the default) is today's viscous condition, for every component
        assert Boundary.velocity(g, loc, {"sides": "no_slip", "bottom": "no_slip", "top": "no_slip"}) == (
            Boundary.velocity(g)
        )
        assert Boundary.velocity(g, loc, None) == Boundary.default(g, loc)
    # periodic sides and an open top have no wall to slip on: free_slip there changes nothing
    g = grid_of("periodic", "open")
    assert Boundary.velocity(g, "u", FREE).kinds == ("periodic",) * 4 + ("neumann", "neumann")
    assert Boundary.velocity(g, "w", FREE) == Boundary.velocity(g)
    with pytest.raises(ValueError, match="scene.walls.top='slippery'"):
        Boundary.velocity(g, "u", {"top": "slippery"})
    with pytest.raises(ValueError, match="no key"):
        Boundary.velocity(g, "u", {"roof": "free_slip"})
    with pytest.raises(ValueError, match="loc"):
        Boundary.velocity(g, None, FREE)


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_a_free_slip_channel_keeps_a_uniform_tangential_flow_exactly(scheme):
    g = MacGrid(6, 5, 9, h=0.5, sides="periodic", top="wall")
    d = SCHEMES[scheme](g)
    walls = {"bottom": "free_slip", "top": "free_slip"}
    for loc, U in (("u", 1.3), ("v", -0.7)):
        q = np.full(g.zeros(loc).shape, U)
        free = run(d, g, q, 0.4, 0.5, 10, bc=Boundary.velocity(g, loc, walls), loc=loc)
        assert np.array_equal(free, q), (scheme, loc)
        rigid = run(d, g, q, 0.4, 0.5, 10, loc=loc)  # no-slip plates drag it
        assert np.abs(rigid - q).max() > 0.1 * abs(U)


def box_mode(g, loc):
    """The shear mode of component ``loc`` in a closed box with free-slip walls: sin along its own axis,
    cos(pi x / L) along the two tangential ones (zero normal derivative on every wall)."""
    (Lx, Ly, Lz) = g.extent
    xs = g.faces("x") if loc == "u" else g.centres("x")
    ys = g.faces("y") if loc == "v" else g.centres("y")
    zs = g.faces("z") if loc == "w" else g.centres("z")
    fx = np.sin(np.pi * xs / Lx) if loc == "u" else np.cos(np.pi * xs / Lx)
    fy = np.sin(np.pi * ys / Ly) if loc == "v" else np.cos(np.pi * ys / Ly)
    fz = np.sin(np.pi * zs / Lz) if loc == "w" else np.cos(np.pi * zs / Lz)
    return fz[:, None, None] * fy[None, :, None] * fx[None, None, :]


@pytest.mark.parametrize("loc", ["u", "v", "w"])
def test_a_shear_mode_between_free_slip_walls_decays_at_the_analytic_rate(loc):
    """The mode of :func:`box_mode` is an eigenvector of the viscous operator with free-slip walls:
    discrete eigenvalue sum_a (4 / h^2) sin^2(pi h / 2 L_a), which tends to nu pi^2 sum_a 1 / L_a^2 at
    second order.  With the default no-slip walls it is not a mode at all."""
    nu, T = 0.5, 0.4
    errs = []
    for n in (8, 16, 32):
        h = 1.0 / n
        g = MacGrid(n, n + n // 2, 2 * n, h=h, sides="wall", top="wall")  # L = 1, 1.5, 2
        q0 = box_mode(g, loc)
        lam = sum(4.0 / h**2 * math.sin(math.pi * h / (2 * L)) ** 2 for L in g.extent)
        exact = nu * math.pi**2 * sum(1.0 / L**2 for L in g.extent)
        steps = 4
        dt = T / steps
        q = run(SCHEMES["CN"](g), g, q0, nu, dt, steps, bc=Boundary.velocity(g, loc, FREE), loc=loc)
        # Crank-Nicolson's amplification of that eigenvalue, to the solver's tolerance
        amp = ((1.0 - 0.5 * nu * dt * lam) / (1.0 + 0.5 * nu * dt * lam)) ** steps
        np.testing.assert_allclose(q, amp * q0, rtol=0, atol=1e-11)
        # the rate the field decayed at, with Crank-Nicolson's own time error taken out: the
        # per-step factor a = (1 - x/2) / (1 + x/2) gives x = nu lam dt = 2 (1 - a) / (1 + a)
        a = (np.abs(q).max() / np.abs(q0).max()) ** (1.0 / steps)
        rate = 2.0 * (1.0 - a) / (1.0 + a) / dt
        errs.append(abs(rate / exact - 1.0))
        if n == 8:  # explicit too: forward Euler's factor (1 - nu dt lam) per sub-step
            ex = Explicit(ExplicitParams(), grid=g)
            dte = 0.8 * h * h / (6 * nu)
            qe = run(ex, g, q0, nu, dte, 5, bc=Boundary.velocity(g, loc, FREE), loc=loc)
            np.testing.assert_allclose(qe, (1.0 - nu * dte * lam) ** 5 * q0, rtol=0, atol=1e-13)
            rigid = run(ex, g, q0, nu, dte, 5, loc=loc)  # no-slip walls: the shape changes
            shape = rigid / np.abs(rigid).max() - q0 / np.abs(q0).max()
            assert np.abs(shape).max() > 0.05
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # measured relative errors -9.5e-3, -2.4e-3, -6.0e-4 (order 2.00) for u, v and w alike: the
    # stencil's 1 - (sin x / x)^2
    assert errs[-1] < 1e-3 and np.all((orders > 1.9) & (orders < 2.1)), (errs, orders)


# --- scene.walls and scene.plates in the stepper --------------------------------------------

CLOSED = [
    "grid.shape=[8,6,10]",
    "run.progress=false",
    "render=none",
    "scene.terms.particles=false",
    "scene.terms.confinement=false",
    "scene.terms.emitter=false",
    "scene.T_bottom_noise=0",
    "pressure=fft",
]


@pytest.mark.parametrize("diffusion", ["explicit", "implicit"])
def test_a_free_slip_channel_in_the_stepper_keeps_its_flow(compose, diffusion):
    from steamlab.core.build import build_run

    base = CLOSED + [
        "grid.sides=periodic",
        "grid.top=wall",
        "scene.terms.buoyancy=false",
        "scene.nu=0.3",
        f"diffusion={diffusion}",
        "advection=semi_lagrangian",
    ]
    speeds = {}
    for walls in ("no_slip", "free_slip"):
        run = build_run(compose(base + [f"scene.walls.bottom={walls}", f"scene.walls.top={walls}"]))
        st, s = run.stepper, run.state
        st.initialise()
        s.u.fill(0.8)
        s.v.fill(-0.3)
        for _ in range(5):
            st.step(0.1)
        speeds[walls] = (s.u.min(), s.u.max(), s.v.min(), s.v.max(), np.abs(s.w).max())
    lo, hi, vlo, vhi, w = speeds["free_slip"]
    assert abs(lo - 0.8) < 1e-13 and abs(hi - 0.8) < 1e-13 and abs(vlo + 0.3) < 1e-13 and abs(vhi + 0.3) < 1e-13
    assert w < 1e-13
    assert speeds["no_slip"][0] < 0.7  # no-slip plates brake the layers next to them


def test_plates_hold_the_conduction_profile_and_a_vapour_plate_is_counted_as_emitted(compose):
    from steamlab.core.build import build_run
    from steamlab.kernels import reductions as dg

    run = build_run(
        compose(
            CLOSED
            + [
                "grid.sides=periodic",
                "grid.top=wall",
                "scene.terms.buoyancy=false",
                "scene.D_t=0.5",
                "scene.D_0=2.0",
                "scene.T_a=1.0",
                "scene.plates.bottom.T=1.5",
                "scene.plates.top.T=0.5",
                "scene.plates.bottom.qv=0.4",
                "diffusion=implicit",
                "diffusion.tol=1e-14",
                "diffusion.max_iter=2000",
            ]
        )
    )
    st, s, g = run.stepper, run.state, run.grid
    W0 = st.initialise()
    emitted = 0.0
    for _ in range(60):
        rep = st.step(5.0)
        emitted += rep.emitted
    z = g.centres("z")[:, None, None]
    d = g.extent[2]
    assert np.abs(s.T - (1.5 - z / d)).max() < 1e-9  # the linear profile between the plates
    assert np.abs(s.qv - 0.4).max() < 1e-6  # the vapour plate fills the closed box to its value
    W = dg.field_sum(s.qv) * g.cell_volume
    assert emitted > 0.99 * 0.4 * g.cell_volume * g.nx * g.ny * g.nz
    assert abs(W - W0 - emitted) < 1e-12 * W


@pytest.mark.parametrize(
    "overrides, message",
    [
        (["scene.plates.top.T=0.5"], "scene.plates.top.T=0.5 is not allowed: a top plate needs a lid"),
        (
            ["grid.top=wall", "scene.terms.emitter=true", "scene.plates.bottom.T=1.5"],
            "scene.plates.bottom.T=1.5 is not allowed: a bottom plate replaces the water surface",
        ),
        (["grid.top=wall", "scene.D_t=0", "scene.plates.top.T=0.5"], "needs scene.D_t > 0"),
        (["grid.top=wall", "scene.D_0=0", "scene.plates.top.qv=0.5"], "needs scene.D_0 > 0"),
        (["grid.top=wall", "diffusion=none", "scene.plates.top.T=0.5"], "diffusion=none diffuses nothing"),
        (["scene.walls.top=free_slip"], "scene.walls.top='free_slip' is not allowed: free_slip needs a lid"),
        (["scene.walls.sides=free_slip", "grid.sides=periodic"], "free_slip needs side walls"),
        (["scene.walls.bottom=slip"], "scene.walls.bottom='slip' is not allowed: one of no_slip, free_slip"),
    ],
)
def test_bad_walls_and_plates_are_refused_by_name(compose, overrides, message):
    from steamlab.core.build import build_run
    from steamlab.core.config import ConfigError

    with pytest.raises(ConfigError, match=re.escape(message)):
        build_run(compose(CLOSED + ["scene.D_t=0.1", "scene.D_0=0.1"] + overrides))


def test_a_plate_tightens_the_explicit_limit_and_the_build_refuses_it_before_any_work(compose):
    """dt D_t / h^2 = 0.14: 6 x 0.14 = 0.84 is inside forward Euler's 0.9 without plates, but a Dirichlet
    plate raises the stencil weight to 7 (0.98): with diffusion.substep=false the build refuses it."""
    from steamlab.core.build import build_run

    base = CLOSED + ["grid.sides=periodic", "grid.top=wall", "scene.D_t=1.4", "run.dt=0.1", "diffusion.substep=false"]
    build_run(compose(base))  # no plate: one step is inside the limit
    with pytest.raises(ValueError, match=r"h\^2/\(7 D_max\).*diffusion of temperature"):
        build_run(compose(base + ["scene.plates.top.T=0.5"]))
    run = build_run(compose(base[:-1] + ["scene.plates.top.T=0.5"]))  # sub-stepping on: two sub-steps
    run.stepper.initialise()
    assert run.stepper.step(0.1).diffusion_substeps == 2
