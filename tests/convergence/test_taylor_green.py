"""Issue 16, item 3: the order of the velocity's self-advection, on the inviscid Taylor-Green vortex.

u = U sin(kx) cos(kz), w = -U cos(kx) sin(kz) in the x-z plane (ny = 1; k = 2 pi, a wavelength of
1, U = 1) is a steady solution of Euler's equations, and its MAC samples are discretely
divergence-free.  One cell of it fills a closed box of half a wavelength (side walls, the floor and
a wall top, where its normal velocity is zero); with periodic sides and a box of a whole wavelength
the error is the same (checked below).  With nu = 0.01 and free-slip walls it decays as
exp(-2 nu k^2 t), its energy as exp(-4 nu k^2 t).  The exact kinetic energy is constant, so the error is the
relative loss 1 - E(t) / E(0) at t = 1.  The advection plugin and ``pressure=fft`` (exact for these
boxes) are composed as the stepper composes them (self-advection, then projection), at CFL 0.5
(dt = h / 2, U = 1), on 32, 64 and 128 cells per wavelength.

With ``velocity_pressure=arrival`` the projection applies the whole pressure force at the end of
each path, which loses energy at the relative rate dt k^2 U^2 / 2 per unit time whatever the
scheme: first order.  ``trapezoidal`` takes half of it from the previous step's pressure at the
departure point, and the second-order schemes become second order.
``python tests/convergence/test_taylor_green.py`` prints the table of
docs/numerics.md#velocity-advection (with 256 cells as well); with ``translating`` the error of
the vortex carried along x (:func:`translating_error`).
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from steamlab.core.build import build_run
from steamlab.core.grid import MacGrid
from steamlab.core.registry import build
from steamlab.diffusion.bc import Boundary

K = 2.0 * math.pi
CFL = 0.5
T_END = 1.0
NS = (32, 64, 128)


def vortex(n: int, sides: str = "wall"):
    """The grid, h = 1 / n (n cells per wavelength), and the vortex's face samples: one cell of the
    vortex in a closed box of n / 2 cells across and up (``sides`` wall), or a whole wavelength of
    n cells across and up (``sides`` periodic)."""
    m = n // 2 if sides == "wall" else n
    g = MacGrid(m, 1, m, h=1.0 / n, sides=sides, top="wall")
    xf, zf, xc, zc = g.faces("x"), g.faces("z"), g.centres("x"), g.centres("z")
    u = (np.sin(K * xf)[None, :] * np.cos(K * zc)[:, None])[:, None, :].copy()
    w = (-np.cos(K * xc)[None, :] * np.sin(K * zf)[:, None])[:, None, :].copy()
    return g, u, np.zeros(g.shape_v), w


def kinetic_energy(g, u, w) -> float:
    """1/2 sum of the face speeds squared times h^2 (a periodic u's last face is its first)."""
    uu = u[:, :, :-1] if g.sides == "periodic" else u
    return 0.5 * (float((uu * uu).sum()) + float((w * w).sum())) * g.h * g.h


def energy_ratio(n: int, params: dict, sides: str = "wall", nu: float = 0.0, diffusion: str = "explicit") -> float:
    """E(T_END) / E(0) of the vortex advanced by the advection plugin ``params``, then (nu > 0) the
    viscosity by the diffusion plugin with free-slip walls, then pressure=fft: the stepper's order."""
    g, u, v, w = vortex(n, sides)
    dt = CFL * g.h
    adv = build("advection", params, grid=g)
    proj = build("pressure", {"name": "fft"}, grid=g)
    visc = build("diffusion", {"name": diffusion}, grid=g, dt=dt) if nu > 0.0 else None
    free = {"sides": "free_slip", "bottom": "free_slip", "top": "free_slip"}
    bc = {c: Boundary.velocity(g, c, free) for c in "uw"}
    p = np.zeros(g.shape)
    kw = {"pressure": p, "rho": 1.0} if getattr(adv, "uses_pressure", False) else {}
    e0 = kinetic_energy(g, u, w)
    bu, bv, bw = np.empty_like(u), np.empty_like(v), np.empty_like(w)
    for _ in range(int(round(T_END / dt))):
        adv.advect_velocity(g, u, v, w, dt, bu, bv, bw, **kw)
        u, bu, v, bv, w, bw = bu, u, bv, v, bw, w
        if visc is not None:  # v = 0 has no free node between the y walls of a slab one cell thick
            visc.diffuse(g, u, nu, dt, bu, bc=bc["u"], loc="u")
            visc.diffuse(g, w, nu, dt, bw, bc=bc["w"], loc="w")
            u, bu, w, bw = bu, u, bw, w
        proj.project(g, u, v, w, dt, 1.0, p)
    return kinetic_energy(g, u, w) / e0


def ke_loss(n: int, params: dict, sides: str = "wall") -> float:
    """1 - E(T_END) / E(0) of the inviscid vortex: its error."""
    return 1.0 - energy_ratio(n, params, sides)


def orders(errors) -> list[float]:
    return [math.log2(a / b) for a, b in zip(errors, errors[1:])]


def scheme(name: str, velocity: str, pressure: str) -> dict:
    return {"name": name, "velocity": velocity, "velocity_pressure": pressure}


@pytest.fixture(scope="module")
def arrival():
    return [ke_loss(n, scheme("maccormack", "maccormack", "arrival")) for n in NS]


def test_the_arrival_rule_is_first_order_at_the_rate_of_the_splitting(arrival):
    """Whatever the scheme, the pressure at the path's end loses energy at dt k^2 U^2 / 2 per unit time."""
    predicted = [-math.expm1(-0.5 * CFL / n * K * K * T_END) for n in NS]
    assert all(0.7 < o < 1.1 for o in orders(arrival)), (arrival, orders(arrival))
    assert abs(arrival[-1] / predicted[-1] - 1.0) < 0.1, (arrival, predicted)


@pytest.mark.parametrize("name", ["bfecc", "maccormack"])
def test_trapezoidal_pressure_makes_the_corrected_schemes_second_order(name):
    """Issue 16's must-show: observed order >= 1.8 over three grids, error < 0.5% at 128 cells."""
    e = [ke_loss(n, scheme("muscl", name, "trapezoidal")) for n in NS]
    overall = math.log2(e[0] / e[-1]) / (len(NS) - 1)
    assert overall >= 1.8 and orders(e)[-1] >= 1.8, (name, e, orders(e))
    assert 0.0 < e[-1] < 5e-3, (name, e)


def test_linear_semi_lagrangian_stays_first_order_with_either_rule(arrival):
    """Its interpolation's smoothing (h^2 / dt: first order at fixed CFL) is the larger error here."""
    e = [ke_loss(n, scheme("muscl", "semi_lagrangian", "trapezoidal")) for n in NS]
    assert all(0.6 < o < 1.2 for o in orders(e)), (e, orders(e))
    assert e[-1] > arrival[-1]


def test_viscous_vortex_decays_at_the_exact_rate_to_second_order():
    """nu = 0.01 with free-slip walls (an exact Navier-Stokes solution): E(t) = E(0) exp(-4 nu k^2 t).
    The explicit viscosity sub-steps to its limit h^2 / (6 nu), so at fixed CFL its steps shrink as h^2."""
    nu = 0.01
    exact = math.exp(-4.0 * nu * K * K * T_END)
    e = [abs(energy_ratio(n, scheme("muscl", "bfecc", "trapezoidal"), nu=nu) / exact - 1.0) for n in (32, 64)]
    assert orders(e)[0] >= 1.8 and e[-1] < 5e-3, e  # measured -1.06%, -0.239% (and -0.058% at 128)


def test_one_cell_in_a_closed_box_is_the_periodic_vortex():
    """The vortex's cell between walls (where its normal velocity is zero) loses what the whole
    wavelength with periodic sides loses: the walls are where the symmetry puts them."""
    params = scheme("muscl", "bfecc", "trapezoidal")
    assert ke_loss(32, params) == pytest.approx(ke_loss(32, params, "periodic"), rel=1e-9)


def test_the_stepper_hands_the_previous_pressure_to_the_advection(compose):
    """The real stepper (every term off but the self-advection and the projection) is the
    composition above bit for bit, so it passes p and rho to velocity_pressure=trapezoidal."""
    n, steps = 16, 8
    cfg = compose(
        [
            f"grid.shape=[{n // 2},1,{n // 2}]",
            f"grid.h={1.0 / n}",
            "grid.sides=wall",
            "grid.top=wall",
            f"run.dt={CFL / n}",
            "run.progress=false",
            "advection=muscl",
            "advection.velocity=bfecc",
            "advection.velocity_pressure=trapezoidal",
            "pressure=fft",
            "scene.nu=0",
        ]
        + [
            f"scene.terms.{t}=false"
            for t in ("buoyancy", "confinement", "external_force", "particles", "emitter", "diffuse_temperature")
        ]
        + ["scene.terms.diffuse_vapor=false"]
    )
    run = build_run(cfg)
    assert run.stepper.velocity_pressure
    run.stepper.initialise()
    s = run.state
    g, u, v, w = vortex(n)
    s.u[...], s.v[...], s.w[...] = u, v, w
    for _ in range(steps):
        run.stepper.step(CFL / n)
    g, u, v, w = vortex(n)
    adv = build("advection", scheme("muscl", "bfecc", "trapezoidal"), grid=g)
    proj, p = build("pressure", {"name": "fft"}, grid=g), np.zeros(g.shape)
    bu, bv, bw = np.empty_like(u), np.empty_like(v), np.empty_like(w)
    for _ in range(steps):
        adv.advect_velocity(g, u, v, w, CFL / n, bu, bv, bw, pressure=p, rho=1.0)
        u, bu, v, bv, w, bw = bu, u, bv, v, bw, w
        proj.project(g, u, v, w, CFL / n, 1.0, p)
    for a, b in ((s.u, u), (s.w, w), (s.p, p)):
        assert np.array_equal(a, b)
    assert s.p.any()


def table(ns=(32, 64, 128, 256)) -> str:
    """The markdown table of docs/numerics.md#velocity-advection: the loss and observed orders per scheme."""
    rows = [
        ("muscl", "semi_lagrangian", "arrival"),
        ("muscl", "maccormack", "arrival"),
        ("muscl", "bfecc", "arrival"),
        ("muscl", "semi_lagrangian", "trapezoidal"),
        ("muscl", "maccormack", "trapezoidal"),
        ("muscl", "bfecc", "trapezoidal"),
    ]
    head = "| `velocity` | `velocity_pressure` | " + " | ".join(f"{n}" for n in ns) + " | observed orders |"
    lines = [head, "|" + "---|" * (len(ns) + 3)]
    for name, vel, pres in rows:
        e = [ke_loss(n, scheme(name, vel, pres)) for n in ns]
        o = ", ".join(f"{x:.2f}" for x in orders(e))
        lines.append(f"| `{vel}` | `{pres}` | " + " | ".join(f"{100 * x:.3g}%" for x in e) + f" | {o} |")
        print(lines[-1], file=sys.stderr, flush=True)
    return "\n".join(lines)


def translating_error(n: int, params: dict, drift: float = 1.0) -> float:
    """Relative L2 error at t = 1 of the vortex carried along a periodic x at ``drift`` (an unsteady
    Euler solution: u = drift + u_TG(x - drift t)), half a wavelength high, at CFL 0.5 on the
    largest speed.  The paths follow the velocity of the start of each step: first order here."""
    g = MacGrid(n, 1, n // 2, h=1.0 / n, sides="periodic", top="wall")

    def exact(t):
        xf, zf, xc, zc = g.faces("x") - drift * t, g.faces("z"), g.centres("x") - drift * t, g.centres("z")
        u = drift + (np.sin(K * xf)[None, :] * np.cos(K * zc)[:, None])[:, None, :]
        return u.copy(), (-np.cos(K * xc)[None, :] * np.sin(K * zf)[:, None])[:, None, :].copy()

    u, w = exact(0.0)
    v = np.zeros(g.shape_v)
    adv = build("advection", params, grid=g)
    proj, p = build("pressure", {"name": "fft"}, grid=g), np.zeros(g.shape)
    steps = int(round(T_END * (drift + 1.0) / (CFL * g.h)))
    dt = T_END / steps
    kw = {"pressure": p, "rho": 1.0} if getattr(adv, "uses_pressure", False) else {}
    bu, bv, bw = np.empty_like(u), np.empty_like(v), np.empty_like(w)
    for _ in range(steps):
        adv.advect_velocity(g, u, v, w, dt, bu, bv, bw, **kw)
        u, bu, v, bv, w, bw = bu, u, bv, v, bw, w
        proj.project(g, u, v, w, dt, 1.0, p)
    ue, we = exact(T_END)
    du, dw = (u - ue)[:, :, :-1], w - we
    ref = float(((ue[:, :, :-1] - drift) ** 2).sum() + (we**2).sum())
    return math.sqrt(float((du * du).sum() + (dw * dw).sum()) / ref)


if __name__ == "__main__":
    if sys.argv[1:] == ["translating"]:
        for pres in ("arrival", "trapezoidal"):
            e = [translating_error(n, scheme("muscl", "bfecc", pres)) for n in NS]
            print(f"bfecc {pres}: " + ", ".join(f"{100 * x:.3g}%" for x in e), "orders", orders(e))
    else:
        print(table())
