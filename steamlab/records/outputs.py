"""What a run writes while it steps, as objects the run loop calls on their schedules
(steamlab.core.loop): the diagnostics record, the field snapshots, the frames, the checkpoints,
``result.json`` and the diagnostics plot.  Each has ``start(sim)``, ``due(n)``, ``write(sim, n)``
and ``finish(sim, ok)``; ``finish`` runs also when the run fails, so what was written stays readable."""

from __future__ import annotations

import json
import logging
import os
import time
from pathlib import Path

import numpy as np

from steamlab.records.checkpoint import save_checkpoint
from steamlab.records.frames import frame_path, make_animation, write_frame
from steamlab.records.netcdf import DiagnosticsWriter, FieldsWriter

log = logging.getLogger("steamlab")


def write_result(out_dir: Path, result: dict) -> None:
    """Write result.json atomically (a temporary file renamed), so it is never half-written."""
    p = Path(out_dir) / "result.json"
    tmp = p.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result, indent=2, sort_keys=True, default=str))
    os.replace(tmp, p)


class Output:
    """An output on a schedule: every ``every`` steps (0: never)."""

    every = 0

    def start(self, sim) -> None:
        pass

    def due(self, n: int) -> bool:
        return self.every > 0 and n % self.every == 0

    def write(self, sim, n: int) -> None:
        pass

    def finish(self, sim, ok: bool) -> None:
        pass


class Frames(Output):
    """A ray-cast frame every ``output.frames_every`` steps (times into ``seconds_render``), the
    animation at the end."""

    def __init__(self, renderer, every: int, out_dir: Path):
        self.renderer, self.every, self.out_dir = renderer, every, out_dir
        self.dir = out_dir / "frames"

    def write(self, sim, n: int) -> None:
        t0 = time.perf_counter()
        image = self.renderer.render(sim.grid, sim.state.steam, sim.state.droplets)
        write_frame(image, frame_path(self.dir, sim.state.step))
        sim.values["seconds_render"] = time.perf_counter() - t0

    def finish(self, sim, ok: bool) -> None:
        if ok:
            anim = make_animation(self.dir, self.out_dir)
            sim.result["animation"] = anim.name if anim else None


class Diagnostics(Output):
    """One synced record of every diagnostic per step in ``diagnostics.nc``."""

    every = 1

    def __init__(self, path: Path, names: dict, attrs: dict, time_units: str):
        self.writer = DiagnosticsWriter(path, names, attrs, time_units=time_units)

    def write(self, sim, n: int) -> None:
        self.writer.write(sim.state.step, sim.state.time, sim.values)

    def finish(self, sim, ok: bool) -> None:
        self.writer.close()


def fields_dtype(precision: str, fields_precision: str = "run") -> str:
    """The NetCDF type of fields.nc: ``f8`` for a float64 run with output.fields_precision=run,
    else ``f4`` (docs/outputs.md#fields)."""
    return "f8" if (fields_precision == "run" and precision == "float64") else "f4"


class Fields(Output):
    """Snapshots in ``fields.nc``: at the first step, every ``output.fields_every`` and at the end.

    ``steam`` is the live droplets deposited at the saved instant (density per h^3, by the stepper's
    own deposit kernel into a scratch array allocated at start), so sum(vapor + steam) h^3 of a
    snapshot is the water the run holds then.  ``state.steam`` is the stage-1 deposit, which still
    counts droplets that left in the motion stage; it is read, never changed, here."""

    def __init__(self, path: Path, grid, attrs: dict, units: str, solid, every: int, last: int, dtype: str = "f4"):
        self.writer = FieldsWriter(path, grid, attrs, dtype=dtype, units=units, solid=solid)
        self.every, self.last = every, last
        self.steam = None

    def start(self, sim) -> None:
        self.steam = np.zeros_like(sim.state.steam)  # the one scratch array, reused by every snapshot
        self._write(sim)

    def due(self, n: int) -> bool:
        return super().due(n) and n != self.last  # the last one is written by finish

    def _write(self, sim) -> None:
        physics = sim.stepper.droplet_physics
        if physics is None:  # no droplets: state.steam stays 0
            self.writer.write(sim.state)
            return
        # the same deposit as stage 1 of the step; it also rebuilds the droplets' cell sort, which
        # the next step's deposit rebuilds before anything reads it, so the run is unchanged
        physics.deposit(self.steam)
        self.writer.write(sim.state, steam=self.steam)

    def write(self, sim, n: int) -> None:
        self._write(sim)

    def finish(self, sim, ok: bool) -> None:
        if ok and sim.last >= sim.first:
            self._write(sim)
        self.writer.close()


class Checkpoints(Output):
    """A checkpoint every ``output.checkpoint_every`` steps (steamlab.records.checkpoint), named in
    result.json as ``last_checkpoint``."""

    def __init__(self, out_dir: Path, every: int, cfg_yaml: str):
        self.out_dir, self.every, self.cfg_yaml = out_dir, every, cfg_yaml

    def write(self, sim, n: int) -> None:
        b = sim.budget
        path = save_checkpoint(
            self.out_dir, sim.state, {"W0": b.W0, "emitted": b.emitted, "outflow": b.outflow}, self.cfg_yaml
        )
        sim.result["last_checkpoint"] = str(path)
        write_result(self.out_dir, sim.result)


class Score(Output):
    """The objective's score of a completed run (``+objective=NAME``), into the result as
    ``objective`` (loss, terms, measures) and ``loss``, from the files the run has just closed."""

    def __init__(self, objective, out_dir: Path):
        self.objective, self.out_dir = objective, out_dir

    def finish(self, sim, ok: bool) -> None:
        if ok:
            score = self.objective.score(self.out_dir)
            sim.result["objective"] = {"name": self.objective.params.name, **score}
            sim.result["loss"] = score["loss"]


class ResultFile(Output):
    """``result.json``: "running" from the start (a run killed later leaves this, not nothing), then
    the status, the final diagnostics and the timings."""

    def __init__(self, out_dir: Path):
        self.out_dir = out_dir

    def start(self, sim) -> None:
        write_result(self.out_dir, sim.result)

    def finish(self, sim, ok: bool) -> None:
        write_result(self.out_dir, sim.result)


class DiagnosticsPlot(Output):
    """``diagnostics.png`` at the end of a run that made at least one step."""

    def __init__(self, out_dir: Path, title: str):
        self.out_dir, self.title = out_dir, title

    def finish(self, sim, ok: bool) -> None:
        if sim.result["steps_completed"] > 0:
            try:
                from steamlab.records.plots import save_diagnostics_plot

                save_diagnostics_plot(self.out_dir / "diagnostics.nc", self.out_dir / "diagnostics.png", self.title)
            except Exception as exc:  # a plot must never cost a run its results
                log.warning("diagnostics.png not written: %s", exc)
