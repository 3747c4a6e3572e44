"""The run loop, as a composition (after Oceananigans' ``Simulation``): step the state, measure
the diagnostics of ``steamlab.records.diagnostics``, then call each output and the guard whose
schedule is due.  Bad input fails in ``build_run`` before any file is written; ``result.json`` is
written at the start, at every checkpoint and at the end, also when the run fails."""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

import numba
import numpy as np
from omegaconf import DictConfig, OmegaConf

from steamlab.core.build import Run, build_run
from steamlab.core.guard import Guard
from steamlab.core.warmup import CompileHelper
from steamlab.kernels.jit import CompileWatch
from steamlab.records import diagnostics as dg
from steamlab.records import outputs
from steamlab.records.checkpoint import restore
from steamlab.records.provenance import provenance

log = logging.getLogger("steamlab")


class Progress(outputs.Output):
    """A tqdm bar on the terminal (``run.progress``), the droplet count and steam every 10 steps."""

    every = 1

    def __init__(self, total: int, initial: int, name: str):
        from tqdm import tqdm

        self.bar = tqdm(total=total, initial=initial, unit="step", desc=f"steamlab {name}", dynamic_ncols=True)

    def write(self, sim, n: int) -> None:
        self.bar.update(1)
        if n % 10 == 0 or n == sim.last:
            self.bar.set_postfix(particles=sim.state.droplets.n, steam=f"{sim.values['steam_mass']:.3g}", refresh=False)

    def finish(self, sim, ok: bool) -> None:
        self.bar.close()

    def compiling(self, name: str, done: int, seconds: float) -> None:
        """numba compiles kernel ``name`` (``done`` finished, ``seconds`` so far): say so on the bar."""
        self.bar.set_postfix_str(f"compiling {name} ({done} kernels, {seconds:.0f} s; first run only)", refresh=True)

    def waiting(self, name: str) -> None:
        """The run waits for kernel ``name``, which the compile helper is compiling: say so on the bar."""
        self.bar.set_postfix_str(f"waiting for {name} (a helper process compiles it; first run only)", refresh=True)


class GuardOutput(outputs.Output):
    """The blow-up guard on its schedule (``run.check_every`` and the last step)."""

    def __init__(self, guard: Guard):
        self.guard = guard

    def due(self, n: int) -> bool:
        return self.guard.due(n)

    def write(self, sim, n: int) -> None:
        self.guard.check(n, sim.values)


