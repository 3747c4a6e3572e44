"""Issue 5, item 3: the flux-form scheme keeps total vapour to round-off in a closed box;
the semi-Lagrangian family's drift in the same flow is measured and reported beside it.

The box is closed (side walls and a wall top), the flow a smooth divergence-free
swirl (a projected sum of a few sine modes, maximum CFL about 0.8), the field a
Gaussian blob of vapour; 120 steps.  ``python -m pytest -s`` prints the table that
docs/numerics.md#validation quotes.
"""

from __future__ import annotations

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.core.registry import build, names

N = 32
STEPS = 120
DT = 0.8


def closed_flow():
    g = MacGrid(N, N, N, sides="wall", top="wall")
    xf = g.faces("x") / N
    yf = g.faces("y") / N
    zf = g.faces("z") / N
    zc, yc, xc = (g.centres(a) / N for a in "zyx")
    u = np.sin(np.pi * xf)[None, None, :] * np.cos(np.pi * yc)[None, :, None] * np.sin(2 * np.pi * zc)[:, None, None]
    v = np.sin(np.pi * yf)[None, :, None] * np.cos(2 * np.pi * xc)[None, None, :] * np.cos(np.pi * zc)[:, None, None]
    w = np.sin(np.pi * zf)[:, None, None] * np.cos(np.pi * xc)[None, None, :] * np.cos(np.pi * yc)[None, :, None]
    build("pressure", {"name": "fft"}, grid=g).project(g, u, v, w, 1.0, 1.0, np.zeros(g.shape))
    peak = max(np.abs(a).max() for a in (u, v, w))
    scale = 0.8 / (DT * peak)
    return g, u * scale, v * scale, w * scale


def blob(g):
    zc, yc, xc = (g.centres(a) for a in "zyx")
    r2 = (xc[None, None, :] - 12.0) ** 2 + (yc[None, :, None] - 16.0) ** 2 + (zc[:, None, None] - 10.0) ** 2
    return np.exp(-r2 / 18.0)


def drift(name):
    g, u, v, w = closed_flow()
    adv = build("advection", {"name": name}, grid=g, dt=DT)
    q = blob(g)
    total = q.sum()
    out = np.empty_like(q)
    for _ in range(STEPS):
        adv.advect_scalar(g, q, u, v, w, DT, out)
        q, out = out, q
    return (q.sum() - total) / total


@pytest.fixture(scope="module")
def drifts():
    d = {name: drift(name) for name in names("advection")}
    print("\nrelative change of total vapour after", STEPS, "steps in a closed 32^3 box:")
    for name, value in d.items():
        print(f"  {name:16s} {value:+.3e}")
    return d


def test_flux_form_conserves_to_round_off(drifts):
    assert abs(drifts["muscl"]) < 1e-12


def test_semi_lagrangian_drift_is_measured_and_not_round_off(drifts):
    """The non-conservative schemes do drift here (else this comparison would show nothing)."""
    for name in ("semi_lagrangian", "maccormack", "bfecc"):
        assert 1e-6 < abs(drifts[name]) < 0.5, (name, drifts[name])
