"""Physical constants of air, water and its droplets (SI), for scenes in physical units.

The thesis's model is dimensionless; a scene with ``units: SI`` (``scene=physical``) gives its
parameters in metres, seconds, kelvin and kg/m^3 instead.  The helpers below turn physical
inputs into the model's coefficients, and are registered as OmegaConf resolvers so that a
scene file can write, for example, ``C_D: ${steamlab.stokes_rate:5e-6}``:

- ``steamlab.stokes_rate(r)``: the linear (beta = 1) drag rate of a droplet of radius r (m),
  1/tau = 9 mu / (2 rho_w r^2) in 1/s: Stokes drag 6 pi mu r (v - u) over the mass
  (4/3) pi r^3 rho_w.
- ``steamlab.droplet_gravity()``: the droplets' gravity less the air's buoyancy,
  -g (1 - rho_a / rho_w) in m/s^2, so that with Stokes drag the terminal speed is Stokes'
  law v_t = 2/9 (rho_w - rho_a) g r^2 / mu.
- ``steamlab.saturation(T)``: the saturation vapour density (kg/m^3) at T kelvin (Buck's law,
  steamlab.physics.saturation).
- ``steamlab.humid(T, rh)``: the vapour density of air at T kelvin and relative humidity rh.
- ``steamlab.latent_heat()``: Q, the warming (K) per kg/m^3 condensed, L_v / (rho_a c_p).
- ``steamlab.fog_room(T_w, rh, offset)``: the room temperature (K) ``offset`` kelvin colder than
  the warmest room at relative humidity rh in which saturated air over water at T_w makes steam by
  mixing (steamlab.physics.saturation.mixing_line_onset); the steam-fog study places its rooms
  with it (experiments/steam_fog.yaml).
- ``steamlab.mie_extinction(r)``: the extinction cross-section per unit mass (m^2/kg) of
  droplets of radius r: 3 Q_ext / (4 r rho_w), with Q_ext = 2 (r much larger than the
  wavelength of light: the extinction paradox).
"""

from __future__ import annotations

import functools

G = 9.81  # gravity, m/s^2
MU_AIR = 1.81e-5  # dynamic viscosity of air at 20 C, Pa s
RHO_AIR = 1.204  # density of air at 20 C and 1 atm, kg/m^3
CP_AIR = 1005.0  # specific heat of air at constant pressure, J/(kg K)
RHO_WATER = 998.2  # density of liquid water at 20 C, kg/m^3
L_V = 2.454e6  # latent heat of vaporisation of water at 20 C, J/kg
KAPPA_AIR = 2.2e-5  # thermal diffusivity of air at 20 C, m^2/s
D_VAPOUR = 2.5e-5  # diffusivity of water vapour in air at 20 C, m^2/s


def stokes_rate(radius: float) -> float:
    """Stokes drag rate 9 mu / (2 rho_w r^2) of a droplet of radius r (m), in 1/s."""
    r = float(radius)
    if not r > 0:
        raise ValueError(f"a droplet radius must be > 0 m, got {radius!r}")
    return 9.0 * MU_AIR / (2.0 * RHO_WATER * r * r)


def droplet_gravity() -> float:
    """Vertical gravity on a droplet less the air's buoyancy, -g (1 - rho_a/rho_w), m/s^2."""
    return -G * (1.0 - RHO_AIR / RHO_WATER)


def stokes_terminal_speed(radius: float) -> float:
    """Stokes' law: the settling speed 2/9 (rho_w - rho_a) g r^2 / mu (m/s) of a droplet of radius r."""
    r = float(radius)
    return 2.0 / 9.0 * (RHO_WATER - RHO_AIR) * G * r * r / MU_AIR


def saturation(T: float) -> float:
    """Saturation vapour density (kg/m^3) at T kelvin (Buck's law with the virial correction)."""
    from steamlab.physics.saturation import buck_density

    return float(buck_density(float(T)))


def humid(T: float, rh: float) -> float:
    """Vapour density (kg/m^3) of air at T kelvin and relative humidity rh in [0, 1]."""
    if not 0.0 <= float(rh) <= 1.0:
        raise ValueError(f"a relative humidity must be in [0, 1], got {rh!r}")
    return float(rh) * saturation(T)


@functools.lru_cache(maxsize=256)  # a resolver runs at every access of the key; the bisection once
def fog_room(T_w: float, rh: float, offset: float) -> float:
    """T_w - (onset + offset): a room ``offset`` K colder than the mixing-line onset of steam over
    saturated air at T_w kelvin, for room air at relative humidity rh (Buck's law)."""
    from steamlab.physics.saturation import mixing_line_onset

    for key, v in (("steam_fog.rh", rh), ("steam_fog.offset", offset)):
        if v is None or v == "missing":  # ${oc.select:steam_fog.rh,missing} in experiments/steam_fog.yaml
            raise ValueError(
                f"{key} is not set: the steam_fog study sweeps it; for one run give +steam_fog.rh=RH "
                "(the room's relative humidity, in [0, 1)) and +steam_fog.offset=K (kelvin past the onset)"
            )
    if not 0.0 <= float(rh) < 1.0:
        raise ValueError(f"steamlab.fog_room: the room's relative humidity must be in [0, 1), got {rh!r}")
    return float(T_w) - (mixing_line_onset(float(T_w), saturation(T_w), float(rh), law=1) + float(offset))


def latent_heat() -> float:
    """Q = L_v / (rho_a c_p): the warming of air (K) per kg/m^3 of vapour condensed."""
    return L_V / (RHO_AIR * CP_AIR)


def mie_extinction(radius: float) -> float:
    """Extinction cross-section per unit mass (m^2/kg) of water droplets of radius r (m), Q_ext = 2."""
    r = float(radius)
    if not r > 0:
        raise ValueError(f"a droplet radius must be > 0 m, got {radius!r}")
    return 3.0 * 2.0 / (4.0 * r * RHO_WATER)


RESOLVERS = {
    "steamlab.mie_extinction": mie_extinction,
    "steamlab.stokes_rate": stokes_rate,
    "steamlab.droplet_gravity": droplet_gravity,
    "steamlab.saturation": saturation,
    "steamlab.humid": humid,
    "steamlab.latent_heat": latent_heat,
    "steamlab.fog_room": fog_room,
}


def register_resolvers() -> None:
    """Register the helpers above as OmegaConf resolvers (idempotent)."""
    from omegaconf import OmegaConf

    for name, fn in RESOLVERS.items():
        if not OmegaConf.has_resolver(name):
            OmegaConf.register_new_resolver(name, fn)
