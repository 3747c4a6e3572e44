"""One time step: the six stages of docs/model.md#step-order (thesis Fig. A.2), in order, each timed.

1. deposit       droplets to the grid: steam = sum of droplet masses / h^3 per cell
2. phase_change  C_s of (2.8)-(2.9); droplets spawned or evaporated; T += Q C_s, qv -= C_s
3. velocity      forces (buoyancy / rho, external force / rho, vorticity confinement),
                 self-advection, viscosity (scene.nu > 0), pressure projection
4. scalars       advection of T and qv, diffusion (D_t; D_v = D_0 T), surface reset
5. drag          droplet velocity by drag toward the air and gravity (2.10)
6. motion        droplet positions; leavers through open boundaries or into the water removed

Solid obstacles (``solids``, steamlab.physics.solids) are honoured by the plugins whose
``capabilities`` say ``solids`` (the run refuses the others), by the droplets (no phase change in a solid
cell, motion stopped at its walls) and by the emitter (only the water's bottom cells emit).

A term switched off in the scene is not in the stage lists at all, so it costs nothing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from steamlab.core.grid import MacGrid
from steamlab.core.protocols import SolveStats, capabilities
from steamlab.core.state import State
from steamlab.diffusion.bc import Boundary
from steamlab.kernels import reductions as dg
from steamlab.kernels.jit import jit
from steamlab.kernels.mac import extrapolate_in_time
from steamlab.physics.emitter import Emitter
from steamlab.physics.forces import Breeze, Buoyancy, ExternalForce, VorticityConfinement
from steamlab.physics.initial import InitialState
from steamlab.physics.kinematic import HeldAdvection, HeldVelocity
from steamlab.physics.solids import max_closed_face_speed
from steamlab.pressure import extrapolates

# the stages of a step, in order (docs/model.md#step-order); timings, plots and the bench read this
STAGES = ("deposit", "phase_change", "velocity", "scalars", "drag", "motion")
# the pieces of each stage, in order (methods ``_<piece>``): a step calls them so, the compile
# helper (steamlab.core.warmup) backwards
PIECES = {
    "deposit": ("deposit",),
    "phase_change": ("phase_change",),
    "velocity": ("forces", "self_advection", "viscosity", "projection"),
    "scalars": ("advect_scalars", "diffuse_scalars", "emit"),
    "drag": ("drag",),
    "motion": ("motion",),
}


@jit
def _scaled(out, a, s):
    fo = out.ravel()
    fa = a.ravel()
    for n in range(fo.size):
        fo[n] = s * fa[n]


@dataclass
class StepReport:
    """What one step measured (masses of this step, not cumulative)."""

    seconds: dict = field(default_factory=lambda: dict.fromkeys(STAGES, 0.0))
    pressure: SolveStats = field(default_factory=SolveStats)
    diffusion_substeps: int = 0
    condensed: float = 0.0
    evaporated: float = 0.0
    capped: float = 0.0
    emitted: float = 0.0
    vapor_out: float = 0.0
    droplets_out: float = 0.0
    droplets_to_water: float = 0.0
    solid_face_speed: float = 0.0


class Stepper:
    """Holds the plugins and the physics objects of a run and advances a State by dt."""

    def __init__(
        self, grid: MacGrid, scene, state: State, *, advection, diffusion, pressure, noise, drag, seed: int, solids=None
    ):
        self.grid = grid
        self.scene = scene
        self.state = state
        self.advection = advection
        self.diffusion = diffusion
        self.pressure = pressure
        self.drag = drag
        terms = scene.terms
        # docs/model.md#density: rho divides the body forces (reading "forces"), or only the
        # pressure gradient of an inconsistent projection (reading "projection", the thesis's (A.4)-(A.5))
        self.projection_reading = scene.get("rho_reading", "forces") == "projection"
        force_rho = 1.0 if self.projection_reading else scene.rho
        self.projection_kw = {"solve_rho": 1.0} if self.projection_reading else {}
        self.forces = []
        if terms.buoyancy and scene.k_b != 0.0:
            self.forces.append(Buoyancy(scene.k_b, scene.T_a, force_rho))
        if terms.external_force and any(c != 0.0 for c in scene.wind):
            self.forces.append(ExternalForce(scene.wind, force_rho, grid))
        breeze = scene.get("breeze")
        if terms.external_force and breeze is not None and any(c != 0.0 for c in breeze.velocity):
            self.forces.append(Breeze(breeze.velocity, breeze.relax, breeze.width, grid))
        if terms.confinement and scene.epsilon > 0.0:
            self.forces.append(VorticityConfinement(grid, scene.epsilon, state.dtype))
        self.diffuse_T = bool(terms.diffuse_temperature and scene.D_t > 0.0)
        self.diffuse_v = bool(terms.diffuse_vapor and scene.D_0 > 0.0)
        self.nu = float(scene.nu) if terms.viscosity else 0.0  # docs/model.md#viscosity: off unless nu > 0
        # docs/model.md#boundaries: each wall no-slip or free-slip (scene.walls) for the viscosity, and
        # plates holding T / qv on the bottom and top faces (scene.plates) for the scalars' diffusion
        self.velocity_bc = {c: Boundary.velocity(grid, c, scene.get("walls")) for c in "uvw"}
        self.T_bc = Boundary.plates(grid, scene.get("plates"), "T")
        self.qv_bc = Boundary.plates(grid, scene.get("plates"), "qv")
        water = None if solids is None else solids.water  # a footprint may come without any solid cell
        self.solids = solids = solids if solids is not None and solids.count else None
        # scene.initial and scene.droplets, sampled now so that a bad shape or file fails before any work
        self.initial = InitialState(scene, grid, state.droplets.capacity, self.solids)
        self.kinematic = bool(scene.get("kinematic", False))
        if self.kinematic:  # the velocity prescribed and held: no forces, viscosity, self-advection or projection
            self.forces, self.nu = [], 0.0
            self.advection = HeldAdvection(advection, *self.initial.velocity)
            self.pressure = HeldVelocity()
        # an iterative solver's warm start: the pressure extrapolated from the last two steps
        # (pressure.extrapolate, docs/numerics.md#warm-start), whose older one the state then holds
        self.extrapolate = extrapolates(getattr(self.pressure, "params", None))
        if self.extrapolate and state.p_prev is None:
            state.p_prev = grid.zeros("c", state.dtype)
        if solids is not None and self.nu > 0.0:
            raise ValueError(
                f"scene.nu={self.nu:g} with scene.solids is not supported: viscosity has no no-slip "
                "condition at the solids' walls yet; set scene.nu=0 (the thesis's inviscid air)"
            )
        self.D_coeff = grid.zeros("c", state.dtype) if self.diffuse_v else None
        self.gravity = tuple(float(g) for g in scene.gravity)
        # through open sides the room's air comes in (only then is the keyword passed, so
        # schemes that know no inflow still run every other box)
        open_sides = grid.sides == "open"
        self.open_box = open_sides or grid.top == "open"
        self.conservative = capabilities(advection).conservative
        # advection.velocity_pressure=trapezoidal: the velocity's advection takes the previous step's pressure
        self.velocity_pressure = bool(getattr(self.advection, "uses_pressure", False))
        self.inflow_T = {"inflow": float(scene.T_a)} if open_sides else {}
        self.inflow_qv = {"inflow": float(scene.qv_ambient)} if open_sides else {}
        self.particles = bool(terms.particles)
        self.droplet_physics = None
        if self.particles:
            from steamlab.physics.droplets import DropletPhysics

            self.droplet_physics = DropletPhysics(
                grid,
                state.droplets,
                alpha=scene.alpha,
                S_a=scene.S_a,
                S_b=scene.S_b,
                S_s=scene.S_s,
                Q=scene.Q if terms.latent_heat else 0.0,
                particle_mass=scene.particle_mass,
                seed=seed,
                # no water surface (terms.emitter=false): the bottom layer condenses like any air, and
                # the floor is a wall for droplets, so a closed box keeps all its water
                surface_layers=1 if terms.emitter else 0,
                saturation=str(scene.saturation),
                solids=solids,
                floor="water" if terms.emitter else "wall",
            )
        self.emitter = None  # terms.emitter=false: the bottom layer is air like any other (validation scenes)
        if terms.emitter:
            self.emitter = Emitter(
                grid, noise, scene.T_bottom, scene.T_bottom_noise, scene.qv_bottom, scene.qv_bottom_noise, water=water
            )

    def diffusion_maxima(self) -> dict:
        """The largest diffusion coefficient (h^2 / time) of each diffused quantity at the start:
        D_t, D_v = D_0 T at the warmest surface cell, and the viscosity nu."""
        sc = self.scene
        out = {}
        if self.diffuse_T:
            out["temperature (scene.D_t)"] = float(sc.D_t)
        if self.diffuse_v:
            out["vapour (scene.D_0 x T)"] = float(sc.D_0) * max(float(sc.T_a), float(sc.T_bottom + sc.T_bottom_noise))
        if self.nu > 0.0:
            out["velocity (scene.nu)"] = self.nu
        return out

    def check(self, dt: float) -> None:
        """Refuse, before any work, a dt the diffusion plugin cannot take (its ``check_dt``)."""
        check_dt = getattr(self.diffusion, "check_dt", None)
        if check_dt is None:
            return
        plates = {"temperature (scene.D_t)": self.T_bc, "vapour (scene.D_0 x T)": self.qv_bc}
        for what, d_max in self.diffusion_maxima().items():
            try:  # a plate (scene.plates) changes the scalar's stencil, so its limit: passed only then
                check_dt(dt, d_max, self.grid.h, **({"bc": plates[what]} if plates.get(what) is not None else {}))
            except ValueError as exc:
                raise ValueError(f"{exc} [diffusion of {what}]") from None

    def initialise(self) -> float:
        """Room air at T_a with qv_ambient, at rest, no droplets, unless scene.initial and scene.droplets say
        otherwise; then the surface layer set. Returns W0, the water of the whole column (the surface layer
        and the droplets included) at the start."""
        s = self.state
        s.T.fill(self.scene.T_a)
        s.qv.fill(self.scene.qv_ambient)
        for a in (s.u, s.v, s.w, s.p, s.steam):
            a.fill(0.0)
        s.droplets.n = 0
        if not self.initial.empty:  # scene.initial, scene.droplets (docs/scenes.md#validation)
            self.initial.apply(s)
        if self.emitter is not None:
            self.emitter.apply(s, 0.0)
        if s.p_prev is not None:
            s.p_prev[...] = s.p  # no history yet: the first warm start is p itself
        return dg.field_sum(s.qv) * self.grid.cell_volume + s.droplets.total_mass()

    def step(self, dt: float) -> StepReport:
        """Advance the state by dt: the stages of ``STAGES`` in order, each timed into the report."""
        rep = StepReport()
        for name in STAGES:
            t0 = time.perf_counter()
            for piece in PIECES[name]:
                getattr(self, "_" + piece)(dt, rep)
            rep.seconds[name] = time.perf_counter() - t0
        s = self.state
        s.step += 1
        s.time += dt
        return rep

    def compile_backwards(self, dt: float) -> list[str]:
        """Call every piece of a step once, the last first, on the current state (left meaningless), so
        that numba compiles their kernels in the reverse of a step's order: the compile helper's walk
        (steamlab.core.warmup).  A piece that needs what an earlier one makes raises and is passed
        over; returns those, as "piece: error"."""
        rep = StepReport()
        passed = []
        for name in reversed(STAGES):
            for piece in reversed(PIECES[name]):
                try:
                    getattr(self, "_" + piece)(dt, rep)
                except Exception as exc:  # noqa: BLE001  (the helper only warms numba's cache)
                    passed.append(f"{piece}: {type(exc).__name__}: {exc}")
        return passed

    # ---- the pieces, in the order of PIECES

    def _deposit(self, dt: float, rep: StepReport) -> None:
        if self.particles:
            self.droplet_physics.deposit(self.state.steam)

    def _phase_change(self, dt: float, rep: StepReport) -> None:
        s = self.state
        if self.particles:
            ps = self.droplet_physics.phase_change(s.T, s.qv, s.steam, s.u, s.v, s.w, dt, s.step + 1)
            rep.condensed, rep.evaporated, rep.capped = ps.condensed_mass, ps.evaporated_mass, ps.capped_mass

    def _forces(self, dt: float, rep: StepReport) -> None:
        for f in self.forces:
            f.apply(self.state, dt)

    def _self_advection(self, dt: float, rep: StepReport) -> None:
        s, g = self.state, self.grid
        if self.velocity_pressure:  # half the pressure force at the departure (docs/numerics.md#velocity-advection)
            self.advection.advect_velocity(g, s.u, s.v, s.w, dt, s.u_b, s.v_b, s.w_b, pressure=s.p, rho=self.scene.rho)
        else:
            self.advection.advect_velocity(g, s.u, s.v, s.w, dt, s.u_b, s.v_b, s.w_b)
        s.swap_velocity()

    def _viscosity(self, dt: float, rep: StepReport) -> None:
        s, g = self.state, self.grid
        if self.nu > 0.0:  # viscosity by the run's diffusion plugin: no-slip walls, periodic wrap, open zero-gradient
            for c in "uvw":
                st = self.diffusion.diffuse(
                    g, getattr(s, c), self.nu, dt, getattr(s, c + "_b"), bc=self.velocity_bc[c], loc=c
                )
                rep.diffusion_substeps = max(rep.diffusion_substeps, st.iterations)
            s.swap_velocity()

    def _projection(self, dt: float, rep: StepReport) -> None:
        s, g = self.state, self.grid
        if self.extrapolate:
            extrapolate_in_time(s.p, s.p_prev)
        rep.pressure = self.pressure.project(g, s.u, s.v, s.w, dt, self.scene.rho, s.p, **self.projection_kw)
        if self.solids is not None:
            so = self.solids
            rep.solid_face_speed = max_closed_face_speed(s.u, s.v, s.w, so.fu, so.fv, so.fw)

    def _advect_scalars(self, dt: float, rep: StepReport) -> None:
        s, g = self.state, self.grid
        if self.open_box and not self.conservative:  # the first-order upwind estimate of the outflow
            rep.vapor_out = dg.vapor_outflow(
                s.u, s.v, s.w, s.qv, g.h, dt, g.codes[0], g.codes[2], float(self.scene.qv_ambient)
            )
        before = dg.field_sum(s.qv) if self.open_box and self.conservative else 0.0
        self.advection.advect_scalar(g, s.T, s.u, s.v, s.w, dt, s.T_b, **self.inflow_T)
        s.swap_scalar("T")
        self.advection.advect_scalar(g, s.qv, s.u, s.v, s.w, dt, s.qv_b, **self.inflow_qv)
        s.swap_scalar("qv")
        if self.open_box and self.conservative:  # exact: what the flux-form scheme let out
            rep.vapor_out = (before - dg.field_sum(s.qv)) * g.cell_volume

    def _diffuse_scalars(self, dt: float, rep: StepReport) -> None:
        s, g = self.state, self.grid
        if self.diffuse_v:  # D_v = D_0 T from the advected temperature, before T diffuses
            _scaled(self.D_coeff, s.T, self.scene.D_0)
            plate_before = dg.field_sum(s.qv) if self.qv_bc is not None else 0.0
            st = self.diffusion.diffuse(g, s.qv, self.D_coeff, dt, s.qv_b, bc=self.qv_bc)
            s.swap_scalar("qv")
            if self.qv_bc is not None:  # what the vapour plates gave (or took) counts as emitted water
                rep.emitted = (dg.field_sum(s.qv) - plate_before) * g.cell_volume
            rep.diffusion_substeps = max(rep.diffusion_substeps, st.iterations)
        if self.diffuse_T:
            st = self.diffusion.diffuse(g, s.T, self.scene.D_t, dt, s.T_b, bc=self.T_bc)
            s.swap_scalar("T")
            rep.diffusion_substeps = max(rep.diffusion_substeps, st.iterations)

    def _emit(self, dt: float, rep: StepReport) -> None:
        if self.emitter is not None:  # added to the plates' water, if any (rep.emitted is 0 otherwise)
            rep.emitted += self.emitter.apply(self.state, self.state.time + dt)

    def _drag(self, dt: float, rep: StepReport) -> None:
        if self.particles:
            s = self.state
            self.drag.update(s.droplets, self.grid, s.u, s.v, s.w, dt, self.scene.C_D, self.scene.beta, self.gravity)

    def _motion(self, dt: float, rep: StepReport) -> None:
        if self.particles:
            ms = self.droplet_physics.move(dt)
            rep.droplets_out, rep.droplets_to_water = ms.top_mass, ms.water_mass
