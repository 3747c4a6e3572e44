"""Saturation vapour density (docs/model.md#equations, (2.9)) and the mixing-line check (docs/model.md#why-steam-forms).

Two laws, chosen by ``scene.saturation``:

- ``thesis`` (law 0): q_s(T) = S_a exp(-S_b / (T + S_s)) in grid (dimensionless) units:
  vapour mass per volume at saturation.  For S_a >= 0 and S_b > 0 the curve is increasing
  and, where T + S_s < S_b / 2, convex, so mixing two subsaturated states can give a
  supersaturated one (steam over a cup is mixing condensation).
- ``buck`` (law 1), SI: T in kelvin, q_s in kg/m^3.  The saturation vapour pressure over
  liquid water is Buck's (1996) e_s = 611.21 exp((18.678 - t/234.5) t / (257.14 + t)) Pa,
  t = T - 273.15 in degrees Celsius.  The density follows from the virial equation
  p = rho R_v T (1 + B rho), with R_v = 461.52 J/(kg K) and the specific second virial
  coefficient B(T) of water vapour (J. Mech. Eng. Sci. 17 (1975), doi
  10.1243/JMES_JOUR_1975_017_036_02): B = a1 f1 + a2 f2 + a3 f3, f1 = 1 / (1 + T/alpha),
  f2 = (1 - exp(-beta/T))^(5/2) sqrt(T/beta) exp(beta/T), f3 = beta / T, alpha = 10000 K,
  beta = 1500 K, a = (0.0015, -0.000942, -0.0004882) m^3/kg.  The ideal gas alone is 1.6%
  low at 100 C; with B the law is within 0.15% of IAPWS-95 from 0 to 100 C.
  S_a, S_b and S_s are not used.
"""

from __future__ import annotations

import math

import numpy as np

from steamlab.kernels.jit import jit

LAWS = ("thesis", "buck")
R_V = 461.52  # specific gas constant of water vapour, J/(kg K) (IAPWS)
T_0C = 273.15


@jit
def buck_pressure(T):
    """Saturation vapour pressure over water (Pa) at T kelvin, Buck (1996)."""
    t = T - T_0C
    return 611.21 * math.exp((18.678 - t / 234.5) * (t / (257.14 + t)))


@jit
def virial_b(T):
    """Specific second virial coefficient of water vapour (m^3/kg) at T kelvin (the 1975 correlation)."""
    r = 1500.0 / T
    f2 = (1.0 - math.exp(-r)) ** 2.5 * math.sqrt(1.0 / r) * math.exp(r)
    return 0.0015 / (1.0 + T / 10000.0) - 0.000942 * f2 - 0.0004882 * r


@jit
def buck_density(T):
    """Saturation vapour density (kg/m^3) at T kelvin: Buck's pressure, real-gas density."""
    if T <= 150.0:  # far below where the law is meant: no vapour (and no overflow of exp(beta/T))
        return 0.0
    x = buck_pressure(T) / (R_V * T)  # the ideal-gas density
    d = 1.0 + 4.0 * virial_b(T) * x
    # rho = x (1 - B rho) solved stably: rho = 2 x / (1 + sqrt(1 + 4 B x))
    return 2.0 * x / (1.0 + math.sqrt(d if d > 0.0 else 0.0))


@jit
def saturation_density(T, S_a, S_b, S_s, law=0):
    """Saturation vapour density at temperature T (scalar, in kernels): law 0 the thesis's
    S_a exp(-S_b / (T + S_s)), law 1 Buck's in SI (T in K, kg/m^3)."""
    if law == 1:
        return buck_density(T)
    return S_a * math.exp(-S_b / (T + S_s))


def law_code(name: str) -> int:
    """The kernels' code of a saturation law name; ValueError naming the allowed ones."""
    if name not in LAWS:
        raise ValueError(f"scene.saturation={name!r} is not allowed: one of {', '.join(LAWS)}")
    return LAWS.index(name)


