"""Saturation vapour density (MODEL.md eq. 2.9) and the mixing-line check of section 6.

q_s(T) = S_a exp(-S_b / (T + S_s)) in grid (dimensionless) units: vapour mass per
volume at saturation.  For S_a >= 0 and S_b > 0 the curve is increasing and, where
T + S_s < S_b / 2, convex, so mixing two subsaturated states can give a
supersaturated one (steam over a cup is mixing condensation).
"""
from __future__ import annotations

import math

import numpy as np

from steamlab.kernels.jit import jit


@jit(inline="always")
def saturation_density(T, S_a, S_b, S_s):
    """Saturation vapour density S_a exp(-S_b / (T + S_s)) at temperature T (scalar, in kernels)."""
    return S_a * math.exp(-S_b / (T + S_s))


def saturation_density_np(T, S_a, S_b, S_s):
    """Numpy twin of :func:`saturation_density`, elementwise over arrays."""
    return S_a * np.exp(-S_b / (np.asarray(T, dtype=np.float64) + S_s))


def mixing_line_supersaturation(T_surface, qv_surface, T_ambient, qv_ambient, S_a, S_b, S_s, n=201):
    """Largest supersaturation q(lam) - q_s(T(lam)) along the mixing line, and where it occurs.

    The line mixes the surface state (lam = 0) with the ambient state (lam = 1) linearly
    in both temperature and vapour density: T(lam) = T_s + lam (T_a - T_s),
    q(lam) = q_s + lam (q_a - q_s), sampled at ``n`` equally spaced lam in [0, 1].
    A positive maximum means that mixing alone makes steam (MODEL.md section 6).
    Returns ``(max_supersaturation, lam_at_max)`` as floats.
    """
    n = int(n)
    if n < 2:
        raise ValueError(f"mixing_line_supersaturation needs n >= 2 samples, got n={n}")
    lam = np.linspace(0.0, 1.0, n)
    T = T_surface + lam * (T_ambient - T_surface)
    q = qv_surface + lam * (qv_ambient - qv_surface)
    excess = q - saturation_density_np(T, S_a, S_b, S_s)
    i = int(np.argmax(excess))
    return float(excess[i]), float(lam[i])
