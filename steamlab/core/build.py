"""Building a run from a config: validate it, build the grid, the state and every plugin, and
check what the plugins can do against what the scene asks for, before any file is written."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from omegaconf import DictConfig, OmegaConf

from steamlab.core.config import ConfigError, validate
from steamlab.core.grid import MacGrid
from steamlab.core.memory import admit
from steamlab.core.protocols import capabilities
from steamlab.core.registry import build, info, names
from steamlab.core.state import State
from steamlab.core.stepper import Stepper
from steamlab.physics.solids import SolidsError, build_solids
from steamlab.records.checkpoint import load_checkpoint, restore


@dataclass
class Run:
    """A built run: config, grid, state, stepper, all validated, nothing written yet."""

    cfg: DictConfig
    grid: MacGrid
    state: State
    stepper: Stepper
    render: object
    checkpoint: dict | None = None  # the loaded run.resume checkpoint, checked against this run
    objective: object | None = None  # +objective=NAME: scores the run when it completes


def build_run(cfg: DictConfig) -> Run:
    """Validate ``cfg`` and build grid, state and plugins; raises on bad input, writes nothing.
    An array too big for the machine's memory is refused as a ConfigError naming the keys that size it."""
    validate(cfg)
    admit(cfg)  # the estimated bytes against the memory available, before any array exists
    try:
        return _build(cfg)
    except MemoryError as exc:  # numpy's _ArrayMemoryError says how much, of what shape
        sc = cfg.scene
        raise ConfigError(
            f"this run does not fit in memory: {exc}. The arrays grow with grid.shape={list(cfg.grid.shape)} "
            f"(cells; pressure={cfg.pressure.name} adds its workspace), scene.max_particles={sc.max_particles} "
            f"(droplets) and run.precision={cfg.run.precision}; give a smaller grid or droplet capacity"
        ) from None


def _build(cfg: DictConfig) -> Run:
    g = cfg.grid
    grid = MacGrid.from_shape(g.shape, g.h, g.sides, g.top)
    dt = float(cfg.run.dt)
    sc = cfg.scene
    capacity = int(sc.max_particles) if sc.terms.particles else 0
    dtype = np.dtype(str(cfg.run.precision)).type
    state = State(grid, capacity, dtype)
    try:
        geometry = build_solids(sc, grid)  # the solids and the water's footprint, or None
    except SolidsError as exc:
        raise ConfigError(str(exc)) from None
    solids = geometry if geometry is not None and geometry.count else None  # what the plugins must honour
    ctx = dict(grid=grid, dt=dt, dtype=dtype, solids=solids)
    advection = build("advection", cfg.advection, **ctx)
    diffusion = build("diffusion", cfg.diffusion, **ctx)
    pressure = build("pressure", cfg.pressure, **ctx)
    noise = build("noise", cfg.noise, seed=int(cfg.seed), **ctx)
    drag = build("drag", cfg.drag, C_D=float(sc.C_D), beta=float(sc.beta), **ctx)
    render = build(
        "render",
        cfg.render,
        scene_extinction=float(sc.extinction),
        solid=None if solids is None else solids.cell,
        **ctx,
    )
    for kind, plugin in (("advection", advection), ("diffusion", diffusion), ("pressure", pressure)):
        check_boundaries(kind, cfg[kind].name, plugin, grid)
        if solids is not None:
            check_solids(kind, cfg[kind].name, plugin)
    stepper = Stepper(
        grid,
        sc,
        state,
        advection=advection,
        diffusion=diffusion,
        pressure=pressure,
        noise=noise,
        drag=drag,
        seed=int(cfg.seed),
        solids=geometry,
    )
    stepper.check(dt)
    objective = None
    if cfg.get("objective") is not None:
        objective = build(
            "objective", cfg.objective, steps=int(cfg.run.steps), dt=dt, fields_every=int(cfg.output.fields_every)
        )
        objective.check()
    ck = None
    if cfg.run.get("resume"):
        ck = load_resume(cfg)
        restore(state, ck)  # refuses a mismatched grid, precision or droplet capacity now
    return Run(cfg, grid, state, stepper, render, ck, objective)


def check_boundaries(kind: str, name: str, plugin, grid: MacGrid) -> None:
    """Refuse a plugin that does not handle the grid's boundary kinds (its capabilities)."""
    caps = capabilities(plugin)
    sides, tops = caps.sides, caps.tops
    if grid.sides not in sides:
        raise ValueError(f"{kind}={name} does not support grid.sides={grid.sides}; it supports: {', '.join(sides)}")
    if grid.top not in tops:
        raise ValueError(f"{kind}={name} does not support grid.top={grid.top}; it supports: {', '.join(tops)}")


def check_solids(kind: str, name: str, plugin) -> None:
    """Refuse a plugin that cannot honour solid obstacles (``capabilities(plugin).solids``)."""
    if capabilities(plugin).solids:
        return
    able = [n for n in names(kind) if capabilities(info(kind, n).cls).solids]
    raise ValueError(
        f"{kind}={name} does not honour solid obstacles (scene.solids); the {kind} plugins that do: "
        f"{', '.join(able) or 'none'}"
    )


# what must match between a checkpoint's run and the run resuming it (the rest, such as
# run.steps and the output schedule, may change)
RESUME_KEYS = (
    "grid",
    "scene",
    "advection",
    "diffusion",
    "pressure",
    "noise",
    "drag",
    "seed",
    "run.dt",
    "run.precision",
)


PLUGIN_KINDS = ("advection", "diffusion", "pressure", "noise", "drag")  # the plugin kinds among RESUME_KEYS


def _with_defaults(key: str, section):
    """A config section as plain values, completed by today's schema defaults: a key that a checkpoint
    made by an earlier steamlab lacks (a parameter added since) counts as its default, which that
    version ran."""
    from steamlab.core.config import SceneConfig

    if not OmegaConf.is_config(section):
        return section
    plain = OmegaConf.to_container(section, resolve=True)
    schema = SceneConfig if key == "scene" else None
    if key in PLUGIN_KINDS and str(plain.get("name")) in names(key):
        schema = info(key, str(plain["name"])).params
    if schema is None:
        return plain
    try:
        return OmegaConf.to_container(OmegaConf.merge(OmegaConf.structured(schema), plain))
    except Exception:  # a key the schema no longer knows: compare as it is (and refuse)
        return plain


def load_resume(cfg) -> dict:
    """The checkpoint named by ``run.resume``, after checking that it can continue this run:
    the same numerics (``RESUME_KEYS``; keys added since the checkpoint count as their defaults)
    and a step before ``run.steps``; else ValueError."""
    ck = load_checkpoint(cfg.run.resume)
    old = OmegaConf.create(ck["config"])
    for key in RESUME_KEYS:
        a = _with_defaults(key, OmegaConf.select(old, key))
        b = _with_defaults(key, OmegaConf.select(cfg, key))
        if a != b:
            raise ValueError(
                f"run.resume={cfg.run.resume}: the checkpoint was made with {key}={a}, this run has "
                f"{key}={b}; a resumed run must keep {', '.join(RESUME_KEYS)}"
            )
    if ck["step"] >= int(cfg.run.steps):
        raise ValueError(
            f"run.resume={cfg.run.resume}: the checkpoint is at step {ck['step']}, so run.steps="
            f"{cfg.run.steps} leaves nothing to run; give run.steps > {ck['step']}"
        )
    return ck
