"""Rayleigh–Bénard onset: viscosity, Dirichlet plates and periodic sides validated together (issues 5, 16).

Both ways (issue 16): rigid plates (``Setup(walls="no_slip")``, the default), whose onset is
found as below and extrapolated in space (:func:`onset_space_extrapolated`: -0.14 % from the
neutral Ra of the box's wavelength from nz = 12 and 16), and free-slip plates
(``Setup(walls="free_slip")``), whose growth rate has a closed form (:func:`free_slip_growth_rate`,
Rayleigh 1916; -1.58 % at nz = 16, Ra = 2000) and a discrete twin derived by hand
(:func:`free_slip_discrete_growth_rate`, matched to 3e-8).  The plates are the scene's keys
``scene.walls`` and ``scene.plates``, made into the diffusion plugin's conditions by the same
:class:`~steamlab.diffusion.bc.Boundary` constructors the stepper uses, so the same layer is the
scene ``rayleigh_benard_rigid`` / ``rayleigh_benard_free`` (:meth:`Setup.scene_overrides` gives the
overrides for any Setup; from the same state the stepper and this module agree bit for bit).

A fluid layer of depth d between a hot rigid plate (bottom) and a cold rigid plate (top),
periodic in x and y, becomes unstable when the Rayleigh number Ra = g alpha dT d^3 /
(nu kappa) exceeds the classical critical value 1707.76 (rigid-rigid plates; critical
wavenumber k_c = 3.117 / d, wavelength 2.016 d).  This module measures, with steamlab's
own parts, the growth rate sigma of a small perturbation for several Ra and finds where
sigma changes sign.  ``python -m steamlab.studies.rayleigh_benard`` prints the tables below.

Set-up (dimensionless: d = 1, kappa = 1, dT = 1, time in d^2 / kappa; Pr = nu / kappa = 1):

- grid: :class:`steamlab.core.grid.MacGrid` with ``sides="periodic"``, ``top="wall"``, nz
  cells across the layer (h = d / nz), nx = 2 nz along x, ny = 1 (quasi-2D, periodic y).
  The box is one wavelength of 2.0 d (k = pi / d) rather than 2.016 d, since cubic cells
  cannot give 2.016 with small nz; the neutral Ra at k = pi is 1707.92, 0.01 % above the
  minimum (:func:`neutral_curve`, an independent solve of the continuous problem);
- temperature: the full T with T_a = 1, the plates held at T_a + 1/2 (bottom) and
  T_a - 1/2 (top) by the run's diffusion plugin with a Dirichlet
  :class:`~steamlab.diffusion.bc.Boundary` (kappa = 1); the conduction profile
  T_0 = T_a + 1/2 - z is its exact discrete steady state;
- buoyancy: :class:`steamlab.physics.forces.Buoyancy` (docs/model.md#equations (2.3), Boussinesq) with
  k_b = Ra Pr T_a, rho = 1, so that B = Ra Pr (T - T_a);
- viscosity: the same diffusion plugin on u, v, w with nu = Pr and its default viscous
  conditions (no-slip plates, periodic sides);
- pressure: the registry's plugin (default ``fft``: exact for periodic sides and a closed
  box; ``iccg`` and ``mic0`` at tol 1e-10 give the same sigma to 1e-12);
- advection, linearised explicitly (the default): the perturbation's self-advection is
  second order in its amplitude and dropped; the advection of the conduction profile,
  -w dT_0/dz = +w dT/d, is added at the cell centres (w averaged from its two faces).
  The system is then linear and sigma does not depend on the amplitude (1e-3 dT).
  ``Setup(advection={"name": ...})`` instead advects the full T and the velocity with a
  registry plugin: at amplitude 1e-6 and Ra = 1800, semi_lagrangian changes sigma by
  -0.017 (2 in Ra, 0.13 % of Ra_c), monotone cubic by +0.004, maccormack by -0.001.

One step of dt, in the order of steamlab's stepper: buoyancy, (advection,) viscosity,
projection, base advection of T, heat diffusion.  The splitting is first order in dt.

Measurement: the initial state is T_0 + A sin(pi z) cos(2 pi x / Lx) at rest; the kinetic
energy E(t) (:func:`steamlab.records.diagnostics.kinetic_energy`) is recorded every step and
sigma is the least-squares slope of ln(E)/2 over the window t in [0.25, 0.45] d^2/kappa.
The next mode decays about 40-60 kappa/d^2 faster than the leading one, so by t = 0.25
it is below e^-10 of it: the slopes over [0.25, 0.35] and [0.35, 0.45] agree to 1e-5.
Ra_c is the zero of sigma by linear interpolation between the bracketing pair, refined
by one regula-falsi step (a run at the estimate).

Results (explicit diffusion, fft pressure; sigma in kappa/d^2), nz = 16, nx = 32:

    Ra       sigma, dt = 0.05 h^2 (1.95e-4)   sigma, dt = 0.025 h^2
    1500     -1.4844                          -1.4349
    1600     -0.6829                          -0.6326
    1700     +0.0967                          +0.1478
    1800     +0.8563                          +0.9080
    1900     +1.5971                          +1.6495
    Ra_c     1687.45 (-1.19 %)                1680.86 (-1.58 %)

Ra_c extrapolated to dt -> 0: 1674.27 (-1.96 %); Crank–Nicolson diffusion at dt = 0.1 h^2
gives 1675.27 directly, so the first-order time error is forward Euler's.  The error
at dt -> 0 is the second-order space error: -3.38, -1.96, -0.89, -0.50 % at nz = 12, 16,
24, 32 (observed orders 1.89, 1.95, 2.00), i.e. about -5 (h/d)^2.  nz = 16 is the
coarsest layer inside 3 % at every dt.  Each Ra takes about 0.7 s at nz = 16 on one
thread (2304 steps).
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
import time
from dataclasses import dataclass, field, replace

import numba
import numpy as np
from numba import prange

from steamlab.core.build import check_boundaries
from steamlab.core.grid import MacGrid
from steamlab.core.registry import build
from steamlab.core.state import State
from steamlab.diffusion.bc import Boundary
from steamlab.kernels.jit import jit
from steamlab.kernels.reductions import kinetic_energy
from steamlab.physics.forces import Buoyancy

RA_C = 1707.762  # rigid-rigid critical Rayleigh number (Chandrasekhar 1961; Reid & Harris 1958)
K_C = 3.1163  # critical wavenumber times d
WAVELENGTH_C = 2.0 * math.pi / K_C  # 2.016 d


@dataclass
class Setup:
    """Resolution, time step, measuring window and the plugins of one growth-rate measurement."""

    nz: int = 16  # cells across the layer
    nx: int | None = None  # cells along x; default 2 nz (a wavelength of 2.0 d)
    Pr: float = 1.0  # Prandtl number nu / kappa
    dt_factor: float = 0.05  # dt = dt_factor h^2 / max(nu, kappa)
    window: tuple = (0.25, 0.45)  # fit window in d^2 / kappa (the run ends at its end)
    amplitude: float = 1e-3  # of the initial temperature perturbation, in dT
    diffusion: dict = field(default_factory=lambda: {"name": "explicit"})
    pressure: dict = field(default_factory=lambda: {"name": "fft"})
    advection: dict | None = None  # None: linearised explicitly; else a registry advection plugin on the full T
    walls: str = "no_slip"  # the plates' velocity condition (scene.walls): no_slip (rigid) | free_slip (stress-free)
    threads: int = 1  # numba threads while stepping (0: leave numba's setting); tiny grids run fastest on one

    @property
    def h(self) -> float:
        return 1.0 / self.nz

    @property
    def cells_x(self) -> int:
        return 2 * self.nz if self.nx is None else int(self.nx)

    @property
    def dt(self) -> float:
        return self.dt_factor * self.h**2 / max(self.Pr, 1.0)

    @property
    def steps(self) -> int:
        return int(math.ceil(self.window[1] / self.dt - 1e-9))

    def describe(self) -> str:
        adv = "linearised" if self.advection is None else self.advection["name"]
        return (
            f"nz={self.nz} cells across the layer, nx={self.cells_x} along x (Lx = {self.cells_x / self.nz:.4g} d), "
            f"ny=1; Pr={self.Pr:g}; dt={self.dt:.4g} d^2/kappa ({self.dt_factor:g} h^2/max(nu, kappa)), "
            f"{self.steps} steps; fit window t in [{self.window[0]:g}, {self.window[1]:g}] d^2/kappa; "
            f"diffusion={self.diffusion['name']}, pressure={self.pressure['name']}, advection={adv}; "
            f"plates {self.walls}"
        )

    def scene_overrides(self, Ra: float) -> list[str]:
        """The Hydra overrides that set this layer up as a scene run by steamlab's own stepper
        (conf/scene/rayleigh_benard_rigid.yaml or _free.yaml, then the grid, the step and Ra): the
        same buoyancy, walls, plates, viscosity and diffusion.  The stepper advects with the run's
        advection plugin, so it is this Setup with ``advection`` that plugin (default muscl)."""
        scene = "rayleigh_benard_rigid" if self.walls == "no_slip" else "rayleigh_benard_free"
        out = [
            f"scene={scene}",
            f"grid.shape=[{self.cells_x},1,{self.nz}]",
            f"grid.h={self.h!r}",
            f"run.dt={self.dt!r}",
            f"run.steps={self.steps}",
            f"scene.k_b={Ra * self.Pr * RayleighBenard.T_a / RayleighBenard.dT!r}",
            f"scene.nu={self.Pr!r}",
            f"diffusion={self.diffusion['name']}",
            f"pressure={self.pressure['name']}",
        ]
        out += [f"diffusion.{k}={v!r}" for k, v in self.diffusion.items() if k != "name"]
        out += [f"pressure.{k}={v!r}" for k, v in self.pressure.items() if k != "name"]
        if self.advection is not None:
            out.append(f"advection={self.advection['name']}")
            out += [f"advection.{k}={v!r}" for k, v in self.advection.items() if k != "name"]
        return out


@jit(parallel=True)
def _base_advection(T, w, s):
    """T -= dt w dT_0/dz at the cell centres, with s = -dt dT_0/dz and w averaged from its two faces."""
    nz, ny, nx = T.shape
    for k in prange(nz):
        for j in range(ny):
            for i in range(nx):
                T[k, j, i] += s * 0.5 * (w[k, j, i] + w[k + 1, j, i])


class RayleighBenard:
    """The layer at one Ra: grid, state and plugins built once; :meth:`run` measures sigma."""

    T_a = 1.0
    dT = 1.0

    def __init__(self, Ra: float, setup: Setup | None = None) -> None:
        self.Ra = float(Ra)
        self.setup = su = setup or Setup()
        self.grid = g = MacGrid(su.cells_x, 1, su.nz, h=su.h, sides="periodic", top="wall")
        self.state = State(g, 0)
        self.dt = su.dt
        self.nu, self.kappa = su.Pr, 1.0
        self.diffusion = build("diffusion", su.diffusion, grid=g, dt=self.dt)
        self.pressure = build("pressure", su.pressure, grid=g, dt=self.dt)
        check_boundaries("diffusion", su.diffusion["name"], self.diffusion, g)
        check_boundaries("pressure", su.pressure["name"], self.pressure, g)
        self.advection = None
        if su.advection is not None:
            self.advection = build("advection", su.advection, grid=g, dt=self.dt)
            check_boundaries("advection", su.advection["name"], self.advection, g)
        # g alpha = Ra nu kappa / (dT d^3); B = k_b (T - T_a) / (T_a rho)
        self.buoyancy = Buoyancy(self.Ra * self.nu * self.kappa / self.dT * self.T_a, self.T_a, 1.0)
        # the scene's keys (scene.walls, scene.plates), turned into the diffusion plugin's conditions by the
        # same functions the stepper uses
        self.walls = {"sides": "no_slip", "bottom": su.walls, "top": su.walls}
        self.velocity_bc = {c: Boundary.velocity(g, c, self.walls) for c in "uvw"}
        self.plates = Boundary.plates(g, self.plate_values(), "T")
        self.energy = np.zeros(su.steps + 1)
        self.times = np.arange(su.steps + 1) * self.dt

    @classmethod
    def plate_values(cls) -> dict:
        """``scene.plates`` of the layer: the bottom at T_a + dT / 2, the top at T_a - dT / 2."""
        return {"bottom": {"T": cls.T_a + 0.5 * cls.dT}, "top": {"T": cls.T_a - 0.5 * cls.dT}}

    def conduction(self) -> np.ndarray:
        z = self.grid.centres("z")[:, None, None]
        return np.broadcast_to(self.T_a + self.dT * (0.5 - z), self.grid.shape)

    def initialise(self) -> None:
        s, g = self.state, self.grid
        x = g.centres("x")[None, None, :]
        z = g.centres("z")[:, None, None]
        s.T[...] = self.conduction() + self.setup.amplitude * self.dT * np.sin(np.pi * z) * np.cos(
            2.0 * np.pi * x / g.extent[0]
        )
        for a in (s.u, s.v, s.w, s.p):
            a.fill(0.0)

    def step(self) -> None:
        s, g, dt = self.state, self.grid, self.dt
        self.buoyancy.apply(s, dt)
        if self.advection is not None:
            self.advection.advect_velocity(g, s.u, s.v, s.w, dt, s.u_b, s.v_b, s.w_b)
            s.swap_velocity()
        for c in "uvw":  # viscosity: the plates no-slip or free-slip (setup.walls), periodic sides
            self.diffusion.diffuse(g, getattr(s, c), self.nu, dt, getattr(s, c + "_b"), bc=self.velocity_bc[c], loc=c)
        s.swap_velocity()
        self.pressure.project(g, s.u, s.v, s.w, dt, 1.0, s.p)
        if self.advection is None:
            _base_advection(s.T, s.w, dt * self.dT)  # -dt w dT_0/dz with dT_0/dz = -dT / d
        else:
            self.advection.advect_scalar(g, s.T, s.u, s.v, s.w, dt, s.T_b)
            s.swap_scalar("T")
        self.diffusion.diffuse(g, s.T, self.kappa, dt, s.T_b, bc=self.plates)
        s.swap_scalar("T")

    @contextlib.contextmanager
    def _threads(self):
        """numba runs on ``setup.threads`` threads inside (restored after)."""
        before = numba.get_num_threads()
        if self.setup.threads:
            numba.set_num_threads(min(self.setup.threads, numba.config.NUMBA_NUM_THREADS))
        try:
            yield
        finally:
            numba.set_num_threads(before)

    def advance(self, steps: int) -> None:
        """``steps`` steps on ``setup.threads`` threads."""
        with self._threads():
            for _ in range(steps):
                self.step()

    def run(self) -> float:
        """Step to the end of the window; returns sigma (kappa / d^2) and keeps E(t) in ``energy``."""
        self.initialise()
        s, vol = self.state, self.grid.cell_volume
        with self._threads():
            self.energy[0] = kinetic_energy(s.u, s.v, s.w, vol)
            for n in range(1, self.energy.size):
                self.step()
                self.energy[n] = kinetic_energy(s.u, s.v, s.w, vol)
        return self.sigma()

    def sigma(self, window: tuple | None = None) -> float:
        """Least-squares slope of ln(E)/2 over ``window`` (default the setup's)."""
        t0, t1 = window or self.setup.window
        sel = (self.times >= t0 - 1e-12) & (self.times <= t1 + 1e-12)
        if sel.sum() < 3 or not np.all(self.energy[sel] > 0):
            raise ValueError(f"no positive kinetic energy to fit in the window [{t0}, {t1}]")
        slope = np.polyfit(self.times[sel], np.log(self.energy[sel]), 1)[0]
        return 0.5 * slope


def growth_rate(Ra: float, setup: Setup | None = None) -> float:
    """sigma(Ra) in kappa / d^2, measured as in the module docstring."""
    return RayleighBenard(Ra, setup).run()


def _crossing(a, b) -> float:
    (r0, s0), (r1, s1) = a, b
    return r0 - s0 * (r1 - r0) / (s1 - s0)


def onset(ras=(1600.0, 1800.0), setup: Setup | None = None, refine: int = 1):
    """sigma at each Ra of ``ras``, the sign change by linear interpolation between the bracketing
    pair, refined ``refine`` times by regula falsi.  Returns (rows [(Ra, sigma), ...] sorted, Ra_c)."""
    setup = setup or Setup()
    rows = {float(r): growth_rate(r, setup) for r in ras}
    for _ in range(4):  # no sign change (a coarse layer, or a bracket too narrow): widen by 200 in Ra
        pts = sorted(rows.items())
        if pts[0][1] < 0.0 <= pts[-1][1]:
            break
        r = pts[0][0] - 200.0 if pts[0][1] >= 0.0 else pts[-1][0] + 200.0
        rows[r] = growth_rate(r, setup)
    ra_c = math.nan
    for it in range(refine + 1):
        pts = sorted(rows.items())
        pairs = [(a, b) for a, b in zip(pts, pts[1:]) if a[1] < 0.0 <= b[1]]
        if not pairs:
            raise ValueError(f"sigma does not change sign over Ra = {[r for r, _ in pts]}: {pts}")
        ra_c = _crossing(*pairs[0])
        if it < refine:
            rows[ra_c] = growth_rate(ra_c, setup)
    return sorted(rows.items()), ra_c


def onset_dt_extrapolated(ras=(1600.0, 1800.0), setup: Setup | None = None, refine: int = 1):
    """:func:`onset` at the setup's dt and at dt / 2, and Ra_c extrapolated to dt -> 0 (the splitting is
    first order in dt: Ra_c(0) = 2 Ra_c(dt/2) - Ra_c(dt)).  Returns (rows, Ra_c) at dt, the same at
    dt / 2, and the extrapolated Ra_c."""
    setup = setup or Setup()
    half = replace(setup, dt_factor=0.5 * setup.dt_factor)
    rows1, rc1 = onset(ras, setup, refine)
    rows2, rc2 = onset(ras, half, refine)
    return (rows1, rc1), (rows2, rc2), 2.0 * rc2 - rc1


def neutral_curve(k: float, n: int = 48) -> float:
    """The neutral Ra at wavenumber k for rigid plates (Pr-independent), from the continuous problem
    (D^2 - k^2)^3 W = -Ra k^2 W with W = DW = (D^2 - k^2)^2 W = 0 at z = 0, 1, solved by second-order
    finite differences on n points and Richardson-extrapolated (n, 2n): an independent check of
    the critical values quoted above (K_C, RA_C) and of the wavelength 2.0 d used here."""

    def ra(n):
        # A W = Ra k^2 T and B T = -W with A = (D^2 - k^2)^2 (W = DW = 0), B = D^2 - k^2 (T = 0):
        # -B A W = Ra k^2 W, the smallest positive eigenvalue
        hz = 1.0 / n
        m = n - 1  # interior points
        L = (np.diag(np.full(m, -2.0)) + np.diag(np.ones(m - 1), 1) + np.diag(np.ones(m - 1), -1)) / hz**2
        L4 = L @ L
        # DW = 0 by the ghost W_-1 = W_1: D^2 W at the plate is 2 W_1 / h^2, which L @ L drops
        L4[0, 0] += 2.0 / hz**4
        L4[-1, -1] += 2.0 / hz**4
        eye = np.eye(m)
        A = L4 - 2 * k**2 * L + k**4 * eye
        B = L - k**2 * eye
        ev = np.linalg.eigvals(-B @ A) / k**2
        ev = ev[np.abs(ev.imag) < 1e-9 * np.abs(ev.real)].real
        return ev[ev > 0].min()

    r1, r2 = ra(n), ra(2 * n)
    return (4.0 * r2 - r1) / 3.0


def onset_space_extrapolated(nzs=(12, 16), ras=(1600.0, 1800.0), setup: Setup | None = None, refine: int = 1):
    """:func:`onset_dt_extrapolated` at two resolutions nz_1 < nz_2 (each at dt -> 0), then Richardson in
    space: the remaining error is second order (-5 (h/d)^2), so Ra_c(h -> 0) = (nz_2^2 Ra_2 - nz_1^2 Ra_1)
    / (nz_2^2 - nz_1^2).  Returns ({nz: Ra_c at dt -> 0}, the extrapolated Ra_c)."""
    setup = setup or Setup()
    rc = {n: onset_dt_extrapolated(ras, replace(setup, nz=n, nx=None), refine)[2] for n in nzs}
    return rc, richardson_space(rc)


def richardson_space(rc: dict) -> float:
    """Second-order Richardson extrapolation of {nz: value} at two resolutions to h -> 0."""
    (n1, r1), (n2, r2) = sorted(rc.items())
    return (n2 * n2 * r2 - n1 * n1 * r1) / (n2 * n2 - n1 * n1)


# --- free-slip plates: the exact dispersion relation -------------------------------------------


def free_slip_growth_rate(Ra: float, k: float = math.pi, Pr: float = 1.0) -> float:
    """The growth rate between free-slip plates (Rayleigh 1916), exact, in kappa / d^2.

    With stress-free, fixed-temperature plates (w = d^2 w / dz^2 = theta = 0 at z = 0, d) the modes are
    w, theta ~ sin(pi z / d) cos(k x) exactly.  In this module's units (d = kappa = dT = 1, buoyancy
    B = Ra Pr theta, base gradient dT_0/dz = -1) the linear equations d(lap w)/dt = Pr lap^2 w +
    Ra Pr lap_h theta and d(theta)/dt = w + lap theta give, with lap -> -q^2, q^2 = k^2 + pi^2 and
    lap_h -> -k^2,

        (sigma + Pr q^2) (sigma + q^2) q^2 = Ra Pr k^2,

    whose larger root is sigma = [-(1 + Pr) q^2 + sqrt((1 - Pr)^2 q^4 + 4 Ra Pr k^2 / q^2)] / 2.  It is
    zero at Ra = q^6 / k^2 (:func:`free_slip_neutral`; 8 pi^4 = 779.27 at k = pi, the minimum
    27 pi^4 / 4 = 657.51 at k = pi / sqrt 2)."""
    q2 = k * k + math.pi**2
    return 0.5 * (-(1.0 + Pr) * q2 + math.sqrt((1.0 - Pr) ** 2 * q2 * q2 + 4.0 * Ra * Pr * k * k / q2))


def free_slip_neutral(k: float = math.pi) -> float:
    """The neutral Ra between free-slip plates at wavenumber k: (k^2 + pi^2)^3 / k^2."""
    return (k * k + math.pi**2) ** 3 / (k * k)


def free_slip_discrete_growth_rate(Ra: float, setup: Setup) -> float:
    """What :class:`RayleighBenard` must measure with free-slip plates, derived by hand from its step.

    On the MAC grid with free-slip plates the discrete modes are the continuous ones sampled:
    theta = Th sin(pi z) cos(k x) at the centres (Dirichlet ghost -interior), w = W sin(pi z) cos(k x)
    on the w faces (held 0 on the plates), u = U cos(pi z) sin(k x) on the u faces (mirrored ghost).
    With s_k = sin(k h / 2), s_p = sin(pi h / 2), c_p = cos(pi h / 2) and S = s_k^2 + s_p^2 the
    7-point Laplacian of each is -lam, lam = 4 S / h^2; the buoyancy averages theta onto the w faces
    (a factor c_p), the base advection averages w onto the centres (c_p); the exact projection keeps
    s_k U + s_p W = 0, so the buoyancy's W-increment survives as a fraction s_k^2 / S.  One step
    (buoyancy, viscosity, projection, base advection, heat diffusion) is then the 2 x 2 map

        W' = g_nu (W + dt Ra Pr c_p (s_k^2 / S) Th),   Th' = g_kappa (Th + dt c_p W'),

    g the diffusion plugin's amplification of lam (forward Euler (1 - D dt lam / n)^n over n
    sub-steps; the theta scheme (1 - (1 - theta) D dt lam) / (1 + theta D dt lam)).  sigma is the log of
    its larger eigenvalue over dt.  Requires the linearised advection and an exact projection."""
    if setup.advection is not None:
        raise ValueError("the discrete dispersion relation is for the linearised advection (Setup.advection=None)")
    h, dt, Pr, k = setup.h, setup.dt, setup.Pr, 2.0 * math.pi / (setup.cells_x * setup.h)
    sk, sp, cp = math.sin(0.5 * k * h), math.sin(0.5 * math.pi * h), math.cos(0.5 * math.pi * h)
    S = sk * sk + sp * sp
    lam = 4.0 * S / (h * h)
    name = setup.diffusion["name"]
    plugin = build("diffusion", setup.diffusion)

    def amp(D: float, weight: float) -> float:
        x = D * dt * lam
        if name == "explicit":
            n = plugin.substeps(dt, D, h, weight)
            return (1.0 - x / n) ** n
        if name == "implicit":
            th = float(plugin.params.theta)
            return (1.0 - (1.0 - th) * x) / (1.0 + th * x)
        raise ValueError(f"no discrete dispersion relation for diffusion={name}")

    g_nu, g_k = amp(Pr, 6.0), amp(1.0, 7.0)  # weight 7: the Dirichlet plates of the temperature
    a = dt * Ra * Pr * cp * sk * sk / S
    M = np.array([[g_nu, g_nu * a], [g_k * dt * cp * g_nu, g_k * (1.0 + dt * cp * g_nu * a)]])
    return math.log(np.abs(np.linalg.eigvals(M)).max()) / dt


# --- the scenes as validation cases (steamlab/studies/validation.py) ----------------------------------


@dataclass(frozen=True)
class Layer:
    """The dimensionless numbers of a Rayleigh-Benard scene (a composed config with scene.plates)."""

    Ra: float
    Pr: float
    k: float  # the box's wavenumber, 2 pi d / Lx
    nz: int
    walls: str  # the plates' condition, no_slip | free_slip
    time_unit: float  # d^2 / kappa in the scene's time unit

    @classmethod
    def of(cls, cfg) -> Layer:
        """From the scene: g alpha = k_b / T_a (B = k_b (T - T_a) / T_a, rho = 1), dT the plates'
        difference, d the box's height, kappa = D_t, nu = scene.nu."""
        sc, g = cfg.scene, cfg.grid
        nx, _, nz = (int(n) for n in g.shape)
        d, Lx = nz * float(g.h), nx * float(g.h)
        dT = float(sc.plates.bottom.T) - float(sc.plates.top.T)
        kappa, nu = float(sc.D_t), float(sc.nu)
        if not (dT > 0 and kappa > 0 and nu > 0 and sc.walls.bottom == sc.walls.top):
            raise ValueError(
                "not a Rayleigh-Benard layer: needs plates hot below (dT > 0), D_t > 0, nu > 0, equal walls"
            )
        Ra = float(sc.k_b) / float(sc.T_a) / float(sc.rho) * dT * d**3 / (nu * kappa)
        return cls(Ra, nu / kappa, 2.0 * math.pi * d / Lx, nz, str(sc.walls.bottom), d * d / kappa)


def recorded_growth_rate(time, kinetic_energy, window=(0.25, 0.45), time_unit: float = 1.0) -> float:
    """sigma (per ``time_unit``) as the least-squares slope of ln(E)/2 over ``window`` (in time_unit)."""
    t = np.asarray(time, dtype=float) / time_unit
    e = np.asarray(kinetic_energy, dtype=float)
    sel = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    if sel.sum() < 3 or not np.all(e[sel] > 0):
        raise ValueError(f"no positive kinetic energy to fit in the window {window} (t up to {t.max():.4g})")
    return 0.5 * float(np.polyfit(t[sel], np.log(e[sel]), 1)[0])


def _scene_sigma(run) -> tuple[float, Layer]:
    d = run.diagnostics
    layer = Layer.of(run.cfg)
    t = np.asarray(d["time_model"] if "time_model" in d else d["time"])
    return recorded_growth_rate(t, np.asarray(d["kinetic_energy"]), time_unit=layer.time_unit), layer


def free_slip_case(run) -> tuple[float, float]:
    """The scene's growth rate (diagnostics.nc, t in [0.25, 0.45] d^2 / kappa) against Rayleigh's exact one."""
    sigma, layer = _scene_sigma(run)
    if layer.walls != "free_slip":
        raise ValueError(f"the scene's plates are {layer.walls}, not free_slip")
    return sigma, free_slip_growth_rate(layer.Ra, layer.k, layer.Pr)


def rigid_case_growth_rate(run) -> tuple[float, float]:
    """The scene's growth rate against this module's (linearised advection) at the same grid, dt and Ra:
    the scene's stepper (muscl's advection of the full T) is the study's layer."""
    sigma, layer = _scene_sigma(run)
    dt_factor = float(run.cfg.run.dt) / layer.time_unit * layer.nz**2 * max(layer.Pr, 1.0)
    su = Setup(nz=layer.nz, Pr=layer.Pr, dt_factor=dt_factor)
    return sigma, growth_rate(layer.Ra, su)


ONSET_BRACKET = (1600.0, 1800.0)  # the Ra pair the rigid onset is interpolated from (then one regula falsi)


def rigid_case_onset(run) -> tuple[float, float]:
    """Ra_c by this module at the scene's nz and 3/4 of it (each dt -> 0, then Richardson in space)
    against the neutral Ra of the scene's wavelength (:func:`neutral_curve`)."""
    layer = Layer.of(run.cfg)
    if layer.walls != "no_slip":
        raise ValueError(f"the scene's plates are {layer.walls}, not no_slip")
    n2 = layer.nz
    n1 = (3 * n2) // 4
    su = Setup(nz=n2, Pr=layer.Pr)
    _, rc = onset_space_extrapolated((n1, n2), ONSET_BRACKET, su)
    return rc, neutral_curve(layer.k)


def validation_cases() -> dict:
    """The Rayleigh-Benard entries of :data:`steamlab.studies.validation.CASES` (conf/validation/NAME.yaml)."""
    from steamlab.studies.validation import Case, Check

    return {
        "rayleigh_benard_free": Case(
            "Rayleigh-Benard between free-slip plates: the growth rate against Rayleigh's (1916) exact relation",
            [
                Check(
                    "growth rate sigma (kappa/d^2) against the exact dispersion relation",
                    free_slip_case,
                    0.02,
                    rule="rel",
                    note="nz = 16, dt = 0.05 h^2 (measured -0.60 %; the linearised study -1.58 %)",
                )
            ],
        ),
        "rayleigh_benard_rigid": Case(
            "Rayleigh-Benard between rigid plates: the onset against the neutral Ra of the box's wavelength",
            [
                Check(
                    "Ra_c (nz and 3/4 nz, dt -> 0, Richardson in space) against the neutral curve",
                    rigid_case_onset,
                    0.01,
                    rule="rel",
                    note="measured -0.14 % from nz = 12, 16",
                ),
                Check(
                    "the scene's growth rate against the study's at its grid and Ra",
                    rigid_case_growth_rate,
                    0.01,
                    rule="rel",
                    note="muscl's advection of the full T against the linearised one (measured -0.18 %)",
                ),
            ],
        ),
    }


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m steamlab.studies.rayleigh_benard",
        description="Rayleigh-Benard onset with steamlab's parts: sigma(Ra) and Ra_c",
    )
    p.add_argument("--nz", type=int, nargs="+", default=[16], help="cells across the layer (one table per value)")
    p.add_argument("--ra", type=float, nargs="+", default=[1500.0, 1600.0, 1700.0, 1800.0, 1900.0])
    p.add_argument("--pr", type=float, default=1.0)
    p.add_argument("--dt-factor", type=float, default=0.05, help="dt = factor h^2 / max(nu, kappa)")
    p.add_argument("--window", type=float, nargs=2, default=[0.25, 0.45])
    p.add_argument("--diffusion", default="explicit")
    p.add_argument("--pressure", default="fft")
    p.add_argument("--refine", type=int, default=1, help="regula-falsi refinements after the interpolation")
    p.add_argument("--no-extrapolate", action="store_true", help="skip the second run at dt/2 and the dt -> 0 value")
    p.add_argument(
        "--walls",
        choices=("no_slip", "free_slip"),
        default="no_slip",
        help="the plates: no_slip (rigid: onset tables) or free_slip (growth rates against the exact relation)",
    )
    a = p.parse_args(argv)
    if a.walls == "free_slip":
        return _free_slip_table(a)
    print(
        f"rigid-rigid reference: Ra_c = {RA_C}, k_c = {K_C} (wavelength {WAVELENGTH_C:.4f} d); "
        f"neutral Ra at k = pi (wavelength 2.0 d): {neutral_curve(math.pi):.2f}"
    )

    def table(su, rows, ra_c, seconds):
        print(f"\n{su.describe()}")
        print(f"{'Ra':>10} {'sigma (kappa/d^2)':>18}")
        for r, s in rows:
            print(f"{r:10.2f} {s:18.5f}")
        print(f"Ra_c = {ra_c:.2f}: {100 * (ra_c / RA_C - 1):+.2f} % from {RA_C} ({seconds:.1f} s)")

    rc0 = {}
    for nz in a.nz:
        su = _cli_setup(a, nz)
        rcs = []
        for s in [su] if a.no_extrapolate else [su, replace(su, dt_factor=0.5 * su.dt_factor)]:
            t0 = time.perf_counter()
            rows, ra_c = onset(a.ra, s, refine=a.refine)
            table(s, rows, ra_c, time.perf_counter() - t0)
            rcs.append(ra_c)
        if len(rcs) == 2:
            r0 = 2 * rcs[1] - rcs[0]
            print(f"Ra_c extrapolated to dt -> 0 (first order): {r0:.2f}: {100 * (r0 / RA_C - 1):+.2f} % from {RA_C}")
            rc0[nz] = r0
    if len(rc0) >= 2:
        n1, n2 = sorted(rc0)[-2:]
        r = richardson_space({n1: rc0[n1], n2: rc0[n2]})
        neutral = neutral_curve(math.pi)
        print(
            f"Ra_c extrapolated to h -> 0 (second order, nz = {n1}, {n2}): {r:.2f}: "
            f"{100 * (r / neutral - 1):+.2f} % from the neutral Ra at the box's wavelength, {neutral:.2f}"
        )
    return 0


