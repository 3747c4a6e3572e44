"""pressure=mic0: the same projection as iccg with fewer iterations that grow more slowly."""

from __future__ import annotations

import numpy as np
import pytest

from steamlab.core.grid import MacGrid
from steamlab.core.registry import build
from steamlab.kernels.mac import divergence_max


def project(name, n, seed=0):
    g = MacGrid(n, n, n)
    rng = np.random.default_rng(seed)
    u, v, w = (rng.standard_normal(g.zeros(loc).shape) for loc in "uvw")
    p = np.zeros(g.shape)
    st = build("pressure", {"name": name, "tol": 1e-8, "warm_start": False}, grid=g).project(g, u, v, w, 0.1, 1.0, p)
    return st, p, (u, v, w)


def test_mic0_matches_iccg_with_fewer_iterations_growing_slower():
    its = {}
    for name in ("iccg", "mic0"):
        its[name] = [project(name, n)[0].iterations for n in (16, 32)]
    st_i, p_i, _ = project("iccg", 24)
    st_m, p_m, (u, v, w) = project("mic0", 24)
    assert st_m.converged and st_m.residual <= 1e-8
    np.testing.assert_allclose(p_m, p_i, atol=1e-6 * np.abs(p_i).max())
    assert divergence_max(u, v, w, 1.0) < 1e-6
    assert its["mic0"][1] < 0.7 * its["iccg"][1]
    assert its["mic0"][1] / its["mic0"][0] < its["iccg"][1] / its["iccg"][0]


def test_tau_is_checked():
    with pytest.raises(ValueError, match="pressure.tau"):
        build("pressure", {"name": "mic0", "tau": 1.5})
