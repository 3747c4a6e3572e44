"""Per-step diagnostics: masses, the water budget, energy, CFL, convection metrics.

All reductions are serial numba loops over preallocated arrays (deterministic, no
allocation per step).  Definitions (grid units):

- ``steam_mass`` = sum of droplet masses; ``vapor_mass`` = sum(qv) h^3.
- ``water_budget_error`` = (W - W0 - E + O) / max(W0 + E, tiny) for the water of the
  whole column: W = all vapour (the surface layer included) + all droplets; E the
  emitted water, the vapour the surface's reset adds to the surface layer each step
  (counted exactly); O the water that left (vapour through an open top or side,
  estimated as the upwind flux w q of the step's velocity; droplets through the top or
  back into the water, counted exactly).  Phase change, diffusion and a conservative
  advection scheme (``muscl``) keep water exactly, so in a closed box the budget closes
  to round-off; with an open top what remains is the outflow estimate's error, and
  with a non-conservative scheme (semi-Lagrangian, MacCormack, BFECC) the mass it creates.
- ``kinetic_energy`` = 1/2 sum over faces of (face velocity)^2 h^3 (the MAC energy).
- ``max_speed`` = max over cells of |v| with v averaged to the centre; ``cfl`` =
  max over faces |component| dt / h.
- ``plume_asymmetry`` = |horizontal steam centroid - domain centre|, each axis in
  units of its domain width (0 for a centred plume).
- ``steam_radius`` = steam-weighted mean horizontal distance of the steam from the
  vertical centre axis, each axis in units of its domain width: 0.383
  (= (sqrt 2 + asinh 1) / 6) for steam spread evenly over the floor plan, more when it
  sits near the walls, less when it gathers in the middle (0 without steam).
- ``circulation_index`` = share of the horizontal kinetic energy in the horizontal
  wavenumber k_h = 0, i.e. the layer-mean horizontal flow: sum_k (U_k^2 + V_k^2) /
  mean-square horizontal speed, U_k the mean u of layer k.  One domain-filling
  convection roll (return flow above, inflow below) gives a value near 1; a symmetric
  plume gives near 0.
- ``nusselt`` = total heat flux from the surface layer into the layer above (advective
  w (T - T_a) + conductive -D_t dT/dz) over the conductive reference D_t (T_surface - T_a) / H.
"""

from __future__ import annotations

from dataclasses import dataclass

from steamlab.core.stepper import STAGES
from steamlab.kernels import reductions as red
from steamlab.kernels.mac import divergence_max

NAMES = {
    "steam_mass": ("1", "total mass of the steam droplets (grid units)"),
    "vapor_mass": ("1", "total water vapour mass, sum of qv h^3 (grid units)"),
    "water_emitted": ("1", "cumulative water vapour the surface gives (its reset of the surface layer)"),
    "water_outflow": (
        "1",
        "cumulative water that left: vapour and droplets through the open top or sides, "
        "droplets reaching the floor (the water, or a dry floor beside it)",
    ),
    "water_budget_error": (
        "1",
        "relative water budget error (vapour + steam - initial - emitted + outflow) / (initial + emitted)",
    ),
    "particle_count": ("1", "number of live steam droplets"),
    "kinetic_energy": ("1", "kinetic energy 1/2 sum of face velocity^2 h^3 (grid units, unit density)"),
    "max_speed": ("h / time", "maximum air speed at cell centres"),
    "cfl": ("1", "CFL number max |face velocity| dt / h"),
    "divergence_max": ("1 / time", "maximum |div v| after the projection"),
    "pressure_iterations": ("1", "iterations of the pressure solver"),
    "pressure_residual": ("1", "relative residual of the pressure solve"),
    "pressure_converged": ("1", "1 if the pressure solve reached its tolerance, else 0"),
    "plume_asymmetry": ("1", "offset of the horizontal steam centroid from the domain centre, in domain widths"),
    "steam_radius": (
        "1",
        "steam-weighted mean horizontal distance from the centre axis, in domain widths (uniform: 0.383)",
    ),
    "circulation_index": ("1", "share of horizontal kinetic energy in the layer-mean (k_h = 0) flow"),
    "nusselt": ("1", "surface heat flux over the conductive flux D_t (T_surface - T_a) / H"),
    "temperature_mean": ("1", "mean air temperature (grid units)"),
    "condensed_mass": ("1", "water condensed into droplets this step"),
    "evaporated_mass": ("1", "water evaporated from droplets this step"),
    "capped_mass": ("1", "condensate left as vapour this step for want of droplet capacity"),
    "diffusion_substeps": ("1", "explicit diffusion sub-steps this step (max over fields)"),
    "time_model": ("time", "simulation time at the end of the step"),
    "solid_face_speed": (
        "h / time",
        "largest |normal velocity| on a face of a solid obstacle after the projection "
        "(0: no flow, so no mass, crosses the solids' walls; 0 without solids)",
    ),
}
# the units of a scene in SI (scene.units = SI): masses in kg, lengths in m, time in s, T in K
SI_UNITS = {
    "steam_mass": "kg",
    "vapor_mass": "kg",
    "water_emitted": "kg",
    "water_outflow": "kg",
    "kinetic_energy": "m5 s-2",
    "max_speed": "m s-1",
    "solid_face_speed": "m s-1",
    "divergence_max": "s-1",
    "temperature_mean": "K",
    "condensed_mass": "kg",
    "evaporated_mass": "kg",
    "capped_mass": "kg",
    "time_model": "s",
}