def saturation_density_np(T, S_a, S_b, S_s, law=0):
    """Numpy twin of :func:`saturation_density`, elementwise over arrays."""
    T = np.asarray(T, dtype=np.float64)
    if law == 1:
        return np.vectorize(buck_density, otypes=[np.float64])(T)
    return S_a * np.exp(-S_b / (T + S_s))


def mixing_line_supersaturation(T_surface, qv_surface, T_ambient, qv_ambient, S_a, S_b, S_s, n=201, law=0):
    """Largest supersaturation q(lam) - q_s(T(lam)) along the mixing line, and where it occurs.

    The line mixes the surface state (lam = 0) with the ambient state (lam = 1) linearly
    in both temperature and vapour density: T(lam) = T_s + lam (T_a - T_s),
    q(lam) = q_s + lam (q_a - q_s), sampled at ``n`` equally spaced lam in [0, 1].
    A positive maximum means that mixing alone makes steam (docs/model.md#why-steam-forms).
    Returns ``(max_supersaturation, lam_at_max)`` as floats.
    """
    n = int(n)
    if n < 2:
        raise ValueError(f"mixing_line_supersaturation needs n >= 2 samples, got n={n}")
    lam = np.linspace(0.0, 1.0, n)
    T = T_surface + lam * (T_ambient - T_surface)
    q = qv_surface + lam * (qv_ambient - qv_surface)
    excess = q - saturation_density_np(T, S_a, S_b, S_s, law)
    i = int(np.argmax(excess))
    return float(excess[i]), float(lam[i])


def mixing_line_onset(T_surface, qv_surface, rh_ambient, S_a=0.0, S_b=0.0, S_s=0.0, law=1, n=4001, dT_max=None):
    """The smallest T_surface - T_ambient at which mixing makes steam (Saunders 1964, "Sea smoke
    and steam fog"): the room air at T_ambient holds ``rh_ambient`` q_s(T_ambient), and the
    straight mixing line from the surface state (T_surface, qv_surface) to it first reaches a
    positive :func:`mixing_line_supersaturation`.

    A colder room (a larger difference) lowers the line's end and the curve's end alike; for a
    saturated surface and rh_ambient < 1 the line is supersaturated once its slope
    (qv_surface - rh q_s(T_a)) / (T_surface - T_a) falls below q_s'(T_surface), so the set of
    differences that make steam is an interval [onset, ...) and bisection finds its start to
    1e-6 of ``dT_max``.  ``dT_max`` (default: T_surface - 200 K for ``law=1``, T_surface + S_s
    for the thesis's law) bounds the search; ValueError when no difference up to it makes steam.
    """
    T_surface, qv_surface, rh = float(T_surface), float(qv_surface), float(rh_ambient)
    if not 0.0 <= rh <= 1.0:
        raise ValueError(f"mixing_line_onset: rh_ambient must be in [0, 1], got {rh_ambient!r}")
    if dT_max is None:
        dT_max = T_surface - 200.0 if law == 1 else T_surface + S_s - 1e-9
    tol = max(1e-12, 1e-12 * qv_surface)  # a saturated surface has excess 0 at lam = 0 exactly

    def steams(dT):
        Ta = T_surface - dT
        qa = rh * float(saturation_density_np(Ta, S_a, S_b, S_s, law))
        return mixing_line_supersaturation(T_surface, qv_surface, Ta, qa, S_a, S_b, S_s, n=n, law=law)[0] > tol

    lo, hi = 0.0, float(dT_max)
    if not steams(hi):
        raise ValueError(
            f"mixing_line_onset: no room up to {hi:g} below T_surface={T_surface:g} makes steam "
            f"(qv_surface={qv_surface:g}, rh_ambient={rh:g})"
        )
    while hi - lo > 1e-6 * float(dT_max):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if steams(mid) else (mid, hi)
    return 0.5 * (lo + hi)