class Simulation:
    """A built run, its output directory and its outputs; ``run()`` steps it to ``run.steps``."""

    def __init__(
        self,
        run: Run,
        out_dir: Path,
        choices: dict | None = None,
        overrides: list | None = None,
        helper: CompileHelper | None = None,
    ):
        cfg = self.cfg = run.cfg
        self.helper = helper  # started at the first kernel numba compiles, stopped after the first step
        if helper is not None:
            helper.on_wait = self._waiting
        self.run_ = run
        self.out_dir = out_dir = Path(out_dir)
        self.grid, self.state, self.stepper = run.grid, run.state, run.stepper
        self.last, self.dt = int(cfg.run.steps), float(cfg.run.dt)
        self.cfg_yaml = OmegaConf.to_yaml(cfg, resolve=True)
        ck = run.checkpoint
        attrs = provenance(self.cfg_yaml, choices or {}, overrides or [], int(cfg.seed))
        attrs["numba_threads"] = numba.get_num_threads()  # timings are comparable only at equal thread counts
        if ck is not None:
            attrs["resumed_from"] = str(ck["path"])
        si = str(cfg.scene.get("units", "grid")) == "SI"
        self.names = dict(dg.names_for("SI" if si else "grid"), **dg.TIMING_NAMES)
        self.result = {"status": "running", "steps_requested": self.last, "steps_completed": 0, "out_dir": str(out_dir)}
        with CompileWatch(self._start_helper):
            self.budget = dg.WaterBudget(self.stepper.initialise())
        if ck is not None:
            restore(self.state, ck)
            self.budget = dg.WaterBudget(ck["loop"]["W0"], ck["loop"]["emitted"], ck["loop"]["outflow"])
            self.result["resumed_from"] = str(ck["path"])
            self.result["steps_completed"] = self.state.step
        self.first = self.state.step + 1
        self.values: dict = {}
        self.timings = {k: [] for k in self.names if k.startswith("seconds_")}
        d_max = max(self.stepper.diffusion_maxima().values(), default=0.0)
        self.guard = Guard(cfg, self.state, d_max)
        # in the order they are called each step: a frame's time goes into that step's record,
        # the guard looks at the record it has just written
        self.outputs: list[outputs.Output] = []
        renderer = run.render if getattr(run.render, "enabled", False) else None
        if renderer is not None and int(cfg.output.frames_every):
            self.outputs.append(outputs.Frames(renderer, int(cfg.output.frames_every), out_dir))
        self.outputs.append(outputs.Diagnostics(out_dir / "diagnostics.nc", self.names, attrs, "s" if si else "1"))
        self.outputs.append(GuardOutput(self.guard))
        solid = None if self.stepper.solids is None else self.stepper.solids.cell
        self.outputs.append(
            outputs.Fields(
                out_dir / "fields.nc",
                self.grid,
                attrs,
                "SI" if si else "grid",
                solid,
                int(cfg.output.fields_every),
                self.last,
                dtype=outputs.fields_dtype(str(cfg.run.precision), str(cfg.output.get("fields_precision", "run"))),
            )
        )
        checkpoint_every = int(cfg.output.get("checkpoint_every", 0))
        if checkpoint_every:
            self.outputs.append(outputs.Checkpoints(out_dir, checkpoint_every, self.cfg_yaml))
        if cfg.run.progress and self.last > 0:
            self.outputs.append(Progress(self.last, self.first - 1, cfg.scene.name))
        if run.objective is not None:  # after fields.nc and diagnostics.nc close, before result.json
            self.outputs.append(outputs.Score(run.objective, out_dir))
        self.outputs.append(outputs.ResultFile(out_dir))
        self.outputs.append(outputs.DiagnosticsPlot(out_dir, cfg.scene.name))

    def step(self, n: int) -> None:
        """Advance one step and measure it into ``self.values``."""
        ts = time.perf_counter()
        try:
            rep = self.stepper.step(self.dt)
        except (ValueError, ArithmeticError) as exc:
            raise self.guard.step_failed(n, exc, self.values) from exc
        t_step = time.perf_counter() - ts
        self.budget.add(rep)
        values = dg.measure(self.state, self.grid, rep, self.budget, self.cfg.scene, self.dt)
        values["seconds_step"] = t_step
        for s_name, sec in rep.seconds.items():
            values[f"seconds_{s_name}"] = sec
        values["seconds_render"] = 0.0  # a frame of this step fills it in
        self.values = values

    def run(self, t_start: float | None = None) -> dict:
        """Step to ``run.steps``; returns the result (also written as result.json)."""
        t_start = time.perf_counter() if t_start is None else t_start
        watch = CompileWatch(self._compiling)
        with watch:
            for out in self.outputs:
                out.start(self)
        t_loop = time.perf_counter()
        ok = False
        try:
            with watch:
                self._loop()
            ok = True
        except Exception as exc:  # recorded, then re-raised for the caller to report
            self.result["status"] = "failed"
            self.result["error"] = f"{type(exc).__name__}: {exc}"
            raise
        finally:
            self._stop_helper()
            if watch.count:
                self.result["compile_seconds"] = watch.seconds
                log.info(
                    "compiled %d numba kernels in %.0f s; cached, so the next run of these numerics starts at once",
                    watch.count,
                    watch.seconds,
                )
            self._finish(ok, t_start, t_loop)
        return self.result

    def _start_helper(self, *_args) -> None:
        if self.helper is not None:
            self.helper.start()

    def _stop_helper(self) -> None:
        if self.helper is not None:
            self.helper.stop()

    def _bar(self) -> Progress | None:
        """The progress bar, if the run has one (none yet while ``__init__`` builds the outputs)."""
        return next((o for o in getattr(self, "outputs", []) if isinstance(o, Progress)), None)

    def _waiting(self, name: str) -> None:
        bar = self._bar()
        if bar is not None:
            bar.waiting(name)

    def _compiling(self, name: str, done: int, seconds: float) -> None:
        """A kernel starts compiling: on the progress bar if there is one, else one log line at the first."""
        self._start_helper()
        bar = self._bar()
        if bar is not None:
            bar.compiling(name, done, seconds)
        elif done == 0 and seconds == 0.0:
            log.info("compiling numba kernels for these numerics (the first run only: they are cached afterwards)")

    def _loop(self) -> None:
        for n in range(self.first, self.last + 1):
            self.step(n)
            self.result["steps_completed"] = n
            for out in self.outputs:
                if out.due(n):
                    out.write(self, n)
            for k, v in self.timings.items():
                v.append(self.values[k])
            if n == self.first:  # all a step calls is compiled now
                self._stop_helper()

    def _finish(self, ok: bool, t_start: float, t_loop: float) -> None:
        r = self.result
        if ok:
            r["status"] = "completed"
        loop = time.perf_counter() - t_loop
        r["final"] = {
            k: (float(v) if isinstance(v, (float, np.floating)) else int(v))
            for k, v in self.values.items()
            if not k.startswith("seconds_")
        }
        r["timings"] = {
            "seconds_total": time.perf_counter() - t_start,
            "seconds_loop": loop,
            "steps_per_second": r["steps_completed"] / loop if loop > 0 else 0.0,
            "numba_threads": numba.get_num_threads(),
            **{
                f"median_{k}": float(np.median(v[1:] if len(v) > 1 else v)) if v else 0.0
                for k, v in self.timings.items()
            },
        }
        error = None
        for out in self.outputs:  # every output closes, whatever one of them raises
            try:
                out.finish(self, ok)
            except Exception as exc:
                if error is None:
                    error = exc
                    r["status"] = "failed"
                    r["error"] = f"{type(exc).__name__}: {exc}"
        if error is not None and ok:
            raise error


def run_simulation(
    cfg: DictConfig,
    out_dir: Path,
    choices: dict | None = None,
    overrides: list | None = None,
    run: Run | None = None,
    compile_helper: bool = False,
    helper: CompileHelper | None = None,
) -> dict:
    """Run ``cfg`` writing into ``out_dir``; returns the result dict (also written as result.json).
    ``compile_helper``: a second process compiles kernels while this one does, if numba compiles
    any and ``run.compile_helper`` is on (steamlab.core.warmup); or ``helper``, one the caller made
    (and may have started already); it is stopped after the first step."""
    t_start = time.perf_counter()
    run = run or build_run(cfg)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if not os.access(out_dir, os.W_OK):
        raise PermissionError(f"output directory {out_dir} is not writable")
    if helper is None:
        helper = CompileHelper(run.cfg, compile_helper and bool(run.cfg.run.get("compile_helper", True)))
    try:
        return Simulation(run, out_dir, choices, overrides, helper).run(t_start)
    finally:
        helper.stop()
