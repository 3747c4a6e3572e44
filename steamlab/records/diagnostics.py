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

import numpy as np

from steamlab.kernels.jit import jit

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


STAGES = ("deposit", "phase_change", "velocity", "scalars", "drag", "motion")
TIMING_NAMES = {f"seconds_{s}": ("s", f"wall time of the {s.replace('_', ' ')} stage") for s in STAGES}
TIMING_NAMES["seconds_step"] = ("s", "wall time of the whole step")
TIMING_NAMES["seconds_render"] = ("s", "wall time of rendering and writing this step's frame (0 without a frame)")


@jit
def field_sum(q):
    s = 0.0
    for v in q.ravel():
        s += v
    return s


@jit
def kinetic_energy(u, v, w, cell_volume):
    s = 0.0
    for a in u.ravel():
        s += a * a
    for a in v.ravel():
        s += a * a
    for a in w.ravel():
        s += a * a
    return 0.5 * s * cell_volume


@jit
def max_face_speed(u, v, w):
    m = 0.0
    for a in u.ravel():
        m = max(m, abs(a))
    for a in v.ravel():
        m = max(m, abs(a))
    for a in w.ravel():
        m = max(m, abs(a))
    return m


@jit
def max_centre_speed(u, v, w):
    nz, ny, nx = u.shape[0], u.shape[1], u.shape[2] - 1
    m2 = 0.0
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                a = 0.5 * (u[k, j, i] + u[k, j, i + 1])
                b = 0.5 * (v[k, j, i] + v[k, j + 1, i])
                c = 0.5 * (w[k, j, i] + w[k + 1, j, i])
                s = a * a + b * b + c * c
                if s != s:
                    return np.nan  # the NaN guard must see it
                if s > m2:
                    m2 = s
    return np.sqrt(m2)


@jit
def plume_asymmetry(steam, h):
    nz, ny, nx = steam.shape
    m = 0.0
    sx = 0.0
    sy = 0.0
    for k in range(nz):
        for j in range(ny):
            for i in range(nx):
                q = steam[k, j, i]
                m += q
                sx += q * (i + 0.5)
                sy += q * (j + 0.5)
    if m <= 0.0:
        return 0.0
    dx = (sx / m - 0.5 * nx) / nx
    dy = (sy / m - 0.5 * ny) / ny
    return np.sqrt(dx * dx + dy * dy)


@jit
def steam_radius(steam):
    nz, ny, nx = steam.shape
    m = 0.0
    r = 0.0
    for k in range(nz):
        for j in range(ny):
            dy = (j + 0.5) / ny - 0.5
            for i in range(nx):
                q = steam[k, j, i]
                if q != 0.0:
                    dx = (i + 0.5) / nx - 0.5
                    m += q
                    r += q * np.sqrt(dx * dx + dy * dy)
    if m <= 0.0:
        return 0.0
    return r / m


UNIFORM_STEAM_RADIUS = (np.sqrt(2.0) + np.arcsinh(1.0)) / 6.0


@jit
def circulation_index(u, v):
    nz, ny, nx1 = u.shape
    nx = nx1 - 1
    total = 0.0
    mean_part = 0.0
    for k in range(nz):
        su = 0.0
        for j in range(ny):
            for i in range(nx):
                a = 0.5 * (u[k, j, i] + u[k, j, i + 1])
                su += a
                total += a * a
        sv = 0.0
        for j in range(ny):
            for i in range(nx):
                b = 0.5 * (v[k, j, i] + v[k, j + 1, i])
                sv += b
                total += b * b
        U = su / (nx * ny)
        V = sv / (nx * ny)
        mean_part += (U * U + V * V) * (nx * ny)
    if total <= 0.0:
        return 0.0
    return mean_part / total


@jit
def nusselt(T, w, D_t, T_a, h):
    nz, ny, nx = T.shape
    if nz < 2:
        return 0.0
    flux = 0.0
    ts = 0.0
    for j in range(ny):
        for i in range(nx):
            Tf = 0.5 * (T[0, j, i] + T[1, j, i])
            flux += w[1, j, i] * (Tf - T_a) - D_t * (T[1, j, i] - T[0, j, i]) / h
            ts += T[0, j, i]
    n = nx * ny
    flux /= n
    ts /= n
    H = nz * h
    ref = D_t * (ts - T_a) / H
    if ref == 0.0:
        return 0.0
    return flux / ref


@jit
def air_vapor(qv):
    """Vapour in the air, sum of qv over the layers above the surface layer (k >= 1), per h^3."""
    nz, ny, nx = qv.shape
    s = 0.0
    for k in range(1, nz):
        for j in range(ny):
            for i in range(nx):
                s += qv[k, j, i]
    return s


@jit
def vapor_outflow(u, v, w, qv, h, dt, bs, bt, q_in):
    """Net vapour carried out of the air column (k >= 1) through open boundaries in one step.

    The open top: sum w qv_top h^2 dt: air leaving takes the top layer's vapour, air
    entering brings the same value (a back-trace clipped at the top samples the top
    layer: zero gradient).  Open sides (``bs`` = 2): the outward face velocity times the
    boundary cell's qv where air leaves, times the room's ``q_in`` where it enters.
    Walls and periodic sides carry nothing out.
    """
    nz, ny, nx = qv.shape
    s = 0.0
    if bt == 2:
        for j in range(ny):
            for i in range(nx):
                s += w[nz, j, i] * qv[nz - 1, j, i]
    if bs == 2:
        for k in range(1, nz):
            for j in range(ny):
                a = u[k, j, nx]
                s += a * (qv[k, j, nx - 1] if a > 0.0 else q_in)
                a = u[k, j, 0]
                s -= a * (qv[k, j, 0] if a < 0.0 else q_in)
            for i in range(nx):
                a = v[k, ny, i]
                s += a * (qv[k, ny - 1, i] if a > 0.0 else q_in)
                a = v[k, 0, i]
                s -= a * (qv[k, 0, i] if a < 0.0 else q_in)
    return s * h * h * dt
