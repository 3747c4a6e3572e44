"""Admission control: the bytes a run will hold, estimated from its config before anything is
allocated, against the memory this machine (or its cgroup) has available (docs/performance.md#memory).

The estimate counts every array a run keeps for its whole length: the State's fields and
droplet arrays (at ``scene.max_particles``), the droplets' per-cell bookkeeping, the force
terms' work arrays ("physics"), each plugin's workspace (its class's ``memory_bytes(params, grid,
itemsize)``; a plugin without one counts 0), the renderer's buffers and the output scratch.
Python, numba's compiled code and the compiler itself are not in it: they are in the
``RESERVE`` kept free beside it.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

GiB = 2**30
RESERVE = 768 * 2**20  # bytes kept free for the interpreter, numba's compiler and I/O buffers


def _read_int(path: str) -> int | None:
    try:
        text = Path(path).read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def available_bytes() -> tuple[int, str]:
    """(bytes, where the figure comes from): the memory a new allocation can have now, the
    smaller of the kernel's MemAvailable and what the cgroup's limit leaves."""
    avail, source = None, "MemAvailable of /proc/meminfo"
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail = int(line.split()[1]) * 1024
                break
    except OSError:
        pass
    if avail is None:
        avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        source = "the free physical pages (sysconf)"
    for limit_file, usage_file in (
        ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),  # cgroup v2
        ("/sys/fs/cgroup/memory/memory.limit_in_bytes", "/sys/fs/cgroup/memory/memory.usage_in_bytes"),  # v1
    ):
        limit, used = _read_int(limit_file), _read_int(usage_file)
        if limit is not None and used is not None and limit - used < avail:
            avail, source = max(0, limit - used), f"the cgroup's limit ({limit_file})"
    return int(avail), source


def plugin_bytes(kind: str, section, grid, itemsize: int, **context) -> int:
    """Bytes of the workspace of the plugin ``section`` names (its class's ``memory_bytes``)."""
    from steamlab.core.registry import info, params_from_cfg

    params = params_from_cfg(kind, section)
    cls = info(kind, params.name).cls
    fn = getattr(cls, "memory_bytes", None)
    return int(fn(params, grid, itemsize, **context)) if fn is not None else 0


def estimate_bytes(cfg) -> dict[str, int]:
    """Bytes by part of the run ``cfg`` describes (module docstring), and their ``total``."""
    from steamlab.core.grid import MacGrid

    g, sc = cfg.grid, cfg.scene
    grid = MacGrid.from_shape(g.shape, g.h, g.sides, g.top)
    s = np.dtype(str(cfg.run.precision)).itemsize
    cells = grid.ncells
    faces = grid.nfaces
    terms = sc.terms
    out: dict[str, int] = {}
    out["fields"] = (6 * cells + 2 * faces) * s  # T, qv and their buffers, steam, p; u, v, w and theirs
    from steamlab.pressure import extrapolates

    if extrapolates(cfg.pressure) and not sc.get("kinematic", False):  # a kinematic scene has no solve
        out["fields"] += cells * s  # p_prev, for the extrapolated warm start
    capacity = int(sc.max_particles) if terms.particles else 0
    # x, y, z, vx, vy, vz, m in run precision; the sort order and cell (int64) and the fate (uint8)
    out["droplets"] = capacity * (7 * s + 17) + (7 * 8 * (cells + 1) if terms.particles else 0)
    forces = 0
    if terms.confinement and sc.epsilon > 0.0:
        forces += 7 * cells * s
    breeze = sc.get("breeze")
    if terms.external_force and breeze is not None and any(c != 0.0 for c in breeze.velocity):
        forces += 8 * faces
    if terms.diffuse_vapor and sc.D_0 > 0.0:
        forces += cells * s  # the vapour's diffusion coefficient field
    if sc.get("kinematic", False):
        forces += faces * s  # the prescribed velocity
    if sc.get("solids"):
        forces += cells + faces  # the solid masks (uint8)
    out["physics"] = forces
    # the emitter's per-column arrays, the reductions' per-layer partial sums, a few dozen tiny arrays
    out["small"] = 32 * grid.nx * grid.ny + 64 * grid.nz + 16384
    ctx = dict(
        solids=bool(sc.get("solids")),
        viscous=bool(terms.viscosity and sc.nu > 0.0),
        plates=bool(sc.get("plates")),
    )
    for kind in ("advection", "diffusion", "pressure", "noise", "drag", "render"):
        out[kind] = plugin_bytes(kind, cfg[kind], grid, s, **ctx)
    out["output"] = 2 * cells * max(s, 4)  # the deposit scratch of fields.nc and its conversion for writing
    out["total"] = sum(out.values())
    return out


def _gib(b: float) -> str:
    return f"{b / GiB:.2f} GiB" if b >= 0.1 * GiB else f"{b / 2**20:.1f} MiB"


def admit(cfg) -> dict[str, int]:
    """Refuse (ConfigError) a run whose estimate and :data:`RESERVE` exceed the memory available
    (``run.memory_gb`` when > 0, else :func:`available_bytes`); returns the estimate."""
    from steamlab.core.config import ConfigError

    est = estimate_bytes(cfg)
    budget_gb = float(cfg.run.get("memory_gb", 0.0) or 0.0)
    if budget_gb > 0.0:
        avail, source = int(budget_gb * GiB), f"run.memory_gb={budget_gb:g}"
    else:
        avail, source = available_bytes()
    need = est["total"] + RESERVE
    if need > avail:
        parts = ", ".join(f"{k} {_gib(v)}" for k, v in sorted(est.items(), key=lambda kv: -kv[1]) if k != "total" and v)
        sc = cfg.scene
        raise ConfigError(
            f"this run needs about {_gib(est['total'])} ({est['total']:,} bytes: {parts}) plus {_gib(RESERVE)} "
            f"for the interpreter and compiler, but {_gib(avail)} is available ({source}). The arrays grow with "
            f"grid.shape={list(cfg.grid.shape)} (cells), scene.max_particles={sc.max_particles} (droplets) "
            f"and run.precision={cfg.run.precision}, and with pressure={cfg.pressure.name}'s workspace; "
            "give a smaller grid or droplet capacity, run.precision=float32, or a machine with more memory"
        )
    return est