def names_for(units: str) -> dict[str, tuple[str, str]]:
    """NAMES with the units of the scene's unit system (``grid`` or ``SI``)."""
    if units != "SI":
        return dict(NAMES)
    return {
        k: (
            SI_UNITS.get(k, u),
            d.replace(" (grid units)", "").replace("(grid units, unit density)", "(per unit density)"),
        )
        for k, (u, d) in NAMES.items()
    }


TIMING_NAMES = {f"seconds_{s}": ("s", f"wall time of the {s.replace('_', ' ')} stage") for s in STAGES}
TIMING_NAMES["seconds_step"] = ("s", "wall time of the whole step")
TIMING_NAMES["seconds_render"] = ("s", "wall time of rendering and writing this step's frame (0 without a frame)")


def measure(state, grid, rep, budget, scene, dt: float) -> dict:
    """The value of every diagnostic of ``NAMES`` after a step (``rep``: its StepReport; ``budget``:
    the run's WaterBudget, already updated by the step)."""
    inv_h = 1.0 / grid.h
    vapor = red.field_sum(state.qv) * grid.cell_volume
    steam = state.droplets.total_mass()
    return {
        "steam_mass": steam,
        "vapor_mass": vapor,
        "water_emitted": budget.emitted,
        "water_outflow": budget.outflow,
        "water_budget_error": budget.error(vapor + steam),
        "particle_count": state.droplets.n,
        "kinetic_energy": red.kinetic_energy(state.u, state.v, state.w, grid.cell_volume),
        "max_speed": red.max_centre_speed(state.u, state.v, state.w),
        "cfl": red.max_face_speed(state.u, state.v, state.w) * dt * inv_h,
        "divergence_max": divergence_max(state.u, state.v, state.w, inv_h),
        "pressure_iterations": rep.pressure.iterations,
        "pressure_residual": rep.pressure.residual,
        "pressure_converged": int(bool(rep.pressure.converged)),
        "plume_asymmetry": red.plume_asymmetry(state.steam, grid.h),
        "circulation_index": red.circulation_index(state.u, state.v),
        "steam_radius": red.steam_radius(state.steam),
        "nusselt": red.nusselt(state.T, state.w, float(scene.D_t), float(scene.T_a), grid.h),
        "temperature_mean": red.field_sum(state.T) / grid.ncells,
        "condensed_mass": rep.condensed,
        "evaporated_mass": rep.evaporated,
        "capped_mass": rep.capped,
        "diffusion_substeps": rep.diffusion_substeps,
        "solid_face_speed": rep.solid_face_speed,
        "time_model": state.time,
    }


@dataclass
class WaterBudget:
    """The run's water account: W0 the water at the start, the emitted and outflow sums so far."""

    W0: float
    emitted: float = 0.0
    outflow: float = 0.0

    def add(self, rep) -> None:
        """Count one step's emitted water and what left (vapour, droplets out, droplets into the water)."""
        self.emitted += rep.emitted
        self.outflow += rep.vapor_out + rep.droplets_out + rep.droplets_to_water

    def error(self, W: float) -> float:
        """(W - W0 - emitted + outflow) / (W0 + emitted), W the water held now."""
        return (W - self.W0 - self.emitted + self.outflow) / max(self.W0 + self.emitted, 1e-300)
