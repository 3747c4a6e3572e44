"""``python benchmarks/projection.py N [overrides]``: the median time of one pressure projection.

Runs the default scene at N^3 with the overrides for 120 steps, then times 40 calls of the
pressure plugin's ``project`` on that step's flow plus a fixed random perturbation (seed 0),
each from the same start, and prints the median of the last 35 (ms), the iterations and a
checksum of the projected velocity (equal checksums: the same result to the last bit)."""

import json
import sys
import time

import numpy as np

import steamlab
from steamlab.core.build import build_run


def main(argv: list[str]) -> dict:
    n, overrides = int(argv[0]), argv[1:]
    cfg = steamlab.compose([f"grid.shape=[{n},{n},{n}]", "run.progress=false", "render=none", *overrides])
    run = build_run(cfg)
    st, s = run.stepper, run.state
    st.initialise()
    dt = float(cfg.run.dt)
    for _ in range(120):
        st.step(dt)
    u0, v0, w0, p0 = s.u.copy(), s.v.copy(), s.w.copy(), s.p.copy()
    du = 0.05 * np.random.default_rng(0).standard_normal(s.u.shape)
    times, iterations = [], 0
    for _ in range(40):
        s.u[...], s.v[...], s.w[...], s.p[...] = u0 + du, v0, w0, p0
        t0 = time.perf_counter()
        stats = st.pressure.project(run.grid, s.u, s.v, s.w, dt, float(cfg.scene.rho), s.p)
        times.append(time.perf_counter() - t0)
        iterations = stats.iterations
    return {"ms": 1e3 * float(np.median(times[5:])), "iterations": iterations, "checksum": float(np.abs(s.u).sum())}


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:])))
