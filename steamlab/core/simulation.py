"""The run loop: build everything from a config, step, write diagnostics and fields, guard.

Order of work: validate the config and build every plugin (so bad input fails before
any file is written), then open the writers, then step.  Every step appends one synced
record to ``diagnostics.nc``; ``fields.nc`` gets a snapshot at step 0, every
``output.fields_every`` steps and at the end; ``result.json`` is written at the end,
also when the run fails.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np
from omegaconf import DictConfig, OmegaConf

from steamlab.core.config import ConfigError, validate
from steamlab.core.grid import MacGrid
from steamlab.core.registry import build
from steamlab.core.state import State
from steamlab.core.stepper import Stepper
from steamlab.kernels.mac import divergence_max
from steamlab.physics.solids import SolidsError, build_solids
from steamlab.records import diagnostics as dg
from steamlab.records.checkpoint import load_checkpoint, restore, save_checkpoint
from steamlab.records.frames import frame_path, make_animation, write_frame
from steamlab.records.netcdf import DiagnosticsWriter, FieldsWriter
from steamlab.records.provenance import provenance

log = logging.getLogger("steamlab")


class SimulationError(RuntimeError):
    """The run went unstable; the message names the field, the step and the likely cause."""


@dataclass
class Run:
    """A built run: config, grid, state, stepper, all validated, nothing written yet."""

    cfg: DictConfig
    grid: MacGrid
    state: State
    stepper: Stepper
    render: object
    checkpoint: dict | None = None  # the loaded run.resume checkpoint, checked against this run


def build_run(cfg: DictConfig) -> Run:
    """Validate ``cfg`` and build grid, state and plugins; raises on bad input, writes nothing."""
    validate(cfg)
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
    ck = None
    if cfg.run.get("resume"):
        ck = load_resume(cfg)
        restore(state, ck)  # refuses a mismatched grid, precision or droplet capacity now
    return Run(cfg, grid, state, stepper, render, ck)


def check_boundaries(kind: str, name: str, plugin, grid: MacGrid) -> None:
    """Refuse a plugin that does not handle the grid's boundary kinds (class attributes
    ``SIDES`` and ``TOPS``; a plugin without them handles side walls and an open top)."""
    sides = getattr(plugin, "SIDES", ("wall",))
    tops = getattr(plugin, "TOPS", ("open",))
    if grid.sides not in sides:
        raise ValueError(f"{kind}={name} does not support grid.sides={grid.sides}; it supports: {', '.join(sides)}")
    if grid.top not in tops:
        raise ValueError(f"{kind}={name} does not support grid.top={grid.top}; it supports: {', '.join(tops)}")


def check_solids(kind: str, name: str, plugin) -> None:
    """Refuse a plugin that cannot honour solid obstacles (class attribute ``SOLIDS = True``)."""
    if getattr(plugin, "SOLIDS", False):
        return
    from steamlab.core.registry import info, names

    able = [n for n in names(kind) if getattr(info(kind, n).cls, "SOLIDS", False)]
    raise ValueError(
        f"{kind}={name} does not honour solid obstacles (scene.solids); the {kind} plugins that do: "
        f"{', '.join(able) or 'none'}"
    )


def _cause(where: str, values: dict, cfg, d_max: float) -> str:
    """The likely causes of a bad step, from the last finite diagnostics and the config (``d_max``:
    the largest diffusion coefficient at the start, Stepper.diffusion_maxima)."""
    hints = []
    if values.get("cfl", 0.0) > 10:
        hints.append(f"CFL {values['cfl']:.3g} is very large: lower run.dt")
    if values.get("pressure_residual", 0.0) > 1e-2:
        hints.append("the pressure solve did not converge (raise pressure.max_iter)")
    if cfg.diffusion.name == "explicit" and not cfg.diffusion.get("substep", True):
        if d_max * float(cfg.run.dt) / float(cfg.grid.h) ** 2 > 1.0 / 6.0:
            hints.append("explicit diffusion past its limit D dt / h^2 = 1/6 (set diffusion.substep=true)")
    if cfg.drag.name == "explicit" and cfg.scene.C_D * cfg.run.dt > 1:
        hints.append("stiff drag with drag=explicit (use drag=exponential)")
    if not hints and where[:2] in ("u ", "v ", "w "):
        hints.append(
            "a body force too strong for run.dt (scene.k_b / scene.rho, scene.epsilon, scene.wind); "
            "try a smaller run.dt"
        )
    if not hints:
        hints.append("a force or source too strong for run.dt; try a smaller run.dt")
    return "; ".join(hints)


def _unstable(n: int, state: State, where: str, values: dict, cfg, d_max: float, extra: str = "") -> SimulationError:
    return SimulationError(
        f"run went unstable at step {n} (t={state.time:.4g}): non-finite {where}; likely cause: "
        f"{_cause(where, values, cfg, d_max)}. diagnostics.nc and fields.nc keep every step written before it.{extra}"
    )


def _blown_up(n: int, state: State, values: dict, cfg, d_max: float, max_cfl: float) -> SimulationError:
    name, arr = max((("u", state.u), ("v", state.v), ("w", state.w)), key=lambda c: float(np.abs(c[1]).max()))
    k, j, i = np.unravel_index(int(np.argmax(np.abs(arr))), arr.shape)
    hint = _cause(name + " ", {**values, "cfl": 0.0}, cfg, d_max)  # the CFL is the symptom here, not a cause
    return SimulationError(
        f"run blew up at step {n} (t={state.time:.4g}): face CFL {values['cfl']:.3g} > run.max_cfl={max_cfl:g}, "
        f"the fastest face {name} at (k={k}, j={j}, i={i}) moves {values['cfl']:.3g} cells per step; likely cause: "
        f"{hint}. diagnostics.nc and fields.nc keep every step written before it (this one included)."
    )


def _bad_field(state: State) -> str | None:
    # in the order of the step: a bad velocity spreads into everything it advects
    for name, arr in (
        ("u", state.u),
        ("v", state.v),
        ("w", state.w),
        ("pressure", state.p),
        ("temperature", state.T),
        ("vapor", state.qv),
        ("steam", state.steam),
    ):
        if not np.isfinite(arr).all():
            k, j, i = np.argwhere(~np.isfinite(arr))[0]
            return f"{name} at cell (k={k}, j={j}, i={i})"
    d = state.droplets
    if not (np.isfinite(d.vx[: d.n]).all() and np.isfinite(d.x[: d.n]).all() and np.isfinite(d.m[: d.n]).all()):
        return "droplet positions/velocities"
    return None


def run_simulation(
    cfg: DictConfig, out_dir: Path, choices: dict | None = None, overrides: list | None = None, run: Run | None = None
) -> dict:
    """Run ``cfg`` writing into ``out_dir``; returns the result dict (also written as result.json)."""
    out_dir = Path(out_dir)
    t_start = time.perf_counter()
    run = run or build_run(cfg)
    out_dir.mkdir(parents=True, exist_ok=True)
    if not os.access(out_dir, os.W_OK):
        raise PermissionError(f"output directory {out_dir} is not writable")
    grid, state, stepper = run.grid, run.state, run.stepper
    steps, dt = int(cfg.run.steps), float(cfg.run.dt)
    cfg_yaml = OmegaConf.to_yaml(cfg, resolve=True)
    ck = run.checkpoint
    attrs = provenance(cfg_yaml, choices or {}, overrides or [], int(cfg.seed))
    attrs["numba_threads"] = numba.get_num_threads()  # timings are comparable only at equal thread counts
    if ck is not None:
        attrs["resumed_from"] = str(ck["path"])
    checkpoint_every = int(cfg.output.get("checkpoint_every", 0))
    si = str(cfg.scene.get("units", "grid")) == "SI"
    names = dict(dg.names_for("SI" if si else "grid"), **dg.TIMING_NAMES)
    renderer = run.render if getattr(run.render, "enabled", False) else None
    frames_every = int(cfg.output.frames_every) if renderer is not None else 0
    frames_dir = out_dir / "frames"
    diag_w = DiagnosticsWriter(out_dir / "diagnostics.nc", names, attrs, time_units="s" if si else "1")
    fields_w = FieldsWriter(
        out_dir / "fields.nc",
        grid,
        attrs,
        units="SI" if si else "grid",
        solid=None if stepper.solids is None else stepper.solids.cell,
    )
    result = {"status": "running", "steps_requested": steps, "steps_completed": 0, "out_dir": str(out_dir)}
    W0 = stepper.initialise()
    emitted = outflow = 0.0
    if ck is not None:
        restore(state, ck)
        W0, emitted, outflow = ck["loop"]["W0"], ck["loop"]["emitted"], ck["loop"]["outflow"]
        result["resumed_from"] = str(ck["path"])
        result["steps_completed"] = state.step
    first = state.step + 1
    fields_w.write(state)
    write_result(out_dir, result)  # "running": a run killed later leaves this, not nothing

    def render_frame() -> float:
        t0 = time.perf_counter()
        write_frame(renderer.render(grid, state.steam, state.droplets), frame_path(frames_dir, state.step))
        return time.perf_counter() - t0

    values: dict = {}
    timings = {k: [] for k in names if k.startswith("seconds_")}
    inv_h = 1.0 / grid.h
    every = int(cfg.output.fields_every)
    check_every = int(cfg.run.check_every)
    max_cfl = float(cfg.run.max_cfl)
    d_max = max(stepper.diffusion_maxima().values(), default=0.0)  # for the guard's likely causes
    bar = None
    if cfg.run.progress and steps > 0:
        from tqdm import tqdm

        bar = tqdm(total=steps, initial=first - 1, unit="step", desc=f"steamlab {cfg.scene.name}", dynamic_ncols=True)
    t_loop = time.perf_counter()
    try:
        for n in range(first, steps + 1):
            ts = time.perf_counter()
            try:
                rep = stepper.step(dt)
            except (ValueError, ArithmeticError) as exc:
                where = _bad_field(state)
                if where is None:  # a plugin refused this step (a CFL or stability bound) with finite fields
                    raise SimulationError(
                        f"run stopped at step {n} (t={state.time:.4g}): {exc}. diagnostics.nc and fields.nc keep "
                        "every step written before it."
                    ) from exc
                raise _unstable(n, state, where, values, cfg, d_max, f" ({exc})") from exc
            t_step = time.perf_counter() - ts
            emitted += rep.emitted
            outflow += rep.vapor_out + rep.droplets_out + rep.droplets_to_water
            vapor = dg.field_sum(state.qv) * grid.cell_volume
            steam = state.droplets.total_mass()
            W = vapor + steam
            vmax_face = dg.max_face_speed(state.u, state.v, state.w)
            values = {
                "steam_mass": steam,
                "vapor_mass": vapor,
                "water_emitted": emitted,
                "water_outflow": outflow,
                "water_budget_error": (W - W0 - emitted + outflow) / max(W0 + emitted, 1e-300),
                "particle_count": state.droplets.n,
                "kinetic_energy": dg.kinetic_energy(state.u, state.v, state.w, grid.cell_volume),
                "max_speed": dg.max_centre_speed(state.u, state.v, state.w),
                "cfl": vmax_face * dt * inv_h,
                "divergence_max": divergence_max(state.u, state.v, state.w, inv_h),
                "pressure_iterations": rep.pressure.iterations,
                "pressure_residual": rep.pressure.residual,
                "pressure_converged": int(bool(rep.pressure.converged)),
                "plume_asymmetry": dg.plume_asymmetry(state.steam, grid.h),
                "circulation_index": dg.circulation_index(state.u, state.v),
                "steam_radius": dg.steam_radius(state.steam),
                "nusselt": dg.nusselt(state.T, state.w, float(cfg.scene.D_t), float(cfg.scene.T_a), grid.h),
                "temperature_mean": dg.field_sum(state.T) / grid.ncells,
                "condensed_mass": rep.condensed,
                "evaporated_mass": rep.evaporated,
                "capped_mass": rep.capped,
                "diffusion_substeps": rep.diffusion_substeps,
                "solid_face_speed": rep.solid_face_speed,
                "time_model": state.time,
                "seconds_step": t_step,
            }
            for s_name, sec in rep.seconds.items():
                values[f"seconds_{s_name}"] = sec
            t_render = render_frame() if frames_every and n % frames_every == 0 else 0.0
            values["seconds_render"] = t_render
            for k in timings:
                timings[k].append(values[k])
            diag_w.write(state.step, state.time, values)
            result["steps_completed"] = n
            if n % check_every == 0 or n == steps:
                bad = [
                    k
                    for k in ("vapor_mass", "steam_mass", "kinetic_energy", "temperature_mean")
                    if not math.isfinite(values[k])
                ]
                if bad:
                    where = _bad_field(state) or bad[0]
                    raise _unstable(n, state, where, values, cfg, d_max)
                if max_cfl and values["cfl"] > max_cfl:
                    raise _blown_up(n, state, values, cfg, d_max, max_cfl)
            if every and n % every == 0 and n != steps:
                fields_w.write(state)
            if checkpoint_every and n % checkpoint_every == 0:
                ck_path = save_checkpoint(out_dir, state, {"W0": W0, "emitted": emitted, "outflow": outflow}, cfg_yaml)
                result["last_checkpoint"] = str(ck_path)
                write_result(out_dir, result)
            if bar is not None:
                bar.update(1)
                if n % 10 == 0 or n == steps:
                    bar.set_postfix(particles=state.droplets.n, steam=f"{steam:.3g}", refresh=False)
        if steps >= first:
            fields_w.write(state)
        if frames_every:
            anim = make_animation(frames_dir, out_dir)
            result["animation"] = anim.name if anim else None
        result["status"] = "completed"
    except Exception as exc:  # recorded, then re-raised for the caller to report
        result["status"] = "failed"
        result["error"] = f"{type(exc).__name__}: {exc}"
        raise
    finally:
        if bar is not None:
            bar.close()
        diag_w.close()
        fields_w.close()
        loop = time.perf_counter() - t_loop
        result["final"] = {
            k: (float(v) if isinstance(v, (float, np.floating)) else int(v))
            for k, v in values.items()
            if not k.startswith("seconds_")
        }
        result["timings"] = {
            "seconds_total": time.perf_counter() - t_start,
            "seconds_loop": loop,
            "steps_per_second": result["steps_completed"] / loop if loop > 0 else 0.0,
            "numba_threads": numba.get_num_threads(),
            **{f"median_{k}": float(np.median(v[1:] if len(v) > 1 else v)) if v else 0.0 for k, v in timings.items()},
        }
        write_result(out_dir, result)
        if result["steps_completed"] > 0:
            try:
                from steamlab.records.plots import save_diagnostics_plot

                save_diagnostics_plot(out_dir / "diagnostics.nc", out_dir / "diagnostics.png", cfg.scene.name)
            except Exception as exc:  # a plot must never cost a run its results
                log.warning("diagnostics.png not written: %s", exc)
    return result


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


def load_resume(cfg) -> dict:
    """The checkpoint named by ``run.resume``, after checking that it can continue this run:
    the same numerics (``RESUME_KEYS``) and a step before ``run.steps``; else ValueError."""
    ck = load_checkpoint(cfg.run.resume)
    old = OmegaConf.create(ck["config"])
    for key in RESUME_KEYS:
        a = OmegaConf.select(old, key)
        b = OmegaConf.select(cfg, key)
        a = OmegaConf.to_container(a) if OmegaConf.is_config(a) else a
        b = OmegaConf.to_container(b) if OmegaConf.is_config(b) else b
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


def write_result(out_dir: Path, result: dict) -> None:
    """Write result.json atomically (a temporary file renamed), so it is never half-written."""
    p = Path(out_dir) / "result.json"
    tmp = p.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result, indent=2, sort_keys=True, default=str))
    os.replace(tmp, p)
