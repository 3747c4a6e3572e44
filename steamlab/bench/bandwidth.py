"""The memory-bandwidth floor of a step: a STREAM triad measures bytes/s, ``step_bytes``
estimates the bytes one step must move, stage by stage.

**Bandwidth.** ``a[i] = b[i] + s * c[i]`` over three float64 arrays of ``mb`` MB each
(default 128 MB, far beyond any cache), ``prange`` on the run's numba thread count; it
counts 3 x 8 bytes per element (two reads, one write; write-allocate traffic is not
counted, as in STREAM).  The figure is the median of ``repeats`` runs after one warm-up.

**Bytes a step must move** (``step_bytes``): each array is counted once per kernel pass
it takes part in, read or written, at its actual size (``nbytes``); caches reusing an
array between passes, halos, boundary layers (emitter, surface flux, outflow) and
random-access overfetch are not counted, so it is a floor, not a prediction.

- deposit: droplets read x, y, z, m; the steam field written (1 cell field).
- phase_change: T, qv, steam read, T, qv written (5 cell fields); droplets x, y, z,
  m read and m written (5 droplet arrays), spawning not counted.
- velocity: forces: buoyancy reads T, qv (if present) and reads+writes w (4 fields);
  confinement (if on) reads u, v, w, writes 3 vorticity and 3 force components and
  reads+writes u, v, w (12 fields); self-advection: each of u, v, w reads the three
  components and writes its own (3 x 4 face fields), times ``advection_passes``;
  viscosity (if nu > 0): 2 fields per component per substep; the projection: the
  divergence reads u, v, w and writes b (4), the gradient reads p and reads+writes
  u, v, w (7), and the solve ``PASSES_PER_ITER[solver]`` cell vectors per iteration
  times the iterations.
- scalars: advection of T and of qv each reads q, u, v, w and writes out (5 fields),
  times ``advection_passes``; diffusion (if on) reads q (and D) and writes out per
  substep.
- drag: droplets read x, y, z, vx, vy, vz (plus m for some schemes, not counted) and
  write vx, vy, vz (9 droplet arrays); the air velocity u, v, w read once (3 fields).
- motion: droplets read x, y, z, vx, vy, vz, m and write x, y, z (10 droplet arrays).

``ADVECTION_PASSES`` counts the sweeps of a scheme over the field (semi-Lagrangian 1,
MUSCL 1 with its slopes formed on the fly, MacCormack 2, BFECC 3).
``PASSES_PER_ITER`` counts vectors touched per iteration: plain CG 10 (matvec reads p
writes q: 2; p.q: 2; x += a p: 3; r -= a q: 3; the rest fused), plus the
preconditioner's own (MGPCG's V-cycle about 24 on the finest level x 8/7 for the
coarser ones, ~28; IC/MIC triangular solves read r, the factor and write z twice, ~6;
the FFT solver's one "iteration" is its transforms: b -> bh -> tmp -> ph -> p, about
10 passes in all).
"""

from __future__ import annotations

import time

import numpy as np
from numba import prange

from steamlab.kernels.jit import jit

PASSES_PER_ITER = {"fft": 10, "mgpcg": 10 + 28, "iccg": 10 + 6, "mic0": 10 + 6, "jacobi": 3, "sor": 3}
ADVECTION_PASSES = {"semi_lagrangian": 1, "muscl": 1, "maccormack": 2, "bfecc": 3}


@jit(parallel=True)
def _triad(a, b, c, s):
    for i in prange(a.size):
        a[i] = b[i] + s * c[i]


def stream_triad(mb: int = 128, repeats: int = 7) -> float:
    """Bytes per second of the triad over three arrays of ``mb`` MB each (median of ``repeats``)."""
    n = int(mb * 2**20 // 8)
    a, b, c = np.zeros(n), np.ones(n), np.full(n, 2.0)
    _triad(a, b, c, 3.0)  # compile and first-touch
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        _triad(a, b, c, 3.0)
        times.append(time.perf_counter() - t0)
    return 3 * 8 * n / float(np.median(times))


def step_bytes(run, pressure_iterations: float, diffusion_substeps: int = 1) -> dict:
    """Bytes one step of ``run`` must move at least, per stage (the model of the module doc)."""
    st, s, cfg = run.stepper, run.state, run.cfg
    cell = s.T.nbytes
    face = s.u.nbytes + s.v.nbytes + s.w.nbytes  # the three components together
    comp = face / 3.0
    d = s.droplets
    drop = d.n * d.x.itemsize  # one droplet array, live part
    adv = ADVECTION_PASSES.get(str(cfg.advection.name), 1)
    solver = str(cfg.pressure.name)
    out = {}
    out["deposit"] = (4 * drop + cell) if st.particles else 0.0
    out["phase_change"] = (5 * cell + 5 * drop) if st.particles else 0.0
    forces = 0.0
    for f in st.forces:
        kind = type(f).__name__
        if kind == "Buoyancy":
            forces += 2 * cell + 2 * comp
        elif kind == "VorticityConfinement":
            forces += 3 * face + 3 * cell * 3
        else:
            forces += 2 * comp
    vel = forces + adv * 3 * (face + comp)
    if st.nu > 0.0:
        vel += 2 * face * max(1, diffusion_substeps)
    vel += face + cell + cell + 2 * face  # divergence, gradient
    vel += PASSES_PER_ITER.get(solver, 10) * cell * max(1.0, float(pressure_iterations))
    out["velocity"] = vel
    sc = 2 * adv * (2 * cell + face)
    if st.diffuse_v:
        sc += 2 * cell + 3 * cell * max(1, diffusion_substeps)
    if st.diffuse_T:
        sc += 2 * cell * max(1, diffusion_substeps)
    out["scalars"] = sc
    out["drag"] = (9 * drop + face) if st.particles else 0.0
    out["motion"] = 10 * drop if st.particles else 0.0
    out["total"] = sum(out.values())
    return out


def array_bytes(run) -> int:
    """Bytes of the distinct numpy arrays reachable from the run's state and stepper (State fields,
    droplet arrays, plugin workspaces), each underlying buffer counted once."""
    seen_obj, seen_buf, total = set(), set(), 0

    def root(a):
        while isinstance(a.base, np.ndarray):
            a = a.base
        return a

    def walk(o, depth):
        nonlocal total
        if isinstance(o, np.ndarray):
            r = root(o)
            if id(r) not in seen_buf:
                seen_buf.add(id(r))
                total += r.nbytes
            return
        if depth > 5 or id(o) in seen_obj or isinstance(o, (str, bytes, int, float, bool, type(None))):
            return
        seen_obj.add(id(o))
        if isinstance(o, dict):
            for v in o.values():
                walk(v, depth + 1)
        elif isinstance(o, (list, tuple)):
            for v in o:
                walk(v, depth + 1)
        elif hasattr(o, "__dict__") and type(o).__module__.startswith("steamlab"):
            for v in vars(o).values():
                walk(v, depth + 1)

    walk(run.state, 0)
    walk(run.stepper, 0)
    return total