def _cli_setup(a, nz: int, walls: str = "no_slip") -> Setup:
    """The Setup of the command line's arguments ``a`` at ``nz`` cells across the layer."""
    return Setup(
        nz=nz,
        Pr=a.pr,
        dt_factor=a.dt_factor,
        window=tuple(a.window),
        diffusion={"name": a.diffusion},
        pressure={"name": a.pressure},
        walls=walls,
    )


def _free_slip_table(a) -> int:
    """sigma between free-slip plates at each Ra and nz, against the exact and the scheme's own relation."""
    print(f"free-slip plates: neutral Ra at k = pi (wavelength 2.0 d) = 8 pi^4 = {free_slip_neutral(math.pi):.2f}")
    for nz in a.nz:
        su = _cli_setup(a, nz, walls="free_slip")
        print(f"\n{su.describe()}")
        print(f"{'Ra':>10} {'sigma':>10} {'exact':>10} {'error %':>8} {'scheme':>10} {'rel. diff':>10}")
        for ra in a.ra:
            sg, ex = growth_rate(ra, su), free_slip_growth_rate(ra, math.pi, a.pr)
            dis = free_slip_discrete_growth_rate(ra, su)
            print(f"{ra:10.1f} {sg:10.5f} {ex:10.5f} {100 * (sg / ex - 1):+8.3f} {dis:10.5f} {sg / dis - 1:10.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
